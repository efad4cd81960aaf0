// Test hooks of the studio for tests/web/studio.test.mjs and
// bench/hover_latency.mjs.  They are not part of the page: the shipped bundle
// (web/dist/app.js, embedded in posemap) defines no globals and keeps no
// measurements.  The test evaluates this script in the page once
// body[data-ready] is set (page.evaluate: no request interception, which
// would delay every API request, and no inline <script>, which the server's
// CSP forbids).  import('./app.js') gives the very module instance the page
// runs (one module per URL), so the hooks see the page's store and plots.
// Resolves once window.studio is set:
//
//   window.studio.state   the store's state (read-only by convention)
//   window.studio.stats   latencies (ms): the page's User Timing measures,
//                         plot draws and 3-D renders timed by wrapping them
//   latentPixel / latentRect / latentView / zoomLatent   the latent plot
//   layoutCalls()         getBoundingClientRect calls so far
(async () => {
  const { studio } = await import('./app.js');

  const stats = { hover: [], maps: [], query: [], poseFetch: [], mapsFetch: [], plotDraw: [], render: [] };
  const record = (a, ms) => {
    a.push(ms);
    if (a.length > 500) a.shift();
  };
  // The page's own latencies (one measure per user action).
  const names = {
    'posemap:hover': 'hover',
    'posemap:maps': 'maps',
    'posemap:query': 'query',
    'posemap:pose-fetch': 'poseFetch',
    'posemap:maps-fetch': 'mapsFetch',
  };
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) if (names[e.name]) record(stats[names[e.name]], e.duration);
  }).observe({ type: 'measure', buffered: true });
  // Every 2-D plot draw and 3-D render is timed here, by wrapping them: the
  // page itself does no work for it on every frame.
  const timed = (fn, into) => function (...args) {
    const t0 = performance.now();
    const r = fn.apply(this, args);
    record(into, performance.now() - t0);
    return r;
  };
  const plotProto = Object.getPrototypeOf(studio.latent);
  plotProto.draw = timed(plotProto.draw, stats.plotDraw);
  const renderer = studio.viewer.renderer;
  renderer.render = timed(renderer.render, stats.render);

  // Layout queries (getBoundingClientRect) counted, to show a hover move
  // does not do one per training point (issue 27 item 13).
  const gbcr = Element.prototype.getBoundingClientRect;
  let layoutCalls = 0;
  Element.prototype.getBoundingClientRect = function () {
    layoutCalls++;
    return gbcr.call(this);
  };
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
    // The floor shadow and the motion's trail in the 3-D view.
    viewerFloor: () => ({
      shadow: !!studio.viewer.shadow?.visible,
      shadowAt: studio.viewer.shadow ? [studio.viewer.shadow.position.x, studio.viewer.shadow.position.z] : null,
      trail: studio.viewer.trail ? studio.viewer.trail.geometry.attributes.position.count : 0,
      trailVisible: !!studio.viewer.trail?.visible,
    }),
    layoutCalls: () => layoutCalls,
    plotDrawMs: () => stats.plotDraw.slice(),
  };
})();
