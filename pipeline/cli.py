"""The ``pipeline`` command line: ``render``, ``diff``, ``debug``, ``serve``, ``compare`` and ``info``.

A user's mistake (a bad scene, a missing file, an unwritable output) is
one line on stderr and exit status 2 (4 for ``compare``, whose 2 is a failed
comparison), with nothing written; ``--debug`` shows the traceback as well.
A bug of ours is one line too, saying so.
"""

from __future__ import annotations

import argparse
import contextlib
import io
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
from pipeline.gl.threads import threads

if TYPE_CHECKING:
    from pipeline.cluster.frames import FrameJob
    from pipeline.images.compare import Comparison
    from pipeline.scene import Scene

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


def _render(args: argparse.Namespace) -> int:
    """Render the still or each frame (on this machine or a cluster, whole or in tiles) and write its files."""
    from pipeline.cluster.frames import FrameJob
    from pipeline.cluster.tiles import parse_grid, tile_grid

    scene = _loaded_scene(args)
    output = Path(args.output or (Path(args.scene).stem if args.scene else "default") + ".png")
    depth, gif = (Path(args.depth) if args.depth else None), (Path(args.gif) if args.gif else None)
    _check_outputs(output, depth, gif, args.frames)
    frames: Sequence[int | None] = [None] if args.frames is None else args.frames     # a range: never listed whole
    tiles = tile_grid(scene.size, *parse_grid(args.tiles)) if args.tiles else [None]
    # Frames go out a batch at a time, so that --frames 0:1000000000 starts at once and memory stays bounded.
    batch = max(64, 8 * max(args.jobs, 1))
    images: dict[int | None, object] = {}
    failed = 0
    with _cluster(args) as client:
        for start in range(0, len(frames), batch):
            part = frames[start:start + batch]
            files = {f: (output, depth) if f is None else (_numbered(output, f), depth and _numbered(depth, f))
                     for f in part}
            skipped = {f for f in part if args.resume and _complete(files[f], scene.size)}
            jobs = [FrameJob(f, args.time if f is None else scene.frame_time(f), args.backend, args.engine,
                             depth is not None, tile) for f in part if f not in skipped for tile in tiles]
            kept, bad = _render_jobs(scene, jobs, args, files, len(tiles), client)
            images.update(kept)
            failed += len(bad)
    if failed:
        if args.frames is not None:
            print(f"pipeline render: {failed} of {len(frames)} frames failed; the others were written",
                  file=sys.stderr)
        return EXIT_USER_ERROR
    if gif is not None:
        from pipeline.images.files import read_image, write_frames

        write_frames(gif, [images[f] if f in images else read_image(_numbered(output, f)) for f in frames],
                     fps=scene.spec.animation.fps)
        print(gif)
    return 0


def _render_jobs(scene: Scene, jobs: list[FrameJob], args: argparse.Namespace,
                 files: dict[int | None, tuple[Path, Path | None]], tiles: int,
                 client: object | None) -> tuple[dict, set]:
    """Run the jobs where the arguments say (``client``: on its cluster) and write each frame's files as it
    completes (its last tile, with tiles), printing their names then; returns the colour images kept for a
    GIF and the frames that failed, each said on stderr."""
    from tqdm import tqdm

    from pipeline.cluster.frames import Assembly, rendered
    from pipeline.images.files import write_image
    from pipeline.scene.frame import target_path

    images, failed, assembly = {}, set(), Assembly(scene.size, tiles)
    bar = dict(total=len(jobs), unit="tile" if tiles > 1 else "frame", leave=False,
               disable=len(jobs) < 2 or not sys.stderr.isatty())
    for job, pixels in tqdm(rendered(scene, jobs, args.jobs, client), **bar):
        if isinstance(pixels, PipelineError) or job.frame in failed:
            if job.frame not in failed:
                failed.add(job.frame)
                where = "" if job.frame is None else f"frame {job.frame}: "
                print(f"pipeline render: {where}{pixels}", file=sys.stderr)
            continue
        pixels = assembly.add(job, pixels)
        if pixels is None:          # more tiles of this frame to come
            continue
        path, depth_path = files[job.frame]
        write_image(path, pixels.color)
        written = [path]
        if depth_path is not None:
            written.append(write_image(depth_path, pixels.depth))
        written += [write_image(target_path(path, i), t) for i, t in enumerate(pixels.targets, start=1)]
        tqdm.write(" ".join(str(p) for p in written), file=sys.stdout)   # as written
        sys.stdout.flush()
        if args.gif:
            images[job.frame] = pixels.color
    return images, failed


