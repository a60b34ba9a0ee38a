// End-to-end test of the web viewer in real headless Chromium (Debian's chromium, driven
// by playwright-core): a daemon on a free loopback port serves the built viewer; the test
// uploads spot.obj, runs curvature, waits for the render, checks the legend's range
// against the job's stats, looks at the pixels, tries the other views, an error from the
// daemon, smoothing with its before/after toggle, geodesic distance from a double-clicked
// vertex with its iso-lines, a simplified mesh beside its input, a pipeline of two steps
// (and a refused one), and saves the README's screenshot.
//
//   node test/viewer.test.mjs            (env: MESHD, WEB_DIR, MESH, SCREENSHOT, CHROMIUM)
//
// Prints one line per check and closes with "viewer: N passed, N failed"; when Chromium
// or the built viewer is missing it says so and counts one skip ("0 passed, 0 failed").
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, unlinkSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import http from 'node:http';
import { createServer } from 'node:net';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const repo = resolve(here, '../../..');
const MESHD = resolve(process.env.MESHD || join(repo, 'build/meshd'));
const WEB_DIR = resolve(process.env.WEB_DIR || join(dirname(MESHD), 'web'));
const MESH = resolve(process.env.MESH || join(repo, '../shared/meshes/spot.obj'));
const SCREENSHOT = process.env.SCREENSHOT === '' ? null
  : resolve(process.env.SCREENSHOT || join(repo, 'docs/img/viewer.png'));
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SHOTS = process.env.SHOTS_DIR;   // when set, screenshots of the other views go there too
const shot = async (page, name) => { if (SHOTS) await page.screenshot({ path: join(SHOTS, `viewer-${name}.png`) }); };

let passed = 0, failed = 0;
function check(name, ok, detail = '') {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}${!ok && detail ? `: ${detail}` : ''}`);
}
function finish() {
  console.log(`viewer: ${passed} passed, ${failed} failed`);
  process.exitCode = failed ? 1 : 0;
}

function skip(why) {
  console.log(`skip: ${why}`);
  console.log('viewer: 0 passed, 0 failed, 1 skipped');
  process.exit(0);
}

for (const [what, path] of [['meshd', MESHD], ['the built viewer (make web)', join(WEB_DIR, 'index.html')],
  ['chromium', CHROMIUM], ['the mesh', MESH]])
  if (!existsSync(path)) skip(`${what} not found at ${path}`);

let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch {
  skip('playwright-core is not installed (npm ci in clients/web)');
}

// An ASCII PLY grid n x n over a bump, with a vertex field uv (uv_0, uv_1) = (x, y).
function gridPly(n) {
  const v = [], f = [];
  for (let j = 0; j < n; j++)
    for (let i = 0; i < n; i++) {
      const x = i / (n - 1), y = j / (n - 1);
      v.push(`${x} ${y} ${0.3 * Math.exp(-8 * ((x - 0.5) ** 2 + (y - 0.5) ** 2))} ${x} ${y}`);
    }
  for (let j = 0; j + 1 < n; j++)
    for (let i = 0; i + 1 < n; i++) {
      const a = j * n + i;
      f.push(`3 ${a} ${a + 1} ${a + n + 1}`, `3 ${a} ${a + n + 1} ${a + n}`);
    }
  return ['ply', 'format ascii 1.0', `element vertex ${v.length}`, 'property double x', 'property double y',
    'property double z', 'property float uv_0', 'property float uv_1', `element face ${f.length}`,
    'property list uchar int vertex_indices', 'end_header', ...v, ...f, ''].join('\n');
}

const freePort = () => new Promise((res, rej) => {
  const s = createServer();
  s.once('error', rej);
  s.listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => res(p)); });
});

const port = await freePort();
const base = `http://127.0.0.1:${port}`;
const daemon = spawn(MESHD, ['serve', '--listen', `127.0.0.1:${port}`, '--workers', '2', '--web-dir', WEB_DIR],
  { stdio: ['ignore', 'ignore', 'pipe'] });
