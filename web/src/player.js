// The player under the 3-D view: play / pause / scrub / step / speed / loop
// of the generated motion or a training clip, its BVH and glTF downloads, and the
// chooser of the training clip to play.
import { getJson } from './api.js';
import { $, fmt, notifyError, typing } from './dom.js';
import { setKeyHold, setKeyTimes } from './keys_panel.js';
import { store } from './store.js';

export function mountPlayer() {
  $('play').addEventListener('click', togglePlay);
  $('frame-input').addEventListener('change', () => {
    stopPlayback();
    setFrame(Number($('frame-input').value) || 0);
  });
  $('scrub').addEventListener('input', () => {
    stopPlayback();
    setFrame(Number($('scrub').value));
  });
  $('clip-play').addEventListener('change', async () => {
    const v = $('clip-play').value;
    if (v === '') return;
    try {
      await playTrainingClip(Number(v));
    } catch (e) {
      notifyError('Could not play that training clip.', e);
    }
  });
  document.addEventListener('keydown', (e) => {
    if (typing(e) || !store.state.motion) return;
    if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && e.target.id !== 'latent') {
      e.preventDefault();
      stopPlayback();
      setFrame(Math.floor(store.state.frame) + (e.key === 'ArrowRight' ? 1 : -1));
    } else if (e.key === ' ') {
      e.preventDefault();
      togglePlay();
    }
  });
  store.subscribe(['motion', 'frame', 'playing'], updatePlayer);
  store.subscribe(['motion'], renderKeyMarks);
  store.subscribe(['motion'], resetDownloadRange);
  for (const id of ['dl-in', 'dl-out', 'dl-inplace']) $(id).addEventListener('change', downloadLinks);
  $('key-pop-close').addEventListener('click', () => ($('key-pop').hidden = true));
  $('key-hold').addEventListener('change', () => {
    const k = Number($('key-pop').dataset.key);
    setKeyHold(k, Math.max(0, Math.min(10, Number($('key-hold').value) || 0)));
  });
  store.subscribe(['model'], renderClipChooser);
}

// Plays a motion (an /api/synth or /api/clip answer) from its first frame.
export function playMotion(r) {
  loadMotion(r);
  startPlayback();
}

// A motion in the player at its first frame, paused (also one from another tab).
export function loadMotion(r) {
  r.positionsArr = new Float32Array(r.positions);
  r.J = store.state.model.parents.length;
  if (r.kind !== 'clip') $('clip-play').value = ''; // its download links follow the motion (downloadLinks)
  store.set({ motion: r, frame: 0 });
}

let lastTick = 0;
function tick(now) {
  const { playing, motion: m, frame } = store.state;
  if (!playing || !m) return;
  const dt = (now - lastTick) / 1000;
  lastTick = now;
  let f = frame + (dt * Number($('speed').value)) / m.frame_time;
  let still = true;
  if (f >= m.frames) {
    if ($('loop').checked) f %= m.frames;
    else {
      f = m.frames - 1;
      still = false;
    }
  }
  store.set({ frame: f, playing: still });
  if (still) requestAnimationFrame(tick);
}

export function startPlayback() {
  const m = store.state.motion;
  if (!m) return;
  if (store.state.frame >= m.frames - 1) store.set({ frame: 0 });
  store.set({ playing: true });
  lastTick = performance.now();
  requestAnimationFrame(tick);
}

export function stopPlayback() {
  store.set({ playing: false });
}

function togglePlay() {
  if (store.state.playing) stopPlayback();
  else startPlayback();
}

function setFrame(f) {
  const m = store.state.motion;
  if (m) store.set({ frame: Math.min(m.frames - 1, Math.max(0, f)) });
}

function updatePlayer() {
  const { motion: m, frame, playing } = store.state;
  const has = !!m;
  $('play').disabled = !has;
  $('scrub').disabled = !has;
  $('frame-input').disabled = !has;
  if (!has) {
    $('time').textContent = '0 / 0';
    $('download').classList.add('disabled');
    $('download-glb').classList.add('disabled');
    $('play').textContent = '▶';
    return;
  }
  const f = Math.floor(frame);
  $('download').classList.toggle('disabled', m.kind === 'clip');
  $('download-glb').classList.toggle('disabled', m.kind === 'clip');
  $('scrub').max = m.frames - 1;
  $('scrub').value = f;
  $('frame-input').max = m.frames - 1;
  if (document.activeElement !== $('frame-input')) $('frame-input').value = f;
  $('time').textContent = `${f} / ${m.frames - 1} · ${fmt(f * m.frame_time, 2)} s / ${fmt((m.frames - 1) * m.frame_time, 2)} s`;
  $('play').textContent = playing ? '❚❚' : '▶';
  // A training clip's frame on the timeline is the exact frame card 4's
  // "+ key" and "as base" take (item 14: exact keys and bases from the timeline).
  if (m.kind === 'clip' && m.segment != null && document.activeElement !== $('exact-frame')) {
    $('exact-clip').value = String(m.segment);
    $('exact-frame').value = String(f);
  }
}

// The chosen clip replaces the generated motion in the player (the keys stay;
// Generate makes a new motion).  Its frames come from /api/clip: the captured
// frames when the server still has the clip, else the model's reconstruction.
function renderClipChooser({ model }) {
  const sel = $('clip-play');
  sel.replaceChildren();
  const none = document.createElement('option');
  none.value = '';
  none.textContent = 'training clip…';
  sel.appendChild(none);
  (model?.segments || []).forEach((seg, k) => {
    const o = document.createElement('option');
    o.value = String(k);
    o.textContent = `${seg.name} (${seg.rows} frames)`;
    sel.appendChild(o);
  });
  sel.disabled = !model;
}