def _complete(files: tuple[Path, Path | None], size: tuple[int, int]) -> bool:
    """--resume: whether a frame's files are there whole: each reads to the end, at the frame's size."""
    from pipeline.images.files import read_image

    try:
        return all(read_image(p).shape[1::-1] == size for p in files if p is not None)
    except PipelineError:
        return False


def _cluster(args: argparse.Namespace):
    """A Client of the cluster ``--cluster`` names (its dashboard's address said on stderr), or None."""
    import contextlib

    if not getattr(args, "cluster", None):
        return contextlib.nullcontext()
    from pipeline.cluster.connect import connect, dashboard

    @contextlib.contextmanager
    def connected():
        with connect(args.cluster) as client:
            link = dashboard(client)
            if link:
                print(f"dashboard: {link}", file=sys.stderr, flush=True)
            yield client

    return connected()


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
    if os.path.isdir(args.a) and os.path.isdir(args.b):
        return _compare_folders(args)
    if args.cluster:
        raise UsageError("--cluster compares two folders of images; two files are compared here")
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


def _compare_folders(args: argparse.Namespace) -> int:
    """Two folders pair by pair: a line per pair (idiff's numbers too with -v, only the failures with -q), the
    heat maps of the failures into the --diff folder, a summary; the exit status is the worst pair's."""
    from dataclasses import fields

    from pipeline.cluster.suite import compared, image_pairs
    from pipeline.images.compare import FAILURE, Thresholds
    from pipeline.images.files import write_image

    if args.difference:
        raise UsageError("-o writes one difference image; with two folders, --diff DIR writes the heat map of "
                         "each failing pair into DIR")
    diffs = Path(args.diff) if args.diff else None
    if diffs is not None and not diffs.is_dir():
        raise UsageError(f"--diff: {str(diffs)!r} is not a folder (with two folders it names one for the heat maps)")
    thresholds = Thresholds(**{f.name: getattr(args, f.name) for f in fields(Thresholds)})
    pairs = image_pairs(args.a, args.b)
    if not pairs:
        raise UsageError(f"no image files in {args.a!r} or {args.b!r}")
    if not args.quiet:
        print(f'Comparing "{args.a}" and "{args.b}": {len(pairs)} images', flush=True)
    counts = dict.fromkeys(["PASS", "WARNING", "FAILURE", "ERROR"], 0)
    worst = 0
    with _cluster(args) as client:
        for r in compared(pairs, thresholds, args.metric, diffs is not None, client):
            counts[r.verdict] += 1
            worst = max(worst, r.status)
            if args.quiet and r.status < FAILURE:
                continue
            note = r.error or (f"max error {r.max_error:g}, {r.failing} pixels over {thresholds.fail:g}"
                               if r.status else "")
            if r.diff is not None:
                picture = write_image(diffs / Path(r.name).with_suffix(".png").as_posix().replace("/", "_"), r.diff)
                note += f"; diff: {picture}"
            print(f"{r.verdict:<8} {r.name}  {note}".rstrip(), flush=True)
            if args.verbose:
                print("\n".join(r.lines))
    print(", ".join(f"{n} {v}" for v, n in counts.items()), file=sys.stderr if args.quiet else sys.stdout)
    return worst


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


def _serve(args: argparse.Namespace) -> int:
    from pipeline.scene import render
    from pipeline.serve.server import Served

    frame = render(_loaded_scene(args), args.time, trace=True)
    served = Served(frame, args.host, args.port)
    print(f"pipeline serve: the frame debugger of {frame.scene.file} is at\n    {served.url}\n"
          "(Ctrl-C stops it)", flush=True)
    if args.open:
        import webbrowser

        webbrowser.open(served.url)
    served.run()
    return 0


def _check(args: argparse.Namespace) -> int:
    from pipeline.debug.steps import check_draw
    from pipeline.scene import render

    frame = render(_loaded_scene(args), args.time, trace=True)
    found = 0
    for obj in frame.objects:
        findings = check_draw(obj.call, obj.trace)
        found += len(findings) + len(obj.call.program.unwritten)
        for message in obj.call.program.unwritten.values():      # linked, as GL links it, but undefined
            print(f"{obj.name}: {message}")
        for finding in findings:
            print(f"{obj.name}: {finding}")
    print(f"{found} finding{'s' if found != 1 else ''} in {len(frame.objects)} objects")
    return 1 if found else 0


