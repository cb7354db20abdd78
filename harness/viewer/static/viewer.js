// The viewer's page: controls and drawing only. Every pixel, map, scale and measure comes from the
// server (the project's correction/ and metrics/ code); this script holds no lens formula.
"use strict";
const $ = (id) => document.getElementById(id);
const KIND_DEFAULTS = {perspective: {fov: 90}, equirect: {}, cylindrical: {vfov: 120}, cubemap: {}};
const state = {type: "view", kind: "perspective", yaw: 0, pitch: 0, roll: 0, fov: 90, vfov: null,
               face: "front", scale: 1, method: "bilinear", methodB: "prefilter", ab: false, heat: false,
               measures: true, frame: 0, seq: 0, t_input: 0, drafts: true};
const stats = {painted: 0, latencies: [], frames: [], lastHead: null, errors: 0};
window.viewerStats = stats;
window.viewerState = state;
let hello = null, ws = null, lastView = null, srcFactor = 1, footprint = [], playing = false;
let lastFrameTime = 0, advancing = false;

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { $("status").textContent = "connected"; };
  ws.onclose = () => { $("status").textContent = "disconnected (is the server running?)"; };
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") onJson(JSON.parse(ev.data));
    else frameArrived(ev.data);
  };
}

let queued = null;    // a moving view's request waiting for the next animation frame: {extra, t}
function send(extra) {
  if (!ws || ws.readyState !== 1) return;
  const t = queued ? queued.t : performance.now();
  queued = null;
  state.seq += 1;
  state.t_input = t;    // the oldest input event this request answers
  ws.send(JSON.stringify(Object.assign({}, state, extra || {})));
}
window.viewerSend = send;

function sendMoving() {
  // pointer and wheel events come faster than frames: one request per animation frame, the latest state
  if (queued) return;
  queued = {t: performance.now()};
  requestAnimationFrame(() => { if (queued) send(moving()); });
}

function fillSelect(sel, items, value) {
  sel.innerHTML = "";
  for (const it of items) { const o = document.createElement("option"); o.value = o.textContent = it; sel.append(o); }
  sel.value = value;
}

function kindDefaults(kind) {
  const d = KIND_DEFAULTS[kind];
  const fov = hello ? hello.lens.fov_deg : 180;
  state.fov = kind === "cubemap" ? null : (d.fov !== undefined ? d.fov : fov);
  state.vfov = kind === "equirect" ? fov : (d.vfov !== undefined ? d.vfov : null);
  $("faceBox").hidden = kind !== "cubemap";
}

function showError(msg) {
  const e = $("error");
  e.textContent = msg;
  e.hidden = !msg;
}

function onJson(d) {
  if (d.type === "hello") {
    hello = d;
    const s = d.source;
    $("sourceInfo").textContent = `${s.kind} ${s.name} · lens ${d.lens.name} (${d.lens.model}, ` +
      `${d.lens.image_size[0]}×${d.lens.image_size[1]}, ${d.lens.fov_deg}°)`;
    fillSelect($("kind"), d.kinds, state.kind);
    fillSelect($("face"), d.faces, state.face);
    fillSelect($("method"), d.methods, state.method);
    fillSelect($("methodB"), d.methods, state.methodB);
    $("video").hidden = s.frames <= 1;
    $("scrub").max = String(s.frames - 1);
    $("uncBox").hidden = !d.uncertainty;
    if (d.uncertainty) {
      const u = d.uncertainty, f = (x) => (x === null || x === undefined ? "–" : x.toPrecision(3));
      $("uncText").hidden = false;
      $("uncText").textContent = `stated uncertainty (calibrate, ${u.status}): 2σ ${f(u.px_2sigma)} px disc mean ` +
        `(statistical ${f(u.stat_px_2sigma)} px, valley ${f(u.valley_px_2sigma)} px); field angle at the rim ` +
        `${f(u.rim_theta_deg)}° ± ${f(u.rim_theta_sigma_deg)}° (drawn ±2σ on the fisheye frame)` +
        (u.theta_rings && u.theta_rings.length ? "; 2σ by field angle (rings): " +
          u.theta_rings.map((r) => `${r.theta_deg.toFixed(0)}° ${f(r.px_2sigma)} px`).join(", ") : "");
    }
    kindDefaults(state.kind);
    send();
  } else if (d.type === "aim") {
    state.yaw = d.yaw; state.pitch = d.pitch;
    send();
  } else if (d.type === "error") {
    stats.errors += 1;
    showError(d.message);
  } else if (d.type === "measures") {
    showMeasures(d);
  } else if (d.type === "flicker") {
    showFlicker(d);
  }
}

