// handpose view: a small canvas renderer and user interface for one tracked recording.
// The data is the JSON of the <script id="handpose-data"> element (crates/view/src/lib.rs);
// per-frame arrays are little-endian float32 (or uint8) in base64.
(function () {
  'use strict';
  const D = JSON.parse(document.getElementById('handpose-data').textContent);

  function bytes(b64) {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  }
  const f32 = (b64) => (b64 ? new Float32Array(bytes(b64).buffer) : null);

  const N = D.frames, M = D.marker_names.length, O = D.other_names.length, J = 21, ND = 27;
  const RATE = D.rate_hz;
  const JOINTS = f32(D.data.joints), MK = f32(D.data.markers), ST = bytes(D.data.status);
  const MM = f32(D.data.model_markers), DOF = f32(D.data.dof), FIT = f32(D.data.fit);
  const OTH = f32(D.data.others);
  const BONES = D.bones;

  // Per-frame counts and the predicted/missing intervals of every marker.
  const nPred = new Uint16Array(N), nMiss = new Uint16Array(N);
  const gaps = []; // {marker, start, end (exclusive), predicted: bool}
  for (let i = 0; i < M; i++) {
    let start = -1, kind = 0;
    for (let k = 0; k <= N; k++) {
      const s = k < N ? ST[k * M + i] : 0;
      if (k < N) { if (s === 1) nPred[k]++; else if (s === 2) nMiss[k]++; }
      if (s !== kind) {
        if (kind !== 0) gaps.push({ marker: i, start, end: k, predicted: kind === 1 });
        start = k; kind = s;
      }
    }
  }
  gaps.sort((a, b) => a.start - b.start || a.marker - b.marker);
  let fitMax = 0, fitCount = 0, fitSum = 0;
  const fitSorted = [];
  for (let k = 0; k < N; k++) {
    const e = FIT[k];
    if (Number.isFinite(e)) { fitSum += e; fitCount++; fitSorted.push(e); if (e > fitMax) fitMax = e; }
  }
  fitSorted.sort((a, b) => a - b);
  // The plot's scale: the 99.5th percentile (a few outliers must not flatten the rest).
  const fitScale = fitSorted.length
    ? Math.max(fitSorted[Math.min(fitSorted.length - 1, Math.floor(0.995 * fitSorted.length))] * 1.15, 1e-4)
    : 1;
  const dofMin = new Float32Array(ND).fill(Infinity), dofMax = new Float32Array(ND).fill(-Infinity);
  for (let k = 0; k < N; k++) for (let d = 0; d < ND; d++) {
    const v = DOF[k * ND + d];
    if (Number.isFinite(v)) { if (v < dofMin[d]) dofMin[d] = v; if (v > dofMax[d]) dofMax[d] = v; }
  }
  // Bounds of the hand over the recording (for the grid and the initial view).
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let q = 0; q < N * J; q++) for (let a = 0; a < 3; a++) {
    const v = JOINTS[q * 3 + a];
    if (Number.isFinite(v)) { if (v < lo[a]) lo[a] = v; if (v > hi[a]) hi[a] = v; }
  }
  const center = [0, 1, 2].map((a) => (Number.isFinite(lo[a]) ? (lo[a] + hi[a]) / 2 : 0));

  // Colours: per digit, and the marks.
  const DIGIT = ['#ff8a3d', '#3fd0a0', '#6fa8ff', '#ff6fb1', '#b6e34a'];
  const PALM = '#c9d2de';
  const C = { pred: '#ffb000', miss: '#ff5c5c', ok: '#52d681', reid: '#c58bff', rej: '#ff8fd8', jump: '#4fe0e6', other: '#7d8794', accent: '#5fb3ff' };
  const jointDigit = (j) => (j === 0 ? -1 : Math.floor((j - 1) / 4));
  const markerColor = (i) => (D.marker_digit[i] >= 0 ? DIGIT[D.marker_digit[i]] : PALM);
  // One row per kind of event (crates/view's EventKind; report.json's `events`).
  const EV_ROWS = { disappeared: 0, reappeared: 1, reidentified: 2, rejected: 3, jumped: 4, suspect: 5 };
  const EV_SHORT = { disappeared: 'gone', reappeared: 'back', reidentified: 're-id', rejected: 'reject', jumped: 'jump', suspect: 'suspect' };
  const EV_COL = { disappeared: C.miss, reappeared: C.ok, reidentified: C.reid, rejected: C.rej, jumped: C.jump, suspect: '#ff3b3b' };
  // What each kind means (the legend's and the timeline's tooltips, the event line).
  const EV_MEANING = {
    disappeared: 'observed in the previous frame, not in this one',
    reappeared: 'observed again after frames without it',
    reidentified: 'the check against the model gave the marker another point (a swap or a stolen point undone)',
    rejected: 'sample rejected as a glitch: no hand posture puts it where it is; not fitted, the marker counted as not observed',
    jumped: "sample jumped for one frame away from its digit's predicted motion; the digit was fitted to its predicted position",
    suspect: "fit or identification doubtful: an observed tip far from its digit's fit",
  };
  const EV_COUNT = Object.keys(EV_ROWS).length;

  // ---------- state ----------
  const S = {
    frame: 0, playing: false, speed: 1, up: D.up, follow: true,
    showModel: !!MM, showOthers: !!OTH, showLabels: false,
    az: -0.9, el: 0.45, dist: 0, pan: [0, 0, 0], target: center.slice(), dof: 11,
    renders: 0,
  };
  const $ = (id) => document.getElementById(id);
  const scene = $('scene'), ctx = scene.getContext('2d');
  const tl = $('timeline'), tctx = tl.getContext('2d');
  const plot = $('dofplot'), pctx = plot.getContext('2d');
  const slider = $('slider');

  // ---------- camera ----------
  // Right-handed frames (a, b, up) for each up axis.
  const FRAMES = { z: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], y: [[0, 0, 1], [1, 0, 0], [0, 1, 0]], x: [[0, 1, 0], [0, 0, 1], [1, 0, 0]] };
  const dot = (u, v) => u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
  const cross = (u, v) => [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
  const norm = (u) => { const l = Math.hypot(u[0], u[1], u[2]) || 1; return [u[0] / l, u[1] / l, u[2] / l]; };
  let cam = null;
  function resetView() {
    S.az = -0.9; S.el = 0.45; S.pan = [0, 0, 0];
    S.dist = 2.3 * handSpan();
  }
  // The hand's size: the largest wrist-to-joint distance of the first frame that has one.
  function handSpan() {
    for (let k = 0; k < N; k++) {
      let best = 0;
      for (let j = 1; j < J; j++) {
        const o = k * J * 3, q = o + j * 3;
        const d = Math.hypot(JOINTS[q] - JOINTS[o], JOINTS[q + 1] - JOINTS[o + 1], JOINTS[q + 2] - JOINTS[o + 2]);
        if (d > best) best = d;
      }
      if (best > 0) return Math.min(Math.max(best, 80), 600);
    }
    return 200;
  }
  function frameCenter(k) {
    // The palm's centre: mean of the wrist and the four finger MCPs.
    const c = [0, 0, 0];
    let n = 0;
    for (const j of [0, 5, 9, 13, 17]) {
      const o = (k * J + j) * 3;
      if (!Number.isFinite(JOINTS[o])) continue;
      c[0] += JOINTS[o]; c[1] += JOINTS[o + 1]; c[2] += JOINTS[o + 2]; n++;
    }
    return n ? c.map((v) => v / n) : null;
  }
  function setupCamera(w, h) {
    const [a, b, up] = FRAMES[S.up];
    const ce = Math.cos(S.el), se = Math.sin(S.el);
    const d = [0, 1, 2].map((i) => ce * (Math.cos(S.az) * a[i] + Math.sin(S.az) * b[i]) + se * up[i]);
    const t = [0, 1, 2].map((i) => S.target[i] + S.pan[i]);
    const pos = [0, 1, 2].map((i) => t[i] + S.dist * d[i]);
    const x = norm(cross(up, d));
    const y = cross(d, x);
    const f = 0.5 * h / Math.tan((32 * Math.PI) / 180 / 2);
    cam = { pos, x, y, z: d, f, cx: w / 2, cy: h / 2, up, a, b, t };
  }
  // Screen coordinates and depth of a data point (null behind the camera).
  function proj(p0, p1, p2) {
    const dx = p0 - cam.pos[0], dy = p1 - cam.pos[1], dz = p2 - cam.pos[2];
    const depth = -(dx * cam.z[0] + dy * cam.z[1] + dz * cam.z[2]);
    if (!(depth > 1)) return null;
    const s = cam.f / depth;
    return { x: cam.cx + s * (dx * cam.x[0] + dy * cam.x[1] + dz * cam.x[2]),
             y: cam.cy - s * (dx * cam.y[0] + dy * cam.y[1] + dz * cam.y[2]), d: depth, s };
  }

  // ---------- scene ----------
  let dpr = 1;
  function resize() {
    dpr = window.devicePixelRatio || 1;
    for (const c of [scene, tl, plot]) {
      const r = c.getBoundingClientRect();
      c.width = Math.max(1, Math.round(r.width * dpr));
      c.height = Math.max(1, Math.round(r.height * dpr));
    }
    drawTimelineStatic();
    drawPlotStatic();
    requestDraw();
  }

  function shade(hex, k) {
    // Darken (k < 1) or lighten (k > 1) a #rrggbb colour.
    const n = parseInt(hex.slice(1), 16);
    const ch = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) =>
      Math.round(k <= 1 ? v * k : v + (255 - v) * (k - 1)));
    return `rgb(${ch[0]},${ch[1]},${ch[2]})`;
  }

  function drawGrid(w, h) {
    const up = cam.up, a = cam.a, b = cam.b;
    const ui = up.indexOf(1), ai = a.indexOf(1), bi = b.indexOf(1);
    const floor = Number.isFinite(lo[ui]) ? lo[ui] - 15 : 0;
    const step = 50, R = 400;
    const ca = Math.round(cam.t[ai] / step) * step, cb = Math.round(cam.t[bi] / step) * step;
    const pt = (u, v) => { const p = [0, 0, 0]; p[ai] = u; p[bi] = v; p[ui] = floor; return proj(p[0], p[1], p[2]); };
    ctx.lineWidth = 1 * dpr;
    for (let i = -R; i <= R; i += step) {
      for (const dir of [0, 1]) {
        const p = dir ? pt(ca + i, cb - R) : pt(ca - R, cb + i);
        const q = dir ? pt(ca + i, cb + R) : pt(ca + R, cb + i);
        if (!p || !q) continue;
        const major = (dir ? ca + i : cb + i) % 200 === 0;
        ctx.strokeStyle = major ? 'rgba(140,160,190,0.28)' : 'rgba(140,160,190,0.13)';
        ctx.beginPath(); ctx.moveTo(p.x, p.y); ctx.lineTo(q.x, q.y); ctx.stroke();
      }
    }
  }

  function drawGizmo(w, h) {
    const L = 28 * dpr, ox = w - 44 * dpr, oy = h - 44 * dpr;
    const axes = [['x', [1, 0, 0], '#ff6b6b'], ['y', [0, 1, 0], '#6bdc6b'], ['z', [0, 0, 1], '#6ba8ff']];
    const items = axes.map(([n, v, c]) => ({ n, c, sx: dot(v, cam.x), sy: dot(v, cam.y), sz: dot(v, cam.z) }));
    items.sort((p, q) => p.sz - q.sz);
    ctx.lineWidth = 2 * dpr;
    ctx.font = `${11 * dpr}px system-ui, sans-serif`;
    ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
    for (const it of items) {
      ctx.strokeStyle = it.c; ctx.fillStyle = it.c;
      ctx.beginPath(); ctx.moveTo(ox, oy); ctx.lineTo(ox + L * it.sx, oy - L * it.sy); ctx.stroke();
      ctx.fillText(it.n + (it.n === S.up ? '↑' : ''), ox + (L + 9 * dpr) * it.sx, oy - (L + 9 * dpr) * it.sy);
    }
  }

  function draw() {
    drawQueued = false;
    S.renders++;
    const w = scene.width, h = scene.height, k = S.frame;
    if (S.follow) { const c = frameCenter(k); if (c) S.target = c; }
    setupCamera(w, h);
    const g = ctx.createLinearGradient(0, 0, 0, h);
    g.addColorStop(0, '#202836'); g.addColorStop(1, '#12161d');
    ctx.fillStyle = g; ctx.fillRect(0, 0, w, h);
    drawGrid(w, h);

    const items = []; // {d, f}: drawn far to near
    const labels = []; // drawn last, over everything
    const jp = [];
    for (let j = 0; j < J; j++) {
      const o = (k * J + j) * 3;
      jp.push(proj(JOINTS[o], JOINTS[o + 1], JOINTS[o + 2]));
    }
    for (const [i, j] of BONES) {
      const p = jp[i], q = jp[j];
      if (!p || !q) continue;
      const dg = jointDigit(Math.max(i, j));
      const col = i === 0 || jointDigit(i) !== jointDigit(j) ? PALM : DIGIT[dg];
      const wd = Math.max(1.5 * dpr, 5.5 * (p.s + q.s) / 2);
      items.push({ d: (p.d + q.d) / 2, f: () => {
        ctx.strokeStyle = shade(col, 0.55); ctx.lineWidth = wd + 2 * dpr; ctx.lineCap = 'round';
        ctx.beginPath(); ctx.moveTo(p.x, p.y); ctx.lineTo(q.x, q.y); ctx.stroke();
        ctx.strokeStyle = col; ctx.lineWidth = wd;
        ctx.beginPath(); ctx.moveTo(p.x, p.y); ctx.lineTo(q.x, q.y); ctx.stroke();
      } });
    }
    for (let j = 0; j < J; j++) {
      const p = jp[j];
      if (!p) continue;
      const dg = jointDigit(j), col = dg < 0 ? PALM : DIGIT[dg];
      const r = Math.max(2 * dpr, 5.2 * p.s);
      items.push({ d: p.d - 0.5, f: () => ball(p.x, p.y, r, col) });
    }
    for (let i = 0; i < M; i++) {
      const s = ST[k * M + i];
      if (s === 2) continue;
      const o = (k * M + i) * 3;
      const p = proj(MK[o], MK[o + 1], MK[o + 2]);
      if (!p) continue;
      const r = Math.max(3 * dpr, 6.5 * p.s);
      const name = D.marker_names[i];
      if (s === 0) {
        if (S.showModel && MM) {
          const q = proj(MM[o], MM[o + 1], MM[o + 2]);
          if (q) items.push({ d: Math.max(p.d, q.d) + 0.1, f: () => {
            ctx.strokeStyle = 'rgba(255,255,255,0.75)'; ctx.lineWidth = 1.2 * dpr;
            ctx.beginPath(); ctx.moveTo(p.x, p.y); ctx.lineTo(q.x, q.y); ctx.stroke();
            const c = 3.2 * dpr;
            ctx.beginPath(); ctx.moveTo(q.x - c, q.y - c); ctx.lineTo(q.x + c, q.y + c);
            ctx.moveTo(q.x - c, q.y + c); ctx.lineTo(q.x + c, q.y - c); ctx.stroke();
          } });
        }
        items.push({ d: p.d - 1, f: () => {
          ctx.globalAlpha = 0.92; ball(p.x, p.y, r, markerColor(i), true); ctx.globalAlpha = 1;
          if (S.showLabels) labels.push([p.x + r + 3 * dpr, p.y, name, '#dfe6ef']);
        } });
      } else {
        items.push({ d: p.d - 1, f: () => {
          const R = r * 1.35;
          ctx.lineWidth = 2.4 * dpr; ctx.strokeStyle = C.pred; ctx.fillStyle = 'rgba(255,176,0,0.18)';
          ctx.beginPath(); ctx.moveTo(p.x, p.y - R); ctx.lineTo(p.x + R, p.y); ctx.lineTo(p.x, p.y + R);
          ctx.lineTo(p.x - R, p.y); ctx.closePath(); ctx.fill(); ctx.stroke();
          labels.push([p.x + R + 3 * dpr, p.y, name, C.pred]);
        } });
      }
    }
    if (S.showOthers && OTH) {
      for (let i = 0; i < O; i++) {
        const o = (k * O + i) * 3;
        if (!Number.isFinite(OTH[o])) continue;
        const p = proj(OTH[o], OTH[o + 1], OTH[o + 2]);
        if (!p) continue;
        const r = Math.max(2 * dpr, 5 * p.s);
        items.push({ d: p.d, f: () => {
          ctx.fillStyle = C.other; ctx.beginPath(); ctx.arc(p.x, p.y, r, 0, 2 * Math.PI); ctx.fill();
          if (S.showLabels) labels.push([p.x + r + 3 * dpr, p.y, D.other_names[i], C.other]);
        } });
      }
    }
    items.sort((p, q) => q.d - p.d);
    for (const it of items) it.f();
    for (const l of labels) label(...l);
    drawGizmo(w, h);
    updatePanels();
  }

  function ball(x, y, r, col, ring) {
    const g = ctx.createRadialGradient(x - r * 0.35, y - r * 0.35, r * 0.1, x, y, r);
    g.addColorStop(0, shade(col, 1.55)); g.addColorStop(0.55, col); g.addColorStop(1, shade(col, 0.5));
    ctx.fillStyle = g;
    ctx.beginPath(); ctx.arc(x, y, r, 0, 2 * Math.PI); ctx.fill();
    if (ring) { ctx.lineWidth = 1.2 * dpr; ctx.strokeStyle = 'rgba(255,255,255,0.85)'; ctx.stroke(); }
  }
  function label(x, y, text, col) {
    ctx.font = `${11 * dpr}px system-ui, sans-serif`;
    ctx.textAlign = 'left'; ctx.textBaseline = 'middle';
    ctx.lineWidth = 3 * dpr; ctx.strokeStyle = 'rgba(10,12,16,0.85)'; ctx.strokeText(text, x, y);
    ctx.fillStyle = col; ctx.fillText(text, x, y);
  }

  let drawQueued = false;
  function requestDraw() {
    if (!drawQueued) { drawQueued = true; requestAnimationFrame(draw); }
  }

  // ---------- panels ----------
  const fmtT = (k) => (k / RATE).toFixed(2);
  const frameLabel = (k) => `frame ${k} / ${N - 1} · t = ${fmtT(k)} s`;
  const fmtFit = (e) => (Number.isFinite(e) ? (e < 1e-3 ? e.toExponential(2) : e.toFixed(4)) : '—');
  const dofRows = [];
  function buildDofTable() {
    const t = $('dofs');
    const groups = { wrist: 'wrist (mm, rotation vector °)', thumb: 'thumb', index: 'index', middle: 'middle', ring: 'ring', little: 'little' };
    let last = '';
    D.dof_names.forEach((name, d) => {
      const g = name.split('_')[0];
      if (g !== last) {
        const tr = t.insertRow(); tr.className = 'grp';
        const c = tr.insertCell(); c.colSpan = 3; c.textContent = groups[g] || g; last = g;
      }
      const tr = t.insertRow();
      tr.insertCell().textContent = name.slice(g.length + 1);
      const v = tr.insertCell(); v.className = 'v';
      const b = tr.insertCell(); b.className = 'bar';
      const bar = document.createElement('div'), mark = document.createElement('span');
      bar.appendChild(mark); b.appendChild(bar);
      tr.title = `${name}: range ${dofMin[d].toFixed(1)} … ${dofMax[d].toFixed(1)} over the recording`;
      tr.addEventListener('click', () => { S.dof = d; drawPlotStatic(); updatePanels(); });
      dofRows.push({ tr, v, mark, unit: d < 3 ? ' mm' : '°' });
    });
  }
  function updatePanels() {
    const k = S.frame;
    slider.value = String(k);
    $('framelabel').textContent = frameLabel(k);
    const obs = M - nPred[k] - nMiss[k];
    $('frameinfo').innerHTML =
      `<span class="k">frame</span><span>${k} of 0–${N - 1} · t = ${fmtT(k)} s</span>` +
      `<span class="k">fit error e(j)</span><span>${fmtFit(FIT[k])}</span>` +
      `<span class="k">markers</span><span>${obs} observed · <span style="color:${C.pred}">${nPred[k]} predicted</span> · <span style="color:${nMiss[k] ? C.miss : 'inherit'}">${nMiss[k]} missing</span></span>`;
    const ul = $('unobserved');
    ul.textContent = '';
    for (let i = 0; i < M; i++) {
      const s = ST[k * M + i];
      if (s === 0) continue;
      const li = document.createElement('li');
      li.className = s === 1 ? 'pred' : 'miss';
      const g = gaps.find((x) => x.marker === i && x.start <= k && k < x.end);
      li.textContent = D.marker_names[i] + (g ? ` (${g.end - g.start} fr)` : '');
      if (g) {
        li.title = `${g.predicted ? 'predicted' : 'missing'} frames ${g.start}–${g.end - 1}: click to go to its first frame`;
        li.style.cursor = 'pointer';
        li.addEventListener('click', () => { pause(); setFrame(g.start); });
      }
      ul.appendChild(li);
    }
    if (!ul.firstChild) { const li = document.createElement('li'); li.className = 'none'; li.textContent = 'every marker observed'; ul.appendChild(li); }
    dofRows.forEach((r, d) => {
      const v = DOF[k * ND + d];
      r.v.textContent = Number.isFinite(v) ? v.toFixed(1) + r.unit : '—';
      const span = dofMax[d] - dofMin[d];
      r.mark.style.left = span > 0 && Number.isFinite(v) ? `calc(${(100 * (v - dofMin[d])) / span}% - 1px)` : '0';
      r.tr.classList.toggle('sel', d === S.dof);
    });
    $('hud').innerHTML = `${D.hand} hand · ${D.frames} frames at ${RATE} Hz<br>up: ${S.up}${S.up === D.up && D.up_from_data ? ' (from the data)' : ''}`;
    $('up').textContent = `up: ${S.up}`;
    drawTimelineCursor();
    drawPlotCursor();
    const cover = gaps.filter((q) => q.start <= k && k < q.end);
    $('gaps').textContent = cover.length
      ? cover.map((q) => `${D.marker_names[q.marker]} ${q.predicted ? 'predicted' : 'missing'} frames ${q.start}–${q.end - 1} (${((q.end - q.start) / RATE).toFixed(2)} s)`).join(' · ')
      : '';
    const here = D.events.filter((e) => e.frame === k || (e.end && e.frame <= k && k < e.end));
    // The frame's events, then what each kind among them means.
    const kindsHere = [...new Set(here.map((e) => e.kind))];
    $('eventinfo').textContent = here.length
      ? `frame ${k}: ` + here.map((e) => `${e.kind}${e.marker ? ' ' + e.marker : ''}${e.note ? ' — ' + e.note : ''}`).join(', ') +
        ` (${kindsHere.map((kind) => `${kind}: ${EV_MEANING[kind]}`).join('; ')})`
      : '';
  }

  // ---------- timeline ----------
  const tlStatic = document.createElement('canvas');
  const TL = { top: 5, fitH: 58, evY: 0, evH: 0, left: 48, right: 8 };
  const fx = (k) => (TL.left + ((tl.width / dpr - TL.left - TL.right) * (k + 0.5)) / N) * dpr;
  const kOfX = (x) => Math.max(0, Math.min(N - 1, Math.floor(((x / dpr - TL.left) * N) / (tl.width / dpr - TL.left - TL.right))));
  function drawTimelineStatic() {
    tlStatic.width = tl.width; tlStatic.height = tl.height;
    const c = tlStatic.getContext('2d');
    const W = tl.width, H = tl.height, top = TL.top * dpr, fh = TL.fitH * dpr;
    TL.evY = TL.top + TL.fitH + 4; TL.evH = (H / dpr - TL.evY - 2) / EV_COUNT;
    c.fillStyle = '#161b23'; c.fillRect(0, 0, W, H);
    const x0 = TL.left * dpr, x1 = W - TL.right * dpr;
    // Predicted (amber) and missing (red) frames: shaded by the number of markers.
    const px = Math.max(1, (x1 - x0) / N);
    // Runs of frames with the same count: one rectangle each (no seams between frames).
    const runs = (count, paint) => {
      for (let k = 0; k < N;) {
        let e = k + 1;
        while (e < N && count[e] === count[k]) e++;
        if (count[k]) paint(count[k], fx(k) - px / 2, fx(e - 1) + px / 2);
        k = e;
      }
    };
    runs(nPred, (n, a, b) => { c.fillStyle = `rgba(255,176,0,${0.4 + 0.45 * Math.min(1, (n - 1) / 3)})`; c.fillRect(a, top, b - a, fh); });
    runs(nMiss, (n, a, b) => { c.fillStyle = 'rgba(255,92,92,0.7)'; c.fillRect(a, top + fh - 5 * dpr, b - a, 5 * dpr); });
    // Fit error.
    c.strokeStyle = 'rgba(255,255,255,0.12)'; c.lineWidth = 1;
    c.beginPath(); c.moveTo(x0, top + fh); c.lineTo(x1, top + fh); c.stroke();
    c.fillStyle = '#8792a2'; c.font = `${10 * dpr}px system-ui, sans-serif`; c.textAlign = 'right'; c.textBaseline = 'middle';
    c.fillText(fitScale.toPrecision(2), x0 - 4 * dpr, top + 4 * dpr);
    c.fillText('0', x0 - 4 * dpr, top + fh);
    c.save(); c.textAlign = 'center'; c.translate(10 * dpr, top + fh / 2); c.rotate(-Math.PI / 2); c.fillText('e(j)', 0, 0); c.restore();
    c.strokeStyle = C.accent; c.lineWidth = 1.3 * dpr; c.beginPath();
    // One min–max column per pixel keeps 6000 frames readable and fast.
    const cols = Math.max(1, Math.floor(x1 - x0));
    let pen = false;
    for (let xi = 0; xi < cols; xi++) {
      const a = Math.floor((xi * N) / cols), b = Math.max(a + 1, Math.floor(((xi + 1) * N) / cols));
      let mn = Infinity, mx = -Infinity;
      for (let k = a; k < b; k++) { const e = FIT[k]; if (Number.isFinite(e)) { if (e < mn) mn = e; if (e > mx) mx = e; } }
      if (mx === -Infinity) { pen = false; continue; }
      const y = (e) => top + fh - (fh - 2 * dpr) * Math.min(1, e / fitScale);
      if (!pen) { c.moveTo(x0 + xi, y(mn)); pen = true; }
      c.lineTo(x0 + xi, y(mn)); c.lineTo(x0 + xi, y(mx));
    }
    c.stroke();
    // Events: one row per kind.
    c.textAlign = 'right';
    for (const [kind, row] of Object.entries(EV_ROWS)) {
      const y = (TL.evY + TL.evH * (row + 0.5)) * dpr;
      c.fillStyle = EV_COL[kind]; c.fillText(EV_SHORT[kind], x0 - 4 * dpr, y);
    }
    for (const e of D.events) {
      const row = EV_ROWS[e.kind];
      if (row === undefined) continue;
      const y = (TL.evY + TL.evH * row) * dpr, hh = TL.evH * dpr;
      c.fillStyle = EV_COL[e.kind];
      if (e.end) { c.globalAlpha = 0.7; c.fillRect(fx(e.frame) - px / 2, y + 1, Math.max(2 * dpr, fx(e.end) - fx(e.frame)), hh - 2); c.globalAlpha = 1; }
      else c.fillRect(fx(e.frame) - 1 * dpr, y + 1, 2 * dpr, hh - 2);
    }
  }
  function drawTimelineCursor() {
    if (!tlStatic.width) return;
    tctx.clearRect(0, 0, tl.width, tl.height);
    tctx.drawImage(tlStatic, 0, 0);
    const x = fx(S.frame);
    tctx.strokeStyle = '#ffffff'; tctx.lineWidth = 1.5 * dpr;
    tctx.beginPath(); tctx.moveTo(x, 0); tctx.lineTo(x, tl.height); tctx.stroke();
    if (hoverK !== null) {
      const hx = fx(hoverK);
      tctx.strokeStyle = 'rgba(255,255,255,0.35)'; tctx.beginPath(); tctx.moveTo(hx, 0); tctx.lineTo(hx, tl.height); tctx.stroke();
    }
  }
  // The event under (x, y) of the timeline, if any (within 5 px).
  function eventAt(x, y) {
    const yy = y / dpr;
    if (yy < TL.evY) return null;
    const row = Math.floor((yy - TL.evY) / TL.evH);
    let best = null, bd = 5 * dpr;
    for (const e of D.events) {
      if (EV_ROWS[e.kind] !== row) continue;
      const d = e.end && fx(e.frame) <= x && x <= fx(e.end) ? 0 : Math.abs(fx(e.frame) - x);
      if (d < bd || (d === 0 && bd === 0 && best === null)) { bd = d; best = e; }
    }
    return best;
  }
  let hoverK = null, dragTl = false;
  function timelinePointer(ev, click) {
    const r = tl.getBoundingClientRect();
    const x = (ev.clientX - r.left) * dpr, y = (ev.clientY - r.top) * dpr;
    const e = click ? eventAt(x, y) : null;
    setFrame(e ? e.frame : kOfX(x));
    if (e) $('eventinfo').textContent = `frame ${e.frame}: ${e.kind}${e.marker ? ' ' + e.marker : ''}${e.end ? ` until frame ${e.end - 1}` : ''}${e.note ? ' — ' + e.note : ''} (${EV_MEANING[e.kind]})`;
  }
  tl.addEventListener('pointerdown', (ev) => { dragTl = true; tl.setPointerCapture(ev.pointerId); pause(); timelinePointer(ev, true); });
  tl.addEventListener('pointermove', (ev) => {
    const r = tl.getBoundingClientRect();
    const x = (ev.clientX - r.left) * dpr, y = (ev.clientY - r.top) * dpr;
    hoverK = kOfX(x);
    const e = eventAt(x, y);
    const g = gaps.filter((q) => q.start <= hoverK && hoverK < q.end);
    tl.title = `frame ${hoverK} (t = ${fmtT(hoverK)} s), e(j) ${fmtFit(FIT[hoverK])}` +
      (g.length ? `\n${g.map((q) => `${D.marker_names[q.marker]} ${q.predicted ? 'predicted' : 'missing'} frames ${q.start}–${q.end - 1}`).join('\n')}` : '') +
      (e ? `\n${e.kind}${e.marker ? ' ' + e.marker : ''} at frame ${e.frame}: ${EV_MEANING[e.kind]}` : '');
    if (dragTl) timelinePointer(ev, false); else drawTimelineCursor();
  });
  tl.addEventListener('pointerup', () => { dragTl = false; });
  tl.addEventListener('pointerleave', () => { hoverK = null; drawTimelineCursor(); });

  // ---------- angle plot ----------
  const plStatic = document.createElement('canvas');
  const PL = { left: 38, right: 6, top: 6, bottom: 14 };
  const pxOf = (k) => (PL.left + ((plot.width / dpr - PL.left - PL.right) * k) / Math.max(1, N - 1)) * dpr;
  function drawPlotStatic() {
    plStatic.width = plot.width; plStatic.height = plot.height;
    const c = plStatic.getContext('2d'), W = plot.width, H = plot.height, d = S.dof;
    const name = D.dof_names[d];
    $('plottitle').textContent = `${name} over time (${d < 3 ? 'mm' : 'degrees'})`;
    c.fillStyle = '#161b23'; c.fillRect(0, 0, W, H);
    let a = dofMin[d], b = dofMax[d];
    if (!(b > a)) { a -= 1; b += 1; }
    const pad = 0.06 * (b - a); a -= pad; b += pad;
    const y0 = PL.top * dpr, y1 = H - PL.bottom * dpr;
    const y = (v) => y1 - ((v - a) / (b - a)) * (y1 - y0);
    c.fillStyle = '#8792a2'; c.font = `${10 * dpr}px system-ui, sans-serif`; c.textAlign = 'right'; c.textBaseline = 'middle';
    c.fillText(b.toFixed(0), (PL.left - 4) * dpr, y0 + 4 * dpr); c.fillText(a.toFixed(0), (PL.left - 4) * dpr, y1 - 4 * dpr);
    c.textAlign = 'center'; c.textBaseline = 'bottom';
    c.fillText('0 s', pxOf(0) + 8 * dpr, H); c.fillText(`${fmtT(N - 1)} s`, pxOf(N - 1) - 16 * dpr, H);
    c.fillStyle = 'rgba(255,176,0,0.25)';
    for (let k = 0; k < N;) {
      let e = k + 1;
      while (e < N && (nPred[e] > 0) === (nPred[k] > 0)) e++;
      if (nPred[k]) c.fillRect(pxOf(k), y0, Math.max(1 * dpr, pxOf(e) - pxOf(k)), y1 - y0);
      k = e;
    }
    c.strokeStyle = C.accent; c.lineWidth = 1.2 * dpr; c.beginPath();
    const cols = Math.max(1, Math.floor(pxOf(N - 1) - pxOf(0)));
    let pen = false;
    for (let xi = 0; xi <= cols; xi++) {
      const ka = Math.floor((xi * (N - 1)) / cols), kb = Math.max(ka + 1, Math.floor(((xi + 1) * (N - 1)) / cols));
      let mn = Infinity, mx = -Infinity;
      for (let k = ka; k < Math.min(kb, N); k++) { const v = DOF[k * ND + d]; if (Number.isFinite(v)) { mn = Math.min(mn, v); mx = Math.max(mx, v); } }
      if (mx === -Infinity) { pen = false; continue; }
      const X = pxOf(0) + xi;
      if (!pen) { c.moveTo(X, y(mn)); pen = true; }
      c.lineTo(X, y(mn)); c.lineTo(X, y(mx));
    }
    c.stroke();
  }
  function drawPlotCursor() {
    if (!plStatic.width) return;
    pctx.clearRect(0, 0, plot.width, plot.height);
    pctx.drawImage(plStatic, 0, 0);
    const x = pxOf(S.frame);
    pctx.strokeStyle = '#ffffff'; pctx.lineWidth = 1.2 * dpr;
    pctx.beginPath(); pctx.moveTo(x, 0); pctx.lineTo(x, plot.height - PL.bottom * dpr); pctx.stroke();
  }
  plot.addEventListener('pointerdown', (ev) => {
    const r = plot.getBoundingClientRect();
    pause();
    setFrame(Math.round(((ev.clientX - r.left - PL.left) / (r.width - PL.left - PL.right)) * (N - 1)));
  });

  // ---------- controls ----------
  function setFrame(k) {
    k = Math.max(0, Math.min(N - 1, Math.round(Number(k) || 0)));
    S.frame = k;
    slider.value = String(k);
    $('framelabel').textContent = frameLabel(k);
    requestDraw();
    return k;
  }
  let lastT = null, acc = 0;
  function tick(t) {
    if (!S.playing) return;
    if (lastT !== null) {
      acc += ((t - lastT) / 1000) * RATE * S.speed;
      const steps = Math.floor(acc);
      if (steps > 0) { acc -= steps; S.frame = (S.frame + steps) % N; draw(); }
    }
    lastT = t;
    requestAnimationFrame(tick);
  }
  function play() { if (S.playing) return; S.playing = true; lastT = null; acc = 0; $('play').textContent = '❚❚'; requestAnimationFrame(tick); }
  function pause() { S.playing = false; $('play').textContent = '▶'; }
  $('play').addEventListener('click', () => (S.playing ? pause() : play()));
  $('prev').addEventListener('click', () => { pause(); setFrame(S.frame - 1); });
  $('next').addEventListener('click', () => { pause(); setFrame(S.frame + 1); });
  $('speed').addEventListener('change', (e) => { S.speed = Number(e.target.value); });
  slider.max = String(N - 1);
  slider.addEventListener('input', () => { pause(); setFrame(slider.value); });
  function setUp(a) { if (!FRAMES[a]) throw new Error(`up axis must be x, y or z, not ${a}`); S.up = a; requestDraw(); }
  $('up').addEventListener('click', () => setUp({ z: 'y', y: 'x', x: 'z' }[S.up]));
  for (const [id, key] of [['follow', 'follow'], ['showModel', 'showModel'], ['showOthers', 'showOthers'], ['showLabels', 'showLabels']]) {
    const el = $(id);
    el.checked = S[key];
    if ((id === 'showModel' && !MM) || (id === 'showOthers' && !OTH)) el.parentElement.style.display = 'none';
    el.addEventListener('change', () => {
      S[key] = el.checked;
      if (key === 'follow' && !el.checked) S.target = S.target.slice();
      if (key === 'follow' && el.checked) S.pan = [0, 0, 0];
      requestDraw();
    });
  }
  // Buttons and boxes give the keyboard back after a click (space must not click them again).
  document.querySelectorAll('#controls button, #controls input[type=checkbox], #controls select').forEach((el) =>
    el.addEventListener(el.tagName === 'SELECT' ? 'change' : 'click', () => el.blur()));
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement && e.target.type !== 'checkbox' && e.target !== slider) return;
    const step = e.shiftKey ? 10 : 1;
    if (e.key === ' ') { e.preventDefault(); S.playing ? pause() : play(); }
    else if (e.key === 'ArrowRight' && e.target !== slider) { pause(); setFrame(S.frame + step); }
    else if (e.key === 'ArrowLeft' && e.target !== slider) { pause(); setFrame(S.frame - step); }
    else if (e.key === 'Home') { pause(); setFrame(0); }
    else if (e.key === 'End') { pause(); setFrame(N - 1); }
  });

  // Orbit, pan, zoom.
  let drag = null;
  scene.addEventListener('contextmenu', (e) => e.preventDefault());
  scene.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    scene.setPointerCapture(e.pointerId);
  });
  scene.addEventListener('pointermove', (e) => {
    if (!drag || !cam) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const s = S.dist / (cam.f / dpr);
      for (let i = 0; i < 3; i++) S.pan[i] += s * (-dx * cam.x[i] + dy * cam.y[i]);
    } else {
      S.az -= dx * 0.008;
      S.el = Math.max(-1.5, Math.min(1.5, S.el + dy * 0.008));
    }
    requestDraw();
  });
  scene.addEventListener('pointerup', () => { drag = null; });
  scene.addEventListener('wheel', (e) => {
    e.preventDefault();
    S.dist = Math.max(60, Math.min(20000, S.dist * Math.exp(e.deltaY * 0.0012)));
    requestDraw();
  }, { passive: false });
  scene.addEventListener('dblclick', () => { resetView(); requestDraw(); });

  // ---------- header, legend ----------
  $('title').textContent = D.title;
  const totPred = nPred.reduce((s, v) => s + v, 0), totMiss = nMiss.reduce((s, v) => s + v, 0);
  $('summary').textContent = `${N} frames · ${(N / RATE).toFixed(1)} s · ${M} markers · e(j) mean ${fitCount ? (fitSum / fitCount).toFixed(4) : '—'}, max ${fitCount ? fitMax.toFixed(4) : '—'}${D.fit_error_recomputed ? ' (recomputed)' : ''} · ${totPred} marker-frames predicted, ${totMiss} missing · ${gaps.length} gaps`;
  const sw = (inner) => `<svg viewBox="0 0 14 14">${inner}</svg>`;
  $('legend').innerHTML = [
    [sw('<circle cx="7" cy="7" r="5" fill="#3fd0a0" stroke="#fff" stroke-width="1.2"/>'), 'observed marker'],
    [sw('<path d="M7 1.5 12.5 7 7 12.5 1.5 7Z" fill="rgba(255,176,0,.2)" stroke="#ffb000" stroke-width="2"/>'), 'predicted marker'],
    MM ? [sw('<path d="M4 4 10 10M4 10 10 4" stroke="#fff" stroke-width="1.4"/>'), 'model marker (line: residual)'] : null,
    [sw('<line x1="2" y1="12" x2="12" y2="2" stroke="#c9d2de" stroke-width="3" stroke-linecap="round"/>'), 'bone / joint'],
    OTH ? [sw('<circle cx="7" cy="7" r="4" fill="#7d8794"/>'), 'other point'] : null,
  ].filter(Boolean).map(([s, t]) => `<div>${s}<span>${t}</span></div>`).join('') +
    `<div style="margin-top:3px">${['thumb', 'index', 'middle', 'ring', 'little'].map((n, i) => `<span style="color:${DIGIT[i]}">${n}</span>`).join(' · ')}</div>`;
  $('timelinelegend').innerHTML =
    `<b style="color:${C.accent}">— e(j)</b><b style="color:${C.pred}">█ markers predicted</b><b style="color:${C.miss}">▁ missing</b>` +
    [['disappeared', '| disappeared'], ['reappeared', '| reappeared'], ['reidentified', '| re-identified'], ['rejected', '| rejected'], ['jumped', '| jumped'], ['suspect', '█ suspect']]
      .map(([k, t]) => `<b class="ev" data-kind="${k}" style="color:${EV_COL[k]}" title="${k}: ${EV_MEANING[k].replace(/"/g, '&quot;')}">${t}</b>`).join('') +
    `<b>click an event to go to it (hover a kind for what it means)</b>`;
  $('gaps').textContent = '';

  // ---------- start ----------
  buildDofTable();
  resetView();
  if (!D.marker_digit.length) S.showModel = false;
  window.addEventListener('resize', resize);
  resize();
  draw();

  /** The page's state for tests and scripts. */
  window.handposeView = {
    ready: true,
    frameCount: N,
    markerNames: D.marker_names.slice(),
    otherNames: D.other_names.slice(),
    events: D.events,
    /** The kinds of event the timeline has a row for, top to bottom. */
    eventKinds: Object.keys(EV_ROWS).sort((a, b) => EV_ROWS[a] - EV_ROWS[b]),
    /** What a kind of event means (its tooltip). */
    eventMeaning: (kind) => EV_MEANING[kind] || null,
    /** The text under the timeline: the events at the current frame, or the one clicked. */
    eventInfo: () => $('eventinfo').textContent,
    getFrame: () => S.frame,
    setFrame: (k) => { const r = setFrame(k); draw(); return r; },
    counts: (k) => {
      k = k === undefined ? S.frame : k;
      if (!(k >= 0 && k < N)) throw new Error(`frame ${k} outside 0..${N - 1}`);
      return { observed: M - nPred[k] - nMiss[k], predicted: nPred[k], missing: nMiss[k] };
    },
    fitError: (k) => (Number.isFinite(FIT[k]) ? FIT[k] : null),
    markerStatus: (k, i) => ['observed', 'predicted', 'missing'][ST[k * M + i]],
    play, pause,
    isPlaying: () => S.playing,
    setUp, getUp: () => S.up,
    renders: () => S.renders,
    /** Client coordinates of event `i` on the timeline (where a click selects it). */
    timelinePoint: (i) => {
      const e = D.events[i], r = tl.getBoundingClientRect();
      return { x: r.left + fx(e.frame) / dpr, y: r.top + TL.evY + TL.evH * (EV_ROWS[e.kind] + 0.5) };
    },
  };
})();
