// Small DOM and text helpers shared by the panels.
export const $ = (id) => document.getElementById(id);

export function toast(message, kind = 'error') {
  const t = $('toast');
  t.textContent = message;
  t.className = `toast show ${kind === 'info' ? 'info' : ''}`;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => (t.className = 'toast'), kind === 'info' ? 2500 : 6000);
}

// Text for innerHTML templates (clip names come from uploads).
export const esc = (t) => String(t).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
export const fmt = (v, d = 2) => (Number.isFinite(v) ? v.toFixed(d) : '—');

// Keyboard shortcuts stay out of the way while a field has the focus.
export const typing = (e) => e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement;

// Latencies are published as User Timing measures named "posemap:NAME":
// DevTools' performance panel shows them, and the browser tests collect them
// with a PerformanceObserver, so the page keeps no arrays for tests.
const measured = {};
export function measure(name, start) {
  const full = `posemap:${name}`;
  performance.measure(full, { start, end: performance.now() });
  // The timeline keeps every measure until cleared: drop them now and then.
  measured[full] = (measured[full] || 0) + 1;
  if (measured[full] % 500 === 0) performance.clearMeasures(full);
}
