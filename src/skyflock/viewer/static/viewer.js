// skyflock viewer: plays one or two recorded runs on one clock. WebGL 2 (gl.js) draws the
// views, Canvas 2D their labels and the time series. The data format is documented in
// docs/viewer.md; nothing here needs the network.
"use strict";
(async function () {
  const DATA = JSON.parse(document.getElementById("skyflock-data").textContent);
  if (DATA.format !== "skyflock-viewer" || DATA.version !== 2) {
    throw new Error("skyflock viewer: unknown data format " + DATA.format + " " + DATA.version);
  }
  const RUN_COLOURS = ["#1f77b4", "#d62728"];
  const STATUS_RGB = [[31, 119, 180], [255, 127, 14], [214, 39, 40], [127, 127, 127]]; // flying landed crashed off
  const STATUS_NAMES = ["flying", "landed (battery)", "crashed", "inactive"];
  // cluster colours: tab10 without its grey, so that none is the links' grey
  const CLUSTER_RGB = [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
    [140, 86, 75], [227, 119, 194], [188, 189, 34], [23, 190, 207]];
  const FAULT_RGB = [[31, 119, 180], [240, 160, 160], [214, 39, 40]]; // healthy, faulty before onset, faulty
  const LINK_RGB = [70, 70, 70];
  const LINK_ALPHA = 0.17; // opacity of one direction of a link; both directions: 1 - (1 - a)^2
  const LINK_DENSE = 0.4; // at most this opaque, on average, where links drawn as pixels cross
  const TARGET_RGB = [214, 39, 40];
  const NO_CLUSTER = 65535;
  const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500];
  const DENSITY_SPACING = 6; // px between drones on screen below which "auto" draws the density
  const ARROWS_MAX = 200000; // more drones on screen than this: the density whatever the spacing
  const ARROWS_MAX_SOFTWARE = 4000; // the same on a software WebGL
  const LINKS_GL_MAX = 200000; // more links than this: written as pixels, even with a GPU
  const LINKS_CACHED = 20000; // more links than this as pixels: counted once per record and camera
  const LINKS_COARSE = 100000; // more links than this: counted per 2 x 2 device px
  const TRAIL_RGB = [90, 110, 150], TRAIL_ALPHA = 0.3;
  const DENSITY_CELL = 2; // device px per cell of the density layer
  const DENSITY_KEEP = 0.35; // a cell of m drones lets 0.35^m of what is under it through
  const DENSITY_ALPHA = Uint32Array.from({ length: 257 }, (_, m) => ((255 * (1 - DENSITY_KEEP ** m)) << 24) >>> 0);
  const BIG_RUN = 2000; // trails start switched off above this many drones
  const dpr = window.devicePixelRatio || 1;

  // ---- colour maps: 256 entries each, as the uint32 colours of gl.js --------------------------
  function rampRGB(stops, x) {
    const s = Math.min(Math.max(x, 0), 1) * (stops.length - 1), i = Math.min(Math.floor(s), stops.length - 2), f = s - i;
    return [0, 1, 2].map((c) => Math.round(stops[i][c] + f * (stops[i + 1][c] - stops[i][c])));
  }
  const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  const RDYLGN = [[215, 48, 39], [252, 141, 89], [254, 224, 139], [145, 207, 96], [26, 152, 80]];
  const lut = (stops) => Uint32Array.from({ length: 256 }, (_, l) => SkyGL.rgba(rampRGB(stops, l / 255)));
  const VIRIDIS_LUT = lut(VIRIDIS), RDYLGN_LUT = lut(RDYLGN);
  const css = (c, a) => a === undefined ? "rgb(" + c.join(",") + ")" : "rgba(" + c.join(",") + "," + a + ")";
  const rgbaOf = (c, a) => SkyGL.rgba(c, a);
  const LINK_COLS = [0, rgbaOf(LINK_RGB, LINK_ALPHA), rgbaOf(LINK_RGB, 1 - (1 - LINK_ALPHA) ** 2)]; // by weight

  // ---- decoding ---------------------------------------------------------------------------------
  const TYPES = { int16: Int16Array, uint16: Uint16Array, uint8: Uint8Array, int32: Int32Array,
    uint32: Uint32Array, float32: Float32Array };
  function fromBase64(s) {
    if (Uint8Array.fromBase64) return Uint8Array.fromBase64(s);
    const bin = atob(s), out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  async function inflate(bytes) {
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Uint8Array(await new Response(stream).arrayBuffer());
  }
  function unshuffle(bytes, size) {
    if (size === 1) return bytes;
    const n = bytes.length / size, out = new Uint8Array(bytes.length);
    for (let b = 0; b < size; b++) for (let i = 0, o = b; i < n; i++, o += size) out[o] = bytes[b * n + i];
    return out;
  }
  // the stored values of a blob (docs/viewer.md): the encodings undone, offset and scale not applied
  async function decodeBlob(blob) {
    const T = TYPES[blob.dtype], steps = blob.encoding || [];
    let bytes = fromBase64(blob.data);
    for (const s of steps.slice().reverse()) {
      if (s === "deflate") bytes = await inflate(bytes);
      else if (s === "shuffle") bytes = unshuffle(bytes, T.BYTES_PER_ELEMENT);
      else if (s !== "delta") throw new Error("skyflock viewer: unknown blob encoding " + s);
    }
    const arr = new T(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
    const row = blob.shape.slice(1).reduce((a, b) => a * b, 1);
    for (const s of steps) {
      if (s !== "delta") continue;
      for (let i = row; i < arr.length; i++) arr[i] += arr[i - row]; // wraps as the dtype does
    }
    return arr;
  }

  async function makeRun(r, index) {
    const run = Object.assign({}, r);
    const N = r.agents, D = r.dims;
    run.index = index;
    run.N = N; run.D = D; run.T = r.records;
    const blob = (name) => r.arrays[name] ? decodeBlob(r.arrays[name]) : null;
    [run.posRaw, run.velRaw, run.status, run.battery, run.clusterGiven] =
      await Promise.all([blob("pos"), blob("vel"), blob("status"), blob("battery"), blob("cluster")]);
    const scaleOf = (b) => b.offset ? [b.offset, b.scale] : [new Array(D).fill(0), new Array(D).fill(1)];
    [run.posOffset, run.posScale] = scaleOf(r.arrays.pos);
    [run.velOffset, run.velScale] = scaleOf(r.arrays.vel);
    run.batteryScale = r.arrays.battery && r.arrays.battery.scale ? r.arrays.battery.scale[0] : 1;
    if (r.links) {
      run.linkCounts = await decodeBlob(r.links.counts);
      run.linkSenders = r.links.senders ? await decodeBlob(r.links.senders) : null;
      run.linkStart = new Float64Array(run.T * N + 1);
      for (let q = 0; q < run.T * N; q++) run.linkStart[q + 1] = run.linkStart[q] + run.linkCounts[q];
    }
    run.cache = new Map(); // record -> {pos, vel} as Float32Array (N * 3), z = 0 in 2-D
    run.cur = new Float32Array(N * 3);
    run.curVel = new Float32Array(N * 3);
    run.curStatus = new Uint8Array(N);
    run.rgba = new Uint32Array(N);
    run.faulty = new Uint8Array(N);
    for (const a of r.faults.agents) if (a >= 0 && a < N) run.faulty[a] = 1;
    run.hasOff = run.status.some((s) => s !== 0);
    run.k = 0; run.f = 0; run.kNear = 0;
    run.pairs = new Map(); run.pending = new Set(); run.clusters = new Map(); run.delivered = new Map();
    run.end = r.time[run.T - 1];
    run.extent = extentOf(run);
    return run;
  }

  // positions and velocities (m, m/s) of record k, N * 3 floats each (z = 0 in 2-D)
  function record(run, k) {
    let rec = run.cache.get(k);
    if (rec) return rec;
    const N = run.N, D = run.D, pos = new Float32Array(N * 3), vel = new Float32Array(N * 3);
    const base = k * N * D;
    for (let a = 0; a < D; a++) {
      const po = run.posOffset[a], ps = run.posScale[a], vo = run.velOffset[a], vs = run.velScale[a];
      for (let i = 0, j = base + a, o = a; i < N; i++, j += D, o += 3) {
        pos[o] = po + ps * run.posRaw[j];
        vel[o] = vo + vs * run.velRaw[j];
      }
    }
    // speed per drone in steps of the colour map (255: the run's largest speed)
    const speed = new Float32Array(N), ks = 255 / Math.max(run.speed_max, 1e-9);
    for (let i = 0; i < N; i++) speed[i] = ks * Math.hypot(vel[3 * i], vel[3 * i + 1], vel[3 * i + 2]);
    rec = { pos, vel, speed };
    run.cache.set(k, rec);
    const keep = Math.max(8, state.trail + 4);
    while (run.cache.size > keep) run.cache.delete(run.cache.keys().next().value);
    return rec;
  }

  // lo, hi per axis (m) of every recorded position, the target's path and radius
  function extentOf(run) {
    const lo = [0, 0, 0], hi = [0, 0, 0], b = run.arrays.pos;
    for (let a = 0; a < run.D; a++) {
      if (b.offset) { lo[a] = b.offset[a] - b.scale[a] * 32767; hi[a] = b.offset[a] + b.scale[a] * 32767; continue; }
      let l = Infinity, h = -Infinity; // positions stored as floats: their range
      for (let j = a; j < run.posRaw.length; j += run.D) { l = Math.min(l, run.posRaw[j]); h = Math.max(h, run.posRaw[j]); }
      lo[a] = isFinite(l) ? l : -1; hi[a] = isFinite(h) ? h : 1;
    }
    for (const p of targetPoints(run)) {
      for (let a = 0; a < run.D; a++) {
        const r = a < 2 ? run.mission.radius : 0;
        lo[a] = Math.min(lo[a], p[a] - r); hi[a] = Math.max(hi[a], p[a] + r);
      }
    }
    return { lo, hi };
  }
  function targetPoints(run) {
    if (run.target) return run.target;
    if (run.mission.kind === "target") return [run.mission.target];
    return run.mission.waypoints;
  }
  function arenaExtent(run) {
    const e = { lo: run.extent.lo.slice(), hi: run.extent.hi.slice() };
    if (run.arena.shape !== "none") {
      const h = run.arena.size / 2;
      for (let a = 0; a < 2; a++) { e.lo[a] = Math.min(e.lo[a], -h); e.hi[a] = Math.max(e.hi[a], h); }
    }
    return e;
  }

  const state = {
    t: 0, playing: false, speed: 1, last: 0, dirty: true, loop: false,
    colorBy: "speed", trail: 10, links: "off", drawing: "auto", lines: "auto", grid: true, follow: false,
    interpolate: true, renders: 0, drawMs: [], hover: null,
  };
  const runs = await Promise.all(DATA.runs.map(makeRun));
  const tMin = Math.min(...runs.map((r) => r.time[0]));
  const tMax = Math.max(...runs.map((r) => r.end));
  const tSpan = Math.max(tMax - tMin, 1e-9);
  state.t = tMin;

  // ---- the frame at time t: positions interpolated between the two records around t ---------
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
    run.k = k; run.f = f; run.kNear = f < 0.5 ? k : Math.min(k + 1, run.T - 1);
    const a = record(run, k), b = useF > 0 ? record(run, k + 1) : a;
    const n3 = run.N * 3, half = run.period / 2, cur = run.cur;
    const ap = a.pos, bp = b.pos;
    for (let j = 0; j < n3; j++) cur[j] = ap[j] + useF * (bp[j] - ap[j]);
    run.between = [a, b, useF]; run.velFresh = false; // velocities: velocities(run) when needed
    if (half > 0) { // a drone that crossed the periodic box's edge jumps instead of sweeping across it
      for (let j = 0; j < n3; j++) {
        const dx = bp[j] - ap[j];
        if ((j % 3) < 2 && Math.abs(dx) > half) cur[j] = useF < 0.5 ? ap[j] : bp[j];
      }
    }
    run.curStatus.set(run.status.subarray(run.kNear * run.N, (run.kNear + 1) * run.N));
    colours(run);
  }

  // the velocities (m/s) at the time shown, interpolated as the positions (for the arrows)
  function velocities(run) {
    if (run.velFresh) return run.curVel;
    const [a, b, f] = run.between, av = a.vel, bv = b.vel, cv = run.curVel;
    for (let j = 0; j < cv.length; j++) cv[j] = av[j] + f * (bv[j] - av[j]);
    run.velFresh = true;
    return cv;
  }

  // ---- colours per drone ------------------------------------------------------------------------
  // (the same colours as last frame are not written again: they change with the record,
  // and by speed between records only up to BIG_RUN drones; above, a record's speeds colour
  // the drones until the next record is the nearest)
  function colours(run) {
    const N = run.N, out = run.rgba, mode = state.colorBy;
    if (mode === "cluster" && state.playing && !run.clusterGiven) prefetchPairs(run, run.kNear + 1);
    const key = [mode, run.kNear, mode === "fault" && state.t >= run.faults.start,
      mode === "speed" && N <= BIG_RUN && run.between[2], mode === "speed" && N <= BIG_RUN && run.k].join("|");
    if (run.rgbaKey === key) return;
    run.rgbaKey = key;
    if (mode === "speed" && N > BIG_RUN) { // the speeds of the nearest record
      const sa = record(run, run.kNear).speed;
      for (let i = 0; i < N; i++) out[i] = VIRIDIS_LUT[Math.min(255, Math.round(sa[i]))];
    } else if (mode === "speed") { // the speeds of the two records, interpolated
      const [a, b, f] = run.between, sa = a.speed, sb = b.speed;
      for (let i = 0; i < N; i++) out[i] = VIRIDIS_LUT[Math.min(255, Math.round(sa[i] + f * (sb[i] - sa[i])))];
    } else if (mode === "battery") {
      if (!run.battery) { out.fill(RDYLGN_LUT[255]); return; }
      const base = run.kNear * N, k = 255 * run.batteryScale;
      for (let i = 0; i < N; i++) out[i] = RDYLGN_LUT[Math.min(255, Math.round(run.battery[base + i] * k))];
    } else if (mode === "cluster") {
      const labels = clustersAt(run, run.kNear).labels, pal = CLUSTER_RGB.map((c) => rgbaOf(c));
      for (let i = 0; i < N; i++) out[i] = labels[i] === NO_CLUSTER ? rgbaOf(STATUS_RGB[3]) : pal[labels[i] % pal.length];
    } else if (mode === "status") {
      const pal = STATUS_RGB.map((c) => rgbaOf(c));
      for (let i = 0; i < N; i++) out[i] = pal[run.curStatus[i]];
    } else {
      const on = state.t >= run.faults.start, pal = FAULT_RGB.map((c) => rgbaOf(c));
      for (let i = 0; i < N; i++) out[i] = pal[run.faulty[i] ? (on ? 2 : 1) : 0];
    }
  }

  // ---- links and clusters at a record -------------------------------------------------------------
  // pairs (i < j) of flying drones within comms range at record k, by a cell list over x-y
  // (distances in all axes; minimum image in the periodic box)
  // pairs (i < j, flat) of flying drones (status 0) within r (m) of each other, by a cell list
  // over x-y (distances in all axes; minimum image in a periodic box of side P, or 0); pos:
  // N * 3. Self-contained: the worker below runs its source too
  function findPairs(pos, status, r, P) {
    const r2 = r * r, N = status.length;
    const live = [];
    for (let i = 0; i < N; i++) if (status[i] === 0) live.push(i);
    let lox = Infinity, loy = Infinity, hix = -Infinity, hiy = -Infinity;
    for (const i of live) {
      lox = Math.min(lox, pos[3 * i]); hix = Math.max(hix, pos[3 * i]);
      loy = Math.min(loy, pos[3 * i + 1]); hiy = Math.max(hiy, pos[3 * i + 1]);
    }
    let cell = r, nx = Math.floor((hix - lox) / cell) + 1, ny = Math.floor((hiy - loy) / cell) + 1;
    if (P > 0) { lox = loy = -P / 2; nx = ny = Math.max(1, Math.floor(P / r)); cell = P / nx; }
    while (P === 0 && nx * ny > 4 * live.length + 1024) { cell *= 2; nx = Math.floor((hix - lox) / cell) + 1; ny = Math.floor((hiy - loy) / cell) + 1; }
    const ncell = nx * ny, start = new Int32Array(ncell + 1), cellOf = new Int32Array(live.length);
    const wrap = (g, n) => ((g % n) + n) % n;
    for (let q = 0; q < live.length; q++) {
      const i = live[q];
      let gx = Math.floor((pos[3 * i] - lox) / cell), gy = Math.floor((pos[3 * i + 1] - loy) / cell);
      gx = P > 0 ? wrap(gx, nx) : Math.min(gx, nx - 1); gy = P > 0 ? wrap(gy, ny) : Math.min(gy, ny - 1);
      cellOf[q] = gx * ny + gy;
      start[cellOf[q] + 1]++;
    }
    for (let c = 0; c < ncell; c++) start[c + 1] += start[c];
    const fillAt = start.slice(0, ncell), order = new Int32Array(live.length);
    for (let q = 0; q < live.length; q++) order[fillAt[cellOf[q]]++] = live[q];
    let out = new Int32Array(1 << 12), n = 0;
    const seen = new Int32Array(9);
    for (let q = 0; q < live.length; q++) {
      const i = live[q], gx = Math.floor(cellOf[q] / ny), gy = cellOf[q] % ny;
      const xi = pos[3 * i], yi = pos[3 * i + 1], zi = pos[3 * i + 2];
      let ns = 0;
      for (let dx = -1; dx <= 1; dx++) {
        for (let dy = -1; dy <= 1; dy++) {
          let cx = gx + dx, cy = gy + dy;
          if (P > 0) { cx = wrap(cx, nx); cy = wrap(cy, ny); } else if (cx < 0 || cy < 0 || cx >= nx || cy >= ny) continue;
          const c = cx * ny + cy;
          let dup = false;
          for (let s = 0; s < ns; s++) if (seen[s] === c) dup = true;
          if (dup) continue;
          seen[ns++] = c;
          for (let t = start[c]; t < start[c + 1]; t++) {
            const j = order[t];
            if (j <= i) continue;
            let ddx = pos[3 * j] - xi, ddy = pos[3 * j + 1] - yi;
            const ddz = pos[3 * j + 2] - zi;
            if (P > 0) { ddx -= P * Math.round(ddx / P); ddy -= P * Math.round(ddy / P); }
            if (ddx * ddx + ddy * ddy + ddz * ddz <= r2) {
              if (n + 2 > out.length) { const o2 = new Int32Array(2 * out.length); o2.set(out); out = o2; }
              out[n++] = i; out[n++] = j;
            }
          }
        }
      }
    }
    return out.slice(0, n);
  }

  // very many links as pixels: the count per cell (gw x gh cells of `cell` device px; dpr
  // device px per CSS px) of the lines between the drones at pos (N * 3, m) seen through the
  // matrix m in a W x H CSS px panel (pairs: flat i < j; weight: 1 or 2 per pair, or null:
  // 2 each; to the partner's nearest image in a periodic box of side P, or 0), and the
  // number of pairs with an end on screen. Self-contained: the worker below runs its source
  function countLinks(pairs, weight, pos, m, W, H, dpr, cell, gw, gh, P) {
    const N = pos.length / 3, sx = new Float64Array(N), sy = new Float64Array(N), k = dpr / cell;
    const counts = new Uint8ClampedArray(gw * gh);
    for (let i = 0; i < N; i++) {
      const s = projectPoint(m, W, H, pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
      sx[i] = s ? s[0] : NaN; sy[i] = s ? s[1] : NaN;
    }
    const on = (i) => sx[i] >= 0 && sx[i] < W && sy[i] >= 0 && sy[i] < H;
    let visible = 0;
    for (let q = 0; q < pairs.length; q += 2) {
      const i = pairs[q], j = pairs[q + 1], w = weight ? weight[q >> 1] : 2;
      if (on(i) || on(j)) visible++;
      let x1 = sx[j], y1 = sy[j];
      if (P > 0) { // across the periodic box's edge: to the partner's nearest image
        const dx = pos[3 * j] - pos[3 * i], dy = pos[3 * j + 1] - pos[3 * i + 1];
        if (Math.abs(dx) > P / 2 || Math.abs(dy) > P / 2) {
          const e = projectPoint(m, W, H, pos[3 * i] + dx - P * Math.round(dx / P), pos[3 * i + 1] + dy - P * Math.round(dy / P), pos[3 * j + 2]);
          if (!e) continue;
          [x1, y1] = e;
        }
      }
      countSegment(counts, gw, gh, k, W, H, sx[i], sy[i], x1, y1, w);
    }
    return { counts, visible };
  }

  // the worker that, while playing, finds the next record's pairs and, for very many links
  // as pixels, counts their lines (with the camera of now) while this record is shown
  // (null: no worker)
  const pairWorker = (() => {
    try {
      const src = [findPairs, projectPoint, countSegment, countLinks].map((f) => f.toString()).join("\n") + `
        onmessage = (e) => {
          const d = e.data, found = d.pairs ? null : findPairs(d.pos, d.status, d.r, d.P), pairs = d.pairs || found;
          const c = d.count ? countLinks(pairs, d.weight, d.pos, d.mvp, d.W, d.H, d.dpr, d.cell, d.gw, d.gh, d.P) : null;
          postMessage({ run: d.run, k: d.k, panel: d.panel, view: d.view, pairs: found, counts: c && c.counts, visible: c && c.visible, total: pairs.length / 2 },
            [found, c && c.counts].filter((a) => a).map((a) => a.buffer));
        };`;
      const w = new Worker(URL.createObjectURL(new Blob([src], { type: "text/javascript" })));
      w.onmessage = (e) => {
        const d = e.data, run = runs[d.run];
        run.pending.delete(d.k);
        if (d.pairs && !run.pairs.has(d.k)) keepPairs(run, d.k, { pairs: d.pairs, weight: null, worker: true });
        if (d.counts) {
          const p = run.panels.find((q) => q.name === d.panel);
          p.linkAhead = { k: d.k, view: d.view, counts: d.counts, visible: d.visible, total: d.total }; p.aheadPending = null;
        }
      };
      return w;
    } catch (err) {
      return null;
    }
  })();

  function keepPairs(run, k, got) {
    run.pairs.set(k, got);
    if (run.pairs.size > 4) run.pairs.delete(run.pairs.keys().next().value);
    return got;
  }

  function prefetchPairs(run, k) {
    if (!pairWorker || k >= run.T || run.pairs.has(k) || run.pending.has(k)) return;
    run.pending.add(k);
    const N = run.N, pos = record(run, k).pos.slice(), status = run.status.slice(k * N, (k + 1) * N);
    pairWorker.postMessage({ run: run.index, k, pos, status, r: run.comms_range, P: run.period }, [pos.buffer, status.buffer]);
  }

  // what a panel's link counts depend on besides the record: the links shown, the cell
  // (device px), the panel's size and camera
  function linkView(p, cell) {
    return [state.links, cell, p.w, p.h, Array.prototype.join.call(p.mvp, ",")].join("|");
  }

  // the worker counts the lines of record k's links (finding them too if not yet) with the
  // view of now, as links() would count them at k; one count at a time per panel
  function countAhead(run, p, k, cell) {
    if (!pairWorker || p.aheadPending || k >= run.T) return;
    const view = linkView(p, cell);
    if (p.linkAhead && p.linkAhead.view === view && p.linkAhead.k === k) return;
    const given = state.links === "delivered" && run.links ? deliveredAt(run, k) : run.pairs.get(k) || null;
    if (!given && run.pending.has(k)) return; // its pairs are being found: count when they are
    p.aheadPending = { k, view };
    const N = run.N, pos = record(run, k).pos.slice(), status = run.status.slice(k * N, (k + 1) * N);
    const gw = Math.ceil(p.raster.width / cell), gh = Math.ceil(p.raster.height / cell);
    if (!given) run.pending.add(k);
    pairWorker.postMessage({ run: run.index, k, panel: p.name, view, count: true, pos, status, r: run.comms_range, P: run.period,
      pairs: given && given.pairs.slice(), weight: given && given.weight && given.weight.slice(), mvp: Array.from(p.mvp),
      W: p.w, H: p.h, dpr, cell, gw, gh }, [pos.buffer, status.buffer]);
  }

  function pairsAt(run, k) {
    const got = run.pairs.get(k);
    if (got) return got;
    const t0 = performance.now(), N = run.N;
    const pairs = findPairs(record(run, k).pos, run.status.subarray(k * N, (k + 1) * N), run.comms_range, run.period);
    stage.pairs = (stage.pairs || 0) + performance.now() - t0;
    return keepPairs(run, k, { pairs, weight: null });
  }

  // the links the link model delivered at the last refresh before record k (recorded with
  // run.record_links): pairs (i < j) weighted 1 (one direction heard) or 2 (both)
  function deliveredAt(run, k) {
    let got = run.delivered.get(k);
    if (got) return got;
    const N = run.N, keys = [];
    if (run.linkSenders) {
      for (let i = 0; i < N; i++) {
        const q = k * N + i;
        for (let e = run.linkStart[q]; e < run.linkStart[q + 1]; e++) {
          const j = run.linkSenders[e];
          keys.push(i < j ? i * N + j : j * N + i);
        }
      }
    }
    const sorted = Float64Array.from(keys).sort();
    const pairs = [], weight = [];
    for (let q = 0; q < sorted.length;) {
      let w = 1;
      while (q + w < sorted.length && sorted[q + w] === sorted[q]) w++;
      pairs.push(Math.floor(sorted[q] / N), sorted[q] % N);
      weight.push(Math.min(w, 2));
      q += w;
    }
    got = { pairs: Int32Array.from(pairs), weight: Uint8Array.from(weight) };
    run.delivered.set(k, got);
    if (run.delivered.size > 4) run.delivered.delete(run.delivered.keys().next().value);
    return got;
  }

  function linksAt(run, k) {
    return state.links === "delivered" && run.links ? deliveredAt(run, k) : pairsAt(run, k);
  }

  // cluster labels (N) at record k: the connected components of the pairs within range,
  // numbered 0.. in drone order (a cluster by its lowest drone id); NO_CLUSTER if not flying
  function clustersAt(run, k) {
    let got = run.clusters.get(k);
    if (got) return got;
    const N = run.N, labels = new Uint32Array(N);
    let count = 0;
    if (run.clusterGiven) {
      labels.set(run.clusterGiven.subarray(k * N, (k + 1) * N));
      const seen = new Set();
      for (let i = 0; i < N; i++) if (labels[i] !== NO_CLUSTER) seen.add(labels[i]);
      count = seen.size;
    } else {
      const parent = Int32Array.from({ length: N }, (_, i) => i), pairs = pairsAt(run, k).pairs;
      const find = (i) => { while (parent[i] !== i) { parent[i] = parent[parent[i]]; i = parent[i]; } return i; };
      for (let q = 0; q < pairs.length; q += 2) {
        const a = find(pairs[q]), b = find(pairs[q + 1]);
        if (a !== b) parent[Math.max(a, b)] = Math.min(a, b);
      }
      const status = run.status.subarray(k * N, (k + 1) * N), label = new Int32Array(N).fill(-1);
      for (let i = 0; i < N; i++) {
        if (status[i] !== 0) { labels[i] = NO_CLUSTER; continue; }
        const root = find(i);
        if (label[root] < 0) label[root] = count++;
        labels[i] = label[root];
      }
    }
    got = { labels, count };
    run.clusters.set(k, got);
    if (run.clusters.size > 4) run.clusters.delete(run.clusters.keys().next().value);
    return got;
  }

  // ---- panels ---------------------------------------------------------------------------------------
  const views = document.getElementById("views");
  const tooltip = document.getElementById("tooltip");
  const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);

  function panelsOf(run) {
    if (run.D === 2) return [{ name: "top", kind: "ortho", ax: [0, 1, 2], title: "x\u2013y" }];
    return [{ name: "3d", kind: "orbit", ax: [0, 1, 2], title: "3-D (drag: orbit, shift-drag: pan)" },
      { name: "top", kind: "ortho", ax: [0, 1, 2], title: "top (x\u2013y)" },
      { name: "side", kind: "ortho", ax: [0, 2, 1], title: "side (x\u2013z)" }];
  }

  function buildViews() {
    for (const run of runs) {
      const box = document.createElement("div");
      box.className = "run" + (run.D === 3 ? " three" : "");
      const notes = [];
      if (!run.complete) notes.push("incomplete (killed run)");
      if (run.every > 1) notes.push("every " + ordinal(run.every) + " record of " + run.records_total + " shown");
      box.innerHTML = '<h2><span class="mark" style="background:' + RUN_COLOURS[run.index] + '"></span>' +
        esc(run.name) + " \u2014 " + run.N.toLocaleString("en") + " drones, " + esc(run.controller) + ", seed " + run.seed +
        (notes.length ? ' <span class="note">' + esc(notes.join("; ")) + "</span>" : "") + "</h2>";
      const area = document.createElement("div");
      area.className = "panels";
      box.appendChild(area);
      run.panels = panelsOf(run);
      for (const p of run.panels) {
        p.run = run;
        const div = document.createElement("div");
        div.className = "panel panel-" + p.name;
        // three layers: the page's own pixels (white, the density, many links), WebGL (the
        // environment, trails, links, drones), the labels
        const r = document.createElement("canvas"), c = document.createElement("canvas"), o = document.createElement("canvas");
        const dc = document.createElement("canvas");
        dc.className = "density"; dc.hidden = true;
        c.id = "view-" + run.index + "-" + p.name;
        r.className = "raster"; c.className = "gl"; o.className = "overlay";
        o.dataset.run = run.index; o.dataset.panel = p.name;
        const label = document.createElement("div"), notes = document.createElement("div"), ended = document.createElement("div");
        label.className = "label"; notes.className = "notes"; ended.className = "ended"; ended.hidden = true;
        div.append(r, dc, c, o, label, notes, ended);
        area.appendChild(div);
        Object.assign(p, { div, canvas: c, raster: r, rctx: r.getContext("2d"), dcanvas: dc, dctx: dc.getContext("2d"),
          overlay: o, octx: o.getContext("2d"), label, notes, ended, cam: null, mvp: null, rasterUsed: true,
          sx: new Float64Array(run.N), sy: new Float64Array(run.N), shown: "arrows", ticks: [] });
        try {
          p.layer = new SkyGL.Layer(c);
        } catch (err) {
          p.layer = null;
          p.error = "This view needs WebGL 2, which this browser did not give (" + err.message + ").";
        }
        attachPointer(run, p);
      }
      views.appendChild(box);
    }
  }

  function ordinal(k) {
    return k + (k % 10 === 1 && k % 100 !== 11 ? "st" : k % 10 === 2 && k % 100 !== 12 ? "nd" : k % 10 === 3 && k % 100 !== 13 ? "rd" : "th");
  }

  function layout() {
    const header = document.querySelector("header").getBoundingClientRect().height;
    const avail = Math.max(260, window.innerHeight - header - 12);
    const narrow = window.innerWidth < 900;
    document.body.classList.toggle("narrow", narrow);
    views.style.height = (narrow ? Math.max(300, Math.round(0.62 * window.innerHeight)) : avail) + "px";
    aside.style.height = (narrow ? 420 : avail) + "px";
    for (const run of runs) {
      for (const p of run.panels) {
        const w = Math.max(60, p.div.clientWidth), h = Math.max(60, p.div.clientHeight);
        p.w = w; p.h = h;
        p.rasterUsed = true; p.rasterKey = null;
        for (const c of [p.raster, p.canvas, p.overlay]) {
          c.style.width = w + "px"; c.style.height = h + "px";
          c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
        }
      }
    }
    layoutSeries();
    state.dirty = true;
  }

  // ---- cameras ----------------------------------------------------------------------------------
  function fit(run, how) {
    const e = how === "arena" ? arenaExtent(run) : how === "now" ? nowExtent(run) : run.extent;
    for (const p of run.panels) fitPanel(run, p, e);
  }

  function fitPanel(run, p, e) {
    const lo = e.lo, hi = e.hi, centre = [0, 1, 2].map((a) => (lo[a] + hi[a]) / 2);
    if (p.kind === "ortho") {
      const [u, v] = p.ax;
      const scale = Math.min(0.9 * p.w / Math.max(hi[u] - lo[u], 1), 0.9 * (p.h - 18) / Math.max(hi[v] - lo[v], 1));
      p.cam = { c: centre, scale };
    } else {
      const r = 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
      const fov = 40 * Math.PI / 180, aspect = p.w / p.h;
      const fit = Math.min(Math.sin(fov / 2), Math.sin(Math.atan(Math.tan(fov / 2) * aspect)));
      const old = p.cam || { yaw: -0.95, pitch: 0.5 };
      p.cam = { target: centre, yaw: old.yaw, pitch: old.pitch, dist: 1.02 * r / fit, fov };
    }
    state.dirty = true;
  }

  // the flying drones and the target now (m)
  function nowExtent(run) {
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < run.N; i++) {
      if (run.curStatus[i] !== 0) continue;
      for (let a = 0; a < 3; a++) { lo[a] = Math.min(lo[a], run.cur[3 * i + a]); hi[a] = Math.max(hi[a], run.cur[3 * i + a]); }
    }
    const here = targetNow(run);
    if (here) {
      for (let a = 0; a < 3; a++) {
        const r = a < 2 ? run.mission.radius : 0;
        lo[a] = Math.min(lo[a], here[a] - r); hi[a] = Math.max(hi[a], here[a] + r);
      }
    }
    if (!isFinite(lo[0])) return run.extent;
    return { lo, hi };
  }

  function setMatrix(p) {
    if (p.kind === "ortho") {
      const depth = Math.max(...[0, 1, 2].map((a) => p.run.extent.hi[a] - p.run.extent.lo[a])) * 4;
      p.mvp = SkyGL.mat.ortho(p.ax, p.cam.scale, p.cam.c, p.w, p.h, depth);
      p.vscale = 1;
    } else {
      const c = p.cam, cp = Math.cos(c.pitch);
      const eye = [c.target[0] + c.dist * cp * Math.cos(c.yaw), c.target[1] + c.dist * cp * Math.sin(c.yaw),
        c.target[2] + c.dist * Math.sin(c.pitch)];
      c.eye = eye;
      const view = SkyGL.mat.lookAt(eye, c.target, [0, 0, 1]);
      const proj = SkyGL.mat.perspective(c.fov, p.w / p.h, c.dist / 500, c.dist * 60);
      p.mvp = SkyGL.mat.mul(proj, view);
      p.vscale = 1e-3 * c.dist / Math.max(p.run.speed_max, 1e-6);
    }
  }

  // a world point (m) -> [x, y] in CSS px of the panel, or null behind the camera
  function project(p, x, y, z) { return projectPoint(p.mvp, p.w, p.h, x, y, z); }

  // the same through the matrix m (column-major 4 x 4) into a W x H CSS px panel
  function projectPoint(m, W, H, x, y, z) {
    const w = m[3] * x + m[7] * y + m[11] * z + m[15];
    if (w <= 1e-9) return null;
    return [(m[0] * x + m[4] * y + m[8] * z + m[12]) / w * 0.5 * W + 0.5 * W,
      0.5 * H - (m[1] * x + m[5] * y + m[9] * z + m[13]) / w * 0.5 * H];
  }

  // every drone's screen position (CSS px) into p.sx, p.sy (NaN: behind the camera)
  // every drone's screen position (CSS px) into p.sx, p.sy (NaN: behind the camera), and
  // of the flying ones: how many, how many on screen, their box on screen
  function projectAll(run, p) {
    const m = p.mvp, cur = run.cur, N = run.N, hw = 0.5 * p.w, hh = 0.5 * p.h, sx = p.sx, sy = p.sy;
    const status = run.curStatus, W = p.w, H = p.h;
    const m0 = m[0], m1 = m[1], m3 = m[3], m4 = m[4], m5 = m[5], m7 = m[7], m8 = m[8], m9 = m[9];
    const m11 = m[11], m12 = m[12], m13 = m[13], m15 = m[15];
    let flying = 0, visible = 0, xl = Infinity, xh = -Infinity, yl = Infinity, yh = -Infinity;
    for (let i = 0, o = 0; i < N; i++, o += 3) {
      const x = cur[o], y = cur[o + 1], z = cur[o + 2];
      const w = m3 * x + m7 * y + m11 * z + m15;
      if (w <= 1e-9) { sx[i] = NaN; sy[i] = NaN; continue; }
      const X = (m0 * x + m4 * y + m8 * z + m12) / w * hw + hw, Y = hh - (m1 * x + m5 * y + m9 * z + m13) / w * hh;
      sx[i] = X; sy[i] = Y;
      if (status[i] !== 0) continue;
      flying++;
      if (X < xl) xl = X; if (X > xh) xh = X; if (Y < yl) yl = Y; if (Y > yh) yh = Y;
      if (X >= 0 && X < W && Y >= 0 && Y < H) visible++;
    }
    p.flying = flying; p.visible = visible; p.box = [xl, xh, yl, yh];
    // px between drones on screen: the flying drones' box shared among them
    p.spacing = flying < 2 ? 100 : Math.sqrt(Math.max(xh - xl, 1) * Math.max(yh - yl, 1) / flying);
  }

  // ---- drawing ------------------------------------------------------------------------------------
  const segs = new SkyGL.Segments(), linkSegs = new SkyGL.Segments(), tris = new SkyGL.Triangles();
  const arrows = new SkyGL.Glyphs(SkyGL.ARROW), crosses = new SkyGL.Glyphs(SkyGL.CROSS);
  const stars = new SkyGL.Glyphs(SkyGL.STAR), squares = new SkyGL.Glyphs(SkyGL.SQUARE), rings = new SkyGL.Glyphs(SkyGL.RING);

  function niceStep(span, count) {
    const raw = span / Math.max(count, 1), mag = 10 ** Math.floor(Math.log10(raw));
    return [1, 2, 5, 10].map((m) => m * mag).find((v) => v >= raw * 0.999);
  }
  function decimals(step) { return Math.max(0, -Math.floor(Math.log10(step) + 1e-9)); }
  function tickText(v, step) {
    const d = decimals(step), s = Math.abs(v) < step / 2 ? 0 : v;
    return Math.abs(s) >= 1e4 && d === 0 ? s.toLocaleString("en") : s.toFixed(d);
  }

  const GRID = rgbaOf([0, 0, 0], 0.08), GRID_AXIS = rgbaOf([0, 0, 0], 0.22), WALL = rgbaOf([120, 120, 120], 0.9);
  const OBSTACLE = rgbaOf([105, 105, 105], 0.45), OBSTACLE_EDGE = rgbaOf([105, 105, 105], 0.8);
  const PATH = rgbaOf(TARGET_RGB, 0.5), RADIUS = rgbaOf(TARGET_RGB, 0.75), RADIUS_FILL = rgbaOf(TARGET_RGB, 0.06);

  // the ticks of an orthographic panel: world values along its two axes that are on screen
  function orthoTicks(p) {
    const [u, v] = p.ax, s = p.cam.scale, cu = p.cam.c[u], cv = p.cam.c[v];
    const out = [];
    const stepU = niceStep(p.w / s, Math.max(2, Math.floor(p.w / 90)));
    const stepV = niceStep(p.h / s, Math.max(2, Math.floor(p.h / 60)));
    const step = Math.max(stepU, stepV);
    for (const [axis, c, half, pxAxis] of [[u, cu, p.w / 2 / s, "x"], [v, cv, p.h / 2 / s, "y"]]) {
      for (let t = Math.ceil((c - half) / step) * step; t <= c + half; t += step) {
        const px = pxAxis === "x" ? (t - cu) * s + p.w / 2 : p.h / 2 - (t - cv) * s;
        out.push({ axis: "xyz"[axis], value: t, text: tickText(t, step), px, screen: pxAxis });
      }
    }
    p.ticks = out; p.tickStep = step;
    return out;
  }

  function circle(cx, cy, cz, r, plane, n, width, colour, list) {
    let px = null;
    for (let q = 0; q <= n; q++) {
      const a = 2 * Math.PI * q / n, c = r * Math.cos(a), s = r * Math.sin(a);
      const pt = plane === "xy" ? [cx + c, cy + s, cz] : plane === "xz" ? [cx + c, cy, cz + s] : [cx, cy + c, cz + s];
      if (px) list.add(px[0], px[1], px[2], pt[0], pt[1], pt[2], width, colour);
      px = pt;
    }
  }
  function disc(cx, cy, cz, r, plane, n, colour) {
    for (let q = 0; q < n; q++) {
      const a0 = 2 * Math.PI * q / n, a1 = 2 * Math.PI * (q + 1) / n;
      for (const [c, s] of [[0, 0], [r * Math.cos(a0), r * Math.sin(a0)], [r * Math.cos(a1), r * Math.sin(a1)]]) {
        if (plane === "xy") tris.add(cx + c, cy + s, cz, colour); else tris.add(cx + c, cy, cz + s, colour);
      }
    }
  }
  function rect(x0, y0, x1, y1, plane, z, colour) { // a filled rectangle in a view plane
    const put = (a, b) => plane === "xy" ? tris.add(a, b, z, colour) : tris.add(a, z, b, colour);
    put(x0, y0); put(x1, y0); put(x1, y1); put(x0, y0); put(x1, y1); put(x0, y1);
  }
  function dashed(ax, ay, az, bx, by, bz, dash, width, colour) {
    const len = Math.hypot(bx - ax, by - ay, bz - az), n = Math.min(400, Math.max(1, Math.floor(len / dash)));
    for (let q = 0; q < n; q += 2) {
      const f0 = q / n, f1 = Math.min(1, (q + 1) / n);
      segs.add(ax + f0 * (bx - ax), ay + f0 * (by - ay), az + f0 * (bz - az), ax + f1 * (bx - ax), ay + f1 * (by - ay), az + f1 * (bz - az), width, colour);
    }
  }

  // the 3-D view's vertical range: from its ground grid (z = 0, or, for a flock that goes
  // below 0, under its lowest flying drone shown) to above its highest, in steps `zs`
  function verticalRange(run, zs) {
    let low = Infinity, high = -Infinity;
    for (let i = 0; i < run.N; i++) {
      if (run.curStatus[i] !== 0) continue;
      const z = run.cur[3 * i + 2];
      if (z < low) low = z; if (z > high) high = z;
    }
    if (!isFinite(low)) { low = 0; high = zs; }
    const g = low >= 0 ? 0 : Math.floor(low / zs) * zs;
    return [g, Math.max(g + zs, Math.ceil(high / zs) * zs)];
  }
  function zStepOf(p) { return niceStep(Math.max(2 * p.cam.dist * Math.tan(p.cam.fov / 2), 1), 6); }
  function groundOf(run, p) { return run.D === 3 && p.kind === "orbit" ? verticalRange(run, zStepOf(p))[0] : 0; }

  // grid, arena, obstacles, the target's path and radius (into segs and tris)
  function environment(run, p) {
    const D = dpr, orbit = p.kind === "orbit", side = p.name === "side", g = groundOf(run, p);
    const zTop = run.D === 3 ? (orbit ? verticalRange(run, zStepOf(p))[1] : run.extent.hi[2]) : 0;
    const zLo = run.D === 3 ? run.extent.lo[2] : 0;
    // grid
    if (p.kind === "ortho") {
      const ticks = orthoTicks(p);
      if (state.grid) {
        const [u, v] = p.ax, s = p.cam.scale, hu = p.w / 2 / s, hv = p.h / 2 / s;
        for (const t of ticks) {
          const a = [0, 0, 0], b = [0, 0, 0];
          if (t.screen === "x") { a[u] = b[u] = t.value; a[v] = p.cam.c[v] - hv; b[v] = p.cam.c[v] + hv; } else { a[v] = b[v] = t.value; a[u] = p.cam.c[u] - hu; b[u] = p.cam.c[u] + hu; }
          segs.add(a[0], a[1], a[2], b[0], b[1], b[2], D, Math.abs(t.value) < 1e-9 ? GRID_AXIS : GRID);
        }
      }
      if (side) { // the ground
        const hu = p.w / 2 / p.cam.scale;
        segs.add(p.cam.c[0] - hu, 0, 0, p.cam.c[0] + hu, 0, 0, 1.5 * D, rgbaOf([110, 90, 60], 0.6));
      }
    } else {
      orbitGrid(run, p, g);
    }
    // arena
    const h = run.arena.size / 2, shape = run.arena.shape;
    if (shape === "square" || shape === "periodic") {
      const corners = [[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]];
      if (!side) {
        for (let q = 0; q < 4; q++) {
          const [a, b] = [corners[q], corners[q + 1]];
          if (shape === "periodic") dashed(a[0], a[1], g, b[0], b[1], g, run.arena.size / 80, 1.5 * D, WALL);
          else segs.add(a[0], a[1], g, b[0], b[1], g, 1.5 * D, WALL);
        }
        if (orbit && shape === "square") for (const [x, y] of corners.slice(0, 4)) segs.add(x, y, g, x, y, zTop, D, rgbaOf([120, 120, 120], 0.35));
      } else {
        for (const x of [-h, h]) segs.add(x, 0, zLo - 1e6, x, 0, zTop + 1e6, 1.5 * D, WALL);
      }
    } else if (shape === "circle") {
      if (!side) circle(0, 0, g, h, "xy", 96, 1.5 * D, WALL, segs);
      else for (const x of [-h, h]) segs.add(x, 0, zLo - 1e6, x, 0, zTop + 1e6, 1.5 * D, WALL);
    }
    // obstacles
    for (const ob of run.obstacles) {
      const x = ob.centre[0], y = ob.centre[1], z = ob.centre.length > 2 ? ob.centre[2] : 0, r = ob.radius;
      if (orbit) {
        if (ob.shape === "sphere") for (const pl of ["xy", "xz", "yz"]) circle(x, y, z, r, pl, 48, D, OBSTACLE_EDGE, segs);
        else {
          for (const zz of [g, zTop]) circle(x, y, zz, r, "xy", 48, D, OBSTACLE_EDGE, segs);
          for (let q = 0; q < 4; q++) { const a = q * Math.PI / 2; segs.add(x + r * Math.cos(a), y + r * Math.sin(a), g, x + r * Math.cos(a), y + r * Math.sin(a), zTop, D, OBSTACLE_EDGE); }
        }
      } else if (side && ob.shape === "cylinder") {
        rect(x - r, zLo - 1e6, x + r, zTop + 1e6, "xz", 0, OBSTACLE);
      } else {
        disc(x, side ? 0 : y, side ? z : z, r, side ? "xz" : "xy", 48, OBSTACLE);
        circle(x, side ? 0 : y, z, r, side ? "xz" : "xy", 48, D, OBSTACLE_EDGE, segs);
      }
    }
    // the mission: waypoints' path, the target's path and its radius
    const m = run.mission;
    const wp = m.waypoints.map((w) => [w[0], w[1], w.length > 2 ? w[2] : (run.D === 3 ? zLo : 0)]);
    for (let q = 1; q < wp.length; q++) dashed(...wp[q - 1], ...wp[q], Math.max(1e-3, 6 / pxPerMetre(p)), D, PATH);
    if (run.target) {
      for (let q = 1; q < run.T; q++) {
        const a = run.target[q - 1], b = run.target[q];
        segs.add(a[0], a[1], run.D === 3 ? a[2] : 0, b[0], b[1], run.D === 3 ? b[2] : 0, 1.2 * D, PATH);
      }
    }
    const here = targetNow(run);
    if (here && m.radius > 0) {
      if (side) { circle(here[0], here[1], here[2], m.radius, "xz", 96, 1.2 * D, RADIUS, segs); } else {
        circle(here[0], here[1], here[2], m.radius, "xy", 96, 1.2 * D, RADIUS, segs);
        if (!orbit) disc(here[0], here[1], here[2], m.radius, "xy", 64, RADIUS_FILL);
      }
    }
  }

  function pxPerMetre(p) {
    if (p.kind === "ortho") return p.cam.scale;
    return 0.5 * p.h / (p.cam.dist * Math.tan(p.cam.fov / 2));
  }

  // the ground grid and axes of the 3-D view (grid step from the zoom)
  function orbitGrid(run, p, g) {
    const e = run.extent, step = niceStep(Math.max(p.cam.dist * Math.tan(p.cam.fov / 2) * 2, 1), 8);
    let gs = step;
    while (Math.max(e.hi[0] - e.lo[0], e.hi[1] - e.lo[1]) / gs > 60) gs *= 2;
    const x0 = Math.floor(e.lo[0] / gs) * gs, x1 = Math.ceil(e.hi[0] / gs) * gs;
    const y0 = Math.floor(e.lo[1] / gs) * gs, y1 = Math.ceil(e.hi[1] / gs) * gs;
    const zs = zStepOf(p), z1 = verticalRange(run, zs)[1];
    const eye = p.cam.eye;
    // axes along the grid edges nearest the camera; z up the corner farthest from it
    const yEdge = Math.abs(eye[1] - y0) < Math.abs(eye[1] - y1) ? y0 : y1;
    const xEdge = Math.abs(eye[0] - x0) < Math.abs(eye[0] - x1) ? x0 : x1;
    const zx = xEdge === x0 ? x1 : x0, zy = yEdge === y0 ? y1 : y0;
    const ticks = [];
    if (state.grid) {
      for (let x = x0; x <= x1 + gs / 2; x += gs) segs.add(x, y0, g, x, y1, g, dpr, Math.abs(x) < 1e-9 ? GRID_AXIS : GRID);
      for (let y = y0; y <= y1 + gs / 2; y += gs) segs.add(x0, y, g, x1, y, g, dpr, Math.abs(y) < 1e-9 ? GRID_AXIS : GRID);
    } else {
      for (const [a, b] of [[[x0, y0], [x1, y0]], [[x1, y0], [x1, y1]], [[x1, y1], [x0, y1]], [[x0, y1], [x0, y0]]]) segs.add(a[0], a[1], g, b[0], b[1], g, dpr, GRID);
    }
    const AX = rgbaOf([40, 40, 40], 0.7);
    segs.add(x0, yEdge, g, x1, yEdge, g, 1.5 * dpr, AX);
    segs.add(xEdge, y0, g, xEdge, y1, g, 1.5 * dpr, AX);
    segs.add(zx, zy, g, zx, zy, z1, 1.5 * dpr, AX);
    const every = Math.max(1, Math.ceil(Math.max(x1 - x0, y1 - y0) / gs / 8));
    const oy = yEdge === y0 ? -gs : gs, ox = xEdge === x0 ? -gs : gs, oz = zx === x0 ? -gs : gs;
    let q = 0;
    for (let x = x0; x <= x1 + gs / 2; x += gs, q++) if (q % every === 0) ticks.push({ axis: "x", value: x, text: tickText(x, gs * every), at: [x, yEdge, g], out: [x, yEdge + oy, g] });
    q = 0;
    for (let y = y0; y <= y1 + gs / 2; y += gs, q++) if (q % every === 0) ticks.push({ axis: "y", value: y, text: tickText(y, gs * every), at: [xEdge, y, g], out: [xEdge + ox, y, g] });
    for (let z = Math.ceil(g / zs) * zs; z <= z1 + zs / 2; z += zs) {
      ticks.push({ axis: "z", value: z, text: tickText(z, zs), at: [zx, zy, z], out: [zx + oz, zy, z] });
      segs.add(zx, zy, z, zx + 0.15 * oz, zy, z, dpr, AX);
    }
    p.ticks = ticks; p.tickStep = gs;
    p.axisEnds = { x: [x1 + 0.5 * gs, yEdge + oy, g], y: [xEdge + ox, y1 + 0.5 * gs, g], z: [zx, zy, z1 + 0.06 * (z1 - g) + 0.3 * gs] };
  }

  function targetNow(run) {
    if (run.target) {
      const a = run.target[run.k], b = run.target[Math.min(run.k + 1, run.T - 1)], f = state.interpolate ? run.f : 0;
      return [0, 1, 2].map((c) => c < run.D ? a[c] + f * (b[c] - a[c]) : 0);
    }
    if (run.mission.kind === "target") { const t = run.mission.target; return [t[0], t[1], t.length > 2 ? t[2] : 0]; }
    return null;
  }

  // Lines (trails, links) go through WebGL, or, on a software WebGL (SwiftShader, as in
  // headless Chromium without a GPU, whose cost grows with each thin line's bounding box)
  // and for many links, into the page's own pixels: each line's pixels (1 device px wide)
  // counted, the counts blended as that many translucent lines would blend
  function linesAsPixels(count) {
    if (state.lines !== "auto") return state.lines === "pixels";
    return software || count > LINKS_GL_MAX;
  }

  // a count per cell of `cell` device px (Uint8ClampedArray: counts stop at 255)
  function countBuffer(p, name, cell) {
    const c = cell || 1, gw = Math.ceil(p.raster.width / c), gh = Math.ceil(p.raster.height / c);
    if (!p[name] || p[name].length !== gw * gh) p[name] = new Uint8ClampedArray(gw * gh);
    p[name].fill(0);
    p[name].cell = c; p[name].gw = gw; p[name].gh = gh;
    return p[name];
  }

  // add w to the count of every cell on the segment (x0, y0)-(x1, y1) (CSS px)
  function countLine(p, counts, x0, y0, x1, y1, w) {
    countSegment(counts, counts.gw, counts.gh, dpr / counts.cell, p.w, p.h, x0, y0, x1, y1, w);
  }

  // the same into gw x gh cells of 1 / k CSS px in a W x H CSS px panel
  function countSegment(counts, gw, gh, k, W, H, x0, y0, x1, y1, w) {
    if (!(x0 === x0 && x1 === x1)) return; // behind the camera
    if ((x0 < 0 && x1 < 0) || (x0 >= W && x1 >= W) || (y0 < 0 && y1 < 0) || (y0 >= H && y1 >= H)) return;
    x0 *= k; y0 *= k; x1 *= k; y1 *= k;
    const n = Math.max(1, Math.ceil(Math.max(Math.abs(x1 - x0), Math.abs(y1 - y0))));
    if (n > 4 * (gw + gh)) return;
    const ux = (x1 - x0) / n, uy = (y1 - y0) / n;
    let x = x0 + 0.5 * ux, y = y0 + 0.5 * uy;
    for (let t = 0; t < n; t++, x += ux, y += uy) {
      if (x < 0 || y < 0 || x >= gw || y >= gh) continue;
      counts[(y | 0) * gw + (x | 0)] += w;
    }
  }

  function trails(run, p) {
    const L = state.trail;
    p.trailImage = false; p.trailLines = [];
    if (L <= 0 || (run.k === 0 && run.f === 0)) return;
    const N = run.N, k0 = Math.max(0, run.k - L), half = run.period / 2, w = dpr;
    const recs = [];
    for (let k = k0; k <= run.k; k++) recs.push(record(run, k).pos);
    recs.push(run.cur);
    const near = (i) => p.sx[i] > -200 && p.sx[i] < p.w + 200 && p.sy[i] > -200 && p.sy[i] < p.h + 200;
    if (linesAsPixels(0)) { // their ends on screen, for rasterLayer
      // each record's points on screen kept while the view stays (the last: the drones now)
      const view = [p.w, p.h, Array.prototype.join.call(p.mvp, ",")].join("|");
      if (p.trailView !== view) { p.trailView = view; p.trailPts = new Map(); }
      const ptsOf = (k) => {
        let pts = p.trailPts.get(k);
        if (pts) return pts;
        const pos = recs[k - k0], m = p.mvp;
        pts = new Float32Array(2 * N);
        for (let i = 0; i < N; i++) {
          const s = projectPoint(m, p.w, p.h, pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
          pts[2 * i] = s ? s[0] : NaN; pts[2 * i + 1] = s ? s[1] : NaN;
        }
        p.trailPts.set(k, pts);
        if (p.trailPts.size > L + 3) p.trailPts.delete(p.trailPts.keys().next().value);
        return pts;
      };
      const size = 4 * N * (recs.length - 1);
      if (!p.trailBuf || p.trailBuf.length < size) p.trailBuf = new Float32Array(size);
      const out = p.trailBuf;
      let n = 0;
      for (let q = 1; q < recs.length; q++) {
        const a = ptsOf(k0 + q - 1), last = q === recs.length - 1, b = last ? null : ptsOf(k0 + q);
        const pa = recs[q - 1], pb = recs[q];
        for (let i = 0; i < N; i++) {
          if (run.curStatus[i] !== 0 || !near(i)) continue;
          if (half > 0 && (Math.abs(pb[3 * i] - pa[3 * i]) > half || Math.abs(pb[3 * i + 1] - pa[3 * i + 1]) > half)) continue;
          out[n++] = a[2 * i]; out[n++] = a[2 * i + 1];
          out[n++] = last ? p.sx[i] : b[2 * i]; out[n++] = last ? p.sy[i] : b[2 * i + 1];
        }
      }
      p.trailLines = out.subarray(0, n);
      return;
    }
    for (let q = 1; q < recs.length; q++) {
      const a = recs[q - 1], b = recs[q], alpha = 0.1 + 0.3 * q / recs.length, col = rgbaOf(TRAIL_RGB, alpha);
      for (let i = 0; i < N; i++) {
        if (run.curStatus[i] !== 0 || !near(i)) continue;
        const ax = a[3 * i], ay = a[3 * i + 1], az = a[3 * i + 2], bx = b[3 * i], by = b[3 * i + 1], bz = b[3 * i + 2];
        if (half > 0 && (Math.abs(bx - ax) > half || Math.abs(by - ay) > half)) continue;
        segs.add(ax, ay, az, bx, by, bz, w, col);
      }
    }
  }

  // the counts c ({ k, view, counts, visible, total }) of a record's links become the panel's
  function showCounts(p, c, cell, worker) {
    const gw = Math.ceil(p.raster.width / cell), gh = Math.ceil(p.raster.height / cell);
    p.linkCounts = Object.assign(c.counts, { cell, gw, gh });
    p.linkKey = c.k + "|" + c.view; // rasterLayer draws them again when it changes
    p.linkShown = { k: c.k, view: c.view, cell, info: { total: c.total, visible: c.visible, pixels: true, worker } };
  }

  // the links shown (disk graph or delivered, at the record nearest the time shown), drawn
  // between the drones' positions on screen
  function links(run, p) {
    p.linkInfo = null; p.linkImage = false; p.linkLines = [];
    if (state.links === "off") return;
    const k = run.kNear, shown = p.linkShown;
    if (state.playing && shown && shown.view === linkView(p, shown.cell)) {
      // very many links as pixels while playing, the view unchanged: the worker counts
      // each record's links; until it has counted this one, the last ones counted stay
      const a = p.linkAhead;
      if (shown.k !== k && a && a.view === shown.view && a.k === k) {
        if (a.total <= LINKS_CACHED) { p.linkShown = null; return links(run, p); } // few enough: drawn as lines
        showCounts(p, a, shown.cell, true);
      }
      if (p.linkShown.k !== k) countAhead(run, p, k, shown.cell);
      else countAhead(run, p, k + 1, shown.cell);
      p.linkInfo = p.linkShown.info; p.linkImage = true;
      return;
    }
    const L = linksAt(run, k), pairs = L.pairs, weight = L.weight, cur = run.cur, P = run.period;
    const pixels = linesAsPixels(pairs.length / 2);
    if (pixels && pairs.length / 2 > LINKS_CACHED) {
      // very many links as pixels: counted once per record and view (between the drones'
      // positions at the record; at most a record's motion from where they are drawn);
      // above LINKS_COARSE per 2 x 2 device px
      const cell = pairs.length / 2 > LINKS_COARSE ? 2 : 1, view = linkView(p, cell), a = p.linkAhead;
      if (shown && shown.k === k && shown.view === view) { /* counted already */ }
      else if (a && a.view === view && a.k === k) showCounts(p, a, cell, true);
      else {
        const gw = Math.ceil(p.raster.width / cell), gh = Math.ceil(p.raster.height / cell);
        const c = countLinks(pairs, weight, record(run, k).pos, p.mvp, p.w, p.h, dpr, cell, gw, gh, P);
        showCounts(p, { k, view, counts: c.counts, visible: c.visible, total: pairs.length / 2 }, cell, false);
      }
      if (state.playing) countAhead(run, p, k + 1, cell);
      p.linkInfo = p.linkShown.info; p.linkImage = true;
      return;
    }
    p.linkShown = null;
    if (state.links === "range" && state.playing) prefetchPairs(run, run.kNear + 1);
    const sx = p.sx, sy = p.sy, W = p.w, H = p.h;
    const on = (i) => sx[i] >= 0 && sx[i] < W && sy[i] >= 0 && sy[i] < H;
    let visible = 0;
    for (let q = 0; q < pairs.length; q += 2) if (on(pairs[q]) || on(pairs[q + 1])) visible++;
    p.linkInfo = { total: pairs.length / 2, visible, pixels, worker: !!L.worker };
    for (let q = 0; q < pairs.length; q += 2) {
      const i = pairs[q], j = pairs[q + 1];
      if (!on(i) && !on(j)) continue;
      let dx = cur[3 * j] - cur[3 * i], dy = cur[3 * j + 1] - cur[3 * i + 1];
      if (P > 0) { dx -= P * Math.round(dx / P); dy -= P * Math.round(dy / P); }
      if (!pixels) {
        linkSegs.add(cur[3 * i], cur[3 * i + 1], cur[3 * i + 2], cur[3 * i] + dx, cur[3 * i + 1] + dy, cur[3 * j + 2], dpr,
          LINK_COLS[weight ? weight[q >> 1] : 2]);
      } else { // a Canvas 2D path, to the partner's nearest image across a periodic box's edge
        let x1 = sx[j], y1 = sy[j];
        if (P > 0 && (Math.abs(cur[3 * j] - cur[3 * i]) > P / 2 || Math.abs(cur[3 * j + 1] - cur[3 * i + 1]) > P / 2)) {
          const e = project(p, cur[3 * i] + dx, cur[3 * i + 1] + dy, cur[3 * j + 2]);
          if (!e) continue;
          [x1, y1] = e;
        }
        p.linkLines.push(sx[i], sy[i], x1, y1, weight ? weight[q >> 1] : 2);
      }
    }
  }

  function droneSize(spacing) { return Math.min(11, Math.max(6, 0.75 * spacing)); }

  function drones(run, p) {
    const N = run.N, cur = run.cur, sx = p.sx, sy = p.sy, W = p.w, H = p.h;
    const gap = p.spacing, most = software ? ARROWS_MAX_SOFTWARE : ARROWS_MAX;
    const density = state.drawing === "density" || (state.drawing === "auto" && (gap < DENSITY_SPACING || p.visible > most));
    p.shown = density ? "density" : "arrows";
    const size = droneSize(gap) * dpr, m = 12;
    if (!density) {
      const cv = velocities(run);
      for (let i = 0; i < N; i++) {
        if (run.curStatus[i] !== 0 || !(sx[i] > -m && sx[i] < W + m && sy[i] > -m && sy[i] < H + m)) continue;
        arrows.add(cur[3 * i], cur[3 * i + 1], cur[3 * i + 2], cv[3 * i], cv[3 * i + 1], cv[3 * i + 2], size, run.rgba[i]);
      }
    } else {
      densityCells(run, p);
    }
    if (run.hasOff) {
      const pal = STATUS_RGB.map((c) => rgbaOf(c));
      for (let i = 0; i < N; i++) {
        const s = run.curStatus[i];
        if (s === 0 || !(sx[i] > -m && sx[i] < W + m && sy[i] > -m && sy[i] < H + m)) continue;
        crosses.add(cur[3 * i], cur[3 * i + 1], cur[3 * i + 2], 0, 0, 0, Math.max(7, 0.8 * size / dpr) * dpr, pal[s]);
      }
    }
  }

  // the flying drones binned into cells of DENSITY_CELL device px, two words per cell (the
  // count + 65536 x the summed green, and the summed red + 65536 x the summed blue; a cell
  // takes the colours of its first 256 drones), drawn by densityLayer; only the rows of cells
  // between the flying drones' box on screen now and last frame are cleared and drawn (rows
  // [d.r0, d.r1): last frame's box; d.drawn: the rows to draw now)
  function densityCells(run, p) {
    const c = DENSITY_CELL, gw = Math.ceil(p.raster.width / c), gh = Math.ceil(p.raster.height / c), n = gw * gh;
    if (!p.dens || p.dens.n !== n) p.dens = { n, gw, gh, acc: new Uint32Array(2 * n), r0: 0, r1: gh };
    const d = p.dens, acc = d.acc, rgba = run.rgba, k = dpr / c, status = run.curStatus;
    const b = p.box, lo = Math.max(0, Math.min(gh, Math.floor(b[2] * k))), hi = Math.max(0, Math.min(gh, Math.floor(b[3] * k) + 1));
    const r0 = Math.min(lo, d.r0), r1 = Math.max(hi, d.r1);
    acc.fill(0, 2 * r0 * gw, 2 * r1 * gw);
    d.drawn = [r0, r1]; d.r0 = lo < hi ? lo : gh; d.r1 = lo < hi ? hi : 0;
    const sx = p.sx, sy = p.sy;
    for (let i = 0, N = run.N; i < N; i++) {
      if (status[i] !== 0) continue;
      const x = sx[i] * k, y = sy[i] * k;
      if (!(x >= 0 && x < gw && y >= 0 && y < gh)) continue;
      const o = 2 * ((y | 0) * gw + (x | 0)), col = rgba[i];
      if ((acc[o] & 0xffff) >= 256) continue;
      acc[o] += 1 + ((col & 0xff00) << 8);
      acc[o + 1] += col & 0xff00ff;
    }
  }

  // lines over white: one colour per count, as that many translucent lines blend
  const overWhite = (rgb, alpha) => Uint32Array.from({ length: 256 }, (_, n) => {
    const a = 1 - (1 - alpha) ** n;
    return SkyGL.rgba(rgb.map((v) => Math.round(255 * (1 - a) + v * a)));
  });
  const LINK_OVER_WHITE = overWhite(LINK_RGB, LINK_ALPHA), TRAIL_OVER_WHITE = overWhite(TRAIL_RGB, TRAIL_ALPHA);

  // the page's own pixels of a panel, under the WebGL canvas: white, and the trails and links
  // when WebGL does not draw them (as Canvas 2D paths, or as the counts of their pixels when
  // very many or under the density)
  function rasterLayer(run, p) {
    const ctx = p.rctx, W = p.raster.width, H = p.raster.height, density = p.shown === "density";
    densityLayer(p, density);
    const trailLines = p.trailLines || [], linkLines = p.linkLines || [];
    if (!p.linkImage) {
      p.rasterKey = null;
      if (!trailLines.length && !linkLines.length) {
        if (p.rasterUsed) { ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, W, H); p.rasterUsed = false; }
        return;
      }
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, p.w, p.h);
      ctx.lineWidth = 1;
      strokeLines(ctx, trailLines, 4, css(TRAIL_RGB, TRAIL_ALPHA));
      for (const w of [1, 2]) strokeLines(ctx, linkLines, 5, css(LINK_RGB, 1 - (1 - LINK_ALPHA) ** w), w);
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      p.rasterUsed = true;
      return;
    }
    // very many links: their counts, with the trails counted too; the same counts as drawn
    // last frame (same record and view, no trails) need no drawing
    p.trailImage = trailLines.length > 0;
    if (!p.trailImage && p.linkKey && p.rasterKey === p.linkKey) return;
    p.rasterKey = p.trailImage ? null : p.linkKey;
    if (p.trailImage) {
      const counts = countBuffer(p, "trailCounts");
      for (let q = 0; q < trailLines.length; q += 4) countLine(p, counts, trailLines[q], trailLines[q + 1], trailLines[q + 2], trailLines[q + 3], 1);
    }
    if (!p.img || p.img.width !== W || p.img.height !== H) { p.img = ctx.createImageData(W, H); p.img32 = new Uint32Array(p.img.data.buffer); }
    const img = p.img32;
    if (p.trailImage) {
      const counts = p.trailCounts;
      for (let o = 0; o < img.length; o++) img[o] = TRAIL_OVER_WHITE[counts[o]];
    } else img.fill(0xffffffff);
    // each link as opaque as LINK_ALPHA, or less where very many cross, so that the mean
    // crossed pixel is at most LINK_DENSE opaque (the drones stay visible under them)
    const counts = p.linkCounts, cell = counts.cell, gw = counts.gw;
    let crossed = 0, total = 0;
    for (let o = 0; o < counts.length; o++) if (counts[o]) { crossed++; total += counts[o]; }
    const mean = crossed ? total / crossed : 1, alpha = Math.min(LINK_ALPHA, 1 - (1 - LINK_DENSE) ** (1 / mean));
    p.linkAlpha = alpha;
    const lut = alpha === LINK_ALPHA ? LINK_OVER_WHITE : overWhite(LINK_RGB, alpha);
    const over = p.trailImage ? Float32Array.from({ length: 256 }, (_, c) => 1 - (1 - alpha) ** c) : null;
    for (let y = 0, o = 0; y < H; y++) {
      const row = Math.floor(y / cell) * gw;
      for (let x = 0; x < W; x++, o++) {
        const c = counts[row + (cell === 1 ? x : x >> 1)];
        if (!c) continue;
        img[o] = over ? blend(img[o], LINK_RGB, over[c]) : lut[c];
      }
    }
    ctx.putImageData(p.img, 0, 0);
    p.rasterUsed = true;
  }

  // the density's cells in a canvas of one pixel per cell, which the browser scales up
  // (nearest neighbour): each cell's mean colour, as opaque as that many half-transparent
  // dots on top of each other
  function densityLayer(p, on) {
    const c = p.dcanvas;
    if (!on) { if (!c.hidden) c.hidden = true; return; }
    const d = p.dens;
    if (c.width !== d.gw || c.height !== d.gh) {
      c.width = d.gw; c.height = d.gh;
      c.style.width = d.gw * DENSITY_CELL / dpr + "px"; c.style.height = d.gh * DENSITY_CELL / dpr + "px";
      p.dimg = p.dctx.createImageData(d.gw, d.gh); p.dimg32 = new Uint32Array(p.dimg.data.buffer);
    }
    const img = p.dimg32, acc = d.acc, [r0, r1] = d.drawn;
    for (let q = r0 * d.gw, end = r1 * d.gw; q < end; q++) {
      const a = acc[2 * q], m = a & 0xffff;
      if (m === 0) { img[q] = 0; continue; }
      const f = 1 / m, rb = acc[2 * q + 1];
      img[q] = (DENSITY_ALPHA[m] | (((rb >>> 16) * f) << 16) | (((a >>> 16) * f) << 8) | ((rb & 0xffff) * f)) >>> 0;
    }
    if (r1 > r0) p.dctx.putImageData(p.dimg, 0, 0, 0, r0, d.gw, r1 - r0);
    c.hidden = false;
  }

  // segments (x0, y0, x1, y1[, w] per `stride` numbers, CSS px) as stroked paths; with `w`,
  // only those of that weight
  function strokeLines(ctx, list, stride, colour, w) {
    ctx.strokeStyle = colour;
    ctx.beginPath();
    let n = 0;
    for (let q = 0; q < list.length; q += stride) {
      if (w !== undefined && list[q + 4] !== w) continue;
      if (!(list[q] === list[q] && list[q + 2] === list[q + 2])) continue; // behind the camera
      ctx.moveTo(list[q], list[q + 1]);
      ctx.lineTo(list[q + 2], list[q + 3]);
      if (++n % 256 === 0) { ctx.stroke(); ctx.beginPath(); } // long paths cost more than in proportion
    }
    ctx.stroke();
  }

  // a pixel (uint32 RGBA) with the colour rgb (0-255) of opacity a over it
  function blend(v, rgb, a) {
    const k = 1 - a;
    return ((255 << 24) | ((((v >>> 16) & 255) * k + rgb[2] * a) << 16) | ((((v >>> 8) & 255) * k + rgb[1] * a) << 8) |
      ((v & 255) * k + rgb[0] * a)) >>> 0;
  }

  function drawPanel(run, p) {
    const layer = p.layer;
    if (!p.cam) fitPanel(run, p, run.extent);
    if (state.follow) {
      const c = centroid(run);
      if (c) { if (p.kind === "ortho") p.cam.c = c; else p.cam.target = c; }
    }
    setMatrix(p);
    let t0 = performance.now();
    const lap = (name) => { const t = performance.now(); stage[name] = (stage[name] || 0) + t - t0; t0 = t; };
    projectAll(run, p);
    lap("project");
    segs.clear(); linkSegs.clear(); tris.clear(); arrows.clear(); crosses.clear();
    stars.clear(); squares.clear(); rings.clear();
    environment(run, p);
    trails(run, p);
    lap("environment, trails");
    links(run, p);
    lap("links");
    drones(run, p);
    lap("drones");
    rasterLayer(run, p);
    lap("pixel layer");
    if (layer) {
      // the environment and trails, the links, the drones
      layer.begin(false);
      layer.triangles(tris, p.mvp);
      layer.segments(segs, p.mvp);
      layer.segments(linkSegs, p.mvp);
      layer.depth(p.kind === "orbit");
      layer.glyphs(arrows, p.mvp, p.vscale);
      layer.glyphs(crosses, p.mvp, p.vscale);
      layer.depth(false);
      marks(run, p);
      for (const b of [squares, stars, rings]) layer.glyphs(b, p.mvp, p.vscale);
    }
    lap("webgl calls");
    overlay(run, p);
  }

  // the target now, the waypoints and the drone under the pointer
  function marks(run, p) {
    for (const w of run.mission.waypoints) squares.add(w[0], w[1], w.length > 2 ? w[2] : 0, 0, 0, 0, 7 * dpr, rgbaOf(TARGET_RGB));
    const here = targetNow(run);
    if (here) stars.add(here[0], here[1], here[2], 0, 0, 0, 18 * dpr, rgbaOf(TARGET_RGB));
    if (state.hover && state.hover.run === run.index) {
      const i = state.hover.agent;
      rings.add(run.cur[3 * i], run.cur[3 * i + 1], run.cur[3 * i + 2], 0, 0, 0, 20 * dpr, rgbaOf([0, 0, 0]));
    }
  }

  function centroid(run) {
    const c = [0, 0, 0];
    let n = 0;
    for (let i = 0; i < run.N; i++) {
      if (run.curStatus[i] !== 0) continue;
      n++;
      for (let a = 0; a < 3; a++) c[a] += run.cur[3 * i + a];
    }
    return n ? c.map((v) => v / n) : null;
  }

  // ---- the labels over a panel: a canvas redrawn only when they change (a canvas changed
  // every frame costs the browser's compositor as much as the drawing), and text in the DOM
  function overlay(run, p) {
    const notes = [];
    if (p.shown === "density") notes.push("density of flying drones (" + p.spacing.toFixed(1) + " px apart: zoom in for arrows)");
    if (p.linkInfo && p.linkImage) {
      notes.push(p.linkInfo.visible.toLocaleString("en") + " links on screen, drawn as pixels" +
        (p.linkAlpha < LINK_ALPHA - 1e-6 ? " (each " + Math.round(100 * p.linkAlpha) + " % opaque: many cross)" : ""));
    }
    const title = p.title + "   t = " + state.t.toFixed(1) + " s (record " + run.k + ")";
    if (p.label.textContent !== title) p.label.textContent = title;
    const noteText = notes.join("\n");
    if (p.notes.textContent !== noteText) p.notes.textContent = noteText;
    const ended = state.t > run.end + 1e-9;
    if (p.ended.hidden === ended) { p.ended.hidden = !ended; p.ended.textContent = "ended at t = " + run.end.toFixed(1) + " s"; }
    const key = Array.prototype.join.call(p.mvp, ",") + "|" + p.w + "x" + p.h + "|" + state.grid + "|" + (p.error || "");
    if (key === p.overlayKey) return;
    p.overlayKey = key;
    const ctx = p.octx, W = p.w, H = p.h;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, W, H);
    ctx.font = "11px system-ui, sans-serif";
    ctx.textBaseline = "middle";
    if (p.error) { ctx.fillStyle = "#a00"; ctx.fillText(p.error, 10, 50); return; }
    ctx.fillStyle = "#555"; ctx.strokeStyle = "#555"; ctx.lineWidth = 1;
    if (p.kind === "ortho") {
      ctx.textAlign = "center";
      for (const t of p.ticks) {
        if (t.screen !== "x" || t.px < 24 || t.px > W - 10) continue;
        ctx.beginPath(); ctx.moveTo(t.px, H); ctx.lineTo(t.px, H - 5); ctx.stroke();
        ctx.fillText(t.text, t.px, H - 11);
      }
      ctx.textAlign = "left";
      ctx.textBaseline = "bottom"; // each y label just above its tick (beside it, the tick reads as a minus sign)
      for (const t of p.ticks) {
        if (t.screen !== "y" || t.px < 44 || t.px > H - 24) continue;
        ctx.beginPath(); ctx.moveTo(0, t.px); ctx.lineTo(5, t.px); ctx.stroke();
        ctx.fillText(t.text, 2, t.px - 1);
      }
      ctx.textBaseline = "middle";
      ctx.font = "600 11px system-ui, sans-serif";
      ctx.textAlign = "right";
      ctx.fillText("xyz"[p.ax[0]] + " (m)", W - 6, H - 24);
      ctx.textAlign = "left";
      ctx.fillText("xyz"[p.ax[1]] + " (m)", 7, 34);
    } else {
      ctx.textAlign = "center";
      for (const t of p.ticks) {
        const q = project(p, ...t.at), o = project(p, ...t.out);
        if (!q || !o || q[0] < 14 || q[0] > W - 14 || q[1] < 34 || q[1] > H - 8) continue;
        const dx = o[0] - q[0], dy = o[1] - q[1], l = Math.hypot(dx, dy) || 1;
        ctx.fillText(t.text, q[0] + dx / l * 16, q[1] + dy / l * 10);
      }
      ctx.font = "600 12px system-ui, sans-serif";
      for (const [axis, at] of Object.entries(p.axisEnds || {})) {
        const q = project(p, ...at);
        if (q && q[0] > 12 && q[0] < W - 12 && q[1] > 34 && q[1] < H - 8) ctx.fillText(axis + " (m)", q[0], q[1]);
      }
    }
  }

  // ---- time series ------------------------------------------------------------------------------------
  const aside = document.getElementById("side");
  const seriesCanvas = document.getElementById("series");
  const SERIES_LEFT = 46, SERIES_RIGHT = 10, SERIES_TOP = 17, SERIES_BOTTOM = 6, AXIS_H = 18;
  const seriesKeys = [];
  for (const run of runs) for (const s of run.series) if (!seriesKeys.includes(s.key)) seriesKeys.push(s.key);
  let seriesRows = [];
  // what moves with the clock is in the DOM over the static canvas: the cursor, its time,
  // the values and a dot on each line
  const seriesDom = (() => {
    const box = seriesCanvas.parentElement, make = (cls) => { const e = document.createElement("div"); e.className = cls; box.appendChild(e); return e; };
    return { box, make, cursor: make("cursor"), time: make("cursor-time"), rows: [] };
  })();

  // one row per series: its range, ticks and number format (the same for every number shown)
  function seriesMeta() {
    return seriesKeys.map((key) => {
      let lo = Infinity, hi = -Infinity, meta = null;
      for (const run of runs) {
        const s = run.series.find((q) => q.key === key);
        if (!s) continue;
        meta = meta || s;
        for (const v of s.values) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
      }
      const fixed = meta.range || [null, null], integer = !!meta.integer;
      if (!isFinite(lo)) { lo = 0; hi = 1; }
      if (fixed[0] !== null && fixed[0] !== undefined) lo = Math.min(lo, fixed[0]);
      if (fixed[1] !== null && fixed[1] !== undefined) hi = Math.max(hi, fixed[1]);
      if (hi - lo < 1e-12) { lo = Math.min(lo, 0); hi = Math.max(hi, 0); if (hi - lo < 1e-12) hi = lo + 1; }
      const step = integer ? Math.max(1, niceStep(hi - lo, 3)) : niceStep(hi - lo, 3);
      const free = (v) => v === null || v === undefined;
      if (free(fixed[1])) hi = Math.ceil(hi / step - 1e-9) * step;
      if (free(fixed[0])) lo = Math.floor(lo / step + 1e-9) * step;
      const ticks = [];
      for (let v = Math.ceil(lo / step - 1e-9) * step; v <= hi + step * 1e-6; v += step) ticks.push(v);
      const d = integer ? 0 : decimals(step) + 1;
      const format = (v) => v === null || !isFinite(v) ? "\u2013" : Math.abs(v) >= 1e4 ? Math.round(v).toLocaleString("en")
        : (Math.abs(v) < 0.5 * 10 ** -d ? 0 : v).toFixed(d); // no "-0.0"
      return { key, meta, lo, hi, step, ticks, format, tickFormat: (v) => integer || decimals(step) === 0 ? tickText(v, step) : v.toFixed(decimals(step)) };
    });
  }
  const seriesInfo = seriesMeta();

  function layoutSeries() {
    const panel = seriesCanvas.parentElement;
    const w = Math.max(200, panel.clientWidth), h = Math.max(120, panel.clientHeight);
    seriesCanvas.style.width = w + "px"; seriesCanvas.style.height = h + "px";
    seriesCanvas.width = Math.round(w * dpr); seriesCanvas.height = Math.round(h * dpr);
    seriesCanvas.cssW = w; seriesCanvas.cssH = h;
    const rowH = seriesKeys.length ? (h - AXIS_H) / seriesKeys.length : 0;
    for (const row of seriesRows) { row.values.remove(); for (const el of row.dom) if (el) el.dot.remove(); }
    seriesRows = seriesInfo.map((s, r) => Object.assign({}, s, { y0: r * rowH + SERIES_TOP, y1: (r + 1) * rowH - SERIES_BOTTOM }));
    for (const row of seriesRows) { // the values at the cursor, right-aligned in the row's title line
      row.values = seriesDom.make("series-values");
      row.values.style.top = row.y0 - 16 + "px"; row.values.style.right = SERIES_RIGHT + "px";
      row.dom = runs.map((run) => {
        if (!run.series.some((q) => q.key === row.key)) return null;
        const value = document.createElement("span"), dot = seriesDom.make("series-dot");
        row.values.appendChild(value);
        value.style.color = dot.style.background = RUN_COLOURS[run.index];
        return { value, dot };
      });
    }
    seriesDom.cursor.style.top = SERIES_TOP - 4 + "px"; seriesDom.cursor.style.height = h - AXIS_H - SERIES_TOP + 4 + "px";
    seriesDom.time.style.top = h - AXIS_H + 1 + "px";
    drawSeriesBackground();
  }
  const sx0 = () => SERIES_LEFT, sx1 = () => seriesCanvas.cssW - SERIES_RIGHT;
  const tx = (t) => sx0() + (t - tMin) / tSpan * (sx1() - sx0());
  const timeStep = () => niceStep(tSpan, Math.max(2, Math.floor((sx1() - sx0()) / 50)));

  function drawSeriesBackground() {
    if (!seriesKeys.length) { seriesCanvas.parentElement.hidden = true; return; }
    const w = seriesCanvas.cssW, h = seriesCanvas.cssH, ctx = seriesCanvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
    ctx.font = "11px system-ui, sans-serif";
    ctx.textBaseline = "middle";
    const ts = timeStep(), tticks = [];
    for (let t = Math.ceil(tMin / ts - 1e-9) * ts; t <= tMax + ts * 1e-6; t += ts) tticks.push(t);
    for (const row of seriesRows) {
      const Y = (v) => row.y1 - (v - row.lo) / (row.hi - row.lo) * (row.y1 - row.y0);
      row.Y = Y;
      ctx.strokeStyle = "#eee"; ctx.lineWidth = 1;
      ctx.beginPath();
      for (const t of tticks) { ctx.moveTo(Math.round(tx(t)) + 0.5, row.y0); ctx.lineTo(Math.round(tx(t)) + 0.5, row.y1); }
      for (const v of row.ticks) { ctx.moveTo(sx0(), Math.round(Y(v)) + 0.5); ctx.lineTo(sx1(), Math.round(Y(v)) + 0.5); }
      ctx.stroke();
      ctx.strokeStyle = "#ccc"; ctx.strokeRect(sx0() + 0.5, row.y0 + 0.5, sx1() - sx0(), row.y1 - row.y0);
      ctx.fillStyle = "#888"; ctx.textAlign = "right";
      for (const v of row.ticks) ctx.fillText(row.tickFormat(v), sx0() - 4, Y(v));
      ctx.fillStyle = "#333"; ctx.textAlign = "left";
      ctx.font = "600 11px system-ui, sans-serif";
      ctx.fillText(row.meta.label + (row.meta.units ? " (" + row.meta.units + ")" : ""), sx0(), row.y0 - 8);
      ctx.font = "11px system-ui, sans-serif";
      for (const run of runs) {
        const s = run.series.find((q) => q.key === row.key);
        if (!s) continue;
        ctx.strokeStyle = RUN_COLOURS[run.index]; ctx.lineWidth = 1.3;
        ctx.beginPath();
        let pen = false;
        s.values.forEach((v, k) => {
          if (v === null) { pen = false; return; }
          const x = tx(run.time[k]), y = Y(v);
          if (s.interval && k > 0) { // a value over the interval that ends at this record
            const x0 = tx(run.time[k - 1]);
            if (pen) ctx.lineTo(x0, y); else ctx.moveTo(x0, y);
            ctx.lineTo(x, y);
          } else if (pen) ctx.lineTo(x, y); else ctx.moveTo(x, y);
          pen = true;
        });
        ctx.stroke();
        if (run.end < tMax - 1e-9) { // a run that ended earlier
          ctx.setLineDash([3, 3]); ctx.strokeStyle = RUN_COLOURS[run.index];
          ctx.beginPath(); ctx.moveTo(tx(run.end) + 0.5, row.y0); ctx.lineTo(tx(run.end) + 0.5, row.y1); ctx.stroke();
          ctx.setLineDash([]);
        }
      }
    }
    ctx.fillStyle = "#666"; ctx.textAlign = "center";
    const yAxis = h - AXIS_H / 2;
    seriesTimeTicks = tticks.map((t) => ({ value: t, text: tickText(t, ts) + (t === tticks[tticks.length - 1] ? "" : ""), px: tx(t) }));
    for (const t of seriesTimeTicks) { // the last label kept inside
      const right = t.px + ctx.measureText(t.text).width / 2 > w - 2;
      ctx.textAlign = right ? "right" : "center";
      ctx.fillText(t.text, right ? w - 2 : t.px, yAxis);
    }
    ctx.textAlign = "right";
    ctx.fillText("t (s)", sx0() - 10, yAxis);
  }
  let seriesTimeTicks = [];

  // the value of a series at time t: a snapshot series at the record shown, an interval one
  // over the interval that contains t (the first interval at the first record)
  function seriesValue(run, s, t) {
    if (!s.interval) return [s.values[run.kNear], null];
    const time = run.time;
    let k = 1;
    while (k < run.T - 1 && time[k] < t - 1e-9) k++;
    if (t > run.end + 1e-9 || run.T < 2) return [null, null];
    return [s.values[k], [time[k - 1], time[k]]];
  }

  function drawSeries() {
    if (!seriesKeys.length || !seriesCanvas.width) return;
    const x = tx(state.t), box = seriesDom, w = seriesCanvas.cssW;
    box.cursor.style.left = Math.round(x) + "px";
    for (const row of seriesRows) {
      for (const run of runs) {
        const s = run.series.find((q) => q.key === row.key), el = row.dom[run.index];
        if (!s || !el) continue;
        const [v, span] = seriesValue(run, s, state.t);
        let text = row.format(v);
        if (span) text += " over " + span[0].toFixed(span[0] % 1 ? 1 : 0) + "\u2013" + span[1].toFixed(span[1] % 1 ? 1 : 0) + " s";
        if (el.value.textContent !== text) el.value.textContent = text;
        const ok = v !== null && isFinite(v);
        el.dot.hidden = !ok;
        if (ok) { el.dot.style.left = x - 3 + "px"; el.dot.style.top = row.Y(Math.min(row.hi, Math.max(row.lo, v))) - 3 + "px"; }
      }
    }
    const text = "t = " + state.t.toFixed(1) + " s";
    if (box.time.textContent !== text) box.time.textContent = text;
    // centred on the cursor, kept inside at the ends (no layout read: it would cost a reflow)
    box.time.style.left = Math.round(x) + "px";
    box.time.style.transform = x < 40 ? "translateX(-" + Math.round(x) + "px)" : x > w - 40 ? "translateX(calc(-100% + " + Math.round(w - x) + "px))" : "translateX(-50%)";
  }

  function tAt(event) {
    const rect = seriesCanvas.getBoundingClientRect();
    return tMin + (event.clientX - rect.left - sx0()) / (sx1() - sx0()) * tSpan;
  }

  // ---- the render loop -----------------------------------------------------------------------------
  const slider = document.getElementById("slider");
  const clock = document.getElementById("clock");
  const playButton = document.getElementById("play");
  const live = document.getElementById("legend-now");

  const stage = {}; // ms spent per stage of the frames drawn since measure() began

  function render() {
    const start = performance.now();
    for (const run of runs) {
      fillFrame(run, state.t);
      stage.frame = (stage.frame || 0) + performance.now() - start;
      for (const p of run.panels) drawPanel(run, p);
    }
    const t1 = performance.now();
    drawSeries();
    stage["labels, series"] = (stage["labels, series"] || 0) + performance.now() - t1;
    slider.value = state.t;
    clock.textContent = "t = " + state.t.toFixed(1) + " s / " + tMax.toFixed(0) + " s";
    legendNow();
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
    const next = direction > 0 ? times.find((v) => v > state.t + eps) : [...times].reverse().find((v) => v < state.t - eps);
    if (next !== undefined) setTime(next);
  }

  // ---- pointer: zoom, pan, orbit, hover -------------------------------------------------------------
  function attachPointer(run, p) {
    const c = p.overlay;
    let drag = null;
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      if (!p.cam) return;
      const rect = c.getBoundingClientRect(), mx = e.clientX - rect.left, my = e.clientY - rect.top;
      const k = Math.exp(-e.deltaY * 0.0015);
      if (p.kind === "ortho") {
        const cam = p.cam, s = cam.scale, [u, v] = p.ax;
        const wu = cam.c[u] + (mx - p.w / 2) / s, wv = cam.c[v] - (my - p.h / 2) / s;
        cam.scale = s * k;
        cam.c[u] = wu - (mx - p.w / 2) / cam.scale;
        cam.c[v] = wv + (my - p.h / 2) / cam.scale;
      } else p.cam.dist /= k;
      state.dirty = true;
    }, { passive: false });
    c.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button !== 0 || p.kind === "ortho" }; c.classList.add("dragging"); e.preventDefault(); });
    c.addEventListener("contextmenu", (e) => e.preventDefault());
    window.addEventListener("mouseup", () => { drag = null; c.classList.remove("dragging"); });
    c.addEventListener("mousemove", (e) => {
      if (drag && p.cam) {
        const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
        drag.x = e.clientX; drag.y = e.clientY;
        if (p.kind === "ortho") {
          const [u, v] = p.ax;
          p.cam.c[u] -= dx / p.cam.scale; p.cam.c[v] += dy / p.cam.scale;
          document.getElementById("follow").checked = state.follow = false;
        } else if (drag.pan) {
          const cam = p.cam, k = 2 * cam.dist * Math.tan(cam.fov / 2) / p.h;
          const right = [-Math.sin(cam.yaw), Math.cos(cam.yaw), 0];
          const up = [-Math.sin(cam.pitch) * Math.cos(cam.yaw), -Math.sin(cam.pitch) * Math.sin(cam.yaw), Math.cos(cam.pitch)];
          for (let a = 0; a < 3; a++) cam.target[a] += (-dx * right[a] + dy * up[a]) * k;
          document.getElementById("follow").checked = state.follow = false;
        } else {
          p.cam.yaw -= dx * 0.008;
          p.cam.pitch = Math.min(1.55, Math.max(-0.2, p.cam.pitch + dy * 0.008));
        }
        state.dirty = true;
        return;
      }
      hover(run, p, e);
    });
    c.addEventListener("mouseleave", () => { tooltip.hidden = true; state.hover = null; state.dirty = true; });
  }

  function neighbours(run, i) {
    const N = run.N, pos = record(run, run.kNear).pos, r2 = run.comms_range ** 2, P = run.period;
    const status = run.status.subarray(run.kNear * N, (run.kNear + 1) * N);
    let n = 0;
    for (let j = 0; j < N; j++) {
      if (j === i || status[j] !== 0) continue;
      let d2 = 0;
      for (let a = 0; a < 3; a++) {
        let d = pos[3 * j + a] - pos[3 * i + a];
        if (P > 0 && a < 2) d -= P * Math.round(d / P);
        d2 += d * d;
      }
      if (d2 <= r2) n++;
    }
    return n;
  }

  function hover(run, p, e) {
    const rect = p.overlay.getBoundingClientRect(), mx = e.clientX - rect.left, my = e.clientY - rect.top;
    let best = -1, bestD = 100; // px^2
    for (let i = 0; i < run.N; i++) {
      const d = (p.sx[i] - mx) ** 2 + (p.sy[i] - my) ** 2;
      if (d < bestD) { bestD = d; best = i; }
    }
    if (best < 0) {
      tooltip.hidden = true;
      if (state.hover) { state.hover = null; state.dirty = true; }
      return;
    }
    const cv = velocities(run), v = Math.hypot(cv[3 * best], cv[3 * best + 1], cv[3 * best + 2]);
    const lines = ["drone " + best, "speed " + v.toFixed(2) + " m/s",
      neighbours(run, best) + " neighbours within " + run.comms_range + " m", STATUS_NAMES[run.curStatus[best]]];
    if (run.links && run.linkCounts) lines.push("heard " + run.linkCounts[run.kNear * run.N + best] + " at the last refresh");
    if (state.colorBy === "cluster" || run.clusterGiven) {
      const c = clustersAt(run, run.kNear).labels[best];
      if (c !== NO_CLUSTER) lines.push("cluster " + c);
    }
    if (run.battery) lines.push("battery " + Math.round(100 * run.battery[run.kNear * run.N + best] * run.batteryScale) + " %");
    if (run.faulty[best]) lines.push("faulty (from " + run.faults.start + " s)");
    tooltip.textContent = lines.join("\n");
    tooltip.style.left = e.clientX + 14 + "px";
    tooltip.style.top = e.clientY + 10 + "px";
    tooltip.hidden = false;
    state.hover = { run: run.index, agent: best, lines };
    state.dirty = true;
  }

  // ---- legend, controls, side panel ---------------------------------------------------------------------
  const sw = (c, t) => '<span><span class="swatch" style="background:' + c + '"></span>' + esc(t) + "</span>";
  const cross = (c, t) => '<span><span class="cross" style="color:' + c + '">\u00d7</span>' + esc(t) + "</span>";
  const grad = (stops, a, b) => "<span>" + esc(a) + '<span class="ramp" style="background:linear-gradient(90deg,' +
    stops.map((c) => css(c)).join(",") + ')"></span>' + esc(b) + "</span>";

  function legend() {
    const box = document.getElementById("legend-static"), mode = state.colorBy;
    let html = "";
    if (mode === "speed") html = grad(VIRIDIS, "speed 0", tickText(Math.max(...runs.map((r) => r.speed_max)), 0.01) + " m/s");
    else if (mode === "battery") {
      html = runs.some((r) => r.battery) ? grad(RDYLGN, "battery empty", "full") : "<span>no battery recorded (vehicle.power_model = none)</span>";
    } else if (mode === "cluster") html = CLUSTER_RGB.map((c) => '<span class="swatch" style="background:' + css(c) + '"></span>').join("") +
      "<span>clusters within comms range, by their lowest drone id (9 colours, repeating)</span>";
    else if (mode === "status") html = STATUS_NAMES.map((n, s) => s === 0 || runs.some((r) => r.status.includes(s)) ? sw(css(STATUS_RGB[s]), n) : "").join("");
    else if (runs.some((r) => r.faults.agents.length)) html = sw(css(FAULT_RGB[0]), "healthy") + sw(css(FAULT_RGB[1]), "faulty, before onset") + sw(css(FAULT_RGB[2]), "faulty");
    else html = "<span>no faulty drones in this run</span>";
    if (mode !== "status") {
      for (let s = 1; s < 4; s++) if (runs.some((r) => r.status.includes(s))) html += cross(css(STATUS_RGB[s]), STATUS_NAMES[s]);
    }
    if (runs.some((r) => r.target || r.mission.kind === "target")) html += '<span><span class="star">\u2605</span>target' + (runs.some((r) => r.mission.radius > 0) ? " and its radius" : "") + "</span>";
    if (runs.some((r) => r.mission.waypoints.length)) html += sw(css(TARGET_RGB), "waypoints");
    if (state.links !== "off") {
      const delivered = state.links === "delivered";
      if (delivered) {
        html += sw(css(LINK_RGB, 1 - (1 - LINK_ALPHA) ** 2), "link heard both ways") + sw(css(LINK_RGB, LINK_ALPHA), "one way");
        html += "<span>links delivered at the last refresh before each record (" + runs.map((r) => r.links ? r.links.model : "not recorded").join(", ") + ")</span>";
      } else html += sw(css(LINK_RGB, 0.3), "links: pairs within comms range (disk graph, not the link model's outcome)");
    }
    if (runs.length > 1) html += runs.map((r) => sw(RUN_COLOURS[r.index], "series: " + r.name)).join("");
    box.innerHTML = html;
  }

  function legendNow() {
    const parts = [];
    if (state.colorBy === "cluster") {
      for (const run of runs) parts.push((runs.length > 1 ? run.name + ": " : "") + clustersAt(run, run.kNear).count + " clusters at t = " + run.time[run.kNear].toFixed(1) + " s");
    }
    const text = parts.join("; ");
    if (live.textContent !== text) live.textContent = text;
  }

  function buildSide() {
    const tabs = document.getElementById("tabs"), body = document.getElementById("scenario");
    let html = "";
    if (DATA.differences) {
      html += "<h3>differs between the runs</h3>";
      if (!DATA.differences.length) html += "<p>the two scenarios are the same</p>";
      else {
        html += '<table class="diff"><tr><th>key</th>' + runs.map((r) => '<th style="color:' + RUN_COLOURS[r.index] + '">' + esc(r.name) + "</th>").join("") + "</tr>";
        for (const d of DATA.differences) html += "<tr><td>" + esc(d.key) + "</td>" + d.values.map((v) => "<td>" + esc(v === null ? "(not set)" : JSON.stringify(v)) + "</td>").join("") + "</tr>";
        html += "</table>";
      }
    }
    for (const run of runs) {
      const dur = run.end - run.time[0];
      html += "<details" + (runs.length === 1 ? " open" : "") + '><summary style="color:' + RUN_COLOURS[run.index] + '">' + esc(run.name) + "</summary><dl>" +
        "<dt>drones</dt><dd>" + run.N + "</dd><dt>records</dt><dd>" + run.T + (run.every > 1 ? " (every " + ordinal(run.every) + " of " + run.records_total + ")" : "") + " over " + dur.toFixed(1) +
        " s</dd><dt>comms range</dt><dd>" + run.comms_range + " m</dd><dt>complete</dt><dd>" + (run.complete ? "yes" : "no") +
        "</dd></dl><pre>" + esc(run.scenario) + "</pre></details>";
    }
    body.innerHTML = html;
    tabs.addEventListener("click", (e) => {
      const b = e.target.closest("button");
      if (!b) return;
      for (const x of tabs.querySelectorAll("button")) x.classList.toggle("on", x === b);
      document.getElementById("series-box").hidden = b.dataset.tab !== "series";
      body.hidden = b.dataset.tab !== "scenario";
      layoutSeries();
      state.dirty = true;
    });
    if (DATA.differences) tabs.querySelector('[data-tab="scenario"]').textContent = "scenarios (differences)";
  }

  function bindControls() {
    const speed = document.getElementById("speed"), want = tSpan / 40;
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
    const step = Math.min(...runs.map((r) => (r.T > 1 ? (r.end - r.time[0]) / (r.T - 1) : 1)));
    slider.step = step > 0 ? step / 10 : "any";
    slider.addEventListener("input", () => setTime(slider.value));
    playButton.addEventListener("click", () => setPlaying(!state.playing));
    document.getElementById("step-back").addEventListener("click", () => { setPlaying(false); stepRecord(-1); });
    document.getElementById("step-fwd").addEventListener("click", () => { setPlaying(false); stepRecord(1); });
    const colorBy = document.getElementById("color-by");
    colorBy.addEventListener("change", () => { state.colorBy = colorBy.value; legend(); state.dirty = true; });
    const trail = document.getElementById("trail"), trailLabel = document.getElementById("trail-label");
    state.trail = runs.some((r) => r.N > BIG_RUN) ? 0 : 10;
    trail.value = state.trail; trailLabel.textContent = state.trail;
    trail.addEventListener("input", () => { state.trail = +trail.value; trailLabel.textContent = trail.value; state.dirty = true; });
    const linksSel = document.getElementById("links");
    if (!runs.some((r) => r.links)) linksSel.querySelector('[value="delivered"]').disabled = true;
    linksSel.addEventListener("change", () => { state.links = linksSel.value; legend(); state.dirty = true; });
    const drawing = document.getElementById("drawing");
    drawing.addEventListener("change", () => { state.drawing = drawing.value; state.dirty = true; });
    const grid = document.getElementById("grid");
    grid.addEventListener("change", () => { state.grid = grid.checked; state.dirty = true; });
    // follow keeps the zoom: only the centre moves
    document.getElementById("follow").addEventListener("change", (e) => { state.follow = e.target.checked; state.dirty = true; });
    for (const how of ["run", "now", "arena"]) {
      const b = document.getElementById("fit-" + how);
      if (how === "arena" && runs.every((r) => r.arena.shape === "none")) { b.hidden = true; continue; }
      b.addEventListener("click", () => { runs.forEach((r) => fit(r, how)); state.dirty = true; });
    }
    document.getElementById("show-side").addEventListener("change", (e) => {
      document.body.classList.toggle("no-side", !e.target.checked);
      layout(); runs.forEach((r) => fit(r, "run"));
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
    window.addEventListener("resize", () => { layout(); runs.forEach((r) => fit(r, "run")); });
  }

  // ---- for tests and measurements ------------------------------------------------------------------------
  function panelOf(r, name) {
    return runs[r].panels.find((p) => p.name === (name || "top"));
  }

  window.skyflock = {
    data: DATA, runs, state, tMin, tMax,
    setTime, play: () => setPlaying(true), pause: () => setPlaying(false), render,
    frame: () => ({ t: state.t, records: runs.map((r) => r.k), playing: state.playing, renders: state.renders }),
    // world point (m) -> canvas pixel (device pixels, as pixel() counts them)
    worldToPixel(r, name, x, y, z) {
      const p = panelOf(r, name), q = project(p, x, y, runs[r].D === 3 ? z : 0);
      return q ? [q[0] * dpr, q[1] * dpr] : null;
    },
    canvasId: (r, name) => panelOf(r, name).canvas.id,
    panels: (r) => runs[r].panels.map((p) => p.name),
    // RGBA at a device pixel of a panel as shown: the page's pixels, the WebGL drawing
    // (premultiplied) over them and the labels over both
    pixel(r, name, px, py) { return this.pixels(r, name, [[px, py]])[0]; },
    // the same at many points, from one frame
    pixels(r, name, points) {
      render();
      const p = panelOf(r, name), W = p.canvas.width, H = p.canvas.height;
      const g = p.layer ? p.layer.readAll() : new Uint8Array(4 * W * H);
      const b = p.rctx.getImageData(0, 0, W, H).data, o = p.octx.getImageData(0, 0, W, H).data;
      const dens = p.dcanvas.hidden ? null : p.dimg.data, gw = p.dcanvas.width;
      return points.map(([px, py]) => {
        const x = Math.floor(px), y = Math.floor(py);
        if (!(x >= 0 && x < W && y >= 0 && y < H)) return null;
        const q = 4 * (y * W + x), qg = 4 * ((H - 1 - y) * W + x), ga = g[qg + 3] / 255, oa = o[q + 3] / 255;
        let under = [b[q], b[q + 1], b[q + 2]];
        if (dens) { // the density's cell over the page's pixels
          const qd = 4 * (Math.floor(y / DENSITY_CELL) * gw + Math.floor(x / DENSITY_CELL)), da = dens[qd + 3] / 255;
          under = under.map((v, c) => dens[qd + c] * da + v * (1 - da));
        }
        return [0, 1, 2].map((c) => Math.round(o[q + c] * oa + (g[qg + c] + under[c] * (1 - ga)) * (1 - oa))).concat([255]);
      });
    },
    gl: (r, name) => { const p = panelOf(r, name); return p.layer ? Object.assign({ webgl2: true, software }, p.layer.info) : null; },
    ticks: (r, name) => panelOf(r, name).ticks.map((t) => ({ axis: t.axis, value: t.value, text: t.text })),
    drawn: (r, name) => { const p = panelOf(r, name); return { drones: p.shown, spacing: p.spacing, visible: p.visible, links: p.linkInfo }; },
    series: () => ({ time: seriesTimeTicks.map((t) => t.text), rows: seriesRows.map((s) => ({ key: s.key, lo: s.lo, hi: s.hi, ticks: s.ticks.map(s.tickFormat) })) }),
    clusters: (r) => { const run = runs[r]; const c = clustersAt(run, run.kNear); return { count: c.count, labels: Array.from(c.labels) }; },
    colour: (r, i) => { const c = runs[r].rgba[i]; return [c & 255, (c >>> 8) & 255, (c >>> 16) & 255]; },
    camera: (r, name) => JSON.parse(JSON.stringify(panelOf(r, name).cam)),
    // play for `seconds` of wall time, looping; frames drawn per second and draw times (ms)
    measure(seconds) {
      state.loop = true; state.renders = 0; state.drawMs = [];
      for (const k of Object.keys(stage)) delete stage[k];
      setPlaying(true);
      const t0 = performance.now();
      return new Promise((resolve) => setTimeout(() => {
        const wall = (performance.now() - t0) / 1000, ms = state.drawMs.slice().sort((a, b) => a - b);
        setPlaying(false); state.loop = false;
        resolve({ frames: state.renders, seconds: wall, fps: state.renders / wall,
          draw_ms_mean: ms.reduce((a, b) => a + b, 0) / Math.max(ms.length, 1),
          draw_ms_p95: ms[Math.floor(0.95 * (ms.length - 1))] || 0,
          stage_ms: Object.fromEntries(Object.entries(stage).map(([k, v]) => [k, v / Math.max(state.renders, 1)])),
          drawn: runs.map((r) => r.panels.map((p) => ({ panel: p.name, drones: p.shown, links: p.linkInfo }))) });
      }, seconds * 1000));
    },
  };

  buildViews();
  const layers = runs.flatMap((r) => r.panels.map((p) => p.layer)).filter((l) => l);
  // a software WebGL: lines as the page's own pixels, fewer arrows (ARROWS_MAX_SOFTWARE)
  const software = layers.some((l) => /swiftshader|llvmpipe|softpipe|software/i.test(l.info.renderer));
  buildSide();
  bindControls();
  legend();
  layout();
  for (const run of runs) fillFrame(run, state.t);
  runs.forEach((r) => fit(r, "run"));
  render();
  window.skyflock.ready = true;
  requestAnimationFrame((now) => { state.last = now; tick(now); });
})();
