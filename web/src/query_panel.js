// The target query: the labels under the maps, the height threshold, the
// levels and their scale -> the region where every part matches (drawn by
// the latent panel) and its ranked candidates, described in words here.
import { postJson, latestOnly } from './api.js';
import { $, esc, fmt, measure } from './dom.js';
import { setBase } from './maps_panel.js';
import { GRID, withLevelArrays } from './model_util.js';
import { store } from './store.js';

const PICK_LABELS = 'Pick labels under the maps (card 5): the poses that match show here.';

export function mountQueryPanel() {
  $('threshold').addEventListener('input', () => store.set({ thresholdP: Number($('threshold').value) }));
  // Levels or scale: the old region and candidates are stale at once.
  $('levels').addEventListener('change', () => {
    clearRegion('computing the maps for the new levels…');
    store.set({ levels: Number($('levels').value) });
    setBase(store.state.base);
  });
  $('normalize').addEventListener('change', () => {
    clearRegion('computing the maps on the new scale…');
    store.set({ normalize: $('normalize').value });
    setBase(store.state.base);
  });
  $('clear-labels').addEventListener('click', () => store.set({ labels: [0, 0, 0, 0, 0] }));
  // The controls show the state (set from the session or the server's defaults).
  store.subscribe(['thresholdP'], ({ thresholdP }) => {
    $('threshold').value = String(thresholdP);
    $('threshold-val').textContent = `p${thresholdP}`;
  });
  store.subscribe(['levels'], ({ levels }) => ($('levels').value = String(levels)));
  store.subscribe(['normalize'], ({ normalize }) => ($('normalize').value = normalize));
  store.subscribe(['labels', 'thresholdP', 'maps'], () => runQuery());
}

function clearRegion(message) {
  store.set({ region: null });
  $('query-status').textContent = message;
}

const runQuery = latestOnly(async () => {
  const s = store.state;
  if (!s.model || !s.maps) return;
  if (!s.labels.some((l) => l)) {
    clearRegion(PICK_LABELS);
    return;
  }
  const t0 = performance.now();
  const body = { labels: s.labels, levels: s.levels, base: s.base, threshold: `p${s.thresholdP}`, grid: GRID, normalize: s.normalize, nearest: true };
  const ans = withLevelArrays(await postJson('/api/query', body));
  // A newer choice (labels, levels, scale) was made meanwhile: drop this one.
  if (ans.labels !== s.labels.map((l) => `L${l}`).join(',') || ans.levels !== s.levels || ans.normalization !== s.normalize) return;
  const asked = `{${s.labels.map((l) => `L${l}`).join(',')}}`;
  const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;
  let region;
  let html;
  if (ans.cells > 0) {
    region = { ...ans, exact: true };
    html = `<b>Found:</b> ${plural(ans.cells, 'cell')} in ${plural(ans.candidates.length, 'region')} match ${asked} (pink). Click a ◆ or inside the pink to add a key there.`;
  } else if (ans.captured?.length) {
    // No grid cell, but captured poses have exactly these levels (h peaks at
    // the training points more narrowly than a cell): they are the answer.
    const cands = ans.captured.map((c, i) => ({ rank: i + 1, x: c.x, height: c.height, level: c.level, clip: c.clip, index: c.index }));
    region = { ...ans, candidates: cands, exact: true, captured: true };
    const names = cands.slice(0, 2).map((c) => `◆${c.rank} ${esc(c.clip)} · frame ${c.index}`).join('; ');
    html = `<b>Found:</b> ${plural(ans.captured_matches, 'captured pose')} with ${asked}: ${names}. Click a ◆ to add it as a key.`;
  } else {
    // No exact answer: the nearest matches become the candidates, drawn
    // outlined with ≈ and said so in plain words here, beside the picture.
    region = { ...ans, candidates: ans.nearest || [], exact: false };
    const worst = Math.min(...(ans.nearest || []).map((c) => c.worst_steps ?? Infinity));
    html = ans.nearest?.length
      ? `<span class="approx"><b>No pose matches ${asked} exactly.</b> The outlined ≈ marks are the nearest matches (${plural(ans.nearest_distance, 'level step')} off in all${Number.isFinite(worst) ? `, ${plural(worst, 'step')} on the worst part` : ''}); a key made from one stays marked ≈.</span>`
      : `<span class="approx"><b>No pose matches ${asked}.</b> ${esc(ans.message || '')}</span>`;
    $('query-status').title = ans.message || '';
  }
  store.set({ region });
  $('query-status').innerHTML = html;
  measure('query', t0);
});
