// The player under the 3-D view: play / pause / scrub / step / speed / loop
// of the generated motion or a training clip, its BVH and glTF downloads, and the
// chooser of the training clip to play.
import { getJson } from './api.js';
import { $, fmt, notifyError, typing } from './dom.js';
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
  if (r.kind !== 'clip') {
    $('clip-play').value = '';
    $('download').href = r.bvh_url;
    $('download-glb').href = r.bvh_url.replace(/\.bvh$/, '.glb');
  }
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
