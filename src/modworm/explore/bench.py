"""``modworm bench explore``: the live page measured in headless Chromium (docs/explore.md).

The server runs in this process (a thread, as ``modworm explore`` runs it); the page is
the packaged one, driven by Playwright on the system's Chromium. Three numbers, as the
page itself reports them (``window.explore``):

- **frames per second**: the page's draws of worm (every draw) and neuron map, raster
  and traces (at most 30 a second), counted over the last second, sampled twice a second;
- **real-time factor**: simulated seconds per wall second, both as *delivered* (the
  simulation time drawn, over the wall time; ≈ the chosen speed when the machine keeps
  up) and as *compute* (the server's simulated seconds per second spent computing, over
  its last 20 chunks: the headroom);
- **click-to-effect latency**: from the click on "apply" to the first drawn frame at or
  after the time the server applied the change (the next chunk boundary).

Chunks of ``modworm explore``'s default (0.05 s) unless told; the speed is 1× for the
delivered rate and the latency, "max" for the compute rate. Compilation (the first
chunk) is timed apart and excluded.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from modworm._errors import ModwormError

__all__ = ["bench_explore"]

_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-background-networking", "--disable-component-update"]  # fmt: skip


def _chromium(path: str | None) -> str:
    from modworm.report._browser import find_chromium

    found = path or find_chromium()
    if not found:
        raise ModwormError(
            "modworm bench explore needs a Chromium (chromium, chromium-browser or "
            "google-chrome on PATH, or --chromium PATH); Debian: apt-get install chromium."
        )
    return found


def _sample(page, seconds: float) -> list[dict]:
    """``(wall, simulated t drawn, fps, compute rtf)`` twice a second for ``seconds``."""
    out = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        page.wait_for_timeout(500)
        s = page.evaluate(
            "({t: window.explore.lastFrame.t, fps: window.explore.fps,"
            " rtf: window.explore.lastFrame.rtf || 0, state: window.explore.state})"
        )
        s["wall"] = time.perf_counter()
        out.append(s)
        if s["state"] not in ("playing", "compiling"):
            raise ModwormError(f"the live run stopped while measuring (state {s['state']!r}).")
    return out


def _summary(samples: list[dict], what: str, speed) -> dict:
    steady = samples[2:] or samples  # the first second settles the page's clock
    fps = [s["fps"] for s in steady]
    dt_sim = steady[-1]["t"] - steady[0]["t"]
    dt_wall = steady[-1]["wall"] - steady[0]["wall"]
    return {
        "case": what,
        "speed": speed,
        "fps_median": float(statistics.median(fps)),
        "fps_min": float(min(fps)),
        "delivered_x_real_time": dt_sim / dt_wall if dt_wall > 0 else 0.0,
        "compute_x_real_time": float(statistics.median(s["rtf"] for s in steady)),
        "wall_s": dt_wall,
    }


def bench_explore(
    source: str = "gentle-posterior",
    *,
    seconds: float = 10.0,
    clicks: int = 8,
    chromium: str | None = None,
    chunk_s: float | None = None,
):
    """Measure the live page on ``source`` (a scenario or spec): fps, real-time factors,
    click-to-effect latency. Returns a :class:`modworm.bench.BenchReport`."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise ModwormError(
            "modworm bench explore drives Chromium through Playwright: pip install "
            'playwright (or "modworm[test]"); no browser download is needed.'
        ) from None
    from modworm.bench import BenchReport, _machine
    from modworm.explore._serve import Served
    from modworm.explore.server import EXPLORE_CHUNK_S, session_factory

    exe = _chromium(chromium)
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="modworm-bench-explore-") as tmp:
        served = Served(session_factory(source, chunk_s=chunk_s), Path(tmp))
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=exe, args=_ARGS, headless=True)
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                errors: list[str] = []
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.goto(served.url)
                page.wait_for_function("window.explore && window.explore.ready", timeout=60_000)
                # compilation: from play to the first simulated frame
                t0 = time.perf_counter()
                page.click("#play")
                page.wait_for_function("window.explore.lastFrame.t > 0.05", timeout=300_000)
                rows.append({"case": "first chunk (compilation)",
                             "wall_s": time.perf_counter() - t0})  # fmt: skip
                page.wait_for_timeout(1000)
                rows.append(_summary(_sample(page, seconds), "live, no input", 1))
                rows.append(_latency(page, clicks))
                page.select_option("#speed", "max")
                rows.append(_summary(_sample(page, seconds), "as fast as it runs", "max"))
                page.click("#pause")
                browser.close()
        finally:
            served.stop()
    if errors:
        raise ModwormError(f"the page raised errors while measuring: {errors[:3]}")
    chunk = EXPLORE_CHUNK_S if chunk_s is None else chunk_s
    return BenchReport(name=f"explore ({source}, chunks of {chunk:g} s)", rows=rows,
                       machine=_machine())  # fmt: skip


def _latency(page, clicks: int) -> dict:
    """Click "apply" (PLML, PLMR; 3000 then 0 pA, alternating) ``clicks`` times, one a
    second, at 1×; the page's latencies of those clicks."""
    page.fill("#search", "PLM")
    page.press("#search", "Enter")
    n0 = page.evaluate("window.explore.clickLatencies.length")
    samples = []
    for i in range(clicks):
        page.fill("#amplitude", "3000" if i % 2 == 0 else "0")
        page.click("#apply-current")
        page.wait_for_timeout(1000)
        samples.append(page.evaluate("window.explore.fps"))
    page.wait_for_function(f"window.explore.clickLatencies.length >= {n0 + clicks}",
                           timeout=30_000)  # fmt: skip
    ms = page.evaluate(f"window.explore.clickLatencies.slice({n0})")
    ack = page.evaluate(f"window.explore.ackLatencies.slice({n0})")
    ahead = page.evaluate(f"window.explore.aheadAtAck.slice({n0})")
    return {
        "case": f"click to effect, {clicks} clicks at 1x",
        "latency_ms_median": float(statistics.median(ms)),
        "latency_ms_max": float(max(ms)),
        "answer_ms_median": float(statistics.median(ack)),
        "ahead_ms_median": 1000.0 * float(statistics.median(ahead)),
        "fps_median": float(statistics.median(samples)),
    }
