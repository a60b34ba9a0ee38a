// Bundle the viewer for the daemon to serve: `node build.mjs [OUTDIR]` writes index.html,
// style.css, app.js (three.js included), worker.js and their source maps into OUTDIR
// (default: the repository's build/web, beside build/meshd, where `meshd serve` looks;
// `make web` passes $(BUILD)/web). No CDN: every package comes from node_modules.
import { build } from 'esbuild';
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const out = resolve(process.argv[2] || join(here, '../../build/web'));
mkdirSync(out, { recursive: true });
await build({
  entryPoints: { app: join(here, 'src/main.js'), worker: join(here, 'src/worker.js') },
  outdir: out,
  bundle: true,
  format: 'iife',
  minify: true,
  sourcemap: true,
  target: ['es2020'],
  legalComments: 'linked',
  logLevel: 'warning',
});
for (const f of ['index.html', 'style.css']) copyFileSync(join(here, 'src', f), join(out, f));
console.log(`web: built ${out}`);
