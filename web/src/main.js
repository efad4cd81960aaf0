// posemap studio: the page served by `posemap serve`.  Everything the page
// shows comes from the JSON API (docs/api.md); this file wires the panels.
import { getJson, postJson, postText, del, latestOnly } from './api.js';
import { viridis, clipColor, PART_COLORS, PART_TITLES, LEVEL_NAMES, KEY_COLORS } from './colors.js';
import { GridPlot, nearestPoint } from './plot.js';
import { Viewer } from './viewer.js';
import { ObjectiveCurve } from './curve.js';

const $ = (id) => document.getElementById(id);
const GRID = 100;

const state = {
  model: null, // /api/model
  field: null, // /api/latent/grid
  maps: null, // /api/maps
  base: 'mean',
  labels: [0, 0, 0, 0, 0],
  levels: 5,
  thresholdP: 1,
  normalize: 'balanced',
  defaults: null, // /api/status defaults (the same as the CLI's)
  modelId: null, // the summary's id (model revision) of the model shown
  undo: [], // [{keys, motion}] before each key edit
  region: null, // /api/query answer
  keys: [], // [{x: [x, y], h}]
  motion: null, // /api/synth answer + decoded arrays
  hover: null, // [x, y] under the cursor
  hoverPose: null,
  mode: 'key',
  playing: false,
  frame: 0,
  job: null,
};

// Measurements the browser tests read (no assertions on them there).
const stats = { hover: [], maps: [], query: [], poseFetch: [], mapsFetch: [], render: [], poseRequests: 0 };
window.studio = { state, stats };

// ------------------------------------------------------- session state
// The user's work (base, labels, keys, form) survives reload and Back:
// kept in localStorage, per server origin.
const SESSION_KEY = 'posemap-studio-session';
const FORM_IDS = ['opt-every', 'opt-encoding', 'opt-iterations', 'opt-optimizer', 'opt-bc', 'opt-dynamics', 'opt-continue', 'opt-path', 'opt-tempo', 'opt-fps', 'opt-smooth'];
function saveSession() {
  if (!window.studio?.ready) return;
  const form = {};
  for (const id of FORM_IDS) {
    const el = document.getElementById(id);
    form[id] = el.type === 'checkbox' ? el.checked : el.value;
  }
  const data = {
    base: state.base, labels: state.labels, levels: state.levels, thresholdP: state.thresholdP,
    normalize: state.normalize, keys: state.keys.map((k) => ({ x: k.x, model: k.model })), modelId: state.modelId, form,
    ranges: typeof clipRanges === 'undefined' ? {} : clipRanges,
  };
  try {
    localStorage.setItem(SESSION_KEY, JSON.stringify(data));
  } catch {
    /* storage full or disabled: the page still works */
  }
}
function loadSession() {
  try {
    return JSON.parse(localStorage.getItem(SESSION_KEY) || 'null');
  } catch {
    return null;
  }
}
function restoreForm(session) {
  if (!session?.form) return;
  for (const id of FORM_IDS) {
    const el = document.getElementById(id);
    if (!(id in session.form)) continue;
    if (el.type === 'checkbox') el.checked = !!session.form[id];
    else el.value = session.form[id];
  }
}
for (const id of FORM_IDS) document.getElementById(id).addEventListener('change', () => saveSession());

// ---------------------------------------------------------------- helpers
function toast(message, kind = 'error') {
  const t = $('toast');
  t.textContent = message;
  t.className = `toast show ${kind === 'info' ? 'info' : ''}`;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => (t.className = 'toast'), kind === 'info' ? 2500 : 6000);
}
// Text for innerHTML templates (clip names come from uploads).
const esc = (t) => String(t).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
const fmt = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : '—');
const keyRole = (i, n) => (i === 0 ? 'start' : i === n - 1 && n > 1 ? 'end' : 'target');
const keyLabel = (i, n) => (i === 0 ? 'S' : i === n - 1 && n > 1 ? 'E' : String(i));
function segmentOfRow(row) {
  const segs = state.model.segments;
  for (let s = 0; s < segs.length; s++) {
    if (row >= segs[s].first_row && row < segs[s].first_row + segs[s].rows) return s;
  }
  return -1;
}
const boxOf = (b) => ({ min: [b.x0, b.y0], max: [b.x1, b.y1] });

// ---------------------------------------------------------------- views
const viewer = new Viewer($('viewer'));
const latentPlot = new GridPlot($('latent'), { margin: { l: 38, r: 12, t: 12, b: 26 } });
const curve = new ObjectiveCurve($('curve'));
const mapPlots = [];
const mapSelects = [];

function buildMaps() {
  const host = $('maps');
  host.innerHTML = '';
  for (let p = 0; p < 5; p++) {
    const card = document.createElement('div');
    card.className = 'map';
    card.innerHTML = `<div class="map-title"><span class="swatch" style="background:${PART_COLORS[p]}"></span>${PART_TITLES[p]}</div>
      <canvas data-part="${p}" title="${PART_TITLES[p]}: bright = similar to the base pose, dark = different. Click a training point to make it the base."></canvas>
      <select data-part="${p}" title="Label for the ${PART_TITLES[p].toLowerCase()}: L1 = very different … L${state.levels} = very similar, L0 = any"></select>`;
    host.appendChild(card);
    const plot = new GridPlot(card.querySelector('canvas'), { margin: { l: 2, r: 2, t: 2, b: 2 } });
    plot.smooth = false;
    plot.part = p;
    plot.onDraw = (ctx) => drawMapOverlays(plot, ctx);
    plot.onDrawStatic = (ctx) => drawMapStatic(plot, ctx);
    installHover(plot, 'map');
    mapPlots.push(plot);
    const sel = card.querySelector('select');
    sel.addEventListener('change', () => {
      state.labels[p] = Number(sel.value);
      sel.classList.toggle('set', state.labels[p] !== 0);
      refreshMapOverlays();
      runQuery();
      saveSession();
    });
    mapSelects.push(sel);
  }
  fillLabelOptions();
}

function renderLevelLegend() {
  const B = state.levels;
  const host = $('level-legend');
  host.innerHTML = '<span class="muted small">levels:</span>';
  for (let L = 1; L <= B; L++) {
    const g = Math.round(18 + ((L - 1) / Math.max(1, B - 1)) * 222);
    const el = document.createElement('span');
    el.className = 'lv';
    el.innerHTML = `<span class="sw" style="background:rgb(${g},${g},${g})"></span>${B === 5 ? LEVEL_NAMES[L] : `L${L}`}`;
    host.appendChild(el);
  }
  const note = document.createElement('span');
  note.className = 'muted small';
  note.textContent = state.normalize === 'balanced' ? ' (each level: 1/' + B + ' of the captured poses)' : ` (eq. 10 over ${state.normalize})`;
  host.appendChild(note);
}