function setNum(id, v, digits, suffix) {
  const el = $(id);
  el.dataset.value = v === null || v === undefined ? "" : String(v);
  el.textContent = v === null || v === undefined ? "–" : v.toPrecision(digits) + (suffix || "");
}

function showMeasures(d) {
  setNum("m_scale_centre", d.scale_centre, 4, "×");
  setNum("m_scale_min", d.scale_min, 3, "×");
  setNum("m_scale_max", d.scale_max, 3, "×");
  setNum("m_shrunk", d.shrunk === null ? null : 100 * d.shrunk, 3, " %");
  $("m_shrunk").dataset.value = d.shrunk === null ? "" : String(d.shrunk);
  setNum("m_mosaic", d.mosaic, 4);
  setNum("m_mosaic_ceiling", d.mosaic_ceiling, 4);
  $("m_size").textContent = `${d.width}×${d.height} px, ${(100 * d.seen).toFixed(1)} % seen`;
  $("measures").dataset.method = d.method;
  $("measures").dataset.seq = String(d.seq);
  $("measures").classList.toggle("stale", !stats.lastHead || stats.lastHead.seq !== d.seq);
}

function showFlicker(d) {
  const p = $("flickerProgress");
  if (d.state === "running") {
    p.hidden = false; p.max = d.total; p.value = d.done;
    $("flickerState").textContent = `pan frame ${d.done} of ${d.total}`;
  } else if (d.state === "done") {
    p.hidden = true;
    setNum("m_F", d.F, 4); setNum("m_F_oracle", d.F_oracle, 4); setNum("m_ratio", d.ratio, 4);
    $("flickerState").textContent = `${d.method}: ${d.steps} frames of ${d.width}×${d.height} px, ` +
      `panned 1/${d.steps} px each (oracle ${d.oracle_factor}×)`;
    $("m_F").dataset.method = d.method;
  } else {
    p.hidden = true;
    $("flickerState").textContent = d.state === "error" ? d.message : "cancelled (the view changed)";
  }
}

function clearFlicker() {
  for (const id of ["m_F", "m_F_oracle", "m_ratio"]) setNum(id, null);
}

function put(canvas, buf, off, w, h, ch) {
  // raw 8-bit pixels (RGB, grey or RGBA) into the canvas, as sent: the page adds only the alpha
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  let img = canvas._img;
  if (!img || img.width !== w || img.height !== h) { img = canvas._img = new ImageData(w, h); img.data.fill(255); }
  const src = new Uint8Array(buf, off, w * h * ch);
  if (ch === 4) img.data.set(src);
  else {   // one 32-bit store per pixel, alpha 255 (canvas pixels are little-endian RGBA)
    const d32 = new Uint32Array(img.data.buffer), n = w * h;
    if (ch === 3) for (let p = 0, i = 0; p < n; p += 1, i += 3) {
      d32[p] = 0xff000000 | (src[i + 2] << 16) | (src[i + 1] << 8) | src[i];
    }
    else for (let p = 0; p < n; p += 1) { const v = src[p]; d32[p] = 0xff000000 | (v << 16) | (v << 8) | v; }
  }
  canvas.getContext("2d").putImageData(img, 0, 0);
}

function decodeJpeg(buf, off, len) {
  // a draft frame (JPEG, sent while the view moves): decoded by the browser, off the main thread
  return createImageBitmap(new Blob([new Uint8Array(buf, off, len)], {type: "image/jpeg"}),
                           {colorSpaceConversion: "none", premultiplyAlpha: "none"});
}

