"""The ``pipeline`` command line: ``render``, ``diff``, ``debug``, ``compare`` and ``info``.

A user's mistake (a bad scene, a missing file, an unwritable output) is
one line on stderr and exit status 2 (4 for ``compare``, whose 2 is a failed
comparison), with nothing written; ``--debug`` shows the traceback as well.
A bug of ours is one line too, saying so.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import itertools
import os
import re
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pipeline.errors import PipelineError
from pipeline.gl.compiled import BIG_DRAW_PIXELS, BIG_DRAW_PRIMITIVES, ENGINES, engine

if TYPE_CHECKING:
    from pipeline.images.compare import Comparison

EXIT_USER_ERROR = 2
EXIT_FILE_ERROR = 4         # pipeline compare's, as idiff's: 2 there is a failed comparison


class UsageError(PipelineError, ValueError):
    """A command-line argument is unusable."""


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 1280x720, got {text!r}")
    return int(m[1]), int(m[2])


def _frames(text: str) -> range:
    m = re.fullmatch(r"\s*(\d+)\s*:\s*(\d+)\s*(?::\s*(\d+)\s*)?", text)
    if not m or int(m[3] or 1) == 0 or int(m[2]) <= int(m[1]):
        raise argparse.ArgumentTypeError(f"frames must be A:B or A:B:STEP with A < B and STEP > 0 "
                                         f"(B excluded, as in Python), got {text!r}")
    return range(int(m[1]), int(m[2]), int(m[3] or 1))


def _numbered(output: Path, frame: int) -> Path:
    """out.png -> out_0007.png: one file per frame of a sequence."""
    return output.with_name(f"{output.stem}_{frame:04d}{output.suffix}")


def _check_outputs(output: Path, depth: Path | None, gif: Path | None, frames: range | None) -> None:
    """Every file the command will write, checked before it writes the first: writable, and no two the same."""
    from pipeline.images.files import check_writable

    first = {flag: path if frames is None or flag == "--gif" else _numbered(path, frames[0])
             for flag, path in (("-o", output), ("--depth", depth), ("--gif", gif)) if path is not None}
    for i, (flag, path) in enumerate(first.items()):
        for other, earlier in list(first.items())[:i]:
            if os.path.abspath(path) == os.path.abspath(earlier):
                raise UsageError(f"{path}: {other} and {flag} name the same file")
        check_writable(path, len(frames) if flag == "--gif" else 1)


# Set in each worker process of --jobs: the scene, loaded once per process.
_worker_scene = None

# One frame's work: frame number (None for a still), time, backend, engine, image file, depth file, and
# whether the image comes back (for --gif).
Job = tuple[int | None, float | None, str, str | None, Path, Path | None, bool]


def _render_frame(job: Job) -> tuple[str, object]:
    """Render one frame (in this process or a worker) and write its files: what to print, and the image if
    the job asks for it."""
    from pipeline.scene import render

    frame, time, backend, engine, output, depth, keep = job
    result = render(_worker_scene, time, backend=backend, engine=engine)
    result.save(output)
    if depth is not None:
        result.save(depth, depth=True)
    return (str(output) if depth is None else f"{output} {depth}"), (result.image() if keep else None)


def _start_worker(scene: object) -> None:
    global _worker_scene
    _worker_scene = scene


def _render(args: argparse.Namespace) -> int:
    scene = _loaded_scene(args)
    output = Path(args.output or (Path(args.scene).stem if args.scene else "default") + ".png")
    depth, gif, frames = Path(args.depth) if args.depth else None, Path(args.gif) if args.gif else None, args.frames
    _check_outputs(output, depth, gif, frames)
    if frames is None:
        jobs: Iterator[Job] = iter([(None, args.time, args.backend, args.engine, output, depth, False)])
    else:                   # made as they are rendered: --frames 0:1000000000 starts at once
        jobs = ((f, scene.frame_time(f), args.backend, args.engine, _numbered(output, f), depth and _numbered(depth, f),
                 gif is not None) for f in frames)
    _start_worker(scene)
    images = []
    for line, image in _run_jobs(jobs, 1 if frames is None else len(frames), args.jobs):
        print(line, flush=True)
        if gif is not None:
            images.append(image)
    if gif is not None:
        from pipeline.images.files import write_frames

        write_frames(gif, images, fps=scene.spec.animation.fps)
        print(gif)
    return 0


def _run_jobs(jobs: Iterator[Job], total: int, workers: int) -> Iterator[tuple[str, object]]:
    """Each job's result, in order: rendered in turn, or over ``workers`` processes with a few jobs each in
    flight (never the whole range at once); a progress bar on a terminal."""
    from tqdm import tqdm

    bar = tqdm(total=total, unit="frame", disable=total < 2 or not sys.stderr.isatty(), leave=False)
    with bar:
        if workers <= 1 or total < 2:
            for job in jobs:
                yield _render_frame(job)
                bar.update()
            return
        import multiprocessing
        from collections import deque
        from concurrent.futures import ProcessPoolExecutor

        # fork: the workers start with the scene already loaded and its shaders compiled.
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_start_worker, initargs=(_worker_scene,)) as pool:
            pending = deque(pool.submit(_render_frame, job) for job in itertools.islice(jobs, 2 * workers))
            while pending:
                result = pending.popleft().result()
                pending.extend(pool.submit(_render_frame, job) for job in itertools.islice(jobs, 1))
                yield result
                bar.update()


def _diff(args: argparse.Namespace) -> int:
    from pipeline.scene.diff import diff_scene

    scene = _loaded_scene(args)
    reports = diff_scene(scene, args.time)
    for name, report in reports:
        print(f"== {name} ==")
        print(report)
        print()
    failed = [name for name, report in reports if not report.passed]
    print(f"FAIL: {', '.join(failed)}" if failed else f"PASS: all {len(reports)} objects within tolerance")
    return 1 if failed else 0


def _compare(args: argparse.Namespace) -> int:
    """idiff's run: "Comparing", the numbers on a warning or failure (or -v), the pictures asked for, the verdict."""
    from dataclasses import fields

    from pipeline.images.compare import FAILURE, FILE_ERROR, VERDICTS, Thresholds, compare_images
    from pipeline.images.files import ImageFileError, read_image_file

    if args.all_subimages:
        raise UsageError("-a (every subimage and MIP level) is not offered: only the first subimage is compared")
    if args.perceptual:
        raise UsageError("-p (Yee's perceptual test) is not offered; --metric flip counts pixels by NVIDIA's "
                         "perceptual FLIP error instead")
    expected = os.path.join(args.b, os.path.basename(args.a)) if os.path.isdir(args.b) else args.b
    if not args.quiet:
        print(f'Comparing "{args.a}" and "{expected}"', flush=True)
    try:
        files = read_image_file(args.a, associate_alpha=True), read_image_file(expected, associate_alpha=True)
    except ImageFileError as exc:
        print(f"pipeline compare: {exc}", file=sys.stderr)
        return FILE_ERROR
    if files[0].miplevels != files[1].miplevels and not args.quiet:
        print("Files do not match in their number of MIPmap levels")
    thresholds = Thresholds(**{f.name: getattr(args, f.name) for f in fields(Thresholds)})
    result = compare_images(*files, thresholds, args.metric)
    if args.verbose or (result.status and not args.quiet):
        print("\n".join(result.idiff_lines()))
    written = _compare_pictures(args, result)
    if max(f.subimages for f in files) > 1 and not args.quiet:
        print(f"Only compared the first subimage (of {files[0].subimages} and {files[1].subimages}, respectively)")
    if not args.quiet or result.status == FAILURE:
        print(VERDICTS[result.status], file=sys.stderr if args.quiet else sys.stdout)
    return result.status if written else FILE_ERROR