function fillLabelOptions() {
  const B = state.levels;
  mapSelects.forEach((sel, p) => {
    sel.innerHTML = '';
    for (let L = 0; L <= B; L++) {
      const o = document.createElement('option');
      o.value = L;
      o.textContent = B === 5 ? LEVEL_NAMES[L] : L === 0 ? 'L0 · any' : `L${L}${L === 1 ? ' · darkest' : L === B ? ' · brightest' : ''}`;
      sel.appendChild(o);
    }
    if (state.labels[p] > B) state.labels[p] = 0;
    sel.value = state.labels[p];
    sel.classList.toggle('set', state.labels[p] !== 0);
  });
  renderLevelLegend();
}

// ------------------------------------------------------- latent picture
latentPlot.onDrawStatic = (ctx, p) => {
  if (!p || !state.model) return;
  drawAxes(ctx, p);
  const m = state.model;
  // Trajectories: each clip's points joined in order, coloured by clip.
  m.segments.forEach((seg, s) => {
    ctx.strokeStyle = clipColor(s);
    ctx.globalAlpha = 0.85;
    ctx.lineWidth = 1.4;
    ctx.beginPath();
    for (let r = seg.first_row; r < seg.first_row + seg.rows; r++) {
      const [x, y] = latentPlot.toPixel(m.latent[r][0], m.latent[r][1]);
      if (r === seg.first_row) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    }
    ctx.stroke();
    ctx.globalAlpha = 1;
    ctx.fillStyle = clipColor(s);
    for (let r = seg.first_row; r < seg.first_row + seg.rows; r++) {
      const [x, y] = latentPlot.toPixel(m.latent[r][0], m.latent[r][1]);
      ctx.beginPath();
      ctx.arc(x, y, 2.6, 0, Math.PI * 2);
      ctx.fill();
    }
  });
  // Base pose marker.
  const base = state.maps?.base;
  if (base?.latent) {
    const [x, y] = latentPlot.toPixel(base.latent[0], base.latent[1]);
    ring(ctx, x, y, 7, '#ffffff', 2);
    ctx.fillStyle = '#fff';
    ctx.font = '600 10px system-ui';
    ctx.fillText('base', x + 9, y - 6);
  }
  // Query candidates.
  if (state.region?.candidates) {
    state.region.candidates.slice(0, 9).forEach((c) => {
      const [x, y] = latentPlot.toPixel(c.x[0], c.x[1]);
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
    });
  }
};

