#!/usr/bin/env node
// Soak of the studio server (issue 25 "Done when"): `posemap serve --samples`
// under 8 clients that start, poll and cancel training jobs, ask for maps and
// poses and upload clips and models, while 1,000 idle and 1,000 trickling
// sockets stay open (reopened whenever the server closes them) and oversized
// heads, oversized bodies and Range floods arrive.  A probe asks for
// GET /api/status every 100 ms; at the end it reports the probe's p50/p99/max
// latency, the server's peak RSS (VmHWM) and whether every job started was
// accounted for (each 202 a job id, every job ended, none lost).  Not a test:
//   node bench/soak_server.mjs --posemap build/posemap [--minutes 30]
//        [--idle 1000] [--trickle 1000] [--clients 8] [--json out.json]
// Targets: p99 < 1 s, peak RSS < 2 GB, all jobs accounted for (exit 1 if not).
import { spawn } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import net from 'node:net';
import http from 'node:http';

const args = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 ? args[i + 1] : dflt;
};
const posemap = opt('posemap', 'build/posemap');
const minutes = Number(opt('minutes', '30'));
const nIdle = Number(opt('idle', '1000'));
const nTrickle = Number(opt('trickle', '1000'));
const nClients = Number(opt('clients', '8'));
const jsonOut = opt('json', '');
const endAt = Date.now() + minutes * 60000;
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// ------------------------------------------------------------- server
const server = spawn(posemap, ['serve', '--samples', '--port', '0', '--quiet', '--no-state'], { stdio: ['ignore', 'pipe', 'pipe'] });
let out = '';
server.stdout.on('data', (d) => (out += d));
server.stderr.on('data', (d) => (out += d));
const url = await new Promise((resolve, reject) => {
  const t = setTimeout(() => reject(new Error(`serve did not start:\n${out}`)), 30000);
  const poll = setInterval(() => {
    const m = out.match(/posemap studio: (http:\/\/\S+)/);
    if (m) { clearTimeout(t); clearInterval(poll); resolve(new URL(m[1])); }
  }, 50);
});
const port = Number(url.port);
const token = url.searchParams.get('token') || '';
console.log(`soak: ${posemap} on port ${port}, ${minutes} min, ${nClients} clients, ${nIdle} idle + ${nTrickle} trickling sockets`);

const agent = new http.Agent({ keepAlive: true, maxSockets: 64 });
const counts = {};
const count = (k) => (counts[k] = (counts[k] || 0) + 1);
function request(method, path, { body, headers = {}, timeout = 120000 } = {}) {
  return new Promise((resolve) => {
    const h = { Authorization: `Bearer ${token}`, ...headers };
    if (body !== undefined) h['Content-Length'] = Buffer.byteLength(body);
    const t0 = performance.now();
    const req = http.request({ host: '127.0.0.1', port, method, path, headers: h, agent, timeout }, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => resolve({ status: res.statusCode, body: Buffer.concat(chunks), ms: performance.now() - t0 }));
      res.on('error', () => resolve({ status: 0, body: Buffer.alloc(0), ms: performance.now() - t0 }));
    });
    req.on('timeout', () => req.destroy(new Error('timeout')));
    req.on('error', (e) => resolve({ status: 0, error: String(e), body: Buffer.alloc(0), ms: performance.now() - t0 }));
    if (body !== undefined) req.write(body);
    req.end();
  });
}
const json = (r) => { try { return JSON.parse(r.body.toString()); } catch { return {}; } };

// ------------------------------------------------------------- RSS
let peakRss = 0;
const rssOf = () => {
  try {
    const s = readFileSync(`/proc/${server.pid}/status`, 'utf8');
    return { rss: Number(s.match(/VmRSS:\s+(\d+)/)[1]) * 1024, hwm: Number(s.match(/VmHWM:\s+(\d+)/)[1]) * 1024 };
  } catch { return { rss: 0, hwm: 0 }; }
};
const rssTimer = setInterval(() => (peakRss = Math.max(peakRss, rssOf().hwm)), 1000);

