// Bundles the studio into web/dist (embedded in the posemap binary at build time).
import { build } from 'esbuild';
import { mkdirSync, copyFileSync, existsSync } from 'node:fs';

mkdirSync('dist', { recursive: true });
if (existsSync('src/main.js')) {
  await build({
    entryPoints: ['src/main.js'],
    bundle: true,
    format: 'esm',
    minify: true,
    sourcemap: false,
    outfile: 'dist/app.js',
    logLevel: 'warning',
  });
}
for (const f of ['index.html', 'style.css']) {
  if (existsSync(`src/${f}`)) copyFileSync(`src/${f}`, `dist/${f}`);
}