latentPlot.onDraw = (ctx, p) => {
  if (!p || !state.model) return;
  // Generated path and the playback marker.
  if (state.motion) {
    const path = state.motion.path;
    ctx.lineJoin = 'round';
    for (const [w, c] of [[4.5, 'rgba(0,0,0,0.6)'], [2, '#ffffff']]) {
      ctx.strokeStyle = c;
      ctx.lineWidth = w;
      ctx.beginPath();
      path.forEach((pt, i) => {
        const [x, y] = latentPlot.toPixel(pt[0], pt[1]);
        if (i === 0) ctx.moveTo(x, y);
        else ctx.lineTo(x, y);
      });
      ctx.stroke();
    }
    const f = Math.min(path.length - 1, Math.max(0, Math.floor(state.frame)));
    const [mx, my] = latentPlot.toPixel(path[f][0], path[f][1]);
    ctx.fillStyle = '#2ee6ff';
    ctx.beginPath();
    ctx.arc(mx, my, 5.5, 0, Math.PI * 2);
    ctx.fill();
    ring(ctx, mx, my, 9, 'rgba(46,230,255,0.6)', 2);
  } else if (state.keys.length > 1) {
    // Preview: straight segments between keys.
    ctx.setLineDash([5, 5]);
    ctx.strokeStyle = 'rgba(255,255,255,0.7)';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    state.keys.forEach((k, i) => {
      const [x, y] = latentPlot.toPixel(k.x[0], k.x[1]);
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.setLineDash([]);
  }
  // Key points.
  const n = state.keys.length;
  state.keys.forEach((k, i) => {
    const [x, y] = latentPlot.toPixel(k.x[0], k.x[1]);
    ctx.fillStyle = KEY_COLORS[keyRole(i, n)];
    ctx.strokeStyle = '#0b0c0e';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(x, y, 8.5, 0, Math.PI * 2);
    ctx.fill();
    ctx.stroke();
    if (i === state.dragKey || i === state.hoverKey) ring(ctx, x, y, 11.5, '#fff', 1.5);
    ctx.fillStyle = '#111';
    ctx.font = '700 10px system-ui';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText(keyLabel(i, n), x, y + 0.5);
    ctx.textAlign = 'start';
    ctx.textBaseline = 'alphabetic';
  });
  // Cursor.
  if (state.hover) {
    const [x, y] = latentPlot.toPixel(state.hover[0], state.hover[1]);
    if (latentPlot.inside(x, y, 0)) crosshair(ctx, x, y, p);
  }
};

function ring(ctx, x, y, r, colour, w) {
  ctx.strokeStyle = colour;
  ctx.lineWidth = w;
  ctx.beginPath();
  ctx.arc(x, y, r, 0, Math.PI * 2);
  ctx.stroke();
}

// The hover crosshair over a plot rectangle p: white on the latent
// picture, cyan on the pose maps.
function crosshair(ctx, x, y, p, line = 'rgba(255,255,255,0.35)', dot = '#ffffff', r = 5) {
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

function drawAxes(ctx, p) {
  const b = latentPlot.box;
  ctx.strokeStyle = '#3a4048';
  ctx.lineWidth = 1;
  ctx.strokeRect(p.x + 0.5, p.y + 0.5, p.w - 1, p.h - 1);
  ctx.fillStyle = '#8b939d';
  ctx.font = '10px system-ui';
  const ticks = (lo, hi) => {
    const span = hi - lo;
    const step = Math.pow(10, Math.floor(Math.log10(span / 4)));
    const s = span / step > 20 ? step * 5 : span / step > 8 ? step * 2 : step;
    const out = [];
    for (let v = Math.ceil(lo / s) * s; v <= hi + 1e-12; v += s) out.push(v);
    return out;
  };
  for (const v of ticks(b.min[0], b.max[0])) {
    const [x] = latentPlot.toPixel(v, b.min[1]);
    ctx.fillRect(x, p.y + p.h, 1, 4);
    ctx.textAlign = 'center';
    ctx.fillText(v.toFixed(1), x, p.y + p.h + 15);
  }
  for (const v of ticks(b.min[1], b.max[1])) {
    const [, y] = latentPlot.toPixel(b.min[0], v);
    ctx.fillRect(p.x - 4, y, 4, 1);
    ctx.textAlign = 'right';
    ctx.fillText(v.toFixed(1), p.x - 6, y + 3);
  }
  ctx.textAlign = 'start';
}

function drawMapStatic(plot, ctx) {
  if (!state.model) return;
  const m = state.model;
  m.segments.forEach((seg, s) => {
    ctx.fillStyle = clipColor(s);
    for (let r = seg.first_row; r < seg.first_row + seg.rows; r++) {
      const [x, y] = plot.toPixel(m.latent[r][0], m.latent[r][1]);
      ctx.fillRect(x - 1, y - 1, 2, 2);
    }
  });
  const base = state.maps?.base;
  if (base?.latent) {
    const [x, y] = plot.toPixel(base.latent[0], base.latent[1]);
    ring(ctx, x, y, 5, '#ff4d94', 2);
  }
}

function drawMapOverlays(plot, ctx) {
  if (!state.model) return;
  if (state.hover && plot.inside(...plot.toPixel(state.hover[0], state.hover[1]), 0)) {
    const [x, y] = plot.toPixel(state.hover[0], state.hover[1]);
    crosshair(ctx, x, y, plot.rect(), 'rgba(46,230,255,0.55)', '#2ee6ff', 4);
  }
  if (state.motion) {
    const f = Math.min(state.motion.path.length - 1, Math.max(0, Math.floor(state.frame)));
    const pt = state.motion.path[f];
    const [x, y] = plot.toPixel(pt[0], pt[1]);
    ctx.fillStyle = '#2ee6ff';
    ctx.beginPath();
    ctx.arc(x, y, 3, 0, Math.PI * 2);
    ctx.fill();
  }
}

function redrawAll() {
  latentPlot.redraw();
  for (const p of mapPlots) p.redraw();
}

// ------------------------------------------------------- hover & clicks
const requestPose = latestOnly(async ({ at, t0 }) => {
  stats.poseRequests++;
  const tf = performance.now();
  // channels=0: the hover draws joint positions only (a smaller answer).
  const pose = await getJson(`/api/pose?x=${at[0]}&y=${at[1]}&channels=0`);
  stats.poseFetch.push(performance.now() - tf);
  state.hoverPose = pose;
  if (!state.hover) return; // the pointer left meanwhile
  viewer.setPose(pose.positions, { centre: true, root: state.model.root });
  const near = nearestRow(at);
  $('readout').textContent = `x ${fmt(at[0])}, y ${fmt(at[1])} · h ${fmt(pose.height, 1)}${near >= 0 ? ` · nearest: ${pointName(near)}` : ''}`;
  $('pose-caption').textContent = `f(x) at (${fmt(at[0])}, ${fmt(at[1])})`;
  await viewer.rendered();
  stats.hover.push(performance.now() - t0);
  if (stats.hover.length > 500) stats.hover.shift();
});

function installHover(plot, kind) {
  plot.on('move', (x, px, e) => {
    if (!state.model) return;
    if (!plot.inside(px[0], px[1]) && state.dragKey == null) {
      if (state.hover) {
        state.hover = null;
        redrawAll();
        showMotionFrame();
      }
      return;
    }
    if (kind === 'latent' && state.dragKey != null) {
      state.keys[state.dragKey].x = x;
      state.motion = null;
      renderKeys();
    }
    state.hover = x;
    if (kind === 'latent') {
      const k = keyAt(px);
      if (k !== state.hoverKey) {
        state.hoverKey = k;
        renderKeys();
      }
      const pt = nearestPoint(plot, state.model.latent, px[0], px[1]);
      plot.canvas.title = pt >= 0 ? pointName(pt) + (state.mode === 'base' || e.shiftKey ? ' (click: base pose)' : '') : '';
    } else {
      const pt = nearestPoint(plot, state.model.latent, px[0], px[1], 5);
      plot.canvas.title = pt >= 0 ? `${pointName(pt)} (click: base pose)` : `${PART_TITLES[plot.part]}`;
    }
    // The pose request first: the six canvases redraw while it is in flight.
    requestPose({ at: x, t0: performance.now() });
    redrawAll();
  });
  plot.on('leave', () => {
    if (state.dragKey != null) return;
    state.hover = null;
    state.hoverKey = null;
    redrawAll();
    showMotionFrame();
  });
  if (kind === 'map') {
    plot.on('down', (x, px) => {
      const pt = nearestPoint(plot, state.model.latent, px[0], px[1], 6);
      if (pt >= 0) setBase(`frame:${segmentOfRow(pt)}:${pt - state.model.segments[segmentOfRow(pt)].first_row}`);
    });
  }
}

// The training row nearest to a latent point (in latent units).
function nearestRow(at) {
  const X = state.model?.latent;
  if (!X) return -1;
  let best = -1;
  let bd = Infinity;
  for (let i = 0; i < X.length; i++) {
    const d = (X[i][0] - at[0]) ** 2 + (X[i][1] - at[1]) ** 2;
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  return best;
}

function pointName(row) {
  const s = segmentOfRow(row);
  const seg = state.model.segments[s];
  return `${seg.name} · frame ${row - seg.first_row} (row ${row})`;
}

function keyAt(px) {
  for (let i = state.keys.length - 1; i >= 0; i--) {
    const [x, y] = latentPlot.toPixel(state.keys[i].x[0], state.keys[i].x[1]);
    if ((x - px[0]) ** 2 + (y - px[1]) ** 2 <= 100) return i;
  }
  return null;
}

installHover(latentPlot, 'latent');
// Zoom (wheel) and pan (Alt-drag or middle button; arrow keys when focused);
// double-click or "0" resets.
latentPlot.canvas.addEventListener('wheel', (e) => {
  if (!state.model) return;
  e.preventDefault();
  const r = latentPlot.canvas.getBoundingClientRect();
  latentPlot.zoomAt(e.clientX - r.left, e.clientY - r.top, e.deltaY < 0 ? 0.8 : 1.25);
}, { passive: false });
let panFrom = null;
latentPlot.canvas.addEventListener('pointerdown', (e) => {
  if (e.button === 1 || e.altKey) {
    panFrom = [e.clientX, e.clientY];
    e.preventDefault();
    e.stopImmediatePropagation();
  }
}, true);
window.addEventListener('pointermove', (e) => {
  if (!panFrom) return;
  latentPlot.panBy(e.clientX - panFrom[0], e.clientY - panFrom[1]);
  panFrom = [e.clientX, e.clientY];
});
window.addEventListener('pointerup', () => (panFrom = null));
latentPlot.canvas.addEventListener('dblclick', () => latentPlot.resetView());
latentPlot.canvas.addEventListener('keydown', (e) => {
  const step = 20;
  const moves = { ArrowLeft: [step, 0], ArrowRight: [-step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
  if (moves[e.key]) {
    latentPlot.panBy(...moves[e.key]);
    e.preventDefault();
    e.stopPropagation();
  } else if (e.key === '+' || e.key === '=' || e.key === '-') {
    const p = latentPlot.rect();
    latentPlot.zoomAt(p.x + p.w / 2, p.y + p.h / 2, e.key === '-' ? 1.25 : 0.8);
  } else if (e.key === '0') latentPlot.resetView();
});
window.studio.zoomLatent = (f) => {
  const p = latentPlot.rect();
  latentPlot.zoomAt(p.x + p.w / 2, p.y + p.h / 2, f);
};
window.studio.latentView = () => latentPlot.box;
// For the browser tests: the canvas pixel (CSS px) of a latent point.
window.studio.latentPixel = (x, y) => latentPlot.toPixel(x, y);
window.studio.viewerRenderMs = () => viewer.lastRenderMs;
window.studio.plotDrawMs = () => GridPlot.drawMs.slice();
window.studio.latentRect = () => latentPlot.rect();
latentPlot.on('down', (x, px, e) => {
  if (!state.model || !latentPlot.inside(px[0], px[1])) return;
  const k = keyAt(px);
  if (k != null && !e.shiftKey && state.mode === 'key') {
    state.dragKey = k;
    state.dragFrom = { keys: state.keys.map((q) => ({ ...q, x: [...q.x] })), motion: state.motion };
    latentPlot.canvas.setPointerCapture(e.pointerId);
    return;
  }
  if (state.mode === 'base' || e.shiftKey) {
    const pt = nearestPoint(latentPlot, state.model.latent, px[0], px[1], 8);
    if (pt >= 0) {
      const s = segmentOfRow(pt);
      setBase(`frame:${s}:${pt - state.model.segments[s].first_row}`);
    } else {
      toast('Click a training point (a dot on a trajectory) to make it the base pose.', 'info');
    }
    return;
  }
  addKey(x);
});
latentPlot.on('up', () => {
  if (state.dragKey != null) {
    const k = state.keys[state.dragKey];
    if (state.dragFrom) state.undo.push(state.dragFrom);
    state.dragFrom = null;
    $('undo').disabled = state.undo.length === 0;
    state.dragKey = null;
    updateKeyHeight(k);
    renderKeys();
  }
});
latentPlot.on('context', (x, px, e) => {
  const k = keyAt(px);
  if (k != null) {
    e.preventDefault();
    removeKey(k);
  }
});
document.querySelectorAll('.seg-btn').forEach((b) =>
  b.addEventListener('click', () => {
    state.mode = b.dataset.mode;
    document.querySelectorAll('.seg-btn').forEach((o) => o.classList.toggle('active', o === b));
  }),
);

// ------------------------------------------------------------ model load
async function loadModel() {
  $('latent-busy').hidden = false;
  const m = await getJson('/api/model');
  const changed = state.modelId != null && m.id !== state.modelId;
  state.model = m;
  state.modelId = m.id;
  state.motion = null;
  state.region = null;
  state.field = null;
  state.maps = null;
  stopPlayback();
  // Keys survive a model change but are marked as placed on the older model
  // (their latent points mean other poses now) until the user keeps them.
  for (const k of state.keys) if (k.model == null) k.model = m.id;
  $('model-status').textContent = `${m.segments.length} clips · ${m.frames} frames · D = ${m.features} · ${m.encoding}`;
  $('model-status').classList.add('ready');
  $('save-model').classList.remove('disabled');
  $('latent-empty').style.display = 'none';
  viewer.setSkeleton({ parents: m.parents, part_of_joint: m.part_of_joint, size: m.size, ground: m.ground, top: m.top, root: m.root });
  const box = boxOf(m.box);
  // Until the new heat map and maps arrive, nothing of the old model shows.
  latentPlot.setGrid(2, [0, 0, 0, 0], () => [12, 13, 15]);
  latentPlot.setOverlay(0, null);
  for (const p of mapPlots) {
    p.setGrid(2, [0, 0, 0, 0], () => [12, 13, 15]);
    p.setOverlay(0, null);
  }
  latentPlot.setBox(box);
  for (const p of mapPlots) p.setBox(box);
  renderLegend();
  renderClipChooser();
  const field = await getJson(`/api/latent/grid?grid=${GRID}`);
  state.field = field;
  latentPlot.setGrid(field.grid, field.height, (v) => viridis((v - field.min) / (field.max - field.min || 1)));
  $('cb-min').textContent = fmt(field.min, 0);
  $('cb-max').textContent = fmt(field.max, 0);
  drawColorbar();
  renderKeys();
  const first = m.segments[0];
  const baseOk = !state.base.startsWith('frame:') || !changed ? state.base : 'mean';
  await setBase(baseOk).catch(() => setBase('mean'));
  $('latent-busy').hidden = true;
  // Show a pose at once: the first training frame.
  const pose = await getJson(`/api/pose?x=${m.latent[first.first_row][0]}&y=${m.latent[first.first_row][1]}`);
  viewer.setPose(pose.positions, { centre: true, root: m.root });
  $('pose-caption').textContent = `${first.name} · frame 0`;
  if (changed && state.keys.length) toast('The model changed: the keys were placed on the older model (see the key list).', 'info');
  saveSession();
}

function renderLegend() {
  const host = $('legend');
  host.innerHTML = '';
  state.model.segments.forEach((seg, s) => {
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

function drawColorbar() {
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
  const f = state.field;
  ctx.fillStyle = '#c9d1d9';
  ctx.font = '8px system-ui';
  ctx.textAlign = 'center';
  for (let q = 0; q <= 4; q++) {
    const x = Math.min(119, Math.round((q / 4) * 119));
    ctx.fillRect(x, 10, 1, 3);
    if (f && (q === 1 || q === 2 || q === 3)) ctx.fillText(fmt(f.min + (q / 4) * (f.max - f.min), 0), x, 18);
  }
}

// The parts in the order of the labels and the maps (docs/api.md: JSON keyed
// by part name).
const PART_KEYS = ['right_leg', 'left_leg', 'right_arm', 'left_arm', 'body'];
// Query answers give a candidate's levels by part name; the page indexes them
// in label order.
function withLevelArrays(ans) {
  const toArray = (c) => (Array.isArray(c.level) ? c : { ...c, level: PART_KEYS.map((k) => c.level[k]) });
  return { ...ans, candidates: (ans.candidates || []).map(toArray), nearest: ans.nearest ? ans.nearest.map(toArray) : ans.nearest };
}

// ------------------------------------------------------------- base pose
async function setBase(spec) {
  if (!state.model) return;
  const t0 = performance.now();
  state.base = spec;
  const norm = state.normalize;
  const levels = state.levels;
  const maps = await getJson(`/api/maps?grid=${GRID}&levels=${levels}&normalize=${norm}&base=${encodeURIComponent(spec)}`);
  stats.mapsFetch.push(performance.now() - t0);
  if (state.base !== spec || state.normalize !== norm || state.levels !== levels) return; // a newer choice won
  saveSession();
  state.maps = maps;
  $('base-name').textContent = maps.base.description;
  $('base-name').title = maps.base.spec;
  mapPlots.forEach((plot, p) => {
    const part = maps.maps[PART_KEYS[p]];
    const B = maps.levels;
    plot.setGrid(maps.grid, part.level, (L) => {
      const g = 18 + ((L - 1) / Math.max(1, B - 1)) * 222;
      return [g, g, g];
    });
  });
  refreshMapOverlays();
  viewer.setGhost($('show-ghost').checked ? maps.base.positions : null, state.model.root);
  latentPlot.invalidate();
  await Promise.all(mapPlots.map((p) => new Promise((r) => requestAnimationFrame(() => r(p.dirty ? p.draw() : 0)))));
  stats.maps.push(performance.now() - t0);
  if (state.labels.some((l) => l)) runQuery();
}

document.querySelectorAll('[data-base]').forEach((b) => b.addEventListener('click', () => setBase(b.dataset.base)));
$('show-ghost').addEventListener('change', () =>
  viewer.setGhost($('show-ghost').checked && state.maps ? state.maps.base.positions : null, state.model?.root ?? 0),
);

// Each map tints the cells whose level equals that part's own label.
function refreshMapOverlays() {
  if (!state.maps) return;
  mapPlots.forEach((plot, p) => {
    const L = state.labels[p];
    if (!L) {
      plot.setOverlay(0, null);
      return;
    }
    const lv = state.maps.maps[PART_KEYS[p]].level;
    const mask = new Uint8Array(lv.length);
    for (let i = 0; i < lv.length; i++) mask[i] = lv[i] === L ? 1 : 0;
    plot.setOverlay(state.maps.grid, mask, [255, 77, 148, 110]);
  });
}

// ----------------------------------------------------------------- query
function clearRegion(message) {
  state.region = null;
  latentPlot.setOverlay(0, null);
  $('query-status').textContent = message;
}

const runQuery = latestOnly(async () => {
  if (!state.model) return;
  if (!state.labels.some((l) => l)) {
    clearRegion('Pick labels under the maps: the region where every part matches is shown on the latent picture.');
    return;
  }
  const t0 = performance.now();
  const body = { labels: state.labels, levels: state.levels, base: state.base, threshold: `p${state.thresholdP}`, grid: GRID, normalize: state.normalize, nearest: true };
  const ans = withLevelArrays(await postJson('/api/query', body));
  // A newer choice (labels, levels, scale) was made meanwhile: drop this one.
  if (ans.labels !== state.labels.map((l) => `L${l}`).join(',') || ans.levels !== state.levels || ans.normalization !== state.normalize) return;
  const mask = new Uint8Array(ans.mask.length);
  for (let i = 0; i < mask.length; i++) mask[i] = ans.mask.charCodeAt(i) === 49 ? 1 : 0;
  const labels = state.labels.map((l) => `L${l}`).join(', ');
  if (ans.cells > 0) {
    state.region = ans;
    latentPlot.setOverlay(ans.grid, mask, [255, 77, 148, 105]);
    $('query-status').innerHTML = `{${labels}}, h ≥ p${state.thresholdP} (${fmt(ans.threshold, 1)}): <b>${ans.cells} cells</b> in ${ans.candidates.length} region${ans.candidates.length === 1 ? '' : 's'}. Click inside the pink region to add a target; ◆ = ranked candidates.`;
  } else if (ans.captured?.length) {
    // No grid cell, but captured poses have exactly these levels (h peaks at
    // the training points more narrowly than a cell): they are the answer.
    const cands = ans.captured.map((c, i) => ({ rank: i + 1, x: c.x, height: c.height, level: c.level, clip: c.clip, index: c.index }));
    state.region = { ...ans, candidates: cands, exact: true, captured: true };
    latentPlot.setOverlay(0, null);
    const names = cands.slice(0, 3).map((c) => `◆${c.rank} ${esc(c.clip)} · frame ${c.index}`).join('; ');
    $('query-status').innerHTML = `{${labels}}, h ≥ p${state.thresholdP}: no grid cell, but <b>${ans.captured_matches} captured pose${ans.captured_matches === 1 ? '' : 's'}</b> with these levels: ${names} — click a ◆ to add it as a key.`;
  } else {
    // No exact answer: the nearest matches become the candidates (◆), marked as such.
    state.region = { ...ans, candidates: ans.nearest || [], exact: false };
    latentPlot.setOverlay(0, null);
    const near = ans.nearest?.length
      ? ` Nearest matches (${ans.nearest_distance} level step${ans.nearest_distance === 1 ? '' : 's'} off): ${ans.nearest.slice(0, 3).map((c) => `◆${c.rank} ${c.level.map((l) => `L${l}`).join(',')}`).join('; ')} — click a ◆ to add it as a key.`
      : '';
    $('query-status').innerHTML = `{${labels}}, h ≥ p${state.thresholdP}: <b>no exact answer</b>. ${esc(ans.message || '')}${near}`;
  }
  latentPlot.invalidate();
  stats.query.push(performance.now() - t0);
});

$('threshold').addEventListener('input', () => {
  state.thresholdP = Number($('threshold').value);
  $('threshold-val').textContent = `p${state.thresholdP}`;
  runQuery();
  saveSession();
});
// Levels or scale: the old region and candidates are stale at once.
$('levels').addEventListener('change', async () => {
  state.levels = Number($('levels').value);
  fillLabelOptions();
  clearRegion('computing the maps for the new levels…');
  await setBase(state.base);
});
$('normalize').addEventListener('change', async () => {
  state.normalize = $('normalize').value;
  renderLevelLegend();
  clearRegion('computing the maps on the new scale…');
  await setBase(state.base);
});
$('clear-labels').addEventListener('click', () => {
  state.labels = [0, 0, 0, 0, 0];
  fillLabelOptions();
  refreshMapOverlays();
  runQuery();
});

// ------------------------------------------------------------------ keys
async function updateKeyHeight(k) {
  try {
    const pose = await getJson(`/api/pose?x=${k.x[0]}&y=${k.x[1]}&positions=0`);
    k.h = pose.height;
    renderKeys();
  } catch {
    /* keep the old value */
  }
}

// Undo: each key edit pushes the keys (and any motion it discards) first.
function pushUndo() {
  state.undo.push({ keys: state.keys.map((k) => ({ ...k })), motion: state.motion });
  if (state.undo.length > 50) state.undo.shift();
  $('undo').disabled = false;
}
function undo() {
  const u = state.undo.pop();
  if (!u) return;
  state.keys = u.keys;
  state.motion = u.motion;
  state.frame = 0;
  $('undo').disabled = state.undo.length === 0;
  renderKeys();
  updatePlayer();
  if (state.motion) showMotionFrame();
  saveSession();
}
$('undo').addEventListener('click', undo);
$('restamp-keys').addEventListener('click', () => {
  pushUndo();
  for (const k of state.keys) {
    k.model = state.modelId;
    updateKeyHeight(k);
  }
  renderKeys();
  saveSession();
});

function addKey(x) {
  pushUndo();
  const k = { x, model: state.modelId };
  if (state.keys.length < 2) state.keys.push(k);
  else state.keys.splice(state.keys.length - 1, 0, k); // a new target before the end
  state.motion = null;
  stopPlayback();
  updateKeyHeight(k);
  renderKeys();
}

function removeKey(i) {
  pushUndo();
  state.keys.splice(i, 1);
  state.motion = null;
  stopPlayback();
  renderKeys();
}

function moveKey(i, d) {
  const j = i + d;
  if (j < 0 || j >= state.keys.length) return;
  pushUndo();
  [state.keys[i], state.keys[j]] = [state.keys[j], state.keys[i]];
  state.motion = null;
  stopPlayback();
  renderKeys();
}

function renderKeys() {
  const list = $('key-list');
  list.innerHTML = '';
  const n = state.keys.length;
  state.keys.forEach((k, i) => {
    const li = document.createElement('li');
    if (i === state.hoverKey || i === state.dragKey) li.className = 'hl';
    const role = keyRole(i, n);
    const stale = k.model != null && k.model !== state.modelId;
    if (stale) li.classList.add('stale');
    li.innerHTML = `<span class="key-badge" style="background:${KEY_COLORS[role]}">${keyLabel(i, n)}</span>
      <span class="coords mono" title="${role}">(${fmt(k.x[0])}, ${fmt(k.x[1])})${k.h != null && !stale ? ` <span class="muted">h ${fmt(k.h, 0)}</span>` : ''}${stale ? ' <span class="warn">older model</span>' : ''}</span>
      <button class="mv" data-d="-1" title="Move earlier" aria-label="Move key ${keyLabel(i, n)} earlier">▲</button><button class="mv" data-d="1" title="Move later" aria-label="Move key ${keyLabel(i, n)} later">▼</button>
      <button class="x" title="Delete this key" aria-label="Delete key ${keyLabel(i, n)}">×</button>`;
    li.querySelectorAll('.mv').forEach((b) => b.addEventListener('click', () => moveKey(i, Number(b.dataset.d))));
    li.querySelector('.x').addEventListener('click', () => removeKey(i));
    li.addEventListener('mouseenter', () => {
      state.hoverKey = i;
      latentPlot.invalidate();
    });
    li.addEventListener('mouseleave', () => {
      state.hoverKey = null;
      latentPlot.invalidate();
    });
    list.appendChild(li);
  });
  const stale = state.keys.some((k) => k.model != null && k.model !== state.modelId);
  $('restamp-keys').hidden = !stale;
  $('generate').disabled = n < 2 || !state.model || stale;
  $('continue').disabled = n < 1 || !state.model || stale || !state.model.dynamics || state.model.dynamics === 'none';
  $('generate').title = stale ? 'Some keys were placed on an older model: keep them (button) or clear them first' : 'Synthesise a motion through the keys';
  latentPlot.redraw();
  saveSession();
}

$('clear-keys').addEventListener('click', () => {
  if (state.keys.length) pushUndo();
  state.keys = [];
  state.motion = null;
  stopPlayback();
  renderKeys();
  updatePlayer();
});
$('opt-tempo').addEventListener('change', () => {
  $('fps-label').style.visibility = $('opt-tempo').value === 'data' ? 'hidden' : 'visible';
});
document.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
  if ((e.ctrlKey || e.metaKey) && e.key === 'z') {
    e.preventDefault();
    undo();
    return;
  }
  if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && state.motion && e.target !== latentPlot.canvas) {
    e.preventDefault();
    stopPlayback();
    setFrame(Math.floor(state.frame) + (e.key === 'ArrowRight' ? 1 : -1));
    return;
  }
  if ((e.key === 'Delete' || e.key === 'Backspace') && state.hoverKey != null) {
    removeKey(state.hoverKey);
    state.hoverKey = null;
  } else if (e.key === ' ' && state.motion) {
    e.preventDefault();
    togglePlay();
  }
});

// ------------------------------------------------------------- synthesis
$('generate').addEventListener('click', () => generateMotion({
  keys: state.keys.map((k) => ({ x: k.x })),
  path: $('opt-path').value,
  tempo: $('opt-tempo').value,
  frames_per_segment: Number($('opt-fps').value),
  smooth: $('opt-smooth').checked,
}));
// Continue: the model's dynamics from the last key (docs/api.md, "continue").
$('continue').addEventListener('click', () => generateMotion({
  keys: [{ x: state.keys[state.keys.length - 1].x }],
  continue: Number($('opt-continue').value),
}));

async function generateMotion(body) {
  $('generate').disabled = true;
  $('synth-status').textContent = 'generating…';
  try {
    const r = await postJson('/api/synth', body);
    const J = state.model.parents.length;
    r.frameCount = r.frames;
    r.positionsArr = new Float32Array(r.positions);
    r.J = J;
    state.motion = r;
    state.frame = 0;
    $('clip-play').value = '';
    $('download').href = r.bvh_url;
    $('download').classList.remove('disabled');
    $('synth-status').innerHTML = `${r.frames} frames · ${fmt(r.frames * r.frame_time, 1)} s · mean h ${fmt(r.mean_height, 1)} (straight ${fmt(r.straight_mean_height, 1)})`;
    updatePlayer();
    showMotionFrame();
    startPlayback();
  } catch (e) {
    toast(`Generate: ${e.message}`);
    $('synth-status').textContent = '';
  } finally {
    $('generate').disabled = state.keys.length < 2;
  }
}

// ------------------------------------------------- training clip playback
// The chosen clip replaces the generated motion in the player (the keys stay;
// Generate makes a new motion).  Its frames come from /api/clip: the captured
// frames when the server still has the clip, else the model's reconstruction.
function renderClipChooser() {
  const sel = $('clip-play');
  sel.replaceChildren();
  const none = document.createElement('option');
  none.value = '';
  none.textContent = 'training clip…';
  sel.appendChild(none);
  (state.model?.segments || []).forEach((seg, k) => {
    const o = document.createElement('option');
    o.value = String(k);
    o.textContent = `${seg.name} (${seg.rows} frames)`;
    sel.appendChild(o);
  });
  sel.disabled = !state.model;
}
async function playTrainingClip(k) {
  const modelId = state.modelId;
  const r = await getJson(`/api/clip?segment=${k}`);
  if (state.modelId !== modelId) return;
  r.kind = 'clip';
  r.positionsArr = new Float32Array(r.positions);
  r.J = state.model.parents.length;
  state.motion = r;
  state.frame = 0;
  $('synth-status').textContent = `training clip ${r.name}: ${r.frames} frames · ${fmt(r.frames * r.frame_time, 1)} s (${r.source})`;
  updatePlayer();
  showMotionFrame();
  startPlayback();
}
$('clip-play').addEventListener('change', async () => {
  const v = $('clip-play').value;
  if (v === '') return;
  try {
    await playTrainingClip(Number(v));
  } catch (e) {
    toast(`Play clip: ${e.message}`);
  }
});

// -------------------------------------------------------------- playback
function framePositions(f) {
  const m = state.motion;
  const J = m.J;
  return m.positionsArr.subarray(f * J * 3, (f + 1) * J * 3);
}

function showMotionFrame() {
  const m = state.motion;
  if (!m || state.hover) return;
  const f = Math.min(m.frames - 1, Math.max(0, Math.floor(state.frame)));
  const root = state.model.root;
  const p0 = framePositions(0);
  viewer.setOrigin([p0[3 * root], p0[3 * root + 2]]);
  viewer.setPose(framePositions(f), { centre: false, root });
  $('pose-caption').textContent = m.kind === 'clip'
    ? `training clip ${m.name} (${m.source}) · frame ${f}`
    : `generated motion · frame ${f}`;
}

function updatePlayer() {
  const m = state.motion;
  const has = !!m;
  $('play').disabled = !has;
  $('scrub').disabled = !has;
  $('frame-input').disabled = !has;
  if (!has) {
    $('time').textContent = '0 / 0';
    $('download').classList.add('disabled');
    $('play').textContent = '▶';
    return;
  }
  $('download').classList.toggle('disabled', m.kind === 'clip');
  $('scrub').max = m.frames - 1;
  $('scrub').value = Math.floor(state.frame);
  $('frame-input').max = m.frames - 1;
  if (document.activeElement !== $('frame-input')) $('frame-input').value = Math.floor(state.frame);
  $('time').textContent = `${Math.floor(state.frame)} / ${m.frames - 1} · ${fmt(Math.floor(state.frame) * m.frame_time, 2)} s / ${fmt((m.frames - 1) * m.frame_time, 2)} s`;
  $('play').textContent = state.playing ? '❚❚' : '▶';
}

let lastTick = 0;
function tick(now) {
  if (!state.playing || !state.motion) return;
  const dt = (now - lastTick) / 1000;
  lastTick = now;
  const m = state.motion;
  state.frame += (dt * Number($('speed').value)) / m.frame_time;
  if (state.frame >= m.frames) {
    if ($('loop').checked) state.frame %= m.frames;
    else {
      state.frame = m.frames - 1;
      state.playing = false;
    }
  }
  showMotionFrame();
  updatePlayer();
  redrawAll();
  if (state.playing) requestAnimationFrame(tick);
}
function startPlayback() {
  if (!state.motion) return;
  if (state.frame >= state.motion.frames - 1) state.frame = 0;
  state.playing = true;
  lastTick = performance.now();
  requestAnimationFrame(tick);
  updatePlayer();
}
function stopPlayback() {
  state.playing = false;
  updatePlayer();
}
function togglePlay() {
  if (state.playing) stopPlayback();
  else startPlayback();
}
$('play').addEventListener('click', togglePlay);
function setFrame(f) {
  if (!state.motion) return;
  state.frame = Math.min(state.motion.frames - 1, Math.max(0, f));
  showMotionFrame();
  updatePlayer();
  redrawAll();
}
$('frame-input').addEventListener('change', () => {
  stopPlayback();
  setFrame(Number($('frame-input').value) || 0);
});
document.querySelectorAll('[data-cam]').forEach((b) => b.addEventListener('click', () => viewer.view(b.dataset.cam)));
$('cam-follow').addEventListener('change', () => {
  viewer.noFollow = !$('cam-follow').checked;
});
$('scrub').addEventListener('input', () => {
  state.frame = Number($('scrub').value);
  stopPlayback();
  showMotionFrame();
  redrawAll();
});

// ---------------------------------------------------------- data & training
let seen = { model: null, clips: null };
async function refreshStatus() {
  const s = await getJson('/api/status');
  if (s.clips_revision !== seen.clips) {
    seen.clips = s.clips_revision;
    renderClips(s.clips);
  }
  if (s.job) showJob(s.job);
  return s;
}

// Every page learns of models, clips and jobs changed elsewhere (another
// tab, a script): /api/status carries revisions, polled once a second.
async function syncWithServer() {
  try {
    const s = await refreshStatus();
    const id = s.model?.id ?? null;
    if (id !== null && id !== state.modelId && !loadingModel) {
      loadingModel = true;
      try {
        await loadModel();
      } finally {
        loadingModel = false;
      }
    }
  } catch {
    /* the server went away for a moment: try again next time */
  }
}
let loadingModel = false;

// Frame range per clip (0-based, end exclusive), kept with the session.
const clipRanges = loadSession()?.ranges || {};
function renderClips(clips) {
  const list = $('clip-list');
  list.innerHTML = '';
  state.clips = clips;
  clips.forEach((c) => {
    const li = document.createElement('li');
    const r = clipRanges[c.name] || [0, c.frames];
    // The markup has no clip name in it; names (from uploads) are set as text
    // and attributes below, so a name such as "<img onerror=…>" stays text.
    li.innerHTML = `<span class="name"></span>
      <span class="range small" title="Frames to train on (first, one past the last)"><input class="r0" type="number" min="0" max="${c.frames - 1}" value="${r[0]}">–<input class="r1" type="number" min="1" max="${c.frames}" value="${r[1]}"></span>
      <span class="muted small">${c.frames} fr</span><button class="x" title="Remove this clip">×</button>`;
    const nameEl = li.querySelector('.name');
    nameEl.textContent = c.name;
    nameEl.title = `${c.name}: ${c.frames} frames, ${c.joints} joints, ${fmt(1 / c.frame_time, 0)} fps`;
    li.querySelector('.r0').setAttribute('aria-label', `${c.name}: first frame`);
    li.querySelector('.r1').setAttribute('aria-label', `${c.name}: end frame`);
    li.querySelector('.x').setAttribute('aria-label', `Remove clip ${c.name}`);
    const onRange = () => {
      const a = Math.max(0, Math.min(c.frames - 1, Number(li.querySelector('.r0').value) || 0));
      const b = Math.max(a + 1, Math.min(c.frames, Number(li.querySelector('.r1').value) || c.frames));
      if (a === 0 && b === c.frames) delete clipRanges[c.name];
      else clipRanges[c.name] = [a, b];
      saveSession();
    };
    li.querySelector('.r0').addEventListener('change', onRange);
    li.querySelector('.r1').addEventListener('change', onRange);
    li.querySelector('.x').addEventListener('click', async () => {
      try {
        renderClips((await del(`/api/clips/${encodeURIComponent(c.name)}`)).clips);
      } catch (e) {
        toast(e.message);
      }
    });
    list.appendChild(li);
  });
  $('train').disabled = clips.length === 0 || state.job?.state === 'running';
  saveSession();
}

async function addFiles(files) {
  let last = null;
  for (const f of files) {
    if (!/\.bvh$/i.test(f.name)) {
      toast(`${f.name}: not a .bvh file`);
      continue;
    }
    try {
      const text = await f.text();
      last = await postText(`/api/clips?name=${encodeURIComponent(f.name.replace(/\.bvh$/i, ''))}`, text);
      for (const w of last.warnings || []) toast(w, 'info');
    } catch (e) {
      toast(`${f.name}: ${e.message}`);
    }
  }
  if (last) renderClips(last.clips);
}

$('add-files').addEventListener('change', (e) => {
  addFiles([...e.target.files]);
  e.target.value = '';
});
$('load-samples').addEventListener('click', async () => {
  try {
    renderClips((await postJson('/api/clips/samples', {})).clips);
  } catch (e) {
    toast(e.message);
  }
});
let dragDepth = 0;
window.addEventListener('dragenter', (e) => {
  if (![...(e.dataTransfer?.types || [])].includes('Files')) return;
  dragDepth++;
  $('drop-overlay').classList.add('show');
  $('drop-zone').classList.add('over');
});
window.addEventListener('dragleave', () => {
  dragDepth = Math.max(0, dragDepth - 1);
  if (!dragDepth) {
    $('drop-overlay').classList.remove('show');
    $('drop-zone').classList.remove('over');
  }
});
window.addEventListener('dragover', (e) => e.preventDefault());
window.addEventListener('drop', (e) => {
  e.preventDefault();
  dragDepth = 0;
  $('drop-overlay').classList.remove('show');
  $('drop-zone').classList.remove('over');
  if (e.dataTransfer?.files?.length) addFiles([...e.dataTransfer.files]);
});

$('train').addEventListener('click', async () => {
  const body = {
    every: Number($('opt-every').value),
    encoding: $('opt-encoding').value,
    iterations: Number($('opt-iterations').value),
    optimizer: $('opt-optimizer').value,
    back_constraints: $('opt-bc').checked,
    dynamics: $('opt-dynamics').value,
  };
  const frames = {};
  for (const c of state.clips || []) if (clipRanges[c.name]) frames[c.name] = [clipRanges[c.name][0], clipRanges[c.name][1] >= c.frames ? -1 : clipRanges[c.name][1]];
  if (Object.keys(frames).length) body.frames = frames;
  try {
    curve.reset(body.iterations);
    const job = await postJson('/api/train', body);
    showJob(job);
    pollJob();
  } catch (e) {
    toast(`Train: ${e.message}`);
  }
});
$('cancel').addEventListener('click', async () => {
  try {
    showJob(await postJson('/api/train/cancel', {}));
  } catch (e) {
    toast(e.message);
  }
});
$('load-partial').addEventListener('click', async () => {
  try {
    await postJson('/api/train/partial', {});
    $('load-partial').hidden = true;
    await syncWithServer();
  } catch (e) {
    toast(e.message);
  }
});

let polling = false;
async function pollJob() {
  if (polling) return;
  polling = true;
  try {
    for (;;) {
      const since = curve.values.length;
      const job = await getJson(`/api/train?since=${since}`);
      showJob(job);
      if (job.state !== 'running') {
        if (job.state === 'done' || (job.state === 'cancelled' && job.model_ready)) await syncWithServer();
        if (job.state === 'failed') toast(`Training failed: ${job.error}`);
        break;
      }
      await new Promise((r) => setTimeout(r, 250));
    }
  } finally {
    polling = false;
  }
}

function showJob(job) {
  const prev = state.job?.state;
  const prevId = state.job?.id;
  state.job = job;
  // A job started elsewhere (or after a reload): its whole curve, on its own axis.
  if (job.id !== prevId && job.id > 0) curve.reset(job.total);
  if (job.objective && job.since != null && job.since <= curve.values.length) curve.append(job.since, job.objective, job.total);
  $('load-partial').hidden = !job.partial_available;
  const st = job.settings || {};
  $('job-settings').textContent = job.id > 0
    ? `job ${job.id}: ${st.iterations} iterations · subsample ${st.every} · ${st.encoding} · ${st.optimizer}${st.back_constraints ? ' · back-constraints' : ''}${st.dynamics && st.dynamics !== 'none' ? ` · dynamics ${st.dynamics}` : ''}${st.frames && Object.keys(st.frames).length ? ` · ranges ${Object.entries(st.frames).map(([n, r]) => `${n} ${r[0]}–${r[1] < 0 ? 'end' : r[1]}`).join(', ')}` : ''}`
    : '';
  const frac = job.total > 0 ? Math.min(1, job.iteration / job.total) : 0;
  $('progress-bar').style.width = `${(job.state === 'done' ? 1 : frac) * 100}%`;
  const running = job.state === 'running';
  $('cancel').disabled = !running;
  $('train').disabled = running || !(state.clips?.length);
  $('train').title = running ? 'A training job is running (Cancel stops it)' : 'Train a Scaled GPLVM on the clips above';
  const tail = running && job.remaining != null ? ` · ~${fmt(job.remaining, 0)} s left` : '';
  const obj = job.objective_now != null ? ` · objective ${fmt(job.objective_now, 1)}` : '';
  $('train-status').textContent = `${job.state}${job.state === 'running' ? ` · iteration ${job.iteration}/${job.total}` : job.message ? ` · ${job.message}` : ''}${obj}${tail}`;
  if (running && prev !== 'running') pollJob();
}

// ------------------------------------------------------------ model files
$('open-model').addEventListener('change', async (e) => {
  const f = e.target.files[0];
  e.target.value = '';
  if (!f) return;
  try {
    await postText('/api/model', await f.text());
    await syncWithServer();
    toast(`Opened ${f.name}`, 'info');
  } catch (err) {
    toast(`${f.name}: ${err.message}`);
  }
});

// ------------------------------------------------------------------ start
buildMaps();
(async () => {
  const session = loadSession();
  restoreForm(session);
  try {
    const s = await getJson('/api/status');
    state.defaults = s.defaults;
    $('opt-every').max = s.max_every ?? 100;
    // The page's query settings: the session's, else the server's defaults
    // (the same as `posemap query`).
    const d = s.defaults || {};
    state.levels = session?.levels ?? d.levels ?? 5;
    state.thresholdP = session?.thresholdP ?? Number(String(d.threshold ?? "p1").replace(/^p/, ''));
    state.normalize = session?.normalize ?? d.normalize ?? 'balanced';
    state.base = session?.base ?? d.base ?? 'mean';
    if (Array.isArray(session?.labels) && session.labels.length === 5) state.labels = session.labels;
    if (Array.isArray(session?.keys)) state.keys = session.keys.filter((k) => Array.isArray(k.x)).map((k) => ({ x: k.x, model: k.model ?? null }));
    $('levels').value = String(state.levels);
    $('threshold').value = String(state.thresholdP);
    $('threshold-val').textContent = `p${state.thresholdP}`;
    $('normalize').value = state.normalize;
    fillLabelOptions();
    await refreshStatus();
    if (s.model) {
      // Keys of the session belong to the model it showed; another model is
      // "older" for them.
      await loadModel();
      if (session?.modelId != null && session.modelId !== state.modelId) {
        for (const k of state.keys) k.model = session.modelId;
        renderKeys();
      }
      for (const k of state.keys) if (k.model === state.modelId) updateKeyHeight(k);
      if (state.labels.some((l) => l)) runQuery();
    } else {
      $('latent-empty').style.display = 'flex';
      $('pose-caption').textContent = s.clips.length ? 'press Train' : 'add clips or the built-in samples';
    }
    // The objective curve of the last job survives reload.
    if (s.job?.id > 0) showJob(await getJson('/api/train?since=0'));
    if (s.job?.state === 'running') pollJob();
  } catch (e) {
    toast(`Cannot reach the posemap server: ${e.message}`);
  }
  window.studio.ready = true;
  saveSession();
  setInterval(syncWithServer, 1000);
})();
