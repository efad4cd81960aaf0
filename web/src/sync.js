// The page and the server: the model shown (loaded whole when its revision
// changes, here or in another tab), the clip list and the job from
// /api/status (polled), and the model files (open, save) in the top bar.
import { getJson, postText } from './api.js';
import { applySession } from './session.js';
import { $, notifyError, toast } from './dom.js';
import { setBase } from './maps_panel.js';
import { GRID } from './model_util.js';
import { loadMotion, stopPlayback } from './player.js';
import { showPose } from './pose_view.js';
import { store } from './store.js';

export function mountModelFiles() {
  $('open-model-btn').addEventListener('click', () => $('open-model').click());
  $('open-model').addEventListener('change', async (e) => {
    const f = e.target.files[0];
    e.target.value = '';
    if (!f) return;
    try {
      await postText('/api/model', await f.text());
      await syncWithServer();
      toast(`Opened ${f.name}`, 'info');
    } catch (err) {
      notifyError(`Could not open ${f.name} as a model.`, err);
    }
  });
  store.subscribe(['model'], ({ model: m }) => {
    $('latent-empty').style.display = m ? 'none' : 'flex';
    if (!m) return;
    $('model-status').textContent = `${m.segments.length} clips · ${m.frames} frames · ${m.gp} GP · D = ${m.features} · ${m.encoding}`;
    $('model-status').classList.add('ready');
    $('save-model').classList.remove('disabled');
    $('save-project').classList.remove('disabled');
  });
  // A project (Save project, or `posemap pack`): the server opens its model,
  // session and motion; the page takes its keys, labels, base and settings.
  $('open-project-btn').addEventListener('click', () => $('open-project').click());
  $('open-project').addEventListener('change', async (e) => {
    const f = e.target.files[0];
    e.target.value = '';
    if (!f) return;
    try {
      const r = await postText('/api/project', await f.text());
      applySession(r.session || {});
      stopPlayback();
      store.set({ motion: null });
      restoreMotionLater(r.motion);
      reloadModel = true;
      await syncWithServer();
      toast(`Opened the project ${f.name}`, 'info');
    } catch (err) {
      notifyError(`Could not open ${f.name} as a project.`, err);
    }
  });
}

let seenClips = null;
export async function refreshStatus() {
  const s = await getJson('/api/status');
  if (s.clips_revision !== seenClips) {
    seenClips = s.clips_revision;
    store.set({ clips: s.clips });
  }
  if (s.job) store.set({ job: s.job });
  return s;
}

// Every page learns of models, clips and jobs changed elsewhere (another
// tab, a script): /api/status carries revisions, polled once a second.
let loadingModel = false;
let reloadModel = false; // after a reconnect or a project: load the model whatever its id
export async function syncWithServer() {
  try {
    const s = await refreshStatus();
    connection(true);
    const id = s.model?.id ?? null;
    if (id === null && store.state.model) {
      // A restarted server without the model: the picture stays, but no "ready".
      $('model-status').textContent = 'the server holds no model now: train or open one';
      $('model-status').classList.remove('ready');
    }
    if (id !== null && (id !== store.state.modelId || reloadModel) && !loadingModel) {
      loadingModel = true;
      reloadModel = false;
      try {
        await loadModel();
      } finally {
        loadingModel = false;
      }
    }
  } catch {
    // The server went away: said at once, and again when it is back.
    connection(false);
  }
}

// "Server gone / reconnected" (item 16): a badge in the top bar while the
// server does not answer; when it answers again the page reloads what it holds.
let online = true;
function connection(ok) {
  const el = $('conn');
  if (ok === online) return;
  online = ok;
  el.hidden = false;
  el.classList.toggle('ok', ok);
  el.textContent = ok ? 'reconnected' : 'server gone: your work here is kept, retrying…';
  if (ok) {
    setTimeout(() => {
      if (online) el.hidden = true;
    }, 4000);
    // A restarted server may hold another model (or none): load what it has.
    // Model ids are content hashes, so the same model (restored from the
    // server's state folder) keeps its keys and motion.
    seenClips = null;
    reloadModel = true;
  }
}

export async function loadModel() {
  $('latent-busy').hidden = false;
  const m = await getJson('/api/model');
  const s = store.state;
  const changed = s.modelId != null && m.id !== s.modelId;
  // Keys survive a model change but are marked as placed on the older model
  // (their latent points mean other poses now) until the user keeps them.
  for (const k of s.keys) if (k.model == null) k.model = m.id;
  // The same model again (a reconnect, a project) keeps the motion.
  const keep = s.modelId === m.id && s.motion && s.motion.kind !== 'clip';
  if (!keep) stopPlayback();
  // Until the new heat map and maps arrive, nothing of the old model shows.
  store.set({ model: m, modelId: m.id, motion: keep ? s.motion : null, region: null, field: null, maps: null });
  store.set({ field: await getJson(`/api/latent/grid?grid=${GRID}`) });
  const base = !s.base.startsWith('frame:') || !changed ? s.base : 'mean';
  await setBase(base).catch(() => setBase('mean'));
  $('latent-busy').hidden = true;
  // Show a pose at once: the first training frame.
  const first = m.segments[0];
  const at = m.latent[first.first_row];
  const pose = await getJson(`/api/pose?x=${at[0]}&y=${at[1]}`);
  showPose(pose.positions, `${first.name} · frame 0`);
  if (changed && s.keys.length) toast('The model changed: the keys were placed on the older model (see the key list).', 'info');
  if (!store.state.motion) await restoreMotion();
}

// The motion the session showed (its id; null: none), asked of the server
// once the model is loaded.
let wantedMotion = null;
export function restoreMotionLater(id) {
  wantedMotion = id ?? null;
}

// The server's last motion (kept across reloads and restarts) when it is the
// one the session showed and was made on the model shown: a motion the user
// let go (by editing the keys) stays gone.
async function restoreMotion() {
  if (wantedMotion === null) return;
  try {
    // Asked first, so a page without one makes no failing request.
    const saved = await getJson('/api/session');
    if (saved.motion?.model_id !== store.state.modelId || saved.motion?.id !== wantedMotion) return;
    wantedMotion = null;
    const r = await getJson('/api/motion');
    if (r.model_id === store.state.modelId && !store.state.motion) loadMotion(r);
  } catch {
    /* the server went away meanwhile: the badge says so */
  }
}
