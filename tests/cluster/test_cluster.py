"""Frames, tiles and regression suites on a Dask cluster: one LocalCluster of 2 worker processes for the module,
bound to 127.0.0.1, each result checked against the same work done in one plain process."""

import multiprocessing
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import pipeline.cli as cli
from pipeline.cli import main
from pipeline.cluster import connect
from pipeline.cluster.bundle import SceneBundle
from pipeline.cluster.frames import FrameJob, bundled_job, render_job, rendered
from pipeline.cluster.tiles import paste, tile_grid
from pipeline.data import scene_path
from pipeline.errors import InputError, PipelineError, SceneError
from pipeline.images import files as image_files
from pipeline.images.files import read_image, write_image
from pipeline.scene import load_scene, render

distributed = pytest.importorskip("distributed")

ANIMATION = str(scene_path("scene_graph.toml"))
SIZE = ["--size", "64x48"]


@pytest.fixture(scope="module")
def client():
    """The LocalCluster that `--cluster local:2` starts: 2 worker processes of one thread, on 127.0.0.1."""
    with connect.connect("local:2") as c:
        yield c


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """Frames 0 to 5 of the animation rendered in this process, with their depth: what every other way must give."""
    out = tmp_path_factory.mktemp("plain")
    assert main(["render", ANIMATION, *SIZE, "--frames", "0:6", "-o", str(out / "f.png"),
                 "--depth", str(out / "d.exr")]) == 0
    return out


def files(folder):
    """Every file of a folder: a PNG's bytes, an EXR's values (its header holds the time it was written)."""
    return {p.name: read_image(p).tobytes() if p.suffix == ".exr" else p.read_bytes()
            for p in sorted(Path(folder).iterdir())}


def test_frames_on_the_cluster_are_the_plain_runs_files(client, plain, tmp_path, capsys):
    capsys.readouterr()
    assert main(["render", ANIMATION, *SIZE, "--frames", "0:6", "-o", str(tmp_path / "f.png"),
                 "--depth", str(tmp_path / "d.exr"), "--cluster", client.scheduler.address]) == 0
    out, err = capsys.readouterr()
    assert files(tmp_path) == files(plain)          # colour and depth, bit for bit; no temporary file left
    lines = sorted(line.split() for line in out.splitlines())       # as each frame completes, in any order
    assert lines == [[str(tmp_path / f"f_{f:04d}.png"), str(tmp_path / f"d_{f:04d}.exr")] for f in range(6)]
    assert f"dashboard: {client.dashboard_link}" in err


