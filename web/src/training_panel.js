// Data and training: the clip list with each clip's frame range, adding BVH
// files (picker or drop), the training options, Train / Cancel / the partial
// model, the job's progress, settings and objective curve.
import { getJson, postJson, postText, del } from './api.js';
import { ObjectiveCurve } from './curve.js';
import { $, fmt, toast } from './dom.js';
import { store } from './store.js';
import { syncWithServer } from './sync.js';

let curve = null;

export function mountTrainingPanel() {
  curve = new ObjectiveCurve($('curve'));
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
      toast(e.message);
    }
  });
  $('load-partial').addEventListener('click', async () => {
    try {
      await postJson('/api/train/partial', {});
      $('load-partial').hidden = true;
      await syncWithServer();
    } catch (e) {
      toast(e.message);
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
    toast(e.message);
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

async function addFiles(files) {
  let last = null;
  for (const f of files) {
    if (!/\.bvh$/i.test(f.name)) {
      toast(`${f.name}: not a .bvh file`);
      continue;
    }
    try {
      const text = await f.text();
      last = await postText(`/api/clips?name=${encodeURIComponent(f.name.replace(/\.bvh$/i, ''))}`, text);
      for (const w of last.warnings || []) toast(w, 'info');
    } catch (e) {
      toast(`${f.name}: ${e.message}`);
    }
  }
  if (last) store.set({ clips: last.clips });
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
    toast(`Train: ${e.message}`);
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
        if (job.state === 'failed') toast(`Training failed: ${job.error}`);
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
  const running = job.state === 'running';
  $('cancel').disabled = !running;
  const tail = running && job.remaining != null ? ` · ~${fmt(job.remaining, 0)} s left` : '';
  const obj = job.objective_now != null ? ` · objective ${fmt(job.objective_now, 1)}` : '';
  $('train-status').textContent = `${job.state}${running ? ` · iteration ${job.iteration}/${job.total}` : job.message ? ` · ${job.message}` : ''}${obj}${tail}`;
  if (running && prev?.state !== 'running') pollJob();
}
