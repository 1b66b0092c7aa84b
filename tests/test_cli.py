"""The command line as a user runs it: pipeline render, diff and info."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from image_checks import compare, covered

from pipeline.cli import main
from pipeline.images.files import read_image
from pipeline.scene import load_scene, render

ROOT = Path(__file__).resolve().parents[1]


def test_info_names_llvmpipe(capsys):
    assert main(["info"]) == 0
    assert "llvmpipe" in capsys.readouterr().out


NO_GL = """
import ctypes, sys
import moderngl
real = ctypes.CDLL
def missing(name, *args, **kwargs):
    if "OSMesa" in str(name) or "EGL" in str(name):
        raise OSError(f"{name}: cannot open shared object file: No such file or directory")
    return real(name, *args, **kwargs)
def no_egl(*args, **kwargs):
    raise Exception("libEGL.so.1: cannot open shared object file")
ctypes.CDLL, moderngl.create_context = missing, no_egl
from pipeline.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_info_without_osmesa_or_egl_says_so_in_one_line():
    proc = subprocess.run([sys.executable, "-c", NO_GL, "info"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("pipeline info: EGL context creation failed: libEGL.so.1")


def test_readme_render_command_writes_the_default_scene_as_llvmpipe_draws_it(tmp_path):
    out = tmp_path / "default.png"
    proc = subprocess.run([sys.executable, "-m", "pipeline", "render", "scenes/default.toml", "-o", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(out)
    image = read_image(out)
    scene = load_scene(ROOT / "scenes" / "default.toml")
    assert image.shape == (scene.size[1], scene.size[0], 4) and image.dtype == np.uint8
    assert covered(image, scene.background).mean() > 0.3
    gl = render(scene, backend="gl").image()
    assert np.array_equal(covered(image, scene.background), covered(gl, scene.background))
    assert compare(image, gl, fail=1.0 / 255 + 1e-6).nfail == 0


def test_no_scene_renders_the_bundled_default_to_default_png(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["render", "--size", "64x48"]) == 0
    assert read_image(tmp_path / "default.png").shape == (48, 64, 4)


def test_gl_backend_size_and_depth_image(tmp_path, capsys):
    out, depth = tmp_path / "gl.png", tmp_path / "depth.exr"
    assert main(["render", str(ROOT / "scenes" / "default.toml"), "--backend", "gl", "--size", "80x60",
                 "-o", str(out), "--depth", str(depth)]) == 0
    d = read_image(depth)
    assert d.shape == (60, 80, 1) and d.dtype == np.float32
    expected = render(ROOT / "scenes" / "default.toml", backend="gl", size=(80, 60)).framebuffer
    np.testing.assert_array_equal(d[..., 0], expected.depth[::-1])
    np.testing.assert_array_equal(read_image(out), expected.image())


def test_render_targets_after_the_picture_are_written_as_exr(tmp_path, capsys):
    """The G-buffer scene's float targets (world positions, normals) beside the picture, whole and as tiles."""
    for extra in ([], ["--tiles", "2x2"]):
        out = tmp_path / f"g{len(extra)}.png"
        assert main(["render", str(ROOT / "scenes" / "gbuffer.toml"), "--size", "48x36", "-o", str(out), *extra]) == 0
        expected = render(ROOT / "scenes" / "gbuffer.toml", size=(48, 36)).framebuffer
        written = capsys.readouterr().out.split()
        for i in (1, 2):
            target = tmp_path / f"{out.stem}.target{i}.exr"
            assert str(target) in written
            pixels = read_image(target)
            assert pixels.shape == (36, 48, 4) and pixels.dtype == np.float32
            np.testing.assert_array_equal(pixels, expected.attachments[i][::-1])
        assert np.abs(read_image(tmp_path / f"{out.stem}.target2.exr")[..., :3]).max() <= 1.0   # unit normals


def _subimages(path: Path) -> int:
    inp = oiio.ImageInput.open(str(path))
    n = 0
    while inp.seek_subimage(n, 0):
        n += 1
    inp.close()
    return n


def test_frames_make_a_numbered_sequence_and_a_gif_the_same_with_several_jobs(tmp_path, capsys):
    scene = str(ROOT / "scenes" / "scene_graph.toml")
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    assert main(["render", scene, "--size", "64x48", "--frames", "0:24:8", "-o", str(one / "car.png"),
                 "--gif", str(one / "car.gif")]) == 0
    assert sorted(p.name for p in one.iterdir()) == ["car.gif", "car_0000.png", "car_0008.png", "car_0016.png"]
    assert _subimages(one / "car.gif") == 3
    assert main(["render", scene, "--size", "64x48", "--frames", "0:24:8", "-o", str(two / "car.png"),
                 "--jobs", "2"]) == 0
    for frame in (0, 8, 16):
        np.testing.assert_array_equal(read_image(one / f"car_{frame:04d}.png"), read_image(two / f"car_{frame:04d}.png"))
    assert not np.array_equal(read_image(one / "car_0000.png"), read_image(one / "car_0016.png"))
    expected = render(scene, load_scene(scene).frame_time(8), size=(64, 48)).image()
    np.testing.assert_array_equal(read_image(one / "car_0008.png"), expected)


def test_bad_arguments_exit_2(tmp_path, capsys):
    for argv in (["render", "--size", "big"], ["render", "--frames", "5:2"], ["render", "--gif", "x.gif"],
                 ["render", "--jobs", "0"], ["render", "--backend", "vulkan"]):
        try:
            code = main(argv)
        except SystemExit as exc:     # argparse's own usage errors
            code = exc.code
        assert code == 2, argv
    assert not list(tmp_path.iterdir())


def test_diff_prints_each_objects_stages(capsys):
    assert main(["diff", str(ROOT / "scenes" / "translation.toml"), "--size", "64x48"]) == 0
    out = capsys.readouterr().out
    assert out.count("diff against llvmpipe") == 6
    assert "world coordinates" in out and "view coordinates" in out and "coverage" in out


def test_info_says_which_engine_runs_and_why(capsys, monkeypatch):
    monkeypatch.setenv("PIPELINE_ENGINE", "numpy")
    assert main(["info"]) == 0
    assert "engine: the NumPy stages (asked for (PIPELINE_ENGINE=numpy))" in capsys.readouterr().out
    monkeypatch.delenv("PIPELINE_ENGINE")
    monkeypatch.setattr("pipeline.gl.compiled.available", lambda: False)
    assert main(["info"]) == 0
    assert "engine: the NumPy stages (Numba is not installed)" in capsys.readouterr().out


def test_info_says_how_many_threads_a_draw_works_in_and_why(capsys, monkeypatch):
    monkeypatch.delenv("PIPELINE_THREADS", raising=False)
    assert main(["info"]) == 0
    cores = len(os.sched_getaffinity(0))
    assert f"threads: {cores} (the cores this process may use)" in capsys.readouterr().out
    monkeypatch.setenv("PIPELINE_THREADS", "3")
    assert main(["info"]) == 0
    assert "threads: 3 (PIPELINE_THREADS=3)" in capsys.readouterr().out
    monkeypatch.setenv("PIPELINE_THREADS", "many")
    assert main(["info"]) == 2
    assert "PIPELINE_THREADS must be a whole number of threads, 1 or more, got 'many'" in capsys.readouterr().err
    monkeypatch.setenv("PIPELINE_THREADS", "1")                   # the least there is: every task on the caller
    assert main(["info"]) == 0
    assert "threads: 1 (PIPELINE_THREADS=1)" in capsys.readouterr().out


def test_info_on_a_system_that_keeps_no_cpu_affinity_counts_every_core(capsys, monkeypatch):
    monkeypatch.delenv("PIPELINE_THREADS", raising=False)
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)          # as on macOS and Windows
    assert main(["info"]) == 0
    assert f"threads: {os.cpu_count()} (the cores this process may use)" in capsys.readouterr().out


def test_info_on_a_system_that_cannot_count_its_cores_says_one_thread(capsys, monkeypatch):
    monkeypatch.delenv("PIPELINE_THREADS", raising=False)
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: None)                    # "None if undetermined" (Python's docs)
    assert main(["info"]) == 0
    assert "threads: 1 (the cores this process may use)" in capsys.readouterr().out


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
                    reason="needs a process that may run on two cores or more")
def test_info_of_a_process_pinned_to_one_core_says_one_thread(capsys, monkeypatch):
    """The count follows the CPU affinity (taskset, a container's cpuset), not the machine's cores."""
    monkeypatch.delenv("PIPELINE_THREADS", raising=False)
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(allowed)})
    try:
        assert main(["info"]) == 0
    finally:
        os.sched_setaffinity(0, allowed)
    assert "threads: 1 (the cores this process may use)" in capsys.readouterr().out


