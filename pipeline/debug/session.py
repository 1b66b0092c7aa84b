"""``pipeline debug SCENE``: the stage debugger as a command session (the standard library's cmd).

The same commands run typed at the prompt (readline history and tab
completion), from ``--script FILE``, or from standard input when it is not
a terminal; a bad command prints one ``error:`` line and the session goes on.
"""

from __future__ import annotations

import cmd
import shlex
from typing import IO, Any

import numpy as np

from pipeline.debug import steps
from pipeline.debug.shader_steps import ShaderSession
from pipeline.errors import PipelineError
from pipeline.scene.frame import Frame

# Which rows of the diff report, and which coordinate space's picture, belong to each stage.
_SETUP = ("cull", "polygon mode", "point setup", "line setup")
_DIFF_ROWS = {"world": ("world",), "view": ("view",), "fetch": (), "vertex shader": ("clip", "varying"),
              "assembly": ("clip",), "clip": ("clip", "NDC"), "ndc": ("NDC",), "viewport": ("window",),
              **dict.fromkeys(_SETUP, ("window on", "coverage")), "rasterise": ("coverage",), "polygon offset": ("depth",),
              "interpolate": ("depth", "interpolated"), "fragment shader": ("colour",), "depth test": ("depth", "stencil", "colour")}
_SPACE_OF_STAGE = {"fetch": "model", "world": "world", "view": "view", "vertex shader": "clip", "assembly": "clip", "clip": "clip",
                   "ndc": "ndc", **dict.fromkeys(_SETUP + ("polygon offset", "viewport", "rasterise", "interpolate", "fragment shader",
                                                          "depth test"), "window")}


def summary(record: Any) -> str:
    """What a stage's record holds: each field's shape and type (the first chunk's for per-fragment stages)."""
    if isinstance(record, list):
        return f"{len(record)} chunk(s)" + ("" if not record else "; first: " + summary(record[0]))
    if isinstance(record, np.ndarray):
        return f"array {record.shape} {record.dtype}"
    return repr(record)


