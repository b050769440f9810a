// The page end to end in headless Chromium (Debian's, driven by playwright-core): run the
// quickstart, compare what was handed to uPlot with the native CLI's CSV to 1e-12 and the
// statistics shown with the native run's, then run a file with a misspelt SimObject and
// check the error is shown at its line:col. No test may leave an uncaught page error or a
// console error.
//
// Needs: web/pkg/ (bash web/build.sh), target/release/fhsim, node_modules (npm ci), and a
// Chromium at /usr/bin/chromium or $CHROMIUM. A missing one fails the test.
import { test, before, beforeEach, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { start } from '../serve.mjs';
import { NATIVE, PKG_WEB, badQuickstart, compareToCsv, requireFile, runNativeWithStats } from './helpers.mjs';

const TIMEOUT = 60_000;
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

let server;
let baseUrl;
let context;
let page;
let profile;
/** Uncaught page errors and console errors of the current test. */
const pageErrors = [];

before(async () => {
  requireFile(PKG_WEB, 'build the wasm packages first: bash web/build.sh');
  requireFile(NATIVE, 'build the native CLI first: cargo build --release');
  requireFile(CHROMIUM, 'install Chromium (apt-get install chromium) or set CHROMIUM');
  ({ server, url: baseUrl } = await start(0));
  profile = mkdtempSync(join(tmpdir(), 'fhsim-chromium-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    // No background traffic: the machine has no network, and these requests only fail slowly.
    args: [
      '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run', '--disable-quic',
      // WebGL (the 3-D view) on the CPU: no GPU here.
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    ],
    timeout: TIMEOUT,
  });
  context.setDefaultTimeout(TIMEOUT);
  page = context.pages()[0] ?? (await context.newPage());
  page.on('console', (msg) => {
    if (msg.type() === 'error' || msg.type() === 'warning') console.log(`[page ${msg.type()}] ${msg.text()}`);
    if (msg.type() === 'error') pageErrors.push(`console error: ${msg.text()}`);
  });
  page.on('pageerror', (e) => {
    pageErrors.push(`uncaught: ${e.stack ?? e}`);
    console.log(`[page error] ${e.stack ?? e}`);
  });
  page.on('requestfailed', (r) => console.log(`[request failed] ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => { if (r.status() >= 400) console.log(`[HTTP ${r.status()}] ${r.url()}`); });
});

beforeEach(() => {
  pageErrors.length = 0;
});

function assertNoPageErrors() {
  assert.deepEqual(pageErrors, [], 'no uncaught page errors and no console errors');
}

/** The value the statistics table shows for `key` (its `data-key` row). */
async function shownStat(key) {
  return page.textContent(`#stats tr[data-key="${key}"] td:nth-child(2)`);
}

after(async () => {
  await context?.close();
  server?.close();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

/** Clicks Run and waits until the run has ended; returns the final status. */
async function runAndWait() {
  await page.click('#run'); // waits for the button to be enabled (worker loaded)
  await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.status), null, {
    timeout: TIMEOUT,
  });
  return page.evaluate(() => document.body.dataset.status);
}

test('quickstart: the plotted series equal the native CSV to 1e-12', { timeout: 3 * TIMEOUT }, async () => {
  await page.goto(`${baseUrl}web/index.html`);
  await page.selectOption('#fixture', 'fixtures/quickstart.xml');
  const status = await runAndWait();
  assert.equal(status, 'done', `status after Run; #errors: ${await page.textContent('#errors')}`);

  const native = runNativeWithStats('fixtures/quickstart.xml');
  const csv = native.csvs['positions.csv'];
  assert.ok(csv, 'the native run wrote positions.csv');

  // The default plot: a few states, each as long as the time axis.
  let plot = await page.evaluate(() => window.fhsimPlot);
  const defaults = Object.keys(plot.series);
  assert.ok(defaults.length > 0, 'some states are plotted by default');
  for (const name of defaults) assert.equal(plot.series[name].length, plot.x.length, `${name} length`);

  // Choose three of the CSV's columns and check what uPlot got.
  const chosen = [csv.names[0], csv.names[13], csv.names[csv.names.length - 1]];
  await page.click('#states-none');
  for (const name of chosen) await page.check(`#states input[value="${name}"]`);
  plot = await page.evaluate(() => window.fhsimPlot);
  assert.deepEqual(Object.keys(plot.series).sort(), [...chosen].sort(), 'plotted series are the ticked ones');
  const sub = { names: chosen, rows: csv.rows.map((r) => [r[0], ...chosen.map((n) => r[1 + csv.names.indexOf(n)])]) };
  compareToCsv(sub, plot.x, Object.keys(plot.series), (k, name) => plot.series[name][k], 'plot');
  assert.equal(plot.x.length, csv.rows.length, 'the plot has the observer times');

  // And the whole result the page kept.
  const last = await page.evaluate(() => window.fhsimLast);
  const col = new Map(last.names.map((n, j) => [n, j]));
  compareToCsv(csv, last.times, last.names, (k, n) => last.states[k * last.names.length + col.get(n)], 'fhsimLast');

  // The statistics shown are the native run's: FixedStep 0.01 over 10 s is 1,000 steps of
  // 0.01, and the right-hand-side, Newton and Jacobian counts are the same run's.
  assert.equal(native.stats.steps, 1000, 'the native run took 1,000 steps');
  for (const key of ['steps', 'rhs_evals', 'newton_iters', 'jac_evals']) {
    assert.equal(Number(await shownStat(key)), native.stats[key], `${key} shown against the native run's`);
  }
  assert.equal(Number(await shownStat('last_step')), 0.01, 'last_step shown: the FixedStep');
  assertNoPageErrors();
});

test('a misspelt SimObject is shown at its line:col', { timeout: 3 * TIMEOUT }, async () => {
  const bad = badQuickstart();
  await page.fill('#editor', bad.xml);
  const status = await runAndWait();
  assert.equal(status, 'error', 'status after Run');

  const errors = await page.textContent('#errors');
  assert.ok(errors.includes(`${bad.line}:${bad.col}: ${bad.message}`), `#errors shows ${bad.line}:${bad.col}: ${errors}`);
  const marked = await page.$$eval('#gutter > div.error', (ds) => ds.map((d) => Number(d.dataset.line)));
  assert.ok(marked.includes(bad.line), `the gutter marks line ${bad.line}: ${marked}`);

  // Clicking the message puts the caret at line:col.
  await page.click(`#errors li[data-line="${bad.line}"]`);
  const caret = await page.evaluate(() => document.getElementById('editor').selectionStart);
  const lines = bad.xml.split('\n');
  const offset = lines.slice(0, bad.line - 1).reduce((s, l) => s + l.length + 1, 0) + bad.col - 1;
  assert.equal(caret, offset, 'caret at the error');
  assertNoPageErrors();
});

/** Pixels of the 3-D canvas inside `box` [x0, y0, x1, y1] that differ from the background, and a
 * checksum of the box's pixels (to tell two frames apart). */
async function viewPixels(box) {
  return page.evaluate(([x0, y0, x1, y1]) => {
    const gl = document.querySelector('#view canvas');
    const c = Object.assign(document.createElement('canvas'), { width: gl.width, height: gl.height });
    const ctx = c.getContext('2d');
    ctx.drawImage(gl, 0, 0);
    const w = Math.max(1, x1 - x0);
    const h = Math.max(1, y1 - y0);
    const d = ctx.getImageData(x0, y0, w, h).data;
    let differ = 0;
    let sum = 0;
    for (let i = 0; i < d.length; i += 4) {
      // The background is #f4f6f8.
      if (Math.abs(d[i] - 0xf4) + Math.abs(d[i + 1] - 0xf6) + Math.abs(d[i + 2] - 0xf8) > 24) differ++;
      sum = (sum * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) % 1000000007;
    }
    return { differ, area: w * h, sum };
  }, box);
}

test('the moored buoy in 3-D: drawn, the slider moves the frame and the chart cursor', { timeout: 3 * TIMEOUT }, async () => {
  await page.goto(`${baseUrl}web/index.html`);
  const options = await page.$$eval('#fixture option', (o) => o.map((x) => x.value));
  assert.equal(options[0], 'fixtures/marine/moored_buoy.xml', 'the marine fixtures come first');
  assert.ok(options.includes('fixtures/marine/net_cage.xml') && options.includes('fixtures/quickstart.xml'));
  await page.selectOption('#fixture', 'fixtures/marine/moored_buoy.xml');
  assert.equal(await runAndWait(), 'done', `#errors: ${await page.textContent('#errors')}`);
  const frames = await page.evaluate(() => window.fhsimView.frames);
  assert.equal(frames, 121, 'TOutput 0:0.5:60');
  const box = await page.evaluate(() => window.fhsimView.projectedBounds());
  assert.ok(box[2] - box[0] > 20 && box[3] - box[1] > 20, `the model projects onto the canvas: ${box}`);
  const first = await viewPixels(box);
  assert.ok(first.differ > 0.01 * first.area, `drawn: ${first.differ} of ${first.area} pixels differ from the background`);
  assert.ok(await page.isVisible('#legend'), 'the tension legend is shown');
  assert.match(await page.textContent('#legend'), /N/, 'the legend is in newtons');

  await page.locator('#frame').fill('100');
  assert.equal(await page.evaluate(() => window.fhsimView.frame()), 100, 'the slider picks the frame');
  assert.equal(await page.evaluate(() => window.fhsimView.cursor()), 100, 'the chart cursor follows');
  assert.match(await page.textContent('#frame-time'), /t = 50 s/);
  const later = await viewPixels(box);
  assert.notEqual(later.sum, first.sum, 'frame 100 is drawn differently from frame 0');

  await page.click('#play');
  await page.waitForFunction(() => window.fhsimView.frame() !== 100, null, { timeout: TIMEOUT });
  await page.click('#play');
  assert.equal(await page.textContent('#play'), 'Play', 'paused again');
  assertNoPageErrors();
});

for (const rel of ['fixtures/marine/mooring_line_1000.xml', 'fixtures/marine/net_cage.xml']) {
  test(`${rel}: the 3-D view plays at 30 frames per second or more`, { timeout: 10 * TIMEOUT }, async () => {
    await page.goto(`${baseUrl}web/index.html`);
    await page.selectOption('#fixture', rel);
    await page.click('#run');
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.status), null, {
      timeout: 9 * TIMEOUT,
    });
    assert.equal(await page.evaluate(() => document.body.dataset.status), 'done', await page.textContent('#errors'));
    // Each animation frame draws the next recorded frame, as Play does; timed over 3 s.
    const fps = await page.evaluate(() => new Promise((resolve) => {
      const view = window.fhsimView;
      let k = 0;
      let t0 = null;
      const step = (t) => {
        if (t0 === null) t0 = t;
        view.setFrame(k++ % view.frames);
        if (t - t0 < 3000) requestAnimationFrame(step);
        else resolve((k - 1) / ((t - t0) / 1000));
      };
      requestAnimationFrame(step);
    }));
    console.log(`${rel}: ${fps.toFixed(1)} frames per second`);
    assert.ok(fps >= 30, `${rel}: ${fps.toFixed(1)} frames per second, target 30`);
    assertNoPageErrors();
  });
}
