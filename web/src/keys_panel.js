// Key points and synthesis: the key list (reorder, delete, undo, keep keys
// of an older model), Generate through the keys, Continue by the dynamics.
// The latent panel places and drags the keys through the actions below.
import { getJson, postJson } from './api.js';
import { KEY_COLORS } from './colors.js';
import { $, esc, fmt, notifyError, typing } from './dom.js';
import { keyLabel, keyRole, staleKey } from './model_util.js';
import { playMotion, stopPlayback } from './player.js';
import { setBase } from './maps_panel.js';
import { store } from './store.js';

export function mountKeysPanel() {
  $('undo').addEventListener('click', undo);
  $('restamp-keys').addEventListener('click', () => {
    pushUndo();
    for (const k of store.state.keys) {
      k.model = store.state.modelId;
      updateKeyHeight(k);
    }
    store.notify('keys');
  });
  $('clear-keys').addEventListener('click', () => {
    if (store.state.keys.length) pushUndo();
    store.set({ keys: [], motion: null });
    stopPlayback();
  });
  const showFrames = () => {
    $('fps-label').style.visibility = $('opt-tempo').value === 'data' ? 'hidden' : 'visible';
  };
  $('opt-tempo').addEventListener('change', showFrames);
  showFrames();
  $('opt-source').addEventListener('change', () => store.notify('keys'));
  $('generate').addEventListener('click', () => generateMotion({
    // An exact frame key goes as its spec: the captured frame itself.
    // With its time when the timeline set one (item 4).
    keys: store.state.keys.map((k) => ({ ...(k.spec ? { spec: k.spec } : { x: k.x }), ...(k.time != null ? { time: k.time } : {}), ...(k.hold ? { hold: k.hold } : {}) })),
    source: $('opt-source').value,
    path: $('opt-path').value,
    tempo: $('opt-tempo').value,
    frames_per_segment: Number($('opt-fps').value),
    smooth: $('opt-smooth').checked,
  }));
  // Continue from the last key: captured clips played on, or the model's dynamics (docs/api.md, "continue").
  $('continue').addEventListener('click', () => generateMotion({
    keys: [{ x: store.state.keys[store.state.keys.length - 1].x }],
    source: $('opt-source').value,
    continue: Number($('opt-continue').value),
  }));
  document.addEventListener('keydown', (e) => {
    if (typing(e)) return;
    if ((e.ctrlKey || e.metaKey) && e.key === 'z') {
      e.preventDefault();
      undo();
    } else if ((e.key === 'Delete' || e.key === 'Backspace') && store.state.hoverKey != null) {
      removeKey(store.state.hoverKey);
      store.set({ hoverKey: null });
    }
  });
  mountExactFrame();
  store.subscribe(['keys', 'modelId', 'model'], renderKeys);
  store.subscribe(['hoverKey', 'dragKey'], highlightKeys);
  store.subscribe(['undo'], ({ undo: u }) => ($('undo').disabled = u.length === 0));
}

export async function updateKeyHeight(k) {
  try {
    const pose = await getJson(`/api/pose?x=${k.x[0]}&y=${k.x[1]}&positions=0`);
    k.h = pose.height;
    store.notify('keys');
  } catch {
    /* keep the old value */
  }
}

// Undo: each key edit pushes the keys (and any motion it discards) first.
const snapshot = () => ({ keys: store.state.keys.map((k) => ({ ...k, x: [...k.x] })), motion: store.state.motion });
function pushUndo(entry = snapshot()) {
  const u = store.state.undo;
  u.push(entry);
  if (u.length > 50) u.shift();
  store.notify('undo');
}
function undo() {
  const u = store.state.undo.pop();
  if (!u) return;
  store.set({ keys: u.keys, motion: u.motion, frame: 0 });
  store.notify('undo');
}

// An edit of the key list: undoable, and the motion through the old keys goes.
function editKeys(edit) {
  pushUndo();
  edit(store.state.keys);
  // A key added, removed or moved in the order: the timeline's times no longer fit.
  for (const k of store.state.keys) delete k.time;
  store.set({ motion: null });
  stopPlayback();
  store.notify('keys');
}

// Keys follow the clicks: the newest is the end (item 6).  `approx` marks a
// key made from a nearest-match answer; `spec` an exact training frame.
let lastAdd = null;
export function addKey(x, approx = null, spec = null) {
  const k = newKey(x, approx, spec);
  editKeys((keys) => keys.push(k));
  lastAdd = { t: performance.now(), undo: store.state.undo.length };
  updateKeyHeight(k);
}

