"""The explore server (modworm.explore.server) over real HTTP and WebSockets: the token
on every request, same-origin WebSockets, checked messages, one run per page with a
reconnect grace, the session limit, a blow-up that pauses, Ctrl-C saving the open runs,
and a replayed result."""

from __future__ import annotations

import asyncio
import json
import urllib.error
import urllib.request

import pytest

_EXTRA = "modworm explore needs its extra: pip install modworm[explore]"
pytest.importorskip("starlette", reason=_EXTRA)
pytest.importorskip("uvicorn", reason=_EXTRA)
websockets = pytest.importorskip("websockets", reason="modworm explore needs websockets")

from modworm.experiments import scenario  # noqa: E402
from modworm.explore._serve import Served  # noqa: E402
from modworm.explore.session import LiveSession  # noqa: E402


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    spec = scenario("gentle-posterior")
    served = Served(lambda: LiveSession(spec), tmp_path_factory.mktemp("explore-runs"))
    yield served
    served.stop()


def _get(url: str, headers: dict | None = None) -> tuple[int, dict, bytes]:
    req = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()


async def _until(ws, kind: str, timeout: float = 120.0, pred=lambda m: True) -> dict:
    async def wait():
        while True:
            m = json.loads(await ws.recv())
            if m["type"] == kind and pred(m):
                return m

    return await asyncio.wait_for(wait(), timeout)


def _run(coro):
    return asyncio.run(coro)


def test_http_needs_the_token(live):
    assert _get(f"{live.base}/")[0] == 403
    assert _get(f"{live.base}/?token=wrong")[0] == 403
    assert _get(f"{live.base}/static/app.js")[0] == 403
    status, headers, body = _get(live.url)
    assert status == 200 and b"<html" in body.lower()
    cookie = headers.get("set-cookie", "").split(";")[0]
    assert "httponly" in headers.get("set-cookie", "").lower()
    # the page's own requests may carry the cookie its address set instead
    assert _get(f"{live.base}/static/app.js", {"Cookie": cookie})[0] == 200
    assert _get(f"{live.base}/static/..%2Fserver.py?token={live.token}")[0] == 404


def test_websocket_needs_the_token_and_the_same_origin(live):
    async def go():
        bad = f"ws://127.0.0.1:{live.port}/ws?token=nope"
        with pytest.raises(websockets.exceptions.InvalidStatus):
            async with websockets.connect(bad):
                pass
        with pytest.raises(websockets.exceptions.InvalidStatus):
            async with websockets.connect(live.ws, origin="http://evil.example"):
                pass
        async with websockets.connect(live.ws, origin=f"http://127.0.0.1:{live.port}") as ws:
            hello = await _until(ws, "hello")
            assert hello["mode"] == "live" and len(hello["neurons"]) == 279

    _run(go())


def test_messages_are_checked_with_the_command_lines_words(live):
    async def go():
        async with websockets.connect(live.ws, max_size=None) as ws:
            await _until(ws, "hello")
            for msg, words in [
                ({"type": "current", "neurons": ["PLMX"], "amplitude_pA": 10}, "PLM"),
                ({"type": "current", "neurons": ["PLML"], "amplitude_pA": 1e9}, "between"),
                ({"type": "ablate", "neurons": "AVAL; rm -rf"}, "unknown neuron"),
                ({"type": "speed", "value": 1000}, "speed must be one of"),
                ({"type": "teleport"}, "unknown message type"),
                ({"type": "seek", "t": 1.0}, "replayed result only"),
                ([1, 2], "JSON object"),
            ]:
                await ws.send(json.dumps(msg))
                err = await _until(ws, "error", 30)
                assert words in err["message"], (msg, err)

    _run(go())


def test_a_page_reconnects_to_its_run_and_the_limit_holds(tmp_path):
    spec = scenario("gentle-posterior")
    live = Served(lambda: LiveSession(spec), tmp_path, max_sessions=2, grace_s=20.0)

    async def go():
        async with websockets.connect(live.ws, max_size=None) as ws:
            hello = await _until(ws, "hello")
            sid = hello["session"]
            await ws.send(json.dumps({"type": "current", "neurons": ["PLML", "PLMR"],
                                      "protocol": "constant", "amplitude_pA": 3000}))  # fmt: skip
            applied = await _until(ws, "applied")
            assert applied["t_apply"] == pytest.approx(0.01)
            await ws.send(json.dumps({"type": "speed", "value": "max"}))
            await ws.send(json.dumps({"type": "play"}))
            await _until(ws, "frames", pred=lambda m: m["frames"][-1]["t"] >= 0.5)
        # dropped: the run waits (paused) for its page
        async with websockets.connect(f"{live.ws}&session={sid}", max_size=None) as ws:
            again = await _until(ws, "hello")
            assert again["session"] == sid and again["t"] >= 0.5
            m = await _until(ws, "frames")  # it plays on where it was
            assert m["frames"][0]["t"] > again["t"] - 1e-9
            assert m["currents"] == {"PLML": 3000.0, "PLMR": 3000.0}
            # the limit (2): this page's run, the dropped one above... a third is refused
            async with websockets.connect(live.ws) as other:
                h = await _until(other, "hello")
                assert h["session"] != sid
                async with websockets.connect(live.ws) as third:
                    err = await _until(third, "error")
                    assert "the limit" in err["message"]

    try:
        _run(go())
    finally:
        live.stop()


