// The live objective curve of a training job: objective per iteration, with
// the iteration budget as the x range and the latest value labelled.
export class ObjectiveCurve {
  constructor(canvas) {
    this.canvas = canvas;
    this.values = [];
    this.total = 0;
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  reset(total) {
    this.values = [];
    this.total = total;
    this.draw();
  }

  // Values for iterations since+1, since+2, ... (the server's history slice).
  append(since, values, total) {
    if (since < this.values.length) this.values.length = since;
    if (since > this.values.length) return; // a gap: wait for the next full slice
    this.values.push(...values);
    if (total) this.total = total;
    this.draw();
  }

  draw() {
    const c = this.canvas;
    const r = c.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    c.width = Math.max(1, Math.round(r.width * dpr));
    c.height = Math.max(1, Math.round(r.height * dpr));
    const ctx = c.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const W = r.width;
    const H = r.height;
    ctx.clearRect(0, 0, W, H);
    const v = this.values.filter(Number.isFinite);
    ctx.fillStyle = '#5c646e';
    ctx.font = '10px system-ui';
    if (v.length < 1) {
      ctx.fillText('objective (lower is better)', 8, H / 2 + 3);
      return;
    }
    const pad = { l: 6, r: 6, t: 14, b: 6 };
    const n = Math.max(this.total, this.values.length, 2);
    // Skip the first few iterations in the y range: they dwarf the rest.
    const tail = v.length > 8 ? v.slice(Math.floor(v.length * 0.05)) : v;
    let lo = Math.min(...tail);
    let hi = Math.max(...tail);
    if (hi - lo < 1e-9) {
      hi += 1;
      lo -= 1;
    }
    const X = (i) => pad.l + (i / (n - 1)) * (W - pad.l - pad.r);
    const Y = (y) => pad.t + (1 - (Math.min(hi, Math.max(lo, y)) - lo) / (hi - lo)) * (H - pad.t - pad.b);
    ctx.strokeStyle = '#262b31';
    ctx.lineWidth = 1;
    for (let k = 0; k <= 3; k++) {
      const y = pad.t + (k / 3) * (H - pad.t - pad.b);
      ctx.beginPath();
      ctx.moveTo(pad.l, y);
      ctx.lineTo(W - pad.r, y);
      ctx.stroke();
    }
    ctx.strokeStyle = '#4cc3ff';
    ctx.lineWidth = 1.6;
    ctx.beginPath();
    this.values.forEach((y, i) => {
      if (!Number.isFinite(y)) return;
      if (i === 0) ctx.moveTo(X(i), Y(y));
      else ctx.lineTo(X(i), Y(y));
    });
    ctx.stroke();
    const last = v[v.length - 1];
    ctx.fillStyle = '#aeb6c0';
    ctx.fillText(`iteration ${this.values.length} · objective ${last.toFixed(1)}`, pad.l, 10);
  }
}