// Shift-click: into the segment nearest to x (in latent units), or at the
// end of a list of fewer than two keys.
export function insertKey(x, approx = null) {
  const keys = store.state.keys;
  if (keys.length < 2) return addKey(x, approx);
  let best = 1;
  let bd = Infinity;
  for (let i = 1; i < keys.length; i++) {
    const d = segmentDistance(x, keys[i - 1].x, keys[i].x);
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  const k = newKey(x, approx, null);
  editKeys((list) => list.splice(best, 0, k));
  lastAdd = { t: performance.now(), undo: store.state.undo.length };
  updateKeyHeight(k);
}

function newKey(x, approx, spec) {
  const k = { x, model: store.state.modelId };
  if (approx) k.approx = approx;
  if (spec) k.spec = spec;
  return k;
}

function segmentDistance(p, a, b) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const t = Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy || 1)));
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

// A double-click's first press added a key: it goes again, with its undo step.
export function undoLastAdd(withinMs) {
  if (lastAdd && performance.now() - lastAdd.t < withinMs && store.state.undo.length === lastAdd.undo) undo();
  lastAdd = null;
}

export function removeKey(i) {
  editKeys((keys) => keys.splice(i, 1));
}

function moveKey(i, d) {
  const j = i + d;
  if (j < 0 || j >= store.state.keys.length) return;
  editKeys((keys) => ([keys[i], keys[j]] = [keys[j], keys[i]]));
}

// Dragging a key: one undo step for the whole drag, pushed when it ends.
let dragFrom = null;
export function beginDrag(k) {
  dragFrom = snapshot();
  store.set({ dragKey: k });
}
export function endDrag() {
  const k = store.state.dragKey;
  if (k == null) return;
  if (dragFrom) pushUndo(dragFrom);
  dragFrom = null;
  store.set({ dragKey: null });
  updateKeyHeight(store.state.keys[k]);
}

function renderKeys() {
  const { keys, model, modelId } = store.state;
  const list = $('key-list');
  list.innerHTML = '';
  const n = keys.length;
  keys.forEach((k, i) => {
    const li = document.createElement('li');
    const role = keyRole(i, n);
    const stale = staleKey(k, modelId);
    if (stale) li.classList.add('stale');
    if (k.approx) li.classList.add('approx');
    li.innerHTML = `<span class="key-badge" style="background:${KEY_COLORS[role]}">${keyLabel(i, n)}</span>
      <span class="coords mono" title="${role}">${k.spec ? esc(k.spec.replace(/^frame:/, '').replace(/:(\d+)$/, ' · frame $1')) : `(${fmt(k.x[0])}, ${fmt(k.x[1])})`}${k.h != null && !stale ? ` <span class="muted">h ${fmt(k.h, 0)}</span>` : ''}${stale ? ' <span class="warn">older model</span>' : ''}${k.approx ? ` <span class="approx-tag" title="Made from a nearest match: the asked levels were not found">≈ nearest match${k.approx.steps != null ? `, ${k.approx.steps} level step${k.approx.steps === 1 ? '' : 's'} off` : ''}</span>` : ''}</span>
      <button class="mv" data-d="-1" title="Move earlier" aria-label="Move key ${keyLabel(i, n)} earlier">▲</button><button class="mv" data-d="1" title="Move later" aria-label="Move key ${keyLabel(i, n)} later">▼</button>
      <button class="x" title="Delete this key" aria-label="Delete key ${keyLabel(i, n)}">×</button>`;
    li.querySelectorAll('.mv').forEach((b) => b.addEventListener('click', () => moveKey(i, Number(b.dataset.d))));
    li.querySelector('.x').addEventListener('click', () => removeKey(i));
    li.querySelector('.coords').title = `${role}: ${li.querySelector('.coords').textContent}`;
    li.addEventListener('mouseenter', () => store.set({ hoverKey: i }));
    li.addEventListener('mouseleave', () => store.set({ hoverKey: null }));
    list.appendChild(li);
  });
  highlightKeys();
  const stale = keys.some((k) => staleKey(k, modelId));
  $('restamp-keys').hidden = !stale;
  $('generate').disabled = n < 2 || !model || stale;
  const dynamics = !!model && !!model.dynamics && model.dynamics !== 'none';
  // Captured frames continue without dynamics; the model's mean needs them.
  $('continue').disabled = n < 1 || !model || stale || (!dynamics && $('opt-source').value !== 'captured');
  // The dynamics path needs a model with dynamics.
  $('opt-path').querySelector('option[value="dynamics"]').disabled = !dynamics;
  if (!dynamics && $('opt-path').value === 'dynamics') $('opt-path').value = store.state.defaults?.synth?.path ?? 'spline';
  $('generate').title = stale ? 'Some keys were placed on an older model: keep them (button) or clear them first' : 'Synthesise a motion through the keys';
}

