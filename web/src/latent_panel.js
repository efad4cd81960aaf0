// The latent picture: the height h(x) as a heat map with its colour bar, the
// clips' trajectories and legend, the query region and candidates, the keys,
// the motion's path; clicks add and drag keys or pick the base pose; the
// wheel, Alt-drag and the arrow keys zoom and pan.
import { viridis, clipColor, KEY_COLORS } from './colors.js';
import { $, fmt, toast } from './dom.js';
import { beginDrag, endDrag, addKey, removeKey } from './keys_panel.js';
import { setBase } from './maps_panel.js';
import { boxOf, clipLatent, frameSpec, keyLabel, keyRole, motionPoint, pointName } from './model_util.js';
import { GridPlot, nearestPoint, ring, dot } from './plot.js';
import { installHover } from './pose_view.js';
import { store } from './store.js';

let plot = null;

export function mountLatentPanel() {
  plot = new GridPlot($('latent'), { margin: { l: 38, r: 12, t: 12, b: 26 } });
  plot.onDrawStatic = drawStatic;
  plot.onDraw = drawDynamic;
  installHover(plot, describeMove);
  installZoomPan();
  installClicks();
  document.querySelectorAll('.seg-btn').forEach((b) =>
    b.addEventListener('click', () => {
      store.set({ mode: b.dataset.mode });
      document.querySelectorAll('.seg-btn').forEach((o) => o.classList.toggle('active', o === b));
    }),
  );
  store.subscribe(['model'], ({ model }) => {
    if (!model) return;
    plot.reset(boxOf(model.box));
    renderLegend(model);
  });
  store.subscribe(['field'], ({ field }) => {
    if (!field) return;
    plot.setGrid(field.grid, field.height, (v) => viridis((v - field.min) / (field.max - field.min || 1)));
    $('cb-min').textContent = fmt(field.min, 0);
    $('cb-max').textContent = fmt(field.max, 0);
    drawColorbar(field);
  });
  store.subscribe(['region'], showRegion);
  store.subscribe(['maps'], () => plot.invalidate()); // the base pose's marker
  store.subscribe(['motion', 'frame', 'keys', 'hover', 'hoverKey', 'dragKey'], () => plot.redraw());
  return plot;
}

// The cached layer: axes, trajectories, base pose, candidates (and, in the
// plot, the heat map and region).
function drawStatic(ctx, p) {
  const { model, maps, region } = store.state;
  if (!p || !model) return;
  plot.drawAxes(ctx, p);
  // Trajectories: each clip's points joined in order, coloured by clip.
  model.segments.forEach((seg, s) => {
    const points = clipLatent(model, s);
    ctx.globalAlpha = 0.85;
    polyline(ctx, points, 1.4, clipColor(s));
    ctx.globalAlpha = 1;
    for (const q of points) dot(ctx, ...plot.toPixel(q[0], q[1]), 2.6, clipColor(s));
  });
  if (maps?.base?.latent) {
    const [x, y] = plot.toPixel(maps.base.latent[0], maps.base.latent[1]);
    ring(ctx, x, y, 7, '#ffffff', 2);
    ctx.fillStyle = '#fff';
    ctx.font = '600 10px system-ui';
    ctx.fillText('base', x + 9, y - 6);
  }
  for (const c of region?.candidates?.slice(0, 9) || []) drawCandidate(ctx, c);
}

function drawCandidate(ctx, c) {
  const [x, y] = plot.toPixel(c.x[0], c.x[1]);
  ctx.fillStyle = '#ff4d94';
  ctx.strokeStyle = '#1a0a12';
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(x, y - 6);
  ctx.lineTo(x + 5, y);
  ctx.lineTo(x, y + 6);
  ctx.lineTo(x - 5, y);
  ctx.closePath();
  ctx.fill();
  ctx.stroke();
  ctx.fillStyle = '#fff';
  ctx.font = '600 10px system-ui';
  ctx.fillText(String(c.rank), x + 6, y + 4);
}

// Every repaint: the motion's path and marker (or the keys' preview), the
// keys, the cursor.
function drawDynamic(ctx, p) {
  const s = store.state;
  if (!p || !s.model) return;
  if (s.motion) {
    ctx.lineJoin = 'round';
    for (const [w, c] of [[4.5, 'rgba(0,0,0,0.6)'], [2, '#ffffff']]) polyline(ctx, s.motion.path, w, c);
    const [mx, my] = plot.toPixel(...motionPoint(s.motion, s.frame));
    dot(ctx, mx, my, 5.5, '#2ee6ff');
    ring(ctx, mx, my, 9, 'rgba(46,230,255,0.6)', 2);
  } else if (s.keys.length > 1) {
    // Preview: straight segments between keys.
    ctx.setLineDash([5, 5]);
    polyline(ctx, s.keys.map((k) => k.x), 1.5, 'rgba(255,255,255,0.7)');
    ctx.setLineDash([]);
  }
  const n = s.keys.length;
  s.keys.forEach((k, i) => {
    const [x, y] = plot.toPixel(k.x[0], k.x[1]);
    ctx.fillStyle = KEY_COLORS[keyRole(i, n)];
    ctx.strokeStyle = '#0b0c0e';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(x, y, 8.5, 0, Math.PI * 2);
    ctx.fill();
    ctx.stroke();
    if (i === s.dragKey || i === s.hoverKey) ring(ctx, x, y, 11.5, '#fff', 1.5);
    ctx.fillStyle = '#111';
    ctx.font = '700 10px system-ui';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText(keyLabel(i, n), x, y + 0.5);
    ctx.textAlign = 'start';
    ctx.textBaseline = 'alphabetic';
  });
  plot.drawCursor(ctx, s.hover);
}

