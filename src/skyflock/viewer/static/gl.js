// skyflock viewer: a small WebGL 2 drawing layer written for the viewer (no library).
// One Layer per canvas: instanced line segments and drone glyphs with their own
// anti-aliasing, and flat triangles, on a transparent canvas. 4 x 4 matrices are
// column-major Float32Arrays, as WebGL reads them.
"use strict";
const SkyGL = (function () {
  // ---- matrices ----------------------------------------------------------------------------
  const mat = {
    mul(a, b) {
      const o = new Float32Array(16);
      for (let c = 0; c < 4; c++) {
        for (let r = 0; r < 4; r++) {
          let s = 0;
          for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
          o[c * 4 + r] = s;
        }
      }
      return o;
    },
    // world -> clip for an orthographic view: world (u, v) axes of the panel, px per m,
    // the centre (m) and the viewport (px); depth from the third axis (w, m)
    ortho(ax, scale, centre, w, h, depthRange) {
      const o = new Float32Array(16), sx = 2 * scale / w, sy = 2 * scale / h, dz = -1 / Math.max(depthRange, 1);
      o[ax[0] * 4] = sx; o[ax[1] * 4 + 1] = sy; o[ax[2] * 4 + 2] = dz;
      o[12] = -centre[ax[0]] * sx; o[13] = -centre[ax[1]] * sy; o[14] = -centre[ax[2]] * dz; o[15] = 1;
      return o;
    },
    perspective(fovy, aspect, near, far) {
      const f = 1 / Math.tan(fovy / 2), o = new Float32Array(16);
      o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1;
      o[14] = 2 * far * near / (near - far);
      return o;
    },
    lookAt(eye, at, up) {
      const z = norm(sub(eye, at)), x = norm(cross(up, z)), y = cross(z, x), o = new Float32Array(16);
      o[0] = x[0]; o[4] = x[1]; o[8] = x[2]; o[12] = -dot(x, eye);
      o[1] = y[0]; o[5] = y[1]; o[9] = y[2]; o[13] = -dot(y, eye);
      o[2] = z[0]; o[6] = z[1]; o[10] = z[2]; o[14] = -dot(z, eye);
      o[15] = 1;
      return o;
    },
    // clip coordinates [x, y, z, w] of a world point
    apply(m, x, y, z) {
      return [m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13],
        m[2] * x + m[6] * y + m[10] * z + m[14], m[3] * x + m[7] * y + m[11] * z + m[15]];
    },
  };
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }

  // ---- shaders -------------------------------------------------------------------------------
  // a point's clip position moved by `off` px on the screen (viewport in px)
  const SCREEN_OFFSET = `
    vec4 shifted(vec4 c, vec2 off) { return vec4(c.xy + off / (0.5 * viewport) * c.w, c.z, c.w); }`;
  const SEG_VS = `#version 300 es
    in vec2 corner; in vec3 a; in vec3 b; in vec4 colour; in float width;
    uniform mat4 mvp; uniform vec2 viewport;
    out vec4 vColour; out float vAcross; out float vHalf;${SCREEN_OFFSET}
    void main() {
      vec4 ca = mvp * vec4(a, 1.0), cb = mvp * vec4(b, 1.0);
      const float E = 1e-4;  // keep the part in front of the camera
      if (ca.w < E && cb.w < E) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }
      if (ca.w < E) ca = mix(ca, cb, (E - ca.w) / (cb.w - ca.w));
      if (cb.w < E) cb = mix(cb, ca, (E - cb.w) / (ca.w - cb.w));
      vec2 d = (cb.xy / cb.w - ca.xy / ca.w) * viewport;
      float len = length(d);
      vec2 u = len > 1e-6 ? d / len : vec2(1.0, 0.0), n = vec2(-u.y, u.x);
      float half_ = 0.5 * width + 1.0;  // one more px for the smoothed edge
      vec4 c = mix(ca, cb, corner.x);
      gl_Position = shifted(c, n * corner.y * half_ + u * (corner.x * 2.0 - 1.0) * 0.5);
      vColour = colour; vAcross = corner.y * half_; vHalf = 0.5 * width;
    }`;
  const SEG_FS = `#version 300 es
    precision mediump float;
    in vec4 vColour; in float vAcross; in float vHalf; out vec4 o;
    void main() {
      float a = vColour.a * clamp(vHalf + 0.5 - abs(vAcross), 0.0, 1.0);
      o = vec4(vColour.rgb * a, a);
    }`;
  const GLYPH_VS = `#version 300 es
    in vec2 offs; in vec3 bary; in vec3 p; in vec3 v; in vec4 colour; in float size;
    uniform mat4 mvp; uniform vec2 viewport; uniform float rotate; uniform float vscale;
    out vec4 vColour; out vec3 vBary;${SCREEN_OFFSET}
    void main() {
      vec4 c = mvp * vec4(p, 1.0);
      if (c.w <= 1e-4) { gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }
      vec2 u = vec2(1.0, 0.0);
      float s = size;
      if (rotate > 0.5) {
        vec4 c2 = mvp * vec4(p + v * vscale, 1.0);
        vec2 d = (c2.xy / max(c2.w, 1e-6) - c.xy / c.w) * viewport;
        float l = length(d);
        // no heading in this view (hovering, or flying along the line of sight): a small
        // arrow pointing up keeps the drone visible
        if (l > 1e-3 * s) { u = d / l; } else { u = vec2(0.0, 1.0); s *= 0.7; }
      }
      vec2 n = vec2(-u.y, u.x);
      gl_Position = shifted(c, (offs.x * u + offs.y * n) * s);
      vColour = colour; vBary = bary;
    }`;
  const GLYPH_FS = `#version 300 es
    precision mediump float;
    in vec4 vColour; in vec3 vBary; out vec4 o;
    void main() {
      vec3 px = vBary / max(fwidth(vBary), vec3(1e-6));  // distance to each edge, px
      float a = vColour.a * clamp(min(px.x, min(px.y, px.z)) + 0.5, 0.0, 1.0);
      o = vec4(vColour.rgb * a, a);
    }`;
  const TRI_VS = `#version 300 es
    in vec3 p; in vec4 colour; uniform mat4 mvp; out vec4 vColour;
    void main() { gl_Position = mvp * vec4(p, 1.0); vColour = colour; }`;
  const TRI_FS = `#version 300 es
    precision mediump float;
    in vec4 vColour; out vec4 o;
    void main() { o = vec4(vColour.rgb * vColour.a, vColour.a); }`;
  function compile(gl, vs, fs) {
    const prog = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error("skyflock viewer: shader: " + gl.getShaderInfoLog(s));
      gl.attachShader(prog, s);
    }
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error("skyflock viewer: program: " + gl.getProgramInfoLog(prog));
    const loc = {};
    const na = gl.getProgramParameter(prog, gl.ACTIVE_ATTRIBUTES), nu = gl.getProgramParameter(prog, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < na; i++) { const a = gl.getActiveAttrib(prog, i); loc[a.name] = gl.getAttribLocation(prog, a.name); }
    for (let i = 0; i < nu; i++) { const u = gl.getActiveUniform(prog, i); loc[u.name] = gl.getUniformLocation(prog, u.name); }
    return { prog, loc };
  }

  // ---- batches: interleaved vertices (floats, then 4 colour bytes) built here, drawn with
  // plain drawArrays: SwiftShader, the software WebGL of headless Chromium, runs instanced
  // draws far slower than the same vertices written out
  class Batch {
    constructor(floats, verts) {
      this.floats = floats; this.verts = verts; this.stride = 4 * floats + 4; this.n = 0; this.grow(256);
    }
    grow(cap) {
      const buf = new ArrayBuffer(cap * this.verts * this.stride);
      if (this.buf) new Uint8Array(buf).set(new Uint8Array(this.buf, 0, this.n * this.verts * this.stride));
      this.buf = buf; this.f = new Float32Array(buf); this.u = new Uint32Array(buf); this.cap = cap;
    }
    clear() { this.n = 0; }
    bytes() { return new Uint8Array(this.buf, 0, this.n * this.verts * this.stride); }
  }
  // a segment: a (m), b (m), width (px), colour (RGBA as a little-endian uint32), as the two
  // triangles of a quad: (end 0 or 1, side -1 or 1) per vertex
  const SEG_CORNERS = [0, -1, 1, -1, 0, 1, 0, 1, 1, -1, 1, 1];
  class Segments extends Batch {
    constructor() { super(9, 6); }
    add(ax, ay, az, bx, by, bz, width, rgba) {
      if (this.n === this.cap) this.grow(2 * this.cap);
      const f = this.f, u = this.u;
      for (let v = 0, o = this.n * 60; v < 6; v++, o += 10) {
        f[o] = ax; f[o + 1] = ay; f[o + 2] = az; f[o + 3] = bx; f[o + 4] = by; f[o + 5] = bz;
        f[o + 6] = SEG_CORNERS[2 * v]; f[o + 7] = SEG_CORNERS[2 * v + 1]; f[o + 8] = width; u[o + 9] = rgba;
      }
      this.n++;
    }
  }
  // a glyph: position (m), velocity (m/s), size (px), colour; its template's vertices
  // (offsets in units of the size, barycentric coordinates for the smoothed edges)
  class Glyphs extends Batch {
    constructor(template) { super(12, template.offs.length / 2); this.t = template; }
    add(x, y, z, vx, vy, vz, size, rgba) {
      if (this.n === this.cap) this.grow(2 * this.cap);
      const f = this.f, u = this.u, t = this.t;
      for (let v = 0, o = this.n * this.verts * 13; v < this.verts; v++, o += 13) {
        f[o] = t.offs[2 * v]; f[o + 1] = t.offs[2 * v + 1];
        f[o + 2] = t.bary[3 * v]; f[o + 3] = t.bary[3 * v + 1]; f[o + 4] = t.bary[3 * v + 2];
        f[o + 5] = x; f[o + 6] = y; f[o + 7] = z; f[o + 8] = vx; f[o + 9] = vy; f[o + 10] = vz;
        f[o + 11] = size; u[o + 12] = rgba;
      }
      this.n++;
    }
  }
  // flat triangles: three corners (m) each with a colour
  class Triangles extends Batch {
    constructor() { super(3, 1); }
    add(x, y, z, rgba) {
      if (this.n === this.cap) this.grow(2 * this.cap);
      const o = this.n * 4;
      this.f[o] = x; this.f[o + 1] = y; this.f[o + 2] = z; this.u[o + 3] = rgba;
      this.n++;
    }
  }

  // glyph templates: (x along the heading, y across) in units of the glyph size, and the
  // barycentric coordinates that smooth the outer edges (1 on an edge that is not smoothed)
  const ARROW = { offs: [1, 0, -0.6, 0.5, -0.6, -0.5], bary: [1, 0, 0, 0, 1, 0, 0, 0, 1], rotate: true };
  function crossTemplate() {
    const offs = [], bary = [], w = 0.14, l = 0.5;
    for (const [ux, uy] of [[Math.SQRT1_2, Math.SQRT1_2], [Math.SQRT1_2, -Math.SQRT1_2]]) {
      const nx = -uy, ny = ux, c = [[-l, -w], [l, -w], [l, w], [-l, w]].map(([s, t]) => [s * ux + t * nx, s * uy + t * ny]);
      for (const k of [0, 1, 2, 0, 2, 3]) offs.push(...c[k]);
      for (let k = 0; k < 6; k++) bary.push(1, 1, 1);
    }
    return { offs, bary, rotate: false };
  }
  const CROSS = crossTemplate();
  // a five-pointed star, a square and a ring (unit diameter), smoothed on their outer edges
  function fan(points, rotate) {
    const offs = [], bary = [];
    for (let q = 0; q < points.length; q++) {
      const a = points[q], b = points[(q + 1) % points.length];
      offs.push(0, 0, ...a, ...b);
      bary.push(1, 1, 1, 0, 1, 1, 0, 1, 1);
    }
    return { offs, bary, rotate };
  }
  const STAR = fan(Array.from({ length: 10 }, (_, i) => {
    const a = Math.PI / 2 + i * Math.PI / 5, r = i % 2 ? 0.22 : 0.5;
    return [r * Math.cos(a), r * Math.sin(a)];
  }), false);
  const SQUARE = fan([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]], false);
  function ringTemplate(n, r0, r1) {
    const offs = [], bary = [];
    for (let q = 0; q < n; q++) {
      const a = 2 * Math.PI * q / n, b = 2 * Math.PI * (q + 1) / n;
      const p = (r, t) => [r * Math.cos(t), r * Math.sin(t)];
      offs.push(...p(r0, a), ...p(r1, a), ...p(r1, b), ...p(r0, a), ...p(r1, b), ...p(r0, b));
      for (let k = 0; k < 6; k++) bary.push(1, 1, 1);
    }
    return { offs, bary, rotate: false };
  }
  const RING = ringTemplate(24, 0.42, 0.5);

  // ---- one canvas ------------------------------------------------------------------------------
  class Layer {
    constructor(canvas) {
      const gl = canvas.getContext("webgl2", { antialias: false, alpha: true, depth: true,
        premultipliedAlpha: true, preserveDrawingBuffer: false, powerPreference: "high-performance" });
      if (!gl) throw new Error("no WebGL 2");
      this.gl = gl; this.canvas = canvas;
      this.seg = compile(gl, SEG_VS, SEG_FS);
      this.glyph = compile(gl, GLYPH_VS, GLYPH_FS);
      this.tri = compile(gl, TRI_VS, TRI_FS);
      this.buf = gl.createBuffer();
      const dbg = gl.getExtension("WEBGL_debug_renderer_info");
      this.info = { version: gl.getParameter(gl.VERSION),
        renderer: dbg ? gl.getParameter(dbg.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER) };
    }
    // start a frame: the viewport (device px), transparent (the page's pixel layer and its
    // white are under this canvas), blending of premultiplied colours
    begin(depth) {
      const gl = this.gl, w = this.canvas.width, h = this.canvas.height;
      gl.viewport(0, 0, w, h);
      gl.clearColor(0, 0, 0, 0);
      gl.clearDepth(1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.BLEND);
      gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
      this.depth(depth);
      this.viewport = [w, h];
    }
    depth(on) {
      const gl = this.gl;
      if (on) { gl.enable(gl.DEPTH_TEST); gl.depthFunc(gl.LEQUAL); } else gl.disable(gl.DEPTH_TEST);
    }
    attrib(loc, size, type, normalized, stride, offset) {
      const gl = this.gl;
      if (loc === undefined || loc < 0) return;
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, type, normalized, stride, offset);
    }
    // a program with a batch's vertices bound: attributes named in order, the floats first
    // and the colour last
    use(prog, batch, names) {
      const gl = this.gl, L = prog.loc, s = batch.stride;
      for (let i = 0; i < 8; i++) gl.disableVertexAttribArray(i);
      gl.useProgram(prog.prog);
      gl.bindBuffer(gl.ARRAY_BUFFER, this.buf);
      gl.bufferData(gl.ARRAY_BUFFER, batch.bytes(), gl.STREAM_DRAW);
      let off = 0;
      for (const [name, size] of names) { this.attrib(L[name], size, gl.FLOAT, false, s, off); off += 4 * size; }
      this.attrib(L.colour, 4, gl.UNSIGNED_BYTE, true, s, off);
      if (L.viewport) gl.uniform2f(L.viewport, this.viewport[0], this.viewport[1]);
      return L;
    }
    segments(batch, mvp) {
      if (!batch.n) return;
      const gl = this.gl, L = this.use(this.seg, batch, [["a", 3], ["b", 3], ["corner", 2], ["width", 1]]);
      gl.uniformMatrix4fv(L.mvp, false, mvp);
      gl.drawArrays(gl.TRIANGLES, 0, 6 * batch.n);
    }
    glyphs(batch, mvp, vscale) {
      if (!batch.n) return;
      const gl = this.gl, L = this.use(this.glyph, batch, [["offs", 2], ["bary", 3], ["p", 3], ["v", 3], ["size", 1]]);
      gl.uniformMatrix4fv(L.mvp, false, mvp);
      gl.uniform1f(L.rotate, batch.t.rotate ? 1 : 0);
      gl.uniform1f(L.vscale, vscale);
      gl.drawArrays(gl.TRIANGLES, 0, batch.verts * batch.n);
    }
    triangles(batch, mvp) {
      if (!batch.n) return;
      const gl = this.gl, L = this.use(this.tri, batch, [["p", 3]]);
      gl.uniformMatrix4fv(L.mvp, false, mvp);
      gl.drawArrays(gl.TRIANGLES, 0, batch.n);
    }
    // the premultiplied RGBA pixels of the canvas (rows bottom up), read right after drawing
    readAll() {
      const gl = this.gl, w = this.canvas.width, h = this.canvas.height, out = new Uint8Array(4 * w * h);
      gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, out);
      return out;
    }
  }

  // CSS-style [r, g, b] (0-255) and opacity -> the uint32 the batches store
  function rgba(c, a) {
    const al = Math.round(255 * (a === undefined ? 1 : a));
    return ((al << 24) | (c[2] << 16) | (c[1] << 8) | c[0]) >>> 0;
  }

  return { mat, Layer, Segments, Glyphs, Triangles, ARROW, CROSS, STAR, SQUARE, RING, rgba };
})();
