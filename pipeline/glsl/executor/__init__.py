"""The SPIR-V executor: every instruction a NumPy pass over all invocations, with its watchdog."""
