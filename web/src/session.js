// The user's work survives reload and Back, per tab, and is shared between
// the tabs of one browser (item 7):
// - per tab (sessionStorage): everything, so a reload of this tab brings back
//   its own forms, keys, labels, base, clip ranges and level settings;
// - between tabs (BroadcastChannel "posemap-studio"): the keys, the labels,
//   the base pose and the generated motion follow every edit at once; a new
//   tab asks the open ones for them;
// - localStorage keeps the last state written by any tab, only to seed a tab
//   opened when no other is open.  No tab's save overwrites another tab's.
// - the server (POST /api/session) keeps the newest state of any tab in its
//   state folder, with the model and the last motion (issue 27 item 8): a
//   new tab, another browser or a restarted server starts from it.
import { postJson } from './api.js';
import { toast } from './dom.js';
import { store } from './store.js';

const SESSION_KEY = 'posemap-studio-session';
const FORM_IDS = ['opt-every', 'opt-encoding', 'opt-iterations', 'opt-optimizer', 'opt-bc', 'opt-dynamics', 'opt-continue', 'opt-source', 'opt-path', 'opt-tempo', 'opt-fps', 'opt-smooth'];
const SHARED = ['keys', 'labels', 'base', 'motion'];
let ready = false;
let applying = false; // a change that came from another tab is not sent back
const channel = typeof BroadcastChannel === 'function' ? new BroadcastChannel('posemap-studio') : null;

const read = (storage) => {
  try {
    return JSON.parse(storage.getItem(SESSION_KEY) || 'null');
  } catch {
    return null;
  }
};

export function loadSession() {
  return read(sessionStorage) || read(localStorage);
}

// This tab has work of its own (a reload), which wins over the server's.
export const hasTabSession = () => !!read(sessionStorage);

// A session from elsewhere (the server's, a project): its forms and its
// work in the store.  Keys keep the id of the model they were placed on.
export function applySession(session) {
  applyForms(session);
  const s = store.state;
  const keys = Array.isArray(session.keys) ? session.keys.filter((k) => Array.isArray(k.x)).map((k) => ({ ...k, x: [...k.x], model: k.model ?? null })) : s.keys;
  store.set({
    keys,
    labels: Array.isArray(session.labels) && session.labels.length === 5 ? session.labels : s.labels,
    base: session.base ?? s.base,
    levels: session.levels ?? s.levels,
    thresholdP: session.thresholdP ?? s.thresholdP,
    normalize: session.normalize ?? s.normalize,
    ranges: session.ranges || s.ranges,
  });
}

function applyForms(session) {
  for (const id of FORM_IDS) {
    const el = document.getElementById(id);
    if (session?.form && id in session.form) {
      if (el.type === 'checkbox') el.checked = !!session.form[id];
      else el.value = session.form[id];
    }
  }
}

// To the server at most every half second (a drag saves many times).
let serverTimer = 0;
let serverText = '';
let autosaveWarned = false;
function saveToServer(text) {
  serverText = text;
  if (serverTimer) return;
  serverTimer = setTimeout(async () => {
    serverTimer = 0;
    try {
      const r = await postJson('/api/session', JSON.parse(serverText));
      if (r.autosave_error && !autosaveWarned) {
        autosaveWarned = true;
        toast('The server could not autosave your work (it is kept while the server runs).', 'error', { detail: r.autosave_error });
      }
    } catch {
      /* the server is away: the "server gone" badge says so; the next change saves */
    }
  }, 500);
}

const keysOut = (keys) => keys.map((k) => ({ x: k.x, model: k.model, ...(k.approx ? { approx: k.approx } : {}), ...(k.spec ? { spec: k.spec } : {}), ...(k.time != null ? { time: k.time } : {}), ...(k.hold ? { hold: k.hold } : {}) }));

function saveSession() {
  if (!ready) return;
  const s = store.state;
  const form = {};
  for (const id of FORM_IDS) {
    const el = document.getElementById(id);
    form[id] = el.type === 'checkbox' ? el.checked : el.value;
  }
  const data = {
    base: s.base, labels: s.labels, levels: s.levels, thresholdP: s.thresholdP, normalize: s.normalize,
    keys: keysOut(s.keys), modelId: s.modelId, form, ranges: s.ranges,
    // The generated motion shown (a reload asks the server for it again).
    motionId: s.motion && s.motion.kind !== 'clip' ? s.motion.id : null,
  };
  const text = JSON.stringify(data);
  saveToServer(text);
  for (const storage of [sessionStorage, localStorage]) {
    try {
      storage.setItem(SESSION_KEY, text);
    } catch {
      /* storage full or disabled: the page still works */
    }
  }
}

// The shared part of the state as a message (the motion without its typed
// array, rebuilt by the receiver).
function shared(fields) {
  const s = store.state;
  const out = {};
  for (const f of fields) {
    if (f === 'keys') out.keys = keysOut(s.keys);
    else if (f === 'motion') out.motion = s.motion ? { ...s.motion, positionsArr: undefined } : null;
    else if (f === 'labels') out.labels = [...s.labels];
    else out[f] = s[f];
  }
  return { type: 'state', modelId: s.modelId, ...out };
}

function broadcast(fields) {
  if (!channel || applying || !ready) return;
  channel.postMessage(shared(fields));
}

// `onRemote` is told of what another tab changed (the page loads the maps of
// a new base, plays a new motion).
export function mountSession(session, onRemote) {
  applyForms(session);
  for (const id of FORM_IDS) document.getElementById(id).addEventListener('change', saveSession);
  store.subscribe(['base', 'labels', 'levels', 'thresholdP', 'normalize', 'keys', 'modelId', 'ranges', 'motion'], saveSession);
  for (const f of SHARED) store.subscribe([f], () => broadcast([f]));
  if (!channel) return;
  channel.onmessage = ({ data }) => {
    if (data?.type === 'hello') {
      // A reply: what this tab has, not an edit (its "no motion" clears nothing).
      if (ready) channel.postMessage({ ...shared(SHARED), reply: true });
      return;
    }
    if (data?.type !== 'state' || !ready) return;
    // Another model's keys and motion do not apply here.
    if (data.modelId !== store.state.modelId && ('keys' in data || 'motion' in data)) return;
    applying = true;
    try {
      onRemote(data);
    } finally {
      applying = false;
    }
  };
}

// The page has loaded what the server holds: from now on changes are saved
// and shared; the open tabs are asked for their keys, labels, base and motion.
// body[data-ready] tells scripts and the browser tests the same.
export function markReady() {
  ready = true;
  saveSession();
  channel?.postMessage({ type: 'hello' });
  document.body.dataset.ready = 'true';
}
