// The five pose maps: each part's similarity to the base pose as grey levels
// over the latent box, the label chosen under each, the legend of the levels;
// the base pose (mean, rest, or a training frame clicked on a map).
import { getJson } from './api.js';
import { clipColor, levelGrey, PART_COLORS, PART_TITLES, LEVEL_NAMES } from './colors.js';
import { $, measure } from './dom.js';
import { boxOf, clipLatent, frameSpec, GRID, motionPoint, PART_KEYS, pointName } from './model_util.js';
import { GridPlot, nearestPoint, ring, dot } from './plot.js';
import { installHover } from './pose_view.js';
import { store } from './store.js';

const plots = [];
const selects = [];

export function mountMapsPanel() {
  const host = $('maps');
  host.innerHTML = '';
  for (let p = 0; p < 5; p++) {
    const card = document.createElement('div');
    card.className = 'map';
    card.innerHTML = `<div class="map-title"><span class="swatch" style="background:${PART_COLORS[p]}"></span>${PART_TITLES[p]}</div>
      <canvas data-part="${p}" title="${PART_TITLES[p]}: bright = similar to the base pose, dark = different. Click a training point to make it the base."></canvas>
      <select data-part="${p}" title="Label for the ${PART_TITLES[p].toLowerCase()}: L1 = very different … L${store.state.levels} = very similar, L0 = any"></select>`;
    host.appendChild(card);
    plots.push(mountMap(card.querySelector('canvas'), p));
    const sel = card.querySelector('select');
    sel.addEventListener('change', () => {
      store.state.labels[p] = Number(sel.value);
      store.notify('labels');
    });
    selects.push(sel);
  }
  document.querySelectorAll('[data-base]').forEach((b) => b.addEventListener('click', () => setBase(b.dataset.base)));
  store.subscribe(['levels'], ({ levels, labels }) => {
    renderLabelOptions();
    renderLevelLegend();
    if (labels.some((l) => l > levels)) store.set({ labels: labels.map((l) => (l > levels ? 0 : l)) });
  });
  store.subscribe(['normalize'], renderLevelLegend);
  store.subscribe(['labels'], () => {
    renderLabelValues();
    showLabelBands();
  });
  store.subscribe(['model'], ({ model }) => {
    if (model) for (const plot of plots) plot.reset(boxOf(model.box));
  });
  store.subscribe(['maps'], showMaps);
  store.subscribe(['hover', 'motion', 'frame'], () => plots.forEach((plot) => plot.redraw()));
  renderLabelOptions();
  renderLevelLegend();
}

function mountMap(canvas, part) {
  const plot = new GridPlot(canvas, { margin: { l: 2, r: 2, t: 2, b: 2 } });
  plot.smooth = false;
  // Cached: the training points and the base pose.
  plot.onDrawStatic = (ctx) => {
    const { model, maps } = store.state;
    if (!model) return;
    model.segments.forEach((seg, s) => {
      ctx.fillStyle = clipColor(s);
      for (const q of clipLatent(model, s)) {
        const [x, y] = plot.toPixel(q[0], q[1]);
        ctx.fillRect(x - 1, y - 1, 2, 2);
      }
    });
    if (maps?.base?.latent) ring(ctx, ...plot.toPixel(maps.base.latent[0], maps.base.latent[1]), 5, '#ff4d94', 2);
  };
  // Every repaint: the cursor mirrored from any plot, the motion's marker.
  plot.onDraw = (ctx) => {
    const { model, hover, motion, frame } = store.state;
    if (!model) return;
    plot.drawCursor(ctx, hover, { line: 'rgba(46,230,255,0.55)', dot: '#2ee6ff', r: 4 });
    if (motion) dot(ctx, ...plot.toPixel(...motionPoint(motion, frame)), 3, '#2ee6ff');
  };
  installHover(plot, (x, px) => {
    const model = store.state.model;
    const pt = nearestPoint(plot, model.latent, px[0], px[1], 5);
    plot.canvas.title = pt >= 0 ? `${pointName(model, pt)} (click: base pose)` : `${PART_TITLES[part]}`;
  });
  plot.on('down', (x, px) => {
    const model = store.state.model;
    const pt = nearestPoint(plot, model.latent, px[0], px[1], 6);
    if (pt >= 0) setBase(frameSpec(model, pt));
  });
  return plot;
}

function renderLevelLegend() {
  const { levels: B, normalize } = store.state;
  const host = $('level-legend');
  host.innerHTML = '<span class="muted small">levels:</span>';
  for (let L = 1; L <= B; L++) {
    const el = document.createElement('span');
    el.className = 'lv';
    el.innerHTML = `<span class="sw" style="background:rgb(${levelGrey(L, B).join(',')})"></span>${B === 5 ? LEVEL_NAMES[L] : `L${L}`}`;
    host.appendChild(el);
  }
  const note = document.createElement('span');
  note.className = 'muted small';
  note.textContent = normalize === 'balanced' ? ' (each level: 1/' + B + ' of the captured poses)' : ` (eq. 10 over ${normalize})`;
  host.appendChild(note);
}

function renderLabelOptions() {
  const B = store.state.levels;
  for (const sel of selects) {
    sel.innerHTML = '';
    for (let L = 0; L <= B; L++) {
      const o = document.createElement('option');
      o.value = L;
      o.textContent = B === 5 ? LEVEL_NAMES[L] : L === 0 ? 'L0 · any' : `L${L}${L === 1 ? ' · darkest' : L === B ? ' · brightest' : ''}`;
      sel.appendChild(o);
    }
  }
  renderLabelValues();
}

function renderLabelValues() {
  const labels = store.state.labels;
  selects.forEach((sel, p) => {
    sel.value = labels[p];
    sel.classList.toggle('set', labels[p] !== 0);
  });
}

function showMaps({ maps }) {
  if (!maps) return;
  $('base-name').textContent = maps.base.description;
  $('base-name').title = maps.base.spec;
  plots.forEach((plot, p) => plot.setGrid(maps.grid, maps.maps[PART_KEYS[p]].level, (L) => levelGrey(L, maps.levels)));
  showLabelBands();
}

// Each map tints the cells whose level equals that part's own label.
function showLabelBands() {
  const { maps, labels } = store.state;
  if (!maps) return;
  plots.forEach((plot, p) => {
    const L = labels[p];
    if (!L) {
      plot.setOverlay(0, null);
      return;
    }
    const lv = maps.maps[PART_KEYS[p]].level;
    const mask = new Uint8Array(lv.length);
    for (let i = 0; i < lv.length; i++) mask[i] = lv[i] === L ? 1 : 0;
    plot.setOverlay(maps.grid, mask, [255, 77, 148, 110]);
  });
}

// The base pose of the maps: "mean", "rest" or "frame:CLIP:FRAME".  Resolves
// once the five maps are drawn.
export async function setBase(spec) {
  const s = store.state;
  if (!s.model) return;
  const t0 = performance.now();
  store.set({ base: spec });
  const { normalize, levels } = s;
  const maps = await getJson(`/api/maps?grid=${GRID}&levels=${levels}&normalize=${normalize}&base=${encodeURIComponent(spec)}`);
  measure('maps-fetch', t0);
  if (s.base !== spec || s.normalize !== normalize || s.levels !== levels) return; // a newer choice won
  store.set({ maps });
  await Promise.all(plots.map((p) => new Promise((r) => requestAnimationFrame(() => r(p.dirty ? p.draw() : 0)))));
  measure('maps', t0); // base pose -> all five maps drawn
}