def test_the_scene_and_the_files_it_names_travel_with_the_tasks(client, tmp_path):
    """A scene with a mesh file, its own shader and a texture in a folder beside it, loaded on the workers from
    the bundle after the folder is gone: the image is the one this process renders."""
    scene_dir, textures = tmp_path / "scene", tmp_path / "textures"
    scene_dir.mkdir()
    textures.mkdir()
    shutil.copy(scene_path("uv_grid.png"), textures / "grid.png")
    shutil.copy(Path(cli.__file__).parents[1] / "shaders" / "textured.frag", scene_dir / "mine.frag")
    (scene_dir / "quad.obj").write_text("v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                        "vn 0 1 0\nf 1/1/1 4/4/1 3/3/1\nf 1/1/1 3/3/1 2/2/1\n")
    (scene_dir / "s.toml").write_text(
        '[camera]\neye = [0.5, 2.0, 2.5]\ntarget = [0.0, 0.0, 0.0]\n'
        '[[objects]]\nmesh = "quad.obj"\nfragment_shader = "mine.frag"\n'
        'uniforms = { tex = "../textures/grid.png", uv_scale = [2.0, 2.0] }\n')
    scene = load_scene(scene_dir / "s.toml").resized(48, 40)
    bundle = SceneBundle.of(scene)
    assert sorted(bundle.files) == ["scene/mine.frag", "scene/quad.obj", "scene/s.toml", "textures/grid.png"]
    expected = render_job(scene, FrameJob(None, 0.0)).color
    shutil.rmtree(tmp_path)
    got = client.submit(bundled_job, bundle, FrameJob(None, 0.0), pure=False).result()
    assert np.array_equal(got.color, expected)


def test_an_absolute_path_in_the_scene_is_refused_for_a_cluster(tmp_path):
    shutil.copy(scene_path("uv_grid.png"), tmp_path / "grid.png")
    (tmp_path / "s.toml").write_text(f'[camera]\neye = [0, 1, 3]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "cube"\nfragment_shader = "textured.frag"\n'
                                     f'uniforms = {{ tex = "{tmp_path / "grid.png"}" }}\n')
    with pytest.raises(SceneError, match=r"objects\[0\]\.uniforms\.tex: .* is an absolute path"):
        SceneBundle.of(load_scene(tmp_path / "s.toml"))
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    mesh = tmp_path / "quad.obj"
    (tmp_path / "m.toml").write_text(f'[camera]\neye = [0, 1, 3]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "{mesh}"\n')
    with pytest.raises(SceneError) as error:
        SceneBundle.of(load_scene(tmp_path / "m.toml"))
    assert str(error.value) == (f"{tmp_path / 'm.toml'}: objects[0].mesh: {str(mesh)!r} is an absolute path, which a "
                                "cluster's workers do not have; give it relative to the scene file, which travels with "
                                "the files it names")


def test_a_frame_that_fails_by_its_input_fails_once_with_its_error_and_the_others_finish(client):
    scene = load_scene(ANIMATION).resized(32, 24)
    jobs = [FrameJob(0, 0.0), FrameJob(1, float("nan")), FrameJob(2, 0.1)]
    since = time.time()
    got = dict(rendered(scene, jobs, client=client))
    assert isinstance(got[jobs[1]], InputError) and str(got[jobs[1]]) == "time must be finite, got nan"
    for job in (jobs[0], jobs[2]):
        assert np.array_equal(got[job].color, render_job(scene, job).color)
    runs = client.run_on_scheduler(lambda dask_scheduler: [t[1:3] for t in dask_scheduler.transition_log
                                                            if str(t[0]).startswith("render-frame-1-")
                                                            and t[-1] > since])
    assert runs.count(("waiting", "processing")) + runs.count(("queued", "processing")) == 1   # not retried


def test_a_failing_still_is_one_line_and_exit_2(client, tmp_path, capsys):
    assert main(["render", ANIMATION, *SIZE, "--time", "nan", "-o", str(tmp_path / "x.png"),
                 "--cluster", client.scheduler.address]) == 2
    assert capsys.readouterr().err.splitlines()[-1] == "pipeline render: time must be finite, got nan"
    assert list(tmp_path.iterdir()) == []


def test_a_scheduler_that_cannot_be_reached_is_one_line_and_exit_2(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(connect, "CONNECT_SECONDS", 0.5)
    assert main(["render", "--cluster", "tcp://127.0.0.1:1", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pipeline render: cannot reach a Dask scheduler at "
                                                   "'tcp://127.0.0.1:1': ")


def test_resume_renders_only_the_frames_not_there_whole(plain, tmp_path):
    for name in ("f_0000.png", "f_0001.png", "f_0003.png", "f_0004.png", "f_0005.png"):
        shutil.copy(plain / name, tmp_path / name)
    (tmp_path / "f_0001.png").write_bytes((plain / "f_0001.png").read_bytes()[:200])   # cut short
    write_image(tmp_path / "f_0004.png", np.zeros((10, 10, 4), np.uint8))                # the wrong size
    kept = {n: os.stat(tmp_path / n).st_mtime_ns for n in ("f_0000.png", "f_0003.png", "f_0005.png")}
    written = []
    real = cli._render_jobs

    def counting(scene, jobs, *args):
        written.extend(job.frame for job in jobs)
        return real(scene, jobs, *args)

    cli._render_jobs = counting
    try:
        assert main(["render", ANIMATION, *SIZE, "--frames", "0:6", "-o", str(tmp_path / "f.png"), "--resume"]) == 0
    finally:
        cli._render_jobs = real
    assert sorted(written) == [1, 2, 4]
    assert {n: os.stat(tmp_path / n).st_mtime_ns for n in kept} == kept
    assert files(tmp_path) == {n: b for n, b in files(plain).items() if n.startswith("f_")}


def test_tiles_on_the_cluster_are_the_whole_frame_bit_for_bit(client, tmp_path):
    whole, tiled = tmp_path / "whole.png", tmp_path / "tiled.png"
    for out, more in ((whole, []), (tiled, ["--tiles", "3x2", "--cluster", client.scheduler.address])):
        assert main(["render", str(scene_path("textured.toml")), "--size", "90x70", "-o", str(out),
                     "--depth", str(out.with_suffix(".exr")), *more]) == 0
    assert whole.read_bytes() == tiled.read_bytes()
    assert read_image(whole.with_suffix(".exr")).tobytes() == read_image(tiled.with_suffix(".exr")).tobytes()


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_a_tile_is_its_window_of_the_whole_frame_bit_for_bit(engine):
    """A tile is drawn with the frame's viewport into a framebuffer whose origin is the tile's corner: the
    same window coordinates, planes and quads as the whole frame, so the same bits, colour and depth."""
    scene = load_scene(scene_path("textured.toml")).resized(96, 64)
    full = render(scene, 0.0, engine=engine).framebuffer
    color, depth = np.zeros((64, 96, 4), np.uint8), np.zeros((64, 96, 1), np.float32)
    for tile in tile_grid(scene.size, 2, 3):
        part = render(scene, 0.0, engine=engine, window=tile.window).framebuffer
        assert part.origin == (tile.x, tile.y) and part.color.shape == (tile.height, tile.width, 4)
        paste(color, tile, part.image())
        paste(depth, tile, part.depth_image())
    assert np.array_equal(color, full.image())
    assert np.array_equal(depth.view(np.int32), full.depth_image().view(np.int32))
    with pytest.raises(InputError, match=r"a traced render is of the whole frame .*; leave out window=\(32, 0, 32, 32\)"):
        render(scene, 0.0, window=(32, 0, 32, 32), trace=True)


def test_a_worker_killed_mid_run_loses_nothing_and_each_frame_is_written_once(client, plain, tmp_path, monkeypatch):
    """The first write kills a worker that is rendering: its frames are run again elsewhere (distributed's
    retries), every file is written exactly once, and the files are the plain run's."""
    writes, since = [], time.time()
    real = image_files.write_image

    def write_and_kill(path, pixels):
        if not writes:
            busy, deadline = [], time.time() + 10
            while not busy and time.time() < deadline:       # the scheduler has given it the next frames
                busy = [w for w, keys in client.processing().items() if keys]
            pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
        writes.append(Path(path).name)
        return real(path, pixels)

    monkeypatch.setattr("pipeline.images.files.write_image", write_and_kill)
    assert main(["render", ANIMATION, *SIZE, "--frames", "0:6", "-o", str(tmp_path / "f.png"),
                 "--depth", str(tmp_path / "d.exr"), "--cluster", client.scheduler.address]) == 0
    assert sorted(writes) == sorted(files(plain)) and len(writes) == len(set(writes))
    assert files(tmp_path) == files(plain)
    lost = client.run_on_scheduler(lambda dask_scheduler: [t for t in dask_scheduler.transition_log
                                                            if t[1:3] == ("processing", "released") and t[-1] > since])
    assert lost, "no task was running on the killed worker"


def compare_folders(tmp_path, *more):
    a, b = tmp_path / "a", tmp_path / "b"
    if not a.exists():
        a.mkdir()
        b.mkdir()
        picture = np.random.default_rng(5).integers(0, 256, (20, 30, 4), dtype=np.uint8)
        changed = picture.copy()
        changed[3:6, 4:9] ^= 0x40
        for name, ours, theirs in (("same.png", picture, picture), ("changed.png", picture, changed),
                                   ("sub/same.png", picture, picture)):
            for folder, pixels in ((a, ours), (b, theirs)):
                (folder / name).parent.mkdir(exist_ok=True)
                write_image(folder / name, pixels)
    return main(["compare", str(a), str(b), *more])


@pytest.mark.parametrize("where", ["here", "cluster"])
def test_compare_two_folders_pair_by_pair(request, tmp_path, capsys, where):
    """Each pair's verdict is what comparing its two files says (that command is held to idiff's own), the
    exit status the worst pair's; the failures' heat maps are written, and a file missing on one side is an error."""
    # the cluster only where it is used (tools/mutate times a mutant by its tests, not by a cluster's start)
    more = [] if where == "here" else ["--cluster", request.getfixturevalue("client").scheduler.address]
    (tmp_path / "diffs").mkdir()
    assert compare_folders(tmp_path, "--diff", str(tmp_path / "diffs"), *more) == 2
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "2 PASS, 0 WARNING, 1 FAILURE, 0 ERROR"
    verdicts = {line.split()[1]: line.split()[0] for line in lines[1:-1]}
    for name, verdict in verdicts.items():
        status = main(["compare", str(tmp_path / "a" / name), str(tmp_path / "b" / name), "-q"])
        assert verdict == {0: "PASS", 2: "FAILURE"}[status]
    assert verdicts == {"changed.png": "FAILURE", "same.png": "PASS", "sub/same.png": "PASS"}
    assert f"15 pixels over 1e-06; diff: {tmp_path / 'diffs' / 'changed.png'}" in "\n".join(lines)
    assert read_image(tmp_path / "diffs" / "changed.png").shape == (20, 30, 3)
    assert compare_folders(tmp_path, "-fail", "0.5", *more) == 0                        # idiff's thresholds
    (tmp_path / "b" / "sub" / "same.png").unlink()
    assert compare_folders(tmp_path, "-fail", "0.5", *more) == 4                        # a file missing
    assert "ERROR    sub/same.png  sub/same.png: not in the second folder" in capsys.readouterr().out


def test_cluster_errors_name_what_is_wrong():
    with pytest.raises(PipelineError, match="a scene given as text .*: save it to a file"):
        SceneBundle.of(load_scene(text='[camera]\neye = [0, 1, 3]\ntarget = [0, 0, 0]\n[[objects]]\nmesh = "cube"\n'))


def test_without_distributed_cluster_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)          # import distributed: ImportError
    assert main(["render", "--cluster", "local:2", "-o", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err == ("pipeline render: --cluster needs Dask's distributed, which is not installed: "
                                       "pip install 'pipeline[cluster]'\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, message", [
    (["--cluster", "local:0"], "local:N needs at least one worker, got 'local:0'"),
    (["--tiles", "3by2"], "tiles must be ROWSxCOLUMNS, e.g. 4x4, got '3by2'"),
    (["--tiles", "200x2", "--size", "64x48"], "200x2 tiles do not fit a 64x48 frame"),
])
def test_bad_cluster_and_tile_arguments_are_one_line(tmp_path, capsys, args, message):
    assert main(["render", "-o", str(tmp_path / "x.png"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_the_suites_defaults_are_the_commands_and_a_file_gone_before_it_is_read_is_an_error(client, tmp_path, capsys):
    """compared() without a metric or diff compares as `pipeline compare` does by default (rms, no heat map);
    on the cluster a file removed after the pairs were listed is that pair's file error, and the others go on."""
    import tempfile

    from pipeline.cluster.suite import compare_pair, compared, image_pairs
    from pipeline.images.compare import FILE_ERROR, Thresholds

    before = sorted(p.name for p in Path(tempfile.gettempdir()).glob("pipeline-compare-*"))
    compare_folders(tmp_path)
    lines = capsys.readouterr().out.splitlines()
    pairs = image_pairs(tmp_path / "a", tmp_path / "b")
    results = {r.name: r for r in compared(pairs, Thresholds())}
    for line in lines[1:-1]:
        verdict, name = line.split()[:2]
        assert results[name].verdict == verdict and results[name].diff is None
        assert results[name].lines == tuple(compare_pair_lines(tmp_path, name))
    for name in results:                   # what a worker does: the files' bytes, here (where mutmut sees it)
        sent = compare_pair(name, *[(tmp_path / side / name).read_bytes() for side in ("a", "b")], Thresholds())
        assert (sent.status, sent.lines) == (results[name].status, results[name].lines)
    assert sorted(p.name for p in Path(tempfile.gettempdir()).glob("pipeline-compare-*")) == before
    (tmp_path / "b" / "changed.png").unlink()
    got = {r.name: r for r in compared(pairs, Thresholds(), client=client)}
    assert sorted(got) == ["changed.png", "same.png", "sub/same.png"]
    assert got["changed.png"].status == FILE_ERROR
    assert got["changed.png"].error == f"{tmp_path / 'b' / 'changed.png'}: cannot read: No such file or directory"
    assert got["same.png"].verdict == got["sub/same.png"].verdict == "PASS"


def compare_pair_lines(tmp_path, name):
    """idiff's lines for one pair, as `pipeline compare A B` prints them for two files."""
    from pipeline.images.compare import Thresholds, compare_images
    from pipeline.images.files import read_image_file

    files = [read_image_file(tmp_path / side / name, associate_alpha=True) for side in ("a", "b")]
    return compare_images(*files, Thresholds(), "rms").idiff_lines()


def test_a_frame_that_fails_in_a_forked_process_is_its_error_and_the_others_finish():
    scene = load_scene(ANIMATION).resized(32, 24)
    jobs = [FrameJob(0, 0.0), FrameJob(1, float("nan")), FrameJob(2, 0.1)]
    others = set(multiprocessing.active_children())         # a LocalCluster's workers, if one is up
    results = rendered(scene, jobs, processes=2)
    first = next(results)
    assert set(multiprocessing.active_children()) - others  # rendered in forked processes, not here
    got = dict([first, *results])
    assert isinstance(got[jobs[1]], InputError) and str(got[jobs[1]]) == "time must be finite, got nan"
    for job in (jobs[0], jobs[2]):
        assert np.array_equal(got[job].color, render_job(scene, job).color)


def test_a_still_and_a_tile_are_named_so_on_the_dashboard(client):
    from pipeline.cluster.tiles import Tile

    scene = load_scene(ANIMATION).resized(32, 24)
    since = time.time()
    tile = tile_grid(scene.size, 2, 2)[3]
    assert isinstance(tile, Tile)
    jobs = [FrameJob(None, 0.0), FrameJob(4, 0.2, tile=tile)]
    assert all(not isinstance(p, PipelineError) for _, p in rendered(scene, jobs, client=client))
    keys = client.run_on_scheduler(lambda dask_scheduler: {str(t[0]).rsplit("-", 1)[0] for t in
                                                           dask_scheduler.transition_log if t[-1] > since})
    assert {"render-still", f"render-frame-4-tile-{tile.x}-{tile.y}"} <= keys


def test_a_bundle_unpacks_loads_and_cleans_up_where_the_scene_was_never_loaded(tmp_path, monkeypatch):
    """A worker's first task of a bundle: the files written to a temporary folder, the scene loaded there at
    the bundle's size and named as the client named it, the folder removed; its image is the client's."""
    from pipeline.cluster import bundle as bundles

    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    shutil.copy(Path(cli.__file__).parents[1] / "shaders" / "flat.frag", scene_dir / "mine.frag")
    (scene_dir / "s.toml").write_text('[camera]\neye = [0.0, 1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n'
                                      '[[objects]]\nmesh = "cube"\nfragment_shader = "mine.frag"\n')
    scene = load_scene(scene_dir / "s.toml").resized(24, 16)
    bundle = SceneBundle.of(scene)
    expected = render_job(scene, FrameJob(None, 0.0)).color
    shutil.rmtree(scene_dir)
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(bundles.tempfile, "tempdir", str(temporary))
    monkeypatch.setattr(bundles, "_LOADED", {})                       # a fresh worker process
    loaded = bundle.load()
    assert loaded.file == str(scene_dir / "s.toml") and loaded.size == (24, 16)
    assert list(temporary.iterdir()) == []
    assert bundle.load() is loaded                                    # once per process
    assert np.array_equal(bundled_job(bundle, FrameJob(None, 0.0)).color, expected)


def test_an_error_unpacking_a_bundle_names_the_clients_files(tmp_path, monkeypatch):
    """A bundle whose mesh file did not travel: the worker's error names the scene and the mesh where the
    client has them, not the worker's temporary folder."""
    from pipeline.cluster import bundle as bundles

    monkeypatch.setattr(bundles, "_LOADED", {})
    client_folder = tmp_path / "client"
    text = '[camera]\neye = [0.0, 1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n[[objects]]\nmesh = "quad.obj"\n'
    bundle = SceneBundle("scene/s.toml", {"scene/s.toml": text.encode()}, str(client_folder / "scene" / "s.toml"),
                         (16, 12), str(client_folder))
    with pytest.raises(PipelineError) as error:
        bundle.load()
    assert str(error.value).startswith(f"{client_folder / 'scene' / 's.toml'}: objects[0].mesh: no such file "
                                       f"'{client_folder / 'scene' / 'quad.obj'}'")


@pytest.mark.filterwarnings("ignore:The default value of `algorithm`")       # pyvista's, reading the glTF
def test_a_gltf_meshs_own_files_travel_but_not_its_embedded_data(tmp_path):
    """A glTF file names its buffers by URI, relative to itself: the external one travels beside it, a data: URI
    is inside the file already."""
    import base64
    import json
    import struct

    (tmp_path / "m").mkdir()
    positions = struct.pack("9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    (tmp_path / "m" / "tri.bin").write_bytes(positions)
    embedded = "data:application/octet-stream;base64," + base64.b64encode(positions).decode()
    (tmp_path / "m" / "tri.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "scene": 0, "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"uri": "tri.bin", "byteLength": 36}, {"uri": embedded, "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}]}))
    (tmp_path / "s.toml").write_text('[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n'
                                     '[[objects]]\nmesh = "m/tri.gltf"\n')
    bundle = SceneBundle.of(load_scene(tmp_path / "s.toml"))
    assert sorted(bundle.files) == ["m/tri.bin", "m/tri.gltf", "s.toml"]
    assert bundle.files["m/tri.bin"] == positions


def test_a_pair_with_a_file_that_is_no_image_is_its_readers_error(tmp_path):
    from pipeline.cluster.suite import compare_pair
    from pipeline.images.compare import FILE_ERROR, Thresholds
    from pipeline.images.files import ImageFileError, read_image_file

    (tmp_path / "bad.png").write_bytes(b"not a PNG at all")
    with pytest.raises(ImageFileError) as reading:
        read_image_file(tmp_path / "bad.png")
    result = compare_pair("bad.png", tmp_path / "bad.png", tmp_path / "bad.png", Thresholds())
    assert (result.status, result.verdict, result.error) == (FILE_ERROR, "ERROR", str(reading.value))

