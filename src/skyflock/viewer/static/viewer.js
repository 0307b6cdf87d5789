// skyflock viewer: plays one or two recorded runs on one clock, on Canvas 2D.
// The data format is documented in docs/viewer.md; nothing here needs the network.
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("skyflock-data").textContent);
  if (DATA.format !== "skyflock-viewer" || DATA.version !== 1) {
    throw new Error("skyflock viewer: unknown data format " + DATA.format + " " + DATA.version);
  }
  const BG = "#ffffff";
  const RUN_COLOURS = ["#1f77b4", "#d62728"];
  const FLYING_COLOUR = "#1f77b4";
  const STATUS_COLOURS = ["#1f77b4", "#ff7f0e", "#d62728", "#7f7f7f"]; // flying landed crashed off
  const STATUS_NAMES = ["flying", "landed (battery)", "crashed", "inactive"];
  const TAB10 = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
    "#7f7f7f", "#bcbd22", "#17becf"];
  const NO_CLUSTER = 65535;
  const LEVELS = 32; // colour buckets of the continuous colour maps
  const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500];
  const SERIES_ROW = 54;
  const SERIES_LEFT = 190;
  const SERIES_RIGHT = 14;
  const RASTER_FROM = 2000; // more drones than this: arrows written as pixels (state.raster "auto")

  // ---- colour maps: LEVELS entries each, as CSS colours -------------------------------------
  function ramp(stops) {
    const out = [];
    for (let l = 0; l < LEVELS; l++) {
      const x = l / (LEVELS - 1) * (stops.length - 1);
      const i = Math.min(Math.floor(x), stops.length - 2), f = x - i;
      const c = [0, 1, 2].map((k) => Math.round(stops[i][k] + f * (stops[i + 1][k] - stops[i][k])));
      out.push("rgb(" + c.join(",") + ")");
    }
    return out;
  }
  const VIRIDIS = ramp([[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]]);
  const RDYLGN = ramp([[215, 48, 39], [252, 141, 89], [254, 224, 139], [145, 207, 96], [26, 152, 80]]);

  // ---- decoding -----------------------------------------------------------------------------
  const TYPES = { int16: Int16Array, uint16: Uint16Array, uint8: Uint8Array, float32: Float32Array };
  function decode(blob) {
    const bin = atob(blob.data);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const raw = new TYPES[blob.dtype](bytes.buffer);
    if (!blob.offset) return raw;
    const d = blob.offset.length, out = new Float32Array(raw.length);
    for (let i = 0; i < raw.length; i++) {
      const a = i % d;
      out[i] = blob.offset[a] + blob.scale[a] * raw[i];
    }
    return out;
  }

  function makeRun(r, index) {
    const run = Object.assign({}, r);
    const N = r.agents, D = r.dims;
    run.index = index;
    run.N = N; run.D = D; run.T = r.records;
    run.pos = decode(r.arrays.pos);
    run.vel = decode(r.arrays.vel);
    run.status = decode(r.arrays.status);
    run.cluster = decode(r.arrays.cluster);
    run.battery = r.arrays.battery ? decode(r.arrays.battery) : null;
    run.cur = new Float32Array(N * D);
    run.curVel = new Float32Array(N * D);
    run.curStatus = new Uint8Array(N);
    run.colour = new Uint8Array(N);
    run.faulty = new Uint8Array(N);
    for (const a of r.faults.agents) if (a >= 0 && a < N) run.faulty[a] = 1;
    run.k = 0; run.f = 0; run.kNear = 0;
    run.panels = D === 3 ? [{ name: "top", ax: [0, 1], share: 0.6 }, { name: "side", ax: [0, 2], share: 0.4 }]
      : [{ name: "top", ax: [0, 1], share: 1 }];
    run.camera = { c: [0, 0, 0], scale: 1 };
    run.extent = extentOf(run);
    return run;
  }

  // lo, hi per axis (m): every recorded position, the target path, and the arena when it is
  // at most 4 times the flock's extent (as the GIF animation does)
  function extentOf(run) {
    const b = run.arrays.pos, lo = [], hi = [];
    for (let a = 0; a < run.D; a++) {
      if (b.offset) {
        lo.push(b.offset[a] - b.scale[a] * 32767);
        hi.push(b.offset[a] + b.scale[a] * 32767);
        continue;
      }
      let l = Infinity, h = -Infinity; // float32 positions: their range
      for (let j = a; j < run.pos.length; j += run.D) { l = Math.min(l, run.pos[j]); h = Math.max(h, run.pos[j]); }
      lo.push(isFinite(l) ? l : -1); hi.push(isFinite(h) ? h : 1);
    }
    if (run.target) {
      for (const p of run.target) {
        for (let a = 0; a < run.D; a++) { lo[a] = Math.min(lo[a], p[a]); hi[a] = Math.max(hi[a], p[a]); }
      }
    }
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], 1);
    if (run.arena.shape !== "none" && run.arena.size <= 4 * span) {
      const h = run.arena.size / 2;
      for (let a = 0; a < 2; a++) { lo[a] = Math.min(lo[a], -h); hi[a] = Math.max(hi[a], h); }
    }
    return { lo, hi };
  }

  const runs = DATA.runs.map(makeRun);
  const tMin = Math.min(...runs.map((r) => r.time[0]));
  const tMax = Math.max(...runs.map((r) => r.time[r.T - 1]));
  const tSpan = Math.max(tMax - tMin, 1e-9);

  const state = {
    t: tMin, playing: false, speed: 1, last: 0, dirty: true, loop: false,
    colorBy: "speed", trail: 10, links: false, follow: false, interpolate: true, raster: "auto",
    renders: 0, drawMs: [], hover: null,
  };
  const dpr = window.devicePixelRatio || 1;

  // ---- the frame at time t: positions interpolated between the two records around t --------
  function locate(run, t) {
    const time = run.time, T = run.T;
    if (t <= time[0] || T === 1) return [0, 0];
    if (t >= time[T - 1]) return [T - 1, 0];
    let lo = 0, hi = T - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (time[mid] <= t) lo = mid; else hi = mid;
    }
    return [lo, (t - time[lo]) / (time[lo + 1] - time[lo])];
  }

  function fillFrame(run, t) {
    const [k, f] = locate(run, t);
    const useF = state.interpolate ? f : 0;
    const kn = useF > 0 ? k + 1 : k;
    run.k = k; run.f = f; run.kNear = f < 0.5 ? k : Math.min(k + 1, run.T - 1);
    const N = run.N, D = run.D, ND = N * D, a0 = k * ND, a1 = kn * ND;
    const half = run.period / 2, pos = run.pos, vel = run.vel, cur = run.cur, cv = run.curVel;
    for (let j = 0; j < ND; j++) {
      const x0 = pos[a0 + j], dx = pos[a1 + j] - x0;
      // a drone that crossed the periodic box's edge jumps instead of sweeping across it
      cur[j] = half > 0 && (j % D) < 2 && Math.abs(dx) > half ? (useF < 0.5 ? x0 : x0 + dx) : x0 + useF * dx;
      const v0 = vel[a0 + j];
      cv[j] = v0 + useF * (vel[a1 + j] - v0);
    }
    const s = run.status, base = run.kNear * N;
    for (let i = 0; i < N; i++) run.curStatus[i] = s[base + i];
  }

  // ---- colours per drone ---------------------------------------------------------------------
  function palette() {
    switch (state.colorBy) {
      case "speed": return VIRIDIS;
      case "battery": return RDYLGN;
      case "cluster": return TAB10.concat(["#b0b0b0"]);
      case "status": return STATUS_COLOURS;
      default: return [FLYING_COLOUR, "#f0a0a0", "#d62728"]; // fault: none, before onset, on
    }
  }

  function colourIndices(run) {
    const N = run.N, D = run.D, out = run.colour, mode = state.colorBy;
    if (mode === "speed") {
      const vmax = Math.max(run.speed_max, 1e-9);
      for (let i = 0; i < N; i++) {
        let s = 0;
        for (let a = 0; a < D; a++) s += run.curVel[i * D + a] ** 2;
        out[i] = Math.min(LEVELS - 1, Math.round(Math.sqrt(s) / vmax * (LEVELS - 1)));
      }
    } else if (mode === "battery") {
      if (!run.battery) { out.fill(LEVELS - 1); return; }
      const base = run.kNear * N;
      for (let i = 0; i < N; i++) out[i] = Math.round(run.battery[base + i] / 255 * (LEVELS - 1));
    } else if (mode === "cluster") {
      const base = run.kNear * N;
      for (let i = 0; i < N; i++) {
        const c = run.cluster[base + i];
        out[i] = c === NO_CLUSTER ? 10 : c % 10;
      }
    } else if (mode === "status") {
      for (let i = 0; i < N; i++) out[i] = run.curStatus[i];
    } else {
      const on = state.t >= run.faults.start;
      for (let i = 0; i < N; i++) out[i] = run.faulty[i] ? (on ? 2 : 1) : 0;
    }
  }

  // ---- layout ----------------------------------------------------------------------------------
  const views = document.getElementById("views");
  const side = document.getElementById("side");
  const seriesCanvas = document.getElementById("series");
  const tooltip = document.getElementById("tooltip");

  function esc(s) {
    return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
  }

  function buildDom() {
    for (const run of runs) {
      const box = document.createElement("div");
      box.className = "run";
      const done = run.complete ? "" : " \u2014 incomplete (killed run)";
      box.innerHTML = '<h2><span class="mark" style="background:' + RUN_COLOURS[run.index] + '"></span>' +
        esc(run.name) + " \u2014 " + run.N + " drones, " + esc(run.controller) + ", seed " + run.seed +
        (run.D === 3 ? ", 3-D (top: x\u2013y, side: x\u2013z)" : "") + esc(done) + "</h2>";
      for (const p of run.panels) {
        const c = document.createElement("canvas");
        c.id = "view-" + run.index + "-" + p.name;
        c.dataset.run = run.index;
        c.dataset.panel = p.name;
        box.appendChild(c);
        p.canvas = c;
        p.ctx = c.getContext("2d", { alpha: false });
        attachPointer(run, p);
      }
      views.appendChild(box);
      const info = document.createElement("div");
      const dur = run.time[run.T - 1] - run.time[0];
      info.innerHTML = "<h3>" + esc(run.name) + "</h3><dl>" +
        "<dt>drones</dt><dd>" + run.N + "</dd><dt>records</dt><dd>" + run.T + " over " + dur.toFixed(1) +
        " s</dd><dt>comms range</dt><dd>" + run.comms_range + " m</dd><dt>complete</dt><dd>" +
        (run.complete ? "yes" : "no") + "</dd></dl><pre></pre>";
      info.querySelector("pre").textContent = run.scenario;
      side.appendChild(info);
    }
  }

  function layout() {
    const header = document.querySelector("header").getBoundingClientRect().height;
    const rows = seriesKeys().length;
    const seriesH = rows ? rows * SERIES_ROW + 24 : 0;
    const viewH = Math.max(300, window.innerHeight - header - seriesH - 70);
    for (const run of runs) {
      for (const p of run.panels) {
        const w = Math.max(100, p.canvas.parentElement.clientWidth);
        const h = Math.max(120, Math.round(viewH * p.share));
        p.w = w; p.h = h;
        p.canvas.style.width = w + "px";
        p.canvas.style.height = h + "px";
        p.canvas.width = Math.round(w * dpr);
        p.canvas.height = Math.round(h * dpr);
      }
    }
    side.style.maxHeight = viewH + 40 + "px";
    const sw = Math.max(200, seriesCanvas.parentElement.clientWidth - 16); // box padding
    seriesCanvas.style.width = sw + "px";
    seriesCanvas.style.height = seriesH + "px";
    seriesCanvas.width = Math.round(sw * dpr);
    seriesCanvas.height = Math.round(seriesH * dpr);
    seriesCanvas.cssW = sw; seriesCanvas.cssH = seriesH;
    drawSeriesBackground();
    state.dirty = true;
  }

  function fit(run) {
    const { lo, hi } = run.extent;
    let scale = Infinity;
    for (const p of run.panels) {
      const [ax, ay] = p.ax;
      scale = Math.min(scale, 0.92 * p.w / Math.max(hi[ax] - lo[ax], 1),
        0.92 * p.h / Math.max(hi[ay] - lo[ay], 1));
    }
    run.camera.scale = scale;
    for (let a = 0; a < run.D; a++) run.camera.c[a] = (lo[a] + hi[a]) / 2;
  }

  function centroid(run) {
    const N = run.N, D = run.D, c = new Array(D).fill(0);
    let n = 0;
    for (let i = 0; i < N; i++) {
      if (run.curStatus[i] !== 0) continue;
      n++;
      for (let a = 0; a < D; a++) c[a] += run.cur[i * D + a];
    }
    return n ? c.map((v) => v / n) : null;
  }

  // ---- drawing ---------------------------------------------------------------------------------
  function toScreen(run, p) {
    const s = run.camera.scale, cx = run.camera.c[p.ax[0]], cy = run.camera.c[p.ax[1]];
    const w2 = p.w / 2, h2 = p.h / 2;
    return [(x) => (x - cx) * s + w2, (y) => h2 - (y - cy) * s];
  }

  function drawEnvironment(run, p, ctx, X, Y) {
    const s = run.camera.scale, top = p.name === "top";
    ctx.lineWidth = 1.5;
    ctx.strokeStyle = "#888";
    ctx.setLineDash(run.arena.shape === "periodic" ? [4, 4] : []);
    const h = run.arena.size / 2;
    if (run.arena.shape === "square" || run.arena.shape === "periodic") {
      if (top) ctx.strokeRect(X(-h), Y(h), 2 * h * s, 2 * h * s);
      else { ctx.beginPath(); ctx.moveTo(X(-h), 0); ctx.lineTo(X(-h), p.h); ctx.moveTo(X(h), 0); ctx.lineTo(X(h), p.h); ctx.stroke(); }
    } else if (run.arena.shape === "circle") {
      ctx.beginPath();
      if (top) ctx.arc(X(0), Y(0), h * s, 0, 2 * Math.PI);
      else { ctx.moveTo(X(-h), 0); ctx.lineTo(X(-h), p.h); ctx.moveTo(X(h), 0); ctx.lineTo(X(h), p.h); }
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.fillStyle = "rgba(105,105,105,0.45)";
    for (const ob of run.obstacles) {
      const x = ob.centre[0], r = ob.radius;
      if (!top && ob.shape === "cylinder") { ctx.fillRect(X(x - r), 0, 2 * r * s, p.h); continue; }
      const y = top ? ob.centre[1] : (ob.centre.length > 2 ? ob.centre[2] : 0);
      ctx.beginPath();
      ctx.arc(X(x), Y(y), Math.max(r * s, 1), 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  function drawMission(run, p, ctx, X, Y) {
    const [ax, ay] = p.ax, m = run.mission;
    if (m.waypoints.length) {
      ctx.strokeStyle = "rgba(214,39,40,0.5)";
      ctx.setLineDash([2, 4]);
      ctx.lineWidth = 1;
      ctx.beginPath();
      m.waypoints.forEach((w, i) => {
        const x = X(w[ax]), y = Y(w[ay] !== undefined ? w[ay] : 0);
        if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      });
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = "#d62728";
      for (const w of m.waypoints) ctx.fillRect(X(w[ax]) - 3, Y(w[ay] !== undefined ? w[ay] : 0) - 3, 6, 6);
    }
    let here = null;
    if (run.target) {
      ctx.strokeStyle = "rgba(214,39,40,0.55)";
      ctx.setLineDash([6, 4]);
      ctx.lineWidth = 1.2;
      ctx.beginPath();
      run.target.forEach((q, i) => { if (i) ctx.lineTo(X(q[ax]), Y(q[ay])); else ctx.moveTo(X(q[ax]), Y(q[ay])); });
      ctx.stroke();
      ctx.setLineDash([]);
      const a = run.target[run.k], b = run.target[Math.min(run.k + 1, run.T - 1)], f = state.interpolate ? run.f : 0;
      here = [a[ax] + f * (b[ax] - a[ax]), a[ay] + f * (b[ay] - a[ay])];
    } else if (m.kind === "target") {
      here = [m.target[ax], m.target[ay] !== undefined ? m.target[ay] : 0];
    }
    if (here) star(ctx, X(here[0]), Y(here[1]), 9, "#d62728");
  }

  function star(ctx, x, y, r, colour) {
    ctx.beginPath();
    for (let i = 0; i < 10; i++) {
      const a = -Math.PI / 2 + i * Math.PI / 5, q = i % 2 ? r * 0.45 : r;
      ctx.lineTo(x + q * Math.cos(a), y + q * Math.sin(a));
    }
    ctx.closePath();
    ctx.fillStyle = colour;
    ctx.fill();
  }

  function drawTrails(run, p, ctx, X, Y) {
    const L = state.trail;
    if (L <= 0 || run.k === 0 && run.f === 0) return;
    const N = run.N, D = run.D, ND = N * D, [ax, ay] = p.ax, half = run.period / 2;
    const k0 = Math.max(0, run.k - L), pos = run.pos;
    ctx.strokeStyle = "rgba(90,110,150,0.35)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let i = 0; i < N; i++) {
      if (run.curStatus[i] !== 0) continue;
      let px = pos[k0 * ND + i * D + ax], py = pos[k0 * ND + i * D + ay];
      ctx.moveTo(X(px), Y(py));
      for (let k = k0 + 1; k <= run.k + 1; k++) {
        let x, y;
        if (k > run.k) { x = run.cur[i * D + ax]; y = run.cur[i * D + ay]; } else {
          x = pos[k * ND + i * D + ax]; y = pos[k * ND + i * D + ay];
        }
        if (half > 0 && (Math.abs(x - px) > half || Math.abs(y - py) > half)) ctx.moveTo(X(x), Y(y));
        else ctx.lineTo(X(x), Y(y));
        px = x; py = y;
      }
      if (i % CHUNK === CHUNK - 1) { ctx.stroke(); ctx.beginPath(); }
    }
    ctx.stroke();
  }

  // pairs (i < j) of flying drones within comms range at the frame on screen, by a cell list
  // over x-y (distances in all axes; minimum image in the periodic box)
  function eachPair(run, cur, visit) {
    const N = run.N, D = run.D, r = run.comms_range, r2 = r * r, P = run.period;
    const live = [];
    for (let i = 0; i < N; i++) if (run.curStatus[i] === 0) live.push(i);
    let lox = Infinity, loy = Infinity, hix = -Infinity, hiy = -Infinity;
    for (const i of live) {
      lox = Math.min(lox, cur[i * D]); hix = Math.max(hix, cur[i * D]);
      loy = Math.min(loy, cur[i * D + 1]); hiy = Math.max(hiy, cur[i * D + 1]);
    }
    let cell = r, nx = Math.floor((hix - lox) / cell) + 1, ny = Math.floor((hiy - loy) / cell) + 1;
    if (P > 0) { lox = loy = -P / 2; nx = ny = Math.max(1, Math.floor(P / r)); cell = P / nx; }
    while (P === 0 && nx * ny > 4 * live.length + 1024) { cell *= 2; nx = Math.floor((hix - lox) / cell) + 1; ny = Math.floor((hiy - loy) / cell) + 1; }
    const ncell = nx * ny, start = new Int32Array(ncell + 1), cellOf = new Int32Array(live.length);
    const wrap = (g, n) => ((g % n) + n) % n;
    live.forEach((i, q) => {
      let gx = Math.floor((cur[i * D] - lox) / cell), gy = Math.floor((cur[i * D + 1] - loy) / cell);
      gx = P > 0 ? wrap(gx, nx) : Math.min(gx, nx - 1); gy = P > 0 ? wrap(gy, ny) : Math.min(gy, ny - 1);
      cellOf[q] = gx * ny + gy;
      start[cellOf[q] + 1]++;
    });
    for (let c = 0; c < ncell; c++) start[c + 1] += start[c];
    const fillAt = start.slice(0, ncell), order = new Int32Array(live.length);
    live.forEach((i, q) => { order[fillAt[cellOf[q]]++] = i; });
    const seen = new Set();
    for (let q = 0; q < live.length; q++) {
      const i = live[q], gx = Math.floor(cellOf[q] / ny), gy = cellOf[q] % ny;
      seen.clear();
      for (let dx = -1; dx <= 1; dx++) {
        for (let dy = -1; dy <= 1; dy++) {
          let cx = gx + dx, cy = gy + dy;
          if (P > 0) { cx = wrap(cx, nx); cy = wrap(cy, ny); } else if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) continue;
          const c = cx * ny + cy;
          if (seen.has(c)) continue;
          seen.add(c);
          for (let t = start[c]; t < start[c + 1]; t++) {
            const j = order[t];
            if (j <= i) continue;
            let d2 = 0;
            for (let a = 0; a < D; a++) {
              let d = cur[j * D + a] - cur[i * D + a];
              if (P > 0 && a < 2) d -= P * Math.round(d / P);
              d2 += d * d;
            }
            if (d2 <= r2) visit(i, j);
          }
        }
      }
    }
  }

  // positions (N * D) at the record nearest to the time shown
  function nearestRecord(run) {
    const ND = run.N * run.D;
    return run.pos.subarray(run.kNear * ND, (run.kNear + 1) * ND);
  }

  // the pairs (i, j) of flying drones within range at the nearest record, kept until it changes
  function pairsNow(run) {
    if (run.pairsK !== run.kNear) {
      const list = [];
      eachPair(run, nearestRecord(run), (i, j) => { list.push(i, j); });
      run.pairs = Int32Array.from(list);
      run.pairsK = run.kNear;
    }
    return run.pairs;
  }

  const LINK_RGB = [31, 119, 180], LINK_ALPHA = 0.35;

  function drawLinks(run, p, ctx, X, Y) {
    const D = run.D, cur = run.cur, [ax, ay] = p.ax, P = run.period, pairs = pairsNow(run);
    const seg = new Float32Array(pairs.length * 2);
    for (let q = 0; q < pairs.length; q += 2) {
      const i = pairs[q], j = pairs[q + 1], x = cur[i * D + ax], y = cur[i * D + ay];
      let dx = cur[j * D + ax] - x, dy = cur[j * D + ay] - y;
      if (P > 0) { dx -= P * Math.round(dx / P); if (ay < 2) dy -= P * Math.round(dy / P); }
      seg[2 * q] = X(x); seg[2 * q + 1] = Y(y); seg[2 * q + 2] = X(x + dx); seg[2 * q + 3] = Y(y + dy);
    }
    if (usesRaster(run)) { rasterLines(p, ctx, seg); return; }
    ctx.strokeStyle = "rgba(" + LINK_RGB.join(",") + "," + LINK_ALPHA + ")";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let t = 0; t < seg.length; t += 4) {
      ctx.moveTo(seg[t], seg[t + 1]);
      ctx.lineTo(seg[t + 2], seg[t + 3]);
      if ((t / 4) % (4 * CHUNK) === 4 * CHUNK - 1) { ctx.stroke(); ctx.beginPath(); }
    }
    ctx.stroke();
  }

  // segments (x0, y0, x1, y1 in CSS px) blended straight into the canvas pixels, one pixel wide
  function rasterLines(p, ctx, seg) {
    const W = p.canvas.width, H = p.canvas.height, img = ctx.getImageData(0, 0, W, H), d = img.data;
    const k = 1 - LINK_ALPHA, r = LINK_RGB[0] * LINK_ALPHA, g = LINK_RGB[1] * LINK_ALPHA, b = LINK_RGB[2] * LINK_ALPHA;
    for (let s = 0; s < seg.length; s += 4) {
      const x0 = seg[s] * dpr, y0 = seg[s + 1] * dpr, x1 = seg[s + 2] * dpr, y1 = seg[s + 3] * dpr;
      if (Math.max(x0, x1) < 0 || Math.min(x0, x1) >= W || Math.max(y0, y1) < 0 || Math.min(y0, y1) >= H) continue;
      const n = Math.max(1, Math.ceil(Math.max(Math.abs(x1 - x0), Math.abs(y1 - y0))));
      const sx = (x1 - x0) / n, sy = (y1 - y0) / n;
      let x = x0, y = y0;
      for (let t = 0; t <= n; t++, x += sx, y += sy) {
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        const o = ((y | 0) * W + (x | 0)) * 4;
        d[o] = d[o] * k + r; d[o + 1] = d[o + 1] * k + g; d[o + 2] = d[o + 2] * k + b;
      }
    }
    ctx.putImageData(img, 0, 0);
  }

  function usesRaster(run) {
    return state.raster === "auto" ? run.N > RASTER_FROM : state.raster === "on";
  }

  // arrow of a drone at screen (x, y) heading (ux, uy) (unit), size s px: tip, then the base
  function arrow(x, y, ux, uy, s) {
    return [x + s * ux, y + s * uy, x - 0.6 * s * ux - 0.5 * s * uy, y - 0.6 * s * uy + 0.5 * s * ux,
      x - 0.6 * s * ux + 0.5 * s * uy, y - 0.6 * s * uy - 0.5 * s * ux];
  }

  // CSS colour -> 32-bit pixel as the canvas stores it (RGBA bytes, little-endian)
  const pixelCache = new Map();
  const probe = document.createElement("canvas").getContext("2d", { willReadFrequently: true });
  function pixelOf(css) {
    if (!pixelCache.has(css)) {
      probe.clearRect(0, 0, 1, 1);
      probe.fillStyle = css;
      probe.fillRect(0, 0, 1, 1);
      const d = probe.getImageData(0, 0, 1, 1).data;
      pixelCache.set(css, (255 << 24 | d[2] << 16 | d[1] << 8 | d[0]) >>> 0);
    }
    return pixelCache.get(css);
  }

  // the arrows written straight into the canvas pixels (no anti-aliasing): for many drones,
  // where Canvas 2D paths cost far more than the pixels they cover
  function rasterArrows(p, ctx, list, cols) {
    const W = p.canvas.width, H = p.canvas.height, img = ctx.getImageData(0, 0, W, H);
    const buf = new Uint32Array(img.data.buffer);
    for (const [b, tri] of list) {
      const c = pixelOf(cols[b]);
      for (let t = 0; t < tri.length; t += 6) {
        const ax = tri[t] * dpr, ay = tri[t + 1] * dpr, bx = tri[t + 2] * dpr, by = tri[t + 3] * dpr;
        const cx = tri[t + 4] * dpr, cy = tri[t + 5] * dpr;
        const area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
        if (area === 0) continue;
        const sg = area > 0 ? 1 : -1;
        // edge functions e(x, y) = A x + B y + C, >= 0 inside, at pixel centres
        const A0 = sg * (ay - by), B0 = sg * (bx - ax), C0 = sg * (ax * by - ay * bx);
        const A1 = sg * (by - cy), B1 = sg * (cx - bx), C1 = sg * (bx * cy - by * cx);
        const A2 = sg * (cy - ay), B2 = sg * (ax - cx), C2 = sg * (cx * ay - cy * ax);
        const x0 = Math.max(0, Math.floor(Math.min(ax, bx, cx))), x1 = Math.min(W - 1, Math.ceil(Math.max(ax, bx, cx)));
        const y0 = Math.max(0, Math.floor(Math.min(ay, by, cy))), y1 = Math.min(H - 1, Math.ceil(Math.max(ay, by, cy)));
        for (let py = y0; py <= y1; py++) {
          const qy = py + 0.5, qx = x0 + 0.5, row = py * W;
          let e0 = A0 * qx + B0 * qy + C0, e1 = A1 * qx + B1 * qy + C1, e2 = A2 * qx + B2 * qy + C2;
          for (let px = x0; px <= x1; px++) {
            if (e0 >= 0 && e1 >= 0 && e2 >= 0) buf[row + px] = c;
            e0 += A0; e1 += A1; e2 += A2;
          }
        }
      }
    }
    ctx.putImageData(img, 0, 0);
  }

  const CHUNK = 16; // sub-paths per fill or stroke: long paths cost more than in proportion

  function drawDrones(run, p, ctx, X, Y) {
    const N = run.N, D = run.D, [ax, ay] = p.ax, cols = palette();
    const size = N > 3000 ? 5 : N > 500 ? 7 : 9;
    const raster = usesRaster(run);
    colourIndices(run);
    // drones sorted into their colour buckets: one colour at a time
    const counts = new Int32Array(cols.length + 1);
    for (let i = 0; i < N; i++) if (run.curStatus[i] === 0) counts[run.colour[i] + 1]++;
    for (let b = 0; b < cols.length; b++) counts[b + 1] += counts[b];
    const order = new Int32Array(counts[cols.length]), at = counts.slice(0, cols.length);
    for (let i = 0; i < N; i++) if (run.curStatus[i] === 0) order[at[run.colour[i]]++] = i;
    const list = [];
    for (let b = 0; b < cols.length; b++) {
      if (counts[b + 1] === counts[b]) continue;
      const tri = new Float32Array(6 * (counts[b + 1] - counts[b]));
      for (let t = counts[b], o = 0; t < counts[b + 1]; t++, o += 6) {
        const i = order[t], x = X(run.cur[i * D + ax]), y = Y(run.cur[i * D + ay]);
        const ux = run.curVel[i * D + ax], uy = -run.curVel[i * D + ay], n = Math.hypot(ux, uy);
        // no heading in this plane: a small upward arrow keeps the drone visible
        tri.set(n < 1e-9 ? arrow(x, y, 0, -1, size * 0.7) : arrow(x, y, ux / n, uy / n, size), o);
      }
      list.push([b, tri]);
    }
    if (raster) rasterArrows(p, ctx, list, cols);
    else {
      for (const [b, tri] of list) {
        ctx.fillStyle = cols[b];
        ctx.beginPath();
        for (let t = 0; t < tri.length; t += 6) {
          ctx.moveTo(tri[t], tri[t + 1]);
          ctx.lineTo(tri[t + 2], tri[t + 3]);
          ctx.lineTo(tri[t + 4], tri[t + 5]);
          ctx.closePath();
          if ((t / 6) % CHUNK === CHUNK - 1) { ctx.fill(); ctx.beginPath(); }
        }
        ctx.fill();
      }
    }
    // drones that left the flock: crosses coloured by why
    ctx.lineWidth = 1.6;
    const q = size * 0.5;
    for (let s = 1; s < 4; s++) {
      ctx.strokeStyle = STATUS_COLOURS[s];
      ctx.beginPath();
      let n = 0;
      for (let i = 0; i < N; i++) {
        if (run.curStatus[i] !== s) continue;
        const x = X(run.cur[i * D + ax]), y = Y(run.cur[i * D + ay]);
        ctx.moveTo(x - q, y - q); ctx.lineTo(x + q, y + q);
        ctx.moveTo(x - q, y + q); ctx.lineTo(x + q, y - q);
        if (++n % CHUNK === 0) { ctx.stroke(); ctx.beginPath(); }
      }
      ctx.stroke();
    }
    if (state.hover && state.hover.run === run.index) {
      const i = state.hover.agent;
      ctx.strokeStyle = "#000";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(X(run.cur[i * D + ax]), Y(run.cur[i * D + ay]), size + 4, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }

  function drawPanel(run, p) {
    const ctx = p.ctx;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = BG;
    ctx.fillRect(0, 0, p.w, p.h);
    const [X, Y] = toScreen(run, p);
    drawEnvironment(run, p, ctx, X, Y);
    drawMission(run, p, ctx, X, Y);
    drawTrails(run, p, ctx, X, Y);
    if (state.links) drawLinks(run, p, ctx, X, Y);
    drawDrones(run, p, ctx, X, Y);
    ctx.fillStyle = "#333";
    ctx.font = "12px system-ui, sans-serif";
    const label = run.D === 3 ? (p.name === "top" ? "top (x\u2013y)" : "side (x\u2013z)") : "x\u2013y";
    ctx.fillText(label + "   t = " + state.t.toFixed(1) + " s (record " + run.k + ")", 8, 16);
    scaleBar(run, p, ctx);
  }

  function scaleBar(run, p, ctx) {
    const s = run.camera.scale, want = 100 / s;
    const mag = 10 ** Math.floor(Math.log10(want)), len = [1, 2, 5, 10].map((m) => m * mag).find((v) => v >= want);
    const x = 10, y = p.h - 12;
    ctx.strokeStyle = "#333";
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + len * s, y); ctx.stroke();
    ctx.fillText(len + " m", x + len * s + 6, y + 4);
  }

  // ---- time series -------------------------------------------------------------------------------
  function seriesKeys() {
    const keys = [];
    for (const run of runs) for (const s of run.series) if (!keys.includes(s.key)) keys.push(s.key);
    return keys;
  }
  let seriesImage = null;
  const tx = (t, w) => SERIES_LEFT + (t - tMin) / tSpan * (w - SERIES_LEFT - SERIES_RIGHT);

  function drawSeriesBackground() {
    const keys = seriesKeys(), w = seriesCanvas.cssW, h = seriesCanvas.cssH;
    seriesCanvas.parentElement.hidden = !keys.length;
    if (!keys.length) return;
    const img = document.createElement("canvas");
    img.width = seriesCanvas.width; img.height = seriesCanvas.height;
    const ctx = img.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = BG; ctx.fillRect(0, 0, w, h);
    ctx.font = "12px system-ui, sans-serif";
    keys.forEach((key, row) => {
      const y0 = row * SERIES_ROW + 4, y1 = y0 + SERIES_ROW - 10;
      let lo = Infinity, hi = -Infinity, meta = null;
      for (const run of runs) {
        const s = run.series.find((q) => q.key === key);
        if (!s) continue;
        meta = s;
        for (const v of s.values) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
      if (!isFinite(lo)) { lo = 0; hi = 1; }
      if (hi - lo < 1e-12) { lo -= 0.5; hi += 0.5; }
      const Y = (v) => y1 - (v - lo) / (hi - lo) * (y1 - y0);
      ctx.strokeStyle = "#e4e4e4"; ctx.lineWidth = 1;
      ctx.strokeRect(SERIES_LEFT, y0, w - SERIES_LEFT - SERIES_RIGHT, y1 - y0);
      ctx.fillStyle = "#333";
      ctx.fillText(meta.label + (meta.units ? " (" + meta.units + ")" : ""), 8, y0 + 13);
      ctx.fillStyle = "#888";
      ctx.textAlign = "right";
      ctx.fillText(fmt(hi), SERIES_LEFT - 4, y0 + 10);
      ctx.fillText(fmt(lo), SERIES_LEFT - 4, y1);
      ctx.textAlign = "left";
      for (const run of runs) {
        const s = run.series.find((q) => q.key === key);
        if (!s) continue;
        ctx.strokeStyle = RUN_COLOURS[run.index]; ctx.lineWidth = 1.3;
        ctx.beginPath();
        let pen = false;
        s.values.forEach((v, k) => {
          if (v === null) { pen = false; return; }
          const x = tx(run.time[k], w), y = Y(v);
          if (pen) ctx.lineTo(x, y); else ctx.moveTo(x, y);
          pen = true;
        });
        ctx.stroke();
      }
    });
    ctx.fillStyle = "#888";
    ctx.fillText(fmt(tMin) + " s", SERIES_LEFT, h - 6);
    ctx.fillText(fmt(tMax) + " s", w - SERIES_RIGHT - 40, h - 6);
    seriesImage = img;
  }

  function fmt(v) {
    if (v === null || !isFinite(v)) return "\u2013";
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-2 || a >= 1e5) ? v.toExponential(2) : (+v.toPrecision(4)).toString();
  }

  function drawSeries() {
    if (!seriesImage || !seriesCanvas.width || !seriesCanvas.height) return;
    const ctx = seriesCanvas.getContext("2d"), w = seriesCanvas.cssW, h = seriesCanvas.cssH;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(seriesImage, 0, 0);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const x = tx(state.t, w);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h - 18); ctx.stroke();
    ctx.font = "11px system-ui, sans-serif";
    seriesKeys().forEach((key, row) => {
      const y = row * SERIES_ROW + 30;
      runs.forEach((run, q) => {
        const s = run.series.find((z) => z.key === key);
        if (!s) return;
        ctx.fillStyle = RUN_COLOURS[run.index];
        ctx.fillText(fmt(s.values[run.kNear]), 8 + 52 * q, y + 10);
      });
    });
  }

  function tAt(event) {
    const rect = seriesCanvas.getBoundingClientRect(), w = seriesCanvas.cssW;
    const x = event.clientX - rect.left;
    return tMin + (x - SERIES_LEFT) / (w - SERIES_LEFT - SERIES_RIGHT) * tSpan;
  }

  // ---- the render loop ---------------------------------------------------------------------------
  const slider = document.getElementById("slider");
  const clock = document.getElementById("clock");
  const playButton = document.getElementById("play");

  function render() {
    const start = performance.now();
    for (const run of runs) {
      fillFrame(run, state.t);
      if (state.follow) {
        const c = centroid(run);
        if (c) run.camera.c = c;
      }
      for (const p of run.panels) drawPanel(run, p);
    }
    drawSeries();
    slider.value = state.t;
    clock.textContent = "t = " + state.t.toFixed(1) + " s / " + tMax.toFixed(0) + " s";
    state.renders++;
    state.drawMs.push(performance.now() - start);
    if (state.drawMs.length > 600) state.drawMs.shift();
    state.dirty = false;
  }

  function tick(now) {
    if (state.playing) {
      state.t += Math.min((now - state.last) / 1000, 0.25) * state.speed;
      if (state.t >= tMax) {
        if (state.loop) state.t = tMin; else { state.t = tMax; setPlaying(false); }
      }
      state.dirty = true;
    }
    state.last = now;
    if (state.dirty) render();
    requestAnimationFrame(tick);
  }

  function setPlaying(on) {
    if (on && state.t >= tMax) state.t = tMin;
    state.playing = on;
    state.last = performance.now();
    playButton.textContent = on ? "pause" : "play";
    state.dirty = true;
  }

  function setTime(t) {
    state.t = Math.min(tMax, Math.max(tMin, +t));
    state.dirty = true;
  }

  function stepRecord(direction) {
    const times = [...new Set(runs.flatMap((r) => r.time))].sort((a, b) => a - b);
    const eps = 1e-9 * Math.max(1, Math.abs(state.t));
    const next = direction > 0 ? times.find((v) => v > state.t + eps)
      : [...times].reverse().find((v) => v < state.t - eps);
    if (next !== undefined) setTime(next);
  }

  // ---- pointer: zoom, pan, hover ------------------------------------------------------------------
  function attachPointer(run, p) {
    const c = p.canvas;
    let drag = null;
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      const rect = c.getBoundingClientRect(), mx = e.clientX - rect.left, my = e.clientY - rect.top;
      const cam = run.camera, s = cam.scale, [ax, ay] = p.ax;
      const wx = cam.c[ax] + (mx - p.w / 2) / s, wy = cam.c[ay] - (my - p.h / 2) / s;
      cam.scale = s * Math.exp(-e.deltaY * 0.0015);
      cam.c[ax] = wx - (mx - p.w / 2) / cam.scale;
      cam.c[ay] = wy + (my - p.h / 2) / cam.scale;
      state.dirty = true;
    }, { passive: false });
    c.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; c.classList.add("dragging"); });
    window.addEventListener("mouseup", () => { drag = null; c.classList.remove("dragging"); });
    c.addEventListener("mousemove", (e) => {
      if (drag) {
        const cam = run.camera, [ax, ay] = p.ax;
        cam.c[ax] -= (e.clientX - drag[0]) / cam.scale;
        cam.c[ay] += (e.clientY - drag[1]) / cam.scale;
        drag = [e.clientX, e.clientY];
        document.getElementById("follow").checked = state.follow = false;
        state.dirty = true;
        return;
      }
      hover(run, p, e);
    });
    c.addEventListener("mouseleave", () => { tooltip.hidden = true; state.hover = null; state.dirty = true; });
  }

  function neighbours(run, i) {
    const N = run.N, D = run.D, cur = nearestRecord(run), r2 = run.comms_range ** 2, P = run.period;
    let n = 0;
    for (let j = 0; j < N; j++) {
      if (j === i || run.curStatus[j] !== 0) continue;
      let d2 = 0;
      for (let a = 0; a < D; a++) {
        let d = cur[j * D + a] - cur[i * D + a];
        if (P > 0 && a < 2) d -= P * Math.round(d / P);
        d2 += d * d;
      }
      if (d2 <= r2) n++;
    }
    return n;
  }

  function hover(run, p, e) {
    const rect = p.canvas.getBoundingClientRect(), mx = e.clientX - rect.left, my = e.clientY - rect.top;
    const [X, Y] = toScreen(run, p), D = run.D, [ax, ay] = p.ax;
    let best = -1, bestD = 100; // px^2
    for (let i = 0; i < run.N; i++) {
      const d = (X(run.cur[i * D + ax]) - mx) ** 2 + (Y(run.cur[i * D + ay]) - my) ** 2;
      if (d < bestD) { bestD = d; best = i; }
    }
    if (best < 0) {
      tooltip.hidden = true;
      if (state.hover) { state.hover = null; state.dirty = true; }
      return;
    }
    let v = 0;
    for (let a = 0; a < D; a++) v += run.curVel[best * D + a] ** 2;
    const lines = ["drone " + best, "speed " + Math.sqrt(v).toFixed(2) + " m/s",
      neighbours(run, best) + " neighbours within " + run.comms_range + " m",
      STATUS_NAMES[run.curStatus[best]]];
    const c = run.cluster[run.kNear * run.N + best];
    if (c !== NO_CLUSTER) lines.push("cluster " + c);
    if (run.battery) lines.push("battery " + Math.round(run.battery[run.kNear * run.N + best] / 2.55) + " %");
    if (run.faulty[best]) lines.push("faulty (from " + run.faults.start + " s)");
    tooltip.textContent = lines.join("\n");
    tooltip.style.left = e.clientX + 14 + "px";
    tooltip.style.top = e.clientY + 10 + "px";
    tooltip.hidden = false;
    state.hover = { run: run.index, agent: best, lines };
    state.dirty = true;
  }

  // ---- controls -----------------------------------------------------------------------------------
  function legend() {
    const box = document.getElementById("legend"), mode = state.colorBy;
    const sw = (c, t) => '<span><span class="swatch" style="background:' + c + '"></span>' + esc(t) + "</span>";
    const grad = (cols, a, b) => "<span>" + esc(a) + '<span class="ramp" style="background:linear-gradient(90deg,' +
      cols.join(",") + ')"></span>' + esc(b) + "</span>";
    let html = "";
    if (mode === "speed") html = grad(VIRIDIS, "speed 0", fmt(Math.max(...runs.map((r) => r.speed_max))) + " m/s");
    else if (mode === "battery") {
      html = runs.some((r) => r.battery) ? grad(RDYLGN, "battery empty", "full") : "<span>no battery recorded (vehicle.power_model = none)</span>";
    } else if (mode === "cluster") html = "<span>clusters within comms range, in order of their lowest drone id (10 colours, repeating)</span>" + sw("#b0b0b0", "inactive");
    else if (mode === "status") html = STATUS_NAMES.map((n, s) => sw(STATUS_COLOURS[s], n)).join("");
    else html = sw(FLYING_COLOUR, "healthy") + sw("#f0a0a0", "faulty, before onset") + sw("#d62728", "faulty");
    if (mode !== "status") html += sw(STATUS_COLOURS[1], "\u00d7 landed") + sw(STATUS_COLOURS[2], "\u00d7 crashed");
    html += sw("rgba(214,39,40,0.8)", "target / waypoints");
    if (runs.length > 1) html += runs.map((r) => sw(RUN_COLOURS[r.index], "series: " + r.name)).join("");
    box.innerHTML = html;
  }

  function bindControls() {
    const speed = document.getElementById("speed");
    const want = tSpan / 40;
    const chosen = SPEEDS.filter((v) => v <= want).pop() || SPEEDS[0];
    for (const v of SPEEDS) {
      const o = document.createElement("option");
      o.value = v; o.textContent = v + "\u00d7";
      if (v === chosen) o.selected = true;
      speed.appendChild(o);
    }
    state.speed = chosen;
    speed.addEventListener("change", () => { state.speed = +speed.value; });
    slider.min = tMin; slider.max = tMax;
    const step = Math.min(...runs.map((r) => (r.T > 1 ? (r.time[r.T - 1] - r.time[0]) / (r.T - 1) : 1)));
    slider.step = step > 0 ? step / 10 : "any";
    slider.addEventListener("input", () => setTime(slider.value));
    playButton.addEventListener("click", () => setPlaying(!state.playing));
    document.getElementById("step-back").addEventListener("click", () => { setPlaying(false); stepRecord(-1); });
    document.getElementById("step-fwd").addEventListener("click", () => { setPlaying(false); stepRecord(1); });
    const colorBy = document.getElementById("color-by");
    colorBy.addEventListener("change", () => { state.colorBy = colorBy.value; legend(); state.dirty = true; });
    const trail = document.getElementById("trail"), trailLabel = document.getElementById("trail-label");
    state.trail = runs.some((r) => r.N > 2000) ? 0 : 10;
    trail.value = state.trail; trailLabel.textContent = state.trail;
    trail.addEventListener("input", () => { state.trail = +trail.value; trailLabel.textContent = trail.value; state.dirty = true; });
    document.getElementById("links").addEventListener("change", (e) => { state.links = e.target.checked; state.dirty = true; });
    document.getElementById("follow").addEventListener("change", (e) => { state.follow = e.target.checked; if (!state.follow) runs.forEach(fit); state.dirty = true; });
    document.getElementById("fit").addEventListener("click", () => { runs.forEach(fit); state.dirty = true; });
    document.getElementById("show-scenario").addEventListener("change", (e) => {
      side.classList.toggle("hidden", !e.target.checked);
      layout(); runs.forEach(fit);
    });
    let scrub = false;
    seriesCanvas.addEventListener("mousedown", (e) => { scrub = true; setTime(tAt(e)); });
    seriesCanvas.addEventListener("mousemove", (e) => { if (scrub) setTime(tAt(e)); });
    window.addEventListener("mouseup", () => { scrub = false; });
    window.addEventListener("keydown", (e) => {
      // a focused button or control keeps its own keys (space clicks a button once)
      if (["SELECT", "BUTTON"].includes(e.target.tagName) || e.target.tagName === "INPUT" && e.target.type !== "checkbox") return;
      if (e.key === " ") { e.preventDefault(); setPlaying(!state.playing); } else if (e.key === "ArrowRight") stepRecord(1);
      else if (e.key === "ArrowLeft") stepRecord(-1);
    });
    window.addEventListener("resize", () => { layout(); runs.forEach(fit); });
  }

  // ---- for tests and measurements ------------------------------------------------------------------
  function panelOf(r, name) {
    return runs[r].panels.find((p) => p.name === (name || "top"));
  }

  window.skyflock = {
    data: DATA, runs, state, tMin, tMax,
    setTime, play: () => setPlaying(true), pause: () => setPlaying(false),
    render,
    frame: () => ({ t: state.t, records: runs.map((r) => r.k), playing: state.playing, renders: state.renders }),
    // world point (m) -> canvas pixel (device pixels, as getImageData counts them)
    worldToPixel(r, name, x, y, z) {
      const run = runs[r], p = panelOf(r, name), [X, Y] = toScreen(run, p), w = [x, y, z];
      return [X(w[p.ax[0]]) * dpr, Y(w[p.ax[1]]) * dpr];
    },
    canvasId: (r, name) => panelOf(r, name).canvas.id,
    pixel(r, name, px, py) {
      return Array.from(panelOf(r, name).ctx.getImageData(Math.floor(px), Math.floor(py), 1, 1).data);
    },
    // play for `seconds` of wall time, looping; frames drawn per second and draw times (ms)
    measure(seconds) {
      state.loop = true; state.renders = 0; state.drawMs = [];
      setPlaying(true);
      const t0 = performance.now();
      return new Promise((resolve) => setTimeout(() => {
        const wall = (performance.now() - t0) / 1000, ms = state.drawMs.slice().sort((a, b) => a - b);
        setPlaying(false); state.loop = false;
        resolve({ frames: state.renders, seconds: wall, fps: state.renders / wall,
          draw_ms_mean: ms.reduce((a, b) => a + b, 0) / Math.max(ms.length, 1),
          draw_ms_p95: ms[Math.floor(0.95 * (ms.length - 1))] || 0 });
      }, seconds * 1000));
    },
  };

  buildDom();
  bindControls();
  legend();
  layout();
  runs.forEach(fit);
  render();
  window.skyflock.ready = true;
  requestAnimationFrame((now) => { state.last = now; tick(now); });
})();
