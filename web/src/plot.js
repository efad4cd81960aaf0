// A canvas that shows a G×G grid over the latent box with overlays, and turns
// pointer positions into latent coordinates.  The latent picture and the five
// pose maps are both GridPlots.  The axes and the hover cursor are drawn
// here, once for every plot.

export class GridPlot {
  constructor(canvas, { margin = { l: 8, r: 8, t: 8, b: 8 } } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.margin = margin;
    this.box = null; // { min: [x, y], max: [x, y] }
    this.gridImage = null; // offscreen canvas, G×G
    this.overlayImage = null; // offscreen canvas, G×G (region)
    this.dirty = true;
    this.onDraw = null; // extra drawing (ctx, plot)
    this.listeners = {};
    this.resize();
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.installPointer();
  }

  on(name, fn) {
    (this.listeners[name] ||= []).push(fn);
  }
  emit(name, ...args) {
    for (const fn of this.listeners[name] || []) fn(...args);
  }

  // The canvas's CSS size is read here (on resize) and kept: rect(),
  // toPixel() and the hover run without a layout query per call (item 13).
  resize() {
    const r = this.canvas.getBoundingClientRect();
    this.cssW = r.width;
    this.cssH = r.height;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr));
    const h = Math.max(1, Math.round(r.height * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
      this.invalidate();
    }
  }

  // The plot rectangle in CSS pixels.
  // The plot keeps the latent box's aspect ratio (distances look right) and
  // is centred in the space the margins leave.
  rect() {
    const r = { width: this.cssW, height: this.cssH };
    const m = this.margin;
    const W = Math.max(1, r.width - m.l - m.r);
    const H = Math.max(1, r.height - m.t - m.b);
    if (!this.box) return { x: m.l, y: m.t, w: W, h: H };
    const aspect = (this.box.max[0] - this.box.min[0]) / (this.box.max[1] - this.box.min[1] || 1);
    let w = W;
    let h = W / aspect;
    if (h > H) {
      h = H;
      w = H * aspect;
    }
    return { x: m.l + (W - w) / 2, y: m.t + (H - h) / 2, w, h };
  }

  inside(px, py, slack = 6) {
    const p = this.rect();
    return px >= p.x - slack && px <= p.x + p.w + slack && py >= p.y - slack && py <= p.y + p.h + slack;
  }

  // box: the data's latent box; the view (this.box) starts there and is
  // changed by zoomAt / panBy (the grid images always span the data box).
  setBox(box) {
    this.dataBox = box;
    this.box = { min: [...box.min], max: [...box.max] };
    this.invalidate();
  }

  // Zoom by `factor` (< 1: in) about the CSS pixel (px, py).
  zoomAt(px, py, factor) {
    if (!this.box) return;
    const [cx, cy] = this.toLatent(px, py);
    const b = this.box;
    const full = this.dataBox.max[0] - this.dataBox.min[0];
    const w = (b.max[0] - b.min[0]) * factor;
    if (w < full / 50 || w > full * 4) return;
    this.box = {
      min: [cx - (cx - b.min[0]) * factor, cy - (cy - b.min[1]) * factor],
      max: [cx + (b.max[0] - cx) * factor, cy + (b.max[1] - cy) * factor],
    };
    this.invalidate();
  }
  panBy(dpx, dpy) {
    if (!this.box) return;
    const p = this.rect();
    const b = this.box;
    const dx = (-dpx / p.w) * (b.max[0] - b.min[0]);
    const dy = (dpy / p.h) * (b.max[1] - b.min[1]);
    this.box = { min: [b.min[0] + dx, b.min[1] + dy], max: [b.max[0] + dx, b.max[1] + dy] };
    this.invalidate();
  }
  // A new model: until its pictures arrive nothing of the old one shows.
  reset(box) {
    this.setGrid(2, [0, 0, 0, 0], () => [12, 13, 15]);
    this.setOverlay(0, null);
    this.setBox(box);
  }
  resetView() {
    if (this.dataBox) this.setBox(this.dataBox);
  }
  zoomed() {
    return !!this.box && (this.box.min[0] !== this.dataBox.min[0] || this.box.max[0] !== this.dataBox.max[0] || this.box.min[1] !== this.dataBox.min[1]);
  }

  // Latent -> CSS pixel (y up in latent space, down on screen).
  toPixel(x, y) {
    const p = this.rect();
    const b = this.box;
    return [
      p.x + ((x - b.min[0]) / (b.max[0] - b.min[0])) * p.w,
      p.y + (1 - (y - b.min[1]) / (b.max[1] - b.min[1])) * p.h,
    ];
  }
  toLatent(px, py) {
    const p = this.rect();
    const b = this.box;
    return [
      b.min[0] + ((px - p.x) / p.w) * (b.max[0] - b.min[0]),
      b.min[1] + (1 - (py - p.y) / p.h) * (b.max[1] - b.min[1]),
    ];
  }

  // values: G×G row-major, row iy = latent y index (iy = 0 at box.min[1]).
  // colour(v) -> [r, g, b]
  setGrid(G, values, colour) {
    this.gridImage = gridToCanvas(G, values, (v) => {
      const c = colour(v);
      return [c[0], c[1], c[2], 255];
    });
    this.invalidate();
  }

  // mask: G×G of 0/1 (same layout); drawn translucent with an outline.
  setOverlay(G, mask, rgba = [255, 77, 148, 120]) {
    if (!mask) {
      this.overlayImage = null;
      this.overlayEdges = null;
    } else {
      this.overlayImage = gridToCanvas(G, mask, (v) => (v ? rgba : [0, 0, 0, 0]));
      this.overlayEdges = maskEdges(G, mask);
      this.overlayG = G;
    }
    this.invalidate();
  }

  // invalidate(): everything changed; redraw(): only the dynamic overlays
  // (cursor, keys, path, marker) — the grid, region and training points are
  // kept in a cached layer so a hover repaints little.
  invalidate() {
    this.staticDirty = true;
    this.projected = null; // the view or the size changed
    this.redraw();
  }
  redraw() {
    if (this.dirty && this.raf) return;
    this.dirty = true;
    this.raf = requestAnimationFrame(() => {
      this.raf = 0;
      this.draw();
    });
  }

  // The rectangle (CSS px) covered by grid cells: cell centres sit on the grid
  // points, so the image extends half a cell beyond the box on each side.
  gridRect(G) {
    const db = this.dataBox ?? this.box;
    const [x0, y0] = this.toPixel(db.min[0], db.max[1]);
    const [x1, y1] = this.toPixel(db.max[0], db.min[1]);
    const hx = (x1 - x0) / (G - 1) / 2;
    const hy = (y1 - y0) / (G - 1) / 2;
    return { x: x0 - hx, y: y0 - hy, w: x1 - x0 + 2 * hx, h: y1 - y0 + 2 * hy };
  }

  draw() {
    this.dirty = false;
    const dpr = window.devicePixelRatio || 1;
    const r = { width: this.cssW, height: this.cssH };
    if (!this.layer || this.layer.width !== this.canvas.width || this.layer.height !== this.canvas.height) {
      this.layer = document.createElement('canvas');
      this.layer.width = this.canvas.width;
      this.layer.height = this.canvas.height;
      this.staticDirty = true;
    }
    if (this.staticDirty) {
      this.staticDirty = false;
      const lctx = this.layer.getContext('2d');
      lctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      lctx.clearRect(0, 0, r.width, r.height);
      if (this.box) this.drawStatic(lctx);
    }
    const ctx = this.ctx;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.drawImage(this.layer, 0, 0);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    this.onDraw?.(ctx, this.box ? this.rect() : null);
  }

  drawStatic(ctx) {
    const p = this.rect();
    ctx.save();
    ctx.beginPath();
    ctx.rect(p.x, p.y, p.w, p.h);
    ctx.clip();
    ctx.fillStyle = '#0c0d0f';
    ctx.fillRect(p.x, p.y, p.w, p.h);
    if (this.gridImage) {
      const G = this.gridImage.width;
      const g = this.gridRect(G);
      ctx.imageSmoothingEnabled = this.smooth ?? true;
      ctx.drawImage(this.gridImage, g.x, g.y, g.w, g.h);
    }
    if (this.overlayImage) {
      const G = this.overlayG;
      const g = this.gridRect(G);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.overlayImage, g.x, g.y, g.w, g.h);
      // Outline: the boundary between cells in and out of the region.
      ctx.strokeStyle = 'rgba(255, 220, 235, 0.95)';
      ctx.lineWidth = 1.25;
      ctx.beginPath();
      const cw = g.w / G;
      const ch = g.h / G;
      for (const [ix, iy, dir] of this.overlayEdges) {
        // iy counts up from the bottom; screen rows count down.
        const sx = g.x + ix * cw;
        const sy = g.y + (G - 1 - iy) * ch;
        if (dir === 0) {
          ctx.moveTo(sx + cw, sy);
          ctx.lineTo(sx + cw, sy + ch);
        } else {
          ctx.moveTo(sx, sy);
          ctx.lineTo(sx + cw, sy);
        }
      }
      ctx.stroke();
    }
    ctx.restore();
    this.onDrawStatic?.(ctx, p);
  }

  // A frame and tick labels around the plot rectangle p.
  drawAxes(ctx, p) {
    const b = this.box;
    ctx.strokeStyle = '#3a4048';
    ctx.lineWidth = 1;
    ctx.strokeRect(p.x + 0.5, p.y + 0.5, p.w - 1, p.h - 1);
    ctx.fillStyle = '#8b939d';
    ctx.font = '10px system-ui';
    for (const v of ticks(b.min[0], b.max[0])) {
      const [x] = this.toPixel(v, b.min[1]);
      ctx.fillRect(x, p.y + p.h, 1, 4);
      ctx.textAlign = 'center';
      ctx.fillText(v.toFixed(1), x, p.y + p.h + 15);
    }
    for (const v of ticks(b.min[1], b.max[1])) {
      const [, y] = this.toPixel(b.min[0], v);
      ctx.fillRect(p.x - 4, y, 4, 1);
      ctx.textAlign = 'right';
      ctx.fillText(v.toFixed(1), p.x - 6, y + 3);
    }
    ctx.textAlign = 'start';
  }

  // The hover crosshair at the latent point `at` (nothing when it is outside
  // the plot): white on the latent picture, cyan on the pose maps.
  drawCursor(ctx, at, { line = 'rgba(255,255,255,0.35)', dot = '#ffffff', r = 5 } = {}) {
    if (!at || !this.box) return;
    const [x, y] = this.toPixel(at[0], at[1]);
    if (!this.inside(x, y, 0)) return;
    const p = this.rect();
    ctx.save();
    ctx.strokeStyle = line;
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(p.x, y);
    ctx.lineTo(p.x + p.w, y);
    ctx.moveTo(x, p.y);
    ctx.lineTo(x, p.y + p.h);
    ctx.stroke();
    ring(ctx, x, y, r, dot, 1.5);
    ctx.restore();
  }

  installPointer() {
    const c = this.canvas;
    // offsetX/Y are relative to the canvas already: no layout query per move.
    const pos = (e) => [e.offsetX, e.offsetY];
    c.addEventListener('pointermove', (e) => {
      if (!this.box) return;
      const [px, py] = pos(e);
      this.emit('move', this.toLatent(px, py), [px, py], e);
    });
    c.addEventListener('pointerdown', (e) => {
      if (!this.box || e.button !== 0) return;
      const [px, py] = pos(e);
      this.emit('down', this.toLatent(px, py), [px, py], e);
    });
    c.addEventListener('pointerup', (e) => {
      if (!this.box || e.button !== 0) return;
      const [px, py] = pos(e);
      this.emit('up', this.toLatent(px, py), [px, py], e);
    });
    c.addEventListener('pointerleave', (e) => this.emit('leave', e));
    c.addEventListener('contextmenu', (e) => {
      if (!this.box) return;
      const [px, py] = pos(e);
      this.emit('context', this.toLatent(px, py), [px, py], e);
    });
  }
}

