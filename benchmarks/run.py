"""All benchmarks, one after the other (``make bench``)."""

import runpy
from pathlib import Path

for script in ("glsl_vertex.py", "pipeline_frame.py", "peers.py", "scene_render.py", "image_compare.py",
               "pixel_history.py", "memory_bounds.py", "texture_quad.py", "shader_kernels.py", "sampler8_lanes.py",
               "multisample_frame.py", "shader_trace.py", "frame_view.py", "serve_pixel.py", "cluster_frames.py"):
    print(f"== {script}")
    runpy.run_path(str(Path(__file__).resolve().parent / script), run_name="__main__")