function polyline(ctx, points, width, colour) {
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.beginPath();
  points.forEach((pt, i) => {
    const [x, y] = plot.toPixel(pt[0], pt[1]);
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  });
  ctx.stroke();
}

function showRegion({ region }) {
  if (region?.cells > 0) {
    const mask = new Uint8Array(region.mask.length);
    for (let i = 0; i < mask.length; i++) mask[i] = region.mask.charCodeAt(i) === 49 ? 1 : 0;
    plot.setOverlay(region.grid, mask, [255, 77, 148, 105]);
  } else {
    plot.setOverlay(0, null); // also redraws the candidates
  }
}

function keyAt(px) {
  const keys = store.state.keys;
  for (let i = keys.length - 1; i >= 0; i--) {
    const [x, y] = plot.toPixel(keys[i].x[0], keys[i].x[1]);
    if ((x - px[0]) ** 2 + (y - px[1]) ** 2 <= 100) return i;
  }
  return null;
}

function describeMove(x, px, e) {
  const s = store.state;
  if (s.dragKey != null) {
    s.keys[s.dragKey].x = x;
    store.set({ motion: null });
    store.notify('keys');
  }
  store.set({ hoverKey: keyAt(px) });
  const pt = nearestPoint(plot, s.model.latent, px[0], px[1]);
  plot.canvas.title = pt >= 0 ? pointName(s.model, pt) + (s.mode === 'base' || e.shiftKey ? ' (click: base pose)' : '') : '';
}

function installClicks() {
  plot.on('down', (x, px, e) => {
    const s = store.state;
    if (!s.model || !plot.inside(px[0], px[1])) return;
    const k = keyAt(px);
    if (k != null && !e.shiftKey && s.mode === 'key') {
      beginDrag(k);
      plot.canvas.setPointerCapture(e.pointerId);
      return;
    }
    if (s.mode === 'base' || e.shiftKey) {
      const pt = nearestPoint(plot, s.model.latent, px[0], px[1], 8);
      if (pt >= 0) setBase(frameSpec(s.model, pt));
      else toast('Click a training point (a dot on a trajectory) to make it the base pose.', 'info');
      return;
    }
    addKey(x);
  });
  plot.on('up', endDrag);
  plot.on('context', (x, px, e) => {
    const k = keyAt(px);
    if (k != null) {
      e.preventDefault();
      removeKey(k);
    }
  });
}

// Zoom (wheel) and pan (Alt-drag or middle button; arrow keys when focused);
// double-click or "0" resets.
function installZoomPan() {
  const canvas = plot.canvas;
  canvas.addEventListener('wheel', (e) => {
    if (!store.state.model) return;
    e.preventDefault();
    const r = canvas.getBoundingClientRect();
    plot.zoomAt(e.clientX - r.left, e.clientY - r.top, e.deltaY < 0 ? 0.8 : 1.25);
  }, { passive: false });
  let panFrom = null;
  canvas.addEventListener('pointerdown', (e) => {
    if (e.button === 1 || e.altKey) {
      panFrom = [e.clientX, e.clientY];
      e.preventDefault();
      e.stopImmediatePropagation();
    }
  }, true);
  window.addEventListener('pointermove', (e) => {
    if (!panFrom) return;
    plot.panBy(e.clientX - panFrom[0], e.clientY - panFrom[1]);
    panFrom = [e.clientX, e.clientY];
  });
  window.addEventListener('pointerup', () => (panFrom = null));
  canvas.addEventListener('dblclick', () => plot.resetView());
  canvas.addEventListener('keydown', (e) => {
    const step = 20;
    const moves = { ArrowLeft: [step, 0], ArrowRight: [-step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
    if (moves[e.key]) {
      plot.panBy(...moves[e.key]);
      e.preventDefault();
      e.stopPropagation();
    } else if (e.key === '+' || e.key === '=' || e.key === '-') {
      const p = plot.rect();
      plot.zoomAt(p.x + p.w / 2, p.y + p.h / 2, e.key === '-' ? 1.25 : 0.8);
    } else if (e.key === '0') plot.resetView();
  });
}

function renderLegend(model) {
  const host = $('legend');
  host.innerHTML = '';
  model.segments.forEach((seg, s) => {
    const el = document.createElement('span');
    // Clip names come from uploads: text nodes only, never markup.
    const line = document.createElement('span');
    line.className = 'line';
    line.style.background = clipColor(s);
    const rows = document.createElement('span');
    rows.className = 'muted';
    rows.textContent = `(${seg.rows})`;
    el.append(line, document.createTextNode(`${seg.name} `), rows);
    el.title = `${seg.name}: training rows ${seg.first_row}..${seg.first_row + seg.rows - 1}`;
    host.appendChild(el);
  });
}

function drawColorbar(field) {
  const c = $('cb');
  c.width = 120;
  c.height = 18;
  const ctx = c.getContext('2d');
  for (let i = 0; i < 120; i++) {
    const [r, g, b] = viridis(i / 119);
    ctx.fillStyle = `rgb(${r},${g},${b})`;
    ctx.fillRect(i, 0, 1, 10);
  }
  // Ticks at the quarters of the range.
  ctx.fillStyle = '#c9d1d9';
  ctx.font = '8px system-ui';
  ctx.textAlign = 'center';
  for (let q = 0; q <= 4; q++) {
    const x = Math.min(119, Math.round((q / 4) * 119));
    ctx.fillRect(x, 10, 1, 3);
    if (q === 1 || q === 2 || q === 3) ctx.fillText(fmt(field.min + (q / 4) * (field.max - field.min), 0), x, 18);
  }
}
