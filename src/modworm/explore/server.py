"""The ``modworm explore`` server: a Starlette app serving the page and one WebSocket
per live run (docs/explore.md).

Security (as Jupyter's): the server binds 127.0.0.1 unless told otherwise; every HTTP
and WebSocket request must carry the token (``?token=…`` in the URL, or the cookie the
page's own address sets); WebSocket requests from another origin are refused; the page
can only act on its own live run (no paths, no files: results are saved in the
server's folder under names it chooses), and every value it sends is checked here.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import logging
import secrets
import sys
import time
import uuid
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, PlainTextResponse
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from modworm._errors import ModwormError
from modworm.explore._page import SPEEDS, hello_message
from modworm.explore.replay import ReplaySession
from modworm.explore.session import LiveSession

__all__ = ["EXPLORE_CHUNK_S", "ExploreConfig", "create_app", "session_factory"]

log = logging.getLogger("modworm.explore")
STATIC = Path(__file__).parent / "static"
COOKIE = "modworm-explore-token"
#: The live runs' chunk (s): a change applies at the next boundary, so the chunk bounds
#: the click-to-effect latency (with the page's buffer of 1.5 chunks; docs/explore.md).
EXPLORE_CHUNK_S = 0.05


@dataclasses.dataclass
class ExploreConfig:
    """What the server serves: ``make_session()`` builds one run (live or replay)."""

    make_session: Any
    token: str = dataclasses.field(default_factory=lambda: secrets.token_urlsafe(24))
    host: str = "127.0.0.1"
    port: int = 8787
    out_dir: Path = Path("explore-runs")
    max_sessions: int = 4
    grace_s: float = 30.0
    saved_on_shutdown: list = dataclasses.field(default_factory=list)


def _query_token(scope) -> str:
    q = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    return (q.get("token") or [""])[0]


def _cookie_token(scope) -> str:
    for k, v in scope.get("headers", []):
        if k == b"cookie":
            c = SimpleCookie()
            with contextlib.suppress(Exception):
                c.load(v.decode("latin-1"))
            if COOKIE in c:
                return c[COOKIE].value
    return ""


class TokenGuard:
    """ASGI middleware: refuse (403) any HTTP or WebSocket request without the token,
    and WebSocket requests whose Origin is not this server."""

    def __init__(self, app, config: ExploreConfig) -> None:
        self.app, self.config = app, config

    def _ok(self, scope) -> bool:
        want = self.config.token.encode()
        for got in (_query_token(scope), _cookie_token(scope)):
            if got and secrets.compare_digest(got.encode(), want):
                return True
        return False

    def _origin_ok(self, scope) -> bool:
        headers = dict(scope.get("headers", []))
        origin = headers.get(b"origin", b"").decode("latin-1")
        if not origin:
            return True  # not a browser (browsers always send it on WebSockets)
        host = headers.get(b"host", b"").decode("latin-1")
        return origin in (f"http://{host}", f"https://{host}")

    async def __call__(self, scope, receive, send):
        if scope["type"] == "http" and not self._ok(scope):
            refuse = PlainTextResponse(
                "403: this page needs the token of its address (the URL modworm explore "
                "printed)", 403,
            )  # fmt: skip
            await refuse(scope, receive, send)
            return
        if scope["type"] == "websocket" and not (self._ok(scope) and self._origin_ok(scope)):
            await send({"type": "websocket.close", "code": 1008})
            return
        await self.app(scope, receive, send)


class Runner:
    """One run and its play loop; survives a dropped connection for ``grace_s``."""

    def __init__(self, sid: str, session, config: ExploreConfig) -> None:
        self.sid, self.session, self.config = sid, session, config
        self.ws: WebSocket | None = None
        self.state = "paused"
        self.speed: Any = 1
        self.lock = asyncio.Lock()
        self.task: asyncio.Task | None = None
        self.detached_at: float | None = None
        self.was_playing = False
        self._rtf: list[tuple[float, float]] = []

    async def send(self, msg: dict) -> None:
        if self.ws is not None:
            with contextlib.suppress(Exception):
                await self.ws.send_text(json.dumps(msg, allow_nan=False))

    async def greet(self) -> None:
        """``hello`` and the frame of the current state (the page draws it at once)."""
        s = self.session
        await self.send(hello_message(s, self))
        await self.send_frames(await asyncio.to_thread(s.current_frame))

    async def send_frames(self, frames: list[dict], rtf: float = 0.0) -> None:
        """A ``frames`` message: the frames with the run's ablations and currents now."""
        s = self.session
        await self.send({"type": "frames", "frames": frames, "ablated": s.ablated_names(),
                         "currents": s.currents_now(), "rtf": round(rtf, 2)})  # fmt: skip

    def status(self, message: str = "") -> dict:
        return {"type": "status", "state": self.state, "t": round(self.session.t_s, 6),
                "message": message}  # fmt: skip

    # ------------------------------------------------------------------ playing
    async def chunk(self) -> bool:
        """One chunk: advance, send its frames; False when the run cannot go on."""
        s = self.session
        t0 = time.perf_counter()
        async with self.lock:
            first = s.t_s == 0 and not getattr(s, "replay", False)
            if first:
                await self.send({**self.status("compiling the run (first chunk)…"),
                                 "state": "compiling"})  # fmt: skip
            frames = await asyncio.to_thread(s.advance)
        wall = time.perf_counter() - t0
        if frames and not first:
            self._rtf = (self._rtf + [(frames[-1]["t"] - frames[0]["t"] + s.dt_s, wall)])[-20:]
        sim = sum(a for a, _ in self._rtf)
        rtf = sim / max(sum(b for _, b in self._rtf), 1e-9) if self._rtf else 0.0
        if frames:
            await self.send_frames(frames, rtf)
        if first and self.state in ("playing", "paused"):
            await self.send(self.status())  # the "compiling" status ends
        if s.blown_up:
            self.state = "blown_up"
            await self.send(self.status(s.blowup_message()))
            return False
        if getattr(s, "ended", False):
            self.state = "ended"
            await self.send(self.status("the end of the result"))
            return False
        return True

    async def play(self) -> None:
        try:
            due = time.perf_counter()  # when the next chunk is due (absolute: no drift)
            while self.state == "playing":
                if not await self.chunk():
                    break
                now = time.perf_counter()
                if self.speed == "max":
                    due = now
                    await asyncio.sleep(0)
                    continue
                due = max(due + self.session.chunk_s / self.speed, now - self.session.chunk_s)
                await asyncio.sleep(max(0.0, due - now))
        except Exception as e:  # a fault in the run: pause and say so
            log.exception("live run failed")
            self.state = "paused"
            await self.send({"type": "error", "message": f"the run stopped: {e}"})
            await self.send(self.status())

    def start(self) -> None:
        if self.task is None or self.task.done():
            self.state = "playing"
            self.task = asyncio.create_task(self.play())

    async def pause(self) -> None:
        if self.state == "playing":
            self.state = "paused"
        if self.task is not None:
            await self.task

    # ------------------------------------------------------------------ messages
    async def handle(self, msg: Any) -> None:
        if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
            raise ModwormError('a message must be a JSON object with a "type".')
        kind = msg["type"]
        s = self.session
        if kind == "play":
            if self.state in ("blown_up", "ended"):
                raise ModwormError(f"the run has {self.state.replace('_', ' ')}; reset it first.")
            self.start()
        elif kind == "pause":
            await self.pause()
        elif kind == "step":
            await self.pause()
            if self.state == "paused":
                await self.chunk()
        elif kind == "reset":
            await self.pause()
            async with self.lock:
                await asyncio.to_thread(s.reset)
            self.state = "paused"
            self._rtf = []
            await self.greet()
        elif kind == "speed":
            if msg.get("value") not in SPEEDS:
                raise ModwormError(
                    f"speed must be one of {list(SPEEDS)}; got {msg.get('value')!r}."
                )
            self.speed = msg["value"]
        elif kind == "seek":
            await self.seek(msg.get("t"))
        elif kind == "save":
            async with self.lock:
                nc, toml = await asyncio.to_thread(s.save, self.config.out_dir)
            await self.send({"type": "saved", "result": str(nc), "spec": str(toml)})
        else:
            await self.intervene(kind, msg)
        await self.send(self.status())

    async def seek(self, t) -> None:
        s = self.session
        if not getattr(s, "replay", False):
            raise ModwormError("seek applies to a replayed result only.")
        await self.pause()
        await self.send_frames(s.seek(t))

    async def intervene(self, kind: str, msg: dict) -> None:
        s = self.session
        if getattr(s, "replay", False):
            raise ModwormError(f"{kind!r}: a replayed result cannot be changed; open its spec.")
        actions = {
            "current": lambda: s.set_current(msg.get("neurons"), msg.get("protocol", "constant"),
                                             msg.get("amplitude_pA"), msg.get("duration_s")),
            "ablate": lambda: s.ablate(msg.get("neurons")),
            "restore": lambda: s.restore(msg.get("neurons")),
            "environment": lambda: s.set_fluid(msg.get("value")),
            "feedback": lambda: s.set_feedback(msg.get("value")),
            "scenario_stimulus": lambda: s.set_scenario_stimulus(msg.get("value")),
        }  # fmt: skip
        if kind not in actions:
            known = ["play", "pause", "step", "reset", "speed", "seek", "save", *actions]
            raise ModwormError(f"unknown message type {kind!r}; known: {', '.join(known)}.")
        async with self.lock:
            t_apply = await asyncio.to_thread(actions[kind])
        neurons = msg.get("neurons") if kind in ("current", "ablate", "restore") else []
        await self.send({"type": "applied", "what": kind, "t_apply": round(t_apply, 6),
                         "neurons": neurons or []})  # fmt: skip