def test_render_on_either_engine_writes_the_same_image(tmp_path):
    paths = [tmp_path / f"{engine}.png" for engine in ("numpy", "compiled")]
    for path in paths:
        assert main(["render", "--size", "96x72", "--engine", path.stem, "-o", str(path)]) == 0
    assert np.array_equal(read_image(paths[0]), read_image(paths[1]))


def test_debug_flag_is_taken_after_the_command_too(tmp_path):
    """--debug before or after the command shows the traceback of an error; without it, one line."""
    missing = str(tmp_path / "missing.toml")
    for argv in (["--debug", "render", missing], ["render", missing, "--debug"]):
        proc = subprocess.run([sys.executable, "-m", "pipeline", *argv], cwd=tmp_path, capture_output=True, text=True)
        assert proc.returncode != 0 and "Traceback" in proc.stderr, argv
    proc = subprocess.run([sys.executable, "-m", "pipeline", "render", missing], cwd=tmp_path, capture_output=True,
                          text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(proc.stderr.splitlines()) == 1


SMALL = "[output]\nwidth = 16\nheight = 12\n[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = 'cube'\n"


@pytest.mark.parametrize("outputs, words", [
    (["--depth", "no/depth.exr"], ["no/depth.exr", "does not exist"]),
    (["--depth", "/dev/null"], ["/dev/null", "not a regular file"]),
    (["--depth", "out.png"], ["-o and --depth name the same file"]),
    (["--frames", "0:2", "--gif", "anim.png"], ["anim.png", "hold one image", "use .gif"]),
    (["--frames", "0:2", "--gif", "no/anim.gif"], ["no/anim.gif", "does not exist"]),
    (["--frames", "0:2", "--gif", "out_0000.png"], ["-o and --gif name the same file"]),
    (["--frames", "0:2", "--depth", "d.nosuchformat"], ["d_0000.nosuchformat", "no writer"]),
])
def test_every_output_is_checked_before_the_first_is_written(tmp_path, capsys, monkeypatch, outputs, words):
    """An unwritable second output fails the command before the first is written: exit 2, one line, no file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_text(SMALL)
    assert main(["render", "scene.toml", "-o", "out.png", *outputs]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_frames_are_made_as_they_are_rendered(tmp_path, capsys, monkeypatch):
    """--frames 0:1000000000 starts rendering at once (a list of its jobs took a minute and 3 GB), and the
    frames written so far are printed as they are written; Ctrl-C stops it with status 130."""
    import time

    import pipeline.cluster.frames as frames

    real, done = frames.render_job, []

    def two_then_interrupt(scene, job):
        if len(done) == 2:
            raise KeyboardInterrupt
        done.append(job.frame)
        return real(scene, job)

    monkeypatch.setattr(frames, "render_job", two_then_interrupt)
    (tmp_path / "scene.toml").write_text(SMALL)
    start = time.perf_counter()
    assert main(["render", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "f.png"), "--frames", "0:1000000000"]) == 130
    assert time.perf_counter() - start < 10 and done == [0, 1]
    captured = capsys.readouterr()
    assert captured.out.split() == [str(tmp_path / "f_0000.png"), str(tmp_path / "f_0001.png")]
    assert captured.err.strip() == "pipeline render: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f_0000.png", "f_0001.png", "scene.toml"]


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path, capsys, monkeypatch):
    """A CI job's timeout (SIGTERM) is taken as Ctrl-C: the write in progress removes its temporary file."""
    import os
    import signal

    import pipeline.images.files as files

    def killed(tmp, *args):
        Path(tmp).write_bytes(b"half an image")
        os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(files, "_write", killed)
    (tmp_path / "scene.toml").write_text(SMALL)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["render", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "out.png")]) == 130
    assert signal.getsignal(signal.SIGTERM) is before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


