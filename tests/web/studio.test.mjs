// End-to-end test of the studio in a real browser (Debian's chromium driven
// by playwright-core): starts `posemap serve --samples` on a free port,
// trains, hovers, picks base poses, chooses labels, adds keys, generates,
// plays, downloads the BVH and reads it back with `posemap inspect`.
//
//   node tests/web/studio.test.mjs /path/to/posemap
//
// Screenshots of every step go to $POSEMAP_TEST_ARTIFACTS (default: the
// folder test-artifacts beside the posemap binary) and are checked for
// content.  Hover -> pose and base pose -> maps latencies are printed (no
// timing assertions).  Exit 77 (ctest SKIP) when chromium or
// web/node_modules is missing.
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync, readFileSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const SKIP = 77;
const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..', '..');
const posemap = path.resolve(process.argv[2] || path.join(root, 'build', 'posemap'));
const chromiumPath = process.env.POSEMAP_CHROMIUM || '/usr/bin/chromium';
const pwEntry = path.join(root, 'web', 'node_modules', 'playwright-core', 'index.mjs');
const artifacts = path.resolve(process.env.POSEMAP_TEST_ARTIFACTS || path.join(path.dirname(posemap), 'test-artifacts'));
// For development against other clips: POSEMAP_STUDIO_INPUTS="a.bvh b.bvh".
const inputs = process.env.POSEMAP_STUDIO_INPUTS ? process.env.POSEMAP_STUDIO_INPUTS.split(/\s+/) : ['--samples'];

if (!existsSync(chromiumPath)) {
  console.log(`SKIP: no chromium at ${chromiumPath}`);
  process.exit(SKIP);
}
if (!existsSync(pwEntry)) {
  console.log('SKIP: web/node_modules is missing (run `npm ci` in web/)');
  process.exit(SKIP);
}
if (!existsSync(posemap)) {
  console.error(`FAIL: no posemap binary at ${posemap}`);
  process.exit(1);
}
const { chromium } = await import(pwEntry);

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
  return ok;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const median = (a) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.floor(s.length / 2)] : NaN;
};
const pct = (a, p) => {
  const s = [...a].sort((x, y) => x - y);
  return s.length ? s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))] : NaN;
};

function freePort() {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

// ------------------------------------------------------------------ server
const port = await freePort();
// A function: the test restarts the server on the same port (item 16).
// One access token for every start (issue 25): the page's cookie stays valid across the restart.
const token = Array.from({ length: 48 }, () => Math.floor(Math.random() * 16).toString(16)).join('');
// Its own state folder (issue 27 item 8): the restart below restores from it.
const stateDir = mkdtempSync(path.join(tmpdir(), 'posemap-studio-state-'));
const startServer = () => spawn(posemap, ['serve', ...inputs, '--port', String(port), '--quiet', '--state', stateDir], {
  stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, POSEMAP_TOKEN: token },
});
let server = startServer();
let serverOut = '';
const serverUrl = (proc) => new Promise((resolve, reject) => {
  proc.stdout.on('data', (d) => (serverOut += d));
  proc.stderr.on('data', (d) => (serverOut += d));
  const t = setTimeout(() => reject(new Error(`posemap serve did not start:\n${serverOut}`)), 20000);
  const poll = setInterval(() => {
    const m = serverOut.match(/posemap studio: (http:\/\/\S+)/);
    if (m) {
      clearTimeout(t);
      clearInterval(poll);
      serverOut = serverOut.replace(m[0], '');
      resolve(m[1]);
    }
  }, 50);
  proc.on('exit', (code) => reject(new Error(`posemap serve exited with ${code}:\n${serverOut}`)));
});
const url = await serverUrl(server);
console.log(`server: ${url}`);

mkdirSync(artifacts, { recursive: true });
const profile = mkdtempSync(path.join(tmpdir(), 'posemap-chromium-'));
let context;
const cleanup = async () => {
  try {
    await context?.close();
  } catch {
    /* already gone */
  }
  server.kill('SIGTERM');
  rmSync(profile, { recursive: true, force: true });
  rmSync(stateDir, { recursive: true, force: true });
};