let daemonLog = '';
daemon.stderr.on('data', (d) => { daemonLog += d; });
let browser = null;

async function waitReady(url) {
  for (let i = 0; ; i++) {
    try { if ((await fetch(`${url}/v1/ready`)).ok) return; } catch { /* not up yet */ }
    if (i > 100) throw new Error(`the daemon at ${url} did not start:\n${daemonLog}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

// A reverse proxy serving the daemon at 127.0.0.1:target under prefix (the prefix is
// stripped; Host is passed through, as the daemon's origin check expects).
async function prefixProxy(prefix, target) {
  const server = http.createServer((req, res) => {
    if (!req.url.startsWith(`${prefix}/`)) { res.writeHead(404); res.end(); return; }
    const up = http.request({ host: '127.0.0.1', port: target, method: req.method,
      path: req.url.slice(prefix.length), headers: req.headers }, (ur) => {
      res.writeHead(ur.statusCode, ur.headers);
      ur.pipe(res);
    });
    up.on('error', () => { res.writeHead(502); res.end(); });
    req.pipe(up);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  return { server, base: `http://127.0.0.1:${server.address().port}` };
}

async function main() {
  await waitReady(base);
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
      '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update',
      '--disable-sync'],
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const consoleErrors = [];
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  // (the refused job below is a 400 the browser logs as a failed load: expected)
  page.on('console', (m) => {
    if (m.type() === 'error' && !/status of 400/.test(m.text())) consoleErrors.push(m.text());
  });
  const external = [];
  const paths = [];
  // (blob: URLs are the page's own memory: the picture and the downloads)
  page.on('request', (r) => {
    if (!r.url().startsWith(base) && !r.url().startsWith('blob:')) external.push(r.url());
    if (r.url().startsWith(base)) paths.push(new URL(r.url()).pathname);
  });

  const resp = await page.goto(`${base}/`);
  check('GET / serves the viewer', resp.status() === 200 && /text\/html/.test(resp.headers()['content-type']),
    `${resp.status()} ${resp.headers()['content-type']}`);
  await page.waitForFunction(() => document.getElementById('operation').options.length > 0, null, { timeout: 10000 });
  const ops = await page.$$eval('#operation option', (o) => o.map((x) => x.value));
  const table = await (await fetch(`${base}/v1/operations`)).json();
  check('the operation list is GET /v1/operations', JSON.stringify(ops) === JSON.stringify(table.operations.map((o) => o.name)),
    JSON.stringify(ops));
  await page.selectOption('#operation', 'curvature');
  const methods = await page.$$eval('#param-method option', (o) => o.map((x) => x.value));
  const curv = table.operations.find((o) => o.name === 'curvature');
  const want = curv.params.find((p) => p.name === 'method');
  check('the form is generated from the table (curvature method)', JSON.stringify(methods) === JSON.stringify(want.enum)
    && (await page.inputValue('#param-method')) === String(want.default), JSON.stringify(methods));
  const inputs = await page.$$eval('#params [name]', (e) => e.map((x) => x.name));
  check('one input per parameter', JSON.stringify(inputs) === JSON.stringify(curv.params.map((p) => p.name)), JSON.stringify(inputs));

  // upload
  const t0 = Date.now();
  await page.setInputFiles('#file', MESH);
  await page.waitForFunction(() => document.body.dataset.state === 'ready' || document.body.dataset.state === 'error',
    null, { timeout: 20000 });
  const facts = await page.textContent('#facts');
  check('upload shows the mesh facts', /2,930 vertices, 5,856 faces/.test(facts), facts);

  // curvature
  await page.selectOption('#param-method', 'cotan');
  await page.click('#run');
  await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state), null, { timeout: 30000 });
  const state = await page.evaluate(() => document.body.dataset.state);
  check('curvature runs and renders', state === 'rendered', `${state}: ${await page.textContent('#error')}`);
  const job = await page.evaluate(() => window.meshd.job);
  console.log(`     upload + curvature + render: ${Date.now() - t0} ms`);
  check('the job is followed through its event stream, not polled',
    paths.includes(`/v1/jobs/${job.id}/events`) && !paths.includes(`/v1/jobs/${job.id}`),
    JSON.stringify(paths.filter((x) => x.startsWith('/v1/jobs'))));
  const stats = job.result.stats;
  const legend = await page.evaluate(() => ({
    field: document.getElementById('legend').dataset.field,
    hidden: document.getElementById('legend').hidden,
    min: Number(document.getElementById('legend-data-min').dataset.value),
    max: Number(document.getElementById('legend-data-max').dataset.value),
    lo: document.getElementById('legend-lo').textContent,
    mid: document.getElementById('legend-mid').textContent,
  }));
  const near = (a, b) => Math.abs(a - b) <= 1e-5 * Math.max(1, Math.abs(b));
  check('the legend shows mean_curvature', legend.field === 'mean_curvature' && !legend.hidden, JSON.stringify(legend));
  check("the legend's range is the job's stats (mean_curvature_min/max)",
    near(legend.min, stats.mean_curvature_min) && near(legend.max, stats.mean_curvature_max),
    `legend [${legend.min}, ${legend.max}], stats [${stats.mean_curvature_min}, ${stats.mean_curvature_max}]`);
  check('a signed field gets the diverging map, centred on 0', legend.mid === '0' && legend.lo.startsWith('-'), JSON.stringify(legend));
  const statRow = await page.textContent('#stats td[data-key="gauss_bonnet_2pi_chi"]');
  check('the stats are shown', statRow !== null && statRow.startsWith('12.57'), statRow);

  // what is on the canvas: share of non-background pixels, and distinct colours
  const pixels = () => page.evaluate(() => {
    const { viewer } = window.meshd;
    viewer.render();
    const src = viewer.canvas;
    const c = document.createElement('canvas');
    c.width = 200; c.height = Math.round(200 * src.height / src.width);
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0, c.width, c.height);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let fg = 0, dark = 0, light = 0, red = 0, blue = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      const [r, gg, b] = [d[i], d[i + 1], d[i + 2]];
      if (Math.abs(r - 244) + Math.abs(gg - 245) + Math.abs(b - 247) < 6) continue;
      fg++;
      colours.add((r >> 3) << 10 | (gg >> 3) << 5 | (b >> 3));
      const l = (r + gg + b) / 3;
      if (l < 60) dark++;
      if (l > 200) light++;
      if (r > b + 40) red++;
      if (b > r + 40) blue++;
    }
    const n = d.length / 4;
    return { fg: fg / n, colours: colours.size, dark: dark / Math.max(fg, 1), light: light / Math.max(fg, 1),
      red: red / Math.max(fg, 1), blue: blue / Math.max(fg, 1) };
  });
  let px = await pixels();
  check('the mesh is drawn, in colours of both signs', px.fg > 0.05 && px.colours > 50 && px.red > 0.02 && px.blue > 0.003,
    JSON.stringify(px));
  if (SCREENSHOT) {
    mkdirSync(dirname(SCREENSHOT), { recursive: true });
    await page.screenshot({ path: SCREENSHOT });
    console.log(`     screenshot: ${SCREENSHOT}`);
  }

  await page.selectOption('#shading', 'zebra');
  px = await pixels();
  await shot(page, 'zebra');
  check('reflection lines: dark and light stripes', px.dark > 0.15 && px.light > 0.15, JSON.stringify(px));
  await page.check('#wireframe');
  px = await pixels();
  await shot(page, 'wire');
  check('wireframe draws', px.fg > 0.05, JSON.stringify(px));
  await page.uncheck('#wireframe');
  await page.selectOption('#shading', 'field');
  await page.selectOption('#range', 'full');
  const full = await page.evaluate(() => [document.getElementById('legend-lo').textContent, document.getElementById('legend-hi').textContent]);
  const maxAbs = Math.max(-stats.mean_curvature_min, stats.mean_curvature_max);
  check('full range: the bar spans ±max|H|', Math.abs(Number(full[1]) - maxAbs) < 0.01 * maxAbs
    && Math.abs(Number(full[0]) + maxAbs) < 0.01 * maxAbs, `${JSON.stringify(full)} vs ${maxAbs}`);

  // the daemon's errors reach the person
  await page.fill('#param-fit_rings', '9');
  await page.click('#run');
  await page.waitForSelector('#error:not([hidden])', { timeout: 10000 });
  const err = await page.textContent('#error');
  check("the daemon's error is shown", /fit_rings/.test(err) && /out of range/.test(err), err);
  await page.click('#error-close');

  // smoothing: before/after
  await page.selectOption('#operation', 'smooth');
  await page.fill('#param-iterations', '3');
  await page.click('#run');
  await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state)
    && window.meshd.job && window.meshd.job.operation === 'smooth', null, { timeout: 30000 });
  const field = await page.evaluate(() => document.getElementById('legend').dataset.field);
  const beforeShown = await page.isVisible('#before-toggle');
  check('smooth: displacement shown, before/after toggle offered', field === 'displacement' && beforeShown, `${field} ${beforeShown}`);
  const shapes = await page.evaluate(() => {
    const v = window.meshd.viewer;
    const a = v.geometry.attributes.position.array[0];
    document.getElementById('before').click();
    const b = v.geometry.attributes.position.array[0];
    document.getElementById('before').click();
    return { a, b, input: window.meshd.state.mesh.positions[0] - window.meshd.state.mesh.fields.find((f) => f.name === 'displacement').data[0] };
  });
  await shot(page, 'smooth');
  check('before: the positions are the input again', shapes.a !== shapes.b && Math.abs(shapes.b - shapes.input) < 1e-6,
    JSON.stringify(shapes));
  const dl = await page.$$eval('#downloads button', (b) => b.map((x) => x.dataset.format));
  check('a download button per format', ['obj', 'ply', 'json', 'drc', 'glb', 'glb-draco'].every((f) => dl.includes(f)), JSON.stringify(dl));
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 10000 }),
    page.click('#downloads button[data-format=ply]')]);
  check('download PLY', /\.ply$/.test(download.suggestedFilename()), download.suggestedFilename());
  const [glb] = await Promise.all([page.waitForEvent('download', { timeout: 10000 }),
    page.click('#downloads button[data-format=glb]')]);
  const glbPath = await glb.path();
  const glbHead = glbPath ? readFileSync(glbPath).subarray(0, 4).toString('latin1') : '';
  check('download GLB (glTF 2.0 binary)', /\.glb$/.test(glb.suggestedFilename()) && glbHead === 'glTF',
    `${glb.suggestedFilename()} ${JSON.stringify(glbHead)}`);
  const [glbDraco] = await Promise.all([page.waitForEvent('download', { timeout: 10000 }),
    page.click('#downloads button[data-format=glb-draco]')]);
  const dracoPath = await glbDraco.path();
  const dracoJson = dracoPath ? readFileSync(dracoPath).subarray(20, 2000).toString('latin1') : '';
  check('download GLB with Draco (KHR_draco_mesh_compression)', /-draco\.glb$/.test(glbDraco.suggestedFilename())
    && dracoJson.includes('"extensionsRequired":["KHR_draco_mesh_compression"]'), glbDraco.suggestedFilename());

  // remesh: its importance map is shown as the job's picture
  await page.selectOption('#operation', 'remesh');
  await page.fill('#param-target_vertices', '1000');
  await page.click('#run');
  await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state)
    && window.meshd.job && window.meshd.job.operation === 'remesh', null, { timeout: 60000 }).catch(() => {});
  await page.waitForFunction(() => { const i = document.getElementById('picture'); return i.complete && i.naturalWidth > 0; },
    null, { timeout: 10000 }).catch(() => {});
  const pic = await page.evaluate(() => ({ hidden: document.getElementById('picture-panel').hidden,
    w: document.getElementById('picture').naturalWidth, name: document.getElementById('picture-name').textContent }));
  check('remesh: the importance map is shown', !pic.hidden && pic.w > 0 && /importance/i.test(pic.name), JSON.stringify(pic));

  // parameterize (when the daemon has it): the uv field gets the checkerboard and the layout
  if (table.operations.some((o) => o.name === 'parameterize')) {
    await page.selectOption('#operation', 'parameterize');
    await page.click('#run');
    await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state)
      && window.meshd.job && window.meshd.job.operation === 'parameterize', null, { timeout: 60000 })
      .catch(() => {});
    const pv = await page.evaluate(() => ({ state: document.body.dataset.state, op: window.meshd.job && window.meshd.job.operation,
      shading: document.getElementById('shading').value, toggle: !document.getElementById('uv-toggle').hidden,
      fields: [...document.getElementById('field').options].map((o) => o.textContent) }));
    await shot(page, 'param');
    check('parameterize: checkerboard through uv, the layout toggle, the distortion fields',
      pv.state === 'rendered' && pv.op === 'parameterize' && pv.shading === 'checker' && pv.toggle
      && pv.fields.includes('angle_distortion'), `${JSON.stringify(pv)} ${await page.textContent('#error')}`);
    await page.check('#uvlayout');
    await shot(page, 'param-layout');
    await page.uncheck('#uvlayout');
  }

  // geodesic: a source picked by double-clicking the mesh, the distance with iso-lines
  if (table.operations.some((o) => o.name === 'geodesic')) {
    await page.selectOption('#operation', 'geodesic');
    const box = await page.locator('#canvas').boundingBox();
    await page.mouse.dblclick(box.x + box.width / 2, box.y + box.height / 2);
    const picked = await page.inputValue('#param-sources');
    check('geodesic: a double-click on the mesh picks a source vertex', /^\d+$/.test(picked), picked);
    if (!/^\d+$/.test(picked)) await page.fill('#param-sources', '0');
    await page.click('#run');
    await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state)
      && window.meshd.job && window.meshd.job.operation === 'geodesic', null, { timeout: 30000 }).catch(() => {});
    const gv = await page.evaluate(() => ({ state: document.body.dataset.state,
      field: document.getElementById('legend').dataset.field, iso: document.getElementById('isolines').checked,
      lines: window.meshd.viewer.materials.field.userData.isoCount.value,
      source: window.meshd.job && window.meshd.job.params.sources }));
    check('geodesic: distance shown with iso-lines', gv.state === 'rendered' && gv.field === 'distance' && gv.iso
      && gv.lines > 0 && gv.source && String(gv.source[0]) === (/^\d+$/.test(picked) ? picked : '0'),
      `${JSON.stringify(gv)} ${await page.textContent('#error')}`);
    const withLines = await pixels();
    await shot(page, 'geodesic');
    await page.uncheck('#isolines');
    const without = await pixels();
    check('iso-lines darken the colour map', withLines.dark > without.dark + 0.01, `${JSON.stringify(withLines)} vs ${JSON.stringify(without)}`);
  }

  // simplify: the result beside its input
  if (table.operations.some((o) => o.name === 'simplify')) {
    await page.selectOption('#operation', 'simplify');
    await page.click('#run');
    await page.waitForFunction(() => document.body.dataset.beside === 'shown'
      && window.meshd.job && window.meshd.job.operation === 'simplify', null, { timeout: 30000 }).catch(() => {});
    const sv = await page.evaluate(() => {
      const v = window.meshd.viewer;
      const c = v.companion && v.companion.mesh;
      const s = c && c.geometry.boundingSphere.clone().translate(c.position);
      return { state: document.body.dataset.state, beside: document.getElementById('beside').checked,
        result: v.geometry.index.count / 3, input: c ? c.geometry.index.count / 3 : 0,
        apart: c ? s.center.distanceTo(v.sphere.center) > s.radius + v.sphere.radius : false };
    });
    await page.check('#wireframe');
    await shot(page, 'simplify');
    await page.uncheck('#wireframe');
    check('simplify: the input stands beside the result, with ten times its faces',
      sv.beside && sv.input > 0 && Math.abs(sv.input / sv.result - 10) < 1 && sv.apart, JSON.stringify(sv));
    await page.uncheck('#beside');
    const gone = await page.evaluate(() => window.meshd.viewer.companion === null);
    check('unchecking "input beside" removes it', gone);
  }

  // a pipeline: "+ Step" queues smooth, Run adds curvature: one job smooth,curvature, each
  // step's stats, smooth's displacement kept (curvature leaves the mesh as it is)
  await page.selectOption('#operation', 'smooth');
  await page.click('#add-step');
  const listed = await page.$$eval('#steps li', (li) => li.map((x) => x.textContent));
  await page.selectOption('#operation', 'curvature');
  await page.click('#run');
  await page.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state)
    && window.meshd.job && window.meshd.job.operation === 'smooth,curvature', null, { timeout: 30000 }).catch(() => {});
  const pl = await page.evaluate(() => ({
    op: window.meshd.job && window.meshd.job.operation,
    headings: [...document.querySelectorAll('#stats th')].map((th) => th.textContent),
    fields: [...document.getElementById('field').options].map((o) => o.textContent),
    before: !document.getElementById('before-toggle').hidden,
  }));
  check('pipeline: smooth then curvature in one job, each step\'s stats, both steps\' fields',
    listed.length === 1 && /^smooth×$/.test(listed[0]) && pl.op === 'smooth,curvature'
    && pl.headings.join('|') === '1 · smooth|2 · curvature' && pl.fields.includes('mean_curvature')
    && pl.fields.includes('displacement |v|') && pl.before, `${JSON.stringify(listed)} ${JSON.stringify(pl)} ${await page.textContent('#error')}`);
  // a refused step is named; removing the step makes Run one operation again
  await page.selectOption('#operation', 'remesh');
  await page.fill('#param-target_vertices', '5');
  await page.click('#add-step');
  await page.click('#steps li:last-child button');
  const left = await page.$$eval('#steps li', (li) => li.length);
  await page.selectOption('#operation', 'remesh');
  await page.fill('#param-target_vertices', '5');
  await page.click('#add-step');
  await page.selectOption('#operation', 'curvature');
  await page.click('#run');
  await page.waitForFunction(() => !document.getElementById('error').hidden, null, { timeout: 10000 }).catch(() => {});
  const refusal = await page.textContent('#error');
  check('pipeline: a refused step is named (step 2 of 3)', left === 1 && /step 2 of 3 \(remesh\)/.test(refusal),
    `${left} ${refusal}`);
  await page.click('#error-close');
  while (await page.$('#steps li')) await page.click('#steps li:first-child button');
  check('pipeline: removing every step hides the list', await page.isHidden('#pipeline'));

  // a mesh with a field uv (dims 2), as parameterize makes: checkerboard and the flat layout
  const uvPly = join(tmpdir(), `meshd-viewer-uv-${process.pid}.ply`);
  writeFileSync(uvPly, gridPly(40));
  await page.setInputFiles('#file', uvPly);
  await page.waitForFunction(() => document.body.dataset.state === 'ready' && window.meshd.state.mesh.vertexCount === 1600,
    null, { timeout: 20000 });
  unlinkSync(uvPly);
  const uvView = await page.evaluate(() => ({ shading: document.getElementById('shading').value,
    toggle: !document.getElementById('uv-toggle').hidden }));
  check('a field uv (2 dims): checkerboard shading and the uv-layout toggle', uvView.shading === 'checker' && uvView.toggle,
    JSON.stringify(uvView));
  px = await pixels();
  check('the checkerboard is drawn (red, blue and light squares)', px.red > 0.05 && px.blue > 0.05 && px.red + px.blue < 0.8,
    JSON.stringify(px));
  await page.check('#uvlayout');
  const flat = await page.evaluate(() => {
    const a = window.meshd.viewer.geometry.attributes.position.array;
    let zmin = Infinity, zmax = -Infinity;
    for (let i = 2; i < a.length; i += 3) { zmin = Math.min(zmin, a[i]); zmax = Math.max(zmax, a[i]); }
    return { zmin, zmax };
  });
  await shot(page, 'uv');
  check('uv layout: the mesh is laid flat', flat.zmax - flat.zmin === 0, JSON.stringify(flat));
  await page.uncheck('#uvlayout');

  // a daemon with --token-file: the page loads (static files are open), says it needs the
  // token, and works once it is given
  const tokenFile = join(tmpdir(), `meshd-viewer-token-${process.pid}`);
  writeFileSync(tokenFile, 'viewer-test-token\n');
  const port2 = await freePort();
  const base2 = `http://127.0.0.1:${port2}`;
  const d2 = spawn(MESHD, ['serve', '--listen', `127.0.0.1:${port2}`, '--workers', '1', '--web-dir', WEB_DIR,
    '--token-file', tokenFile], { stdio: 'ignore' });
  try {
    await waitReady(base2);
    const p2 = await browser.newPage();
    p2.on('console', (m) => {   // the 401s are expected here
      if (m.type() === 'error' && !/status of 401/.test(m.text())) consoleErrors.push(m.text());
    });
    await p2.goto(`${base2}/`);
    await p2.waitForSelector('#error:not([hidden])', { timeout: 10000 });
    const msg = await p2.textContent('#error');
    check('with --token-file: the page says it needs the token', /401/.test(msg) && /token/i.test(msg), msg);
    await p2.fill('#token', 'viewer-test-token');
    await p2.press('#token', 'Enter');
    await p2.waitForFunction(() => document.getElementById('operation').options.length > 0, null, { timeout: 10000 });
    check('with the token: the operations load', true);
    await p2.close();
  } finally {
    d2.kill('SIGTERM');
    unlinkSync(tokenFile);
  }

  // behind a reverse proxy under a path prefix (https://host/meshd/ -> the daemon's /):
  // every request of the page goes through the prefix, and a mesh uploads and renders
  const proxy = await prefixProxy('/meshd', port);
  try {
    const p3 = await browser.newPage({ viewport: { width: 800, height: 600 } });
    const seen = [];
    p3.on('request', (r) => seen.push(new URL(r.url()).pathname));
    await p3.goto(`${proxy.base}/meshd/`);
    await p3.waitForFunction(() => document.getElementById('operation').options.length > 0, null, { timeout: 10000 });
    await p3.setInputFiles('#file', MESH);
    await p3.waitForFunction(() => ['ready', 'error'].includes(document.body.dataset.state), null, { timeout: 20000 });
    await p3.selectOption('#operation', 'curvature');
    await p3.click('#run');
    await p3.waitForFunction(() => ['rendered', 'error'].includes(document.body.dataset.state), null, { timeout: 30000 });
    const st = await p3.evaluate(() => document.body.dataset.state);
    const outside = seen.filter((p) => !p.startsWith('/meshd/'));
    check('behind a path-prefix proxy: upload, curvature and render, every request under the prefix',
      st === 'rendered' && outside.length === 0 && seen.some((p) => p.startsWith('/meshd/v1/jobs')),
      `${st} ${await p3.textContent('#error')} outside: ${outside.join(' ')}`);
    await p3.close();
  } finally {
    proxy.server.close();
  }

  check('no request left the daemon (no CDN)', external.length === 0, external.join(' '));
  check('no errors in the page console', consoleErrors.length === 0, consoleErrors.join(' | '));
}

try {
  await main();
} catch (e) {
  check('the test ran to its end', false, e.stack || String(e));
} finally {
  if (browser) await browser.close();
  daemon.kill('SIGTERM');
  finish();
}