function putBitmap(canvas, bmp) {
  // a draft's canvas is the size it was sent at (its page shows it at the view's size)
  const w = bmp.width, h = bmp.height;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  canvas.getContext("2d").drawImage(bmp, 0, 0);
  bmp.close();
}

function moving() {
  // the flag of a request made while the view moves: the server answers it with a draft, then exact once
  // still; the draft at the size the pane shows it (device px the pane offers), unless "1:1 pixels"
  if (!state.drafts) return {draft: false};
  const st = $("outStage"), dpr = window.devicePixelRatio || 1;
  return $("native").checked ? {draft: true} : {draft: true, stage: [st.clientWidth * dpr, st.clientHeight * dpr]};
}

function fit(stage, frame, w, h, native) {
  stage.classList.toggle("native", native);
  let k = 1;
  if (!native) k = Math.min(stage.clientWidth / w, stage.clientHeight / h);
  frame.style.width = `${w * k}px`;
  frame.style.height = `${h * k}px`;
  // enlarged: each pixel a sharp block; reduced: the browser's smooth scaling (its own resampling, not the
  // method's: "1:1 pixels" shows every pixel as computed)
  for (const c of frame.querySelectorAll("canvas")) c.style.imageRendering = k >= 1 ? "pixelated" : "auto";
  frame.dataset.zoom = String(k);
  return k;
}

// A frame is decoded, then drawn and painted, in the order frames came.  The server sends the next frame
// once the page acks the last, and the page acks a frame when it starts decoding it: the next one travels
// and is decoded while this one is drawn and painted, and at most one waits here for its decode.
let decoding = false, waitingFrame = null, lastPaint = Promise.resolve();
function frameArrived(data, tRecv) {
  tRecv = tRecv || performance.now();
  if (decoding) { waitingFrame = {data, tRecv}; return; }
  decoding = true;
  const dv = new DataView(data);
  const n = dv.getUint32(0, true);
  const head = JSON.parse(new TextDecoder().decode(new Uint8Array(data, 4, n)));
  if (ws && ws.readyState === 1) ws.send(JSON.stringify({type: "ack", seq: head.seq}));
  const at = (i) => 4 + n + head.buffers[i][0];
  const decoded = Promise.all(head.panes.map((p) => (p.fmt === "jpeg"
    ? decodeJpeg(data, at(p.buf), head.buffers[p.buf][1]) : null)))
    .then((bitmaps) => ({bitmaps, tPanes: performance.now()}),
          (err) => ({err, bitmaps: head.panes.map(() => null), tPanes: performance.now()}));
  decoded.then(() => {
    decoding = false;
    if (waitingFrame) { const w = waitingFrame; waitingFrame = null; frameArrived(w.data, w.tRecv); }
  });
  lastPaint = Promise.all([lastPaint, decoded]).then(([, dec]) => drawFrame(data, head, at, dec, tRecv))
    .catch((err) => { stats.errors += 1; showError(`the page could not draw a frame: ${err}`); });
}