// Round tick values: steps of 1, 2 or 5 times a power of ten.
function ticks(lo, hi) {
  const span = hi - lo;
  const step = Math.pow(10, Math.floor(Math.log10(span / 4)));
  const s = span / step > 20 ? step * 5 : span / step > 8 ? step * 2 : step;
  const out = [];
  for (let v = Math.ceil(lo / s) * s; v <= hi + 1e-12; v += s) out.push(v);
  return out;
}

export function ring(ctx, x, y, r, colour, w) {
  ctx.strokeStyle = colour;
  ctx.lineWidth = w;
  ctx.beginPath();
  ctx.arc(x, y, r, 0, Math.PI * 2);
  ctx.stroke();
}

// A filled disc.
export function dot(ctx, x, y, r, colour) {
  ctx.fillStyle = colour;
  ctx.beginPath();
  ctx.arc(x, y, r, 0, Math.PI * 2);
  ctx.fill();
}

function gridToCanvas(G, values, rgbaOf) {
  const off = document.createElement('canvas');
  off.width = G;
  off.height = G;
  const octx = off.getContext('2d');
  const img = octx.createImageData(G, G);
  for (let iy = 0; iy < G; iy++) {
    const row = G - 1 - iy; // latent y up
    for (let ix = 0; ix < G; ix++) {
      const c = rgbaOf(values[iy * G + ix]);
      const o = (row * G + ix) * 4;
      img.data[o] = c[0];
      img.data[o + 1] = c[1];
      img.data[o + 2] = c[2];
      img.data[o + 3] = c[3];
    }
  }
  octx.putImageData(img, 0, 0);
  return off;
}

