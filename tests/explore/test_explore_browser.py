"""``modworm explore``'s page in headless Chromium, against a server speaking the protocol.

The server is the ``explore_server`` fixture: ``(base_url_with_token, token)``. One browser
and one page for the module; the tests run in order on the same live run (select, current,
play, ablate, save). Skips when Playwright (Python) or a Chromium binary is missing.
Set MODWORM_EXPLORE_SCREENSHOT=FILE to keep the screenshot.
"""

from __future__ import annotations

import json
import math
import os
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import pytest

from modworm.report._browser import find_chromium

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the environment
    sync_playwright = None

CHROMIUM = "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else find_chromium()
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update",
        "--disable-sync"]  # fmt: skip
LOCAL = {"127.0.0.1", "localhost", "::1", "[::1]"}
CRAWL_TIMEOUT_MS = 60_000  # the real simulation on a loaded 2-core machine

pytestmark = [
    pytest.mark.skipif(
        sync_playwright is None,
        reason="Playwright for Python is not installed (pip install playwright; no browser "
        "download needed: the tests use the system Chromium)",
    ),
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no Chromium binary (chromium, chromium-browser, google-chrome); Debian: "
        "apt-get install -y chromium",
    ),
]


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


def _open(browser, url: str) -> SimpleNamespace:
    """A 1280 x 800 page at ``url`` with its errors and request addresses collected; waits
    until the page says it is ready (hello arrived, first frame drawn)."""
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    urls: list[str] = []
    page.on("console", lambda m: errors.append(f"console: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"pageerror: {e}"))
    page.on("request", lambda r: urls.append(r.url))
    page.on("websocket", lambda w: urls.append(w.url))
    page.goto(url)
    page.wait_for_function("window.explore && window.explore.ready === true", timeout=60_000)
    return SimpleNamespace(page=page, errors=errors, urls=urls)


@pytest.fixture(scope="module")
def explore(browser, explore_server):
    url, token = explore_server
    p = _open(browser, url)
    p.url, p.token = url, token
    yield p
    p.page.close()


def _js(page, expr: str):
    return page.evaluate(expr)


def _select_via_search(page, query: str) -> list[str]:
    page.fill("#search", query)
    page.press("#search", "Enter")
    return _js(page, "window.explore.selected.slice()")


def test_page_is_ready(explore):
    page = explore.page
    hello = _js(page, "window.explore.hello")
    assert hello["mode"] == "live"
    assert len(hello["neurons"]) == 279
    assert set(hello["motor_order"]) <= {n["name"] for n in hello["neurons"]}
    for sel in ("#worm", "#neuron-map", "#raster", "#traces", "#search", "#selection",
                "#amplitude", "#protocol", "#pulse-duration", "#apply-current", "#clear-current",
                "#ablate", "#restore", "#play", "#pause", "#step", "#reset", "#speed",
                "#environment", "#feedback", "#scenario-stimulus", "#save", "#saved",
                "#messages", "#readout-speed", "#readout-heading", "#readout-time",
                "#readout-fps", "#readout-rtf", "#state", "#scrub"):  # fmt: skip
        assert page.query_selector(sel) is not None, sel
    frame = _js(page, "window.explore.lastFrame")
    assert len(frame["dV"]) == 279 and len(frame["x"]) == len(frame["y"]) > 2
    float(page.text_content("#readout-time"))
    float(page.text_content("#readout-speed"))


def test_current_on_plm_makes_the_worm_crawl(explore):
    page = explore.page
    assert _select_via_search(page, "PLM") == ["PLML", "PLMR"]
    page.fill("#amplitude", "3000")
    page.select_option("#protocol", "constant")
    page.click("#apply-current")
    com0 = _js(page, "window.explore.lastFrame.com")
    page.click("#play")
    page.wait_for_function(
        """([x0, y0]) => {
            const e = window.explore, f = e.lastFrame;
            const v = parseFloat(document.getElementById('readout-speed').textContent);
            return f && v > 0 && Math.hypot(f.com[0] - x0, f.com[1] - y0) > 0.02;
        }""",
        arg=com0,
        timeout=CRAWL_TIMEOUT_MS,
    )
    frame = _js(page, "window.explore.lastFrame")
    assert frame["currents"].get("PLML") == pytest.approx(3000)
    assert frame["currents"].get("PLMR") == pytest.approx(3000)
    assert page.text_content("#state") == "playing"
    assert _js(page, "window.explore.clickLatencies.length") >= 1
    assert all(ms > 0 for ms in _js(page, "window.explore.clickLatencies"))


def test_frames_keep_being_drawn(explore):
    """While playing, the page keeps drawing frames and counts them (the frame rate
    itself is measured by ``modworm bench explore``, not asserted here)."""
    page = explore.page
    n0 = _js(page, "window.explore.framesDrawn")
    page.wait_for_function(f"window.explore.framesDrawn >= {n0 + 10} && window.explore.fps > 0",
                           timeout=CRAWL_TIMEOUT_MS)  # fmt: skip
    assert int(page.text_content("#readout-fps")) > 0


def test_pause_and_step(explore):
    page = explore.page
    page.click("#pause")
    page.wait_for_function("document.getElementById('state').textContent === 'paused'")
    page.wait_for_timeout(300)  # the last frames of the queue play out
    t0 = _js(page, "window.explore.lastFrame.t")
    page.click("#step")
    page.wait_for_function(f"window.explore.lastFrame.t > {t0} + 1e-9", timeout=CRAWL_TIMEOUT_MS)
    page.click("#play")
    page.wait_for_function("document.getElementById('state').textContent === 'playing'")


def test_ablate_through_the_ui(explore):
    page = explore.page
    assert _select_via_search(page, "AVA") == ["AVAL", "AVAR"]
    n_lat = _js(page, "window.explore.clickLatencies.length")
    page.click("#ablate")
    page.wait_for_function(
        "['AVAL', 'AVAR'].every(n => (window.explore.lastFrame.ablated || []).includes(n))",
        timeout=CRAWL_TIMEOUT_MS,
    )
    page.wait_for_function(f"window.explore.clickLatencies.length > {n_lat}", timeout=30_000)
    chips = page.query_selector_all("#selection .chip.ablated")
    assert len(chips) == 2


def test_server_validation_error_is_shown(explore):
    page = explore.page
    limit = _js(page, "window.explore.hello.current_limit_pA")
    _select_via_search(page, "PLML")
    page.fill("#amplitude", str(10 * limit + 1))
    page.click("#apply-current")
    page.wait_for_selector("#messages li.error", timeout=30_000)
    assert page.is_visible("#messages li.error")
    page.fill("#amplitude", "3000")


def test_reconnect_continues_the_run(explore):
    page = explore.page
    t0 = _js(page, "window.explore.lastFrame.t")
    _js(page, "window.explore.socket.close()")
    page.wait_for_function(
        "document.getElementById('connection').textContent.startsWith('reconnecting')"
    )
    page.wait_for_function("window.explore.connected && window.explore.reconnects >= 1",
                           timeout=30_000)  # fmt: skip
    page.wait_for_function(f"window.explore.lastFrame.t > {t0}", timeout=CRAWL_TIMEOUT_MS)
    assert page.text_content("#connection") == ""


def test_save_shows_the_paths(explore):
    page = explore.page
    page.click("#save")
    page.wait_for_selector("#saved .saved-result", timeout=120_000)
    result = page.get_attribute("#saved .saved-result", "data-path")
    spec = page.get_attribute("#saved .saved-spec", "data-path")
    assert result and spec
    assert result in page.text_content("#saved")
    assert Path(result).exists() and Path(spec).exists()  # the server runs on this machine
    explore.saved = (Path(result), Path(spec))


def test_the_saved_spec_reruns_the_live_run_bit_for_bit_on_the_command_line(explore):
    """``modworm run live.toml`` (a new process) reproduces what the page ran: the current
    into PLML/PLMR, the ablation of AVAL/AVAR, the pauses and the reconnect."""
    import subprocess
    import sys

    import numpy as np
    import xarray as xr

    from modworm.experiments import RunSpec

    result, spec_path = explore.saved
    spec = RunSpec.from_toml(spec_path)
    assert any(e.ablate == ("AVAL", "AVAR") for e in spec.events)
    assert any(p.PROTOCOL == "constant" and set(p.neurons) == {"PLML", "PLMR"}
               for p in spec.stimulus)  # fmt: skip
    cmd = [sys.executable, "-m", "modworm.cli", "run", str(spec_path), "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    live, again = xr.load_dataset(result), xr.load_dataset(spec.output.file)
    assert live.sizes["time"] == again.sizes["time"] > 100
    for name in ("V", "s", "Vth", "muscle_force", "V_E", "body_state", "stimulus"):
        assert np.array_equal(live[name].values, again[name].values), name


def test_requests_need_the_token(explore):
    parts = urllib.parse.urlsplit(explore.url)
    origin = f"{parts.scheme}://{parts.netloc}"
    for path in ("/", "/?token=wrong" + explore.token[:4], "/static/app.js", "/static/style.css"):
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(origin + path, timeout=10)
        assert err.value.code == 403, path
    with urllib.request.urlopen(explore.url, timeout=10) as r:
        assert r.status == 200


def test_no_console_errors_and_nothing_leaves_the_machine(explore, tmp_path):
    page = explore.page
    shot = Path(os.environ.get("MODWORM_EXPLORE_SCREENSHOT", tmp_path / "explore.png"))
    shot.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 5000
    # the error of test_server_validation_error_is_shown is on the page, not in the console
    assert explore.errors == [], explore.errors
    hosts = {urllib.parse.urlsplit(u).hostname for u in explore.urls
             if urllib.parse.urlsplit(u).scheme not in ("data", "blob", "about")}  # fmt: skip
    assert hosts and hosts <= LOCAL, sorted(hosts)
    token = urllib.parse.quote(explore.token)
    http = [u for u in explore.urls if u.startswith(("http:", "https:", "ws:", "wss:"))]
    assert all(f"token={token}" in u for u in http), [u for u in http if token not in u]
    assert not math.isnan(_js(page, "window.explore.fps"))
    json.dumps(_js(page, "window.explore.lastFrame"))  # plain data


def test_replay_page(browser, explore_replay_server):
    """A replay: play/pause and the scrubber; the intervention controls are hidden."""
    url, _ = explore_replay_server
    p = _open(browser, url)
    page = p.page
    try:
        assert _js(page, "window.explore.hello.mode") == "replay"
        duration = _js(page, "window.explore.hello.duration_s")
        assert page.is_visible("#scrub") and page.is_visible("#play")
        for sel in ("#apply-current", "#ablate", "#restore", "#save", "#step", "#reset"):
            assert page.is_hidden(sel), sel
        assert float(page.get_attribute("#scrub", "max")) == pytest.approx(duration)
        page.click("#play")
        page.wait_for_function("window.explore.lastFrame.t > 0.3", timeout=CRAWL_TIMEOUT_MS)
        page.click("#pause")
        target = round(duration / 2, 2)
        page.eval_on_selector(
            "#scrub",
            "(el, t) => { el.value = String(t); el.dispatchEvent(new Event('change')); }",
            target,
        )
        page.wait_for_function(
            f"Math.abs(window.explore.lastFrame.t - {target}) < 0.05", timeout=CRAWL_TIMEOUT_MS
        )
        assert p.errors == [], p.errors
    finally:
        page.close()


def test_ctrl_c_saves_the_open_live_run_and_says_where(explore, explore_live):
    """Last: stops the server. The open live run (the page's) is saved on Ctrl-C."""
    import re

    assert explore_live.interrupt() in (0, 130)  # 130: the shell convention for Ctrl-C
    err = explore_live.stderr()
    m = re.search(r"saved the open live run to (\S+\.nc) \(spec (\S+\.toml)\)", err)
    assert m, err[-2000:]
    assert Path(m.group(1)).exists() and Path(m.group(2)).exists()
