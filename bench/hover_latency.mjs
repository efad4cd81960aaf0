// Hover -> pose latency of the studio (issue 12: under 30 ms median on the
// samples).  Starts `posemap serve MODEL` on a free port and measures
//   1. GET /api/pose alone (HTTP + prediction + FK + JSON), N requests over
//      the latent box, one after another (keep-alive), as the page sends them;
//   2. with --browser (Debian's chromium via web/node_modules/playwright-core):
//      the page's own hover -> pose drawn in 3-D (its posemap:hover measures,
//      read through tests/web/studio_hooks.js)
//      for N mouse moves across the latent picture.
// Prints medians and p90s.  No pass/fail: a benchmark, not a test.
//
//   node bench/hover_latency.mjs build/posemap MODEL.json [--n 200] [--browser]
// (a model of the samples: build/posemap samples -o /tmp/s &&
//  build/posemap train /tmp/s/*.bvh --iterations 200 -o /tmp/s/model.json)
import { spawn } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { createServer } from 'node:net';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..');
const args = process.argv.slice(2);
const flag = (name) => args.includes(name);
const opt = (name, d) => (args.includes(name) ? args[args.indexOf(name) + 1] : d);
const [posemap, model] = args.filter((a, i) => !a.startsWith('--') && !(i > 0 && args[i - 1] === '--n'));
if (!posemap || !model) {
  console.error('usage: node bench/hover_latency.mjs POSEMAP MODEL.json [--n 200] [--browser]');
  process.exit(2);
}
const N = Number(opt('--n', 200));
const stat = (a) => {
  const s = [...a].sort((x, y) => x - y);
  return `median ${s[Math.floor(s.length / 2)].toFixed(2)} ms, p90 ${s[Math.floor(0.9 * s.length)].toFixed(2)} ms (n = ${s.length})`;
};
const port = await new Promise((resolve) => {
  const s = createServer();
  s.listen(0, '127.0.0.1', () => {
    const { port: p } = s.address();
    s.close(() => resolve(p));
  });
});
const server = spawn(posemap, ['serve', model, '--port', String(port), '--quiet', '--no-state'], { stdio: ['ignore', 'pipe', 'inherit'] });
const url = `http://127.0.0.1:${port}`;
try {
  for (let i = 0; ; i++) {
    try {
      if ((await fetch(`${url}/api/status`)).ok) break;
    } catch {}
    if (i > 100) throw new Error('the server did not start');
    await new Promise((r) => setTimeout(r, 100));
  }
  const m = await (await fetch(`${url}/api/model`)).json();
  const xs = m.latent.map((p) => p[0]);
  const ys = m.latent.map((p) => p[1]);
  const box = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const point = (i) => [box[0] + ((i * 0.618034) % 1) * (box[1] - box[0]), box[2] + ((i * 0.414214) % 1) * (box[3] - box[2])];
  for (const query of ['', '&channels=0']) {
    const t = [];
    for (let i = 0; i < N + 10; i++) {
      const [x, y] = point(i);
      const t0 = performance.now();
      const r = await fetch(`${url}/api/pose?x=${x}&y=${y}${query}`);
      await r.json();
      if (i >= 10) t.push(performance.now() - t0); // after warm-up
    }
    console.log(`GET /api/pose${query ? ` (${query.slice(1)})` : ''}: ${stat(t)}`);
  }
  if (flag('--browser')) {
    const chromiumPath = process.env.POSEMAP_CHROMIUM || '/usr/bin/chromium';
    const pw = path.join(root, 'web', 'node_modules', 'playwright-core', 'index.mjs');
    if (!existsSync(chromiumPath) || !existsSync(pw)) {
      console.log('browser: skipped (no chromium or web/node_modules)');
    } else {
      const { chromium } = await import(pw);
      // The browser test's flags (tests/web/studio.test.mjs).
      const browser = await chromium.launch({
        executablePath: chromiumPath,
        headless: true,
        args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
          '--disable-background-networking', '--disable-component-update', '--disable-sync',
          '--enable-unsafe-swiftshader', '--use-angle=swiftshader'],
      });
      const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
      // The studio's test hooks (window.studio), evaluated in the page once
      // it is ready; the shipped page has none (tests/web/studio_hooks.js).
      await page.goto(url);
      await page.waitForFunction(() => document.body.dataset.ready === 'true', null, { timeout: 60000 });
      await page.evaluate(readFileSync(path.join(root, 'tests', 'web', 'studio_hooks.js'), 'utf8'));
      await page.waitForFunction(() => window.studio && window.studio.state.field, null, { timeout: 60000 });
      const lbox = await page.locator('#latent').boundingBox();
      const rect = await page.evaluate(() => window.studio.latentRect());
      await page.evaluate(() => (window.studio.stats.hover.length = 0));
      for (let i = 0; i < N; i++) {
        const t = (i * 0.618034) % 1;
        const u = (i * 0.414214) % 1;
        await page.mouse.move(lbox.x + rect.x + rect.w * (0.05 + 0.9 * t), lbox.y + rect.y + rect.h * (0.05 + 0.9 * u));
        await page.waitForFunction((n) => window.studio.stats.hover.length >= n, i + 1, { timeout: 5000, polling: 5 }).catch(() => {});
      }
      const s = await page.evaluate(() => ({ hover: window.studio.stats.hover.slice(), fetch: window.studio.stats.poseFetch.slice(), draw: window.studio.plotDrawMs(), render: window.studio.viewerRenderMs() }));
      console.log(`browser hover -> pose drawn: ${stat(s.hover)}`);
      console.log(`  of which the pose request (fetch + JSON, including waits for the page's main thread): ${stat(s.fetch.slice(-s.hover.length))}`);
      console.log(`  one 2-D plot draw (six per move: latent picture and five maps): ${stat(s.draw)}; the last 3-D render ${s.render.toFixed(2)} ms`);
      await browser.close();
    }
  }
} finally {
  server.kill();
}
