// modworm explore: the page of a live (or replayed) simulation. Plain JS, no dependencies.
// Protocol: JSON messages over ws(s)://host/ws?token=TOKEN (see the package's explore docs).
"use strict";
(function () {
  const TOKEN = new URLSearchParams(location.search).get("token") || "";
  const WINDOW_S = 5; // the raster's and the traces' time window
  const PANEL_HZ = 30; // the neuron map, the raster and the traces: redrawn at most this often
  const MAX_TRACES = 8;
  const TRACE_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
    "#8c564b", "#e377c2"];
  const $ = (id) => document.getElementById(id);

  const E = {
    selected: [], lastFrame: null, framesDrawn: 0, fps: 0, ready: false, clickLatencies: [], ackLatencies: [], aheadAtAck: [],
    hello: null, state: "connecting", connected: false, reconnects: 0,
    select: (names) => setSelection(names), drawMs: {}, skip: {}, // skip: drawers off (diagnostics)
  };
  window.explore = E;

  // ---- state ------------------------------------------------------------------------------
  let hello = null;
  let names = [], groups = [], index = new Map(), motorRows = [];
  let mapPos = []; // [x_css, y_css] of each neuron on the map
  let highlight = new Set(); // search matches
  let queue = []; // frames received, not yet drawn (each carries its batch's meta)
  let history = []; // drawn frames of the last WINDOW_S (+ margin)
  let trail = []; // COM path [x, y] in mm
  let clock = null; // playback simulation time
  let lastTs = null, lastReceivedT = null, discontinuity = false;
  const arrival = { last: null, rate: null, gap: null };
  let spacing = 0.01; // simulation time between two frames (from the batches; hello.dt_s)
  E.arrival = arrival; // diagnostics
  E.historySpan = () => (history.length ? [history[0].t, history[history.length - 1].t, history.length] : null);
  let fixedView = null;
  let pending = []; // clicks waiting for their effect {what, t0, tApply}
  let drawTimes = [];
  let dirty = true;
  let ws = null, backoff = 0.5, reconnectTimer = null, sessionId = "";

  // ---- colours ----------------------------------------------------------------------------
  const RDBU = [[5, 48, 97], [33, 102, 172], [67, 147, 195], [146, 197, 222], [209, 229, 240],
    [247, 247, 247], [253, 219, 199], [244, 165, 130], [214, 96, 77], [178, 24, 43], [103, 0, 31]];
  const LUT = [];
  for (let i = 0; i < 256; i++) {
    const u = (i / 255) * (RDBU.length - 1), k = Math.min(RDBU.length - 2, Math.floor(u)), f = u - k;
    LUT.push(RDBU[k].map((c, j) => Math.round(c + (RDBU[k + 1][j] - c) * f)));
  }
  const LUT_CSS = LUT.map((c) => `rgb(${c[0]},${c[1]},${c[2]})`);
  function dvRange() {
    const r = parseFloat($("dv-range").value);
    return isFinite(r) && r > 0 ? r : 20;
  }
  function lutIndex(v, r) {
    if (!isFinite(v)) return 127;
    const u = Math.max(-1, Math.min(1, v / r));
    return Math.round((u + 1) * 127.5);
  }

  // ---- messages ---------------------------------------------------------------------------
  function note(text, kind) {
    const li = document.createElement("li");
    li.className = kind || "info";
    const tm = document.createElement("time");
    tm.textContent = new Date().toLocaleTimeString();
    li.append(tm, document.createTextNode(text));
    const ul = $("messages");
    ul.prepend(li);
    while (ul.children.length > 30) ul.lastChild.remove();
  }

  function send(obj) {
    if (!ws || ws.readyState !== WebSocket.OPEN) {
      note("not connected: " + obj.type + " not sent", "warn");
      return false;
    }
    ws.send(JSON.stringify(obj));
    return true;
  }

  // ---- connection ---------------------------------------------------------------------------
  function connect() {
    const url = new URL("ws", location.href);
    url.protocol = location.protocol === "https:" ? "wss:" : "ws:";
    // the run's id (hello.session): a reconnecting page continues its own live run
    url.search = "?token=" + encodeURIComponent(TOKEN) +
      (sessionId ? "&session=" + encodeURIComponent(sessionId) : "");
    url.hash = "";
    ws = new WebSocket(url.href);
    E.socket = ws;
    ws.onopen = () => {
      backoff = 0.5;
      E.connected = true;
      document.body.classList.remove("disconnected");
      $("connection").textContent = "";
    };
    ws.onmessage = (ev) => {
      let m;
      try { m = JSON.parse(ev.data); } catch (e) { note("bad message from the server", "error"); return; }
      handle(m);
    };
    ws.onclose = () => {
      E.connected = false;
      document.body.classList.add("disconnected");
      const wait = backoff;
      backoff = Math.min(30, backoff * 2);
      $("connection").textContent = `reconnecting… (${wait < 1 ? wait.toFixed(1) : wait.toFixed(0)} s)`;
      clearTimeout(reconnectTimer);
      reconnectTimer = setTimeout(() => { E.reconnects++; connect(); }, wait * 1000);
    };
    ws.onerror = () => {}; // onclose follows
  }

  function handle(m) {
    switch (m.type) {
      case "hello": onHello(m); break;
      case "frames": onFrames(m); break;
      case "status": onStatus(m); break;
      case "applied": onApplied(m); break;
      case "error":
        note(m.message || "error", "error");
        dropPending();
        break;
      case "saved": onSaved(m); break;
      default: break; // unknown types are ignored (newer servers)
    }
  }

  // ---- hello --------------------------------------------------------------------------------
  function fillSelect(sel, values, current) {
    sel.innerHTML = "";
    for (const v of values) {
      const o = document.createElement("option");
      o.value = String(v);
      o.textContent = typeof v === "number" ? v + "×" : String(v);
      sel.append(o);
    }
    if (current !== undefined && current !== null) sel.value = String(current);
  }

  function onHello(m) {
    const same = hello && hello.neurons.length === m.neurons.length &&
      hello.neurons.every((n, i) => n.name === m.neurons[i].name);
    hello = m;
    E.hello = m;
    if (m.session) sessionId = String(m.session);
    if (typeof m.dt_s === "number" && m.dt_s > 0) spacing = m.dt_s;
    document.title = "modworm explore" + (m.title ? " – " + m.title : "");
    $("run-title").textContent = m.title || "";
    if (!same) {
      names = m.neurons.map((n) => n.name);
      groups = m.neurons.map((n) => n.group);
      index = new Map(names.map((n, i) => [n, i]));
      motorRows = (m.motor_order || []).map((n) => index.get(n)).filter((i) => i !== undefined);
      E.selected = E.selected.filter((n) => index.has(n));
      layoutMap();
    }
    const s = m.settings || {};
    fillSelect($("speed"), m.speeds || [0.25, 0.5, 1, 2, 4, "max"], s.speed ?? 1);
    fillSelect($("environment"), m.environments || ["agar", "water"], s.environment);
    fillSelect($("protocol"), m.protocols || ["constant", "step", "pulse"], $("protocol").value || undefined);
    $("feedback").checked = s.feedback !== false;
    $("scenario-stimulus").checked = s.scenario_stimulus !== false;
    const lim = m.current_limit_pA;
    if (typeof lim === "number") {
      $("amplitude").min = String(-lim);
      $("amplitude").max = String(lim);
      $("limit").textContent = `|current| ≤ ${lim} pA`;
    }
    const replay = m.mode === "replay";
    document.body.classList.toggle("replay", replay);
    for (const el of document.querySelectorAll(".live-only, .live-only *")) {
      if ("disabled" in el) el.disabled = replay;
    }
    if (replay) {
      const sc = $("scrub");
      sc.max = String(m.duration_s || 0);
      sc.step = String(m.dt_s || 0.01);
    }
    setState(m.state || "paused");
    updatePulse();
    renderSelection();
    dirty = true;
  }

  let beforeCompiling = "paused";
  function setState(st) {
    // "compiling" (the first chunk) is transient: the first frames end it (see onFrames)
    if (st === "compiling" && E.state !== "compiling") beforeCompiling = E.state;
    E.state = st;
    $("state").textContent = st;
  }

  // ---- frames -------------------------------------------------------------------------------
  function onFrames(m) {
    const meta = { ablated: m.ablated || [], currents: m.currents || {}, rtf: m.rtf };
    const fr = m.frames || [];
    if (!fr.length) return;
    if (E.state === "compiling") setState(beforeCompiling);
    if (discontinuity || (lastReceivedT !== null && fr[0].t < lastReceivedT - 1e-9)) {
      queue = []; history = []; trail = []; clock = null; discontinuity = false;
      arrival.last = null;
    }
    for (const f of fr) {
      f.ablated = meta.ablated;
      f.currents = meta.currents;
      f.rtf = meta.rtf;
      queue.push(f);
    }
    // how fast the simulation arrives (simulation s per real s) and how much per message
    const now = performance.now() / 1000;
    const span = lastReceivedT === null ? 0 : fr[fr.length - 1].t - lastReceivedT;
    if (arrival.last !== null && now - arrival.last < 2 && span > 0) {
      const inst = span / Math.max(1e-3, now - arrival.last);
      arrival.rate = arrival.rate === null ? inst : 0.8 * arrival.rate + 0.2 * inst;
      arrival.gap = arrival.gap === null ? span : 0.8 * arrival.gap + 0.2 * span;
    }
    arrival.last = now;
    lastReceivedT = fr[fr.length - 1].t;
    if (fr.length > 1) spacing = (fr[fr.length - 1].t - fr[0].t) / (fr.length - 1);
    if (typeof m.rtf === "number") $("readout-rtf").textContent = m.rtf.toFixed(2);
  }

  function speedValue() {
    const v = $("speed").value;
    return v === "max" ? "max" : parseFloat(v) || 1;
  }

  // The frames to draw now: paced by simulation time x speed, a little behind the newest so
  // batches play smoothly; at "max" the newest.
  // What to draw now: {view, real}, real the newest frame taken from the queue (or null),
  // view what is drawn: at "max" the newest frame; else the frames are paced by simulation
  // time x speed and the view between two frames is interpolated (smooth at any rate).
  function takeFrames(dtReal) {
    if (!queue.length) return null;
    const sp = speedValue();
    if (sp === "max" || clock === null) {
      const all = sp === "max" ? queue.splice(0) : queue.splice(0, 1);
      for (const g of all) consume(g);
      const f = all[all.length - 1];
      clock = f.t;
      return { view: f, real: f };
    }
    // Play at the chosen speed, or at the rate the simulation arrives when that is slower,
    // keeping about one message and a half in hand: the rate leans on how much is buffered.
    const chunk = Math.max((hello && hello.chunk_s) || 0.1, arrival.gap || 0);
    const target = 1.5 * chunk; // simulation seconds kept in hand
    const newest = queue[queue.length - 1].t;
    const buffered = newest - clock;
    if (buffered > Math.max(2 * sp, 6 * chunk)) clock = newest - target; // too far behind
    let rate = sp;
    if (E.state === "playing") {
      if (arrival.rate) rate = Math.min(sp, arrival.rate);
      rate *= Math.max(0.5, Math.min(2, 0.5 + 0.5 * (buffered / target)));
    }
    clock += dtReal * rate;
    let real = null;
    while (queue.length && queue[0].t <= clock + 1e-9) { real = queue.shift(); consume(real); }
    const prev = real || E.lastFrame, next = queue[0];
    // interpolate within the stream only (not across a gap: a reconnection, a jump)
    const gapOk = next && prev && next.t - prev.t <= 2.5 * spacing + 1e-9;
    if (gapOk && clock > prev.t && dtReal > 0) {
      return { view: lerpFrame(prev, next, (clock - prev.t) / (next.t - prev.t)), real };
    }
    return real ? { view: real, real } : null;
  }

  function lerpFrame(a, b, u) {
    const mix = (p, q) => (p && q && p.length === q.length ? p.map((v, i) => v + (q[i] - v) * u) : p);
    return Object.assign({}, a, {
      t: a.t + (b.t - a.t) * u, x: mix(a.x, b.x), y: mix(a.y, b.y), com: mix(a.com, b.com),
      dV: mix(a.dV, b.dV), interpolated: true,
    });
  }

  function consume(f) {
    history.push(f);
    while (history.length > 2 && history[0].t < f.t - WINDOW_S - 0.5) history.shift();
    if (f.com) {
      const last = trail[trail.length - 1];
      if (!last || Math.hypot(f.com[0] - last[0], f.com[1] - last[1]) > 0.002) {
        trail.push([f.com[0], f.com[1]]);
        if (trail.length > 20000) trail.splice(0, 5000);
      }
    }
  }

  function tick(ts) {
    const dtReal = lastTs === null ? 0 : Math.min(0.25, (ts - lastTs) / 1000);
    lastTs = ts;
    const got = hello ? takeFrames(dtReal) : null;
    if (got) {
      drawFrame(got.view, got.real);
      drawTimes.push(ts);
    } else if (dirty && E.lastView) {
      drawAll(E.lastView, true);
    }
    while (drawTimes.length && drawTimes[0] < ts - 1000) drawTimes.shift();
    E.fps = drawTimes.length;
    requestAnimationFrame(tick);
  }

  // view: what is drawn; real: the newest frame received and reached (window.explore.lastFrame)
  function drawFrame(view, real) {
    if (real) E.lastFrame = real;
    E.lastView = view;
    E.framesDrawn++;
    drawAll(view);
    if (real) checkLatency(real);
    if (hello && E.lastFrame && !E.ready) E.ready = true;
  }

  let lastReadout = 0;
  const DRAWERS = [["worm", (f) => drawWorm(f)], ["map", (f) => drawMap(f)],
    ["raster", (f) => drawRaster(f)], ["traces", (f) => drawTraces(f)]];
  let lastPanels = -1e9;
  function drawAll(f, force) {
    dirty = false;
    let t = performance.now();
    // the worm every frame; the panels at most PANEL_HZ (software canvases cost compositing)
    const panels = force || t - lastPanels >= 1000 / PANEL_HZ - 4;
    if (panels) lastPanels = t;
    for (const [k, fn] of DRAWERS) {
      if ((k !== "worm" && !panels) || E.skip[k]) continue;
      fn(f);
      const t2 = performance.now();
      E.drawMs[k] = 0.9 * (E.drawMs[k] || 0) + 0.1 * (t2 - t); // smoothed, for diagnostics
      t = t2;
    }
    const now = performance.now();
    if (now - lastReadout > 100) {
      lastReadout = now;
      $("readout-time").textContent = f.t.toFixed(2);
      $("readout-speed").textContent = (+f.speed_um_s || 0).toFixed(1);
      $("readout-heading").textContent = (+f.heading_deg || 0).toFixed(0);
      $("readout-fps").textContent = String(E.fps);
      if (hello && hello.mode === "replay" && !scrubbing) $("scrub").value = String(f.t);
      renderSelectionValues(f);
    }
  }

  // ---- status, applied, saved --------------------------------------------------------------
  function onStatus(m) {
    if (m.state !== E.state) arrival.last = null; // the gap before a state change says nothing
    setState(m.state);
    if (m.state === "blown_up") {
      note((m.message || "the simulation blew up") + " (press reset to start again)", "error");
    } else if (m.message) {
      note(m.message, m.state === "ended" ? "warn" : "info");
    }
  }

  function onApplied(m) {
    const p = pending.find((q) => q.what === m.what && q.tApply === null);
    if (p) {
      p.tApply = typeof m.t_apply === "number" ? m.t_apply : 0;
      E.ackLatencies.push(performance.now() - p.t0); // click to the server's answer
      E.aheadAtAck.push(p.tApply - (E.lastFrame ? E.lastFrame.t : 0)); // s still to draw
    }
    const who = m.neurons && m.neurons.length ? " " + m.neurons.join(", ") : "";
    note(`applied ${m.what}${who} from t = ${(+m.t_apply || 0).toFixed(2)} s`);
  }

  function dropPending() {
    for (let i = pending.length - 1; i >= 0; i--) {
      if (pending[i].tApply === null) { pending.splice(i, 1); return; }
    }
  }

  function checkLatency(f) {
    const now = performance.now();
    for (let i = 0; i < pending.length; i++) {
      const p = pending[i];
      if (p.tApply !== null && f.t >= p.tApply - 1e-9) {
        const ms = now - p.t0;
        E.clickLatencies.push(ms);
        $("readout-latency").textContent = ms.toFixed(0);
        pending.splice(i--, 1);
      }
    }
  }

  function onSaved(m) {
    const box = $("saved");
    box.innerHTML = "";
    for (const [label, key] of [["result", "result"], ["spec", "spec"]]) {
      if (!m[key]) continue;
      const div = document.createElement("div");
      div.className = "saved-" + key;
      div.dataset.path = m[key];
      div.textContent = `${label}: ${m[key]}`;
      box.append(div);
    }
    note("saved " + [m.result, m.spec].filter(Boolean).join(" and "));
  }

  // ---- selection ----------------------------------------------------------------------------
  function canonical(n) {
    if (index.has(n)) return n;
    const u = String(n).toUpperCase();
    return index.has(u) ? u : null;
  }

  function setSelection(list, add) {
    const out = add ? E.selected.slice() : [];
    for (const n of list) {
      const c = canonical(n);
      if (c === null) { note(`no neuron named ${n}`, "error"); continue; }
      if (!out.includes(c)) out.push(c);
    }
    E.selected = out;
    renderSelection();
    dirty = true;
    return out;
  }

  function toggleSelected(n) {
    const i = E.selected.indexOf(n);
    if (i >= 0) E.selected.splice(i, 1); else E.selected.push(n);
    E.selected = E.selected.slice();
    renderSelection();
    dirty = true;
  }

  function renderSelection() {
    const box = $("selection");
    box.innerHTML = "";
    if (!E.selected.length) {
      box.innerHTML = '<span class="hint">none: search or click the map</span>';
      return;
    }
    for (const n of E.selected) {
      const chip = document.createElement("span");
      chip.className = "chip";
      chip.dataset.name = n;
      const b = document.createElement("button");
      b.type = "button";
      b.title = "remove " + n;
      b.textContent = "×";
      b.onclick = () => toggleSelected(n);
      chip.append(document.createTextNode(n), document.createElement("small"), b);
      box.append(chip);
    }
    if (E.lastFrame) renderSelectionValues(E.lastFrame);
  }

  function renderSelectionValues(f) {
    const abl = new Set(f.ablated || []);
    for (const chip of $("selection").querySelectorAll(".chip")) {
      const n = chip.dataset.name, i = index.get(n);
      const cur = f.currents && f.currents[n];
      const dv = f.dV && i !== undefined ? f.dV[i] : null;
      chip.classList.toggle("ablated", abl.has(n));
      chip.querySelector("small").textContent =
        (dv !== null && dv !== undefined ? `${(+dv).toFixed(1)} mV` : "") + (cur ? ` · ${cur} pA` : "");
    }
  }

  function matchNames(q) {
    const terms = q.trim().split(/[\s,;]+/).filter(Boolean);
    const out = new Set();
    const GROUP = { sensory: "sensory", inter: "inter", interneuron: "inter", interneurons: "inter",
      motor: "motor", motorneuron: "motor", motorneurons: "motor" };
    for (const term of terms) {
      const lo = term.toLowerCase();
      if (GROUP[lo]) {
        groups.forEach((g, i) => { if (g === GROUP[lo]) out.add(names[i]); });
      } else if (lo === "ablated" && E.lastFrame) {
        for (const n of E.lastFrame.ablated || []) out.add(n);
      } else {
        const up = term.toUpperCase();
        for (const n of names) if (n.startsWith(up)) out.add(n);
      }
    }
    return names.filter((n) => out.has(n)); // catalogue order
  }

  function onSearch() {
    const q = $("search").value;
    const m = q.trim() ? matchNames(q) : [];
    highlight = new Set(m);
    $("search-count").textContent = q.trim() ? `${m.length} match${m.length === 1 ? "" : "es"}` : "";
    dirty = true;
    return m;
  }

  // ---- drawing helpers ----------------------------------------------------------------------
  function prepare(canvas) {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth || canvas.width, h = canvas.clientHeight || canvas.height;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    return [ctx, w, h];
  }

  function niceStep(raw, fine) {
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    const ks = fine ? [1, 1.5, 2, 2.5, 3, 4, 5, 6, 8, 10] : [1, 2, 5, 10];
    for (const k of ks) if (k * p >= raw) return +(k * p).toPrecision(3);
    return 10 * p;
  }

  // ---- the worm -----------------------------------------------------------------------------
  function wormExtent(f) {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    const pts = f.x.map((x, i) => [x, f.y[i]]).concat(trail);
    for (const [x, y] of pts) {
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
    return [x0, x1, y0, y1];
  }

  function fitFixed(f, w, h) {
    const L = (hello && hello.body_length_mm) || 1;
    const [x0, x1, y0, y1] = wormExtent(f);
    const span = Math.max(3 * L, (x1 - x0) * 1.3, (y1 - y0) * 1.3 * (w / h));
    fixedView = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, s: w / span };
  }

  function drawWorm(f) {
    const [ctx, w, h] = prepare($("worm"));
    if (!f || !f.x || !f.x.length) return;
    const L = (hello && hello.body_length_mm) || 1;
    const follow = $("view-follow").checked;
    let v;
    if (follow) {
      v = { cx: f.com ? f.com[0] : f.x[0], cy: f.com ? f.com[1] : f.y[0], s: Math.min(w, h) / (1.8 * L) };
    } else {
      if (!fixedView) fitFixed(f, w, h);
      v = fixedView;
      const [cx, cy] = f.com || [f.x[0], f.y[0]];
      const sx = w / 2 + (cx - v.cx) * v.s, sy = h / 2 - (cy - v.cy) * v.s;
      if (sx < 0 || sx > w || sy < 0 || sy > h) { fitFixed(f, w, h); v = fixedView; }
    }
    const X = (x) => w / 2 + (x - v.cx) * v.s, Y = (y) => h / 2 - (y - v.cy) * v.s;
    // grid (world frame, so it moves under a followed worm)
    const g = niceStep(70 / v.s);
    ctx.strokeStyle = "#e6e9ee";
    ctx.lineWidth = 1;
    ctx.beginPath();
    const wx0 = v.cx - w / 2 / v.s, wx1 = v.cx + w / 2 / v.s, wy0 = v.cy - h / 2 / v.s, wy1 = v.cy + h / 2 / v.s;
    for (let gx = Math.ceil(wx0 / g) * g; gx <= wx1; gx += g) { ctx.moveTo(X(gx), 0); ctx.lineTo(X(gx), h); }
    for (let gy = Math.ceil(wy0 / g) * g; gy <= wy1; gy += g) { ctx.moveTo(0, Y(gy)); ctx.lineTo(w, Y(gy)); }
    ctx.stroke();
    // centre-of-mass path
    if (trail.length > 1) {
      ctx.strokeStyle = "#7aa6e0";
      ctx.lineWidth = 2;
      ctx.beginPath();
      trail.forEach(([x, y], i) => (i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
      ctx.stroke();
    }
    // body
    const bw = Math.max(5, 0.075 * L * v.s);
    ctx.lineCap = "round";
    ctx.lineJoin = "round";
    ctx.beginPath();
    f.x.forEach((x, i) => (i ? ctx.lineTo(X(x), Y(f.y[i])) : ctx.moveTo(X(x), Y(f.y[i]))));
    ctx.strokeStyle = "#8a6d4a";
    ctx.lineWidth = bw;
    ctx.stroke();
    ctx.strokeStyle = "#c9a97e";
    ctx.lineWidth = bw * 0.55;
    ctx.stroke();
    // head
    ctx.fillStyle = "#c62828";
    ctx.beginPath();
    ctx.arc(X(f.x[0]), Y(f.y[0]), Math.max(3.5, bw * 0.55), 0, 2 * Math.PI);
    ctx.fill();
    if (f.com) {
      ctx.fillStyle = "#1d4f9c";
      ctx.beginPath();
      ctx.arc(X(f.com[0]), Y(f.com[1]), 3, 0, 2 * Math.PI);
      ctx.fill();
    }
    // scale bar
    const bar = niceStep(90 / v.s);
    ctx.fillStyle = "#1d2330";
    ctx.fillRect(16, h - 22, bar * v.s, 4);
    ctx.font = "12px system-ui, sans-serif";
    ctx.fillText(bar >= 0.1 ? `${bar} mm` : `${+(bar * 1000).toFixed(0)} µm`, 16, h - 28);
    ctx.font = "bold 14px system-ui, sans-serif";
    ctx.fillText(`t = ${f.t.toFixed(2)} s`, 14, 22);
    ctx.font = "12px system-ui, sans-serif";
    ctx.fillStyle = "#5d6675";
    const label = (follow ? "following the worm" : "fixed frame") + "  ·  head ●";
    ctx.fillText(label, w - ctx.measureText(label).width - 12, 20);
    if (E.state === "blown_up") {
      ctx.fillStyle = "#b3261e";
      ctx.font = "bold 16px system-ui, sans-serif";
      ctx.fillText("blown up: press reset", 14, 44);
    }
  }

  // ---- the neuron map -----------------------------------------------------------------------
  const MAP_PAD = { l: 14, r: 14, t: 10, b: 30 };
  function layoutMap() {
    if (!hello) return;
    const c = $("neuron-map");
    const w = c.clientWidth || c.width, h = c.clientHeight || c.height;
    const ax = ["x", "y", "z"];
    const range = (k) => {
      const v = hello.neurons.map((n) => +n[k]).filter(isFinite);
      return v.length ? Math.max(...v) - Math.min(...v) : 0;
    };
    // the longest axis is anterior-posterior, the next dorsoventral, the shortest lateral
    const order = ax.slice().sort((a, b) => range(b) - range(a));
    const ap = order[0], vert = $("map-axis").value === "lateral" ? order[2] : order[1];
    const xs = hello.neurons.map((n) => +n[ap] || 0), ys = hello.neurons.map((n) => +n[vert] || 0);
    const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
    const sx = (w - MAP_PAD.l - MAP_PAD.r) / (x1 - x0 || 1), sy = (h - MAP_PAD.t - MAP_PAD.b) / (y1 - y0 || 1);
    mapPos = xs.map((x, i) => [MAP_PAD.l + (x - x0) * sx, MAP_PAD.t + (y1 - ys[i]) * sy]);
    E.mapAxes = { ap, vertical: vert };
    dirty = true;
  }

  function ring(ctx, x, y, radius, color) {
    ctx.beginPath();
    ctx.arc(x, y, radius, 0, 2 * Math.PI);
    ctx.strokeStyle = color;
    ctx.lineWidth = 2;
    ctx.stroke();
  }

  function drawMap(f) {
    const [ctx, w, h] = prepare($("neuron-map"));
    if (!hello) return;
    const r = dvRange();
    const abl = new Set((f && f.ablated) || []);
    const sel = new Set(E.selected);
    const dv = (f && f.dV) || [];
    const order = names.map((_, i) => i).sort((a, b) =>
      (sel.has(names[a]) || highlight.has(names[a])) - (sel.has(names[b]) || highlight.has(names[b])));
    for (const i of order) {
      const [x, y] = mapPos[i], n = names[i];
      ctx.beginPath();
      ctx.arc(x, y, 4, 0, 2 * Math.PI);
      if (abl.has(n)) {
        ctx.strokeStyle = "#9aa0a8";
        ctx.lineWidth = 1.5;
        ctx.stroke();
      } else {
        ctx.fillStyle = LUT_CSS[lutIndex(dv[i], r)];
        ctx.fill();
        ctx.strokeStyle = "rgba(40,40,40,0.45)";
        ctx.lineWidth = 0.75;
        ctx.stroke();
      }
      if (highlight.has(n)) ring(ctx, x, y, 7, "#f0a400");
      if (sel.has(n)) ring(ctx, x, y, 8.5, "#111");
    }
    for (const n of E.selected) {
      const i = index.get(n);
      if (i === undefined) continue;
      ctx.fillStyle = "#111";
      ctx.font = "11px system-ui, sans-serif";
      const tw = ctx.measureText(n).width, [px, py] = mapPos[i];
      ctx.fillText(n, px + 9 + tw > w ? px - 9 - tw : px + 9, Math.max(10, py - 7));
    }
    // axis and legend (right to left: +r mV, the colour bar, −r, "ablated")
    ctx.fillStyle = "#5d6675";
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillText("anterior  ←  →  posterior", MAP_PAD.l, h - 8);
    const hi = `+${r} mV ΔV`, lo = `−${r}`, lw = 140, ly = h - 17;
    const lx = w - 8 - ctx.measureText(hi).width - 5 - lw;
    for (let k = 0; k < lw; k++) {
      ctx.fillStyle = LUT_CSS[Math.round((k / (lw - 1)) * 255)];
      ctx.fillRect(lx + k, ly, 1, 9);
    }
    ctx.strokeStyle = "#888";
    ctx.lineWidth = 1;
    ctx.strokeRect(lx, ly, lw, 9);
    ctx.fillStyle = "#1d2330";
    ctx.fillText(hi, lx + lw + 5, ly + 9);
    const lox = lx - 5 - ctx.measureText(lo).width;
    ctx.fillText(lo, lox, ly + 9);
    const ax = lox - 16 - ctx.measureText("ablated").width;
    ctx.beginPath();
    ctx.arc(ax, ly + 5, 4, 0, 2 * Math.PI);
    ctx.strokeStyle = "#9aa0a8";
    ctx.lineWidth = 1.5;
    ctx.stroke();
    ctx.fillStyle = "#5d6675";
    ctx.fillText("ablated", ax + 7, ly + 9);
  }

  function mapHits(ev) {
    const c = $("neuron-map"), b = c.getBoundingClientRect();
    const x = ev.clientX - b.left, y = ev.clientY - b.top;
    const hits = [];
    mapPos.forEach(([px, py], i) => {
      const d = Math.hypot(px - x, py - y);
      if (d <= 8) hits.push([d, i]);
    });
    hits.sort((a, b2) => a[0] - b2[0]);
    if (!hits.length) return [];
    const d0 = hits[0][0];
    return hits.filter((hh) => hh[0] <= d0 + 2).map((hh) => names[hh[1]]);
  }

  // ---- motor raster -------------------------------------------------------------------------
  const RASTER_COLS = 500;
  const rasterOff = document.createElement("canvas");
  let rasterImg = null;
  function drawRaster(f) {
    const [ctx, w, h] = prepare($("raster"));
    const rows = motorRows.length;
    if (!rows || !f) return;
    if (!rasterImg || rasterImg.height !== rows) {
      rasterOff.width = RASTER_COLS;
      rasterOff.height = rows;
      rasterImg = rasterOff.getContext("2d").createImageData(RASTER_COLS, rows);
    }
    const d = rasterImg.data;
    d.fill(0);
    const r = dvRange(), t1 = f.t, t0 = t1 - WINDOW_S;
    const col = (t) => Math.floor(((t - t0) / WINDOW_S) * RASTER_COLS);
    for (let k = 0; k < history.length; k++) {
      const hf = history[k];
      if (hf.t > t1 + 1e-9) break;
      if (hf.t < t0) continue;
      const c0 = Math.max(0, col(hf.t));
      const next = k + 1 < history.length && history[k + 1].t <= t1 + 1e-9 ? col(history[k + 1].t) : c0 + 1;
      const c1 = Math.min(RASTER_COLS, Math.max(c0 + 1, Math.min(next, c0 + 25)));
      const abl = hf.ablated && hf.ablated.length ? new Set(hf.ablated) : null;
      for (let row = 0; row < rows; row++) {
        const i = motorRows[row];
        const rgb = abl && abl.has(names[i]) ? [170, 170, 170] : LUT[lutIndex(hf.dV[i], r)];
        for (let c = c0; c < c1; c++) {
          const o = (row * RASTER_COLS + c) * 4;
          d[o] = rgb[0]; d[o + 1] = rgb[1]; d[o + 2] = rgb[2]; d[o + 3] = 255;
        }
      }
    }
    rasterOff.getContext("2d").putImageData(rasterImg, 0, 0);
    const L = 46, B = 16;
    ctx.imageSmoothingEnabled = false;
    ctx.fillStyle = "#eceff3";
    ctx.fillRect(L, 0, w - L - 4, h - B);
    ctx.drawImage(rasterOff, L, 0, w - L - 4, h - B);
    ctx.fillStyle = "#5d6675";
    ctx.font = "10px system-ui, sans-serif";
    const every = Math.max(1, Math.ceil(rows / ((h - B) / 12)));
    for (let row = 0; row < rows; row += every) {
      ctx.fillText(names[motorRows[row]], 2, Math.max(9, ((row + 0.5) / rows) * (h - B) + 3));
    }
    for (let s = 0; s <= WINDOW_S; s++) {
      const x = L + (s / WINDOW_S) * (w - L - 4);
      ctx.fillText(s === WINDOW_S ? "now" : `−${WINDOW_S - s} s`, Math.min(x - 8, w - 26), h - 3);
    }
  }

  // ---- traces -------------------------------------------------------------------------------
  function drawTraces(f) {
    const [ctx, w, h] = prepare($("traces"));
    const L = 40, B = 16, T = 6, R = 8;
    const shown = E.selected.slice(0, MAX_TRACES).map((n) => [n, index.get(n)]).filter((p) => p[1] !== undefined);
    ctx.fillStyle = "#5d6675";
    ctx.font = "11px system-ui, sans-serif";
    if (!shown.length || !f) {
      ctx.fillText("select neurons to see their ΔV", L + 10, h / 2);
      return;
    }
    const t1 = f.t, t0 = t1 - WINDOW_S;
    const vis = history.filter((hf) => hf.t >= t0 && hf.t <= t1 + 1e-9);
    let m = 2;
    for (const hf of vis) for (const [, i] of shown) m = Math.max(m, Math.abs(hf.dV[i]) || 0);
    m = niceStep(m * 1.05, true);
    const X = (t) => L + ((t - t0) / WINDOW_S) * (w - L - R), Y = (v) => T + (1 - (v + m) / (2 * m)) * (h - T - B);
    ctx.strokeStyle = "#d5d9e0";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (const v of [-m, 0, m]) { ctx.moveTo(L, Y(v)); ctx.lineTo(w - R, Y(v)); }
    ctx.stroke();
    ctx.fillText(`+${m}`, 4, Y(m) + 8);
    ctx.fillText("0 mV", 4, Y(0) + 4);
    ctx.fillText(`−${m}`, 4, Y(-m));
    for (let s = 0; s <= WINDOW_S; s++) {
      ctx.fillText(s === WINDOW_S ? "now" : `−${WINDOW_S - s} s`, Math.min(X(t0 + s) - 8, w - 26), h - 3);
    }
    shown.forEach(([n, i], k) => {
      ctx.strokeStyle = TRACE_COLOURS[k % TRACE_COLOURS.length];
      ctx.lineWidth = 1.6;
      ctx.beginPath();
      vis.forEach((hf, j) => {
        const x = X(hf.t), y = Y(Math.max(-m, Math.min(m, hf.dV[i])));
        if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      });
      ctx.stroke();
    });
    // legend
    let lx = L + 6;
    ctx.font = "11px system-ui, sans-serif";
    shown.forEach(([n], k) => {
      ctx.fillStyle = TRACE_COLOURS[k % TRACE_COLOURS.length];
      ctx.fillRect(lx, T + 3, 10, 3);
      ctx.fillStyle = "#1d2330";
      ctx.fillText(n, lx + 13, T + 9);
      lx += 18 + ctx.measureText(n).width;
    });
    if (E.selected.length > shown.length) {
      ctx.fillStyle = "#5d6675";
      ctx.fillText(`+${E.selected.length - shown.length} more`, lx, T + 9);
    }
  }

  // ---- controls -----------------------------------------------------------------------------
  function needSelection(what) {
    if (E.selected.length) return true;
    note(`select neurons first (${what})`, "error");
    return false;
  }

  function updatePulse() {
    const pulse = $("protocol").value === "pulse";
    $("pulse-duration").disabled = !pulse || (hello && hello.mode === "replay");
    $("pulse-label").style.opacity = pulse ? "1" : "0.45";
  }

  function clicked(what) {
    pending.push({ what, t0: performance.now(), tApply: null });
  }

  function wire() {
    $("play").onclick = () => send({ type: "play" });
    $("pause").onclick = () => send({ type: "pause" });
    $("step").onclick = () => send({ type: "step" });
    $("reset").onclick = () => { fixedView = null; send({ type: "reset" }); };
    $("save").onclick = () => send({ type: "save" });
    $("speed").onchange = () => { send({ type: "speed", value: speedValue() }); clock = null; };
    $("environment").onchange = () => send({ type: "environment", value: $("environment").value });
    $("feedback").onchange = () => send({ type: "feedback", value: $("feedback").checked });
    $("scenario-stimulus").onchange = () =>
      send({ type: "scenario_stimulus", value: $("scenario-stimulus").checked });
    $("protocol").onchange = updatePulse;
    $("apply-current").onclick = () => {
      if (!needSelection("current")) return;
      const amp = parseFloat($("amplitude").value);
      if (!isFinite(amp)) { note("the amplitude must be a number (pA)", "error"); return; }
      const msg = { type: "current", neurons: E.selected.slice(), protocol: $("protocol").value,
        amplitude_pA: amp };
      if (msg.protocol === "pulse") msg.duration_s = parseFloat($("pulse-duration").value);
      clicked("current");
      if (!send(msg)) pending.pop();
    };
    $("clear-current").onclick = () => {
      const cur = Object.keys((E.lastFrame && E.lastFrame.currents) || {});
      const who = E.selected.length ? E.selected.slice() : cur;
      if (!who.length) { note("no current to clear", "warn"); return; }
      send({ type: "current", neurons: who, protocol: "constant", amplitude_pA: 0 });
    };
    $("ablate").onclick = () => {
      if (!needSelection("ablate")) return;
      clicked("ablate");
      if (!send({ type: "ablate", neurons: E.selected.slice() })) pending.pop();
    };
    $("restore").onclick = () => {
      const who = E.selected.length ? E.selected.slice() : ((E.lastFrame && E.lastFrame.ablated) || []);
      if (!who.length) { note("nothing ablated to restore", "warn"); return; }
      clicked("restore");
      if (!send({ type: "restore", neurons: who })) pending.pop();
    };
    $("clear-selection").onclick = () => setSelection([]);
    $("search").addEventListener("input", onSearch);
    $("search").addEventListener("keydown", (ev) => {
      if (ev.key === "Enter") { ev.preventDefault(); setSelection(onSearch(), ev.shiftKey); }
      if (ev.key === "Escape") { $("search").value = ""; onSearch(); }
    });
    $("search-select").onclick = (ev) => setSelection(onSearch(), ev.shiftKey);
    $("dv-range").addEventListener("input", () => { dirty = true; });
    $("map-axis").onchange = layoutMap;
    for (const id of ["view-follow", "view-fixed"]) $(id).onchange = () => { fixedView = null; dirty = true; };
    $("fit").onclick = () => { fixedView = null; $("view-fixed").checked = true; dirty = true; };
    const map = $("neuron-map");
    map.addEventListener("click", (ev) => {
      const hits = mapHits(ev);
      if (!hits.length) return;
      let pick = hits[0];
      if (!ev.shiftKey && E.selected.length === 1) {
        const k = hits.indexOf(E.selected[0]);
        if (k >= 0) pick = hits[(k + 1) % hits.length];
      }
      if (ev.shiftKey) toggleSelected(pick); else setSelection([pick]);
    });
    map.addEventListener("mousemove", (ev) => {
      const hits = mapHits(ev), f = E.lastFrame;
      $("map-hover").textContent = hits.length
        ? hits.map((n) => {
          const i = index.get(n);
          const v = f && f.dV ? ` ${(+f.dV[i]).toFixed(1)} mV` : "";
          return `${n} (${groups[i]})${v}`;
        }).join(" · ")
        : "click a dot to select it (shift-click adds; click again cycles through overlapping ones)";
    });
    // replay: the scrubber seeks
    const sc = $("scrub");
    let lastSeek = 0;
    const seek = () => {
      discontinuity = true;
      send({ type: "seek", t: parseFloat(sc.value) });
    };
    sc.addEventListener("pointerdown", () => { scrubbing = true; });
    sc.addEventListener("input", () => {
      const now = performance.now();
      if (now - lastSeek > 120) { lastSeek = now; seek(); }
    });
    sc.addEventListener("change", () => { scrubbing = false; seek(); });
    window.addEventListener("resize", () => { layoutMap(); fixedView = null; dirty = true; });
  }
  let scrubbing = false;

  function start() {
    wire();
    renderSelection();
    connect();
    requestAnimationFrame(tick);
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
