// The latent picture: the height h(x) as a heat map with its colour bar, the
// clips' trajectories and legend, the query region and candidates, the keys,
// the motion's path; clicks add and drag keys or pick the base pose; the
// wheel, Alt-drag and the arrow keys zoom and pan.
import { viridis, clipColor, KEY_COLORS } from './colors.js';
import { $, fmt, toast } from './dom.js';
import { beginDrag, endDrag, addKey, insertKey, removeKey, undoLastAdd } from './keys_panel.js';
import { setBase } from './maps_panel.js';
import { boxOf, clipLatent, frameSpec, keyLabel, keyRole, motionPoint, pointName } from './model_util.js';
import { GridPlot, nearestPoint, ring, dot } from './plot.js';
import { installHover, showPoseAt } from './pose_view.js';
import { store } from './store.js';

let plot = null;

export function mountLatentPanel() {
  plot = new GridPlot($('latent'), { margin: { l: 38, r: 12, t: 12, b: 26 } });
  plot.onDrawStatic = drawStatic;
  plot.onDraw = drawDynamic;
  installHover(plot, describeMove);
  installZoomPan();
  installClicks();
  installKeyboard();
  document.querySelectorAll('.seg-btn').forEach((b) => b.addEventListener('click', () => store.set({ mode: b.dataset.mode })));
  // The toggle says which mode is on to assistive technology too (aria-checked).
  store.subscribe(['mode'], ({ mode }) => document.querySelectorAll('.seg-btn').forEach((o) => {
    o.classList.toggle('active', o.dataset.mode === mode);
    o.setAttribute('aria-checked', String(o.dataset.mode === mode));
  }));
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
    $('colorbar').title = `Height h(x) from ${fmt(field.min, 1)} to ${fmt(field.max, 1)}: high where the model is confident`;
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
  // Zoomed or panned, nothing is drawn outside the plot frame (item 11).
  ctx.save();
  clipTo(ctx, p);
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
  for (const c of region?.candidates?.slice(0, 9) || []) drawCandidate(ctx, c, region.exact === false);
  ctx.restore();
}

function clipTo(ctx, p) {
  ctx.beginPath();
  ctx.rect(p.x, p.y, p.w, p.h);
  ctx.clip();
}

// An exact answer is a filled ◆ with its rank; a nearest match (no exact
// answer) an outlined ◆ with "≈rank" and how many level steps it is off, so
// the two never look alike (item 5).
function drawCandidate(ctx, c, approximate) {
  const [x, y] = plot.toPixel(c.x[0], c.x[1]);
  ctx.beginPath();
  ctx.moveTo(x, y - 6);
  ctx.lineTo(x + 5, y);
  ctx.lineTo(x, y + 6);
  ctx.lineTo(x - 5, y);
  ctx.closePath();
  if (approximate) {
    ctx.strokeStyle = '#1a0a12';
    ctx.lineWidth = 4;
    ctx.stroke();
    ctx.strokeStyle = '#ffd591';
    ctx.lineWidth = 2;
    ctx.stroke();
  } else {
    ctx.fillStyle = '#ff4d94';
    ctx.strokeStyle = '#1a0a12';
    ctx.lineWidth = 1;
    ctx.fill();
    ctx.stroke();
  }
  ctx.font = '600 10px system-ui';
  const label = approximate ? `≈${c.rank} (${c.worst_steps ?? '?'} off)` : String(c.rank);
  ctx.lineWidth = 3;
  ctx.strokeStyle = 'rgba(0,0,0,0.75)';
  ctx.strokeText(label, x + 7, y + 4);
  ctx.fillStyle = approximate ? '#ffd591' : '#fff';
  ctx.fillText(label, x + 7, y + 4);
}

// Every repaint: the motion's path and marker (or the keys' preview), the
// keys, the cursor.
function drawDynamic(ctx, p) {
  const s = store.state;
  if (!p || !s.model) return;
  ctx.save();
  clipTo(ctx, p);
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
    // A key made from a nearest match stays marked: a dashed ring and ≈.
    if (k.approx) {
      ctx.setLineDash([3, 3]);
      ring(ctx, x, y, 13, '#ffd591', 1.5);
      ctx.setLineDash([]);
      ctx.fillStyle = '#ffd591';
      ctx.font = '700 11px system-ui';
      ctx.fillText('≈', x + 12, y - 9);
    }
    ctx.fillStyle = '#111';
    ctx.font = '700 10px system-ui';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText(keyLabel(i, n), x, y + 0.5);
    ctx.textAlign = 'start';
    ctx.textBaseline = 'alphabetic';
  });
  ctx.restore();
  plot.drawCursor(ctx, s.hover ?? (document.activeElement === plot.canvas ? kbCursor : null));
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

function describeMove(x, px) {
  const s = store.state;
  if (s.dragKey != null) {
    const k = s.keys[s.dragKey];
    k.x = x;
    delete k.spec; // moved: no longer the exact frame or the nearest match
    delete k.approx;
    store.set({ motion: null });
    store.notify('keys');
  }
  kbCursor = x;
  store.set({ hoverKey: keyAt(px) });
  const pt = nearestPoint(plot, s.model.latent, px[0], px[1]);
  plot.canvas.title = pt >= 0 ? pointName(s.model, pt) + (s.mode === 'base' ? ' (click: base pose)' : '') : '';
}