def _compare_pictures(args: argparse.Namespace, result: Comparison) -> bool:
    """Write idiff's -o difference image and our --diff heat map, as asked; a picture that cannot be written is
    said on stderr, the verdict is printed still, and the exit status is a file error's (False), not the
    verdict's: a CI job must not read a lost picture as "the images differ" or as a pass."""
    from pipeline.images.compare import diff_image, difference_image, write_difference_image
    from pipeline.images.files import ImageWriteError, write_image

    try:
        if args.difference and (result.max_error != 0 or not args.nonzero_only):
            write_difference_image(args.difference, result, difference_image(result, args.absolute, args.scale))
        if args.diff:
            write_image(args.diff, diff_image(result))
            if not args.quiet:
                print(f"diff image: {args.diff}")
    except ImageWriteError as exc:
        print(f"pipeline compare: {exc}", file=sys.stderr)
        return False
    return True


# idiff's thresholds, as `pipeline compare` takes them: name (a Thresholds field), type, default, metavar, help.
_IDIFF_THRESHOLDS = (
    ("fail", float, 1e-6, "VAL", "a pixel fails when a value differs by more"),
    ("failrelative", float, 0.0, "VAL", "...and by more than this relative difference, |a-b| / mean(|a|, |b|)"),
    ("failpercent", float, 0.0, "PERCENT", "allow this percentage of A's pixels to fail"),
    ("hardfail", float, float("inf"), "VAL", "fail if one value differs by more (past -allowfailures)"),
    ("allowfailures", int, 0, "N", "pass when at most N pixels fail, by any amount"),
    ("warn", float, 1e-6, "VAL", "a pixel warns when a value differs by more"),
    ("warnrelative", float, 0.0, "VAL", "...and by more than this relative difference"),
    ("warnpercent", float, 0.0, "PERCENT", "allow this percentage of A's pixels to warn"),
    ("hardwarn", float, float("inf"), "VAL", "warn if one value differs by more"),
)


