// The client as an npm package: `npm pack` makes a tarball of meshd.mjs, its types and the
// README (nothing else); that tarball installs into an empty project with no network
// (--offline; its dependency draco3d is put in the project's node_modules first, copied from
// this checkout's install, as a registry would provide it), imports by its package name, and TypeScript (tsc, a devDependency) checks a program using it
// against meshd.d.ts, including a mistake it must reject.
import { test, before } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync, existsSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const pkg = path.resolve(here, '..');
const tmp = mkdtempSync(path.join(os.tmpdir(), 'meshd-npm-'));
process.on('exit', () => rmSync(tmp, { recursive: true, force: true }));
const npm = (args, cwd) => execFileSync('npm', args, { cwd, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });

let info = null;
const app = path.join(tmp, 'app');

before(() => {
  [info] = JSON.parse(npm(['pack', '--json', '--pack-destination', tmp], pkg));
  execFileSync('mkdir', ['-p', path.join(app, 'node_modules')]);
  writeFileSync(path.join(app, 'package.json'), JSON.stringify({ name: 'app', type: 'module', private: true }));
  execFileSync('cp', ['-r', path.join(pkg, 'node_modules', 'draco3d'), path.join(app, 'node_modules', 'draco3d')]);
  npm(['install', '--offline', '--no-audit', '--no-fund', path.join(tmp, info.filename)], app);
});

test('npm pack has the module, its types and the README, and installs offline', () => {
  const files = info.files.map((f) => f.path).sort();
  assert.deepEqual(files, ['README.md', 'meshd.d.mts', 'meshd.mjs', 'package.json']);
  const out = execFileSync('node', ['-e', "import('meshd-client').then((m) => console.log(typeof m.Client, typeof m.MeshdError))"],
    { cwd: app, encoding: 'utf8' });
  assert.equal(out.trim(), 'function function');
});

test('the types check a program that uses the client, and catch a wrong call', (t) => {
  const tsc = path.join(pkg, 'node_modules', '.bin', 'tsc');
  if (!existsSync(tsc)) return t.skip('typescript is not installed (npm ci in clients/js)');
  const dir = app; // the installed package, found by its name as a user's project finds it
  const good = `import { Client, MeshdError, type Mesh } from 'meshd-client';
const c = new Client('http://127.0.0.1:8080', { token: 't', retries: 2 });
async function run(): Promise<number> {
  const facts = await c.upload('v 0 0 0\\n');
  const job = await c.wait(await c.submit(facts, 'curvature', { method: 'cotan', fit_rings: 3 }), { timeout: 60 });
  const m = (await c.result(job)) as Mesh;
  try { await c.cancel(job); } catch (e) { if (e instanceof MeshdError) return e.status ?? 0; }
  return m.fields['mean_curvature'].data.length + m.vertexCount;
}
run();
`;
  const opts = ['--noEmit', '--strict', '--target', 'es2022', '--module', 'nodenext', '--moduleResolution', 'nodenext'];
  writeFileSync(path.join(dir, 'good.mts'), good);
  const ok = spawnSync(tsc, [...opts, path.join(dir, 'good.mts')], { encoding: 'utf8' });
  assert.equal(ok.status, 0, ok.stdout + ok.stderr);
  writeFileSync(path.join(dir, 'bad.mts'), good.replace("c.wait(", "c.wait(42, 'x', "));
  const bad = spawnSync(tsc, [...opts, path.join(dir, 'bad.mts')], { encoding: 'utf8' });
  assert.notEqual(bad.status, 0, 'a wrong call type-checks');
});
