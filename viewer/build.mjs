// Bundles the replay page's script: viewer/src/main.js with three.js (and its OrbitControls)
// into one minified classic script, for view/ to embed in the fmpc binary.
// Usage: node build.mjs OUT.js   (run from anywhere; needs node_modules from `npm ci`)
import { build } from 'esbuild';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUT.js');
  process.exit(2);
}
await build({
  entryPoints: [path.join(here, 'src', 'main.js')],
  absWorkingDir: here,
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2020',
  legalComments: 'inline',  // three.js's MIT notice stays in the page
  outfile: out,
  logLevel: 'warning',
});