// Cell edges where the mask changes: [ix, iy, 0] = right edge of (ix, iy),
// [ix, iy, 1] = top edge (towards +y) of (ix, iy); borders of the grid too.
function maskEdges(G, mask) {
  const edges = [];
  const at = (ix, iy) => ix >= 0 && iy >= 0 && ix < G && iy < G && mask[iy * G + ix];
  for (let iy = -1; iy < G; iy++) {
    for (let ix = -1; ix < G; ix++) {
      const here = at(ix, iy);
      if (here !== at(ix + 1, iy) && iy >= 0) edges.push([ix, iy, 0]);
      if (here !== at(ix, iy + 1) && ix >= 0) edges.push([ix, iy, 1]);
    }
  }
  return edges;
}

// Nearest training point to a CSS pixel, within `radius` px: its row or -1.
// The points' pixels are projected once per view and size (plot.projected),
// not on every pointer move.
export function nearestPoint(plot, latent, px, py, radius = 7) {
  if (!plot.projected || plot.projectedFrom !== latent) {
    const xy = new Float32Array(latent.length * 2);
    for (let i = 0; i < latent.length; i++) {
      const [sx, sy] = plot.toPixel(latent[i][0], latent[i][1]);
      xy[2 * i] = sx;
      xy[2 * i + 1] = sy;
    }
    plot.projected = xy;
    plot.projectedFrom = latent;
  }
  const xy = plot.projected;
  let best = -1;
  let bestD = radius * radius;
  for (let i = 0; i < latent.length; i++) {
    const d = (xy[2 * i] - px) ** 2 + (xy[2 * i + 1] - py) ** 2;
    if (d <= bestD) {
      bestD = d;
      best = i;
    }
  }
  return best;
}