// ------------------------------------------------------------- a model first
const jobs = { accepted: 0, conflicts: 0, cancels: 0, failedStart: 0, ids: new Set() };
async function waitIdle(limitMs) {
  const until = Date.now() + limitMs;
  for (;;) {
    const j = json(await request('GET', '/api/train'));
    if (j.state && j.state !== 'running') return j;
    if (Date.now() > until) return j;
    await sleep(200);
  }
}
{
  const r = await request('POST', '/api/train', { body: JSON.stringify({ iterations: 30, every: 4 }), headers: { 'Content-Type': 'application/json' } });
  if (r.status !== 202) throw new Error(`first training: ${r.status} ${r.body}`);
  jobs.accepted++; jobs.ids.add(json(r).started);
  const j = await waitIdle(300000);
  if (j.state !== 'done') throw new Error(`first training ended ${j.state}: ${j.error || ''}`);
}
const modelFile = (await request('GET', '/api/model/file')).body.toString();
const bvh = readFileSync(new URL('../samples/walk.bvh', import.meta.url), 'utf8');
console.log(`soak: model trained (${modelFile.length} bytes); load begins`);

// ------------------------------------------------------------- junk sockets
let junkOpen = 0, junkReopened = 0, stopping = false;
function idleSocket() {
  if (stopping) return;
  const s = net.connect(port, '127.0.0.1');
  junkOpen++;
  s.on('error', () => {});
  s.on('close', () => { junkOpen--; junkReopened++; setTimeout(idleSocket, 200 + Math.random() * 800); });
}
const trickleLine = 'GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Padding: ';
function trickleSocket() {
  if (stopping) return;
  const s = net.connect(port, '127.0.0.1');
  let k = 0;
  junkOpen++;
  const t = setInterval(() => { s.write(k < trickleLine.length ? trickleLine[k] : 'a'); k++; }, 1000);
  s.on('error', () => {});
  s.on('close', () => { clearInterval(t); junkOpen--; junkReopened++; setTimeout(trickleSocket, 200 + Math.random() * 800); });
}
for (let i = 0; i < nIdle; i++) { idleSocket(); if (i % 100 === 99) await sleep(20); }
for (let i = 0; i < nTrickle; i++) { trickleSocket(); if (i % 100 === 99) await sleep(20); }

// ------------------------------------------------------------- attackers
function rawExchange(text, maxBytes = 1 << 20) {
  return new Promise((resolve) => {
    const s = net.connect(port, '127.0.0.1');
    let got = Buffer.alloc(0);
    s.setTimeout(30000, () => s.destroy());
    s.on('data', (d) => { got = Buffer.concat([got, d]); if (got.length > maxBytes) s.destroy(); });
    s.on('error', () => {});
    s.on('close', () => resolve(got.toString('latin1')));
    s.write(text);
  });
}
const auth = `Authorization: Bearer ${token}\r\n`;
async function attacker() {
  const ranges = 'bytes=0-' + ',0-'.repeat(1000);
  const normalSize = modelFile.length;
  while (Date.now() < endAt) {
    const big = await rawExchange(`GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n${auth}X-Big: ${'a'.repeat(300000)}\r\n\r\n`);
    count(big.startsWith('HTTP/1.1 431') ? 'oversized_head_431' : 'oversized_head_other');
    const body = await rawExchange(`POST /api/clips?name=huge HTTP/1.1\r\nHost: 127.0.0.1\r\n${auth}Content-Type: text/plain\r\nContent-Length: 900000000\r\n\r\n` + 'x'.repeat(65536));
    count(body.startsWith('HTTP/1.1 413') ? 'oversized_body_413' : 'oversized_body_other');
    // One whole answer (200, the model's JSON), not 206 with a part per range.
    const r = await request('GET', '/api/model/file', { headers: { Range: ranges } });
    const whole = r.status === 200 && r.body.length < 4 * normalSize && r.body[0] === 0x7b;
    count(whole ? 'range_flood_plain' : 'range_flood_other');
    const anon = await request('GET', '/api/maps?grid=64', { headers: { Authorization: '' } });
    count(anon.status === 401 ? 'no_token_401' : 'no_token_other');
    await sleep(250);
  }
}

