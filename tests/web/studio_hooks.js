// Test hooks of the studio for tests/web/studio.test.mjs and
// bench/hover_latency.mjs.  They are not part of the page: the shipped bundle
// (web/dist/app.js, embedded in posemap) defines no globals and keeps no
// measurements.  Playwright serves this file from the page's own origin (the
// server's CSP allows scripts from 'self' only) and adds it as a module after
// body[data-ready]; importing ./app.js gives the very module instance the
// page runs (one module per URL), so the hooks see the page's store and plots.
//
//   window.studio.state   the store's state (read-only by convention)
//   window.studio.stats   latencies (ms) from the page's User Timing measures
//   latentPixel / latentRect / latentView / zoomLatent   the latent plot
import { studio } from './app.js';

const stats = { hover: [], maps: [], query: [], poseFetch: [], mapsFetch: [], plotDraw: [], render: [] };
const names = {
  'posemap:hover': 'hover',
  'posemap:maps': 'maps',
  'posemap:query': 'query',
  'posemap:pose-fetch': 'poseFetch',
  'posemap:maps-fetch': 'mapsFetch',
  'posemap:plot-draw': 'plotDraw',
  'posemap:render': 'render',
};
new PerformanceObserver((list) => {
  for (const e of list.getEntries()) {
    const a = stats[names[e.name]];
    if (!a) continue;
    a.push(e.duration);
    if (a.length > 500) a.shift();
  }
}).observe({ type: 'measure', buffered: true });

const plot = studio.latent;
window.studio = {
  state: studio.store.state,
  stats,
  get ready() {
    return document.body.dataset.ready === 'true';
  },
  // The canvas pixel (CSS px) of a latent point.
  latentPixel: (x, y) => plot.toPixel(x, y),
  latentRect: () => plot.rect(),
  latentView: () => plot.box,
  zoomLatent(f) {
    const p = plot.rect();
    plot.zoomAt(p.x + p.w / 2, p.y + p.h / 2, f);
  },
  viewerRenderMs: () => stats.render.at(-1) ?? NaN,
  plotDrawMs: () => stats.plotDraw.slice(),
};