@pytest.mark.parametrize("content", [bytes(range(256)), b"objects\n\xff\xfe\n", b"objects\n\0\n"],
                         ids=["binary", "latin-1", "nul"])
def test_a_binary_debugger_script_is_a_named_error(tmp_path, capsys, content):
    (tmp_path / "scene.toml").write_text(SMALL)
    (tmp_path / "script").write_bytes(content)
    assert main(["debug", str(tmp_path / "scene.toml"), "--script", str(tmp_path / "script")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"pipeline debug: {tmp_path / 'script'}: the script "), err


def test_a_bug_is_one_line_too_and_debug_shows_it(tmp_path, capsys, monkeypatch):
    """No traceback escapes to a user, even from a bug of ours; --debug raises it for the report."""
    def broken(*args, **kwargs):
        raise TypeError("unsupported operand type(s) for +: 'int' and 'str'")

    monkeypatch.setattr("pipeline.scene.load_scene", broken)
    assert main(["render", "-o", str(tmp_path / "out.png")]) == 2
    err = capsys.readouterr().err
    assert err == ("pipeline render: internal error (TypeError: unsupported operand type(s) for +: 'int' and 'str'); "
                   "this is a bug: --debug shows the traceback to report\n")
    with pytest.raises(TypeError):
        main(["render", "-o", str(tmp_path / "out.png"), "--debug"])
    monkeypatch.setattr("pipeline.images.files.read_image_file", broken)
    assert main(["compare", "a.png", "b.png"]) == 4          # compare's error status: its 2 is "they differ"
    assert not list(tmp_path.iterdir())


def test_a_warning_is_one_line_naming_the_command_not_the_console_script(tmp_path):
    """A scene whose fragment shader reads an input no stage writes renders (GL links it), and says so in one
    line: Python's own form names the console script's file and line and prints its source line."""
    (tmp_path / "reads.frag").write_text("#version 330 core\nin vec3 v_nothing;\nout vec4 color;\n"
                                         "void main() { color = vec4(v_nothing + 0.5, 1.0); }\n")
    (tmp_path / "s.toml").write_text('[output]\nwidth = 16\nheight = 16\n[camera]\neye = [0, 0, 3]\n'
                                     'target = [0, 0, 0]\nup = [0, 1, 0]\n'
                                     'perspective = { fovy = 40, near = 0.1, far = 50 }\n'
                                     '[[objects]]\nmesh = "cube"\nfragment_shader = "reads.frag"\n')
    out = tmp_path / "o.png"
    proc = subprocess.run([sys.executable, "-m", "pipeline", "render", str(tmp_path / "s.toml"), "-o", str(out)],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0 and out.exists()
    assert proc.stderr.startswith(f"pipeline render: warning: {tmp_path / 'reads.frag'}: input 'v_nothing' (vec3) "
                                  "is written by no stage") and proc.stderr.count("\n") == 1, proc.stderr
    debug = subprocess.run([sys.executable, "-m", "pipeline", "render", "--debug", str(tmp_path / "s.toml"), "-o",
                            str(out)], cwd=tmp_path, capture_output=True, text=True)
    assert "UnwrittenInputWarning: " in debug.stderr and "pipeline render: warning" not in debug.stderr
