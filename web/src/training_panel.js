// Data and training: the clip list with each clip's frame range, adding BVH
// files (picker or drop), the training options, Train / Cancel / the partial
// model, the job's progress, settings and objective curve.
import { getJson, postJson, postText, del } from './api.js';
import { ObjectiveCurve } from './curve.js';
import { $, fmt, notifyError, toast } from './dom.js';
import { store } from './store.js';
import { syncWithServer } from './sync.js';

let curve = null;

export function mountTrainingPanel() {
  curve = new ObjectiveCurve($('curve'));
  $('add-files-btn').addEventListener('click', () => $('add-files').click());
  $('size-limit').textContent = `(up to ${mb(MAX_UPLOAD)} each)`;
  $('add-files').addEventListener('change', (e) => {
    addFiles([...e.target.files]);
    e.target.value = '';
  });
  $('load-samples').addEventListener('click', () => changeClips(() => postJson('/api/clips/samples', {})));
  installDrop();
  $('train').addEventListener('click', train);
  $('cancel').addEventListener('click', async () => {
    try {
      store.set({ job: await postJson('/api/train/cancel', {}) });
    } catch (e) {
      notifyError('Could not stop the training.', e);
    }
  });
  $('load-partial').addEventListener('click', async () => {
    try {
      await postJson('/api/train/partial', {});
      $('load-partial').hidden = true;
      await syncWithServer();
    } catch (e) {
      notifyError('Could not load the partial model.', e);
    }
  });
  store.subscribe(['clips'], renderClips);
  store.subscribe(['job'], showJob);
  store.subscribe(['clips', 'job'], ({ clips, job }) => {
    const running = job?.state === 'running';
    $('train').disabled = running || clips.length === 0;
    $('train').title = running ? 'A training job is running (Cancel stops it)' : 'Train a Scaled GPLVM on the clips above';
  });
}

// A request that answers with the clip list.
async function changeClips(request) {
  try {
    store.set({ clips: (await request()).clips });
  } catch (e) {
    notifyError('Could not change the clips.', e);
  }
}

function renderClips({ clips, ranges }) {
  const list = $('clip-list');
  list.innerHTML = '';
  clips.forEach((c) => {
    const li = document.createElement('li');
    const r = ranges[c.name] || [0, c.frames];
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
      if (a === 0 && b === c.frames) delete ranges[c.name];
      else ranges[c.name] = [a, b];
      store.notify('ranges');
    };
    li.querySelector('.r0').addEventListener('change', onRange);
    li.querySelector('.r1').addEventListener('change', onRange);
    li.querySelector('.x').addEventListener('click', () => changeClips(() => del(`/api/clips/${encodeURIComponent(c.name)}`)));
    list.appendChild(li);
  });
}

// The server takes bodies up to 64 MiB (docs/api.md); said before an upload.
export const MAX_UPLOAD = 64 * 1024 * 1024;
const mb = (n) => `${(n / (1024 * 1024)).toFixed(n < 10 * 1024 * 1024 ? 1 : 0)} MB`;

// Uploads one file after another.  Every problem is listed in one notice
// (not only the last); a name already in the list gets a free one ("walk
// (2)") and the notice says so, instead of silently replacing a clip.
async function addFiles(files) {
  const problems = [];
  const renamed = [];
  const taken = new Set(store.state.clips.map((c) => c.name));
  let last = null;
  const big = files.filter((f) => f.size > 8 * 1024 * 1024);
  if (big.length) toast(`Uploading ${big.map((f) => `${f.name} (${mb(f.size)})`).join(', ')}: the server takes files up to ${mb(MAX_UPLOAD)}.`, 'info', { id: 'upload' });
  for (const [n, f] of files.entries()) {
    if (!/\.bvh$/i.test(f.name)) {
      problems.push(`${f.name}: not a .bvh file`);
      continue;
    }
    if (f.size > MAX_UPLOAD) {
      problems.push(`${f.name}: ${mb(f.size)} is more than the ${mb(MAX_UPLOAD)} the server takes (subsample or trim it first)`);
      continue;
    }
    const base = f.name.replace(/\.bvh$/i, '');
    let name = base;
    for (let k = 2; taken.has(name); k++) name = `${base} (${k})`;
    if (name !== base) renamed.push(`${f.name} → "${name}" (a clip "${base}" is already loaded)`);
    $('train-status').textContent = `uploading ${f.name} (${n + 1} of ${files.length}, ${mb(f.size)})…`;
    try {
      const text = await f.text();
      last = await postText(`/api/clips?name=${encodeURIComponent(name)}`, text);
      taken.add(name);
      for (const w of last.warnings || []) problems.push(`${f.name}: ${w}`);
    } catch (e) {
      problems.push(`${f.name}: ${e.message}`);
    }
  }
  $('train-status').textContent = 'idle';
  if (last) store.set({ clips: last.clips });
  if (renamed.length) toast('Clips with names already in the list were added under new names:', 'info', { items: renamed });
  if (problems.length) toast(`${problems.length} of ${files.length} file${files.length === 1 ? '' : 's'} had a problem:`, 'error', { items: problems });
}

