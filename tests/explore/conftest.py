"""Servers for the explore tests: the ``modworm explore`` command (its own process, on a
free port of 127.0.0.1) with a live run of the gentle posterior touch, and a server
replaying a short result (uvicorn in a background thread).

``explore_server`` returns ``(base_url_with_token, token)``; ``explore_live`` the
:class:`ExploreProcess` (the ``modworm explore`` command in its own process).
"""

from __future__ import annotations

import pytest

_EXTRA = "modworm explore needs its extra: pip install modworm[explore]"


class ExploreProcess:
    """``modworm explore`` started as a user starts it (a new process, the command line's
    XLA options and compile cache), on a free port; ``url``, ``token``, ``out_dir``,
    ``stderr()`` (what it printed so far) and ``interrupt()`` (Ctrl-C)."""

    def __init__(self, out_dir, source: str = "gentle-posterior") -> None:
        import os
        import re
        import secrets
        import subprocess
        import sys
        import time

        self.token = secrets.token_urlsafe(16)
        self.out_dir = out_dir
        self._log = out_dir / "explore-stderr.txt"
        cmd = [sys.executable, "-m", "modworm.cli", "explore", source, "--no-browser",
               "--port", "0", "--token", self.token, "--out-dir", str(out_dir)]  # fmt: skip
        self._err = open(self._log, "w", encoding="utf-8")  # noqa: SIM115 - closed in stop
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=self._err,
                                     env=dict(os.environ, PYTHONUNBUFFERED="1"))  # fmt: skip
        deadline = time.monotonic() + 120
        while True:
            m = re.search(r"(http://127\.0\.0\.1:\d+)/\?token=", self.stderr())
            if m:
                self.base = m.group(1)
                break
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"modworm explore did not start: {self.stderr()[-2000:]}")
            time.sleep(0.1)
        self.url = f"{self.base}/?token={self.token}"

    def stderr(self) -> str:
        return self._log.read_text(encoding="utf-8") if self._log.exists() else ""

    def interrupt(self, timeout: float = 120.0) -> int:
        """Ctrl-C (SIGINT), as in a terminal; the exit code."""
        import signal

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout)
        finally:
            self._err.close()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(30)
        self._err.close()


@pytest.fixture(scope="module")
def explore_live(tmp_path_factory):
    pytest.importorskip("starlette", reason=_EXTRA)
    pytest.importorskip("uvicorn", reason=_EXTRA)
    proc = ExploreProcess(tmp_path_factory.mktemp("explore-runs"))
    yield proc
    proc.stop()


@pytest.fixture(scope="module")
def explore_server(explore_live):
    return explore_live.url, explore_live.token


@pytest.fixture(scope="module")
def explore_replay_server(tmp_path_factory):
    pytest.importorskip("starlette", reason=_EXTRA)
    pytest.importorskip("uvicorn", reason=_EXTRA)
    from modworm.experiments import run, scenario
    from modworm.explore._serve import Served
    from modworm.explore.replay import ReplaySession

    folder = tmp_path_factory.mktemp("explore-replay")
    path = folder / "replayed.nc"
    spec = scenario("gentle-posterior").with_overrides(
        {"duration_s": 2.0, "output.file": str(path), "model.feedback.delay_s": 0.5}
    )
    run(spec)
    served = Served(lambda: ReplaySession(path), folder)
    yield served.url, served.token
    served.stop()
