// The wasm build (web/pkg-node, wasm-bindgen --target nodejs) against the native CLI:
// the same fixtures must give the same numbers to 1e-12 relative, the streaming form the
// same numbers as the batch form, and bad input an error at the right line:col.
//
// Needs: web/pkg-node/ (bash web/build.sh) and target/release/fhsim (cargo build --release).
// A missing one fails the test; nothing here is skipped.
import { test, before } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import {
  NATIVE, PKG_NODE, ROOT, badQuickstart, compareToCsv, fixture, requireFile, runNativeWithStats,
} from './helpers.mjs';

const FIXTURES = ['fixtures/quickstart.xml', 'fixtures/bdf/robertson.xml'];

let wasm;
before(() => {
  requireFile(PKG_NODE, 'build the wasm packages first: bash web/build.sh');
  requireFile(NATIVE, 'build the native CLI first: cargo build --release');
  wasm = createRequire(import.meta.url)(PKG_NODE);
  assert.equal(typeof wasm.simulate, 'function', 'pkg-node exports simulate');
  assert.equal(typeof wasm.simulateStreaming, 'function', 'pkg-node exports simulateStreaming');
});

/** Row k, column `name` of a simulate() result. */
const getter = (r) => {
  const col = new Map(r.names.map((n, j) => [n, j]));
  return (k, name) => r.states[k * r.names.length + col.get(name)];
};

function checkShape(r, label) {
  assert.ok(r.times instanceof Float64Array, `${label}: times is a Float64Array`);
  assert.ok(r.states instanceof Float64Array, `${label}: states is a Float64Array`);
  assert.ok(Array.isArray(r.names), `${label}: names is an array`);
  assert.equal(r.states.length, r.times.length * r.names.length, `${label}: states is times × names`);
  for (let k = 1; k < r.times.length; k++) assert.ok(r.times[k] > r.times[k - 1], `${label}: times increase`);
  assert.equal(r.stats.status, 'ok', `${label}: stats.status`);
  assert.ok(r.stats.steps > 0, `${label}: stats.steps > 0`);
  assert.equal(typeof r.info.method, 'string', `${label}: info.method`);
}

for (const rel of FIXTURES) {
  test(`${rel}: simulate matches the native CLI's CSV to 1e-12`, () => {
    const xml = fixture(rel);
    const r = wasm.simulate(xml);
    checkShape(r, rel);
    assert.equal(r.info.n_states, r.names.length, 'all states are output without options.states');

    const { csvs, stats } = runNativeWithStats(rel);
    // The same run: every counter the native statistics report.
    for (const key of ['steps', 'rhs_evals', 'jac_evals', 'newton_iters', 'err_test_fails', 'lin_iters']) {
      assert.equal(r.stats[key], stats[key], `${rel}: stats.${key} against the native run's`);
    }
    assert.ok(Object.keys(csvs).length > 0, `${rel}: the native run wrote no CSV`);
    const csvTimes = new Set();
    for (const [file, csv] of Object.entries(csvs)) {
      assert.ok(csv.rows.length > 0, `${file} has rows`);
      compareToCsv(csv, r.times, r.names, getter(r), `${rel} ${file}`);
      for (const row of csv.rows) csvTimes.add(row[0]);
    }
    // The output times are the union of the observers' times.
    assert.equal(r.times.length, csvTimes.size, `${rel}: output times are the observers' times`);
  });

  test(`${rel}: options.states keeps the chosen columns with the same numbers`, () => {
    const xml = fixture(rel);
    const full = wasm.simulate(xml);
    const keep = full.names.filter((_, j) => j % 2 === 0).slice(0, 5);
    const part = wasm.simulate(xml, { states: keep });
    checkShape(part, `${rel} (filtered)`);
    assert.deepEqual([...part.names].sort(), [...keep].sort(), 'names are the kept ones');
    assert.deepEqual(Array.from(part.times), Array.from(full.times), 'same times');
    const gf = getter(full);
    const gp = getter(part);
    for (let k = 0; k < part.times.length; k++) {
      for (const name of keep) assert.equal(gp(k, name), gf(k, name), `${name} at row ${k}`);
    }
  });

  test(`${rel}: simulateStreaming gives the same numbers as simulate`, () => {
    const xml = fixture(rel);
    const r = wasm.simulate(xml);
    const times = [];
    const rows = [];
    const out = wasm.simulateStreaming(xml, {}, (t, values) => {
      assert.equal(typeof t, 'number');
      assert.ok(values instanceof Float64Array, 'values is a Float64Array');
      times.push(t);
      rows.push(Float64Array.from(values)); // copy: the view may be reused
    });
    assert.deepEqual(Array.from(out.names), Array.from(r.names), 'same names');
    assert.equal(out.stats.status, 'ok');
    assert.equal(out.stats.steps, r.stats.steps, 'same number of steps');
    assert.deepEqual(times, Array.from(r.times), 'same output times');
    const n = r.names.length;
    rows.forEach((row, k) => {
      assert.equal(row.length, n, `row ${k} has ${n} values`);
      for (let j = 0; j < n; j++) {
        if (!Object.is(row[j], r.states[k * n + j])) {
          assert.fail(`row ${k} ${r.names[j]}: streaming ${row[j]} vs batch ${r.states[k * n + j]}`);
        }
      }
    });
  });
}

