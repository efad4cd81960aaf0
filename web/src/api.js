// Thin fetch wrappers for the posemap JSON API (docs/api.md).
export class ApiError extends Error {
  constructor(message, status) {
    super(message);
    this.status = status;
  }
}

async function unwrap(res) {
  if (res.ok) return res;
  let message = `${res.status} ${res.statusText}`;
  try {
    const j = await res.json();
    if (j && j.error) message = j.error;
  } catch {
    /* not JSON: keep the status line */
  }
  throw new ApiError(message, res.status);
}

export async function getJson(path, signal) {
  const res = await unwrap(await fetch(path, { signal }));
  return res.json();
}

export async function postJson(path, body, signal) {
  const res = await unwrap(
    await fetch(path, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify(body ?? {}),
      signal,
    }),
  );
  return res.json();
}

export async function postText(path, text, signal) {
  const res = await unwrap(
    await fetch(path, { method: 'POST', headers: { 'Content-Type': 'text/plain' }, body: text, signal }),
  );
  return res.json();
}

export async function del(path) {
  const res = await unwrap(await fetch(path, { method: 'DELETE' }));
  return res.json();
}

// Runs `fn(arg)` with at most one call in flight; while one runs, only the
// newest argument is kept, so a fast stream of events (hover, slider) never
// queues up stale work.
export function latestOnly(fn) {
  let running = false;
  let pending = null;
  let hasPending = false;
  const run = async (arg) => {
    running = true;
    try {
      await fn(arg);
    } catch (e) {
      if (e.name !== 'AbortError') console.warn(e);
    } finally {
      running = false;
      if (hasPending) {
        const next = pending;
        hasPending = false;
        pending = null;
        run(next);
      }
    }
  };
  return (arg) => {
    if (running) {
      pending = arg;
      hasPending = true;
    } else {
      run(arg);
    }
  };
}
