"""Reaching a Dask cluster: a running scheduler's address, or ``local[:N]``, a LocalCluster started here.

``distributed`` is an optional dependency (``pip install 'pipeline[cluster]'``);
without it, or with a scheduler that cannot be reached, :func:`connect`
raises one :class:`ClusterError` line, which the command line prints with
exit status 2.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Iterator
from typing import TYPE_CHECKING

from pipeline.errors import PipelineError

if TYPE_CHECKING:
    from distributed import Client

LOCAL = re.compile(r"local(?::(\d+))?")
CONNECT_SECONDS = 10.0          # how long to try a scheduler's address before giving up
# distributed starts its worker processes with MALLOC_TRIM_THRESHOLD_=65536, which also turns off glibc's
# growing mmap threshold: every NumPy temporary of more than 128 KiB is then mapped and zeroed anew, and
# a frame takes 1.5 to 3 times as long. Workers started here go without it (None unsets it); for
# `dask worker` the same setting goes in a Dask configuration file (README).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}


class ClusterError(PipelineError, RuntimeError):
    """No cluster to work on: ``distributed`` is missing, the address is malformed or nobody answers there."""


@contextlib.contextmanager
def connect(address: str) -> Iterator[Client]:
    """A Client of the scheduler at ``address`` (``tcp://host:8786``, ``host:8786``), or of a LocalCluster of N
    worker processes (one thread each) bound to 127.0.0.1 for ``local:N`` (``local``: one per CPU)."""
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError("--cluster needs Dask's distributed, which is not installed: "
                           "pip install 'pipeline[cluster]'") from None
    local = LOCAL.fullmatch(address.strip())
    if local:
        workers = int(local[1] or os.cpu_count() or 1)
        if workers < 1:
            raise ClusterError(f"local:N needs at least one worker, got {address!r}")
        with dask.config.set(WORKER_CONFIG), \
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                             dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, \
                Client(cluster) as client:
            yield client
        return
    try:
        client = Client(address, timeout=CONNECT_SECONDS)
    except (OSError, ValueError, TypeError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ClusterError(f"cannot reach a Dask scheduler at {address!r}: {reason}") from None
    with client:
        yield client


def dashboard(client: Client) -> str | None:
    """The address of the cluster's dashboard, if it serves one (it needs bokeh installed where it runs)."""
    services = client.scheduler_info().get("services", {})
    return client.dashboard_link if "dashboard" in services else None
