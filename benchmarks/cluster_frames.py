"""Frames and tiles on a Dask LocalCluster against --jobs and one process, all in the same run.

1. 48 frames of the scene-graph animation at 640x480: one process, ``--jobs 2`` (forked processes), and the
   LocalCluster of 2 worker processes that ``--cluster local:2`` starts (started before the clock; timed
   twice: the first time the workers load the scene from its bundle, the second they have it), and
   llvmpipe drawing the same 48 frames in one process.
2. The default scene at 4096x4096 in 16 tiles on the cluster against one render of the whole frame:
   how many pixels differ, and each process's peak memory (ru_maxrss).
3. The scheduler's share: empty tasks on LocalClusters of 8 and 64 worker threads, per task.
"""

import logging
import os
import resource
import subprocess
import sys
import time

import numpy as np

FRAMES = 48
SIZE = (640, 480)
POSTER = 4096


def frames(scene, jobs, **where):
    from pipeline.cluster.frames import rendered

    t0 = time.perf_counter()
    got = {job.frame: pixels for job, pixels in rendered(scene, jobs, **where)}
    return time.perf_counter() - t0, got


def poster_whole() -> None:
    """Run in a process of its own: the 4096x4096 frame whole, its pixels to stdout's file, its peak memory."""
    import pipeline as pl

    image = pl.render(pl.scene_path("default.toml"), size=(POSTER, POSTER)).image()
    np.save(sys.argv[2], image)
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024)


def main() -> None:
    import dask
    from distributed import Client, LocalCluster

    import pipeline as pl
    from pipeline.cluster.connect import connect
    from pipeline.cluster.frames import Assembly, FrameJob, rendered
    from pipeline.cluster.tiles import tile_grid

    scene = pl.load_scene(pl.scene_path("scene_graph.toml")).resized(*SIZE)
    jobs = [FrameJob(f, scene.frame_time(f)) for f in range(FRAMES)]
    one, reference = frames(scene, jobs)
    forked, _ = frames(scene, jobs, processes=2)
    t0 = time.perf_counter()
    for job in jobs:
        pl.render(scene, job.time, backend="gl")
    gl = time.perf_counter() - t0
    with connect("local:2") as client:          # what --cluster local:2 starts
        cold, got = frames(scene, jobs, client=client)
        assert all(np.array_equal(got[f].color, reference[f].color) for f in reference)
        warm, _ = frames(scene, jobs, client=client)
        print(f"{FRAMES} frames at {SIZE[0]}x{SIZE[1]} on {os.cpu_count()} cores: one process {one:.1f} s "
              f"({FRAMES / one:.2f} frames/s), --jobs 2 {forked:.1f} s ({FRAMES / forked:.2f}/s, {one / forked:.2f}x), "
              f"LocalCluster of 2 {cold:.1f} s with the workers loading the scene, {warm:.1f} s once loaded "
              f"({FRAMES / warm:.2f}/s, {one / warm:.2f}x; {warm / forked:.2f}x --jobs 2's time); llvmpipe "
              f"{gl:.1f} s in one process ({one / gl:.1f}x faster than ours); the cluster's frames are the one "
              "process's, bit for bit")

        poster = pl.load_scene(pl.scene_path("default.toml")).resized(POSTER, POSTER)
        tiles = tile_grid(poster.size, 4, 4)
        assembly = Assembly(poster.size, len(tiles))
        t0 = time.perf_counter()
        whole = None
        for job, pixels in rendered(poster, [FrameJob(None, 0.0, tile=t) for t in tiles], client=client):
            whole = assembly.add(job, pixels) or whole
        tiled = time.perf_counter() - t0
        peaks = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024)
    t0 = time.perf_counter()
    out = os.path.join(os.environ.get("TMPDIR", "/tmp"), "poster_whole.npy")
    mib = int(subprocess.run([sys.executable, __file__, "whole", out], check=True, capture_output=True,
                             text=True).stdout.split()[-1])
    alone = time.perf_counter() - t0
    single = np.load(out)
    os.unlink(out)
    differ = int((single != whole.color).any(axis=2).sum())
    print(f"{POSTER}x{POSTER} in 16 tiles on 2 workers: {tiled:.1f} s, peak memory per worker "
          f"{', '.join(f'{v} MiB' for v in peaks.values())}; the whole frame in one process {alone:.1f} s "
          f"(start-up included), peak {mib} MiB; {differ} of {POSTER * POSTER} pixels differ "
          f"(max {int(np.abs(single.astype(int) - whole.color).max())} steps)")

    for workers in (8, 64):                  # 64 in-process workers start slowly on 2 busy cores
        with dask.config.set({"distributed.comm.timeouts.connect": "120s"}), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, dashboard_address=None,
                             silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            n = 4000 // workers * 4         # 64 workers in one process are slow to serve: fewer tasks
            t0 = time.perf_counter()
            client.gather(client.map(int, range(n), pure=False))
            per = (time.perf_counter() - t0) / n
        print(f"scheduler overhead, {workers} workers of one thread in this process: {per * 1e3:.2f} ms per "
              "empty task")

if __name__ == "__main__":
    if sys.argv[1:2] == ["whole"]:
        poster_whole()
    else:
        main()