// The key under the cursor (on the picture or in the list) or being dragged.
function highlightKeys() {
  const { hoverKey, dragKey } = store.state;
  [...$('key-list').children].forEach((li, i) => li.classList.toggle('hl', i === hoverKey || i === dragKey));
}

async function generateMotion(body) {
  $('generate').disabled = true;
  $('synth-status').textContent = 'generating…';
  try {
    const r = await postJson('/api/synth', body);
    const slowed = (r.retiming?.slowed || []).map((s, i) => (s ? i + 1 : 0)).filter((i) => i);
    const notes = [
      slowed.length ? `segment${slowed.length > 1 ? 's' : ''} ${slowed.join(', ')} slowed to the training clips' pace` : '',
      r.dynamics ? `dynamics: ${r.dynamics.segments.map((s) => s.steps).join(' + ')} steps` : '',
      // Captured frames: how many jumps, where the model's poses fill a gap, and keys not met as asked.
      r.captured ? `captured frames, ${r.captured.transitions.length} jump${r.captured.transitions.length === 1 ? '' : 's'}` : '',
      r.captured && r.captured.model_spans.length
        ? `model poses at frames ${r.captured.model_spans.map(([a, b]) => `${a}-${b}`).join(', ')} (no captured frame near)` : '',
      (() => {
        const approx = (r.keys || []).map((k, i) => (k.approximate ? i + 1 : 0)).filter((i) => i);
        return approx.length ? `key${approx.length > 1 ? 's' : ''} ${approx.join(', ')} approximate` : '';
      })(),
    ].filter((t) => t);
    $('synth-status').textContent = `${r.frames} frames · ${fmt(r.frames * r.frame_time, 1)} s · mean h ${fmt(r.mean_height, 1)} (straight ${fmt(r.straight_mean_height, 1)})${notes.map((t) => ` · ${t}`).join('')}`;
    playMotion(r);
  } catch (e) {
    notifyError('Could not make the motion through these keys.', e);
    $('synth-status').textContent = '';
  } finally {
    $('generate').disabled = store.state.keys.length < 2;
  }
}

// An exact training frame as a key or the base (item 14): the clip chooser
// and frame number under the key list.
function mountExactFrame() {
  const clipSel = $('exact-clip');
  const frameIn = $('exact-frame');
  const pick = () => {
    const m = store.state.model;
    const s = Number(clipSel.value);
    if (!m || !m.segments[s]) return null;
    const seg = m.segments[s];
    const i = Math.max(0, Math.min(seg.rows - 1, Math.floor(Number(frameIn.value) || 0)));
    frameIn.value = String(i);
    return { s, i, seg, x: [...m.latent[seg.first_row + i]] };
  };
  store.subscribe(['model'], ({ model }) => {
    clipSel.replaceChildren();
    for (const [s, seg] of (model?.segments || []).entries()) {
      const o = document.createElement('option');
      o.value = String(s);
      o.textContent = `${seg.name} (0–${seg.rows - 1})`;
      clipSel.appendChild(o);
    }
    for (const id of ['exact-clip', 'exact-frame', 'exact-key', 'exact-base']) $(id).disabled = !model;
  });
  clipSel.addEventListener('change', () => (frameIn.max = String((store.state.model?.segments[Number(clipSel.value)]?.rows ?? 1) - 1)));
  $('exact-key').addEventListener('click', () => {
    const p = pick();
    if (p) addKey(p.x, null, `frame:${p.seg.name}:${p.i}`);
  });
  $('exact-base').addEventListener('click', () => {
    const p = pick();
    if (p) setBase(`frame:${p.s}:${p.i}`);
  });
}

// The timeline's times (item 4): each key reached at times[k] seconds
// (times[0] = 0), undoable; the motion is made again at once.
export function setKeyTimes(times) {
  const keys = store.state.keys;
  if (times.length !== keys.length || store.state.keys.length < 2) return;
  pushUndo();
  keys.forEach((k, i) => {
    if (i === 0) delete k.time;
    else k.time = times[i];
  });
  store.notify('keys');
  if (!$('generate').disabled) $('generate').click();
}

// A key's hold (item 4): its pose kept still for `seconds`, undoable; the
// motion is made again at once.
export function setKeyHold(k, seconds) {
  const key = store.state.keys[k];
  if (!key || (key.hold ?? 0) === seconds) return;
  pushUndo();
  if (seconds > 0) key.hold = seconds;
  else delete key.hold;
  store.notify('keys');
  if (!$('generate').disabled) $('generate').click();
}