test('a file without observers gives 101 times from TStart to TEnd', () => {
  const xml = fixture('fixtures/topology/cable.xml');
  assert.ok(!xml.includes('<Observer'), 'cable.xml still has no observer');
  const r = wasm.simulate(xml);
  checkShape(r, 'cable.xml');
  assert.equal(r.times.length, 101);
  assert.equal(r.times[0], 0);
  assert.equal(r.times[100], 1);
});

test('a misspelt SimObject throws kind "input" at its line:col', () => {
  const bad = badQuickstart();

  // The native CLI names the same position (this pins down what "col" means).
  const dir = mkdtempSync(join(tmpdir(), 'fhsim-bad-'));
  let nativeErr = '';
  try {
    writeFileSync(join(dir, 'bad.xml'), bad.xml);
    execFileSync(NATIVE, ['run', join(dir, 'bad.xml'), '-o', join(dir, 'out'), '--quiet'], { stdio: 'pipe' });
    assert.fail('the native CLI accepted the bad file');
  } catch (e) {
    nativeErr = String(e.stderr ?? e.message);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
  assert.ok(
    nativeErr.includes(`:${bad.line}:${bad.col}: ${bad.message}`),
    `native error names ${bad.line}:${bad.col}: ${nativeErr}`,
  );

  let err;
  try {
    wasm.simulate(bad.xml);
  } catch (e) {
    err = e;
  }
  assert.ok(err instanceof Error, 'simulate threw an Error');
  assert.equal(err.kind, 'input', 'kind');
  assert.ok(err.message.includes(`${bad.line}:${bad.col}: ${bad.message}`), `message: ${err.message}`);
  assert.ok(Array.isArray(err.errors) && err.errors.length >= 1, 'errors is a non-empty array');
  assert.equal(err.errors[0].line, bad.line, 'errors[0].line');
  assert.equal(err.errors[0].col, bad.col, 'errors[0].col');
  assert.ok(err.errors[0].message.includes(bad.message), `errors[0].message: ${err.errors[0].message}`);

  // The streaming form reports the same error, before any output.
  let calls = 0;
  assert.throws(() => wasm.simulateStreaming(bad.xml, {}, () => calls++), (e) => e.kind === 'input'
    && e.errors?.[0]?.line === bad.line && e.errors?.[0]?.col === bad.col);
  assert.equal(calls, 0, 'no output for bad input');
});

test('fixtures/sea/line_in_jonswap.xml: one seed is one sea, to the last bit', () => {
  const rel = 'fixtures/sea/line_in_jonswap.xml';
  const r = wasm.simulate(fixture(rel));
  const get = getter(r);
  const { csvs } = runNativeWithStats(rel);
  const csv = Object.values(csvs)[0];
  // The probe's record to the last bit; the line's tension to 1e-9 (the linear algebra
  // rounds differently natively and in wasm, so the states agree to the tolerances' order).
  const j = csv.names.indexOf('Probe.Elevation[0]');
  const f = csv.names.indexOf('Line.ForceB[0]');
  assert.ok(j >= 0, 'the native CSV records the probe');
  let k = 0;
  let waves = 0;
  for (const row of csv.rows) {
    while (r.times[k] < row[0]) k++;
    assert.equal(get(k, 'Probe.Elevation[0]'), row[j + 1], `the elevation at t = ${row[0]}`);
    const tension = get(k, 'Line.ForceB[0]');
    assert.ok(Math.abs(tension - row[f + 1]) <= 1e-9 * Math.abs(row[f + 1]), `ForceB at t = ${row[0]}: ${tension}`);
    if (row[j + 1] !== 0) waves++;
  }
  assert.ok(waves > 10, 'the sea is not calm');
});

test('a run in parts through a checkpoint is the run in one go, to the bit', () => {
  const xml = fixture('fixtures/marine/moored_buoy.xml');
  const whole = wasm.simulate(xml);
  const first = wasm.simulate(xml, { until: 21.5 });
  assert.ok(first.checkpoint instanceof Uint8Array && first.checkpoint.length > 0, 'until returns a checkpoint');
  assert.equal(whole.checkpoint, undefined, 'no checkpoint without until');
  const second = wasm.simulate(xml, { resume: first.checkpoint });
  assert.deepStrictEqual([...first.times, ...second.times], Array.from(whole.times), 'the output times');
  assert.deepStrictEqual([...first.states, ...second.states], Array.from(whole.states), 'every value');
  for (const key of ['steps', 'rhs_evals', 'jac_evals', 'lin_setups', 'newton_iters', 'err_test_fails']) {
    assert.equal(second.stats[key], whole.stats[key], `stats.${key}`);
  }
  assert.throws(
    () => wasm.simulate(xml, { resume: first.checkpoint.slice(0, 100) }),
    (e) => e.kind === 'checkpoint' && /truncated/.test(e.message),
  );
  assert.throws(
    () => wasm.simulate(fixture('fixtures/quickstart.xml'), { resume: first.checkpoint }),
    (e) => e.kind === 'checkpoint' && /another model/.test(e.message),
  );
  assert.throws(() => wasm.simulate(xml, { until: 1e9 }), (e) => e.kind === 'options');
});

// Every marine fixture of the page's chooser: the geometry `simulate` returns is the native
// library's (`fhsim check --geometry`), and so are the column names its positions index.
const MARINE = JSON.parse(fixture('web/fixtures.json')).filter((p) => /^fixtures\/(marine|sea)\//.test(p));

test('the geometry of every marine fixture is the native library\'s', () => {
  assert.ok(MARINE.length >= 10, `${MARINE.length} marine fixtures in web/fixtures.json`);
  for (const rel of MARINE) {
    const native = JSON.parse(execFileSync(NATIVE, ['check', join(ROOT, rel), '--geometry'], { encoding: 'utf8' }));
    const xml = fixture(rel);
    const t0 = Number(/TStart="([^"]*)"/.exec(xml)?.[1] ?? 0);
    const r = wasm.simulate(xml, { until: t0 });
    assert.ok(r.geometry && r.geometry.shapes.length > 0, `${rel}: a geometry with shapes`);
    assert.deepStrictEqual(r.geometry, native.geometry, `${rel}: the geometry`);
    assert.deepStrictEqual(Array.from(r.names), native.names, `${rel}: the columns it indexes`);
    // The first row holds what the positions index: finite numbers.
    for (const shape of r.geometry.shapes) {
      const points = shape.nodes ?? [shape.position];
      for (const p of points) {
        for (const c of p) {
          const v = typeof c === 'number' ? r.states[c] : c.value;
          assert.ok(Number.isFinite(v), `${rel}: ${shape.object} at ${JSON.stringify(c)}`);
        }
      }
    }
    if (r.geometry.surface) {
      const n = r.geometry.surface.x.length * r.geometry.surface.y.length;
      assert.equal(r.surface.length, r.times.length * n, `${rel}: one surface per output time`);
    }
  }
});
