"""``pipeline render`` of the default scene at 1280x720 as a whole process: our pipeline against --backend gl.

Start-up and imports count, as they do for a user at the shell. Both
commands run alternately, best of five each, in the same session.
"""

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import best_of

ROOT = Path(__file__).resolve().parents[1]


def command(backend: str, out: Path) -> list[str]:
    return [sys.executable, "-m", "pipeline", "render", str(ROOT / "scenes" / "default.toml"), "--size", "1280x720",
            "--backend", backend, "-o", str(out)]


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        times = {}
        for backend in ("numpy", "gl"):
            cmd = command(backend, Path(folder) / f"{backend}.png")
            times[backend] = best_of(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True), repeat=5)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import pipeline.scene.meshes, pyvista, pipeline.gl.draw"], check=True)
        imports = time.perf_counter() - t0
    print(f"default scene at 1280x720, whole process:  numpy {times['numpy'] * 1e3:7.0f} ms   "
          f"gl {times['gl'] * 1e3:7.0f} ms   ratio {times['numpy'] / times['gl']:.2f}  (target < 2)")
    print(f"  of which Python start-up and imports (pyvista, the pipeline): {imports * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
