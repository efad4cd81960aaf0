// The user's work (base, labels, keys, clip ranges, the forms) survives
// reload and Back: kept in localStorage, per server origin, saved whenever a
// part of it changes once the page is ready.
import { store } from './store.js';

const SESSION_KEY = 'posemap-studio-session';
const FORM_IDS = ['opt-every', 'opt-encoding', 'opt-iterations', 'opt-optimizer', 'opt-bc', 'opt-dynamics', 'opt-continue', 'opt-source', 'opt-path', 'opt-tempo', 'opt-fps', 'opt-smooth'];
let ready = false;

export function loadSession() {
  try {
    return JSON.parse(localStorage.getItem(SESSION_KEY) || 'null');
  } catch {
    return null;
  }
}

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
    keys: s.keys.map((k) => ({ x: k.x, model: k.model })), modelId: s.modelId, form, ranges: s.ranges,
  };
  try {
    localStorage.setItem(SESSION_KEY, JSON.stringify(data));
  } catch {
    /* storage full or disabled: the page still works */
  }
}

export function mountSession(session) {
  for (const id of FORM_IDS) {
    const el = document.getElementById(id);
    if (session?.form && id in session.form) {
      if (el.type === 'checkbox') el.checked = !!session.form[id];
      else el.value = session.form[id];
    }
    el.addEventListener('change', saveSession);
  }
  store.subscribe(['base', 'labels', 'levels', 'thresholdP', 'normalize', 'keys', 'modelId', 'ranges'], saveSession);
}

// The page has loaded what the server holds: from now on changes are saved.
// body[data-ready] tells scripts and the browser tests the same.
export function markReady() {
  ready = true;
  saveSession();
  document.body.dataset.ready = 'true';
}
