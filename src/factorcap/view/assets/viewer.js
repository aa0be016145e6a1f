/* factorcap viewer: a body drawn as planes (Yamaguchi et al. 2003, Fig. 3), from any angle.
 * Self-contained: canvas 2-D, no network. Data: <script id="fc-data" type="application/json">.
 * Coordinates: +Z up, metres when known. Vertices are int16, quantised per axis (-32768 = missing).
 * Test hook: window.factorcap = {state, setFrame, play, pause, setView, drawCount, benchmark}.
 */
(function () {
  "use strict";
  var DATA = JSON.parse(document.getElementById("fc-data").textContent);
  var canvas = document.getElementById("fc-canvas");
  var ctx = canvas.getContext("2d");
  var strip = document.getElementById("fc-strip");
  var sctx = strip.getContext("2d");
  var $ = function (id) { return document.getElementById(id); };
  var MISSING = -32768;

  function decode(m) {
    var bin = atob(m.data), n = bin.length, u8 = new Uint8Array(n);
    for (var i = 0; i < n; i++) u8[i] = bin.charCodeAt(i);
    var q = new Int16Array(u8.buffer), out = new Float32Array(q.length);
    var off = DATA.offset, sc = DATA.scale;
    for (var j = 0; j < q.length; j++) {
      var a = j % 3;
      out[j] = q[j] === MISSING ? NaN : off[a] + q[j] * sc[a];
    }
    return out;
  }

  var motions = DATA.motions.map(function (m) {
    m.pos = decode(m); delete m.data;
    m.duration = m.n_frames / m.rate;
    return m;
  });
  var primary = motions[0];
  var maxDuration = Math.max.apply(null, motions.map(function (m) { return m.duration; }));

  var state = {
    frame: 0, time: 0, playing: false, speed: 1, loop: true,
    yaw: DATA.view[DATA.layout], pitch: DATA.view.pitch, dist: 4, target: [0, 0, 1], fov: 0.6,
    planes: true, markers: true, labels: false, trails: false, grid: true,
    layout: DATA.layout, fps: 0, drawMs: 0, ready: false
  };
  var drawCount = 0, dirty = true;

  function fit() {
    var e = DATA.extent[state.layout];
    var lo = e[0], hi = e[1];
    state.target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    /* as render.fit_distance: width fits the horizontal field of view, height the vertical one */
    var rh = 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1]), rv = 0.6 * (hi[2] - lo[2]) + 0.15 * rh;
    var t = Math.tan(state.fov / 2), aspect = Math.max(1, canvas.clientWidth) / Math.max(1, canvas.clientHeight);
    state.dist = 1.15 * Math.max(rv / t, rh / (t * aspect), 1e-6);
    dirty = true;
  }

  /* ---- camera ---------------------------------------------------------------------------- */
  var cam = { eye: [0, 0, 0], r: [1, 0, 0], u: [0, 0, 1], f: [0, 1, 0], focal: 1, cx: 0, cy: 0 };
  function setupCamera(w, h) {
    var cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
    var cy = Math.cos(state.yaw), sy = Math.sin(state.yaw), t = state.target;
    var eye = [t[0] + state.dist * cp * cy, t[1] + state.dist * cp * sy, t[2] + state.dist * sp];
    var f = [t[0] - eye[0], t[1] - eye[1], t[2] - eye[2]];
    var nf = Math.hypot(f[0], f[1], f[2]); f = [f[0] / nf, f[1] / nf, f[2] / nf];
    var r = [f[1], -f[0], 0]; var nr = Math.hypot(r[0], r[1]) || 1; r = [r[0] / nr, r[1] / nr, 0];
    var u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    cam.eye = eye; cam.f = f; cam.r = r; cam.u = u;
    cam.focal = 0.5 * h / Math.tan(state.fov / 2); cam.cx = w / 2; cam.cy = h / 2;
  }
  var P = new Float64Array(3);
  function project(x, y, z) {   /* fills P = [sx, sy, depth]; depth <= near means not drawable */
    var vx = x - cam.eye[0], vy = y - cam.eye[1], vz = z - cam.eye[2];
    var d = vx * cam.f[0] + vy * cam.f[1] + vz * cam.f[2];
    var k = cam.focal / d;
    P[0] = cam.cx + k * (vx * cam.r[0] + vy * cam.r[1] + vz * cam.r[2]);
    P[1] = cam.cy - k * (vx * cam.u[0] + vy * cam.u[1] + vz * cam.u[2]);
    P[2] = d;
    return d > 1e-3 * state.dist;
  }

  function frameOf(m, t) { return Math.max(0, Math.min(m.n_frames - 1, Math.floor(t * m.rate + 1e-6))); }
  /* placement of motion m in the current layout: side by side turns each body to face -Y */
  function placementOf(m) {
    var side = state.layout === "side", a = side ? m.turn_side : 0;
    return { c: Math.cos(a), s: Math.sin(a), o: side ? m.offset_side : m.offset_overlay };
  }
  var W = new Float64Array(3);
  function place(pos, o, tr) {   /* fills W with the placed vertex at pos[o..o+2]; false if missing */
    var x = pos[o], y = pos[o + 1];
    if (x !== x) return false;
    W[0] = tr.c * x - tr.s * y + tr.o[0]; W[1] = tr.s * x + tr.c * y + tr.o[1]; W[2] = pos[o + 2] + tr.o[2];
    return true;
  }
  function projV(pos, o, tr) { return place(pos, o, tr) && project(W[0], W[1], W[2]); }

  /* ---- drawing --------------------------------------------------------------------------- */
  var LIGHT = [0.3, -0.5, 0.8];
  (function () { var n = Math.hypot(LIGHT[0], LIGHT[1], LIGHT[2]); LIGHT = LIGHT.map(function (v) { return v / n; }); })();

  function drawGrid() {
    var e = DATA.extent[state.layout], s = DATA.grid_step;
    var pad = 2 * s;
    var x0 = Math.floor((e[0][0] - pad) / s) * s, x1 = Math.ceil((e[1][0] + pad) / s) * s;
    var y0 = Math.floor((e[0][1] - pad) / s) * s, y1 = Math.ceil((e[1][1] + pad) / s) * s;
    ctx.strokeStyle = "rgba(80,90,110,0.35)"; ctx.lineWidth = 1;
    ctx.beginPath();
    var a = new Float64Array(2);
    function seg(ax, ay, bx, by) {
      if (!project(ax, ay, 0)) return; a[0] = P[0]; a[1] = P[1];
      if (!project(bx, by, 0)) return;
      ctx.moveTo(a[0], a[1]); ctx.lineTo(P[0], P[1]);
    }
    for (var x = x0; x <= x1 + 1e-9; x += s) seg(x, y0, x, y1);
    for (var y = y0; y <= y1 + 1e-9; y += s) seg(x0, y, x1, y);
    ctx.stroke();
  }

  var polys = [];
  function collect(m, fi, tr) {
    var nv = m.n_vertices, base = fi * nv * 3, pos = m.pos;
    for (var s = 0; s < m.segments.length; s++) {
      var seg = m.segments[s], idx = seg[2], n = idx.length;
      var pts = new Array(2 * n), depth = 0, ok = true;
      var w = new Array(3 * n);
      for (var k = 0; k < n; k++) {
        if (!projV(pos, base + 3 * idx[k], tr)) { ok = false; break; }
        pts[2 * k] = P[0]; pts[2 * k + 1] = P[1]; depth += P[2];
        w[3 * k] = W[0]; w[3 * k + 1] = W[1]; w[3 * k + 2] = W[2];
      }
      if (!ok) continue;
      /* polygon normal (Newell) for flat shading */
      var nx = 0, ny = 0, nz = 0;
      for (var k2 = 0; k2 < n; k2++) {
        var j = (k2 + 1) % n;
        nx += (w[3 * k2 + 1] - w[3 * j + 1]) * (w[3 * k2 + 2] + w[3 * j + 2]);
        ny += (w[3 * k2 + 2] - w[3 * j + 2]) * (w[3 * k2] + w[3 * j]);
        nz += (w[3 * k2] - w[3 * j]) * (w[3 * k2 + 1] + w[3 * j + 1]);
      }
      var nn = Math.hypot(nx, ny, nz) || 1;
      var shade = Math.abs((nx * LIGHT[0] + ny * LIGHT[1] + nz * LIGHT[2]) / nn);
      polys.push({ pts: pts, depth: depth / n, shade: shade, hue: m.hue, side: seg[1] });
    }
  }

  function drawMotionPoints(m, fi, tr) {
    var nv = m.n_vertices, pos = m.pos, base = fi * nv * 3;
    if (m.lines.length) {
      ctx.strokeStyle = "hsl(" + m.hue + ",45%,30%)"; ctx.lineWidth = 2.5; ctx.beginPath();
      for (var l = 0; l < m.lines.length; l++) {
        var a = base + 3 * m.lines[l][0], b = base + 3 * m.lines[l][1];
        if (!projV(pos, a, tr)) continue;
        var ax = P[0], ay = P[1];
        if (!projV(pos, b, tr)) continue;
        ctx.moveTo(ax, ay); ctx.lineTo(P[0], P[1]);
      }
      ctx.stroke();
    }
    if (state.trails) {
      var len = Math.max(2, Math.round(0.5 * m.rate)), f0 = Math.max(0, fi - len);
      ctx.strokeStyle = "hsla(" + m.hue + ",70%,45%,0.45)"; ctx.lineWidth = 1.2; ctx.beginPath();
      for (var p = 0; p < m.n_points; p++) {
        var pen = false;
        for (var f = f0; f <= fi; f++) {
          var o = (f * nv + p) * 3;
          if (!projV(pos, o, tr)) { pen = false; continue; }
          if (pen) ctx.lineTo(P[0], P[1]); else ctx.moveTo(P[0], P[1]);
          pen = true;
        }
      }
      ctx.stroke();
    }
    if (state.markers || state.labels || m.kind !== "planes") {
      ctx.font = "11px sans-serif";
      for (var q = 0; q < m.n_points; q++) {
        var o2 = base + 3 * q;
        if (!projV(pos, o2, tr)) continue;
        if (state.markers || m.kind !== "planes") {
          ctx.fillStyle = m.used[q] ? "hsl(" + m.hue + ",60%,25%)" : "hsl(" + ((m.hue + 180) % 360) + ",70%,45%)";
          ctx.beginPath(); ctx.arc(P[0], P[1], m.used[q] ? 2.5 : 3.5, 0, 6.2832); ctx.fill();
        }
        if (state.labels) { ctx.fillStyle = "#222"; ctx.fillText(m.labels[q], P[0] + 4, P[1] - 4); }
      }
    }
  }

  function draw() {
    var t0 = performance.now();
    var dpr = window.devicePixelRatio || 1;
    var w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    var g = ctx.createLinearGradient(0, 0, 0, h);
    g.addColorStop(0, "#f4f6fa"); g.addColorStop(1, "#d9dee8");
    ctx.fillStyle = g; ctx.fillRect(0, 0, w, h);
    setupCamera(w, h);
    if (state.grid) drawGrid();
    polys.length = 0;
    var frames = motions.map(function (m) { return frameOf(m, state.time); });
    var trs = motions.map(placementOf);
    if (state.planes) motions.forEach(function (m, i) { collect(m, frames[i], trs[i]); });
    polys.sort(function (a, b) { return b.depth - a.depth; });
    ctx.lineJoin = "round"; ctx.lineWidth = 0.8;
    for (var i = 0; i < polys.length; i++) {
      var p = polys[i], pts = p.pts;
      var light = 38 + 40 * p.shade, sat = p.side === "L" ? 55 : (p.side === "R" ? 70 : 45);
      var hue = p.side === "L" ? p.hue - 18 : (p.side === "R" ? p.hue + 18 : p.hue);
      ctx.fillStyle = "hsla(" + hue + "," + sat + "%," + light + "%,0.92)";
      ctx.strokeStyle = "hsl(" + hue + "," + sat + "%,22%)";
      ctx.beginPath(); ctx.moveTo(pts[0], pts[1]);
      for (var k = 2; k < pts.length; k += 2) ctx.lineTo(pts[k], pts[k + 1]);
      ctx.closePath(); ctx.fill(); ctx.stroke();
    }
    motions.forEach(function (m, i) { drawMotionPoints(m, frames[i], trs[i]); });
    state.frame = frames[0];
    updateHud(frames);
    drawCount++; dirty = false;
    state.drawMs = 0.9 * state.drawMs + 0.1 * (performance.now() - t0);
  }

  /* ---- HUD, timeline --------------------------------------------------------------------- */
  function runAt(m, f) {
    for (var i = 0; i < m.runs.length; i++) if (f >= m.runs[i][0] && f < m.runs[i][1]) return m.runs[i];
    return null;
  }
  function updateHud(frames) {
    var txt = "t " + state.time.toFixed(2) + " s";
    motions.forEach(function (m, i) {
      var r = runAt(m, frames[i]);
      txt += "  |  " + m.name + ": frame " + (frames[i] * m.step + m.first_frame) + (r ? " (" + r[2] + ")" : "");
    });
    $("fc-hud").textContent = txt;
    $("fc-fps").textContent = state.playing ? Math.round(state.fps) + " fps" : "";
    var slider = $("fc-time");
    if (document.activeElement !== slider || state.playing) slider.value = String(frames[0]);
  }
  function drawStrip() {
    var w = strip.clientWidth, h = strip.clientHeight, dpr = window.devicePixelRatio || 1;
    strip.width = Math.round(w * dpr); strip.height = Math.round(h * dpr);
    sctx.setTransform(dpr, 0, 0, dpr, 0, 0); sctx.clearRect(0, 0, w, h);
    var rows = motions.length, rh = h / rows;
    motions.forEach(function (m, i) {
      m.runs.forEach(function (r) {
        var x0 = r[0] / m.rate / maxDuration * w, x1 = r[1] / m.rate / maxDuration * w;
        sctx.fillStyle = r[3] ? "rgba(230,80,30,0.9)" : "hsla(" + m.hue + ",40%,60%,0.35)";
        sctx.fillRect(x0, i * rh, Math.max(1, x1 - x0), rh - 1);
      });
    });
  }

  /* ---- playback -------------------------------------------------------------------------- */
  var last = null, fpsT = 0, fpsN = 0;
  function tick(now) {
    if (state.playing) {
      if (last !== null) {
        var dt = Math.min(0.25, (now - last) / 1000);
        state.time += dt * state.speed;
        if (state.time >= maxDuration) {
          if (state.loop) state.time = state.time % maxDuration;
          else { state.time = maxDuration - 1e-6; pause(); }
        }
        fpsN++; fpsT += now - last;
        if (fpsT > 500) { state.fps = 1000 * fpsN / fpsT; fpsN = 0; fpsT = 0; }
      }
      last = now; dirty = true;
    } else last = null;
    if (dirty) draw();
    requestAnimationFrame(tick);
  }
  function play() { state.playing = true; $("fc-play").textContent = "Pause"; dirty = true; }
  function pause() { state.playing = false; $("fc-play").textContent = "Play"; dirty = true; }
  function setFrame(f) {
    f = Math.max(0, Math.min(primary.n_frames - 1, Math.round(f)));
    state.time = f / primary.rate; dirty = true; draw();
    return state.frame;
  }

  /* ---- input ----------------------------------------------------------------------------- */
  var drag = null;
  canvas.addEventListener("mousedown", function (e) {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey }; e.preventDefault();
  });
  window.addEventListener("mouseup", function () { drag = null; });
  window.addEventListener("mousemove", function (e) {
    if (!drag) return;
    var dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      var k = state.dist / cam.focal;
      for (var a = 0; a < 3; a++) state.target[a] += k * (-dx * cam.r[a] + dy * cam.u[a]);
    } else {
      state.yaw -= dx * 0.01;
      state.pitch = Math.max(-1.5, Math.min(1.5, state.pitch + dy * 0.01));
    }
    dirty = true;
  });
  canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  canvas.addEventListener("wheel", function (e) {
    state.dist *= Math.exp(0.001 * e.deltaY); dirty = true; e.preventDefault();
  }, { passive: false });
  window.addEventListener("keydown", function (e) {
    if (e.target.tagName === "SELECT") return;
    if (e.key === " ") { state.playing ? pause() : play(); e.preventDefault(); }
    else if (e.key === "ArrowRight") setFrame(state.frame + 1);
    else if (e.key === "ArrowLeft") setFrame(state.frame - 1);
    else if (e.key === "r") { state.yaw = DATA.view[state.layout]; state.pitch = DATA.view.pitch; fit(); }
  });
  $("fc-play").addEventListener("click", function () { state.playing ? pause() : play(); });
  $("fc-speed").addEventListener("change", function (e) { state.speed = parseFloat(e.target.value); });
  $("fc-loop").addEventListener("change", function (e) { state.loop = e.target.checked; });
  $("fc-time").addEventListener("input", function (e) { setFrame(parseInt(e.target.value, 10)); });
  ["planes", "markers", "labels", "trails", "grid"].forEach(function (k) {
    var el = $("fc-" + k); el.checked = state[k];
    el.addEventListener("change", function () { state[k] = el.checked; dirty = true; });
  });
  var lay = $("fc-layout");
  lay.value = state.layout;
  lay.addEventListener("change", function () { state.layout = lay.value; state.yaw = DATA.view[state.layout]; fit(); });
  if (motions.length < 2) lay.parentNode.style.display = "none";
  window.addEventListener("resize", function () { dirty = true; drawStrip(); });

  $("fc-time").max = String(primary.n_frames - 1);
  var legend = $("fc-legend");
  motions.forEach(function (m) {
    var s = document.createElement("span");
    s.innerHTML = '<i style="background:hsl(' + m.hue + ',55%,55%)"></i>';
    s.appendChild(document.createTextNode(m.name + " (" + m.kind + ", " + m.n_frames + " frames, " + m.rate + " Hz)"));
    legend.appendChild(s);
  });
  if (DATA.notes.length) { $("fc-notes").textContent = DATA.notes.join("  \u2022  "); }

  function benchmark(n) {   /* draw n consecutive frames synchronously; returns ms per frame */
    var t0 = performance.now(), f0 = state.frame;
    for (var i = 0; i < n; i++) { state.time = ((f0 + i) % primary.n_frames) / primary.rate; draw(); }
    return (performance.now() - t0) / n;
  }

  fit();
  drawStrip();
  draw();
  state.ready = true;
  window.factorcap = {
    state: state, setFrame: setFrame, play: play, pause: pause, fit: fit,
    setView: function (yaw, pitch, dist) {
      if (yaw !== undefined && yaw !== null) state.yaw = yaw;
      if (pitch !== undefined && pitch !== null) state.pitch = pitch;
      if (dist !== undefined && dist !== null) state.dist = dist;
      dirty = true; draw();
    },
    drawCount: function () { return drawCount; },
    benchmark: benchmark,
    motions: motions.map(function (m) { return { name: m.name, n_frames: m.n_frames, rate: m.rate, kind: m.kind, runs: m.runs }; })
  };
  requestAnimationFrame(tick);
})();
