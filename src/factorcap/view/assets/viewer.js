/* factorcap viewer: a body drawn as closed solids of planes (after Yamaguchi et al. 2003, Fig. 3),
 * the recovered cameras as frusta, and each camera's own view with the 2-D tracks against the
 * reprojected 3-D points. Self-contained: canvas 2-D, no network.
 * Data: <script id="fc-data" type="application/json"> (see factorcap/view/html.py): per motion the
 * points as int16 (per-motion offset and step, -32768 = missing), frame-differenced per series and
 * gzip-compressed; the solids' corners are derived here from the recipe `ops` (body.py does the same).
 * Coordinates: +Z up, metres when known.
 * Test hook: window.factorcap = {state, setFrame, play, pause, setView, selectCamera, coverage, ...}.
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

  /* ---- decoding ---------------------------------------------------------------------------- */
  function inflate(b64) {
    var bin = atob(b64), n = bin.length, u8 = new Uint8Array(n);
    for (var i = 0; i < n; i++) u8[i] = bin.charCodeAt(i);
    var stream = new Blob([u8]).stream().pipeThrough(new DecompressionStream("gzip"));
    return new Response(stream).arrayBuffer().then(function (buf) { return new Int16Array(buf); });
  }
  /* series-major frame differences -> frame-major floats: out[(f * nItems + item) * dim + axis] */
  function undelta(d, nFrames, dim, off, sc) {
    var nSeries = nFrames ? d.length / nFrames : 0, out = new Float32Array(d.length);
    var nItems = nSeries / dim;
    for (var s = 0; s < nSeries; s++) {
      var acc = 0, item = (s / dim) | 0, a = s % dim, base = s * nFrames;
      for (var f = 0; f < nFrames; f++) {
        acc = ((acc + d[base + f]) << 16) >> 16;
        out[(f * nItems + item) * dim + a] = acc === MISSING ? NaN : off[a] + acc * sc[a];
      }
    }
    return out;
  }

  var motions = DATA.motions, primary = motions[0], maxDuration = 0;
  var state = {
    frame: 0, time: 0, playing: false, speed: 1, loop: true,
    yaw: DATA.view[DATA.layout], pitch: DATA.view.pitch, dist: 4, target: [0, 0, 1], fov: 0.6,
    planes: true, markers: false, labels: false, trails: false, grid: true, cameras: true,
    layout: DATA.layout, fps: 0, drawMs: 0, ready: false, camView: null, hover: null,
    selected: null, noData: false, fitBody: false
  };
  var drawCount = 0, dirty = true;

  function prepare(m) {
    m.duration = m.n_frames / m.rate;
    m.nv = m.n_points + m.ops.reduce(function (n, op) {
      return n + (op[0] === "box" ? 8 : op[0] === "prism" ? 2 * op[1].length : 1);
    }, 0);
    m.V = new Float64Array(3 * m.nv); m.Vframe = -1;
    m.screen = new Float32Array(2 * m.n_points).fill(NaN);
    m.segVerts = m.segments.map(function (s) {
      var set = {}; s[2].forEach(function (f) { f.forEach(function (v) { set[v] = 1; }); });
      return Object.keys(set).map(Number);
    });
    m.missFrac = new Float32Array(m.n_frames);
    for (var f = 0; f < m.n_frames; f++) {
      var miss = 0;
      for (var p = 0; p < m.n_points; p++) if (m.pos[(f * m.n_points + p) * 3] !== m.pos[(f * m.n_points + p) * 3]) miss++;
      m.missFrac[f] = m.n_points ? miss / m.n_points : 1;
    }
    if (m.videos) m.videoEls = m.videos.map(function (v) {
      var el = document.createElement("video");
      el.muted = true; el.preload = "auto"; el.playsInline = true; el.src = v.src;
      /* attached (but not shown): a detached paused video may never decode a sought frame */
      el.style.cssText = "position:absolute;left:0;top:0;width:2px;height:2px;opacity:0;pointer-events:none";
      document.body.appendChild(el);
      el.addEventListener("seeked", function () { dirty = true; });
      el.addEventListener("loadeddata", function () { dirty = true; });
      return el;
    });
  }

  /* ---- derived vertices (the same recipe as factorcap.view.body.BodyModel.vertices) ---------- */
  var RIGHT = new Float64Array(3);
  function bodyRight(m, V) {
    for (var i = 0; i < m.side_refs.length; i++) {
      var a = 3 * m.side_refs[i][0], b = 3 * m.side_refs[i][1];
      var x = V[b] - V[a], y = V[b + 1] - V[a + 1];
      if (x === x && y === y && V[b + 2] === V[b + 2] && V[a + 2] === V[a + 2]) {
        var n = Math.hypot(x, y);
        if (n > 0) { RIGHT[0] = x / n; RIGHT[1] = y / n; RIGHT[2] = 0; return RIGHT; }
        break;
      }
    }
    RIGHT[0] = m.right_fallback[0]; RIGHT[1] = m.right_fallback[1]; RIGHT[2] = m.right_fallback[2];
    return RIGHT;
  }
  function verticesOf(m, fi) {
    var V = m.V;
    if (m.Vframe === fi) return V;
    var np = m.n_points, base = fi * np * 3, pos = m.pos, size = m.size, k = np, boxes = [];
    for (var i = 0; i < 3 * np; i++) V[i] = pos[base + i];
    /* boxes feed no other op: every other vertex first, then the body's right, then boxes */
    for (var o = 0; o < m.ops.length; o++) {
      var op = m.ops[o], kind = op[0], q = 3 * k;
      if (kind === "mean") {
        var idx = op[1], sx = 0, sy = 0, sz = 0;
        for (var j = 0; j < idx.length; j++) { sx += V[3 * idx[j]]; sy += V[3 * idx[j] + 1]; sz += V[3 * idx[j] + 2]; }
        V[q] = sx / idx.length; V[q + 1] = sy / idx.length; V[q + 2] = sz / idx.length; k += 1;
      } else if (kind === "extend") {
        var a = 3 * op[1], b = 3 * op[2], f = op[3];
        for (var c = 0; c < 3; c++) V[q + c] = V[b + c] + f * (V[b + c] - V[a + c]);
        k += 1;
      } else if (kind === "along") {
        var a2 = 3 * op[1], p2 = 3 * op[2], q2 = 3 * op[3];
        var dx = V[p2] - V[q2], dy = V[p2 + 1] - V[q2 + 1], dz = V[p2 + 2] - V[q2 + 2];
        var s = op[4] * size / Math.hypot(dx, dy, dz);
        V[q] = V[a2] + s * dx; V[q + 1] = V[a2 + 1] + s * dy; V[q + 2] = V[a2 + 2] + s * dz; k += 1;
      } else if (kind === "local") {   /* a point fixed in the frame of three markers */
        local(V, op, q); k += 1;
      } else if (kind === "mirror") {   /* v_p reflected in the plane bisecting v_a v_b */
        var pm = 3 * op[1], am = 3 * op[2], bm = 3 * op[3];
        var mx = V[bm] - V[am], my = V[bm + 1] - V[am + 1], mz = V[bm + 2] - V[am + 2], mn = Math.hypot(mx, my, mz);
        mx /= mn; my /= mn; mz /= mn;
        var dm = (V[pm] - 0.5 * (V[am] + V[bm])) * mx + (V[pm + 1] - 0.5 * (V[am + 1] + V[bm + 1])) * my +
                 (V[pm + 2] - 0.5 * (V[am + 2] + V[bm + 2])) * mz;
        V[q] = V[pm] - 2 * dm * mx; V[q + 1] = V[pm + 1] - 2 * dm * my; V[q + 2] = V[pm + 2] - 2 * dm * mz; k += 1;
      } else if (kind === "box") {
        boxes.push([op, q]); k += 8;
      } else {
        prism(V, op[1], op[2] * size, q); k += 2 * op[1].length;
      }
    }
    if (boxes.length) {
      var right = bodyRight(m, V);
      for (var bi = 0; bi < boxes.length; bi++) box(V, boxes[bi][0], size, right, boxes[bi][1]);
    }
    m.Vframe = fi;
    return V;
  }
  function box(V, op, size, right, q) {   /* as body._box */
    var a = 3 * op[1], b = 3 * op[2];
    var bone = [V[b] - V[a], V[b + 1] - V[a + 1], V[b + 2] - V[a + 2]], nb = Math.hypot(bone[0], bone[1], bone[2]);
    var e = [bone[0] / nb, bone[1] / nb, bone[2] / nb];
    function perp(x) { var d = x[0] * e[0] + x[1] * e[1] + x[2] * e[2]; return [x[0] - d * e[0], x[1] - d * e[1], x[2] - d * e[2]]; }
    function len(x) { return Math.hypot(x[0], x[1], x[2]); }
    var u = perp(right);
    if (len(u) < 0.2) u = perp([-right[1], right[0], 0]);   /* forward = up x right, up = +Z */
    if (op[5] >= 0) {
      var r0 = 3 * op[5], r1 = 3 * op[6];
      var ref = perp([V[r1] - V[r0], V[r1 + 1] - V[r0 + 1], V[r1 + 2] - V[r0 + 2]]);
      if (len(ref) >= 0.05 * nb) u = ref;
    }
    var nu = len(u); u = [u[0] / nu, u[1] / nu, u[2] / nu];
    var w = [e[1] * u[2] - e[2] * u[1], e[2] * u[0] - e[0] * u[2], e[0] * u[1] - e[1] * u[0]];
    var hu = 0.5 * op[3] * size, hw = 0.5 * op[4] * size;
    var cs = [[-hu, -hw], [hu, -hw], [hu, hw], [-hu, hw]], ends = [a, b], o = q;
    for (var i = 0; i < 2; i++) for (var j = 0; j < 4; j++) {
      for (var c = 0; c < 3; c++) V[o + c] = V[ends[i] + c] + cs[j][0] * u[c] + cs[j][1] * w[c];
      o += 3;
    }
  }
  function local(V, op, q) {   /* as clusters.triad_frames: x to v_b, z normal to the triangle */
    var a = 3 * op[1], b = 3 * op[2], c = 3 * op[3];
    var e1 = [V[b] - V[a], V[b + 1] - V[a + 1], V[b + 2] - V[a + 2]], n1 = Math.hypot(e1[0], e1[1], e1[2]);
    e1 = [e1[0] / n1, e1[1] / n1, e1[2] / n1];
    var d = [V[c] - V[a], V[c + 1] - V[a + 1], V[c + 2] - V[a + 2]];
    var e3 = [e1[1] * d[2] - e1[2] * d[1], e1[2] * d[0] - e1[0] * d[2], e1[0] * d[1] - e1[1] * d[0]];
    var n3 = Math.hypot(e3[0], e3[1], e3[2]); e3 = [e3[0] / n3, e3[1] / n3, e3[2] / n3];
    var e2 = [e3[1] * e1[2] - e3[2] * e1[1], e3[2] * e1[0] - e3[0] * e1[2], e3[0] * e1[1] - e3[1] * e1[0]];
    for (var i = 0; i < 3; i++) V[q + i] = V[a + i] + op[4] * e1[i] + op[5] * e2[i] + op[6] * e3[i];
  }
  function prism(V, idx, t, q) {
    var n = idx.length, nx = 0, ny = 0, nz = 0;
    for (var i = 0; i < n; i++) {
      var a = 3 * idx[i], b = 3 * idx[(i + 1) % n];
      nx += (V[a + 1] - V[b + 1]) * (V[a + 2] + V[b + 2]);
      ny += (V[a + 2] - V[b + 2]) * (V[a] + V[b]);
      nz += (V[a] - V[b]) * (V[a + 1] + V[b + 1]);
    }
    var nn = Math.hypot(nx, ny, nz), h = 0.5 * t / nn;
    for (var k = 0; k < n; k++) {
      var s = 3 * idx[k];
      V[q + 3 * k] = V[s] - h * nx; V[q + 3 * k + 1] = V[s + 1] - h * ny; V[q + 3 * k + 2] = V[s + 2] - h * nz;
      V[q + 3 * (k + n)] = V[s] + h * nx; V[q + 3 * (k + n) + 1] = V[s + 1] + h * ny; V[q + 3 * (k + n) + 2] = V[s + 2] + h * nz;
    }
  }

  /* ---- projections ------------------------------------------------------------------------- */
  var cam = { eye: [0, 0, 0], r: [1, 0, 0], u: [0, 0, 1], f: [0, 1, 0], focal: 1, cx: 0, cy: 0 };
  var P = new Float64Array(3);
  function viewAxes() {   /* forward, right, up of the orbit camera for the current yaw and pitch */
    var cp = Math.cos(state.pitch), sp = Math.sin(state.pitch), cy = Math.cos(state.yaw), sy = Math.sin(state.yaw);
    var f = [-cp * cy, -cp * sy, -sp], r = [f[1], -f[0], 0], nr = Math.hypot(r[0], r[1]);
    r = nr > 1e-9 ? [r[0] / nr, r[1] / nr, 0] : [Math.sin(state.yaw), -Math.cos(state.yaw), 0];
    var u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    return [f, r, u];
  }
  /* the eye distance at which the scene's box fits the canvas seen from the current direction */
  function bodyExtent() {   /* the placed bodies of the shown frame (null when nothing is seen) */
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    motions.forEach(function (m) {
      var V = verticesOf(m, frameOf(m, state.time)), tr = placementOf(m);
      for (var o = 0; o < V.length; o += 3) if (place(V, o, tr))
        for (var c = 0; c < 3; c++) { lo[c] = Math.min(lo[c], W[c]); hi[c] = Math.max(hi[c], W[c]); }
    });
    return lo[0] <= hi[0] ? [lo, hi] : null;
  }
  function fit() {   /* the whole scene, or with "f" (state.fitBody) the bodies of this frame */
    var e = (state.fitBody && bodyExtent()) || DATA.extent[state.layout], lo = e[0], hi = e[1];
    state.target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    var ax = viewAxes(), t = Math.tan(state.fov / 2);
    var aspect = Math.max(1, canvas.clientWidth) / Math.max(1, canvas.clientHeight), need = 1e-6;
    for (var i = 0; i < 8; i++) {
      var c = [(i & 1 ? hi : lo)[0] - state.target[0], (i & 2 ? hi : lo)[1] - state.target[1], (i & 4 ? hi : lo)[2] - state.target[2]];
      var dot = function (v) { return c[0] * v[0] + c[1] * v[1] + c[2] * v[2]; };
      var toward = -dot(ax[0]);   /* how much nearer the eye than the target */
      need = Math.max(need, Math.abs(dot(ax[1])) / (t * aspect) + toward, Math.abs(dot(ax[2])) / t + toward);
    }
    state.dist = 1.12 * need;
    dirty = true;
  }
  function setupCamera(w, h) {
    var cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
    var cy = Math.cos(state.yaw), sy = Math.sin(state.yaw), t = state.target;
    var eye = [t[0] + state.dist * cp * cy, t[1] + state.dist * cp * sy, t[2] + state.dist * sp];
    var f = [t[0] - eye[0], t[1] - eye[1], t[2] - eye[2]];
    var nf = Math.hypot(f[0], f[1], f[2]); f = [f[0] / nf, f[1] / nf, f[2] / nf];
    var r = [f[1], -f[0], 0], nr = Math.hypot(r[0], r[1]);
    r = nr > 1e-9 ? [r[0] / nr, r[1] / nr, 0] : [Math.sin(state.yaw), -Math.cos(state.yaw), 0];
    var u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
    cam.eye = eye; cam.f = f; cam.r = r; cam.u = u;
    cam.focal = 0.5 * h / Math.tan(state.fov / 2); cam.cx = w / 2; cam.cy = h / 2;
    /* light from behind the viewer's left shoulder, above */
    var L = [0, 1, 2].map(function (i) { return -0.6 * f[i] + 0.6 * u[i] - 0.45 * r[i]; });
    var nl = Math.hypot(L[0], L[1], L[2]); cam.light = L.map(function (v) { return v / nl; });
  }
  function projectOrbit(x, y, z) {   /* fills P = [sx, sy, depth]; false when not drawable */
    var vx = x - cam.eye[0], vy = y - cam.eye[1], vz = z - cam.eye[2];
    var d = vx * cam.f[0] + vy * cam.f[1] + vz * cam.f[2], k = cam.focal / d;
    P[0] = cam.cx + k * (vx * cam.r[0] + vy * cam.r[1] + vz * cam.r[2]);
    P[1] = cam.cy - k * (vx * cam.u[0] + vy * cam.u[1] + vz * cam.u[2]);
    P[2] = d;
    return d > 1e-3 * state.dist;
  }
  /* a recovered camera: pixels (x right, y down) of a point of the upright scene frame */
  var IMG = new Float64Array(3);
  function projectCamera(c, x, y, z) {
    if (c.kind === "affine") {
      var A = c.A;
      IMG[0] = A[0][0] * x + A[0][1] * y + A[0][2] * z + c.b[0];
      IMG[1] = A[1][0] * x + A[1][1] * y + A[1][2] * z + c.b[1];
      IMG[2] = c.axisv[0] * x + c.axisv[1] * y + c.axisv[2] * z;
      return IMG[0] === IMG[0];
    }
    var R = c.R, t = c.t;
    var X = R[0][0] * x + R[0][1] * y + R[0][2] * z + t[0];
    var Y = R[1][0] * x + R[1][1] * y + R[1][2] * z + t[1];
    var Z = R[2][0] * x + R[2][1] * y + R[2][2] * z + t[2];
    if (!(Z > 0)) return false;
    var xn = X / Z, yn = Y / Z, d = c.dist;
    if (c.fisheye) {  /* OpenCV fisheye (Kannala-Brandt): d = k1..k4 */
      var r = Math.hypot(xn, yn), th = Math.atan(r), t2 = th * th;
      var thd = th * (1 + t2 * (d[0] + t2 * (d[1] + t2 * (d[2] + t2 * d[3]))));
      var kf = r > 1e-15 ? thd / r : 1;
      xn *= kf; yn *= kf;
    } else if (d[0] || d[1] || d[2] || d[3] || d[4]) {  /* OpenCV radial-tangential: k1, k2, p1, p2, k3 */
      var r2 = xn * xn + yn * yn, rad = 1 + r2 * (d[0] + r2 * (d[1] + r2 * (d[4] || 0)));
      var xd = xn * rad + 2 * d[2] * xn * yn + d[3] * (r2 + 2 * xn * xn);
      var yd = yn * rad + d[2] * (r2 + 2 * yn * yn) + 2 * d[3] * xn * yn;
      xn = xd; yn = yd;
    }
    IMG[0] = c.K[0][0] * xn + c.K[0][1] * yn + c.K[0][2];
    IMG[1] = c.K[1][1] * yn + c.K[1][2];
    IMG[2] = Z;
    return true;
  }
  var view = { s: 1, ox: 0, oy: 0 };   /* image pixels -> canvas pixels in the camera view */
  function projectCamView(x, y, z) {
    if (!projectCamera(state.camView.c, x, y, z)) return false;
    P[0] = view.ox + view.s * IMG[0]; P[1] = view.oy + view.s * IMG[1]; P[2] = IMG[2];
    return P[0] === P[0];
  }
  var project = projectOrbit;

  function frameOf(m, t) { return Math.max(0, Math.min(m.n_frames - 1, Math.floor(t * m.rate + 1e-6))); }
  function placementOf(m) {
    if (state.camView) return { c: 1, s: 0, o: [0, 0, 0] };   /* camera views see the recovery's own frame */
    var side = state.layout === "side", a = side ? m.turn_side : 0;
    return { c: Math.cos(a), s: Math.sin(a), o: side ? m.offset_side : m.offset_overlay };
  }
  var W = new Float64Array(3);
  function place(V, o, tr) {   /* fills W with the placed vertex V[o..o+2]; false if missing */
    var x = V[o], y = V[o + 1];
    if (x !== x || y !== y || V[o + 2] !== V[o + 2]) return false;
    W[0] = tr.c * x - tr.s * y + tr.o[0]; W[1] = tr.s * x + tr.c * y + tr.o[1]; W[2] = V[o + 2] + tr.o[2];
    return true;
  }
  function projV(V, o, tr) { return place(V, o, tr) && project(W[0], W[1], W[2]); }

  /* ---- colours ----------------------------------------------------------------------------- */
  var colourCache = {};
  function segColour(m, side, shade, alpha) {   /* cached: 64 shades per motion, side and alpha */
    var level = Math.round(63 * Math.max(0, Math.min(1, shade))), key = m.hue + side + level + "|" + alpha;
    var c = colourCache[key];
    if (c) return c;
    var hue = side === "R" ? (m.hue + 150) % 360 : m.hue, sat = side ? 62 : 14, light = 28 + 48 * level / 63;
    return (colourCache[key] = ["hsla(" + hue + "," + sat + "%," + light.toFixed(1) + "%," + alpha + ")",
      "hsla(" + hue + "," + sat + "%,18%," + alpha + ")"]);
  }
  function residualColour(r, thr) {
    var h = 120 * Math.max(0, Math.min(1, 1 - (r - thr) / (3 * thr)));
    return "hsl(" + h + ",85%,42%)";
  }

  /* ---- solids ------------------------------------------------------------------------------ */
  /* outlines: drawn when still; while playing the faces are filled only (outlines cost 4x the
   * drawing time in a software canvas), the flat shading keeps the solids apart */
  var faces = [], FW = new Float64Array(3 * 64), EDGES = true;
  function collect(m, fi, tr, only, out) {
    var V = verticesOf(m, fi), cull = !state.camView;
    for (var s = 0; s < m.segments.length; s++) {
      if (only !== undefined && only !== s) continue;
      var seg = m.segments[s], sv = m.segVerts[s], cx = 0, cy = 0, cz = 0, ok = true;
      for (var i = 0; i < sv.length; i++) {
        if (!place(V, 3 * sv[i], tr)) { ok = false; break; }
        cx += W[0]; cy += W[1]; cz += W[2];
      }
      if (!ok || !sv.length) continue;
      cx /= sv.length; cy /= sv.length; cz /= sv.length;
      for (var fidx = 0; fidx < seg[2].length; fidx++) {
        var face = seg[2][fidx], n = face.length, w = FW, pts = new Float32Array(2 * n);
        var depth = 0, fx = 0, fy = 0, fz = 0, drawable = true;
        for (var k = 0; k < n; k++) {
          place(V, 3 * face[k], tr);
          w[3 * k] = W[0]; w[3 * k + 1] = W[1]; w[3 * k + 2] = W[2];
          fx += W[0]; fy += W[1]; fz += W[2];
          if (!project(W[0], W[1], W[2])) { drawable = false; break; }
          pts[2 * k] = P[0]; pts[2 * k + 1] = P[1]; depth += P[2];
        }
        if (!drawable) continue;
        fx /= n; fy /= n; fz /= n;
        var nx = 0, ny = 0, nz = 0;
        for (var a = 0; a < n; a++) {
          var b = (a + 1) % n;
          nx += (w[3 * a + 1] - w[3 * b + 1]) * (w[3 * a + 2] + w[3 * b + 2]);
          ny += (w[3 * a + 2] - w[3 * b + 2]) * (w[3 * a] + w[3 * b]);
          nz += (w[3 * a] - w[3 * b]) * (w[3 * a + 1] + w[3 * b + 1]);
        }
        var nn = Math.hypot(nx, ny, nz) || 1; nx /= nn; ny /= nn; nz /= nn;
        if (nx * (fx - cx) + ny * (fy - cy) + nz * (fz - cz) < 0) { nx = -nx; ny = -ny; nz = -nz; }
        if (cull && nx * (cam.eye[0] - fx) + ny * (cam.eye[1] - fy) + nz * (cam.eye[2] - fz) <= 0) continue;
        var shade = state.camView ? 0.6 : Math.max(0, nx * cam.light[0] + ny * cam.light[1] + nz * cam.light[2]);
        out.push({ pts: pts, depth: depth / n, shade: shade, m: m, side: seg[1] });
      }
    }
  }
  function fillFaces(c, list, alpha) {
    list.sort(function (a, b) { return b.depth - a.depth; });
    c.lineJoin = "bevel"; c.lineWidth = 1;
    for (var i = 0; i < list.length; i++) {
      var p = list[i], pts = p.pts, col = segColour(p.m, p.side, p.shade, alpha);
      c.fillStyle = col[0]; c.strokeStyle = col[1];
      c.beginPath(); c.moveTo(pts[0], pts[1]);
      for (var k = 2; k < pts.length; k += 2) c.lineTo(pts[k], pts[k + 1]);
      c.closePath(); c.fill(); if (EDGES && !state.playing) c.stroke();
    }
  }

  /* ---- scene parts ------------------------------------------------------------------------- */
  function drawGrid() {
    var e = DATA.extent[state.layout], s = DATA.grid_step, pad = 2 * s;
    var x0 = Math.floor((e[0][0] - pad) / s) * s, x1 = Math.ceil((e[1][0] + pad) / s) * s;
    var y0 = Math.floor((e[0][1] - pad) / s) * s, y1 = Math.ceil((e[1][1] + pad) / s) * s;
    ctx.strokeStyle = "rgba(80,90,110,0.35)"; ctx.lineWidth = 1; ctx.beginPath();
    var ax = 0, ay = 0;
    function seg(a1, a2, b1, b2) {
      if (!project(a1, a2, 0)) return; ax = P[0]; ay = P[1];
      if (!project(b1, b2, 0)) return;
      ctx.moveTo(ax, ay); ctx.lineTo(P[0], P[1]);
    }
    for (var x = x0; x <= x1 + 1e-9; x += s) seg(x, y0, x, y1);
    for (var y = y0; y <= y1 + 1e-9; y += s) seg(x0, y, x1, y);
    ctx.stroke();
  }
  function drawFrusta(m, tr) {
    if (!m.cameras || !m.cameras.length) return;
    ctx.font = "12px sans-serif"; ctx.lineWidth = 1.4;
    m.cameras.forEach(function (c) {
      var fr = c.frustum, sp = [];
      for (var i = 0; i < 5; i++) {
        if (!place(fr[i], 0, tr) || !project(W[0], W[1], W[2])) return;
        sp.push([P[0], P[1]]);
      }
      ctx.strokeStyle = "rgba(40,45,60,0.85)"; ctx.fillStyle = "rgba(60,70,95,0.12)";
      ctx.beginPath(); ctx.moveTo(sp[1][0], sp[1][1]);
      for (var k = 2; k < 5; k++) ctx.lineTo(sp[k][0], sp[k][1]);
      ctx.closePath(); ctx.fill(); ctx.stroke();
      ctx.beginPath();
      for (var j = 1; j < 5; j++) { ctx.moveTo(sp[0][0], sp[0][1]); ctx.lineTo(sp[j][0], sp[j][1]); }
      ctx.stroke();
      /* the image's top edge drawn thick: which way is up in that camera */
      ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(sp[1][0], sp[1][1]); ctx.lineTo(sp[2][0], sp[2][1]); ctx.stroke();
      ctx.lineWidth = 1.4; ctx.fillStyle = "#223";
      ctx.fillText(c.name + (c.kind === "affine" ? " (affine)" : ""), sp[0][0] + 5, sp[0][1] - 5);
    });
  }
  function drawPoints(m, fi, tr) {
    var V = verticesOf(m, fi), planes = m.kind === "planes";
    if (m.lines.length) {
      ctx.strokeStyle = "hsl(" + m.hue + ",45%,30%)"; ctx.lineWidth = 2.5; ctx.beginPath();
      for (var l = 0; l < m.lines.length; l++) {
        if (!projV(V, 3 * m.lines[l][0], tr)) continue;
        var ax = P[0], ay = P[1];
        if (!projV(V, 3 * m.lines[l][1], tr)) continue;
        ctx.moveTo(ax, ay); ctx.lineTo(P[0], P[1]);
      }
      ctx.stroke();
    }
    if (state.trails) drawTrails(m, fi, tr);
    for (var q = 0; q < m.n_points; q++) {
      m.screen[2 * q] = NaN; m.screen[2 * q + 1] = NaN;
      if (!projV(V, 3 * q, tr)) continue;
      m.screen[2 * q] = P[0]; m.screen[2 * q + 1] = P[1];
      if (!(state.markers || !planes)) continue;
      var stray = planes && !m.used[q];
      ctx.fillStyle = stray ? "hsla(" + m.hue + ",15%,35%,0.8)" : "hsl(" + m.hue + ",60%,22%)";
      ctx.beginPath(); ctx.arc(P[0], P[1], stray ? 1.6 : 2.4, 0, 6.2832); ctx.fill();
    }
  }
  function drawTrails(m, fi, tr) {
    /* the last half second, at most 16 samples per point (a long stroked path is costly) */
    var len = Math.max(2, Math.round(0.5 * m.rate)), stride = Math.max(1, Math.ceil(len / 16));
    var f0 = Math.max(0, fi - len), np = m.n_points;
    ctx.strokeStyle = "hsla(" + m.hue + ",70%,45%,0.45)"; ctx.lineWidth = 1.2; ctx.beginPath();
    for (var p = 0; p < np; p++) {
      var pen = false;
      for (var f = fi - Math.floor((fi - f0) / stride) * stride; f <= fi; f += stride) {
        if (!projV(m.pos, (f * np + p) * 3, tr)) { pen = false; continue; }
        if (pen) ctx.lineTo(P[0], P[1]); else ctx.moveTo(P[0], P[1]);
        pen = true;
      }
    }
    ctx.stroke();
  }
  /* labels: the hovered and selected points always; all with "labels" on, skipping overlaps */
  var drawnLabels = [];   /* [text, x, y, w, h] of the labels of the last frame (tests) */
  function drawLabels() {
    var boxes = [];
    drawnLabels = [];
    ctx.font = "12px sans-serif"; ctx.textBaseline = "bottom";
    function put(m, q, strong) {
      var x = m.screen[2 * q], y = m.screen[2 * q + 1];
      if (x !== x) return;
      var txt = m.short[q], w = ctx.measureText(txt).width + 6, bx = x + 5, by = y - 18;
      for (var i = 0; i < boxes.length && !strong; i++) {
        var b = boxes[i];
        if (bx < b[0] + b[2] && b[0] < bx + w && by < b[1] + b[3] && b[1] < by + 16) return;
      }
      boxes.push([bx, by, w, 16]); drawnLabels.push([txt, bx, by, w, 16]);
      ctx.fillStyle = strong ? "rgba(20,24,35,0.88)" : "rgba(255,255,255,0.8)";
      ctx.fillRect(bx, by, w, 16);
      ctx.fillStyle = strong ? "#fff" : "#223"; ctx.fillText(txt, bx + 3, by + 15);
      ctx.strokeStyle = strong ? "#111" : "rgba(40,40,60,0.5)"; ctx.lineWidth = 1;
      ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(bx, by + 16); ctx.stroke();
    }
    [state.selected, state.hover].forEach(function (h) { if (h) put(motions[h.m], h.p, true); });
    if (state.labels) motions.forEach(function (m) { for (var q = 0; q < m.n_points; q++) put(m, q, false); });
  }

  /* ---- a recovered camera's own view ------------------------------------------------------- */
  function trackIndex(m, ci) { return m.tracks ? m.tracks.camera_index.indexOf(ci) : -1; }
  function trackXY(m, tc, fi, p) {
    var t = m.tracks, o = ((fi * t.n_cameras + tc) * m.n_points + p) * 2;
    return [t.xy[o], t.xy[o + 1]];
  }
  function drawCamView(w, h) {
    var cv = state.camView, m = motions[cv.m], c = cv.c, fi = frameOf(m, state.time);
    var iw = c.size[0], ih = c.size[1];
    view.s = 0.96 * Math.min(w / iw, (h - 10) / ih); view.ox = (w - view.s * iw) / 2; view.oy = (h - view.s * ih) / 2;
    ctx.fillStyle = "#1d2029"; ctx.fillRect(view.ox, view.oy, view.s * iw, view.s * ih);
    var vid = m.videoEls && m.videoEls[cv.ci];
    if (vid) {
      var v = m.videos[cv.ci], want = (v.start + sourceFrame(m, fi) + 0.5) / v.rate;
      if (Math.abs(vid.currentTime - want) > 0.25 / v.rate && !vid.seeking) vid.currentTime = want;
      if (vid.readyState >= 2) ctx.drawImage(vid, view.ox, view.oy, view.s * iw, view.s * ih);
    }
    ctx.strokeStyle = "#889"; ctx.lineWidth = 1; ctx.strokeRect(view.ox, view.oy, view.s * iw, view.s * ih);
    faces.length = 0;
    if (state.planes) collect(m, fi, placementOf(m), undefined, faces);
    fillFaces(ctx, faces, vid ? 0.35 : 0.55);
    var V = verticesOf(m, fi), tc = trackIndex(m, cv.ci), thr = 0.01 * Math.hypot(iw, ih);
    var res = cv.res = new Float32Array(m.n_points).fill(NaN);
    for (var p = 0; p < m.n_points; p++) {
      m.screen[2 * p] = NaN; m.screen[2 * p + 1] = NaN;
      var proj = projectCamera(c, V[3 * p], V[3 * p + 1], V[3 * p + 2]) ? [IMG[0], IMG[1]] : null;
      var tr = tc >= 0 ? trackXY(m, tc, fi, p) : [NaN, NaN];
      var sx = view.ox + view.s * tr[0], sy = view.oy + view.s * tr[1];
      if (tr[0] === tr[0]) {
        ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.5; ctx.beginPath();
        ctx.moveTo(sx - 4, sy); ctx.lineTo(sx + 4, sy); ctx.moveTo(sx, sy - 4); ctx.lineTo(sx, sy + 4); ctx.stroke();
      }
      if (!proj || proj[0] !== proj[0]) continue;
      var px = view.ox + view.s * proj[0], py = view.oy + view.s * proj[1];
      m.screen[2 * p] = px; m.screen[2 * p + 1] = py;
      var col = "hsl(" + m.hue + ",70%,60%)";
      if (tr[0] === tr[0]) {
        res[p] = Math.hypot(proj[0] - tr[0], proj[1] - tr[1]);
        col = residualColour(res[p], thr);
        ctx.strokeStyle = col; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(sx, sy); ctx.lineTo(px, py); ctx.stroke();
      }
      ctx.fillStyle = col; ctx.beginPath(); ctx.arc(px, py, 3.2, 0, 6.2832); ctx.fill();
    }
    var ok = Array.prototype.filter.call(res, function (r) { return r === r; });
    var rms = ok.length ? Math.sqrt(ok.reduce(function (a, r) { return a + r * r; }, 0) / ok.length) : NaN;
    cv.rms = rms;
    var label = c.name + " (" + c.kind + ", " + iw + "x" + ih + " px)" +
      (tc >= 0 ? "   + tracks   \u25cf reprojected 3-D points   frame RMS " + (rms === rms ? rms.toFixed(1) + " px" : "-") :
        "   (no tracks: give view --tracks)");
    ctx.font = "13px sans-serif"; ctx.textBaseline = "top";
    ctx.fillStyle = "rgba(20,24,35,0.85)"; ctx.fillRect(view.ox, view.oy, ctx.measureText(label).width + 16, 24);
    ctx.fillStyle = "#e8eaf0"; ctx.fillText(label, view.ox + 8, view.oy + 6);
    return fi;
  }

  /* ---- the frame --------------------------------------------------------------------------- */
  var bg = null;
  function draw() {
    var t0 = performance.now(), dpr = window.devicePixelRatio || 1;
    var w = canvas.clientWidth, h = canvas.clientHeight;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    if (!bg || bg.h !== h) {
      bg = ctx.createLinearGradient(0, 0, 0, h); bg.h = h;
      bg.addColorStop(0, "#f4f6fa"); bg.addColorStop(1, "#d9dee8");
    }
    ctx.fillStyle = bg; ctx.fillRect(0, 0, w, h);
    setupCamera(w, h);
    var frames = motions.map(function (m) { return frameOf(m, state.time); });
    if (state.camView) {
      project = projectCamView;
      drawCamView(w, h);
    } else {
      project = projectOrbit;
      if (state.grid) drawGrid();
      var trs = motions.map(placementOf);
      if (state.cameras) motions.forEach(function (m, i) { drawFrusta(m, trs[i]); });
      faces.length = 0;
      if (state.planes) motions.forEach(function (m, i) { collect(m, frames[i], trs[i], undefined, faces); });
      fillFaces(ctx, faces, 0.96);
      motions.forEach(function (m, i) { drawPoints(m, frames[i], trs[i]); });
    }
    drawLabels();
    state.frame = frames[0];
    var noData = motions.every(function (m, i) { return m.missFrac[frames[i]] >= 1; });
    if (noData !== state.noData || drawCount === 0) $("fc-nodata").style.display = noData ? "block" : "none";
    state.noData = noData;
    updateHud(frames);
    drawCount++; dirty = false;
    state.drawMs = 0.9 * state.drawMs + 0.1 * (performance.now() - t0);
  }

  /* ---- HUD, timeline ------------------------------------------------------------------------ */
  function runAt(m, f) {
    for (var i = 0; i < m.runs.length; i++) if (f >= m.runs[i][0] && f < m.runs[i][1]) return m.runs[i];
    return null;
  }
  function sourceFrame(m, f) { return f * m.step + m.first_frame; }
  var hud = { frame: -1, tip: true, text: {} };
  function setText(id, txt) { if (hud.text[id] !== txt) { $(id).textContent = txt; hud.text[id] = txt; } }
  function updateHud(frames) {
    var txt = "t " + state.time.toFixed(2) + " s";
    motions.forEach(function (m, i) {
      var r = runAt(m, frames[i]);
      txt += "  |  " + m.name + ": frame " + sourceFrame(m, frames[i]) + (r ? " (" + r[2] + ")" : "");
    });
    setText("fc-hud", txt);
    setText("fc-fps", state.playing ? Math.round(state.fps) + " fps" : "");
    var slider = $("fc-time"), box = $("fc-frame");
    if (hud.frame !== frames[0] || !state.playing) {
      if (document.activeElement !== slider || state.playing) slider.value = String(frames[0]);
      if (document.activeElement !== box || state.playing) box.value = String(sourceFrame(primary, frames[0]));
      hud.frame = frames[0];
    }
    if (state.hover || state.selected || hud.tip) { updateTip(); hud.tip = !!(state.hover || state.selected); }
  }
  function drawStrip() {
    var w = strip.clientWidth, h = strip.clientHeight, dpr = window.devicePixelRatio || 1;
    strip.width = Math.round(w * dpr); strip.height = Math.round(h * dpr);
    sctx.setTransform(dpr, 0, 0, dpr, 0, 0); sctx.clearRect(0, 0, w, h);
    var rh = h / motions.length;
    motions.forEach(function (m, i) {
      m.runs.forEach(function (r) {
        var x0 = r[0] / m.rate / maxDuration * w, x1 = r[1] / m.rate / maxDuration * w;
        sctx.fillStyle = r[3] ? "rgba(230,80,30,0.9)" : "hsla(" + m.hue + ",40%,60%,0.35)";
        sctx.fillRect(x0, i * rh, Math.max(1, x1 - x0), 0.55 * rh - 1);
      });
      /* missing data: per pixel column the largest fraction of points missing, as a bar */
      var cols = Math.max(1, Math.round(w)), px = m.duration / maxDuration * cols;
      sctx.fillStyle = "rgba(120,20,40,0.85)";
      for (var x = 0; x < px; x++) {
        var f0 = Math.floor(x / px * m.n_frames), f1 = Math.max(f0 + 1, Math.floor((x + 1) / px * m.n_frames)), worst = 0;
        for (var f = f0; f < f1 && f < m.n_frames; f++) if (m.missFrac[f] > worst) worst = m.missFrac[f];
        if (worst > 0) { var bh = Math.max(1, worst * 0.45 * rh); sctx.fillRect(x, (i + 1) * rh - bh, 1, bh); }
      }
    });
  }

  /* ---- hover, pick -------------------------------------------------------------------------- */
  var mouse = null;
  function nearest(x, y) {
    var best = null, bd = 12;
    motions.forEach(function (m, mi) {
      for (var q = 0; q < m.n_points; q++) {
        var d = Math.hypot(m.screen[2 * q] - x, m.screen[2 * q + 1] - y);
        if (d < bd) { bd = d; best = { m: mi, p: q }; }
      }
    });
    return best;
  }
  function residuals(m, p, fi) {   /* per camera: [name, px] of point p in frame fi */
    var out = [];
    if (!m.tracks || !m.cameras.length) return out;
    var V = verticesOf(m, fi);
    m.cameras.forEach(function (c, ci) {
      var tc = trackIndex(m, ci);
      if (tc < 0) return;
      var tr = trackXY(m, tc, fi, p);
      if (tr[0] === tr[0] && projectCamera(c, V[3 * p], V[3 * p + 1], V[3 * p + 2]))
        out.push([c.name, Math.hypot(IMG[0] - tr[0], IMG[1] - tr[1])]);
    });
    return out;
  }
  function updateTip() {
    var tip = $("fc-tip"), h = state.hover || state.selected;
    if (!h) { tip.style.display = "none"; return; }
    var m = motions[h.m], fi = frameOf(m, state.time), V = verticesOf(m, fi), p = h.p;
    var u = m.units === "unknown" ? "" : " " + m.units;
    var lines = [m.short[p] + (m.labels[p] !== m.short[p] ? "  (" + m.labels[p] + ")" : ""),
      m.name + ", frame " + sourceFrame(m, fi),
      V[3 * p] === V[3 * p] ? "x " + V[3 * p].toFixed(3) + "  y " + V[3 * p + 1].toFixed(3) + "  z " + V[3 * p + 2].toFixed(3) + u : "missing in this frame"];
    residuals(m, p, fi).forEach(function (r) { lines.push("residual " + r[0] + ": " + r[1].toFixed(1) + " px"); });
    tip.textContent = lines.join("\n");
    var x = m.screen[2 * p], y = m.screen[2 * p + 1];
    tip.style.display = "block";
    tip.style.left = Math.min(canvas.clientWidth - 220, (x === x ? x : 20) + 14) + "px";
    tip.style.top = Math.max(0, (y === y ? y : 60) + 10) + "px";
    state.tip = lines;
  }

  /* ---- playback ----------------------------------------------------------------------------- */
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
  function atEnd() { return frameOf(primary, state.time) >= primary.n_frames - 1; }
  function play() {
    if (!state.loop && atEnd()) state.time = 0;   /* Play at the end starts again from the start */
    state.playing = true; $("fc-play").textContent = "Pause"; dirty = true;
  }
  function pause() { state.playing = false; $("fc-play").textContent = "Play"; dirty = true; }
  function setFrame(f) {
    f = Math.max(0, Math.min(primary.n_frames - 1, Math.round(f)));
    state.time = f / primary.rate; dirty = true; draw();
    return state.frame;
  }

  /* ---- input: pointer events (mouse, pen, touch) -------------------------------------------- */
  var pointers = {}, gesture = null;
  function pointerList() { return Object.keys(pointers).map(function (k) { return pointers[k]; }); }
  canvas.addEventListener("pointerdown", function (e) {
    canvas.setPointerCapture(e.pointerId);
    pointers[e.pointerId] = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY };
    var ps = pointerList();
    gesture = ps.length === 2 ? { pinch: Math.hypot(ps[0].x - ps[1].x, ps[0].y - ps[1].y), mx: (ps[0].x + ps[1].x) / 2, my: (ps[0].y + ps[1].y) / 2 }
      : { pan: e.button === 2 || e.shiftKey };
    e.preventDefault();
  });
  function endPointer(e) {
    var p = pointers[e.pointerId];
    if (p && pointerList().length === 1 && Math.hypot(e.clientX - p.x0, e.clientY - p.y0) < 4) {
      var r = canvas.getBoundingClientRect(), hit = nearest(e.clientX - r.left, e.clientY - r.top);
      state.selected = hit && state.selected && hit.m === state.selected.m && hit.p === state.selected.p ? null : hit;
      dirty = true;
    }
    delete pointers[e.pointerId];
    var ps = pointerList();
    gesture = ps.length ? { pan: false } : null;
  }
  canvas.addEventListener("pointerup", endPointer);
  canvas.addEventListener("pointercancel", endPointer);
  canvas.addEventListener("pointermove", function (e) {
    var p = pointers[e.pointerId], r = canvas.getBoundingClientRect();
    if (!p) {   /* hover */
      var hit = nearest(e.clientX - r.left, e.clientY - r.top);
      if (JSON.stringify(hit) !== JSON.stringify(state.hover)) { state.hover = hit; dirty = true; }
      return;
    }
    var dx = e.clientX - p.x, dy = e.clientY - p.y; p.x = e.clientX; p.y = e.clientY;
    var ps = pointerList();
    if (state.camView) return;
    if (ps.length === 2 && gesture && gesture.pinch) {
      var d = Math.hypot(ps[0].x - ps[1].x, ps[0].y - ps[1].y);
      if (d > 1) { state.dist *= gesture.pinch / d; gesture.pinch = d; }
      var mx = (ps[0].x + ps[1].x) / 2, my = (ps[0].y + ps[1].y) / 2;
      panBy(mx - gesture.mx, my - gesture.my); gesture.mx = mx; gesture.my = my;
    } else if (gesture && gesture.pan) panBy(dx, dy);
    else {
      state.yaw -= dx * 0.01;
      state.pitch = Math.max(-1.55, Math.min(1.55, state.pitch + dy * 0.01));
    }
    dirty = true;
  });
  canvas.addEventListener("pointerleave", function () { if (state.hover) { state.hover = null; dirty = true; } });
  function panBy(dx, dy) {
    var k = state.dist / cam.focal;
    for (var a = 0; a < 3; a++) state.target[a] += k * (-dx * cam.r[a] + dy * cam.u[a]);
  }
  canvas.addEventListener("contextmenu", function (e) { e.preventDefault(); });
  canvas.addEventListener("wheel", function (e) {
    state.dist *= Math.exp(0.001 * e.deltaY); dirty = true; e.preventDefault();
  }, { passive: false });
  window.addEventListener("keydown", function (e) {
    if (e.target.tagName === "SELECT" || e.target.tagName === "INPUT" && e.target.type === "number") return;
    if (e.key === " ") { state.playing ? pause() : play(); e.preventDefault(); }
    else if (e.key === "ArrowRight") setFrame(state.frame + 1);
    else if (e.key === "ArrowLeft") setFrame(state.frame - 1);
    else if (e.key === "r") { state.yaw = DATA.view[state.layout]; state.pitch = DATA.view.pitch; state.fitBody = false; fit(); }
    else if (e.key === "f") { state.fitBody = !state.fitBody; fit(); }
  });

  function selectCamera(value) {   /* "" = the 3-D view, else "motion:camera" */
    if (!value) state.camView = null;
    else {
      var mc = String(value).split(":"), m = motions[+mc[0]];
      state.camView = { m: +mc[0], ci: +mc[1], c: m.cameras[+mc[1]] };
    }
    $("fc-camera").value = value || "";
    state.hover = null; dirty = true; draw();
    return state.camView ? state.camView.c.name : "";
  }
  function screenshot() {
    draw();
    canvas.toBlob(function (blob) {
      var a = document.createElement("a");
      a.href = URL.createObjectURL(blob);
      a.download = "factorcap-" + primary.name.replace(/[^A-Za-z0-9_.-]+/g, "_") + "-frame-" + sourceFrame(primary, state.frame) + ".png";
      document.body.appendChild(a); a.click(); a.remove();
      setTimeout(function () { URL.revokeObjectURL(a.href); }, 1000);
    }, "image/png");
  }

  /* per segment, the canvas pixels it covers drawn alone from a view (tests: never edge-on);
   * -1 for a segment with missing data in this frame */
  function coverage(yaw, pitch) {
    var saved = [state.yaw, state.pitch, state.dist, state.target], w = canvas.clientWidth, h = canvas.clientHeight;
    state.yaw = yaw; state.pitch = pitch; fit();
    setupCamera(w, h); project = projectOrbit;
    var off = document.createElement("canvas"); off.width = w; off.height = h;
    var oc = off.getContext("2d", { willReadFrequently: true }), out = {};
    motions.forEach(function (m, mi) {
      var fi = frameOf(m, state.time), tr = placementOf(m);
      m.segments.forEach(function (s, si) {
        var list = [], V = verticesOf(m, fi);
        if (m.segVerts[si].some(function (v) { return V[3 * v] !== V[3 * v]; })) {   /* missing data */
          out[(motions.length > 1 ? mi + ":" : "") + s[0]] = -1; return;
        }
        collect(m, fi, tr, si, list);
        oc.clearRect(0, 0, w, h); fillFaces(oc, list, 1);
        var px = oc.getImageData(0, 0, w, h).data, n = 0;
        for (var i = 3; i < px.length; i += 4) if (px[i] > 127) n++;
        out[(motions.length > 1 ? mi + ":" : "") + s[0]] = n;
      });
    });
    state.yaw = saved[0]; state.pitch = saved[1]; state.dist = saved[2]; state.target = saved[3]; dirty = true;
    return out;
  }

  function benchmark(n) {   /* draw n consecutive frames synchronously; returns ms per frame */
    var t0 = performance.now(), f0 = state.frame;
    for (var i = 0; i < n; i++) { state.time = ((f0 + i) % primary.n_frames) / primary.rate; draw(); }
    return (performance.now() - t0) / n;
  }

  /* ---- controls ----------------------------------------------------------------------------- */
  function controls() {
    $("fc-play").addEventListener("click", function () { state.playing ? pause() : play(); });
    $("fc-speed").addEventListener("change", function (e) { state.speed = parseFloat(e.target.value); });
    $("fc-loop").addEventListener("change", function (e) { state.loop = e.target.checked; });
    $("fc-time").addEventListener("input", function (e) { setFrame(parseInt(e.target.value, 10)); });
    $("fc-frame").addEventListener("change", function (e) {
      var v = parseInt(e.target.value, 10);
      if (v === v) setFrame((v - primary.first_frame) / primary.step);
    });
    $("fc-shot").addEventListener("click", screenshot);
    state.markers = motions.some(function (m) { return m.kind !== "planes"; });
    ["planes", "markers", "labels", "trails", "grid", "cameras"].forEach(function (k) {
      var el = $("fc-" + k); el.checked = state[k];
      el.addEventListener("change", function () { state[k] = el.checked; dirty = true; });
    });
    var lay = $("fc-layout");
    lay.value = state.layout;
    lay.addEventListener("change", function () { state.layout = lay.value; state.yaw = DATA.view[state.layout]; fit(); });
    if (motions.length < 2) lay.parentNode.style.display = "none";
    var sel = $("fc-camera"), any = false;
    motions.forEach(function (m, mi) {
      (m.cameras || []).forEach(function (c, ci) {
        var o = document.createElement("option");
        o.value = mi + ":" + ci; o.textContent = (motions.length > 1 ? m.name + ": " : "") + c.name;
        sel.appendChild(o); any = true;
      });
    });
    sel.addEventListener("change", function () { selectCamera(sel.value); });
    if (!any) { sel.parentNode.style.display = "none"; $("fc-cameras").parentNode.style.display = "none"; }
    window.addEventListener("resize", function () { fit(); drawStrip(); });
    $("fc-time").max = String(primary.n_frames - 1);
    var legend = $("fc-legend");
    motions.forEach(function (m) {
      var s = document.createElement("span");
      s.innerHTML = '<i style="background:hsl(' + m.hue + ',60%,55%)"></i><i style="background:hsl(' + ((m.hue + 150) % 360) + ',60%,55%)"></i>';
      s.appendChild(document.createTextNode(m.name + " (" + (m.kind === "planes" ? "solids" : m.kind) + ", " + m.n_frames + " frames, " + m.rate + " Hz" +
        (m.cameras && m.cameras.length ? ", " + m.cameras.length + " cameras" : "") + "; left, right)"));
      legend.appendChild(s);
    });
    var notes = DATA.notes.slice();
    if (motions.some(function (m) { return (m.cameras || []).some(function (c) { return c.kind === "affine"; }); }))
      notes.push("affine cameras: direction and roll as recovered; an affine camera has no distance, its frustum is drawn 1.5 body heights away");
    if (notes.length) $("fc-notes").textContent = notes.join("  \u2022  ");
  }

  function start() {
    motions.forEach(function (m) {
      m.cameras = m.cameras || [];
      m.cameras.forEach(function (c) {
        if (c.kind === "affine") {
          var a = c.A[0], b = c.A[1], k = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
          var n = Math.hypot(k[0], k[1], k[2]) || 1; c.axisv = [k[0] / n, k[1] / n, k[2] / n];
        }
        c.frustum = c.frustum.map(function (p) { return new Float64Array(p); });
      });
      prepare(m);
    });
    maxDuration = Math.max.apply(null, motions.map(function (m) { return m.duration; }));
    controls();
    fit();
    drawStrip();
    draw();
    state.ready = true;
    window.factorcap = {
      state: state, setFrame: setFrame, play: play, pause: pause, fit: fit, selectCamera: selectCamera,
      coverage: coverage, screenshot: screenshot, benchmark: benchmark,
      edges: function (on) { EDGES = !!on; dirty = true; },
      setView: function (yaw, pitch, dist) {
        if (yaw !== undefined && yaw !== null) state.yaw = yaw;
        if (pitch !== undefined && pitch !== null) state.pitch = pitch;
        if (dist !== undefined && dist !== null) state.dist = dist;
        dirty = true; draw();
      },
      drawCount: function () { return drawCount; },
      labels: function () { return drawnLabels.slice(); },
      screenPoint: function (mi, p) { var m = motions[mi]; return [m.screen[2 * p], m.screen[2 * p + 1]]; },
      vertices: function (mi, f) { return Array.from(verticesOf(motions[mi], f)); },
      points: function (mi, f) { var m = motions[mi]; return Array.from(m.pos.subarray(f * m.n_points * 3, (f + 1) * m.n_points * 3)); },
      residuals: function (mi, p, f) { return residuals(motions[mi], p, f); },
      videos: function (mi) {
        return (motions[mi || 0].videoEls || []).map(function (v) {
          return { ready: v.readyState, error: v.error ? v.error.code : 0, time: v.currentTime, duration: v.duration };
        });
      },
      project: function (mi, ci, x, y, z) {  /* a scene point through a camera's own formula (px), or null */
        return projectCamera(motions[mi].cameras[ci], x, y, z) ? [IMG[0], IMG[1]] : null;
      },
      camView: function () { return state.camView ? { name: state.camView.c.name, rms: state.camView.rms, res: Array.from(state.camView.res) } : null; },
      motions: motions.map(function (m) {
        return { name: m.name, n_frames: m.n_frames, rate: m.rate, kind: m.kind, runs: m.runs,
          segments: m.segments.map(function (s) { return s[0]; }), cameras: m.cameras.map(function (c) { return c.name; }) };
      })
    };
    requestAnimationFrame(tick);
  }

  Promise.all(motions.map(function (m) {
    var jobs = [inflate(m.data).then(function (d) { m.pos = undelta(d, m.n_frames, 3, m.offset, m.scale); delete m.data; })];
    if (m.tracks) jobs.push(inflate(m.tracks.data).then(function (d) {
      m.tracks.xy = undelta(d, m.n_frames, 2, m.tracks.offset, m.tracks.scale); delete m.tracks.data;
    }));
    return Promise.all(jobs);
  })).then(start).catch(function (e) {
    $("fc-notes").textContent = "factorcap viewer: cannot read the embedded data (" + e + "); a browser with DecompressionStream (2023 or later) is needed";
    throw e;
  });
})();
