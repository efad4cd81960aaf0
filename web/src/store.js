// The studio's one state and its change notifications.  Panels subscribe to
// the fields they show and redraw when one changes; code that changes a
// field says so (set, or notify after an edit in place), and never calls
// another panel's drawing.
export function createStore(initial) {
  const state = { ...initial };
  const subscribers = [];
  // Each subscriber of any of `fields` runs once, at once (canvases coalesce
  // their own repaints into the next animation frame).
  const notify = (...fields) => {
    for (const s of subscribers) if (fields.some((f) => s.fields.has(f))) s.fn(state);
  };
  return {
    state,
    subscribe(fields, fn) {
      subscribers.push({ fields: new Set(fields), fn });
    },
    // Replaces fields; only the ones whose value changed notify.
    set(patch) {
      const changed = Object.keys(patch).filter((f) => state[f] !== patch[f]);
      Object.assign(state, patch);
      if (changed.length) notify(...changed);
    },
    notify,
  };
}

export const store = createStore({
  model: null, // /api/model
  modelId: null, // the summary's id (model revision) of the model shown
  field: null, // /api/latent/grid
  maps: null, // /api/maps
  defaults: null, // /api/status defaults (the same as the CLI's)
  base: 'mean',
  labels: [0, 0, 0, 0, 0],
  levels: 5,
  thresholdP: 1,
  normalize: 'balanced',
  region: null, // /api/query answer, candidates' levels as arrays
  keys: [], // [{x: [x, y], h, model}]
  undo: [], // [{keys, motion}] before each key edit
  motion: null, // /api/synth or /api/clip answer + decoded positions
  frame: 0,
  playing: false,
  hover: null, // [x, y] under the cursor
  hoverPose: null,
  hoverKey: null,
  dragKey: null,
  mode: 'key', // what a click on the latent picture does: key | base
  clips: [], // /api/status clips
  ranges: {}, // frame range per clip name (0-based, end exclusive)
  job: null, // the training job
});
