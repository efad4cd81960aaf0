// posemap studio: the page served by `posemap serve`.  Everything the page
// shows comes from the JSON API (docs/api.md).  This is the composition
// root: it mounts one module per panel around the shared store
// (store.js), restores the session and loads what the server holds.
import { getJson } from './api.js';
import { $, notifyError } from './dom.js';
import { mountKeysPanel, updateKeyHeight } from './keys_panel.js';
import { mountLatentPanel } from './latent_panel.js';
import { mountMapsPanel, setBase } from './maps_panel.js';
import { loadMotion, mountPlayer } from './player.js';
import { mountPoseView } from './pose_view.js';
import { mountQueryPanel } from './query_panel.js';
import { applySession, hasTabSession, loadSession, markReady, mountSession } from './session.js';
import { store } from './store.js';
import { loadModel, mountModelFiles, refreshStatus, restoreMotionLater, syncWithServer } from './sync.js';
import { mountTrainingPanel } from './training_panel.js';

let session = loadSession();
const viewer = mountPoseView();
const latent = mountLatentPanel();
mountMapsPanel();
mountQueryPanel();
mountKeysPanel();
mountPlayer();
mountTrainingPanel();
mountModelFiles();
mountSession(session, (data) => {
  // What another tab changed: keys, labels, base, motion (session.js).
  const s = store.state;
  if (data.keys) store.set({ keys: data.keys.map((k) => ({ ...k, x: [...k.x] })) });
  if (data.labels && data.labels.join() !== s.labels.join()) store.set({ labels: data.labels });
  if (data.base && data.base !== s.base && s.model) setBase(data.base).catch(() => {});
  if ('motion' in data && data.motion?.id !== s.motion?.id) {
    if (data.motion && s.model) loadMotion(data.motion);
    else if (!data.motion && !data.reply) store.set({ motion: null });
  }
});

// The training and synthesis forms start at the server's defaults (the
// CLI's, /api/status), unless this tab's session holds its own values.
function applyFormDefaults(d, saved) {
  const values = {
    'opt-iterations': d?.train?.iterations, 'opt-encoding': d?.train?.encoding, 'opt-bc': d?.train?.back_constraints,
    'opt-every': d?.train?.every, 'opt-source': d?.synth?.source, 'opt-path': d?.synth?.path,
    'opt-tempo': d?.synth?.tempo, 'opt-fps': d?.synth?.frames_per_segment, 'opt-continue': d?.synth?.continue_seconds,
  };
  for (const [id, v] of Object.entries(values)) {
    if (v === undefined || (saved && id in saved)) continue;
    const el = $(id);
    if (el.type === 'checkbox') el.checked = !!v;
    else el.value = String(v);
    el.dispatchEvent(new Event('change'));
  }
}

async function start() {
  // A tab without work of its own starts from the server's session (the
  // newest of any tab, kept across restarts), else from localStorage's.
  if (!hasTabSession()) {
    const saved = await getJson('/api/session').catch(() => null);
    if (saved?.session && typeof saved.session === 'object') {
      session = saved.session;
      applySession(session);
    }
  }
  store.set({ ranges: session?.ranges || {} });
  const s = await getJson('/api/status');
  applyFormDefaults(s.defaults, session?.form);
  $('opt-every').max = s.max_every ?? 100;
  // The page's query settings: the session's, else the server's defaults
  // (the same as `posemap query`).
  const d = s.defaults || {};
  const keys = Array.isArray(session?.keys) ? session.keys.filter((k) => Array.isArray(k.x)).map((k) => ({ ...k, model: k.model ?? null })) : [];
  store.set({
    defaults: s.defaults,
    levels: session?.levels ?? d.levels ?? 5,
    thresholdP: session?.thresholdP ?? Number(String(d.threshold ?? 'p1').replace(/^p/, '')),
    normalize: session?.normalize ?? d.normalize ?? 'balanced',
    base: session?.base ?? d.base ?? 'mean',
    keys,
  });
  if (Array.isArray(session?.labels) && session.labels.length === 5) store.set({ labels: session.labels });
  await refreshStatus();
  if (s.model) {
    restoreMotionLater(session?.motionId);
    await loadModel();
    // Keys of the session belong to the model it showed; another model is
    // "older" for them.
    const st = store.state;
    if (session?.modelId != null && session.modelId !== st.modelId) {
      for (const k of st.keys) k.model = session.modelId;
      store.notify('keys');
    }
    for (const k of st.keys) if (k.model === st.modelId) updateKeyHeight(k);
  } else {
    $('latent-empty').style.display = 'flex';
    $('pose-caption').textContent = s.clips.length ? 'press Train' : 'add clips or the built-in samples';
  }
  // The objective curve of the last job survives reload.
  if (s.job?.id > 0) store.set({ job: await getJson('/api/train?since=0') });
}

start()
  .catch((e) => notifyError('The posemap server does not answer; the page keeps trying.', e))
  .finally(() => {
    markReady();
    setInterval(syncWithServer, 1000);
  });

// What this module composed, for scripts that import the page's module (the
// browser tests' hooks, tests/web/studio_hooks.js; a console): the page
// itself defines no globals.
export const studio = { store, latent, viewer };
