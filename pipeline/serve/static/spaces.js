// The coordinate spaces in 3D on a 2D canvas: the object's primitives as wireframe in model, world, view, clip, NDC
// or window space, with the camera's frustum (world, view), the NDC cube, the viewport's box (window), the space's
// axes, and the chosen vertex or primitive highlighted. An orbit camera of our own: drag turns, the wheel zooms.
"use strict";

class SpaceView {
  constructor(canvas, select, api, onPick, onPickPrimitive) {
    Object.assign(this, { canvas, select, api, onPick, onPickPrimitive });
    this.ctx = canvas.getContext("2d");
    this.yaw = 0.6; this.pitch = 0.35; this.zoom = 1.6;
    this.data = null; this.camera = null; this.selected = {};
    for (const s of ["model", "world", "view", "clip", "ndc", "window"]) select.append(new Option(s, s));
    select.value = "world";
    select.addEventListener("change", () => this.draw());
    let drag = null;
    canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: false }; });
    window.addEventListener("mouseup", (e) => {
      if (drag && !drag.moved && e.target === canvas) this.pick(e);
      drag = null;
    });
    canvas.addEventListener("mousemove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
      this.yaw += dx * 0.01; this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + dy * 0.01));
      drag.x = e.clientX; drag.y = e.clientY;
      this.draw();
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.zoom *= Math.exp(-e.deltaY * 0.001);
      this.draw();
    }, { passive: false });
  }

  // Every object's vertices once (world space and on show them all, model space only the chosen one).
  async load(object, count) {
    if (!this.all) {
      this.all = await Promise.all([...Array(count).keys()].map((i) => this.api(`/api/objects/${i}/spaces`)));
      this.camera = await this.api("/api/camera");
    }
    this.data = this.all[object];
    this.selected = {};
    this.draw();
  }

  select(which) {
    this.selected = which;
    this.draw();
  }

  // An object's points in the space (x, y, z as numbers; NaN for none), window z stretched to the viewport's
  // height to be seen.
  points(data) {
    const space = this.select.value;
    const raw = data.positions[space].map((p) => p.map(Number));
    if (space !== "window") return raw;
    const h = this.camera.viewport[3];
    return raw.map(([x, y, z]) => [x, y, z * h]);
  }

  shown() {
    return this.select.value === "model" ? [this.data] : this.all;
  }

  extras() {
    const space = this.select.value, lines = [];
    const box = (lo, hi) => {
      const c = [];
      for (const z of [lo[2], hi[2]]) for (const y of [lo[1], hi[1]]) for (const x of [lo[0], hi[0]]) c.push([x, y, z]);
      for (const [a, b] of this.camera.edges) lines.push([c[a], c[b], "#444"]);
    };
    if (space === "world" || space === "view") {
      const f = this.camera.frustum[space];
      for (const [a, b] of this.camera.edges) lines.push([f[a], f[b], "#000"]);
    }
    if (space === "ndc") box([-1, -1, -1], [1, 1, 1]);
    if (space === "window") {
      const [x, y, w, h] = this.camera.viewport;
      box([x, y, 0], [x + w, y + h, h]);
    }
    return lines;
  }

  project(points, extraPoints) {
    const finite = points.concat(extraPoints).filter((p) => p.every(Number.isFinite));
    const lo = [0, 1, 2].map((k) => finite.reduce((m, p) => Math.min(m, p[k]), Infinity));
    const hi = [0, 1, 2].map((k) => finite.reduce((m, p) => Math.max(m, p[k]), -Infinity));
    const centre = lo.map((v, k) => (v + hi[k]) / 2);
    const radius = Math.max(1e-6, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2);
    const cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    const distance = 3 * radius, scale = Math.min(this.canvas.width, this.canvas.height) * 1.2 * this.zoom;
    return (p) => {
      const x0 = p[0] - centre[0], y0 = p[1] - centre[1], z0 = p[2] - centre[2];
      const x1 = cy * x0 + sy * z0, z1 = -sy * x0 + cy * z0;        // turn about y, then about x
      const y2 = cp * y0 - sp * z1, z2 = sp * y0 + cp * z1;
      const d = distance - z2;
      return [this.canvas.width / 2 + scale * x1 / d, this.canvas.height / 2 - scale * y2 / d];
    };
  }

  draw() {
    if (!this.data || !this.camera) return;
    const ctx = this.ctx, extras = this.extras();
    const drawn = this.shown().map((data) => [data, this.points(data)]);
    const to = this.project(drawn.flatMap(([, p]) => p), extras.flatMap(([a, b]) => [a, b]));
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.lineWidth = 1;
    for (const [data, points] of drawn) {
      const screen = points.map((p) => (p.every(Number.isFinite) ? to(p) : null));
      if (data === this.data) this.screen = screen;
      ctx.strokeStyle = data === this.data ? "rgba(30, 70, 160, 0.55)" : "rgba(120, 120, 130, 0.3)";
      ctx.beginPath();
      for (const face of data.faces) {
        const s = face.map((i) => screen[i]);
        if (s.some((v) => v === null)) continue;
        ctx.moveTo(...s[0]);
        for (const v of s.slice(1)) ctx.lineTo(...v);
        if (s.length === 3) ctx.closePath();
      }
      ctx.stroke();
    }
    for (const [a, b, colour] of extras) {
      ctx.strokeStyle = colour;
      ctx.beginPath(); ctx.moveTo(...to(a)); ctx.lineTo(...to(b)); ctx.stroke();
    }
    this.axes(to, this.points(this.data));
    this.highlight();
    ctx.fillStyle = "#000";
    ctx.fillText(`${this.select.value} space: ${this.data.name} (${this.data.primitives} primitives` +
      (this.data.left_out ? `, ${this.data.left_out} not drawn)` : ")") +
      (this.select.value === "model" ? "" : ", the other objects in grey"), 8, 14);
  }

  axes(to, points) {
    const finite = points.filter((p) => p.every(Number.isFinite));
    const size = finite.reduce((m, p) => Math.max(m, Math.abs(p[0]), Math.abs(p[1]), Math.abs(p[2])), 1e-6) * 0.3;
    const origin = to([0, 0, 0]);
    [["x", [size, 0, 0], "#d22"], ["y", [0, size, 0], "#2a2"], ["z", [0, 0, size], "#22d"]].forEach(([name, end, colour]) => {
      const e = to(end);
      this.ctx.strokeStyle = this.ctx.fillStyle = colour;
      this.ctx.lineWidth = 2;
      this.ctx.beginPath(); this.ctx.moveTo(...origin); this.ctx.lineTo(...e); this.ctx.stroke();
      this.ctx.fillText(name, e[0] + 3, e[1] - 3);
    });
  }

  highlight() {
    const ctx = this.ctx;
    if (this.selected.primitive !== undefined) {
      const k = this.data.primitive_id.indexOf(this.selected.primitive);
      const s = k < 0 ? [] : this.data.faces[k].map((i) => this.screen[i]);
      if (s.length && s.every((v) => v !== null)) {
        ctx.fillStyle = "rgba(230, 60, 30, 0.6)";
        ctx.strokeStyle = "#e63c1e";
        ctx.beginPath(); ctx.moveTo(...s[0]); for (const v of s.slice(1)) ctx.lineTo(...v); ctx.closePath();
        ctx.fill(); ctx.stroke();
      }
    }
    if (this.selected.vertex !== undefined) {
      const row = this.data.vertex_id.indexOf(this.selected.vertex);
      const s = row < 0 ? null : this.screen[row];
      if (s) {
        ctx.fillStyle = "#e63c1e";
        ctx.beginPath(); ctx.arc(s[0], s[1], 5, 0, 2 * Math.PI); ctx.fill();
      }
    }
  }

  pick(event) {
    if (!this.screen) return;
    const box = this.canvas.getBoundingClientRect();
    const x = (event.clientX - box.left) * this.canvas.width / box.width;
    const y = (event.clientY - box.top) * this.canvas.height / box.height;
    let best = -1, bestDistance = 64;                  // within 8 pixels
    this.screen.forEach((s, i) => {
      if (!s) return;
      const d = (s[0] - x) ** 2 + (s[1] - y) ** 2;
      if (d < bestDistance) { best = i; bestDistance = d; }
    });
    if (best >= 0) {
      this.onPick(this.data.vertex_id[best]);
      return;
    }
    const k = this.data.faces.findLastIndex((face) => face.length === 3 && face.every((i) => this.screen[i]) &&
      inside([x, y], face.map((i) => this.screen[i])));
    if (k >= 0) this.onPickPrimitive(this.data.primitive_id[k]);
  }
}

// Whether point p is inside the screen triangle t (either winding).
function inside(p, t) {
  const side = (a, b) => (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
  const s = [side(t[0], t[1]), side(t[1], t[2]), side(t[2], t[0])];
  return s.every((v) => v >= 0) || s.every((v) => v <= 0);
}
