// servotween studio: the page. It draws what the server computes (keys, sampled curves, limits, violations,
// the robot view) and sends edits; it never interpolates a curve itself.
"use strict";
(() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const COLORS = ["#5fb3f3", "#f38b5f", "#8fd16a", "#d68ff3", "#f3d35f", "#5ff3d0", "#f35f8f", "#a0a8ff"];
  const LABEL = 110, ROW = 22, LANE = 118, GAP = 6, DRAG_PX = 4;
  const SVGNS = "http://www.w3.org/2000/svg";

  let scene = null, state = null, sock = null;
  let view = { t0: 0, t1: 1 };
  let playhead = 0, playing = false, liveOn = false, lastTick = 0, lastSeek = 0;
  let velocity = false;
  let selection = new Set();             // "joint|index"
  let drag = null, box = null;
  let nextId = 1, pendingId = null, dragEndAt = 0, drawn = 0;
  const zoom = {};                       // joint -> vertical zoom factor of its lane
  const lanes = {};                      // joint -> {top, lo, hi}
  let frameUrl = null, frames = 0, frameTimes = [];

  // ------------------------------------------------------------------------------------------ the socket
  function connect() {
    sock = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
    sock.binaryType = "arraybuffer";
    sock.onmessage = (ev) => {
      if (typeof ev.data !== "string") { onFrame(ev.data); return; }
      const start = performance.now();
      const m = JSON.parse(ev.data);
      document.body.dataset.parseMs = (performance.now() - start).toFixed(2);
      onMessage(m);
    };
    sock.onclose = () => say("the studio has stopped: run servotween studio again and reload", true);
    sock.onopen = () => requestView();
  }
  function send(message) { if (sock && sock.readyState === 1) sock.send(JSON.stringify(message)); }

  function onMessage(m) {
    const received = performance.now();
    if (m.state) { state = m.state; }
    if (m.type === "model") {
      const first = scene === null;
      scene = m.scene;
      if (first) fit();
      pruneSelection();
      draw();
      if (m.id !== null && m.id === pendingId) {
        document.body.dataset.drawMs = (performance.now() - received).toFixed(2);
        document.body.dataset.latency = (performance.now() - dragEndAt).toFixed(2);
        document.body.dataset.latencyId = String(m.id);
        pendingId = null;
      }
      say(m.notice || (scene.violations.length ? `${scene.violations.length} limit violation(s): see the marks`
                                                : scene.summary), false);
      requestView();
    } else if (m.type === "error") {
      if (m.id === pendingId) pendingId = null;
      draw();
      say(m.error, true);
    } else if (m.type === "notice") {
      say(m.notice, false);
    } else if (m.type === "live") {
      liveOn = m.on;
      $("live").checked = liveOn;
      $("live-switch").classList.toggle("on", liveOn);
      if (m.message) say(m.message, m.message.includes("not played") || m.message.includes(": off:"));
      const s = m.status;
      if (liveOn && s && s.time !== null && (playing || s.playing)) setPlayhead(s.time, false);
      if (liveOn && s && playing && !s.playing && s.phase === "finished") stopPlaying();
    }
    if (m.view_error) say(m.view_error, true);
    drawState();
  }

  function onFrame(data) {
    const shown = new DataView(data, 0, 8).getFloat64(0, true);
    const url = URL.createObjectURL(new Blob([data.slice(8)], { type: "image/jpeg" }));
    const img = $("view");
    img.onload = () => { if (frameUrl && frameUrl !== url) URL.revokeObjectURL(frameUrl); frameUrl = url; };
    img.src = url;
    img.dataset.shown = String(shown);
    frames += 1;
    img.dataset.frames = String(frames);
    const now = performance.now();
    frameTimes.push(now);
    while (frameTimes.length && now - frameTimes[0] > 1000) frameTimes.shift();
    $("fps").textContent = `${frameTimes.length} fps`;
  }

  function say(text, error) {
    const el = $("message");
    el.textContent = text || "";
    el.title = text || "";
    el.classList.toggle("error", !!error);
  }

  // ------------------------------------------------------------------------------------------ geometry
  let trackWidth = 1000;              // measured once per drawing: reading layout between DOM writes forces a reflow
  function measure() { trackWidth = Math.max(200, $("tracks").clientWidth); }
  function width() { return trackWidth; }
  function plotWidth() { return width() - LABEL; }
  function x(t) { return LABEL + ((t - view.t0) / (view.t1 - view.t0)) * plotWidth(); }
  function timeAt(px) { return view.t0 + ((px - LABEL) / plotWidth()) * (view.t1 - view.t0); }
  function snap(t) { return Math.max(0, Math.round(t * scene.rate) / scene.rate); }
  function clampTime(t) { return Math.min(Math.max(t, scene.span[0]), scene.span[1]); }
  function y(joint, value) {
    const lane = lanes[joint];
    return lane.top + GAP + (1 - (value - lane.lo) / (lane.hi - lane.lo)) * (LANE - 2 * GAP);
  }
  function valueAt(joint, py) {
    const lane = lanes[joint];
    return lane.lo + (1 - (py - lane.top - GAP) / (LANE - 2 * GAP)) * (lane.hi - lane.lo);
  }
  function sampleIndex(t) {           // the grid sample nearest t (a look-up: the page never interpolates)
    const ts = scene.curves.t;
    const n = ts.length;
    const i = Math.round(((t - ts[0]) / (ts[n - 1] - ts[0] || 1)) * (n - 1));
    return Math.min(Math.max(i, 0), n - 1);
  }
  function sampled(joint, t, what) {       // the curve's value at the grid sample nearest t
    const c = scene.curves.played[joint];
    return c ? c[what][sampleIndex(t)] : 0;
  }
  function fit() {
    const [a, b] = scene.span;
    const d = Math.max(b - a, 0.5);
    view = { t0: a - 0.03 * d, t1: b + 0.03 * d };
  }
  function keyedJoints() { return scene.joints.filter((j) => j.keyed).map((j) => j.name); }
  function color(joint) { return COLORS[scene.joints.findIndex((j) => j.name === joint) % COLORS.length]; }
  function keyById(id) {
    const [joint, index] = id.split("|");
    return { joint, key: scene.keys[Number(index)] };
  }
  function pruneSelection() {
    for (const id of [...selection]) {
      const { joint, key } = keyById(id);
      if (!key || !(joint in key.pose)) selection.delete(id);
    }
  }

  // ------------------------------------------------------------------------------------------ drawing
  function el(tag, attrs, parent, text) {
    const e = document.createElementNS(SVGNS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }

  function draw() {
    if (!scene) return;
    measure();
    drawRuler();
    drawDopesheet();
    drawGraph();
    drawViolations();
    drawPanel();
    placePlayhead();
    drawState();
    drawn += 1;
    document.body.dataset.drawn = String(drawn);
  }

  function drawState() {
    if (!state) return;
    $("file").textContent = state.file;
    $("dirty").textContent = state.dirty ? "●" : "";
    $("undo").disabled = !state.can_undo;
    $("redo").disabled = !state.can_redo;
    const c = state.conflict;
    $("conflict").hidden = !c;
    if (c) {
      $("conflict-text").textContent = c.error
        ? `The file on disk changed and does not load (${c.error}); your edits are kept.`
        : "The file changed on disk while you have unsaved edits: both are kept until you choose.";
      $("take-disk").disabled = !!c.error;
    }
    $("play").textContent = playing ? "Pause" : "Play";
  }

  function drawRuler() {
    const ruler = $("ruler");
    ruler.textContent = "";
    const span = view.t1 - view.t0;
    const steps = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 30, 60];
    const step = steps.find((s) => (s / span) * plotWidth() >= 60) || 60;
    for (let t = Math.ceil(view.t0 / step) * step; t <= view.t1; t += step) {
      const tick = document.createElement("div");
      tick.className = "tick";
      tick.style.left = `${x(t) - LABEL}px`;
      const label = document.createElement("span");
      label.textContent = `${+t.toFixed(3)}`;
      tick.appendChild(label);
      ruler.appendChild(tick);
    }
    const range = loopRange();
    if (range) {
      const r = document.createElement("div");
      r.className = "range";
      r.style.left = `${x(range[0]) - LABEL}px`;
      r.style.width = `${x(range[1]) - x(range[0])}px`;
      ruler.appendChild(r);
    }
  }

  function drawDopesheet() {
    const svg = $("dopesheet");
    svg.textContent = "";
    const joints = keyedJoints();
    svg.setAttribute("height", String(ROW * joints.length + 2));
    joints.forEach((joint, r) => {
      el("rect", { class: `row${r % 2 ? " alt" : ""}`, x: 0, y: r * ROW, width: width(), height: ROW,
                   "data-row": joint }, svg);
      el("text", { class: "name", x: 8, y: r * ROW + 15 }, svg, joint);
    });
    for (const key of scene.keys) {
      for (const joint in key.pose) {
        const r = joints.indexOf(joint);
        if (r < 0) continue;
        const cx = x(key.at), cy = r * ROW + ROW / 2;
        if (cx < LABEL - 6) continue;
        const id = `${joint}|${key.index}`;
        el("path", { d: `M${cx},${cy - 6}l6,6l-6,6l-6,-6z`, class: `key${selection.has(id) ? " selected" : ""}`,
                     fill: color(joint), "data-joint": joint, "data-key": key.index }, svg);
      }
    }
  }

  function laneRange(joint) {
    const info = scene.joints.find((j) => j.name === joint);
    const what = velocity ? "v" : "p";
    const values = [...(scene.curves.played[joint] || { [what]: [0] })[what]];
    if (scene.curves.keyed && scene.curves.keyed[joint]) values.push(...scene.curves.keyed[joint][what]);
    if (!velocity) for (const k of scene.keys) if (joint in k.pose) values.push(k.pose[joint]);
    let lo = Math.min(...values), hi = Math.max(...values);
    const limits = velocity ? [info.velocity === null ? null : -info.velocity, info.velocity] : [info.min, info.max];
    const span = Math.max(hi - lo, 1e-6);
    for (const l of limits) {
      if (l !== null && l > lo - 0.6 * span && l < hi + 0.6 * span) { lo = Math.min(lo, l); hi = Math.max(hi, l); }
    }
    const pad = Math.max((hi - lo) * 0.12, velocity ? 1 : (info.unit === "m" ? 0.001 : 1));
    const mid = (lo + hi) / 2, half = ((hi - lo) / 2 + pad) / (zoom[joint] || 1);
    return { lo: mid - half, hi: mid + half, limits };
  }

  function drawGraph() {
    const svg = $("graph");
    svg.textContent = "";
    const joints = scene.joints.map((j) => j.name);
    svg.setAttribute("height", String(LANE * joints.length + 2));
    const what = velocity ? "v" : "p";
    const ts = scene.curves.t;
    joints.forEach((joint, r) => {
      const top = r * LANE;
      const range = laneRange(joint);
      lanes[joint] = { top, lo: range.lo, hi: range.hi };
      el("rect", { class: `row${r % 2 ? " alt" : ""}`, x: 0, y: top, width: width(), height: LANE,
                   "data-lane": joint }, svg);
      const [lower, upper] = range.limits;
      if (upper !== null && upper < range.hi) {
        el("rect", { class: "limit", x: LABEL, y: top, width: plotWidth(), height: Math.max(0, y(joint, upper) - top),
                     "data-limit": joint }, svg);
      }
      if (lower !== null && lower > range.lo) {
        const yl = y(joint, lower);
        el("rect", { class: "limit", x: LABEL, y: yl, width: plotWidth(), height: Math.max(0, top + LANE - yl),
                     "data-limit": joint }, svg);
      }
      if (range.lo < 0 && range.hi > 0) {
        el("line", { class: "zero", x1: LABEL, x2: width(), y1: y(joint, 0), y2: y(joint, 0) }, svg);
      }
      const info = scene.joints[r];
      el("text", { class: "name", x: 8, y: top + 16 }, svg, joint);
      el("text", { x: 8, y: top + 31 }, svg, velocity ? `${info.unit}/s` : info.unit);
      el("text", { x: 8, y: top + LANE - 8 }, svg, `${+range.lo.toFixed(2)} … ${+range.hi.toFixed(2)}`);
      if (scene.curves.keyed && scene.curves.keyed[joint]) {
        el("path", { class: "keyed", stroke: color(joint), d: polyline(ts, scene.curves.keyed[joint][what], joint) },
           svg);
      }
      const curve = scene.curves.played[joint];
      if (curve) el("path", { class: "curve", stroke: color(joint), d: polyline(ts, curve[what], joint),
                              "data-curve": joint }, svg);
    });
    if (velocity) return;
    for (const key of scene.keys) {
      for (const joint in key.pose) {
        if (!lanes[joint]) continue;
        const cx = x(key.at);
        if (cx < LABEL - 5) continue;
        const id = `${joint}|${key.index}`;
        el("circle", { cx, cy: y(joint, key.pose[joint]), r: 5, fill: color(joint),
                       class: `key${selection.has(id) ? " selected" : ""}`, "data-joint": joint,
                       "data-key": key.index }, svg);
      }
    }
  }

  function polyline(ts, values, joint) {
    const parts = [];
    const lo = view.t0 - (view.t1 - view.t0) * 0.05, hi = view.t1 + (view.t1 - view.t0) * 0.05;
    for (let i = 0; i < ts.length; i++) {
      if (ts[i] < lo && i + 1 < ts.length && ts[i + 1] < lo) continue;
      if (ts[i] > hi && i > 0 && ts[i - 1] > hi) break;
      parts.push(`${parts.length ? "L" : "M"}${x(ts[i]).toFixed(1)},${y(joint, values[i]).toFixed(1)}`);
    }
    return parts.join("") || "M0,0";
  }

  function drawViolations() {
    const svg = $("graph");
    const list = $("violations");
    list.textContent = "";
    for (const v of scene.violations) {
      if (lanes[v.joint]) {
        const cx = x(v.time), top = lanes[v.joint].top;        // at the lane's top edge: never over a key
        el("line", { class: "violation-at", x1: cx, x2: cx, y1: top, y2: top + LANE }, svg);
        const mark = el("path", { d: `M${cx - 7},${top + 1}h14l-7,12z`, class: "violation",
                                  "data-violation": v.joint, "data-kind": v.kind }, svg);
        el("title", {}, mark, v.text);
      }
      const li = document.createElement("li");
      li.textContent = v.text;
      li.onclick = () => setPlayhead(clampTime(v.time), true);
      list.appendChild(li);
    }
    $("summary").textContent = scene.summary;
  }

  function placePlayhead() {
    const ph = $("playhead");
    ph.style.left = `${x(playhead)}px`;
    ph.hidden = x(playhead) < LABEL || x(playhead) > width();
    ph.dataset.time = String(+playhead.toFixed(6));
    $("time").textContent = `t = ${playhead.toFixed(3)} s`;
  }

  // ------------------------------------------------------------------------------------------ the panel
  function drawPanel() {
    const panel = $("panel");
    panel.textContent = "";
    if (selection.size !== 1) {
      const p = document.createElement("p");
      p.className = "hint";
      p.textContent = selection.size ? `${selection.size} keys selected: drag them, or Delete`
        : "Click a key to edit it (Shift: more). Double-click a lane to add a key. Delete removes the selected.";
      panel.appendChild(p);
      return;
    }
    const { joint, key } = keyById([...selection][0]);
    const info = scene.joints.find((j) => j.name === joint);
    const head = document.createElement("p");
    head.textContent = `${joint} · keyframe ${key.index} (line ${key.line}) · t = ${key.t}` +
      (scene.timing ? ` (at ${key.at.toFixed(3)} after timing)` : "");
    panel.appendChild(head);
    const field = (label, input) => {
      const l = document.createElement("label");
      l.textContent = label;
      l.appendChild(input);
      panel.appendChild(l);
      return input;
    };
    const number = (value, step) => {
      const i = document.createElement("input");
      i.type = "number"; i.step = step; i.value = value;
      return i;
    };
    const choice = (options, value) => {
      const s = document.createElement("select");
      for (const [v, text] of options) {
        const o = document.createElement("option");
        o.value = v; o.textContent = text; s.appendChild(o);
      }
      s.value = value;
      return s;
    };
    const edit = (e) => sendEdits([Object.assign({ index: key.index, joint }, e)]);
    const value = field(`value (${info.unit})`, number(key.pose[joint], "any"));
    value.dataset.field = "value";
    value.onchange = () => edit({ op: "value", value: Number(value.value) });
    const time = field("time (s)", number(key.at, 1 / scene.rate));
    time.dataset.field = "time";
    time.onchange = () => edit({ op: "time", time: Number(time.value) });
    const ease = key.ease[joint];
    const type = typeof ease === "string" ? ease : ease ? ease.type : "";
    const curve = typeof ease === "object" && ease ? ease.curve : "min_jerk";
    const easeType = field("ease", choice([["", "none"], ...scene.eases.map((e) => [e, e])], type));
    const easeCurve = field("ease curve", choice(scene.ease_curves.map((c) => [c, c]), curve));
    easeType.dataset.field = "ease";
    const sendEase = () => edit({ op: "ease", ease: easeType.value === "" ? null
      : easeCurve.value === "min_jerk" ? easeType.value : { type: easeType.value, curve: easeCurve.value } });
    easeType.onchange = sendEase;
    easeCurve.onchange = sendEase;
    const method = key.method[joint];
    const name = typeof method === "string" ? method : method ? method.method : "";
    const own = typeof info.method === "string" ? info.method : info.method ? info.method.method : "";
    const m = field("method from here", choice([["", `track's (${own})`], ...scene.methods.map((n) => [n, n])], name));
    m.dataset.field = "method";
    const options = scene.method_options[name] || {};
    const optionFields = Object.entries(options).map(([option, fallback]) => {
      const given = typeof method === "object" && method && method[option] !== undefined ? method[option] : fallback;
      const input = field(option, number(given, "0.1"));
      input.min = -1; input.max = 1;
      input.dataset.field = `method-${option}`;
      return [option, input];
    });
    const sendMethod = () => {
      if (m.value !== name || optionFields.length === 0) { edit({ op: "method", method: m.value || null }); return; }
      const chosen = { method: name };
      for (const [option, input] of optionFields) {
        const v = Number(input.value);
        if (input.value === "" || !Number.isFinite(v)) { say(`${option}: a number from -1 to 1`, true); return; }
        if (v !== options[option]) chosen[option] = v;      // the file keeps only what differs from the default
      }
      edit({ op: "method", method: Object.keys(chosen).length > 1 ? chosen : name });
    };
    m.onchange = sendMethod;
    for (const [, input] of optionFields) input.onchange = sendMethod;
    const tangent = key.tangent[joint];
    const tan = document.createElement("input");
    tan.placeholder = "slope, or in, out";
    tan.value = tangent === undefined ? "" : Array.isArray(tangent) ? tangent.join(", ") : String(tangent);
    field(`tangent (${info.unit}/s)`, tan).dataset.field = "tangent";
    tan.onchange = () => {
      const parts = tan.value.split(",").map((s) => s.trim()).filter((s) => s !== "").map(Number);
      if (parts.some((p) => !Number.isFinite(p)) || parts.length > 2) { say("tangent: a number, or in, out", true); return; }
      edit({ op: "tangent", tangent: parts.length === 0 ? null : parts.length === 1 ? parts[0] : parts });
    };
    const a = key.anticipate;
    const amount = field("anticipate amount", number(a ? a.amount : "", "0.05"));
    const atime = field("anticipate time (s)", number(a ? a.time : "", 1 / scene.rate));
    amount.dataset.field = "anticipate-amount";
    const sendAnticipate = () => {
      if (amount.value === "" && atime.value === "") edit({ op: "anticipate", anticipate: null });
      else if (amount.value !== "" && atime.value !== "") {
        edit({ op: "anticipate", anticipate: { amount: Number(amount.value), time: Number(atime.value) } });
      }
    };
    amount.onchange = sendAnticipate;
    atime.onchange = sendAnticipate;
    const del = document.createElement("button");
    del.textContent = "Delete key";
    del.onclick = deleteSelected;
    panel.appendChild(del);
  }

  // ------------------------------------------------------------------------------------------ edits
  function sendEdits(edits) {
    const id = nextId++;
    pendingId = id;
    dragEndAt = performance.now();
    send({ type: "edit", id, edits });
  }

  function deleteSelected() {
    if (!selection.size) return;
    const edits = [...selection].map((id) => { const { joint, key } = keyById(id); return { op: "delete", index: key.index, joint }; });
    selection.clear();
    sendEdits(edits);
  }

  function addKey(joint, t, value) {
    sendEdits([{ op: "add", joint, time: snap(t), value: round(joint, value) }]);
  }

  function round(joint, value) {
    const info = scene.joints.find((j) => j.name === joint);
    const digits = info.unit === "deg" ? 2 : info.unit === "rad" ? 4 : 5;
    return Number(value.toFixed(digits));
  }

  // ------------------------------------------------------------------------------------------ dragging
  function keyTarget(e) {
    const t = e.target;
    return t && t.dataset && t.dataset.key !== undefined && t.dataset.joint !== undefined ? t : null;
  }

  function onDown(e, where) {
    if (!scene || e.button !== 0) return;
    const target = keyTarget(e);
    if (target) {
      const id = `${target.dataset.joint}|${target.dataset.key}`;
      if (e.shiftKey) { if (selection.has(id)) selection.delete(id); else selection.add(id); }
      else if (!selection.has(id)) { selection = new Set([id]); }
      drag = { x0: e.clientX, y0: e.clientY, where, joint: target.dataset.joint, axis: null, moved: false,
               dt: 0, dv: 0 };
      draw();
      e.preventDefault();
      return;
    }
    box = { x0: e.clientX, y0: e.clientY, where, shift: e.shiftKey, moved: false };
    e.preventDefault();
  }

  function timeBounds() {             // how far the selected keyframes may move and stay in order
    const moving = new Set([...selection].map((id) => keyById(id).key.index));
    let lo = -Infinity, hi = Infinity;
    const step = 1 / scene.rate;
    scene.keys.forEach((k, i) => {
      if (!moving.has(i)) return;
      lo = Math.max(lo, -k.at);
      for (let j = i - 1; j >= 0; j--) if (!moving.has(j)) { lo = Math.max(lo, scene.keys[j].at - k.at + step); break; }
      for (let j = i + 1; j < scene.keys.length; j++) if (!moving.has(j)) { hi = Math.min(hi, scene.keys[j].at - k.at - step); break; }
    });
    return [lo, hi];
  }

  function onMove(e) {
    if (drag) {
      const dx = e.clientX - drag.x0, dy = e.clientY - drag.y0;
      if (!drag.moved && Math.abs(dx) + Math.abs(dy) < DRAG_PX) return;
      drag.moved = true;
      if (drag.where === "dopesheet" || velocity) drag.axis = "time";
      else if (e.altKey) drag.axis = "both";
      else if (drag.axis === null) drag.axis = Math.abs(dx) >= Math.abs(dy) ? "time" : "value";
      const [lo, hi] = timeBounds();
      drag.dt = drag.axis === "value" ? 0
        : Math.min(Math.max(Math.round((dx / plotWidth()) * (view.t1 - view.t0) * scene.rate) / scene.rate, lo), hi);
      const lane = lanes[drag.joint];
      drag.dv = drag.axis === "time" ? 0 : (-dy / (LANE - 2 * GAP)) * (lane.hi - lane.lo);
      moveGhosts();
      return;
    }
    if (box && box.where === "ruler") { scrubTo(e); return; }
    if (box) {
      box.moved = box.moved || Math.abs(e.clientX - box.x0) + Math.abs(e.clientY - box.y0) >= DRAG_PX;
      if (box.moved) {
        const band = $("band"), r = $("tracks").getBoundingClientRect();
        band.hidden = false;
        band.style.left = `${Math.min(box.x0, e.clientX) - r.left}px`;
        band.style.top = `${Math.min(box.y0, e.clientY) - r.top}px`;
        band.style.width = `${Math.abs(e.clientX - box.x0)}px`;
        band.style.height = `${Math.abs(e.clientY - box.y0)}px`;
      }
    }
  }

  function moveGhosts() {
    const px = (drag.dt / (view.t1 - view.t0)) * plotWidth();
    const moving = new Set([...selection].map((id) => keyById(id).key.index));
    for (const node of document.querySelectorAll("[data-key]")) {
      const index = Number(node.dataset.key);
      const own = selection.has(`${node.dataset.joint}|${index}`);
      if (!moving.has(index)) continue;
      const dy = own && node.closest("#graph") ? -(drag.dv / (lanes[drag.joint].hi - lanes[drag.joint].lo)) * (LANE - 2 * GAP) : 0;
      node.setAttribute("transform", `translate(${px},${dy})`);
    }
  }

  function onUp(e) {
    if (drag) {
      const d = drag;
      drag = null;
      if (!d.moved) { drawPanel(); return; }
      const edits = [];
      if (d.dt !== 0) {
        const done = new Set();
        for (const id of selection) {
          const { key } = keyById(id);
          if (done.has(key.index)) continue;
          done.add(key.index);
          edits.push({ op: "time", index: key.index, time: key.at + d.dt });
        }
      }
      if (d.dv !== 0) {
        for (const id of selection) {
          const { joint, key } = keyById(id);
          edits.push({ op: "value", index: key.index, joint, value: round(joint, key.pose[joint] + d.dv) });
        }
      }
      if (edits.length) sendEdits(edits); else draw();
      return;
    }
    if (box) {
      const b = box;
      box = null;
      $("band").hidden = true;
      if (b.where === "ruler") return;
      if (!b.moved) {             // a click: the playhead moves there (nothing is redrawn under a double-click)
        const had = selection.size;
        if (!b.shift) selection.clear();
        setPlayhead(clampTime(snap(timeAt(e.clientX - $("tracks").getBoundingClientRect().left))), true);
        if (had !== selection.size) draw();
        return;
      }
      const x0 = Math.min(b.x0, e.clientX), x1 = Math.max(b.x0, e.clientX);
      const y0 = Math.min(b.y0, e.clientY), y1 = Math.max(b.y0, e.clientY);
      if (!b.shift) selection.clear();
      for (const node of $(b.where).querySelectorAll("[data-key]")) {
        const r = node.getBoundingClientRect();
        const cx = (r.left + r.right) / 2, cy = (r.top + r.bottom) / 2;
        if (cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1) selection.add(`${node.dataset.joint}|${node.dataset.key}`);
      }
      draw();
    }
  }

  function onDoubleClick(e, where) {
    if (!scene || keyTarget(e)) return;
    const r = $(where).getBoundingClientRect();
    const px = e.clientX - r.left, py = e.clientY - r.top;
    const t = timeAt(px);
    if (px < LABEL || t < 0) return;
    if (where === "graph") {
      if (velocity) return;
      const joint = Object.keys(lanes).find((j) => py >= lanes[j].top && py < lanes[j].top + LANE);
      if (joint && keyedJoints().includes(joint)) addKey(joint, t, valueAt(joint, py));
    } else {
      const joint = keyedJoints()[Math.floor(py / ROW)];
      if (joint) addKey(joint, t, sampled(joint, clampTime(snap(t)), "p"));
    }
  }

  // ------------------------------------------------------------------------------------------ time
  function setPlayhead(t, fromUser) {
    playhead = t;
    placePlayhead();
    if (fromUser && liveOn) {
      const now = performance.now();
      if (now - lastSeek > 50 || !playing) { lastSeek = now; send({ type: "seek", time: t }); }
    }
    requestView();
  }

  function requestView() { if (scene && !liveOn) send({ type: "view", time: playhead }); }

  function scrubTo(e) {
    const r = $("ruler").getBoundingClientRect();
    setPlayhead(clampTime(snap(timeAt(e.clientX - r.left + LABEL))), true);
  }

  function loopRange() {
    if (!$("loop").checked) return null;
    const a = Number($("loop-from").value), b = Number($("loop-to").value);
    return Number.isFinite(a) && Number.isFinite(b) && b > a ? [clampTime(a), clampTime(b)] : null;
  }

  function speed() { return Number($("speed").value) || 1; }

  function togglePlay() { if (playing) stopPlaying(); else startPlaying(); }

  function startPlaying() {
    if (!scene) return;
    const range = loopRange();
    if (!range && playhead >= scene.span[1]) setPlayhead(scene.span[0], false);
    if (range && (playhead < range[0] || playhead >= range[1])) setPlayhead(range[0], false);
    playing = true;
    drawState();
    if (liveOn) { send({ type: "play", time: playhead, speed: speed(), loop: range }); return; }
    lastTick = performance.now();
    requestAnimationFrame(tick);
  }

  function stopPlaying() {
    playing = false;
    drawState();
    if (liveOn) send({ type: "pause" });
  }

  function tick(now) {
    if (!playing || liveOn) return;
    let t = playhead + ((now - lastTick) / 1000) * speed();
    lastTick = now;
    const range = loopRange();
    if (range && t >= range[1]) t = range[0] + ((t - range[0]) % (range[1] - range[0]));
    if (!range && t >= scene.span[1]) { t = scene.span[1]; playing = false; drawState(); }
    setPlayhead(t, false);
    if (playing) requestAnimationFrame(tick);
  }

  // ------------------------------------------------------------------------------------------ wiring
  function save() {
    if (!state) return;
    if (state.template) {
      const name = prompt(`${state.file} is a bundled example, a read-only template. Save it as:`,
                          state.file.replace(/ \(bundled\)$/, ""));
      if (name) send({ type: "save", as: name });
      return;
    }
    send({ type: "save" });
  }

  function zoomTime(e) {
    const r = $("tracks").getBoundingClientRect();
    const at = timeAt(e.clientX - r.left);
    if (e.shiftKey) {
      const d = (view.t1 - view.t0) * (e.deltaY > 0 ? 0.1 : -0.1);
      view = { t0: view.t0 + d, t1: view.t1 + d };
    } else if (e.ctrlKey) {
      const py = e.clientY - $("graph").getBoundingClientRect().top;
      const joint = Object.keys(lanes).find((j) => py >= lanes[j].top && py < lanes[j].top + LANE);
      if (!joint) return;
      zoom[joint] = Math.min(Math.max((zoom[joint] || 1) * (e.deltaY > 0 ? 0.8 : 1.25), 0.05), 50);
    } else {
      const f = e.deltaY > 0 ? 1.2 : 1 / 1.2;
      const span = Math.min(Math.max((view.t1 - view.t0) * f, 0.05), 3600);
      const k = (at - view.t0) / (view.t1 - view.t0);
      view = { t0: at - k * span, t1: at - k * span + span };
    }
    e.preventDefault();
    draw();
  }

  function onKey(e) {
    if (e.target && ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) {
      if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "s") { e.preventDefault(); e.target.blur(); save(); }
      return;
    }
    const k = e.key.toLowerCase();
    const mod = e.ctrlKey || e.metaKey;
    if (mod && k === "s") { e.preventDefault(); save(); }
    else if (mod && k === "z" && !e.shiftKey) { e.preventDefault(); send({ type: "undo" }); }
    else if (mod && (k === "y" || (k === "z" && e.shiftKey))) { e.preventDefault(); send({ type: "redo" }); }
    else if (k === " ") { e.preventDefault(); togglePlay(); }
    else if (k === "delete" || k === "backspace") { e.preventDefault(); deleteSelected(); }
    else if (k === "f") { fit(); draw(); }
    else if (k === "v") { $("velocity").checked = !$("velocity").checked; velocity = $("velocity").checked; draw(); }
    else if (k === "arrowleft" || k === "arrowright") {
      e.preventDefault();
      setPlayhead(clampTime(snap(playhead + (k === "arrowleft" ? -1 : 1) / scene.rate)), true);
    } else if (k === "home") setPlayhead(scene.span[0], true);
    else if (k === "end") setPlayhead(scene.span[1], true);
    else if (k === "k" && scene) {
      const joints = new Set([...selection].map((id) => keyById(id).joint));
      for (const joint of joints) addKey(joint, playhead, sampled(joint, playhead, "p"));
    }
  }

  function wire() {
    $("save").onclick = save;
    $("undo").onclick = () => send({ type: "undo" });
    $("redo").onclick = () => send({ type: "redo" });
    $("play").onclick = togglePlay;
    $("fit").onclick = () => { fit(); draw(); };
    $("velocity").onchange = () => { velocity = $("velocity").checked; draw(); };
    $("loop").onchange = () => {
      if ($("loop").checked && !loopRange() && scene) { $("loop-from").value = scene.span[0]; $("loop-to").value = scene.span[1]; }
      draw();
    };
    $("loop-from").onchange = draw;
    $("loop-to").onchange = draw;
    $("speed").onchange = () => { if (liveOn && playing) send({ type: "speed", speed: speed() }); };
    $("live").onchange = () => send({ type: "live", on: $("live").checked, time: playhead });
    $("take-disk").onclick = () => send({ type: "take_disk" });
    $("keep-mine").onclick = () => send({ type: "keep_mine" });
    for (const where of ["dopesheet", "graph"]) {
      $(where).addEventListener("mousedown", (e) => onDown(e, where));
      $(where).addEventListener("dblclick", (e) => onDoubleClick(e, where));
    }
    $("ruler").addEventListener("mousedown", (e) => {
      if (!scene || e.button !== 0) return;
      if (e.shiftKey) {
        const r = $("ruler").getBoundingClientRect();
        const a = clampTime(snap(timeAt(e.clientX - r.left + LABEL)));
        const move = (ev) => {
          const b = clampTime(snap(timeAt(ev.clientX - r.left + LABEL)));
          $("loop").checked = true;
          $("loop-from").value = Math.min(a, b); $("loop-to").value = Math.max(a, b);
          drawRuler();
        };
        const up = () => { window.removeEventListener("mousemove", move); window.removeEventListener("mouseup", up); };
        window.addEventListener("mousemove", move);
        window.addEventListener("mouseup", up);
        e.preventDefault();
        return;
      }
      box = { x0: e.clientX, y0: e.clientY, where: "ruler", shift: false, moved: false };
      scrubTo(e);
      e.preventDefault();
    });
    window.addEventListener("mousemove", onMove);
    window.addEventListener("mouseup", onUp);
    window.addEventListener("keydown", onKey);
    window.addEventListener("resize", draw);
    for (const where of ["tracks", "ruler"]) $(where).addEventListener("wheel", zoomTime, { passive: false });
  }

  wire();
  connect();
})();
