"""The emulated GL's objects and the draw: render state, framebuffer, program, the chain of stages and draw()."""