try {
  context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
    ],
    viewport: { width: 1920, height: 1080 },
    acceptDownloads: true,
  });
  const page = context.pages()[0] || (await context.newPage());
  const consoleErrors = [];
  page.on('console', (m) => m.type() === 'error' && consoleErrors.push(m.text()));
  page.on('pageerror', (e) => consoleErrors.push(String(e)));

  // Pixel statistics of a PNG, computed in the page (no PNG decoder in node).
  async function imageStats(png) {
    return page.evaluate(async (b64) => {
      const blob = await (await fetch(`data:image/png;base64,${b64}`)).blob();
      const bmp = await createImageBitmap(blob);
      const c = new OffscreenCanvas(bmp.width, bmp.height);
      const ctx = c.getContext('2d');
      ctx.drawImage(bmp, 0, 0);
      const d = ctx.getImageData(0, 0, bmp.width, bmp.height).data;
      let n = 0, s = 0, s2 = 0;
      const colours = new Set();
      for (let i = 0; i < d.length; i += 16) {
        const v = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
        s += v;
        s2 += v * v;
        n++;
        if (colours.size < 5000) colours.add((d[i] >> 3) * 1024 + (d[i + 1] >> 3) * 32 + (d[i + 2] >> 3));
      }
      const mean = s / n;
      return { width: bmp.width, height: bmp.height, variance: s2 / n - mean * mean, colours: colours.size };
    }, png.toString('base64'));
  }

  let step = 0;
  async function shot(name, locator = null) {
    step++;
    const file = path.join(artifacts, `studio-${String(step).padStart(2, '0')}-${name}.png`);
    const png = locator ? await locator.screenshot() : await page.screenshot();
    writeFileSync(file, png);
    const st = await imageStats(png);
    check(st.variance > 50 && st.colours > 20, `screenshot ${path.basename(file)} has content (variance ${st.variance.toFixed(0)}, ${st.colours} colours)`);
    return file;
  }

  // Fraction of the 3-D canvas that is not background, and a hash of it.
  async function viewerStats() {
    return page.evaluate(() => {
      const src = document.querySelector('#viewer canvas');
      const c = document.createElement('canvas');
      c.width = 160;
      c.height = 120;
      const ctx = c.getContext('2d');
      ctx.drawImage(src, 0, 0, 160, 120);
      const d = ctx.getImageData(0, 0, 160, 120).data;
      let figure = 0;
      let hash = 0;
      for (let i = 0; i < d.length; i += 4) {
        const bright = d[i] + d[i + 1] + d[i + 2];
        if (bright > 200) figure++;
        hash = (hash * 31 + (d[i] >> 4) + (d[i + 1] >> 4) * 16) >>> 0;
      }
      return { figure: figure / (160 * 120), hash };
    });
  }

  // Snapshots of a canvas kept in the page; diff counts changed pixels.
  async function canvasPixels(selector) {
    return page.evaluate((sel) => {
      window.__snaps ||= [];
      const shots = [...document.querySelectorAll(sel)].map((c) => c.getContext('2d').getImageData(0, 0, c.width, c.height).data);
      window.__snaps.push(shots);
      return window.__snaps.length - 1;
    }, selector);
  }
  const differs = (a, b) =>
    page.evaluate(([i, j]) => {
      let n = 0;
      window.__snaps[i].forEach((d, k) => {
        const e = window.__snaps[j][k];
        if (!e || e.length !== d.length) return;
        for (let p = 0; p < d.length; p += 4) if (Math.abs(d[p] - e[p]) + Math.abs(d[p + 1] - e[p + 1]) + Math.abs(d[p + 2] - e[p + 2]) > 24) n++;
      });
      return n;
    }, [a, b]);

  const waitFor = (fn, arg, timeout = 60000) => page.waitForFunction(fn, arg, { timeout, polling: 50 });

  // The test hooks (window.studio: the page's store, latencies, the latent
  // plot's geometry) are not in the shipped page: tests/web/studio_hooks.js
  // is evaluated in the page once it says body[data-ready].
  const hooksSource = readFileSync(path.join(here, 'studio_hooks.js'), 'utf8');
  async function openStudio(p) {
    await p.waitForFunction(() => document.body.dataset.ready === 'true', null, { timeout: 60000 });
    await p.evaluate(hooksSource);
  }

  // ---------------------------------------------------------------- start
  await page.goto(url);
  await waitFor(() => document.body.dataset.ready === 'true');
  const shipped = await page.evaluate(async () => ({ global: 'studio' in window, bundle: await (await fetch('/app.js')).text() }));
  check(!shipped.global && !/latentPixel|zoomLatent|viewerRenderMs/.test(shipped.bundle) && shipped.bundle.length > 1000,
    'the shipped page carries no test hooks (no window.studio, none of their functions in app.js)');
  await openStudio(page);
  const title = await page.title();
  check(/posemap/i.test(title), `page loaded from the binary (title "${title}")`);
  await shot('start');
  // One set of defaults: the forms start at the server's (the CLI's) training
  // and synthesis defaults, served in /api/status.
  {
    const f = await page.evaluate(async () => {
      const d = (await (await fetch('/api/status')).json()).defaults;
      const v = (id) => document.getElementById(id);
      return { d, iterations: v('opt-iterations').value, encoding: v('opt-encoding').value, bc: v('opt-bc').checked,
        source: v('opt-source').value, path: v('opt-path').value, tempo: v('opt-tempo').value, fps: v('opt-fps').value,
        cont: v('opt-continue').value };
    });
    check(f.d.train.iterations === 1000 && f.d.synth.path === 'spline' && f.d.train.back_constraints === true,
      `the served defaults are the CLI's (${JSON.stringify(f.d.train)} ${JSON.stringify(f.d.synth)})`);
    check(Number(f.iterations) === f.d.train.iterations && f.encoding === f.d.train.encoding && f.bc === f.d.train.back_constraints &&
      f.source === f.d.synth.source && f.path === f.d.synth.path && f.tempo === f.d.synth.tempo &&
      Number(f.fps) === f.d.synth.frames_per_segment && Number(f.cont) === f.d.synth.continue_seconds,
      `the forms start at the served defaults (${JSON.stringify({ ...f, d: undefined })})`);
  }

  // ---------------------------------------------------------------- train
  // (skipped when the server was started on a model: POSEMAP_STUDIO_INPUTS=model.json)
  const preloaded = await page.evaluate(() => !!window.studio.state.model);
  if (!preloaded) {
    const clipCount = await page.locator('#clip-list li').count();
    if (clipCount === 0) await page.click('#load-samples');
    await waitFor(() => document.querySelectorAll('#clip-list li').length > 0);
    check((await page.locator('#clip-list li').count()) > 0, 'clips listed');
    await page.fill('#opt-iterations', '200');
    // With dynamics, for the dynamics path and Continue (offered only then).
    check(await page.evaluate(() => document.querySelector('#opt-path option[value="dynamics"]').disabled),
      'no dynamics path before a model with dynamics');
    await page.selectOption('#opt-dynamics', '2-balanced');
    // The page's defaults (the continuous encoding) throughout.
    check((await page.inputValue('#opt-encoding')) === 'continuous', 'the default encoding is continuous');
    await page.click('#train');
    await waitFor(() => window.studio.state.job && window.studio.state.job.state === 'running', null, 10000).catch(() => {});
    await sleep(150);
    await shot('training');
    await waitFor(() => window.studio.state.model && window.studio.state.field && window.studio.state.maps, null, 180000);
    const job = await page.evaluate(() => window.studio.state.job);
    check(job.state === 'done', `training finished (${job.state}, ${job.iteration} iterations, ${job.elapsed.toFixed(1)} s)`);
    const curveValues = await page.evaluate(() => document.getElementById('train-status').textContent);
    check(/done/.test(curveValues), `training status shown: "${curveValues}"`);
  }
  await waitFor(() => window.studio.state.model && window.studio.state.field && window.studio.state.maps, null, 60000);
  const model = await page.evaluate(() => ({
    frames: window.studio.state.model.frames,
    joints: window.studio.state.model.joints.length,
    segments: window.studio.state.model.segments.map((s) => s.name),
  }));
  console.log(`model: ${model.frames} frames, ${model.joints} joints, clips ${model.segments.join(', ')}`);
  const legend = await page.locator('#legend span.line').count();
  check(legend === model.segments.length, `legend lists ${legend} clips`);
  await sleep(300);
  await shot('trained');

  // ------------------------------------------------ layout at four sizes
  // (issue 27 items 1, 4, 10, 11, 13, 16) The main flow fits without
  // scrolling at 1366×768 and 1280×720; 800×600 is one column in flow order,
  // Train first; the card numbers follow the screen; the hover readout never
  // moves the latent canvas; hidden buttons stay hidden; the first 3-D view
  // frames the whole figure.
  check(await page.evaluate(() => ['load-partial', 'restamp-keys'].every((id) => {
    const el = document.getElementById(id);
    return el.hidden && el.getBoundingClientRect().width === 0;
  })), '"Use partial model" and "Keep keys" do not show while hidden');
  const FLOW = ['clip-list', 'train', 'latent', 'viewer', 'play', 'key-list', 'generate'];
  const boxesAt = (ids) => page.evaluate((list) => {
    scrollTo(0, 0);
    const box = (el) => {
      const r = el.getBoundingClientRect();
      return { x: r.left, y: r.top, w: r.width, h: r.height, r: r.right, b: r.bottom };
    };
    const out = { iw: innerWidth, ih: innerHeight, sw: document.documentElement.scrollWidth, el: {}, cards: [] };
    for (const id of list) out.el[id] = box(document.getElementById(id));
    for (const c of document.querySelectorAll('main .card')) out.cards.push({ n: Number(c.querySelector('h2').textContent.trim()[0]), ...box(c) });
    return out;
  }, ids);
  // The 3-D view's figure pixels on its border rows and columns (0 = framed).
  const figureOnEdge = () => page.evaluate(() => {
    const src = document.querySelector('#viewer canvas');
    const c = document.createElement('canvas');
    c.width = 200;
    c.height = 150;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0, 200, 150);
    const d = ctx.getImageData(0, 0, 200, 150).data;
    let edge = 0;
    for (let y = 0; y < 150; y++) {
      for (let x = 0; x < 200; x++) {
        if (x > 2 && x < 197 && y > 2 && y < 147) continue;
        const i = (y * 200 + x) * 4;
        // Joints are near-white: the floor grid and the buttons are darker.
        if (d[i] > 200 && d[i + 1] > 200 && d[i + 2] > 200) edge++;
      }
    }
    return edge;
  });
  for (const [w, h] of [[1920, 1080], [1366, 768], [1280, 720], [800, 600]]) {
    await page.setViewportSize({ width: w, height: h });
    await sleep(350);
    const L = await boxesAt(FLOW);
    const tag = `${w}×${h}`;
    const off = FLOW.filter((id) => { const b = L.el[id]; return !(b.w > 0 && b.h > 0 && b.x >= 0 && b.y >= 0 && b.r <= L.iw + 0.5 && b.b <= L.ih + 0.5); });
    const order = L.cards.map((c) => c.n);
    check(JSON.stringify(order) === '[1,2,3,4,5]', `${tag}: the cards are numbered 1-5 in page order (${order.join(', ')})`);
    check(L.sw <= L.iw, `${tag}: no sideways scroll`);
    if (w >= 1280) {
      check(off.length === 0, `${tag}: the main flow (clips, Train, latent picture, pose view and player, keys, Generate) is on screen without scrolling${off.length ? ` — off: ${off.join(', ')}` : ''}`);
      check(L.el.viewer.h >= 200 && L.el.latent.h >= 300, `${tag}: the 3-D view is ${Math.round(L.el.viewer.h)} px and the latent picture ${Math.round(L.el.latent.h)} px tall`);
      // Reading order: each card starts right of or below the ones before it.
      const ok = L.cards.every((c, i) => L.cards.slice(0, i).every((p) => c.x >= p.r - 1 || c.y >= p.b - 1 || (c.x >= p.x - 1 && c.y >= p.y)));
      check(ok, `${tag}: card numbers follow the order on screen`);
    } else {
      const [d, la, po, ke, ma] = L.cards;
      const column = L.cards.every((c) => Math.abs(c.x - d.x) < 1 && Math.abs(c.w - d.w) < 1);
      check(column && d.b <= la.y && la.b <= po.y && po.b <= ke.y && ke.b <= ma.y, `${tag}: one column in flow order (${L.cards.map((c) => `${c.n}@${Math.round(c.y)}`).join(' ')})`);
      check(L.el.train.b <= la.y && L.el.train.b <= L.ih, `${tag}: Train comes first, on the first screen (at ${Math.round(L.el.train.y)} px)`);
    }
    // A hover sweep over the picture: the canvas does not move or resize,
    // and a move does no layout query per training point.
    await page.evaluate(() => document.getElementById('latent').scrollIntoView({ block: 'nearest' }));
    const c0 = await page.evaluate(() => { const r = document.getElementById('latent').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; });
    const pr = await page.evaluate(() => window.studio.latentRect());
    const calls0 = await page.evaluate(() => window.studio.layoutCalls());
    const moves = 30;
    const rows = await page.evaluate(() => window.studio.state.model.latent.length);
    // Along the training points: the readout names long clip + frame texts.
    const path = await page.evaluate((n) => {
      const X = window.studio.state.model.latent;
      return Array.from({ length: n }, (_, i) => window.studio.latentPixel(...X[Math.floor((i / n) * (X.length - 1))]));
    }, moves);
    const sweep0 = await page.evaluate(() => [window.studio.stats.hover.length, performance.now()]);
    for (const q of path) await page.mouse.move(c0[0] + q[0], c0[1] + q[1]);
    const sweep1 = await page.evaluate(() => [window.studio.stats.hover.length, performance.now()]);
    // Printed, not asserted (no timed assertions; bench/hover_latency.mjs measures speed).
    console.log(`${tag}: a sweep drew ${sweep1[0] - sweep0[0]} poses in ${((sweep1[1] - sweep0[1]) / 1000).toFixed(2)} s (${((1000 * (sweep1[0] - sweep0[0])) / (sweep1[1] - sweep0[1])).toFixed(0)} poses/s)`);
    await sleep(200);
    const calls = (await page.evaluate(() => window.studio.layoutCalls())) - calls0;
    const c1 = await page.evaluate(() => { const r = document.getElementById('latent').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; });
    check(JSON.stringify(c0) === JSON.stringify(c1), `${tag}: the latent canvas stays put during a hover sweep (${c0.map(Math.round)} → ${c1.map(Math.round)})`);
    check(calls < 4 * moves, `${tag}: ${calls} layout queries for ${moves} hover moves over ${rows} training points`);
    await page.mouse.move(c0[0] + pr.x + 2, c0[1] + pr.y + 2);
    await sleep(200);
    if (w === 1366 || w === 800) {
      await sleep(150);
      const edge = await figureOnEdge();
      check(edge === 0, `${tag}: the whole figure is in the 3-D view (${edge} figure pixels on its border)`);
      await shot(`layout-${w}x${h}`);
    }
    if (w === 800) {
      // The wheel scrolls the page until the picture has the focus (item 11).
      await page.evaluate(() => { document.activeElement?.blur(); document.getElementById('latent').scrollIntoView({ block: 'center' }); });
      const lb = await page.evaluate(() => { const r = document.getElementById('latent').getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]; });
      const v0 = await page.evaluate(() => JSON.stringify(window.studio.latentView()));
      const y0 = await page.evaluate(() => scrollY);
      await page.mouse.move(lb[0], lb[1]);
      await page.mouse.wheel(0, 200);
      await waitFor((y) => scrollY !== y, y0, 3000).catch(() => {});
      await sleep(100);
      const after = await page.evaluate(() => ({ v: JSON.stringify(window.studio.latentView()), y: scrollY }));
      check(after.v === v0 && after.y > y0, `800×600: the wheel over an unfocused picture scrolls the page (${y0} → ${after.y}), no zoom`);
      await page.focus('#latent');
      await page.mouse.wheel(0, -200);
      await sleep(200);
      check((await page.evaluate(() => JSON.stringify(window.studio.latentView()))) !== v0, '800×600: with the picture focused the wheel zooms');
      await page.keyboard.press('0');
      await page.evaluate(() => scrollTo(0, 0));
    }
  }
  // The colour bar's ticks are readable text.
  const cbTicks = await page.evaluate(() => [...document.querySelectorAll('#cb-ticks span')].map((s) => ({ t: s.textContent, px: parseFloat(getComputedStyle(s).fontSize) })));
  check(cbTicks.length === 3 && cbTicks.every((t) => t.px >= 10.5 && /\d/.test(t.t)), `colour-bar ticks are ${cbTicks.map((t) => `${t.t} (${t.px} px)`).join(', ')}`);
  // The rest runs at 1920×1080, where the maps are beside the main flow.
  await page.setViewportSize({ width: 1920, height: 1080 });
  await sleep(300);

  // ---------------------------------------------------------------- hover
  const latent = page.locator('#latent');
  const lbox = await latent.boundingBox();
  // Pixel of a training row in the latent canvas (page coordinates).
  const rowPixel = (row) =>
    page.evaluate((r) => {
      const s = window.studio.state;
      const p = window.studio.latentPixel(s.model.latent[r][0], s.model.latent[r][1]);
      return p;
    }, row);
  const firstRow = 0;
  const lastRow = model.frames - 1;
  const pA = await rowPixel(firstRow);
  const pB = await rowPixel(Math.floor(model.frames / 2));
  await page.mouse.move(lbox.x + pA[0], lbox.y + pA[1]);
  await waitFor(() => window.studio.stats.hover.length >= 1);
  await sleep(100);
  const v1 = await viewerStats();
  const pose1 = await page.evaluate(() => window.studio.state.hoverPose.positions.slice());
  check(v1.figure > 0.002, `3-D view shows a figure (${(v1.figure * 100).toFixed(1)} % of the canvas)`);
  await page.mouse.move(lbox.x + pB[0], lbox.y + pB[1], { steps: 4 });
  await waitFor((n) => window.studio.stats.hover.length >= n, 2);
  await sleep(150);
  const v2 = await viewerStats();
  const pose2 = await page.evaluate(() => window.studio.state.hoverPose.positions.slice());
  const moved = pose1.reduce((m, v, i) => Math.max(m, Math.abs(v - pose2[i])), 0);
  check(moved > 1e-3 && v1.hash !== v2.hash, `hover changes the pose (largest joint move ${moved.toFixed(3)}, 3-D view redrawn)`);
  await shot('hover');
  // Latency: many hover moves across the picture.
  await page.evaluate(() => (window.studio.stats.hover.length = 0));
  const plotRect = await page.evaluate(() => window.studio.latentRect());
  for (let i = 0; i < 40; i++) {
    const t = i / 39;
    await page.mouse.move(lbox.x + plotRect.x + plotRect.w * (0.1 + 0.8 * t), lbox.y + plotRect.y + plotRect.h * (0.5 + 0.35 * Math.sin(t * 6)));
    await waitFor((n) => window.studio.stats.hover.length >= n, i + 1, 5000).catch(() => {});
  }
  const hover = await page.evaluate(() => window.studio.stats.hover.slice());
  console.log(`LATENCY hover->pose: median ${median(hover).toFixed(1)} ms, p90 ${pct(hover, 90).toFixed(1)} ms over ${hover.length} moves (model of ${model.frames} frames)`);
  check(hover.length >= 30, `hover poses answered (${hover.length}/40)`);
  const parts = await page.evaluate(() => ({ fetch: window.studio.stats.poseFetch.slice(-40), render: window.studio.viewerRenderMs() }));
  console.log(`  of which: pose request (fetch + JSON) median ${median(parts.fetch).toFixed(1)} ms; one 3-D render ${parts.render.toFixed(1)} ms`);
  const readout = await page.textContent('#readout');
  check(/nearest: .+ · frame \d+/.test(readout), `hover names the nearest training frame: "${readout}"`);
  // Latent zoom and pan, and back.
  const view0 = await page.evaluate(() => ({ ...window.studio.latentView() }));
  await page.evaluate(() => window.studio.zoomLatent(0.5));
  const view1 = await page.evaluate(() => ({ ...window.studio.latentView() }));
  check(view1.max[0] - view1.min[0] < 0.6 * (view0.max[0] - view0.min[0]), 'the latent picture zooms in');
  // Zoomed, nothing is drawn outside the plot frame (item 11): the canvas's
  // margin above the frame and right of it (no tick labels there) stays empty.
  await page.mouse.move(lbox.x - 20, lbox.y - 20);
  await page.evaluate(() => window.studio.zoomLatent(0.5));
  await sleep(150);
  const outside = await page.evaluate(() => {
    const c = document.getElementById('latent');
    const p = window.studio.latentRect();
    const dpr = c.width / c.getBoundingClientRect().width;
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let y = 0; y < c.height; y++) {
      for (let x = 0; x < c.width; x++) {
        const above = y < (p.y - 2) * dpr;
        const right = x > (p.x + p.w + 2) * dpr && y < (p.y + p.h) * dpr;
        if ((above || right) && d[(y * c.width + x) * 4 + 3] > 0) n++;
      }
    }
    return n;
  });
  check(outside === 0, `zoomed in, trajectories and marks stay inside the plot frame (${outside} pixels outside)`);
  await page.evaluate(() => window.studio.zoomLatent(4));
  await page.focus('#latent');
  await page.keyboard.press('Shift+ArrowLeft');
  const view2 = await page.evaluate(() => ({ ...window.studio.latentView() }));
  check(view2.min[0] !== view1.min[0], 'Shift+arrow keys pan the zoomed latent picture');
  await page.dblclick('#latent', { position: { x: 3, y: 3 } });
  const view3 = await page.evaluate(() => ({ ...window.studio.latentView() }));
  check(Math.abs(view3.min[0] - view0.min[0]) < 1e-12 && Math.abs(view3.max[1] - view0.max[1]) < 1e-12, 'double-click resets the view');
  // Legend of the grey levels and a labelled colour bar.
  check((await page.locator('#level-legend .lv').count()) === 5, 'a legend for the five grey levels');
  check(/h\(x\)/.test(await page.textContent('#colorbar')), 'the colour bar is labelled h(x)');

  // ------------------------------------------------------------ base pose
  await page.click('.seg-btn[data-mode="base"]');
  await page.evaluate(() => (window.studio.stats.maps.length = 0));
  const mapsBefore = await canvasPixels('.map canvas');
  const baseRows = [firstRow, Math.floor(model.frames / 3), Math.floor(model.frames / 2), Math.floor((2 * model.frames) / 3), lastRow];
  for (let i = 0; i < baseRows.length; i++) {
    const p = await rowPixel(baseRows[i]);
    await page.mouse.click(lbox.x + p[0], lbox.y + p[1]);
    await waitFor((n) => window.studio.stats.maps.length >= n, i + 1, 20000);
  }
  const mapsLat = await page.evaluate(() => window.studio.stats.maps.slice());
  console.log(`LATENCY base pose->all five maps redrawn: median ${median(mapsLat).toFixed(1)} ms, max ${Math.max(...mapsLat).toFixed(1)} ms over ${mapsLat.length} choices`);
  const mf = await page.evaluate(() => window.studio.stats.mapsFetch.slice(-5));
  console.log(`  of which: maps request (compute + JSON) median ${median(mf).toFixed(1)} ms`);
  const baseDesc = await page.textContent('#base-name');
  check(/frame/.test(baseDesc), `base pose is a training frame: "${baseDesc}"`);
  const mapsAfter = await canvasPixels('.map canvas');
  check((await differs(mapsBefore, mapsAfter)) > 10, 'maps redrawn for the new base pose');
  // Use a middle frame as the base for the query below.
  const mid = Math.floor(model.frames / 2);
  const pm = await rowPixel(mid);
  await page.mouse.click(lbox.x + pm[0], lbox.y + pm[1]);
  await waitFor(() => /frame/.test(window.studio.state.base) && window.studio.state.maps.base.training_row >= 0);
  await page.mouse.move(lbox.x + 5, lbox.y + 5);
  await sleep(200);
  await shot('base-pose');
  await shot('maps', page.locator('.maps-card'));

  // ------------------------------------------------------- labels & region
  const latentBefore = await canvasPixels('#latent');
  // Legs very similar to the base pose (L5): holds near the base frame itself.
  await page.selectOption('.map select[data-part="0"]', '5');
  await page.selectOption('.map select[data-part="1"]', '5');
  await page.fill('#threshold', '1');
  await page.dispatchEvent('#threshold', 'input');
  await waitFor(() => window.studio.state.region && window.studio.state.region.labels === 'L5,L5,L0,L0,L0');
  const region = await page.evaluate(() => ({ ...window.studio.state.region }));
  // An answer: grid cells, or captured poses with exactly these levels (h
  // peaks at the training points more narrowly than a grid cell).
  check(region.cells > 0 || (region.exact && region.captured_matches > 0 && region.candidates.length > 0),
    `query {L5,L5,L0,L0,L0} h >= p1 answers: ${region.cells} cells, ${region.captured_matches} captured poses, ${region.candidates.length} candidates`);
  // Its candidates' levels are the ones asked (legs L5).
  check(region.candidates.every((c) => c.level[0] === 5 && c.level[1] === 5), 'every candidate has legs at L5');
  await sleep(150);
  const latentAfter = await canvasPixels('#latent');
  const changed = await differs(latentBefore, latentAfter);
  check(changed > 20, `region overlaid on the latent picture (${changed} pixels changed)`);
  const status = await page.textContent('#query-status');
  check(/cells|captured pose/.test(status), `query status: "${status.slice(0, 90)}…"`);
  await shot('region');
  // The paper's query as well (its answer may be empty on other data; it is shown either way).
  const labelsPaper = ['1', '1', '1', '2', '2'];
  for (let p = 0; p < 5; p++) await page.selectOption(`.map select[data-part="${p}"]`, labelsPaper[p]);
  await waitFor(() => window.studio.state.region && window.studio.state.region.labels === 'L1,L1,L1,L2,L2');
  const paper = await page.evaluate(() => ({ cells: window.studio.state.region.cells, cands: window.studio.state.region.candidates.length }));
  console.log(`query {L1,L1,L1,L2,L2} (base: middle frame): ${paper.cells} cells`);
  const paperStatus = await page.textContent('#query-status');
  check(paper.cells > 0 || (paper.cands > 0 && /No pose matches .* exactly.*nearest matches/.test(paperStatus)), `an empty answer offers its nearest matches, in words: "${paperStatus.slice(0, 120)}"`);
  if (paper.cells === 0 && paper.cands > 0) {
    // Honest answers (item 5): the nearest matches are outlined (no filled
    // pink ◆ at their centre), labelled ≈ with their level distance, and said
    // so beside the picture, on screen.
    await page.mouse.move(lbox.x - 20, lbox.y - 20);
    await sleep(200);
    const look = await page.evaluate(() => {
      const c = window.studio.state.region.candidates[0];
      const p = window.studio.latentPixel(c.x[0], c.x[1]);
      const cv = document.getElementById('latent');
      const dpr = cv.width / cv.getBoundingClientRect().width;
      const d = cv.getContext('2d').getImageData(Math.round(p[0] * dpr), Math.round(p[1] * dpr), 1, 1).data;
      const st = document.getElementById('query-status').getBoundingClientRect();
      const card = document.querySelector('.latent-card').getBoundingClientRect();
      return { exact: window.studio.state.region.exact, worst: c.worst_steps, rgb: [...d].slice(0, 3), beside: st.top >= card.top && st.bottom <= card.bottom && st.bottom <= innerHeight && st.top >= 0 };
    });
    const pink = Math.abs(look.rgb[0] - 255) + Math.abs(look.rgb[1] - 77) + Math.abs(look.rgb[2] - 148) < 60;
    check(look.exact === false && !pink && Number.isInteger(look.worst), `nearest matches are drawn outlined, not as exact answers (centre ${look.rgb}, ${look.worst} steps off)`);
    check(look.beside && /≈/.test(paperStatus), 'the "no exact answer" words are beside the picture, on screen');
    // A key made from a nearest match stays marked ≈ in the key list, also after a reload.
    await page.click('.seg-btn[data-mode="key"]');
    const cp = await page.evaluate(() => window.studio.latentPixel(...window.studio.state.region.candidates[0].x));
    await page.mouse.click(lbox.x + cp[0], lbox.y + cp[1]);
    const approxKey = await page.evaluate(() => ({ k: window.studio.state.keys.at(-1), li: document.querySelector('#key-list li:last-child')?.textContent || '' }));
    check(!!approxKey.k?.approx && /≈ nearest match/.test(approxKey.li), `a key from a nearest match is marked: "${approxKey.li.trim().replace(/\s+/g, ' ')}"`);
    await page.reload();
    await openStudio(page);
    await waitFor(() => window.studio.state.maps && window.studio.state.keys.length > 0);
    check(/≈ nearest match/.test(await page.textContent('#key-list')), 'and stays marked after a reload');
    await page.click('#clear-keys');
    await page.click('.seg-btn[data-mode="base"]');
  }
  // Changing the levels drops the old answer at once (no stale region).
  await page.selectOption('#levels', '4');
  const stale = await page.evaluate(() => ({ region: window.studio.state.region, status: document.getElementById('query-status').textContent }));
  check(stale.region === null && /computing/.test(stale.status), `levels changed: the old region is cleared ("${stale.status}")`);
  await waitFor(() => window.studio.state.region && window.studio.state.region.levels === 4);
  await page.selectOption('#levels', '5');
  await waitFor(() => window.studio.state.region && window.studio.state.region.levels === 5);
  for (let p = 0; p < 5; p++) await page.selectOption(`.map select[data-part="${p}"]`, labelsPaper[p]);
  // Back to the legs query for the target key.
  for (let p = 0; p < 5; p++) await page.selectOption(`.map select[data-part="${p}"]`, p < 2 ? '5' : '0');
  await waitFor(() => window.studio.state.region && window.studio.state.region.labels === 'L5,L5,L0,L0,L0');

  // ------------------------------------------------------------------ keys
  await page.click('.seg-btn[data-mode="key"]');
  check(await page.evaluate(() => document.querySelector('.seg-btn[data-mode="key"]').getAttribute('aria-checked') === 'true'
    && document.querySelector('.seg-btn[data-mode="base"]').getAttribute('aria-checked') === 'false'), 'the mode toggle exposes its checked state');
  Object.assign(lbox, await latent.boundingBox()); // the page may have reflowed (status text)
  const start = await rowPixel(firstRow);
  const end = await rowPixel(lastRow);
  // Keys in click order (item 6): start, then the target, then the end.
  await page.mouse.click(lbox.x + start[0], lbox.y + start[1]);
  // The best-ranked candidate that is not under the start or end key.
  const cand = await page.evaluate((ends) => {
    const s = window.studio.state;
    const keys = ends;
    const far = (p) => keys.every((k) => Math.hypot(k[0] - p[0], k[1] - p[1]) > 16);
    for (const c of s.region.candidates) {
      const p = window.studio.latentPixel(c.x[0], c.x[1]);
      if (far(p)) return p;
    }
    return window.studio.latentPixel(s.region.candidates[0].x[0], s.region.candidates[0].x[1]);
  }, [start, end]);
  await page.mouse.click(lbox.x + cand[0] + 1, lbox.y + cand[1] + 1);
  await page.mouse.click(lbox.x + end[0], lbox.y + end[1]);
  let keys = await page.evaluate(() => window.studio.state.keys.map((k) => k.x));
  const keyPx = await page.evaluate(() => window.studio.state.keys.map((k) => window.studio.latentPixel(k.x[0], k.x[1])));
  const at = (k, p) => Math.hypot(k[0] - p[0], k[1] - p[1]) < 3;
  check(keys.length === 3 && at(keyPx[0], start) && at(keyPx[1], cand) && at(keyPx[2], end), `three keys in click order (start, target, end = the last click): ${keys.length}`);
  // Shift-click inserts into the nearest segment (between the target and the end).
  const midTE = [(keyPx[1][0] + keyPx[2][0]) / 2, (keyPx[1][1] + keyPx[2][1]) / 2];
  await page.keyboard.down('Shift');
  await page.mouse.click(lbox.x + midTE[0], lbox.y + midTE[1]);
  await page.keyboard.up('Shift');
  const ins = await page.evaluate(() => window.studio.state.keys.map((k) => window.studio.latentPixel(k.x[0], k.x[1])));
  check(ins.length === 4 && at(ins[2], midTE) && at(ins[3], end), 'shift-click inserts a key into the nearest segment, the end stays the end');
  await page.click('#undo');
  // A double-click resets the zoom and adds no key (item 11).
  await page.evaluate(() => window.studio.zoomLatent(0.5));
  const free = await page.evaluate((r) => {
    const ks = window.studio.state.keys.map((k) => window.studio.latentPixel(k.x[0], k.x[1]));
    for (const [fx, fy] of [[0.3, 0.3], [0.7, 0.3], [0.3, 0.7], [0.7, 0.7], [0.5, 0.2]]) {
      const p = [r.x + r.w * fx, r.y + r.h * fy];
      if (ks.every((k) => Math.hypot(k[0] - p[0], k[1] - p[1]) > 25)) return p;
    }
    return [r.x + r.w * 0.5, r.y + r.h * 0.5];
  }, plotRect);
  await page.mouse.dblclick(lbox.x + free[0], lbox.y + free[1]);
  await sleep(100);
  const afterDbl = await page.evaluate(() => ({ n: window.studio.state.keys.length, zoomed: JSON.stringify(window.studio.latentView()) }));
  check(afterDbl.n === 3 && afterDbl.zoomed === JSON.stringify(view0), `double-click resets the view and adds no key (${afterDbl.n} keys)`);
  // An extra key, deleted again with a right-click.
  // A spot of the plot away from every key.
  const spot = await page.evaluate((r) => {
    const keys = window.studio.state.keys.map((k) => window.studio.latentPixel(k.x[0], k.x[1]));
    for (const [fx, fy] of [[0.5, 0.1], [0.2, 0.2], [0.8, 0.2], [0.2, 0.8], [0.8, 0.8], [0.5, 0.5]]) {
      const p = [r.x + r.w * fx, r.y + r.h * fy];
      if (keys.every((k) => Math.hypot(k[0] - p[0], k[1] - p[1]) > 20)) return p;
    }
    return [r.x + r.w * 0.5, r.y + r.h * 0.1];
  }, plotRect);
  await page.mouse.click(lbox.x + spot[0], lbox.y + spot[1]);
  check((await page.evaluate(() => window.studio.state.keys.length)) === 4, 'a fourth key added');
  await page.mouse.click(lbox.x + spot[0], lbox.y + spot[1], { button: 'right' });
  check((await page.evaluate(() => window.studio.state.keys.length)) === 3, 'right-click deleted it');
  // Drag the target a little.
  const tgt = await page.evaluate(() => window.studio.latentPixel(...window.studio.state.keys[1].x));
  await page.mouse.move(lbox.x + tgt[0], lbox.y + tgt[1]);
  await page.mouse.down();
  await page.mouse.move(lbox.x + tgt[0] + 6, lbox.y + tgt[1] - 4, { steps: 3 });
  await page.mouse.up();
  const dragged = await page.evaluate(() => window.studio.state.keys[1].x);
  check(Math.abs(dragged[0] - keys[1][0]) > 1e-6, 'dragging moved the target key');
  // Reorder: move the target up and back down with the list buttons.
  await page.click('#key-list li:nth-child(2) .mv[data-d="-1"]');
  const swapped = await page.evaluate(() => window.studio.state.keys.map((k) => k.x));
  check(swapped[0][0] === dragged[0] && swapped[0][1] === dragged[1], 'reorder moved the target first');
  await page.click('#key-list li:nth-child(1) .mv[data-d="1"]');
  keys = await page.evaluate(() => window.studio.state.keys.map((k) => k.x));
  check(keys[1][0] === dragged[0], 'and back');
  await page.mouse.move(lbox.x + 5, lbox.y + 5);
  await shot('keys');
  // Undo the reorder, then redo it by hand.
  await page.click('#key-list li:nth-child(2) .mv[data-d="-1"]');
  await page.click('#undo');
  const undone = await page.evaluate(() => window.studio.state.keys.map((k) => k.x));
  check(JSON.stringify(undone) === JSON.stringify(keys), 'Undo restores the keys');

  // ---------------------------------------------------- reload keeps work
  const work = await page.evaluate(() => ({ labels: window.studio.state.labels.slice(), base: window.studio.state.base, keys: window.studio.state.keys.map((k) => k.x), iters: document.getElementById('opt-iterations').value }));
  await page.reload();
  await openStudio(page);
  await waitFor(() => window.studio.state.maps && window.studio.state.region);
  const after = await page.evaluate(() => ({ labels: window.studio.state.labels.slice(), base: window.studio.state.base, keys: window.studio.state.keys.map((k) => k.x), iters: document.getElementById('opt-iterations').value }));
  check(JSON.stringify(after) === JSON.stringify(work), `reload keeps base, labels, keys and the form (${after.keys.length} keys, base ${after.base})`);

  // ------------------------------------------------------ generate & play
  await page.evaluate(() => (document.getElementById('motion-options').open = true));
  await page.selectOption('#opt-path', 'confident');
  await page.click('#generate');
  await waitFor(() => window.studio.state.motion, null, 60000);
  const motion = await page.evaluate(() => ({ frames: window.studio.state.motion.frames, key_frames: window.studio.state.motion.key_frames }));
  check(motion.frames > 10, `motion generated: ${motion.frames} frames, keys at ${motion.key_frames.join(', ')}`);
  const f0 = await page.evaluate(() => window.studio.state.frame);
  const vPlay1 = await viewerStats();
  await sleep(800);
  const f1 = await page.evaluate(() => window.studio.state.frame);
  const vPlay2 = await viewerStats();
  check(f1 !== f0 && vPlay1.hash !== vPlay2.hash, `playback runs (frame ${f0.toFixed(1)} -> ${f1.toFixed(1)}), 3-D view animates`);
  check(vPlay2.figure > 0.002, 'figure visible while playing');
  await shot('playing');
  await page.click('#play'); // pause
  const fp = await page.evaluate(() => window.studio.state.frame);
  await sleep(300);
  check((await page.evaluate(() => window.studio.state.frame)) === fp, 'pause holds the frame');
  await page.fill('#scrub', String(Math.floor(motion.frames / 2)));
  await page.dispatchEvent('#scrub', 'input');
  check((await page.evaluate(() => Math.floor(window.studio.state.frame))) === Math.floor(motion.frames / 2), 'scrub moves to the frame');
  await page.focus('#play');
  await page.keyboard.press('ArrowRight');
  check((await page.evaluate(() => Math.floor(window.studio.state.frame))) === Math.floor(motion.frames / 2) + 1, 'the right arrow steps one frame');
  await page.fill('#frame-input', '3');
  await page.dispatchEvent('#frame-input', 'change');
  check((await page.evaluate(() => Math.floor(window.studio.state.frame))) === 3, 'a typed frame number moves there');
  check(/\d s \/ [\d.]+ s/.test(await page.textContent('#time')), `time in seconds: "${await page.textContent('#time')}"`);
  for (const cam of ['front', 'side', 'top', 'frame', 'reset']) {
    await page.click(`[data-cam="${cam}"]`);
    await sleep(80);
    const v = await viewerStats();
    check(v.figure > 0.002, `camera "${cam}": the figure stays in view (${(v.figure * 100).toFixed(1)} %)`);
  }
  await page.selectOption('#speed', '2');
  await page.click('#play');
  await sleep(300);
  await page.click('#play');
  await shot('scrubbed');
  // The studio screenshot for the README (a representative view).
  if (process.env.POSEMAP_README_SHOT) {
    const png = await page.screenshot();
    writeFileSync(process.env.POSEMAP_README_SHOT, png);
    console.log(`README screenshot: ${process.env.POSEMAP_README_SHOT}`);
  }

  // -------------------------------------------------------------- download
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#download')]);
  const bvhPath = path.join(artifacts, 'studio-motion.bvh');
  await download.saveAs(bvhPath);
  const text = readFileSync(bvhPath, 'utf8');
  check(/^HIERARCHY/.test(text) && /MOTION/.test(text), 'downloaded a BVH');
  let inspect = '';
  try {
    inspect = execFileSync(posemap, ['inspect', bvhPath], { encoding: 'utf8' });
    check(/joints?/i.test(inspect), '`posemap inspect` reads the downloaded BVH and describes its joints');
  } catch (e) {
    check(false, `posemap inspect failed: ${e.stderr || e.message}`);
  }
  const framesLine = text.match(/Frames:\s*(\d+)/);
  check(framesLine && Number(framesLine[1]) === motion.frames, `BVH has ${framesLine?.[1]} frames = the motion's ${motion.frames}`);
  check(new RegExp(`\\b${motion.frames}\\b`).test(inspect), 'inspect reports the same frame count');

  // The same motion as glTF (exports): the studio's .glb read by three.js's
  // GLTFLoader (here in node, the same module the page bundles: the page's
  // CSP runs no test code) and played by its AnimationMixer puts every joint
  // where `posemap fk` puts it in the BVH.
  check(!(await page.evaluate(() => document.getElementById('download-glb').classList.contains('disabled'))), 'a glTF download is offered for the motion');
  const glbHref = await page.evaluate(() => document.getElementById('download-glb').href);
  const glbRes = await fetch(glbHref, { headers: { Authorization: `Bearer ${token}` } });
  const glbBytes = new Uint8Array(await glbRes.arrayBuffer());
  writeFileSync(path.join(artifacts, 'studio-motion.glb'), glbBytes);
  const fkPath = path.join(artifacts, 'studio-motion-fk.json');
  execFileSync(posemap, ['fk', bvhPath, '-o', fkPath]);
  const fk = JSON.parse(readFileSync(fkPath, 'utf8'));
  const gltfCheck = await (async () => {
    const THREE = await import(path.join(root, 'web', 'node_modules', 'three', 'build', 'three.module.js'));
    const { GLTFLoader } = await import(path.join(root, 'web', 'node_modules', 'three', 'examples', 'jsm', 'loaders', 'GLTFLoader.js'));
    const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(glbBytes.buffer.slice(glbBytes.byteOffset, glbBytes.byteOffset + glbBytes.byteLength), '', resolve, reject));
    const mixer = new THREE.AnimationMixer(gltf.scene);
    // Once and held at the end: a looping action wraps its last frame to the first.
    mixer.clipAction(gltf.animations[0]).setLoop(THREE.LoopOnce).play().clampWhenFinished = true;
    const nodes = fk.joints.map((n) => gltf.scene.getObjectByName(THREE.PropertyBinding.sanitizeNodeName(n)));
    const skinned = [];
    gltf.scene.traverse((o) => o.isSkinnedMesh && skinned.push(o));
    let worst = 0;
    const v = new THREE.Vector3();
    const frameTime = Number(text.match(/Frame Time:\s*(\S+)/)[1]); // the BVH's own
    for (let f = 0; f < fk.frames.length; f++) {
      mixer.setTime(f * frameTime);
      gltf.scene.updateMatrixWorld(true);
      nodes.forEach((o, j) => {
        if (!o) return;
        o.getWorldPosition(v);
        const p = fk.frames[f][j];
        worst = Math.max(worst, Math.hypot(v.x - p[0], v.y - p[1], v.z - p[2]));
      });
    }
    return { missing: nodes.filter((o) => !o).length, worst, skinned: skinned.length, bones: skinned[0]?.skeleton.bones.length ?? 0, clipSeconds: gltf.animations[0].duration };
  })().catch((e) => ({ error: String(e.stack || e) }));
  const figSize = await page.evaluate(() => window.studio.state.model.size);
  check(glbRes.status === 200 && !gltfCheck.error && gltfCheck.missing === 0 && gltfCheck.skinned === 1 && gltfCheck.bones === fk.joints.length && gltfCheck.worst < 1e-3 * figSize,
    `GLTFLoader reads the motion's .glb: ${gltfCheck.bones} bones in a skinned bone mesh, ${gltfCheck.clipSeconds?.toFixed(2)} s, joints within ${gltfCheck.worst?.toExponential(2)} of the BVH's FK (figure ${figSize?.toFixed(1)})${gltfCheck.error ? ` ${gltfCheck.error}` : ''}`);

  // (item 4) A marker per key on the timeline, and the downloads' trim and in place.
  const marks = await page.evaluate(() => ({
    n: document.querySelectorAll('#key-marks .key-mark').length,
    keys: window.studio.state.motion.key_frames.length,
    last: window.studio.state.motion.key_frames.at(-1),
    label: document.querySelector('#key-marks .key-mark:last-child')?.getAttribute('aria-label'),
  }));
  check(marks.n === marks.keys && marks.n >= 2, `a marker per key on the timeline (${marks.n}, the last "${marks.label}")`);
  await page.click('#key-marks .key-mark:last-child', { force: true });
  check((await page.evaluate(() => window.studio.state.frame)) === marks.last, `a marker's click goes to its key's frame (${marks.last})`);
  await page.click('#dl-opts summary');
  const setField = (id, v) => page.evaluate(([i, x]) => {
    const el = document.getElementById(i);
    if (el.type === 'checkbox') el.checked = x;
    else el.value = String(x);
    el.dispatchEvent(new Event('change'));
  }, [id, v]);
  await setField('dl-in', 5);
  await setField('dl-out', 14);
  await setField('dl-inplace', true);
  const trimmedHref = await page.evaluate(() => document.getElementById('download').href);
  const trimmed = await (await fetch(trimmedHref, { headers: { Authorization: `Bearer ${token}` } })).text();
  const trimmedPath = path.join(artifacts, 'studio-motion-trimmed.bvh');
  writeFileSync(trimmedPath, trimmed);
  const trimmedFk = path.join(artifacts, 'studio-motion-trimmed-fk.json');
  let rootDrift = NaN;
  try {
    execFileSync(posemap, ['fk', trimmedPath, '-o', trimmedFk]);
    const tf = JSON.parse(readFileSync(trimmedFk, 'utf8'));
    rootDrift = Math.max(...tf.frames.map((f) => Math.hypot(f[0][0] - tf.frames[0][0][0], f[0][2] - tf.frames[0][0][2])));
  } catch (e) {
    console.error(e.stderr || e.message);
  }
  check(/Frames:\s*10\b/.test(trimmed) && /in=5/.test(trimmedHref) && /in_place=1/.test(trimmedHref) && rootDrift < 1e-6,
    `trim 5–14 and in place: the BVH has 10 frames and its root stays over one point (moves ${rootDrift})`);
  await setField('dl-inplace', false);
  await setField('dl-in', 0);
  await setField('dl-out', 1e9);
  check(!/[?]/.test(await page.evaluate(() => document.getElementById('download').href)), 'the whole range again downloads the motion as made');
  await page.click('#dl-opts summary');

  // (item 4) Dragging a key's marker sets the time its key is reached: the
  // motion is made again with that key at the frame it was dropped on.
  if (marks.n >= 3) {
    const mid = page.locator('#key-marks .key-mark:nth-child(2)');
    const bb = await mid.boundingBox();
    const track = await page.locator('#key-marks').boundingBox();
    const m0 = await page.evaluate(() => ({ id: window.studio.state.motion.id, kf: window.studio.state.motion.key_frames, frames: window.studio.state.motion.frames, dt: window.studio.state.motion.frame_time }));
    const target = Math.round(m0.kf[1] * 0.6 + m0.kf[0] * 0.4);
    const tx = track.x + (track.width * target) / (m0.frames - 1);
    await page.mouse.move(bb.x + bb.width / 2, bb.y + bb.height / 2);
    await page.mouse.down();
    await page.mouse.move((bb.x + bb.width / 2 + tx) / 2, bb.y + bb.height / 2);
    await page.mouse.move(tx, bb.y + bb.height / 2);
    await page.mouse.up();
    await waitFor((id) => window.studio.state.motion && window.studio.state.motion.id !== id, m0.id, 60000).catch(() => {});
    const m1 = await page.evaluate(() => ({ kf: window.studio.state.motion?.key_frames, dt: window.studio.state.motion?.frame_time, time: window.studio.state.keys[1]?.time }));
    check(m1.kf && Math.abs(m1.kf[1] * m1.dt - target * m0.dt) <= 2 * m0.dt && Math.abs(m1.time - target * m0.dt) < 1e-9,
      `dragging key 2's marker from frame ${m0.kf[1]} to ${target} makes the motion again with it at ${m1.kf?.[1]} (time ${m1.time?.toFixed(2)} s)`);
    // A click on it: its time and hold; a hold keeps its pose still that long.
    const h0 = await page.evaluate(() => ({ id: window.studio.state.motion.id, frames: window.studio.state.motion.frames, dt: window.studio.state.motion.frame_time }));
    await page.click('#key-marks .key-mark:nth-child(2)', { force: true });
    const popShown = !(await page.locator('#key-pop').isHidden());
    await page.fill('#key-hold', '0.5');
    await page.dispatchEvent('#key-hold', 'change');
    await waitFor((id) => window.studio.state.motion && window.studio.state.motion.id !== id, h0.id, 60000).catch(() => {});
    const h1 = await page.evaluate(() => ({ frames: window.studio.state.motion?.frames, holds: window.studio.state.motion?.holds, hold: window.studio.state.keys[1]?.hold }));
    const n = Math.round(0.5 / h0.dt);
    check(popShown && h1.hold === 0.5 && h1.frames === h0.frames + n && h1.holds?.[1] === n,
      `a marker's hold field holds key 2 for 0.5 s: ${h0.frames} → ${h1.frames} frames (holds ${JSON.stringify(h1.holds)})`);
  }

  // ------------------------------------------- the dynamics: path and Continue
  if (!preloaded) {
    check(!(await page.evaluate(() => document.querySelector('#opt-path option[value="dynamics"]').disabled)),
      'the dynamics path is offered for a model with dynamics');
    const nextMotion = async (button) => {
      await page.evaluate(() => { window.__motionBefore = window.studio.state.motion; });
      await page.click(button);
      await waitFor(() => window.studio.state.motion && window.studio.state.motion !== window.__motionBefore, null, 60000);
      return page.evaluate(() => ({ frames: window.studio.state.motion.frames, status: document.getElementById('synth-status').textContent }));
    };
    // The dynamics guide the model's own synthesis (the captured source plays frames and reports no steps).
    await page.selectOption('#opt-source', 'model');
    await page.selectOption('#opt-path', 'dynamics');
    const guided = await nextMotion('#generate');
    check(guided.frames > 10 && /dynamics: \d+( \+ \d+)* steps/.test(guided.status),
      `a motion along the dynamics: ${guided.frames} frames, "${guided.status}"`);
    const continued = await nextMotion('#continue');
    check(continued.frames > 10, `Continue by the dynamics: ${continued.frames} frames`);
    await page.selectOption('#opt-source', 'captured');
    const played = await nextMotion('#continue');
    check(played.frames > 10, `Continue with captured frames: ${played.frames} frames`);
    await page.selectOption('#opt-path', 'confident');
  }

  // ------------------------------------------------ training clip playback
  const segs = await page.evaluate(() => window.studio.state.model.segments.map((g) => ({ name: g.name, rows: g.rows, first: g.first_row })));
  const options = await page.locator('#clip-play option').count();
  check(options === segs.length + 1, `the clip chooser lists the ${segs.length} training clips`);
  const latentBeforeClip = await canvasPixels('#latent');
  await page.selectOption('#clip-play', '1');
  await waitFor(() => window.studio.state.motion && window.studio.state.motion.kind === 'clip', null, 20000);
  const clip = await page.evaluate(() => {
    const m = window.studio.state.motion;
    const s = window.studio.state;
    const seg = s.model.segments[1];
    // Its latent path is the clip's own training points, in order.
    let off = 0;
    for (let r = 0; r < seg.rows; r++) off = Math.max(off, Math.hypot(m.path[r][0] - s.model.latent[seg.first_row + r][0], m.path[r][1] - s.model.latent[seg.first_row + r][1]));
    return { name: m.name, frames: m.frames, source: m.source, pathLen: m.path.length, off, positions: m.positionsArr.length, J: m.J };
  });
  check(clip.name === segs[1].name && clip.frames === segs[1].rows && clip.pathLen === segs[1].rows && clip.off < 1e-9,
    `training clip ${clip.name} plays: ${clip.frames} frames (${clip.source}), its latent path = its ${clip.pathLen} training points`);
  check(clip.source === 'captured', 'the captured frames are played (the clips are still loaded)');
  check(clip.positions === clip.frames * clip.J * 3, 'one pose per frame');
  const c0 = await page.evaluate(() => window.studio.state.frame);
  const vc1 = await viewerStats();
  await sleep(600);
  const c1 = await page.evaluate(() => window.studio.state.frame);
  const vc2 = await viewerStats();
  check(c1 !== c0 && vc1.hash !== vc2.hash && vc2.figure > 0.002, `the clip plays (frame ${c0.toFixed(1)} -> ${c1.toFixed(1)}), the figure animates`);
  // A floor shadow under the figure and the motion's trail on the floor.
  const floor = await page.evaluate(() => window.studio.viewerFloor());
  check(floor.shadow && floor.trail === clip.frames && floor.trailVisible, `a floor shadow and a trail of the clip's ${floor.trail} root positions in the 3-D view`);
  check(/training clip/.test(await page.textContent('#pose-caption')), `caption: "${await page.textContent('#pose-caption')}"`);
  await page.click('#play'); // pause
  const cp = await page.evaluate(() => window.studio.state.frame);
  await sleep(250);
  check((await page.evaluate(() => window.studio.state.frame)) === cp, 'pause holds the clip frame');
  const scrubTo = Math.floor(clip.frames / 3);
  await page.fill('#scrub', String(scrubTo));
  await page.dispatchEvent('#scrub', 'input');
  await sleep(80);
  const vs = await viewerStats();
  check((await page.evaluate(() => Math.floor(window.studio.state.frame))) === scrubTo && vs.hash !== vc2.hash, `scrub moves the clip to frame ${scrubTo}`);
  const latentClip = await canvasPixels('#latent');
  check((await differs(latentBeforeClip, latentClip)) > 20, 'the clip\'s latent path is drawn on the map');
  check(await page.evaluate(() => document.getElementById('download').classList.contains('disabled')), 'no BVH download for a training clip');
  // Exact keys and bases from the timeline: the clip's frame there is the exact frame of card 4.
  const exactFromTimeline = await page.evaluate(() => ({ clip: document.getElementById('exact-clip').value, frame: document.getElementById('exact-frame').value }));
  check(exactFromTimeline.clip === '1' && exactFromTimeline.frame === String(scrubTo), `the timeline's clip frame is card 4's exact frame (${JSON.stringify(exactFromTimeline)})`);
  const nKeysTimeline = await page.evaluate(() => window.studio.state.keys.length);
  await page.click('#exact-key');
  const timelineKey = await page.evaluate(() => window.studio.state.keys.at(-1)?.spec);
  check(timelineKey === `frame:${clip.name}:${scrubTo}`, `+ key makes the timeline's frame a key (${timelineKey})`);
  await page.click('#undo');
  check((await page.evaluate(() => window.studio.state.keys.length)) === nKeysTimeline, 'and undo takes it back');
  await shot('clip-playback');

  // ------------------------------------------------ drag and drop, open model
  // Drop the downloaded BVH on the page: it joins the clip list.
  const before = await page.locator('#clip-list li').count();
  await page.evaluate((bvh) => {
    const dt = new DataTransfer();
    dt.items.add(new File([bvh], 'dropped_motion.bvh', { type: 'text/plain' }));
    for (const type of ['dragenter', 'dragover', 'drop']) {
      window.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
    }
  }, text);
  await waitFor((n) => document.querySelectorAll('#clip-list li').length > n, before, 10000).catch(() => {});
  const names = await page.locator('#clip-list li .name').allTextContents();
  check(names.includes('dropped_motion'), `a dropped BVH joins the clips (${names.join(', ')})`);
  // A clip name with markup stays text (names are set with textContent).
  const evil = '<img src=x onerror="window.__xss=1">';
  await page.evaluate(async ([bvh, name]) => {
    await fetch(`/api/clips?name=${encodeURIComponent(name)}`, { method: 'POST', body: bvh, headers: { 'Content-Type': 'text/plain' } });
  }, [text, evil]);
  await waitFor((n) => document.querySelectorAll('#clip-list li').length > n, names.length, 10000).catch(() => {});
  const names2 = await page.locator('#clip-list li .name').allTextContents();
  check(names2.includes(evil) && (await page.locator('#clip-list img').count()) === 0 && !(await page.evaluate(() => window.__xss)),
    'a clip name with markup is shown as text');
  await page.evaluate(async (name) => { await fetch(`/api/clips/${encodeURIComponent(name)}`, { method: 'DELETE' }); }, evil);
  const errorsBefore = consoleErrors.length; // the refused uploads below log their 400s
  // Uploads (item 15): every error of a multi-file upload is listed, a
  // same-named clip is added under a new name (the old one stays), the size
  // limit is said before an upload, notices can be dismissed.
  check(/64 MB/.test(await page.textContent('#drop-zone')), `the size limit is stated: "${(await page.textContent('#size-limit')).trim()}"`);
  await page.evaluate(() => document.querySelectorAll('.notice').forEach((n) => n.remove()));
  const walkFrames = await page.evaluate(() => window.studio.state.clips.find((c) => c.name === 'walk')?.frames);
  await page.setInputFiles('#add-files', [
    { name: 'broken_a.bvh', mimeType: 'text/plain', buffer: Buffer.from('HIERARCHY\nnot a skeleton') },
    { name: 'notes.txt', mimeType: 'text/plain', buffer: Buffer.from('hello') },
    { name: 'broken_b.bvh', mimeType: 'text/plain', buffer: Buffer.from('garbage') },
    { name: 'walk.bvh', mimeType: 'text/plain', buffer: Buffer.from(text) },
  ]);
  await waitFor(() => document.querySelectorAll('.notice.error li').length >= 3, null, 15000).catch(() => {});
  const upload = await page.evaluate(() => ({
    errors: [...document.querySelectorAll('.notice.error li')].map((l) => l.textContent),
    renamed: [...document.querySelectorAll('.notice.info li')].map((l) => l.textContent),
    clips: window.studio.state.clips.map((c) => [c.name, c.frames]),
  }));
  check(['broken_a', 'notes.txt', 'broken_b'].every((n) => upload.errors.some((e) => e.includes(n))), `every failed file is listed (${upload.errors.length}: ${upload.errors.map((e) => e.slice(0, 40)).join(' | ')})`);
  const walkNow = upload.clips.find(([n]) => n === 'walk');
  check(walkNow && walkNow[1] === walkFrames && upload.clips.some(([n, f]) => n === 'walk (2)' && f === motion.frames) && upload.renamed.some((r) => /walk \(2\)/.test(r)),
    `a same-named upload is added as "walk (2)" and says so; "walk" keeps its ${walkFrames} frames`);
  const nNotices = await page.locator('.notice').count();
  await page.click('.notice.error .close');
  check((await page.locator('.notice').count()) === nNotices - 1, 'a notice is dismissed with its close button');
  // Messages in an animator's words, the server's detail one click away.
  await page.setInputFiles('#open-model', { name: 'not_a_model.json', mimeType: 'application/json', buffer: Buffer.from('{"hello": 1}') });
  await waitFor(() => [...document.querySelectorAll('.notice.error')].some((n) => /Could not open not_a_model.json/.test(n.textContent)), null, 10000).catch(() => {});
  const msg = await page.evaluate(() => {
    const n = [...document.querySelectorAll('.notice.error')].find((e) => /not_a_model/.test(e.textContent));
    return n ? { plain: n.querySelector('.msg').firstChild.textContent, detail: n.querySelector('details')?.textContent || '' } : null;
  });
  check(msg && /^Could not open/.test(msg.plain) && msg.detail.length > 8, `an error in plain words with the detail under "details": "${msg?.plain}"`);
  consoleErrors.push(...consoleErrors.splice(errorsBefore).filter((e) => !/status of 400/.test(e)));
  await page.evaluate(() => document.querySelectorAll('.notice').forEach((n) => n.remove()));
  for (const n of ['walk (2)', 'dropped_motion']) await page.evaluate(async (name) => { await fetch(`/api/clips/${encodeURIComponent(name)}`, { method: 'DELETE' }); }, n);

  // An exact training frame as the base and as a key (item 14).
  const exact = await page.evaluate(() => ({ name: window.studio.state.model.segments[0].name, row: window.studio.state.model.segments[0].first_row }));
  await page.selectOption('#exact-clip', '0');
  await page.fill('#exact-frame', '0');
  await page.click('#exact-base');
  await waitFor(() => window.studio.state.base === 'frame:0:0' && window.studio.state.maps?.base?.training_row === 0, null, 20000).catch(() => {});
  check(await page.evaluate((r) => window.studio.state.maps.base.training_row === r, exact.row), `the base is exactly ${exact.name} frame 0 (typed)`);
  const nk = await page.evaluate(() => window.studio.state.keys.length);
  await page.click('#exact-key');
  const ek = await page.evaluate(() => window.studio.state.keys.at(-1));
  const lat0 = await page.evaluate((r) => window.studio.state.model.latent[r], exact.row);
  check(ek.spec === `frame:${exact.name}:0` && ek.x[0] === lat0[0] && ek.x[1] === lat0[1], `an exact frame key: ${ek.spec}`);
  await page.click(`#key-list li:nth-child(${nk + 1}) .x`);
  // Save the model, then open it again through the file picker.
  const [saved] = await Promise.all([page.waitForEvent('download'), page.click('#save-model')]);
  const modelPath = path.join(artifacts, 'studio-model.json');
  await saved.saveAs(modelPath);
  const framesBefore = await page.evaluate(() => window.studio.state.model.frames);
  const idBefore = await page.evaluate(() => window.studio.state.modelId);
  await page.setInputFiles('#open-model', modelPath);
  await sleep(1500);
  // Model ids are content hashes (item 8): the same file is the same model, its keys stay current.
  check((await page.evaluate(() => window.studio.state.modelId)) === idBefore && (await page.locator('#restamp-keys').isHidden()),
    `a saved model opens again as the same model (id ${idBefore}), its keys current`);
  // A model of other bytes is another model: the keys are marked as the older model's.
  const copy = JSON.parse(readFileSync(modelPath, 'utf8'));
  copy.training = { ...(copy.training || {}), note: 'a copy' };
  const copyPath = path.join(artifacts, 'studio-model-copy.json');
  writeFileSync(copyPath, JSON.stringify(copy));
  await page.setInputFiles('#open-model', copyPath);
  await waitFor(() => window.studio.state.model && window.studio.state.field && !document.getElementById('restamp-keys').hidden, null, 20000);
  check((await page.evaluate(() => window.studio.state.model.frames)) === framesBefore && (await page.evaluate(() => window.studio.state.modelId)) !== idBefore,
    'another model file opens with an id of its own');
  check(await page.evaluate(() => document.getElementById('generate').disabled), 'keys of the older model are marked and do not generate until kept');

  // ------------------------------------------------------- two pages at once
  const page2 = await context.newPage();
  page2.on('pageerror', (e) => consoleErrors.push(String(e)));
  await page2.goto(url);
  await openStudio(page2);
  await page2.waitForFunction(() => window.studio.state.model, null, { timeout: 30000 });
  const model1 = await page.evaluate(() => window.studio.state.modelId);
  check((await page2.evaluate(() => window.studio.state.modelId)) === model1, 'a second page shows the same model');
  // Two tabs of one session (item 7): keys, labels, base and motion follow
  // each other over a BroadcastChannel; each tab keeps its own forms.
  check(await page2.evaluate(() => window.studio.state.keys.length) === (await page.evaluate(() => window.studio.state.keys.length)), 'the second tab starts with the first tab\'s keys');
  if (!(await page.locator('#restamp-keys').isHidden())) await page.click('#restamp-keys');
  await page.evaluate(() => { window.__motionBefore = window.studio.state.motion; });
  await page.click('#generate');
  await waitFor(() => window.studio.state.motion && window.studio.state.motion !== window.__motionBefore, null, 60000);
  const m1 = await page.evaluate(() => window.studio.state.motion.id);
  await page2.waitForFunction((id) => window.studio.state.motion?.id === id, m1, { timeout: 10000 }).catch(() => {});
  check((await page2.evaluate(() => window.studio.state.motion?.id)) === m1, 'a motion generated in one tab shows in the other');
  await page2.selectOption('.map select[data-part="4"]', '3');
  await waitFor(() => window.studio.state.labels[4] === 3, null, 10000).catch(() => {});
  const t1 = await page.evaluate(() => ({ label: window.studio.state.labels[4], motion: window.studio.state.motion?.id }));
  check(t1.label === 3 && t1.motion === m1, 'a label changed in the second tab reaches the first, whose motion stays');
  await page.click('#key-list li:last-child .x');
  await page2.waitForFunction((n) => window.studio.state.keys.length === n, await page.evaluate(() => window.studio.state.keys.length), { timeout: 10000 }).catch(() => {});
  check((await page2.evaluate(() => window.studio.state.keys.length)) === (await page.evaluate(() => window.studio.state.keys.length)), 'a key deleted in the first tab goes in the second');
  await page.click('#undo');
  // A long job started in the second page: the first learns of it.
  await page2.fill('#opt-iterations', '100000');
  await page2.click('#train');
  await waitFor(() => window.studio.state.job && window.studio.state.job.state === 'running', null, 10000);
  const tab1 = await page.evaluate(() => ({ train: document.getElementById('train').disabled, cancel: document.getElementById('cancel').disabled }));
  check(tab1.train && !tab1.cancel, 'the first page sees the job: Train disabled, Cancel enabled');
  await page.click('#cancel');
  await waitFor(() => window.studio.state.job && window.studio.state.job.state === 'cancelled', null, 20000);
  await page2.waitForFunction(() => window.studio.state.job && window.studio.state.job.state === 'cancelled', null, { timeout: 10000 });
  await sleep(1200);
  check((await page.evaluate(() => window.studio.state.modelId)) === model1 && (await page2.evaluate(() => window.studio.state.modelId)) === model1,
    'Cancel keeps the previous model in both pages');
  check(!(await page2.locator('#load-partial').isHidden()), 'the partial model is offered, not loaded');
  const settingsText = await page.textContent('#job-settings');
  check(/100000 iterations/.test(settingsText), `the job's real settings are shown in the other page: "${settingsText}"`);
  // Each tab keeps its own forms, also over a reload.
  const ownIters = await page.inputValue('#opt-iterations');
  const motionBeforeReload = await page.evaluate(() => window.studio.state.motion?.id ?? null);
  await page.reload();
  await openStudio(page);
  await waitFor(() => window.studio.state.maps);
  // (item 8) The motion survives a reload: the server keeps the last one.
  await waitFor((id) => (window.studio.state.motion?.id ?? null) === id, motionBeforeReload, 10000).catch(() => {});
  const motionAfterReload = await page.evaluate(() => window.studio.state.motion?.id ?? null);
  check(motionBeforeReload !== null && motionAfterReload === motionBeforeReload, `a reload brings the motion back from the server (motion ${motionBeforeReload} → ${motionAfterReload})`);
  check(ownIters !== '100000' && (await page.inputValue('#opt-iterations')) === ownIters, `the first tab keeps its own iterations (${ownIters}) after the other typed 100000 and a reload`);
  await page2.close();

  // ------------------------------------------------- keyboard & accessibility
  // (item 12) axe-core, every control named by more than a title, an h1.
  const axeSource = readFileSync(path.join(root, 'web', 'node_modules', 'axe-core', 'axe.min.js'), 'utf8');
  await page.evaluate(axeSource);
  const axe = await page.evaluate(async () => {
    const r = await window.axe.run(document, { runOnly: { type: 'tag', values: ['wcag2a', 'wcag2aa'] } });
    return r.violations.map((v) => `${v.id} (${v.nodes.length}: ${v.nodes.slice(0, 2).map((n) => n.target.join(' ')).join(', ')})`);
  });
  check(axe.length === 0, `axe-core finds no WCAG A/AA violations${axe.length ? `: ${axe.join('; ')}` : ''}`);
  const a11y = await page.evaluate(() => ({
    h1: document.querySelectorAll('h1').length,
    titleOnly: [...document.querySelectorAll('button, input, select, a[href]')].filter((e) => {
      if (e.type === 'file' || e.closest('[hidden]')) return false;
      const named = e.getAttribute('aria-label') || e.getAttribute('aria-labelledby') || [...(e.labels || [])].some((l) => l.textContent.trim()) || e.textContent.trim();
      return !named;
    }).map((e) => e.id || e.className),
    live: ['train-status', 'query-status', 'synth-status'].every((id) => document.getElementById(id).getAttribute('aria-live')),
  }));
  check(a11y.h1 === 1 && a11y.titleOnly.length === 0 && a11y.live, `one h1, no control named by its title only, live regions (${JSON.stringify(a11y)})`);
  // The main flow by keyboard: Tab reaches Add files, Open model and the
  // rest in card order; on the focused picture K adds a key at the cursor
  // and B picks the base.
  await page.focus('body');
  const reached = [];
  for (let i = 0; i < 90; i++) {
    await page.keyboard.press('Tab');
    reached.push(await page.evaluate(() => {
      const e = document.activeElement;
      const card = e?.closest('main .card');
      return { id: e?.id || '', card: card ? Number(card.querySelector('h2').textContent.trim()[0]) : 0 };
    }));
  }
  const ids = new Set(reached.map((r) => r.id));
  const need = ['add-files-btn', 'open-model-btn', 'train', 'opt-iterations', 'latent', 'play', 'exact-frame', 'generate', 'clear-keys', 'threshold', 'levels'];
  check(need.every((id) => ids.has(id)), `Tab reaches the controls (${need.filter((id) => !ids.has(id)).join(', ') || 'all'})`);
  const cardSeq = reached.map((r) => r.card).filter((c) => c > 0);
  const firstPass = cardSeq.slice(0, cardSeq.findIndex((c, i) => i > 0 && c < cardSeq[i - 1]) >>> 0);
  check(firstPass.length > 10 && firstPass.every((c, i) => i === 0 || c >= firstPass[i - 1]), `the tab order follows the card numbers (${[...new Set(firstPass)].join(' → ')})`);
  await page.click('.seg-btn[data-mode="key"]');
  await page.focus('#latent');
  const kb0 = await page.evaluate(() => ({ keys: window.studio.state.keys.length, hover: window.studio.stats.hover.length }));
  for (let i = 0; i < 3; i++) await page.keyboard.press('ArrowRight');
  await page.keyboard.press('k');
  await sleep(300);
  const kb1 = await page.evaluate(() => ({ keys: window.studio.state.keys.length, base: window.studio.state.base }));
  check(kb1.keys === kb0.keys + 1, `K adds a key at the keyboard cursor (${kb0.keys} → ${kb1.keys} keys)`);
  await page.keyboard.press('b');
  await waitFor((b) => window.studio.state.base !== b && /^frame:/.test(window.studio.state.base), kb1.base, 10000).catch(() => {});
  const kbBase = await page.evaluate(() => window.studio.state.base);
  check(kbBase !== kb1.base && /^frame:/.test(kbBase), `B makes the training frame nearest the cursor the base (${kbBase})`);

  // ------------------------------------------------- server gone and back
  // (item 16) The page says the server is gone, then that it is back, and
  // loads what the restarted server holds.
  const errorsUp = consoleErrors.length; // the requests that fail meanwhile log errors
  // A motion through the keys as they are now, to be there after the restart.
  if (!(await page.evaluate(() => document.getElementById('generate').disabled))) {
    await page.evaluate(() => { window.__motionBefore = window.studio.state.motion; });
    await page.click('#generate');
    await waitFor(() => window.studio.state.motion && window.studio.state.motion !== window.__motionBefore, null, 60000).catch(() => {});
  }
  const held = await page.evaluate(() => ({ model: window.studio.state.modelId, keys: window.studio.state.keys.length, motion: window.studio.state.motion?.id ?? null }));
  check(held.motion !== null, `a motion through the current keys before the restart (motion ${held.motion})`);
  await sleep(800); // the session's last save reaches the server
  server.kill('SIGTERM');
  await waitFor(() => !document.getElementById('conn').hidden && /gone/.test(document.getElementById('conn').textContent), null, 10000).catch(() => {});
  check(/server gone/.test(await page.textContent('#conn')), `"${await page.textContent('#conn')}" shows while the server is away`);
  server = startServer();
  await serverUrl(server);
  await waitFor(() => /reconnected/.test(document.getElementById('conn').textContent), null, 20000).catch(() => {});
  check(/reconnected/.test(await page.textContent('#conn')), 'and "reconnected" when it is back');
  // (item 8) The restarted server restored the model, the session and the
  // last motion from its state folder: the same model id, so the keys stay
  // current and the motion stays, its download link working.
  await waitFor(() => document.getElementById('model-status').classList.contains('ready') && window.studio.state.field && window.studio.state.maps, null, 30000).catch(() => {});
  const back = await page.evaluate(() => {
    const s = window.studio.state;
    return { model: s.modelId, keys: s.keys.length, stale: s.keys.filter((k) => k.model !== s.modelId).length, motion: s.motion?.id ?? null, status: document.getElementById('model-status').textContent };
  });
  check(back.model === held.model && back.keys === held.keys && back.stale === 0 && /frames/.test(back.status),
    `after the restart: the same model (${back.model}), ${back.keys} keys none marked older, status "${back.status}"`);
  const bvhStatus = await page.evaluate(async () => (await fetch(window.studio.state.motion.bvh_url)).status).catch(() => 0);
  check(back.motion === held.motion && bvhStatus === 200, `and the same motion (${back.motion}), its BVH downloadable (${bvhStatus})`);
  const serverSession = await page.evaluate(async () => (await (await fetch('/api/session')).json()).session);
  check(serverSession?.keys?.length === held.keys, `the server kept the page's session (${serverSession?.keys?.length} keys)`);

  // (item 8) A project file: saved from the page, read by the CLI, opened again.
  const [proj] = await Promise.all([page.waitForEvent('download'), page.click('#save-project')]);
  const projPath = path.join(artifacts, 'studio.posemap');
  await proj.saveAs(projPath);
  const pj = JSON.parse(readFileSync(projPath, 'utf8'));
  check(pj.format === 'posemap-project' && pj.model_id === held.model && pj.session?.keys?.length === held.keys && pj.motion?.frames > 0 && pj.clips.length > 0,
    `Save project writes the model, ${pj.session?.keys?.length} keys, ${pj.clips?.length} clip names and a ${pj.motion?.frames}-frame motion`);
  const unpacked = path.join(stateDir, 'unpacked');
  const unpackOut = execFileSync(posemap, ['unpack', projPath, '-o', unpacked], { encoding: 'utf8' });
  check(['model.posemap.json', 'session.json', 'motion.json', 'motion.bvh'].every((f) => existsSync(path.join(unpacked, f))), `posemap unpack reads it: ${unpackOut.trim()}`);
  await page.click('#clear-keys');
  await page.setInputFiles('#open-project', projPath);
  await waitFor((n) => window.studio.state.keys.length === n && window.studio.state.motion && window.studio.state.field, held.keys, 30000).catch(() => {});
  const reopened = await page.evaluate(() => ({ model: window.studio.state.modelId, keys: window.studio.state.keys.length, motion: !!window.studio.state.motion }));
  check(reopened.model === held.model && reopened.keys === held.keys && reopened.motion, `Open project brings back the model, ${reopened.keys} keys and the motion`);
  consoleErrors.push(...consoleErrors.splice(errorsUp).filter((e) => !/ERR_CONNECTION_REFUSED|ERR_CONNECTION_RESET|Failed to fetch|status of 50\d/.test(e)));

  check(consoleErrors.length === 0, `no errors in the page console${consoleErrors.length ? `: ${consoleErrors.slice(0, 3).join(' | ')}` : ''}`);
} catch (e) {
  console.error(`FAIL: ${e.stack || e}`);
  console.error(serverOut.slice(-2000));
  failures++;
} finally {
  await cleanup();
}
console.log(failures ? `${failures} check(s) failed` : 'all studio checks passed');
console.log(`artifacts: ${artifacts}`);
process.exit(failures ? 1 : 0);
