"""Serving the app: a socket on 127.0.0.1 (or the host asked for), a random token, uvicorn in this thread or another.

The socket is bound and listening before uvicorn starts, so the address
printed is the one that answers (a browser opened at once waits for it) (``port=0`` takes any free port) and a port in use is one line
of error, not a traceback.
"""

from __future__ import annotations

import secrets
import socket
import threading
import time

import uvicorn

from pipeline.errors import PipelineError
from pipeline.scene.frame import Frame
from pipeline.serve.app import create_app


class ServeError(PipelineError, OSError):
    """The server cannot listen where it was asked to."""


class Served:
    """``frame``'s debugger app listening on ``host``:``port`` with a new token: :attr:`url` (with the token),
    then :meth:`run` (until interrupted) or :meth:`start` and :meth:`stop` (a thread, for tests)."""

    def __init__(self, frame: Frame, host: str = "127.0.0.1", port: int = 0) -> None:
        self.token = secrets.token_urlsafe(24)
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.socket = socket.socket(family, socket.SOCK_STREAM)
        self.socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.socket.bind((host, port))
            self.socket.listen()          # connections wait in the backlog until uvicorn takes them
        except OSError as exc:
            self.socket.close()
            hint = "; --port 0 takes any free port" if exc.errno in (98, 48) else ""
            raise ServeError(f"cannot listen on {host}:{port}: {exc.strerror}{hint}") from exc
        self.host, self.port = host, self.socket.getsockname()[1]
        config = uvicorn.Config(create_app(frame, self.token), log_level="warning", access_log=False)
        self.server = uvicorn.Server(config)
        self.thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """The page's address, token included (what to open in a browser)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/?token={self.token}"

    def run(self) -> None:
        """Serve until interrupted (Ctrl-C)."""
        self.server.run(sockets=[self.socket])

    def start(self) -> Served:
        """Serve in a thread of this process; returns once the server answers."""
        self.thread = threading.Thread(target=self.run, daemon=True, name="pipeline serve")
        self.thread.start()
        while not self.server.started:
            if not self.thread.is_alive():
                raise ServeError(f"the server on {self.host}:{self.port} stopped as it started")
            time.sleep(0.01)
        return self

    def stop(self) -> None:
        """Stop the thread :meth:`start` began."""
        self.server.should_exit = True
        if self.thread is not None:
            self.thread.join(timeout=10)
        self.socket.close()