// ------------------------------------------------------------- clients
async function client(k) {
  let n = 0;
  while (Date.now() < endAt) {
    n++;
    const x = (Math.random() - 0.5) * 2, y = (Math.random() - 0.5) * 2;
    const pick = (n + k) % 10;
    if (pick === 0) {
      const r = await request('POST', '/api/train', { body: JSON.stringify({ iterations: 3 + (n % 5), every: 8 }), headers: { 'Content-Type': 'application/json' } });
      if (r.status === 202) { jobs.accepted++; jobs.ids.add(json(r).started); }
      else if (r.status === 409) jobs.conflicts++;
      else { jobs.failedStart++; count(`train_${r.status}`); }
    } else if (pick === 1) {
      const r = await request('POST', '/api/train/cancel', { body: '{}', headers: { 'Content-Type': 'application/json' } });
      if (r.status === 200) jobs.cancels++;
    } else if (pick === 2) {
      count(`maps_${(await request('GET', `/api/maps?grid=${32 + 8 * (n % 5)}`)).status}`);
    } else if (pick === 3) {
      const r = await request('POST', `/api/clips?name=soak${k}`, { body: bvh, headers: { 'Content-Type': 'text/plain' } });
      count(`upload_clip_${r.status}`);
    } else if (pick === 4 && n % 40 === 4) {
      const r = await request('POST', '/api/model?name=soak', { body: modelFile, headers: { 'Content-Type': 'application/json' } });
      count(`upload_model_${r.status}`);
    } else if (pick === 5) {
      count(`latent_grid_${(await request('GET', '/api/latent/grid?grid=40')).status}`);
    } else {
      count(`pose_${(await request('GET', `/api/pose?x=${x.toFixed(3)}&y=${y.toFixed(3)}`)).status}`);
      await request('GET', '/api/train?since=1000000');
    }
  }
}

// ------------------------------------------------------------- probe
const latencies = [];
let probeFailures = 0;
async function probe() {
  const probeAgent = new http.Agent({ keepAlive: true, maxSockets: 1 });
  while (Date.now() < endAt) {
    const t0 = performance.now();
    const ok = await new Promise((resolve) => {
      const req = http.request({ host: '127.0.0.1', port, path: '/api/status', agent: probeAgent, timeout: 30000,
        headers: { Authorization: `Bearer ${token}` } }, (res) => { res.resume(); res.on('end', () => resolve(res.statusCode === 200)); });
      req.on('timeout', () => req.destroy());
      req.on('error', () => resolve(false));
      req.end();
    });
    latencies.push(performance.now() - t0);
    if (!ok) probeFailures++;
    await sleep(100);
  }
}

const progress = setInterval(() => {
  const { rss } = rssOf();
  const sorted = [...latencies].sort((a, b) => a - b);
  const p99 = sorted.length ? sorted[Math.floor(0.99 * (sorted.length - 1))] : 0;
  console.log(`soak: ${((endAt - Date.now()) / 60000).toFixed(1)} min left, RSS ${(rss / 2 ** 20).toFixed(0)} MiB, ` +
    `junk sockets open ${junkOpen}, probe p99 so far ${p99.toFixed(0)} ms, jobs ${jobs.accepted}`);
}, 30000);

await Promise.all([probe(), attacker(), ...Array.from({ length: nClients }, (_, k) => client(k))]);
clearInterval(progress);
stopping = true;

// ------------------------------------------------------------- accounting
await request('POST', '/api/train/cancel', { body: '{}', headers: { 'Content-Type': 'application/json' } });
const last = await waitIdle(120000);
const sorted = [...latencies].sort((a, b) => a - b);
const q = (p) => sorted[Math.min(sorted.length - 1, Math.floor(p * (sorted.length - 1)))];
peakRss = Math.max(peakRss, rssOf().hwm);
const accounted = last.id === jobs.accepted && last.ended === last.id && jobs.ids.size === jobs.accepted && last.state !== 'running';
const result = {
  minutes, clients: nClients, idle: nIdle, trickle: nTrickle,
  probe: { requests: latencies.length, failures: probeFailures, p50_ms: q(0.5), p99_ms: q(0.99), max_ms: sorted.at(-1) },
  peak_rss_mib: peakRss / 2 ** 20,
  jobs: { accepted: jobs.accepted, distinct_ids: jobs.ids.size, server_id: last.id, server_ended: last.ended,
          final_state: last.state, conflicts_409: jobs.conflicts, cancels: jobs.cancels, other_refusals: jobs.failedStart, accounted },
  junk_sockets_reopened: junkReopened,
  counts,
};
console.log(JSON.stringify(result, null, 2));
if (jsonOut) writeFileSync(jsonOut, JSON.stringify(result, null, 2));
const pass = result.probe.p99_ms < 1000 && result.peak_rss_mib < 2048 && accounted && probeFailures === 0;
console.log(`soak: p99 ${result.probe.p99_ms.toFixed(0)} ms (target < 1000), peak RSS ${result.peak_rss_mib.toFixed(0)} MiB ` +
  `(target < 2048), jobs ${accounted ? 'all accounted for' : 'NOT accounted for'} -> ${pass ? 'PASS' : 'FAIL'}`);
clearInterval(rssTimer);
server.kill('SIGTERM');
await new Promise((r) => server.on('exit', r));
process.exit(pass ? 0 : 1);