function drawFrame(data, head, at, dec, tRecv) {
  // the panes (a draft's decoded bitmaps, or raw pixels), the overlays and labels; resolves once painted
  showError(dec.err ? `a draft frame could not be decoded (${dec.err}); the exact frame follows when the view stops`
    : "");
  stats.lastHead = head;
  const a = head.panes[0];
  const B = $("outB");
  const tPanes = dec.tPanes;
  head.panes.forEach((p, i) => {
    const canvas = i ? B : $("outA");
    if (p.fmt !== "jpeg") put(canvas, data, at(p.buf), p.w, p.h, p.ch);
    else if (dec.bitmaps[i]) putBitmap(canvas, dec.bitmaps[i]);
  });
  B.hidden = head.panes.length < 2;
  $("heatCanvas").hidden = !head.heat;
  $("heatLegend").hidden = !head.heat;
  if (head.heat) put($("heatCanvas"), data, at(head.heat.buf), head.heat.w, head.heat.h, 4);
  if (head.source) {
    put($("src"), data, at(head.source.buf), head.source.w, head.source.h, head.source.ch);
    srcFactor = head.source.factor;
  }
  const zoom = fit($("outStage"), $("outFrame"), a.w, a.h, $("native").checked);
  fit($("srcStage"), $("srcFrame"), $("src").width, $("src").height, false);
  footprint = head.footprint;
  const v = head.view;
  const changed = !lastView || JSON.stringify(lastView) !== JSON.stringify(v);
  if (changed) clearFlicker();
  $("measures").classList.toggle("stale", $("measures").dataset.seq !== String(head.seq));
  lastView = v;
  drawSource();
  swipe();
  $("paneLabel").textContent = head.panes.map((p, i) => `${i ? "B" : "A"}: ${p.method}`).join(" | ") +
    ` · ${v.width}×${v.height} px` +
    (zoom < 1 ? ` shown at ${Math.round(100 * zoom)} % (1:1 pixels: as computed)` : "") +
    (head.draft ? ` · draft (JPEG q${hello.draft_quality}) while moving` : "") +
    (v.narrowed ? ` (field of view narrowed to ${v.fov_deg.toFixed(1)}° ` +
    `to stay within ${hello.max_side} px)` : "");
  $("aim").textContent = `yaw ${v.yaw.toFixed(1)}° pitch ${v.pitch.toFixed(1)}°` +
    (v.roll !== undefined ? ` roll ${v.roll.toFixed(1)}°` : "") +
    (v.fov_deg !== undefined ? ` fov ${v.fov_deg.toFixed(1)}°` : "") +
    ` · server ${head.ms.total.toFixed(0)} ms`;
  $("cli").textContent = "python -m harness correct INPUT --model LENS --out OUT.png " + head.cli.join(" ");
  $("cli").dataset.args = JSON.stringify(head.cli);
  $("frameOut").textContent = `${head.frame + 1} / ${hello.source.frames}`;
  $("mapState").textContent = head.draft_map ? "draft map (exact every 4th pixel) while moving"
    : head.map_built ? "map built for this view" : "map reused";
  const t0 = head.t_input, tDrawn = performance.now();
  return new Promise((painted) => requestAnimationFrame(() => {
    const ch = new MessageChannel();      // runs after the frame that holds this paint
    ch.port1.onmessage = () => {
      stats.painted += 1;
      stats.latencies.push(performance.now() - t0);
      stats.frames.push({seq: head.seq, frame: head.frame, map_built: head.map_built, ms: head.ms,
                         draft: head.draft, source: Boolean(head.source), page_ms: tDrawn - tRecv, panes_ms: tPanes - tRecv, recv_at: tRecv - t0,
                         paint_wait: performance.now() - tDrawn,
                         // server clock (epoch ms) against the page's: queued, waited for the last paint, in transit
                         queued: head.clock.started - (performance.timeOrigin + t0),
                         held: head.clock.sent - head.clock.done,
                         transit: performance.timeOrigin + tRecv - head.clock.sent});
      if (stats.frames.length > 2000) { stats.frames.shift(); stats.latencies.shift(); }
      document.body.dataset.exact = head.draft ? "0" : "1";
      document.body.dataset.painted = String(head.seq);
      if (playing) advance();
      painted();
    };
    ch.port2.postMessage(0);
  }));
}

