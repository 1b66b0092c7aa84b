"""``pipeline serve``: the frame debugger as a local web page, over the same :mod:`pipeline.debug` API the prompt uses."""
