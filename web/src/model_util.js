// What the panels read off a model summary (/api/model) and the query answers.
export const GRID = 100; // the grid of the heat map, maps and queries

// The parts in the order of the labels and the maps (docs/api.md: JSON keyed
// by part name).
export const PART_KEYS = ['right_leg', 'left_leg', 'right_arm', 'left_arm', 'body'];

export function segmentOfRow(model, row) {
  const segs = model.segments;
  for (let s = 0; s < segs.length; s++) {
    if (row >= segs[s].first_row && row < segs[s].first_row + segs[s].rows) return s;
  }
  return -1;
}

export function pointName(model, row) {
  const seg = model.segments[segmentOfRow(model, row)];
  return `${seg.name} · frame ${row - seg.first_row} (row ${row})`;
}

// The base-pose spec of a training row (docs/api.md, /api/maps).
export function frameSpec(model, row) {
  const s = segmentOfRow(model, row);
  return `frame:${s}:${row - model.segments[s].first_row}`;
}

// The training row nearest to a latent point (in latent units).
export function nearestRow(model, at) {
  const X = model?.latent;
  if (!X) return -1;
  let best = -1;
  let bd = Infinity;
  for (let i = 0; i < X.length; i++) {
    const d = (X[i][0] - at[0]) ** 2 + (X[i][1] - at[1]) ** 2;
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  return best;
}

// The latent points of clip s's training rows, in order.
export function clipLatent(model, s) {
  const seg = model.segments[s];
  return model.latent.slice(seg.first_row, seg.first_row + seg.rows);
}

export const boxOf = (b) => ({ min: [b.x0, b.y0], max: [b.x1, b.y1] });

// The latent point of the motion's current frame.
export function motionPoint(motion, frame) {
  const path = motion.path;
  return path[Math.min(path.length - 1, Math.max(0, Math.floor(frame)))];
}

export const keyRole = (i, n) => (i === 0 ? 'start' : i === n - 1 && n > 1 ? 'end' : 'target');
export const keyLabel = (i, n) => (i === 0 ? 'S' : i === n - 1 && n > 1 ? 'E' : String(i));
// A key placed on another model than the one shown.
export const staleKey = (k, modelId) => k.model != null && k.model !== modelId;

// Query answers give a candidate's levels by part name; the page indexes them
// in label order.
export function withLevelArrays(ans) {
  const toArray = (c) => (Array.isArray(c.level) ? c : { ...c, level: PART_KEYS.map((k) => c.level[k]) });
  return { ...ans, candidates: (ans.candidates || []).map(toArray), nearest: ans.nearest ? ans.nearest.map(toArray) : ans.nearest };
}
