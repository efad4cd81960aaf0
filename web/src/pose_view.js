// The pose panel's 3-D view: the pose under the cursor of any plot, the
// motion's current frame otherwise, the base pose as a ghost, the camera.
import { getJson, latestOnly } from './api.js';
import { $, fmt, measure } from './dom.js';
import { nearestRow, pointName } from './model_util.js';
import { store } from './store.js';
import { Viewer } from './viewer.js';

let viewer = null;

export function mountPoseView() {
  viewer = new Viewer($('viewer'));
  document.querySelectorAll('[data-cam]').forEach((b) => b.addEventListener('click', () => viewer.view(b.dataset.cam)));
  $('cam-follow').addEventListener('change', () => {
    viewer.noFollow = !$('cam-follow').checked;
  });
  $('show-ghost').addEventListener('change', showGhost);
  store.subscribe(['model'], ({ model: m }) => {
    if (m) viewer.setSkeleton({ parents: m.parents, part_of_joint: m.part_of_joint, size: m.size, ground: m.ground, top: m.top, root: m.root });
  });
  store.subscribe(['maps'], showGhost);
  // The motion's frame shows whenever the cursor is on no plot.
  store.subscribe(['motion', 'frame', 'hover'], showMotionFrame);
  store.subscribe(['motion'], showTrail);
  return viewer;
}

function showGhost() {
  const { maps, model } = store.state;
  viewer.setGhost($('show-ghost').checked && maps ? maps.base.positions : null, model?.root ?? 0);
}

// A pose of the model (joint positions), centred, with its caption.
export function showPose(positions, caption) {
  viewer.setPose(positions, { centre: true, root: store.state.model.root });
  $('pose-caption').textContent = caption;
}

function showMotionFrame() {
  const { motion: m, hover, frame, model } = store.state;
  if (!m || hover) return;
  const f = Math.min(m.frames - 1, Math.max(0, Math.floor(frame)));
  const J = m.J;
  const framePositions = (i) => m.positionsArr.subarray(i * J * 3, (i + 1) * J * 3);
  const root = model.root;
  const p0 = framePositions(0);
  viewer.setOrigin([p0[3 * root], p0[3 * root + 2]]);
  viewer.setPose(framePositions(f), { centre: false, root });
  $('pose-caption').textContent = m.kind === 'clip' ? `training clip ${m.name} (${m.source}) · frame ${f}` : `generated motion · frame ${f}`;
}

// The motion's root over the floor, from its first frame (the trail).
function showTrail() {
  const { motion: m, model } = store.state;
  if (!m || !model || !m.positionsArr) {
    viewer.setTrail(null);
    return;
  }
  const J = m.J;
  const r = model.root;
  const a = m.positionsArr;
  const xz = new Float32Array(m.frames * 2);
  for (let f = 0; f < m.frames; f++) {
    xz[2 * f] = a[(f * J + r) * 3] - a[r * 3];
    xz[2 * f + 1] = a[(f * J + r) * 3 + 2] - a[r * 3 + 2];
  }
  viewer.setTrail(xz);
}

const requestPose = latestOnly(async ({ at, t0, keyboard = false }) => {
  const tf = performance.now();
  // channels=0: the hover draws joint positions only (a smaller answer).
  const pose = await getJson(`/api/pose?x=${at[0]}&y=${at[1]}&channels=0`);
  measure('pose-fetch', tf);
  store.set({ hoverPose: pose });
  const { hover, model } = store.state;
  if (!hover && !keyboard) return; // the pointer left meanwhile
  const near = nearestRow(model, at);
  $('readout').textContent = `x ${fmt(at[0])}, y ${fmt(at[1])} · h ${fmt(pose.height, 1)}${near >= 0 ? ` · nearest: ${pointName(model, near)}` : ''}`;
  showPose(pose.positions, `f(x) at (${fmt(at[0])}, ${fmt(at[1])})`);
  await viewer.rendered();
  measure('hover', t0); // hover -> pose drawn in 3-D
});

// The pose at a latent point chosen without the mouse (the keyboard cursor).
export function showPoseAt(at) {
  requestPose({ at, t0: performance.now(), keyboard: true });
}

// Hovering a plot (the latent picture or a map) shows the pose f(x) under
// the cursor; `describe(x, px, e)` does the plot's own part of a move.
export function installHover(plot, describe) {
  plot.on('move', (x, px, e) => {
    const s = store.state;
    if (!s.model) return;
    if (!plot.inside(px[0], px[1]) && s.dragKey == null) {
      store.set({ hover: null });
      return;
    }
    describe(x, px, e);
    // The pose request first: the six canvases redraw while it is in flight.
    requestPose({ at: x, t0: performance.now() });
    store.set({ hover: x });
  });
  plot.on('leave', () => {
    if (store.state.dragKey == null) store.set({ hover: null, hoverKey: null });
  });
}