def _info(args: argparse.Namespace) -> int:
    from pipeline.reference import describe, reference_context

    print(f"reference GL: {describe(reference_context(args.backend))}")
    count, why = threads()
    print(f"threads: {count} ({why}), the calling thread included, for an untraced draw")
    big, reason = engine(pixels=BIG_DRAW_PIXELS)        # what a big draw runs on, and why
    if big == "numpy":
        print(f"engine: the NumPy stages ({reason})")
        print("shaders: the executor")
        return 0
    import numba

    small, _ = engine()
    which = ("every draw" if small == "compiled" else f"big draws (a {BIG_DRAW_PIXELS:,}-pixel framebuffer or "
             f"{BIG_DRAW_PRIMITIVES:,} primitives) and every draw once loaded, the NumPy stages for small ones")
    print(f"engine: compiled stages (Numba {numba.__version__}) for {which} ({reason}); traced draws run the "
          "NumPy stages unless they name the compiled engine; untraced filled triangles whose fragment shader "
          "takes no derivatives run rasterisation to the writes fused, by screen bands")
    print(_shader_engines())
    return 0


def _shader_engines() -> str:
    """Which bundled shaders run as native kernels on the compiled engine, and why the others do not."""
    from pipeline.data import shader_path
    from pipeline.glsl import compile_shader

    compiled, fallback = [], []
    for path in sorted(shader_path("better.vert").parent.glob("*.*[tg]")):
        shader = compile_shader(path, "vertex" if path.suffix == ".vert" else "fragment")
        if shader.engine == "compiled":
            compiled.append(path.name)
        else:
            fallback.append(f"{path.name} ({shader.engine_reason})")
    asked = os.environ.get("PIPELINE_SHADER_ENGINE", "auto")
    when = {"auto": "for big draws", "compiled": "for every draw (PIPELINE_SHADER_ENGINE=compiled)",
            "numpy": "never (PIPELINE_SHADER_ENGINE=numpy)"}.get(asked, f"(PIPELINE_SHADER_ENGINE={asked!r}?)")
    return (f"shaders: native kernels on the compiled engine {when}, per shader (Shader.engine says which and why); "
            f"bundled: {', '.join(compiled) or 'none'}; on the executor: {', '.join(fallback) or 'none'}")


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
    render.add_argument("--cluster", metavar="ADDRESS", help="render on a Dask cluster: a scheduler's address "
                        "(tcp://host:8786), or local[:N] for N worker processes on this machine")
    render.add_argument("--tiles", metavar="RxC", help="render each frame as R x C tiles (a worker's memory is the "
                        "tile's), pasted into one image")
    render.add_argument("--resume", action="store_true", help="skip the frames whose files are already there whole")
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
    compare.add_argument("--cluster", metavar="ADDRESS", help="with two folders: compare the pairs on a Dask "
                         "cluster (tcp://host:8786, or local[:N])")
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

    serve = commands.add_parser("serve", help="the frame debugger as a local web page",
                                description="Serve a traced render of the scene as a web page: the stages and their "
                                "records, the framebuffer with each pixel's history, the coordinate spaces in 3D and "
                                "the GLSL stepper. It listens on 127.0.0.1 only unless --host is given, and answers "
                                "only requests carrying the token in the address it prints.")
    _scene_arguments(serve)
    serve.add_argument("--port", type=int, default=8765, metavar="P", help="port to listen on (default: 8765; "
                       "0: any free one)")
    serve.add_argument("--host", default="127.0.0.1", metavar="H",
                       help="address to listen on (default: 127.0.0.1, this machine only)")
    serve.add_argument("--open", action="store_true", help="open the page in the default web browser")
    serve.set_defaults(run=_serve)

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
    if getattr(args, "cluster", None) and getattr(args, "jobs", 1) > 1:
        _parser().error("--jobs is for this machine's processes; with --cluster the cluster's workers render")
    failed = EXIT_FILE_ERROR if args.command == "compare" else EXIT_USER_ERROR    # compare's 2 is "they differ"
    try:
        with _terminated_as_interrupt(), _warnings_as_lines(args.command, args.debug):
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
def _warnings_as_lines(command: str, debug: bool) -> Iterator[None]:
    """A warning prints as one line, ``pipeline render: warning: ...``, as errors do: the file and line Python
    would name are the console script's, which tells a user nothing (with --debug, Python's own form)."""
    import warnings

    with warnings.catch_warnings():
        if not debug:
            warnings.showwarning = lambda message, *_: print(f"pipeline {command}: warning: {message}",
                                                             file=sys.stderr)
        yield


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