async function playTrainingClip(k) {
  const modelId = store.state.modelId;
  const r = await getJson(`/api/clip?segment=${k}`);
  if (store.state.modelId !== modelId) return;
  r.kind = 'clip';
  $('synth-status').textContent = `training clip ${r.name}: ${r.frames} frames · ${fmt(r.frames * r.frame_time, 1)} s (${r.source})`;
  playMotion(r);
}

// The keys on the timeline (item 4): a marker at each key's frame, its time
// in its name; a click goes to that frame; dragging one (not the first, the
// start) sets the time its key is reached, and the motion is made again.
function renderKeyMarks() {
  const box = $('key-marks');
  box.replaceChildren();
  $('key-pop').hidden = true;
  const m = store.state.motion;
  if (!m || m.kind === 'clip' || !Array.isArray(m.key_frames) || m.frames < 2) return;
  m.key_frames.forEach((f, k) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'key-mark';
    b.style.left = `${(100 * f) / (m.frames - 1)}%`;
    const what = `key ${k + 1} at ${fmt(f * m.frame_time, 2)} s (frame ${f})`;
    b.title = what;
    b.setAttribute('aria-label', `Go to ${what}`);
    b.addEventListener('click', () => {
      if (dragged) return;
      stopPlayback();
      setFrame(f);
      openKeyPop(k);
    });
    if (k > 0) b.addEventListener('pointerdown', (e) => dragMark(e, b, k));
    box.appendChild(b);
  });
}

// A new motion downloads whole, as generated, until the trim says otherwise.
function resetDownloadRange() {
  const m = store.state.motion;
  const last = m ? Math.max(0, m.frames - 1) : 0;
  for (const id of ['dl-in', 'dl-out']) $(id).max = String(last);
  $('dl-in').value = '0';
  $('dl-out').value = String(last);
  downloadLinks();
}

// The BVH and glTF links with the trim (in, out) and in place asked
// (docs/api.md, GET /api/synth/ID.bvh).
function downloadLinks() {
  const m = store.state.motion;
  if (!m || m.kind === 'clip' || !m.bvh_url) return;
  const last = m.frames - 1;
  const clampFrame = (v, d) => Math.max(0, Math.min(last, Number.isFinite(v) ? Math.round(v) : d));
  let a = clampFrame(Number($('dl-in').value), 0);
  let b = clampFrame(Number($('dl-out').value), last);
  if (b < a) [a, b] = [b, a];
  $('dl-in').value = String(a);
  $('dl-out').value = String(b);
  const q = new URLSearchParams();
  if (a > 0) q.set('in', String(a));
  if (b < last) q.set('out', String(b));
  if ($('dl-inplace').checked) q.set('in_place', '1');
  const tail = q.toString() ? `?${q}` : '';
  $('download').href = m.bvh_url + tail;
  $('download-glb').href = m.bvh_url.replace(/\.bvh$/, '.glb') + tail;
  // Marked, not retitled: the row keeps its width.
  $('dl-opts').querySelector('summary').classList.toggle('on', !!tail);
  $('dl-opts').querySelector('summary').title = tail ? `Downloads hold frames ${a}–${b}${$('dl-inplace').checked ? ', in place' : ''}` : 'What the downloads hold: a frame range (in, out) and in place (the root\'s travel removed)';
}

// Dragging a key's marker: it moves between its neighbours (a frame from
// each) and the time readout shows where; on release every key gets its
// time, the dragged one the new one (keys_panel.js setKeyTimes).
let dragged = false;
function dragMark(e, b, k) {
  const m = store.state.motion;
  const track = $('key-marks').getBoundingClientRect();
  const kf = m.key_frames;
  const lo = kf[k - 1] + 1;
  const hi = k + 1 < kf.length ? kf[k + 1] - 1 : Number.MAX_SAFE_INTEGER;
  let frame = kf[k];
  dragged = false;
  b.setPointerCapture(e.pointerId);
  const move = (ev) => {
    const f = Math.round(((ev.clientX - track.left) / Math.max(1, track.width)) * (m.frames - 1));
    frame = Math.max(lo, Math.min(hi, f));
    dragged = dragged || frame !== kf[k];
    b.style.left = `${(100 * Math.min(frame, m.frames - 1)) / (m.frames - 1)}%`;
    $('time').textContent = `key ${k + 1} → ${fmt(frame * m.frame_time, 2)} s`;
  };
  const up = () => {
    b.removeEventListener('pointermove', move);
    b.removeEventListener('pointerup', up);
    if (!dragged) return;
    setKeyTimes(kf.map((f, i) => (i === k ? frame : f) * m.frame_time));
    setTimeout(() => (dragged = false), 0);
  };
  b.addEventListener('pointermove', move);
  b.addEventListener('pointerup', up);
}

// A key's marker clicked: its time and its hold (keys_panel.js setKeyHold).
function openKeyPop(k) {
  const m = store.state.motion;
  const key = store.state.keys[k];
  if (!m || !key) return;
  const pop = $('key-pop');
  pop.dataset.key = String(k);
  pop.style.left = `calc(8px + (100% - 16px) * ${m.key_frames[k] / Math.max(1, m.frames - 1)})`;
  $('key-pop-what').textContent = `key ${k + 1} · ${fmt(m.key_frames[k] * m.frame_time, 2)} s`;
  $('key-hold').value = String(key.hold ?? 0);
  pop.hidden = false;
}
