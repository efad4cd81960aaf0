// Small DOM and text helpers shared by the panels.
export const $ = (id) => document.getElementById(id);

// Notices (bottom right): each has a close button; information goes by
// itself after a while, an error stays until dismissed (item 15).  `detail`
// (the server's words) sits one click away under "details"; `items` lists
// several problems at once (a multi-file upload).
export function toast(message, kind = 'error', { detail = '', items = [], id = '' } = {}) {
  const host = $('notices');
  if (id) host.querySelector(`[data-id="${id}"]`)?.remove();
  const n = document.createElement('div');
  n.className = `notice ${kind === 'info' ? 'info' : 'error'}`;
  n.setAttribute('role', kind === 'info' ? 'status' : 'alert');
  if (id) n.dataset.id = id;
  const body = document.createElement('div');
  body.className = 'msg';
  body.textContent = message;
  if (items.length) {
    const ul = document.createElement('ul');
    for (const it of items) {
      const li = document.createElement('li');
      li.textContent = it;
      ul.appendChild(li);
    }
    body.appendChild(ul);
  }
  if (detail) {
    const det = document.createElement('details');
    const sum = document.createElement('summary');
    sum.textContent = 'details';
    det.append(sum, document.createTextNode(detail));
    body.appendChild(det);
  }
  const close = document.createElement('button');
  close.className = 'close';
  close.type = 'button';
  close.textContent = '×';
  close.setAttribute('aria-label', 'Dismiss this notice');
  close.addEventListener('click', () => n.remove());
  n.append(body, close);
  host.appendChild(n);
  while (host.children.length > 5) host.firstElementChild.remove();
  if (kind === 'info') setTimeout(() => n.remove(), 6000);
  return n;
}

// An error in an animator's words, with the server's message as the detail.
export function notifyError(plain, e) {
  const status = e?.status;
  const why = status === 409 ? ' The model changed or a job is running: the page reloads what the server holds.'
    : status === 413 ? ' The file is larger than the server takes.'
      : status === undefined || e?.name === 'TypeError' ? ' The posemap server does not answer.' : '';
  return toast(plain + why, 'error', { detail: e?.message || String(e) });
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