// A candidate ◆ under the pixel: a click there makes a key exactly at it,
// marked approximate when the answer is a nearest match.
function candidateAt(px) {
  const region = store.state.region;
  for (const c of region?.candidates?.slice(0, 9) || []) {
    const [x, y] = plot.toPixel(c.x[0], c.x[1]);
    if ((x - px[0]) ** 2 + (y - px[1]) ** 2 <= 64) return { c, approximate: region.exact === false };
  }
  return null;
}

// A key at latent point x (pixel px): on a ◆ it takes the candidate's point.
function placeKey(x, px, insert) {
  const hit = px ? candidateAt(px) : null;
  const at = hit ? [...hit.c.x] : x;
  const approx = hit?.approximate ? { rank: hit.c.rank, steps: hit.c.worst_steps ?? null } : null;
  (insert ? insertKey : addKey)(at, approx);
}

// From the keyboard (radius Infinity) the nearest training point wins.
function pickBaseAt(px, radius = 8) {
  const s = store.state;
  const pt = nearestPoint(plot, s.model.latent, px[0], px[1], radius);
  if (pt >= 0) setBase(frameSpec(s.model, pt));
  else toast('Click a training point (a dot on a trajectory) to make it the base pose.', 'info');
}

let lastDown = null; // the previous press, to tell a double-click
function installClicks() {
  plot.on('down', (x, px, e) => {
    const s = store.state;
    if (!s.model || !plot.inside(px[0], px[1])) return;
    // The second press of a double-click resets the view (dblclick below):
    // it adds nothing, and the key the first press added goes again (item 11).
    const now = performance.now();
    const second = lastDown && now - lastDown.t < 450 && Math.hypot(px[0] - lastDown.px[0], px[1] - lastDown.px[1]) < 6;
    lastDown = second ? null : { t: now, px };
    if (second) {
      undoLastAdd(450);
      return;
    }
    const k = keyAt(px);
    if (k != null && !e.shiftKey && s.mode === 'key') {
      beginDrag(k);
      plot.canvas.setPointerCapture(e.pointerId);
      return;
    }
    if (s.mode === 'base') pickBaseAt(px);
    else placeKey(x, px, e.shiftKey);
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

// Zoom (wheel, once the picture has the focus: a click or Tab; else the
// wheel scrolls the page, item 11) and pan (Alt-drag or middle button);
// double-click resets.
function installZoomPan() {
  const canvas = plot.canvas;
  canvas.addEventListener('wheel', (e) => {
    if (!store.state.model || document.activeElement !== canvas) return;
    e.preventDefault();
    plot.zoomAt(e.offsetX, e.offsetY, e.deltaY < 0 ? 0.8 : 1.25);
  }, { passive: false });
  let panFrom = null;
  canvas.addEventListener('pointerdown', (e) => {
    canvas.focus({ preventScroll: true });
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
}

// The keyboard cursor of the focused picture (a latent point): arrows move
// it and show its pose, K / Enter adds a key there, Shift+K inserts one, B
// makes the nearest training point the base; Shift+arrows pan, + / - zoom,
// 0 resets (item 12).  The mouse cursor, when on the picture, is used instead.
let kbCursor = null;
function installKeyboard() {
  const canvas = plot.canvas;
  const centre = () => {
    const p = plot.rect();
    return plot.toLatent(p.x + p.w / 2, p.y + p.h / 2);
  };
  canvas.addEventListener('focus', () => {
    if (!kbCursor && plot.box) kbCursor = centre();
    plot.redraw();
  });
  canvas.addEventListener('blur', () => plot.redraw());
  canvas.addEventListener('keydown', (e) => {
    const s = store.state;
    if (!s.model || e.ctrlKey || e.metaKey) return;
    const at = s.hover ?? kbCursor ?? centre();
    const step = 12;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    const key = e.key.toLowerCase();
    if (moves[e.key]) {
      const [dx, dy] = moves[e.key];
      if (e.shiftKey) plot.panBy(-dx, -dy);
      else {
        const [px, py] = plot.toPixel(at[0], at[1]);
        kbCursor = plot.toLatent(px + dx, py + dy);
        store.set({ hover: null });
        showPoseAt(kbCursor);
        plot.redraw();
      }
    } else if (key === 'k' || e.key === 'Enter') placeKey([...at], plot.toPixel(at[0], at[1]), e.shiftKey);
    else if (key === 'b') pickBaseAt(plot.toPixel(at[0], at[1]), Infinity);
    else if (e.key === '+' || e.key === '=' || e.key === '-') {
      const p = plot.rect();
      plot.zoomAt(p.x + p.w / 2, p.y + p.h / 2, e.key === '-' ? 1.25 : 0.8);
    } else if (e.key === '0') plot.resetView();
    else return;
    e.preventDefault();
    e.stopPropagation();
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

// The colour bar; its ticks are text in the page (11 px, readable), not
// 8 px canvas text (item 16).
function drawColorbar(field) {
  const c = $('cb');
  c.width = 120;
  c.height = 10;
  const ctx = c.getContext('2d');
  for (let i = 0; i < 120; i++) {
    const [r, g, b] = viridis(i / 119);
    ctx.fillStyle = `rgb(${r},${g},${b})`;
    ctx.fillRect(i, 0, 1, 10);
  }
  const ticks = $('cb-ticks');
  ticks.replaceChildren();
  for (const q of [1, 2, 3]) {
    const t = document.createElement('span');
    t.style.left = `${(q / 4) * 100}%`;
    t.textContent = fmt(field.min + (q / 4) * (field.max - field.min), 0);
    ticks.appendChild(t);
  }
}