function drawSource() {
  // the overlay at the size it is shown (device pixels), not the fisheye frame's: redrawn on every frame
  const c = $("srcOverlay"), s = $("src"), f = $("srcFrame");
  const dpr = window.devicePixelRatio || 1;
  const dw = Math.max(1, Math.round((f.clientWidth || s.width) * dpr));
  const dh = Math.max(1, Math.round((f.clientHeight || s.height) * dpr));
  if (c.width !== dw || c.height !== dh) { c.width = dw; c.height = dh; }
  const g = c.getContext("2d"), k = srcFactor * dw / s.width;     // overlay px per source px
  g.clearRect(0, 0, c.width, c.height);
  const line = (pts, color, width, dash) => {
    if (!pts || pts.length < 2) return;
    g.beginPath(); g.strokeStyle = color; g.lineWidth = width; g.setLineDash(dash || []);
    g.moveTo(pts[0][0] * k + 0.5 * k, pts[0][1] * k + 0.5 * k);
    for (const p of pts) g.lineTo(p[0] * k + 0.5 * k, p[1] * k + 0.5 * k);
    g.stroke();
  };
  // source pixel (x, y) has its centre at display ((x + 0.5) k - 0.5 + 0.5) in canvas units
  line(hello.circle, "rgba(255,210,0,0.9)", 1.5);
  if (hello.uncertainty && hello.uncertainty.rim_circles && $("unc").checked) {
    for (const c2 of [hello.uncertainty.rim_circles[0], hello.uncertainty.rim_circles[2]]) {
      line(c2, "rgba(255,60,255,0.9)", 1.2, [4, 3]);
    }
  }
  if (hello.uncertainty && hello.uncertainty.theta_rings && $("unc").checked) {
    // the stated 2-sigma per field angle: a ring at each bin's angle, green below 0.5 px to red at 2 px and
    // above (the unflagged bar), labelled with its value
    // (labels on the upper-right diagonal, one where the last is at least a label's height away)
    const [ux, uy] = hello.lens.principal_point;
    g.font = `${Math.round(11 * dpr)}px system-ui, sans-serif`;
    let last = null;
    for (const r of hello.uncertainty.theta_rings) {
      const q = Math.max(0, Math.min(1, Math.log2(Math.max(r.px_2sigma, 1e-6) / 0.5) / 2));
      const color = `rgba(${Math.round(60 + 195 * q)},${Math.round(220 - 160 * q)},60,0.85)`;
      line(r.points, color, 1, [2, 3]);
      const p = r.points.reduce((a, b) => ((b[0] - ux) - (b[1] - uy) > (a[0] - ux) - (a[1] - uy) ? b : a),
                                r.points[0]);
      const x = (p[0] + 0.5) * k, y = (p[1] + 0.5) * k;
      if (last && Math.hypot(x - last[0], y - last[1]) < 14 * dpr) continue;
      last = [x, y];
      g.fillStyle = color;
      g.fillText(`${r.px_2sigma.toPrecision(2)}`, x + 3 * dpr, y - 3 * dpr);
    }
  }
  for (const f of footprint) line(f, "rgba(60,255,120,0.95)", 2);
  const [px, py] = hello.lens.principal_point;
  g.setLineDash([]); g.strokeStyle = "cyan"; g.lineWidth = 1.5;
  g.beginPath();
  g.moveTo((px + 0.5) * k - 6, (py + 0.5) * k); g.lineTo((px + 0.5) * k + 6, (py + 0.5) * k);
  g.moveTo((px + 0.5) * k, (py + 0.5) * k - 6); g.lineTo((px + 0.5) * k, (py + 0.5) * k + 6);
  g.stroke();
}

function swipe() {
  const on = state.ab;
  $("swipeBox").hidden = !on;
  $("swipeLine").hidden = !on;
  const x = Number($("swipe").value);
  $("outB").style.clipPath = `inset(0 0 0 ${x}%)`;
  $("swipeLine").style.left = `${x}%`;
}

function scaleFromSlider() {
  state.scale = Math.pow(2, Number($("scale").value));
  $("scaleOut").textContent = `${state.scale.toPrecision(3)}×`;
}