def test_shutdown_saves_the_open_live_runs(tmp_path):
    spec = scenario("gentle-posterior")
    served = Served(lambda: LiveSession(spec), tmp_path)

    async def go():
        async with websockets.connect(served.ws, max_size=None) as ws:
            await _until(ws, "hello")
            await ws.send(json.dumps({"type": "step"}))
            await _until(ws, "frames")

    _run(go())
    served.stop()
    assert len(served.config.saved_on_shutdown) == 1
    nc, toml = served.config.saved_on_shutdown[0]
    assert nc.exists() and toml.exists()
    import xarray as xr

    ds = xr.load_dataset(nc)
    assert ds.sizes["time"] == 21  # the start-up chunk: 20 steps and t = 0


class _Exploding:
    """A stand-in run that blows up in its second chunk (a fault the page must show)."""

    replay, chunk_s, dt_s, title, duration_s = False, 0.1, 0.01, "stub", None
    neurons = ["AVAL", "AVAR"]
    fluid, feedback_on, scenario_on = "agar", True, True

    def __init__(self):
        self.reset()

    def reset(self):
        self.t_s, self.blown_up = 0.0, False

    def current_frame(self):
        return [{"t": self.t_s, "x": [0.0], "y": [0.0], "com": [0.0, 0.0], "dV": [0.0, 0.0],
                 "speed_um_s": 0.0, "heading_deg": 0.0}]  # fmt: skip

    def advance(self):
        self.t_s += 0.1
        self.blown_up = self.t_s > 0.15
        return self.current_frame()

    def ablated_names(self):
        return []

    def currents_now(self):
        return {}

    def blowup_message(self):
        return "the simulation became non-finite at t = 0.2 s in V[AVAL]; reset to start again"


def test_a_blow_up_pauses_and_says_where_and_when(tmp_path):
    served = Served(_Exploding, tmp_path)

    async def go():
        async with websockets.connect(served.ws) as ws:
            await _until(ws, "hello")
            await ws.send(json.dumps({"type": "play"}))
            m = await _until(ws, "status", pred=lambda m: m["state"] == "blown_up")
            assert "V[AVAL]" in m["message"] and "t = 0.2 s" in m["message"]
            await ws.send(json.dumps({"type": "play"}))
            err = await _until(ws, "error")
            assert "reset" in err["message"]
            await ws.send(json.dumps({"type": "reset"}))
            h = await _until(ws, "hello")
            assert h["t"] == 0.0 and h["state"] == "paused"

    try:
        _run(go())
    finally:
        served.stop()


def test_a_result_is_replayed_and_cannot_be_changed(tmp_path):
    from modworm.experiments import run
    from modworm.explore.replay import ReplaySession

    path = tmp_path / "short.nc"
    spec = scenario("gentle-posterior").with_overrides(
        {"duration_s": 1.0, "output.file": str(path), "model.feedback.delay_s": 0.5}
    )
    run(spec)
    served = Served(lambda: ReplaySession(path), tmp_path)

    async def go():
        async with websockets.connect(served.ws, max_size=None) as ws:
            hello = await _until(ws, "hello")
            assert hello["mode"] == "replay" and hello["duration_s"] == pytest.approx(0.99)
            first = await _until(ws, "frames")  # the frame at the start, after hello
            assert first["frames"][0]["t"] == 0.0
            await ws.send(json.dumps({"type": "seek", "t": 0.5}))
            m = await _until(ws, "frames")
            assert m["frames"][0]["t"] == pytest.approx(0.5)
            await ws.send(json.dumps({"type": "ablate", "neurons": ["AVAL"]}))
            assert "cannot be changed" in (await _until(ws, "error"))["message"]
            await ws.send(json.dumps({"type": "play"}))
            await _until(ws, "status", pred=lambda m: m["state"] == "ended")

    try:
        _run(go())
    finally:
        served.stop()


def test_another_host_needs_an_explicit_token(capsys):
    from modworm.cli import main

    assert main(["explore", "--host", "0.0.0.0", "--no-browser"]) != 0
    assert "--token" in capsys.readouterr().err