def _debug(args: argparse.Namespace) -> int:
    from pipeline.debug.session import Debugger
    from pipeline.scene import render

    scene = _loaded_scene(args)
    frame = render(scene, args.time, trace=True)
    if args.script:
        Debugger(frame, stdin=io.StringIO(_script(args.script))).cmdloop()
    elif not sys.stdin.isatty():
        Debugger(frame, stdin=sys.stdin).cmdloop()
    else:
        Debugger(frame).cmdloop()
    return 0


def _script(path: str) -> str:
    """The debugger commands in the file at ``path``: UTF-8 text, or a named error (a binary file is not)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read the script: {exc.strerror}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: the script is not UTF-8 text (byte {exc.start} is {raw[exc.start]:#04x}); "
                         "it holds debugger commands, one a line") from None
    if "\0" in text:
        raise UsageError(f"{path}: the script holds a NUL byte (at {text.index(chr(0))}), so it is not text; "
                         "it holds debugger commands, one a line")
    return text


def _stages(args: argparse.Namespace) -> int:
    from pipeline.debug.pictures import write_stage_pictures
    from pipeline.scene import render

    scene = _loaded_scene(args)
    names = [o.name for o in scene.objects]
    if args.object is not None and args.object not in names:
        raise UsageError(f"--object: no object named {args.object!r}; the objects are {', '.join(names)}")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    frame = render(scene, args.time, trace=True)
    for path in write_stage_pictures(frame, scene, out, names.index(args.object) if args.object else 0):
        print(path)
    return 0


def _check(args: argparse.Namespace) -> int:
    from pipeline.debug.steps import check_draw
    from pipeline.scene import render

    frame = render(_loaded_scene(args), args.time, trace=True)
    found = 0
    for obj in frame.objects:
        findings = check_draw(obj.call, obj.trace)
        found += len(findings)
        for finding in findings:
            print(f"{obj.name}: {finding}")
    print(f"{found} finding{'s' if found != 1 else ''} in {len(frame.objects)} objects")
    return 1 if found else 0


def _info(args: argparse.Namespace) -> int:
    from pipeline.reference import describe, reference_context

    print(f"reference GL: {describe(reference_context(args.backend))}")
    big, reason = engine(pixels=BIG_DRAW_PIXELS)        # what a big draw runs on, and why
    if big == "numpy":
        print(f"engine: the NumPy stages ({reason})")
        return 0
    import numba

    small, _ = engine()
    which = ("every draw" if small == "compiled" else f"big draws (a {BIG_DRAW_PIXELS:,}-pixel framebuffer or "
             f"{BIG_DRAW_PRIMITIVES:,} primitives) and every draw once loaded, the NumPy stages for small ones")
    print(f"engine: compiled stages (Numba {numba.__version__}) for {which} ({reason}); traced draws run the "
          "NumPy stages")
    return 0


def _scene_arguments(command: argparse.ArgumentParser) -> None:
    """The scene file, --size and --time, which every command on a scene takes."""
    command.add_argument("scene", nargs="?", help="scene file (.toml); default: the bundled default scene")
    command.add_argument("--size", type=_size, metavar="WxH", help="image size, overriding [output]")
    command.add_argument("--time", type=float, metavar="T", help="animation time in seconds "
                         "(default: the scene's [animation] time, else 0)")


def _loaded_scene(args: argparse.Namespace):
    """The scene the arguments name, at the size they ask for."""
    from pipeline.scene import load_scene

    scene = load_scene(args.scene)
    return scene.resized(*args.size) if args.size else scene


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pipeline", description="An OpenGL-style pipeline in NumPy, "
                                     "checked against Mesa's llvmpipe.")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    commands = parser.add_subparsers(dest="command", required=True)

    render = commands.add_parser("render", help="render a scene file to a PNG",
                                 description="Render a scene file (the bundled default scene if none is given).")
    _scene_arguments(render)
    render.add_argument("-o", "--output", help="image to write (default: SCENE.png in this folder); "
                        "with --frames, OUT_0000.png and so on")
    render.add_argument("--backend", choices=["numpy", "gl"], default="numpy",
                        help="numpy: our pipeline (default); gl: the reference OpenGL (llvmpipe)")
    render.add_argument("--frames", type=_frames, metavar="A:B[:STEP]",
                        help="render frames A to B-1 (at the scene's fps) as a numbered sequence")
    render.add_argument("--gif", metavar="OUT.gif", help="with --frames: also write an animated GIF")
    render.add_argument("--depth", metavar="OUT.exr", help="also write the depth buffer (EXR keeps float32)")
    render.add_argument("--jobs", type=int, default=1, metavar="N", help="render frames in N processes")
    render.add_argument("--engine", choices=ENGINES, default=None,
                        help="our stages on NumPy, or their compiled twins (the same image); default: "
                        "PIPELINE_ENGINE, else auto (compiled where Numba is installed, for big draws)")
    render.set_defaults(run=_render)

    diff = commands.add_parser("diff", help="compare every stage of a scene's draws with llvmpipe",
                               description="Compare every stage of every object's draw with llvmpipe. Exit status "
                               "0 when every stage of every object is within its tolerance, 1 otherwise.")
    _scene_arguments(diff)
    diff.set_defaults(run=_diff)

    compare = commands.add_parser("compare", help="compare two images as OpenImageIO's idiff does",
                                  allow_abbrev=False, description="Compare image A with image B (the expected one) "
                                  "as OpenImageIO's idiff does, with its options (one dash or two) and exit status: "
                                  "0 pass, 1 warning, 2 failure, 4 file error. A value that starts with '-' and is "
                                  "not a plain number goes after '=': -fail=-1e-3.")
    compare.add_argument("a", help="image to check")
    compare.add_argument("b", help="expected image, or a folder holding one named as A")
    compare.add_argument("-v", dest="verbose", action="store_true", help="print the numbers on a pass too")
    compare.add_argument("-q", dest="quiet", action="store_true", help="print nothing but FAILURE (on stderr)")
    compare.add_argument("-a", dest="all_subimages", action="store_true", help="not offered: refused")
    for name, kind, default, metavar, text in _IDIFF_THRESHOLDS:
        compare.add_argument(f"-{name}", f"--{name}", type=kind, default=default, metavar=metavar,
                             help=f"{text} (default: {default:g})")
    compare.add_argument("-p", dest="perceptual", action="store_true", help="not offered: refused (see --metric)")
    compare.add_argument("-o", dest="difference", metavar="FILENAME", help="write the difference image, A - B")
    compare.add_argument("-od", "--od", dest="nonzero_only", action="store_true",
                         help="with -o: write it only if the images differ")
    compare.add_argument("-abs", "--abs", dest="absolute", action="store_true", help="with -o: write |A - B|")
    compare.add_argument("-scale", "--scale", type=float, default=1.0, metavar="FACTOR",
                         help="with -o: multiply the difference by FACTOR (default: 1)")
    compare.add_argument("--diff", metavar="OUT.png",
                         help="write a heat map of the differences over the expected image")
    compare.add_argument("--metric", choices=["rms", "flip"], default="rms",
                         help="per-pixel error: largest channel difference (rms, default) or NVIDIA's FLIP")
    compare.set_defaults(run=_compare)

    debug = commands.add_parser("debug", help="step through a scene's pipeline stages, vertices and pixels",
                                description="An interactive stage debugger over a traced render of the scene; "
                                "commands from --script FILE or standard input run the same way.")
    _scene_arguments(debug)
    debug.add_argument("--script", metavar="FILE", help="run the commands in FILE instead of a prompt")
    debug.set_defaults(run=_debug)

    stages = commands.add_parser("stages", help="a picture of each coordinate space, and an index.html",
                                 description="Write one picture per coordinate space (model, world, view, clip, "
                                 "NDC, window), drawn off-screen by pyvista, and an index.html showing them in "
                                 "pipeline order with the matrices between them.")
    _scene_arguments(stages)
    stages.add_argument("-o", "--output", default="stages", help="folder to write into (default: stages)")
    stages.add_argument("--object", help="the object shown in model space (default: the first)")
    stages.set_defaults(run=_stages)

    check = commands.add_parser("check", help="find undefined behaviour in every object's shaders over a frame",
                                description="Run every object's vertex and fragment shaders over the frame and report "
                                "undefined behaviour (integer division by zero, shifts out of range, indices out of "
                                "range, sqrt of a negative number...) and NaN or infinity made from finite values, "
                                "per GLSL line. Exit status 0 when clean, 1 when something was found, 2 on error.")
    _scene_arguments(check)
    check.set_defaults(run=_check)

    info = commands.add_parser("info", help="show the reference OpenGL this machine provides")
    info.add_argument("--backend", choices=["osmesa", "egl"], default=None,
                      help="force a backend (default: OSMesa if present, else EGL)")
    info.set_defaults(run=_info)
    for command in commands.choices.values():      # --debug after the command too (pipeline render --debug)
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pipeline`` console script and of ``python -m pipeline``."""
    args = _parser().parse_args(argv)
    if getattr(args, "gif", None) and getattr(args, "frames", None) is None:
        _parser().error("--gif needs --frames")
    if getattr(args, "jobs", 1) < 1:
        _parser().error(f"--jobs must be at least 1, got {args.jobs}")
    failed = EXIT_FILE_ERROR if args.command == "compare" else EXIT_USER_ERROR    # compare's 2 is "they differ"
    try:
        with _terminated_as_interrupt():
            return args.run(args)
    except BrokenPipeError:           # the reader left (pipeline render --frames ... | head): quietly, as cat does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())      # no second error at exit's flush
        return 141
    except (PipelineError, OSError) as exc:
        if args.debug:
            raise
        print(f"pipeline {args.command}: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR if isinstance(exc, UsageError) else failed      # a usage error as argparse's
    except KeyboardInterrupt:
        print(f"pipeline {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        if args.debug:
            raise
        print(f"pipeline {args.command}: out of memory", file=sys.stderr)
        return failed
    except Exception as exc:          # a bug of ours, not the input's: one line still, the traceback with --debug
        if args.debug:
            raise
        print(f"pipeline {args.command}: internal error ({type(exc).__name__}: {str(exc)[:200]}); "
              "this is a bug: --debug shows the traceback to report", file=sys.stderr)
        return failed


@contextlib.contextmanager
def _terminated_as_interrupt() -> Iterator[None]:
    """SIGTERM (a CI job's timeout, kill) raises KeyboardInterrupt as Ctrl-C does, so that a write in progress
    removes its temporary file; the handler before is put back after (main may run inside a test)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    before = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


if __name__ == "__main__":
    sys.exit(main())