// -- aiming --------------------------------------------------------------------------------------------
let drag = null;
function degPerPx() {
  // the view's own angular step at its centre, as the server reports the view (UI scale only)
  if (!lastView) return 0.1;
  const fov = lastView.fov_deg !== undefined ? lastView.fov_deg : 90;
  return fov / $("outFrame").clientWidth;     // the view's width in CSS px (a draft's canvas may be smaller)
}
$("outStage").addEventListener("pointerdown", (e) => {
  drag = {x: e.clientX, y: e.clientY};
  try { $("outStage").setPointerCapture(e.pointerId); } catch (err) { /* a synthetic pointer */ }
});
$("outStage").addEventListener("pointermove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  drag = {x: e.clientX, y: e.clientY};
  const k = degPerPx();
  if (e.shiftKey && state.kind !== "cubemap") {
    state.roll = Math.max(-180, Math.min(180, state.roll + dx * 0.25));
  } else {
    state.yaw = ((state.yaw - dx * k + 540) % 360) - 180;
    state.pitch = Math.max(-90, Math.min(90, state.pitch + dy * k));
  }
  sendMoving();
});
const endDrag = () => { drag = null; };
$("outStage").addEventListener("pointerup", endDrag);
$("outStage").addEventListener("pointercancel", endDrag);
$("outStage").addEventListener("wheel", (e) => {
  e.preventDefault();
  if (state.kind === "cubemap") return;
  const f = Math.exp(e.deltaY * 0.001);
  const max = state.kind === "perspective" ? 179 : 360;
  state.fov = Math.max(1, Math.min(max, (state.fov || 90) * f));
  if (state.vfov !== null) state.vfov = Math.max(1, Math.min(state.kind === "equirect" ? 360 : 179, state.vfov * f));
  sendMoving();
}, {passive: false});

// a click on the fisheye frame aims the view there (the server asks the lens for the direction)
$("srcStage").addEventListener("click", (e) => {
  const r = $("srcFrame").getBoundingClientRect();
  if (!r.width || !ws) return;
  const k = srcFactor * r.width / $("src").width;            // CSS px per source px
  const x = (e.clientX - r.left) / k - 0.5, y = (e.clientY - r.top) / k - 0.5;
  ws.send(JSON.stringify({type: "aim_at", x, y}));
});

// -- controls ------------------------------------------------------------------------------------------
$("kind").onchange = () => { state.kind = $("kind").value; kindDefaults(state.kind); send(); };
$("face").onchange = () => { state.face = $("face").value; send(); };
$("scale").oninput = () => { scaleFromSlider(); sendMoving(); };
$("drafts").onchange = () => { state.drafts = $("drafts").checked; };
$("method").onchange = () => { state.method = $("method").value; send(); };
$("methodB").onchange = () => { state.methodB = $("methodB").value; send(); };
$("ab").onchange = () => { state.ab = $("ab").checked; send(); };
$("heat").onchange = () => { state.heat = $("heat").checked; send(); };
$("unc").onchange = () => drawSource();
$("native").onchange = refit;
$("swipe").oninput = swipe;
$("reset").onclick = () => { state.yaw = state.pitch = state.roll = 0; kindDefaults(state.kind); send(); };
$("flicker").onclick = () => { if (ws) ws.send(JSON.stringify({type: "flicker"})); };
$("scrub").oninput = () => { state.frame = Number($("scrub").value); send(moving()); };
$("play").onclick = () => {
  playing = !playing;
  $("play").textContent = playing ? "pause" : "play";
  if (playing) advance();
};
function advance() {
  // the next frame once this one is painted, at most at the video's own rate
  const fps = (hello && hello.source.fps) || 25;
  if (advancing) return;
  advancing = true;
  const wait = Math.max(0, 1000 / fps - (performance.now() - lastFrameTime));
  setTimeout(() => {
    advancing = false;
    if (!playing) return;
    lastFrameTime = performance.now();
    state.frame = (state.frame + 1) % hello.source.frames;
    $("scrub").value = String(state.frame);
    send(moving());
  }, wait);
}
function refit() {
  if (!lastView) return;
  fit($("outStage"), $("outFrame"), lastView.width, lastView.height, $("native").checked);
  fit($("srcStage"), $("srcFrame"), $("src").width, $("src").height, false);
  drawSource();
}
window.addEventListener("resize", refit);
scaleFromSlider();
connect();