function installDrop() {
  let depth = 0;
  const show = (on) => {
    $('drop-overlay').classList.toggle('show', on);
    $('drop-zone').classList.toggle('over', on);
  };
  window.addEventListener('dragenter', (e) => {
    if (![...(e.dataTransfer?.types || [])].includes('Files')) return;
    depth++;
    show(true);
  });
  window.addEventListener('dragleave', () => {
    depth = Math.max(0, depth - 1);
    if (!depth) show(false);
  });
  window.addEventListener('dragover', (e) => e.preventDefault());
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    depth = 0;
    show(false);
    if (e.dataTransfer?.files?.length) addFiles([...e.dataTransfer.files]);
  });
}

async function train() {
  const body = {
    every: Number($('opt-every').value),
    encoding: $('opt-encoding').value,
    iterations: Number($('opt-iterations').value),
    optimizer: $('opt-optimizer').value,
    back_constraints: $('opt-bc').checked,
    dynamics: $('opt-dynamics').value,
  };
  const { clips, ranges } = store.state;
  const frames = {};
  for (const c of clips) if (ranges[c.name]) frames[c.name] = [ranges[c.name][0], ranges[c.name][1] >= c.frames ? -1 : ranges[c.name][1]];
  if (Object.keys(frames).length) body.frames = frames;
  try {
    curve.reset(body.iterations);
    store.set({ job: await postJson('/api/train', body) });
    pollJob();
  } catch (e) {
    notifyError('Could not start the training.', e);
  }
}

let polling = false;
async function pollJob() {
  if (polling) return;
  polling = true;
  try {
    for (;;) {
      const job = await getJson(`/api/train?since=${curve.values.length}`);
      store.set({ job });
      if (job.state !== 'running') {
        if (job.state === 'done' || (job.state === 'cancelled' && job.model_ready)) await syncWithServer();
        if (job.state === 'failed') toast('The training failed; the previous model stays.', 'error', { detail: job.error });
        break;
      }
      await new Promise((r) => setTimeout(r, 250));
    }
  } finally {
    polling = false;
  }
}

// The job: from this page's Train, the poll, or /api/status (a job started
// elsewhere, or before a reload).
let shown = null;
function showJob({ job }) {
  const prev = shown;
  shown = job;
  // A job started elsewhere (or after a reload): its whole curve, on its own axis.
  if (job.id !== prev?.id && job.id > 0) curve.reset(job.total);
  if (job.objective && job.since != null && job.since <= curve.values.length) curve.append(job.since, job.objective, job.total);
  $('load-partial').hidden = !job.partial_available;
  const st = job.settings || {};
  $('job-settings').textContent = job.id > 0
    ? `job ${job.id}: ${st.iterations} iterations · subsample ${st.every} · ${st.encoding} · ${st.optimizer}${st.back_constraints ? ' · back-constraints' : ''}${st.dynamics && st.dynamics !== 'none' ? ` · dynamics ${st.dynamics}` : ''}${st.frames && Object.keys(st.frames).length ? ` · ranges ${Object.entries(st.frames).map(([n, r]) => `${n} ${r[0]}–${r[1] < 0 ? 'end' : r[1]}`).join(', ')}` : ''}`
    : '';
  const frac = job.total > 0 ? Math.min(1, job.iteration / job.total) : 0;
  $('progress-bar').style.width = `${(job.state === 'done' ? 1 : frac) * 100}%`;
  $('progress-bar').parentElement.setAttribute('aria-valuenow', String(Math.round((job.state === 'done' ? 1 : frac) * 100)));
  $('job-settings').title = $('job-settings').textContent;
  const running = job.state === 'running';
  $('cancel').disabled = !running;
  const tail = running && job.remaining != null ? ` · ~${fmt(job.remaining, 0)} s left` : '';
  const obj = job.objective_now != null ? ` · objective ${fmt(job.objective_now, 1)}` : '';
  $('train-status').textContent = `${job.state}${running ? ` · iteration ${job.iteration}/${job.total}` : job.message ? ` · ${job.message}` : ''}${obj}${tail}`;
  if (running && prev?.state !== 'running') pollJob();
}