def create_app(config: ExploreConfig) -> Any:
    """The ASGI app (Starlette, wrapped in the token guard)."""
    runners: dict[str, Runner] = {}

    async def index(request: Request):
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        resp = HTMLResponse(html, headers={"Cache-Control": "no-store"})
        resp.set_cookie(COOKIE, config.token, httponly=True, samesite="strict")
        return resp

    async def static(request: Request):
        name = request.path_params["name"]
        path = (STATIC / name).resolve()
        if path.parent != STATIC.resolve() or not path.is_file():
            return PlainTextResponse("not found", 404)
        return FileResponse(path, headers={"Cache-Control": "no-store"})

    def reap() -> None:
        now = time.monotonic()
        for sid, r in list(runners.items()):
            if r.ws is None and r.detached_at is not None and now - r.detached_at > config.grace_s:
                del runners[sid]

    async def socket(ws: WebSocket):
        reap()
        sid = ws.query_params.get("session", "")
        runner = runners.get(sid)
        await ws.accept()
        if runner is not None and runner.ws is not None:
            # the page reconnects before its old socket is seen closed: it takes its run
            # over (only that page knows the run's id: another tab gets a run of its own)
            playing = runner.state == "playing"
            await runner.pause()
            runner.was_playing = runner.was_playing or playing
        if runner is None:
            if len(runners) >= config.max_sessions:
                await ws.send_text(json.dumps({"type": "error", "message":
                    f"{config.max_sessions} live runs are open (the limit, --max-sessions); "
                    "close a tab and reload."}))  # fmt: skip
                await ws.close()
                return
            sid = uuid.uuid4().hex
            session = await asyncio.to_thread(config.make_session)
            runner = runners[sid] = Runner(sid, session, config)
        runner.ws, runner.detached_at = ws, None
        await runner.greet()
        if runner.was_playing:
            runner.was_playing = False
            runner.start()
        try:
            while True:
                text = await ws.receive_text()
                try:
                    await runner.handle(json.loads(text))
                except (ModwormError, ValueError, TypeError) as e:
                    await runner.send({"type": "error", "message": str(e)})
                except Exception as e:  # a fault: say it, keep the page connected
                    log.exception("explore: message failed")
                    await runner.send({"type": "error", "message": f"internal error: {e!r}"})
        except WebSocketDisconnect:
            pass
        finally:
            if runner.ws is ws:  # not taken over by a reconnected page
                runner.was_playing = runner.state == "playing"
                await runner.pause()
                runner.ws, runner.detached_at = None, time.monotonic()

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        for r in list(runners.values()):
            await r.pause()
            if getattr(r.session, "replay", False) or r.session.t_s <= 0:
                continue
            try:
                stem = f"live-shutdown-{r.sid[:8]}"
                nc, toml = await asyncio.to_thread(r.session.save, config.out_dir, stem)
                config.saved_on_shutdown.append((nc, toml))
                print(f"modworm explore: saved the open live run to {nc} (spec {toml})",
                      file=sys.stderr)  # fmt: skip
            except Exception as e:  # never lose the message
                print(f"modworm explore: could not save a live run: {e}", file=sys.stderr)

    app = Starlette(
        routes=[Route("/", index), Route("/static/{name}", static),
                WebSocketRoute("/ws", socket)],
        lifespan=lifespan,
    )  # fmt: skip
    app.state.runners = runners
    return TokenGuard(app, config)


def session_factory(source: str, *, title: str = "", chunk_s: float | None = None):
    """``make_session`` for a scenario name, a spec file or a result file; ``chunk_s``:
    the live run's chunk (s; default :data:`EXPLORE_CHUNK_S`)."""
    from modworm.experiments.runner import load_spec

    if source.endswith(".nc"):
        return lambda: ReplaySession(source)
    spec = load_spec(source)
    chunk = EXPLORE_CHUNK_S if chunk_s is None else chunk_s
    if not 0.01 <= chunk <= 1.0:
        raise ModwormError(f"the chunk must be from 0.01 to 1 s; got {chunk!r}.")
    return lambda: LiveSession(spec, title=title, chunk_s=chunk)