class Debugger(cmd.Cmd):
    """Commands: objects, object, stages, step, back, stage, vertex, tri, pixel, shader, glsl (then next,
    finish, continue, break, clear, watch), view, where, heat, diff, show, help, quit."""

    intro = "pipeline debugger: 'help' lists the commands, 'quit' leaves."
    prompt = "(pipeline) "

    def __init__(self, frame: Frame, stdin: IO[str] | None = None, stdout: IO[str] | None = None) -> None:
        super().__init__(stdin=stdin, stdout=stdout)
        if stdin is not None:
            self.use_rawinput = False
        self.frame = frame
        self.current = 0
        self.steppers = [steps.Stepper(o.trace) for o in frame.objects]
        self.session: ShaderSession | None = None      # stepping through one invocation's GLSL ('glsl')

    # --- plumbing ----------------------------------------------------------
    def _say(self, text: str) -> None:
        self.stdout.write(text + "\n")

    def precmd(self, line: str) -> str:
        if not self.use_rawinput:         # from a script: show the command after the prompt, as a terminal does
            self.stdout.write(line.rstrip("\n") + "\n")
        return line

    def onecmd(self, line: str) -> bool:
        try:
            return super().onecmd(line)
        except (PipelineError, ValueError, IndexError, OSError) as exc:     # a file that cannot be written too
            self._say(f"error: {exc}")
            return False
        except Exception as exc:          # a bug of ours: said in one line, and the session goes on
            self._say(f"error: internal error ({type(exc).__name__}: {str(exc)[:200]}); this is a bug")
            return False

    def default(self, line: str) -> None:
        self._say(f"error: unknown command {line.split()[0]!r}; 'help' lists the commands")

    def emptyline(self) -> None:
        pass

    def _ints(self, arg: str, names: tuple[str, ...]) -> list[int]:
        words = shlex.split(arg)
        if len(words) != len(names) or not all(w.lstrip("-").isdigit() for w in words):
            raise ValueError(f"expected {' '.join(names)} as whole numbers, got {arg!r}")
        return [int(w) for w in words]

    @property
    def _object(self):
        return self.frame.objects[self.current]

    @property
    def _stepper(self) -> steps.Stepper:
        return self.steppers[self.current]

    def _show_stage(self) -> None:
        self._say(repr(self._stepper))
        self._say(f"  {self._stepper.stage}: {summary(self._stepper.record)}")

    # --- commands -------------------------------------------------------------
    def do_objects(self, arg: str) -> None:
        """objects: list the scene's objects (the current one marked ``*``)."""
        for i, o in enumerate(self.frame.objects):
            self._say(f"{'*' if i == self.current else ' '} {i}: {o.name}")

    def do_object(self, arg: str) -> None:
        """object N|NAME: make an object the current one (the stages, vertices and triangles are its)."""
        names = [o.name for o in self.frame.objects]
        if arg.strip() in names:
            self.current = names.index(arg.strip())
        else:
            (i,) = self._ints(arg, ("N",))
            if not 0 <= i < len(names):
                raise ValueError(f"object {i} does not exist; there are {len(names)} (0 to {len(names) - 1})")
            self.current = i
        self._say(f"object {self.current}: {self._object.name}")

    def do_stages(self, arg: str) -> None:
        """stages: the current object's stages, the current one in brackets."""
        self._show_stage()

    def do_step(self, arg: str) -> None:
        """step: go to the next stage and show its record (in a 'glsl' session: the next GLSL line)."""
        if self.session is not None:
            self.session.step()
            self._say(str(self.session))
            return
        self._stepper.step()
        self._show_stage()

    def do_back(self, arg: str) -> None:
        """back: go to the previous stage and show its record (in a 'glsl' session: the previous GLSL line)."""
        if self.session is not None:
            self.session.back()
            self._say(str(self.session))
            return
        self._stepper.back()
        self._show_stage()

    # --- stepping through GLSL -------------------------------------------------
    def do_glsl(self, arg: str) -> None:
        """glsl pixel X Y | glsl vertex I | glsl end: step through the shader run for a pixel (the fragment
        drawn last there) or a vertex of the current object: then step, next, finish, back, continue,
        break LINE [if COND], clear LINE and watch EXPR act on it, until 'glsl end'."""
        words = arg.split()
        if words == ["end"]:
            self.session = None
            self._say("back to the stages")
            return
        if words[:1] == ["vertex"]:
            i, instance = self._vertex_and_instance(" ".join(words[1:]))
            o = self._object
            trace, shader = steps.shader_trace(o.call, o.trace, vertex=i, instance=instance), o.call.program.vertex
        elif words[:1] == ["pixel"]:
            x, y = self._ints(" ".join(words[1:]), ("X", "Y"))
            for o in reversed(self.frame.objects):
                try:
                    trace = steps.shader_trace(o.call, o.trace, pixel=(x, y))
                except steps.NoFragment:             # not this object's pixel; a shader's timeout is not that
                    continue
                shader = o.call.program.fragment
                break
            else:
                raise ValueError(f"no object shaded a fragment at pixel ({x}, {y})")
        else:
            raise ValueError("use 'glsl pixel X Y', 'glsl vertex I' or 'glsl end'")
        self.session = ShaderSession(trace, shader)
        self._say(f"{shader.source.name}: {len(trace)} lines run; 'step', 'next', 'finish', 'back', "
                  "'continue', 'break LINE [if COND]', 'watch EXPR', 'glsl end'")

    def complete_glsl(self, text: str, *ignored: Any) -> list[str]:
        return [w for w in ("pixel", "vertex", "end") if w.startswith(text)]

    def _in_session(self) -> ShaderSession:
        if self.session is None:
            raise ValueError("no GLSL session: start one with 'glsl pixel X Y' or 'glsl vertex I'")
        return self.session

    def do_next(self, arg: str) -> None:
        """next: the next GLSL line in this function, over calls (in a 'glsl' session)."""
        self._in_session().next()
        self._say(str(self.session))

    def do_finish(self, arg: str) -> None:
        """finish: run until the current GLSL function returns (in a 'glsl' session)."""
        self._in_session().finish()
        self._say(str(self.session))

    def do_continue(self, arg: str) -> None:
        """continue: run to the next breakpoint whose condition holds, or to the end (in a 'glsl' session)."""
        session = self._in_session()
        step = session.continue_()
        self._say(("breakpoint at line " if session.at_breakpoint else "ran to the end; last line ") + f"{step.line}")
        self._say(str(session))

    def do_break(self, arg: str) -> None:
        """break LINE [if COND]: stop at GLSL line LINE, when COND (a watch) holds if given."""
        line, _, condition = arg.partition(" if ")
        (n,) = self._ints(line, ("LINE",))
        self._in_session().break_at(n, condition.strip() or None)
        self._say(f"breakpoint at line {n}" + (f" if {condition.strip()}" if condition.strip() else ""))

    def do_clear(self, arg: str) -> None:
        """clear LINE: remove the breakpoint at GLSL line LINE."""
        (n,) = self._ints(arg, ("LINE",))
        self._in_session().clear(n)
        self._say(f"cleared the breakpoint at line {n}")

    def do_watch(self, arg: str) -> None:
        """watch EXPR: show EXPR (GLSL names: 'n.z', 'length(v) > 1.0') at every line (in a 'glsl' session)."""
        session = self._in_session()
        session.watch(arg.strip())
        self._say(f"watch {arg.strip()} = {session.values()[arg.strip()]}")

    def do_stage(self, arg: str) -> None:
        """stage NAME: go to the stage called NAME (see 'stages')."""
        self._stepper.goto(arg.strip())
        self._show_stage()

    def complete_stage(self, text: str, *ignored: Any) -> list[str]:
        return [s for s in self._stepper.stages if s.startswith(text)]

    def do_vertex(self, arg: str) -> None:
        """vertex I [INSTANCE]: vertex I (of instance INSTANCE, default 0) of the current object in every
        coordinate space."""
        i, instance = self._vertex_and_instance(arg)
        self._say(str(steps.vertex(self._object.trace, i, instance)))

    def _vertex_and_instance(self, arg: str) -> tuple[int, int]:
        """``I`` or ``I INSTANCE``: a vertex and the instance it is of (0 when left out)."""
        if len(shlex.split(arg)) == 2:
            i, instance = self._ints(arg, ("I", "INSTANCE"))
            return i, instance
        (i,) = self._ints(arg, ("I",))
        return i, 0

    def do_tri(self, arg: str) -> None:
        """tri K: primitive K of the current object: clipping, facing, culling, fragments."""
        (k,) = self._ints(arg, ("K",))
        self._say(str(steps.primitive(self._object.trace, k)))

    def do_pixel(self, arg: str) -> None:
        """pixel X Y: every fragment every object made on pixel (X, Y), y up, and the final colour."""
        x, y = self._ints(arg, ("X", "Y"))
        fb = self.frame.framebuffer
        if not (0 <= x < fb.width and 0 <= y < fb.height):
            raise ValueError(f"pixel ({x}, {y}) is outside the {fb.width} x {fb.height} framebuffer")
        self._say(f"pixel ({x}, {y}) (window coordinates, row 0 at the bottom)")
        for i, o in enumerate(self.frame.objects):
            history = steps.pixel(o.trace, x, y)
            if history.fragments:
                self._say(f"object {i} ({o.name}):")
                self._say("\n".join("  " + line for line in str(history).splitlines()[1:]))
        stencil = "" if fb.stencil is None else f", stencil {int(fb.stencil[y, x])}"
        self._say(f"framebuffer colour {fb.color[y, x].tolist()}, depth {float(fb.depth[y, x]):.7g}{stencil}")

    def do_shader(self, arg: str) -> None:
        """shader vertex I | shader pixel X Y: the GLSL lines run for a vertex or a pixel, with their values."""
        words = arg.split()
        if words[:1] == ["vertex"]:
            i, instance = self._vertex_and_instance(" ".join(words[1:]))
            self._say(str(steps.shader_trace(self._object.call, self._object.trace, vertex=i, instance=instance)))
        elif words[:1] == ["pixel"]:
            x, y = self._ints(" ".join(words[1:]), ("X", "Y"))
            for o in reversed(self.frame.objects):      # the object drawn last on the pixel
                try:
                    trace = steps.shader_trace(o.call, o.trace, pixel=(x, y))
                except steps.NoFragment:             # not this object's pixel; a shader's timeout is not that
                    continue
                self._say(f"object {o.name}:\n{trace}")
                return
            raise ValueError(f"no object shaded a fragment at pixel ({x}, {y})")
        else:
            raise ValueError("use 'shader vertex I' or 'shader pixel X Y'")

    def complete_shader(self, text: str, *ignored: Any) -> list[str]:
        return [w for w in ("vertex", "pixel") if w.startswith(text)]

    def do_diff(self, arg: str) -> None:
        """diff: the current object's draw against llvmpipe, the rows of the current stage marked >."""
        from pipeline.scene.diff import diff_scene

        (name, report), = diff_scene(self.frame.scene, self.frame.time, only=self.current)
        rows = _DIFF_ROWS.get(self._stepper.stage, ())
        lines = str(report).splitlines()
        marked = [("> " if any(line.startswith(r) for r in rows) else "  ") + line for line in lines]
        self._say(f"object {self.current} ({name}), stage {self._stepper.stage}:\n" + "\n".join(marked))

    def do_show(self, arg: str) -> None:
        """show [FOLDER | FILE.png]: write a picture of the current stage's coordinate space (PNG) and print
        its path (in FOLDER, the current one by default, named after the object and the space)."""
        from pathlib import Path

        from pipeline.debug.pictures import write_space_picture

        space = _SPACE_OF_STAGE[self._stepper.stage]
        where = Path(arg.strip() or ".")
        name = f"{self._object.name.replace(' ', '_').replace('/', '_')}_{space}.png"
        path = where if where.suffix.lower() == ".png" else where / name
        write_space_picture(self.frame, self.frame.scene, space, path, self.current)
        self._say(str(path))

    def _line_and_expression(self, arg: str, usage: str) -> tuple[str, int, str | None]:
        """'EXPR at LINE [-o FILE]' -> (expression, line, file)."""
        text, _, out = arg.partition(" -o ")
        expression, at, line = text.rpartition(" at ")
        if not at or not line.strip().isdigit() or not expression.strip():
            raise ValueError(f"use '{usage}', e.g. '{usage.split()[0]} n.z at 21'")
        return expression.strip(), int(line), out.strip() or None

    def do_view(self, arg: str) -> None:
        """view EXPR at LINE [-o FILE]: a watch (GLSL names) after fragment shader line LINE over the whole
        frame, for the current object: a picture (scalars through a colour map), its range, and how many
        fragments reached the line."""
        from pipeline.debug.frame_views import frame_view

        expression, line, out = self._line_and_expression(arg, "view EXPR at LINE [-o FILE]")
        o = self._object
        view = frame_view(o.call, o.trace, expression, line)
        legend = view.legend
        span = f", from {legend[0]:.6g} (dark blue) to {legend[1]:.6g} (yellow)" if legend else ""
        self._say(f"{expression} at line {line}: {view.count} fragments reached it{span}")
        if out:
            self._say(str(view.save(out)))

    def do_where(self, arg: str) -> None:
        """where COND at LINE [-o FILE]: the pixels whose fragment meets COND after line LINE (a global
        breakpoint), and how many fragments did."""
        from pipeline.debug.frame_views import where

        condition, line, out = self._line_and_expression(arg, "where COND at LINE [-o FILE]")
        o = self._object
        view = where(o.call, o.trace, condition, line)
        self._say(f"{condition} at line {line}: {view.count} fragments met it; {int(view.values.sum())} of the "
                  f"{int(view.reached.sum())} pixels that ran the line show one that did")
        if out:
            self._say(str(view.save(out)))

    def do_heat(self, arg: str) -> None:
        """heat [lines] [-o FILE]: SPIR-V instructions (or GLSL lines) each pixel's fragments ran, as a
        picture, and fragments per GLSL line."""
        from pipeline.debug.frame_views import heat_map

        o = self._object
        heat = heat_map(o.call, o.trace)
        self._say(heat.table())
        words, _, out = arg.partition("-o")
        if out.strip():
            from pipeline.images.files import write_image

            of = "lines" if words.strip() == "lines" else "instructions"
            self._say(str(write_image(out.strip(), heat.image(of))))

    def do_quit(self, arg: str) -> bool:
        """quit: leave the debugger."""
        return True

    do_EOF = do_quit
