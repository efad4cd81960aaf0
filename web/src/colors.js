// Colour maps and palettes shared by the canvases and the 3-D view.

// Viridis, 9 stops, linearly interpolated (matches the server's latent PNG closely).
const VIRIDIS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
];

export function viridis(t) {
  t = Math.min(1, Math.max(0, t));
  const s = t * (VIRIDIS.length - 1);
  const i = Math.min(VIRIDIS.length - 2, Math.floor(s));
  const f = s - i;
  const a = VIRIDIS[i];
  const b = VIRIDIS[i + 1];
  return [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f];
}

// Clip colours: Okabe-Ito (colour-blind friendly) without black, then more.
export const CLIP_COLORS = [
  '#E69F00', '#56B4E9', '#009E73', '#F0E442', '#CC79A7', '#D55E00', '#0072B2',
  '#9ad0a0', '#ff9d9d', '#b8a1ff', '#e0e0e0', '#8fd3ff',
];
export const clipColor = (i) => CLIP_COLORS[i % CLIP_COLORS.length];

// Body parts in method.md's order: right leg, left leg, right arm, left arm, body.
export const PART_COLORS = ['#ff7a45', '#ffc53d', '#40a9ff', '#5cdbd3', '#b37feb'];
export const PART_TITLES = ['Right leg', 'Left leg', 'Right arm', 'Left arm', 'Body'];

export const LEVEL_NAMES = [
  'L0 · any',
  'L1 · very different',
  'L2 · different',
  'L3 · slightly different',
  'L4 · similar',
  'L5 · very similar',
];

export const KEY_COLORS = { start: '#52c41a', target: '#faad14', end: '#ff4d4f' };

// The grey of level L of B on the pose maps (L1 darkest, LB brightest).
export function levelGrey(L, B) {
  const g = Math.round(18 + ((L - 1) / Math.max(1, B - 1)) * 222);
  return [g, g, g];
}
