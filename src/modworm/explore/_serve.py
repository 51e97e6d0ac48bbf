"""Serve an explore app with uvicorn in a background thread on a free port of 127.0.0.1
(``modworm bench explore`` and the explore tests)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

from modworm.explore.server import ExploreConfig, create_app

__all__ = ["Served"]


class Served:
    """A running server: ``url`` (with the token), ``port``, ``config``; :meth:`stop`."""

    def __init__(self, make_session, out_dir: Path, **config) -> None:
        import uvicorn

        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", 0))
        self.port = sock.getsockname()[1]
        self.config = ExploreConfig(make_session=make_session, port=self.port,
                                    out_dir=Path(out_dir), **config)  # fmt: skip
        self.app = create_app(self.config)
        self.server = uvicorn.Server(
            uvicorn.Config(self.app, log_level="warning", lifespan="on", ws_ping_interval=None,
                           ws_max_size=1 << 24)  # fmt: skip
        )
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]},
                                       daemon=True)  # fmt: skip
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the explore server did not start")
            time.sleep(0.02)
        self.token = self.config.token
        self.base = f"http://127.0.0.1:{self.port}"
        self.url = f"{self.base}/?token={self.token}"
        self.ws = f"ws://127.0.0.1:{self.port}/ws?token={self.token}"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=60)
