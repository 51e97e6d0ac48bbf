"""``modworm explore [SCENARIO | SPEC.toml | RESULT.nc]``: a live worm in the browser."""

from __future__ import annotations

import argparse
import socket
import sys
from pathlib import Path

from modworm._errors import ModwormError
from modworm.cli._flags import FORMATTER

EXAMPLES = """examples:
  modworm explore                          # the gentle posterior touch, live
  modworm explore riv-turns --no-browser   # print the address only
  modworm explore my-spec.toml --port 9000
  modworm explore result.nc                # replay a result (scrub through time)
  modworm explore --host 0.0.0.0 --token SECRET   # other machines: an explicit token"""

_LOCAL = ("127.0.0.1", "localhost", "::1")


def add_parser(subparsers) -> None:
    """Add ``modworm explore`` to the command line's subparsers."""
    p = subparsers.add_parser(
        "explore",
        help="a live worm in the browser: stimulate, ablate, watch, save (docs/explore.md)",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    p.add_argument("source", nargs="?", default="gentle-posterior", metavar="SOURCE",
                   help="a scenario name, a spec (.toml) or a result to replay (.nc); "
                   "default gentle-posterior")  # fmt: skip
    p.add_argument("--port", type=int, default=8787,
                   help="port (default 8787; the next free one if taken; 0: any)")  # fmt: skip
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; another needs --token)")  # fmt: skip
    p.add_argument("--token", default=None, help="the access token (default: a random one)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.add_argument("--out-dir", default="explore-runs",
                   help="folder for saved live runs (default ./explore-runs)")  # fmt: skip
    p.add_argument("--max-sessions", type=int, default=4,
                   help="live runs side by side (one per page; default 4)")  # fmt: skip
    p.add_argument("--chunk-s", type=float, default=None, metavar="S",
                   help="simulated seconds per chunk: changes apply at the next boundary "
                   "(default 0.05; 0.01 to 1)")  # fmt: skip
    p.set_defaults(func=run)


def _bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``port`` or the next free one (ten tries)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    last: OSError | None = None
    for p in [port] if port == 0 else range(port, port + 10):
        s = socket.socket(family, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, p))
            s.listen(64)
            return s
        except OSError as e:
            s.close()
            last = e
    raise ModwormError(f"no free port from {port} to {port + 9} on {host} ({last}); "
                       "give another with --port.")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    # heavy: loaded when the command runs (Starlette, uvicorn, the engine)
    try:
        import uvicorn

        from modworm.explore.server import ExploreConfig, create_app, session_factory
    except ImportError as e:
        raise ModwormError(
            f"modworm explore needs its extra ({e.name} is missing): "
            'pip install "modworm[explore]"'
        ) from None
    if args.host not in _LOCAL and not args.token:
        raise ModwormError(
            f"--host {args.host} makes the page reachable from other machines; give an "
            "explicit --token (a long random string) as well."
        )
    if args.max_sessions < 1:
        raise ModwormError(f"--max-sessions must be >= 1; got {args.max_sessions}.")
    make = session_factory(args.source, chunk_s=args.chunk_s)
    sock = _bind(args.host, args.port)
    port = sock.getsockname()[1]
    cfg = ExploreConfig(
        make_session=make, host=args.host, port=port, out_dir=Path(args.out_dir).resolve(),
        max_sessions=args.max_sessions,
    )  # fmt: skip
    if args.token:
        cfg.token = args.token
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    url = f"http://{shown}:{port}/?token={cfg.token}"
    print(f"modworm explore: {args.source} at\n  {url}\n(Ctrl-C stops the server and saves "
          f"the open live runs in {cfg.out_dir})", file=sys.stderr, flush=True)  # fmt: skip
    if not args.no_browser:
        import webbrowser

        webbrowser.open(url)
    server = uvicorn.Server(uvicorn.Config(create_app(cfg), log_level="warning", lifespan="on"))
    server.run(sockets=[sock])
    return 0
