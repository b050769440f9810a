// The fhsim page: an XML editor with a line gutter, a fixture chooser, a Run button that
// runs the wasm simulator in a module worker, a uPlot chart, a statistics table and the
// input errors at their lines.
//
// Beside the chart, the 3-D view (view3d.js) draws the model's geometry at one recorded
// frame; the time slider, Play and the chart's cursor move that frame together.
//
// For tests the page exposes, after each run:
//   window.fhsimLast = { times, names, states }     (plain arrays; states row-major)
//   window.fhsimPlot = { x, series: { name: [...] } } (exactly the data handed to uPlot)
//   window.fhsimView = { frame(), setFrame(k), projectedBounds(), frames }  (the 3-D view)
//   document.body.dataset.status = 'running' | 'done' | 'error'  ('loading', 'idle' before)
import uPlot from './node_modules/uplot/dist/uPlot.esm.js';
import { View3D } from './view3d.js';

const $ = (sel) => document.querySelector(sel);
const fixtureSel = $('#fixture');
const editor = $('#editor');
const gutter = $('#gutter');
const runBtn = $('#run');
const stopBtn = $('#stop');
const statusEl = $('#status');
const errorsEl = $('#errors');
const statsBody = $('#stats tbody');
const plotEl = $('#plot');
const statesEl = $('#states');
const filterEl = $('#state-filter');
const outputEl = $('#output');
const playBtn = $('#play');
const frameEl = $('#frame');
const frameTimeEl = $('#frame-time');
const view = new View3D($('#view'), $('#legend'));

const DEFAULT_PLOTTED = 6; // how many states are plotted when nothing was chosen yet

let worker = null;
let workerReady = false;
let runId = 0;
let pendingLoad = Promise.resolve(); // the fixture fetch in flight, awaited by run()
let last = null; // { times, names, states, stats, info } of the last successful run
let selected = new Set(); // the state names ticked for plotting
let plot = null;

function setStatus(status, text) {
  document.body.dataset.status = status;
  statusEl.textContent = text ?? status;
}

// ---------------------------------------------------------------- editor and gutter

let gutterLines = 0;
let errorLines = new Map(); // line -> { line, col, message } of the first error there

function renderGutter() {
  const n = editor.value.split('\n').length;
  if (n !== gutterLines) {
    const frag = document.createDocumentFragment();
    for (let i = 1; i <= n; i++) {
      const d = document.createElement('div');
      d.textContent = i;
      d.dataset.line = i;
      frag.append(d);
    }
    gutter.replaceChildren(frag);
    gutterLines = n;
  }
  for (const d of gutter.children) {
    const e = errorLines.get(Number(d.dataset.line));
    d.classList.toggle('error', !!e);
    d.title = e ? e.message : '';
  }
  gutter.scrollTop = editor.scrollTop;
}

editor.addEventListener('input', renderGutter);
editor.addEventListener('scroll', () => { gutter.scrollTop = editor.scrollTop; });
editor.addEventListener('keydown', (ev) => {
  if (ev.key === 'Enter' && (ev.ctrlKey || ev.metaKey)) {
    ev.preventDefault();
    run();
  } else if (ev.key === 'Tab' && !ev.shiftKey && !ev.ctrlKey && !ev.altKey) {
    ev.preventDefault();
    editor.setRangeText('  ', editor.selectionStart, editor.selectionEnd, 'end');
    renderGutter();
  }
});
gutter.addEventListener('click', (ev) => {
  const e = errorLines.get(Number(ev.target.dataset?.line));
  if (e) goTo(e.line, e.col);
});

/** Puts the caret at 1-based line:col and scrolls the line into view. */
function goTo(line, col) {
  const lines = editor.value.split('\n');
  const l = Math.min(Math.max(line, 1), lines.length);
  let offset = 0;
  for (let i = 0; i < l - 1; i++) offset += lines[i].length + 1;
  offset += Math.min(Math.max((col || 1) - 1, 0), lines[l - 1].length);
  editor.focus();
  editor.setSelectionRange(offset, offset);
  const lh = parseFloat(getComputedStyle(editor).lineHeight) || 18;
  editor.scrollTop = Math.max(0, (l - 1) * lh - editor.clientHeight / 3);
  gutter.scrollTop = editor.scrollTop;
}

// ---------------------------------------------------------------- fixtures

async function loadFixture(path) {
  runBtn.disabled = true;
  const res = await fetch('/' + path, { cache: 'no-store' });
  if (!res.ok) throw new Error(`could not load ${path}: HTTP ${res.status}`);
  editor.value = await res.text();
  editor.scrollTop = 0;
  showErrors([]);
  renderGutter();
}

async function initFixtures() {
  const res = await fetch('fixtures.json', { cache: 'no-store' });
  const list = await res.json();
  for (const path of list) fixtureSel.append(new Option(path, path));
  fixtureSel.addEventListener('change', () => {
    pendingLoad = loadFixture(fixtureSel.value).catch(failLoad).finally(updateRunButton);
  });
  pendingLoad = loadFixture(list[0]).catch(failLoad).finally(updateRunButton);
  await pendingLoad;
}

function failLoad(e) {
  showErrors([{ message: e.message }]);
  setStatus('error');
}

// ---------------------------------------------------------------- worker

function updateRunButton() {
  const running = document.body.dataset.status === 'running';
  runBtn.disabled = !workerReady || running;
  stopBtn.disabled = !running;
}

function startWorker() {
  workerReady = false;
  worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
  worker.onmessage = ({ data }) => {
    if (data.type === 'ready') {
      workerReady = true;
      $('#version').textContent = data.version ? `v${data.version}` : '';
      if (document.body.dataset.status === 'loading') setStatus('idle', 'ready');
      updateRunButton();
    } else if (data.type === 'init-error') {
      showErrors([{ message: data.message }]);
      setStatus('error', 'wasm not loaded');
    } else if (data.id === runId) {
      finishRun(data);
    }
  };
  worker.onerror = (ev) => {
    // A module that fails to load (e.g. web/pkg/ not built) lands here, not in init-error.
    ev.preventDefault();
    showErrors([{ message: `worker failed: ${ev.message || 'could not load worker.js or web/pkg/ (run bash web/build.sh)'}` }]);
    setStatus('error', 'worker failed');
    updateRunButton();
  };
}

async function run() {
  if (!workerReady || document.body.dataset.status === 'running') return;
  setStatus('running', 'running…');
  updateRunButton();
  await pendingLoad; // a fixture chosen just before Run must be in the editor first
  showErrors([]);
  outputEl.classList.add('stale'); // the plot and table still show the previous run
  runId += 1;
  worker.postMessage({ id: runId, xml: editor.value, options: {} });
}

function stop() {
  if (document.body.dataset.status !== 'running') return;
  worker.terminate(); // simulate() is synchronous: terminating is the only way to stop it
  runId += 1;
  startWorker();
  showErrors([{ message: 'run stopped' }]);
  setStatus('error', 'stopped');
  updateRunButton();
}

function finishRun({ ok, result, error, elapsedMs }) {
  const ms = `${elapsedMs.toFixed(0)} ms`;
  if (ok) {
    last = result;
    const n = result.names.length;
    const rows = result.times.length;
    window.fhsimLast = {
      times: Array.from(result.times),
      names: result.names.slice(),
      states: Array.from(result.states),
    };
    showStats(result.stats, result.info, elapsedMs);
    // Keep the user's choice across runs where the names still exist.
    const keep = [...selected].filter((s) => result.names.includes(s));
    selected = new Set(keep.length ? keep : result.names.slice(0, DEFAULT_PLOTTED));
    renderStateList();
    drawPlot();
    pause();
    view.setModel(result);
    frameEl.max = String(Math.max(0, rows - 1));
    frameEl.disabled = playBtn.disabled = rows < 2;
    showFrame(0);
    outputEl.classList.remove('stale');
    setStatus('done', `done in ${ms}: ${rows} output times × ${n} columns (${result.info.n_states} states)`);
  } else {
    showErrors(errorItems(error));
    if (error.stats) showStats(error.stats, {}, elapsedMs);
    if (error.kind !== 'input' && error.kind !== 'solver') {
      // A trap (e.g. a Rust panic) may leave the wasm instance unusable: start afresh.
      worker.terminate();
      startWorker();
    }
    setStatus('error', `${error.kind === 'solver' ? 'solver failure' : 'error'} after ${ms}`);
  }
  updateRunButton();
}

// ---------------------------------------------------------------- errors

/** The error as a list of { line?, col?, message } items. */
function errorItems(error) {
  if (error.errors?.length) {
    return error.errors.map((e) => ({
      line: e.line,
      col: e.col,
      // Drop a "line:col: " prefix if the message carries one; it is shown from line/col.
      message: String(e.message).replace(/^\d+:\d+:\s*/, ''),
    }));
  }
  const items = [];
  for (const text of String(error.message).split('\n').filter(Boolean)) {
    const m = /^(\d+):(\d+):\s*(.*)$/.exec(text);
    items.push(m ? { line: Number(m[1]), col: Number(m[2]), message: m[3] } : { message: text });
  }
  if (error.kind === 'solver' && error.t !== undefined && items.length) {
    items[0].message = `at t = ${error.t}: ${items[0].message}`;
  }
  return items;
}

function showErrors(items) {
  errorLines = new Map();
  const lis = items.map((e) => {
    const li = document.createElement('li');
    if (e.line) {
      li.textContent = `${e.line}:${e.col ?? 1}: ${e.message}`;
      li.dataset.line = e.line;
      li.dataset.col = e.col ?? 1;
      li.className = 'at-line';
      li.tabIndex = 0;
      li.title = 'go to this line';
      li.addEventListener('click', () => goTo(e.line, e.col));
      li.addEventListener('keydown', (ev) => { if (ev.key === 'Enter') goTo(e.line, e.col); });
      if (!errorLines.has(e.line)) errorLines.set(e.line, e);
    } else {
      li.textContent = e.message;
    }
    return li;
  });
  errorsEl.replaceChildren(...lis);
  renderGutter();
}

// ---------------------------------------------------------------- statistics

function fmt(v) {
  if (Array.isArray(v)) {
    return v.length > 8 ? `${v.length} items: ${v.slice(0, 8).join(', ')}, …` : v.join(', ');
  }
  if (v && typeof v === 'object') return JSON.stringify(v);
  return String(v);
}

function showStats(stats, info, elapsedMs) {
  const rows = [];
  const section = (title, obj) => {
    rows.push(`<tr><th colspan="2">${title}</th></tr>`);
    for (const [k, v] of Object.entries(obj ?? {})) rows.push([k, fmt(v)]);
  };
  section('run', { wall_time_ms: elapsedMs.toFixed(1) });
  section('stats', stats);
  section('info', info);
  statsBody.replaceChildren(
    ...rows.map((r) => {
      const tr = document.createElement('tr');
      if (typeof r === 'string') tr.innerHTML = r;
      else {
        const [k, v] = r;
        tr.append(Object.assign(document.createElement('td'), { textContent: k }));
        tr.append(Object.assign(document.createElement('td'), { textContent: v }));
        tr.dataset.key = k;
      }
      return tr;
    }),
  );
}

// ---------------------------------------------------------------- state chooser and plot

function renderStateList() {
  const frag = document.createDocumentFragment();
  for (const name of last.names) {
    const label = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.value = name;
    box.checked = selected.has(name);
    label.append(box, ' ', name);
    frag.append(label);
  }
  statesEl.replaceChildren(frag);
  applyFilter();
}

function applyFilter() {
  const f = filterEl.value.trim().toLowerCase();
  for (const label of statesEl.children) {
    label.hidden = !!f && !label.textContent.toLowerCase().includes(f);
  }
}

statesEl.addEventListener('change', (ev) => {
  if (ev.target.type !== 'checkbox') return;
  if (ev.target.checked) selected.add(ev.target.value);
  else selected.delete(ev.target.value);
  drawPlot();
});
filterEl.addEventListener('input', applyFilter);
$('#states-none').addEventListener('click', () => {
  selected.clear();
  for (const box of statesEl.querySelectorAll('input')) box.checked = false;
  drawPlot();
});

const color = (i) => `hsl(${(i * 137.5) % 360} 65% 42%)`; // golden-angle hues stay apart

const PLOT_HEIGHT = 360; // fixed: the legend below the canvas grows with the series

function plotSize() {
  return { width: Math.max(300, plotEl.clientWidth), height: PLOT_HEIGHT };
}

// Tick labels: exponents for very large or small numbers (4e10 would not fit otherwise).
const tick = (v) => (v !== 0 && (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3) ? v.toExponential(1) : String(+v.toPrecision(6)));
const ticks = (u, splits) => splits.map((v) => (v == null ? '' : tick(v)));

function drawPlot() {
  plot?.destroy();
  plot = null;
  if (!last) return;
  const { times, names, states } = last;
  const n = names.length;
  const x = Array.from(times);
  // uPlot draws null as a gap; NaN or ±Inf would break its scales.
  const column = (j) => x.map((_, k) => {
    const v = states[k * n + j];
    return Number.isFinite(v) ? v : null;
  });
  const chosen = names.map((name, j) => [name, j]).filter(([name]) => selected.has(name));
  const series = {};
  for (const [name, j] of chosen) series[name] = column(j);
  window.fhsimPlot = { x, series };

  const opts = {
    ...plotSize(),
    scales: { x: { time: false } },
    axes: [{ values: ticks }, { values: ticks, size: 70 }],
    series: [
      { label: 't' },
      ...chosen.map(([name], i) => ({
        label: name,
        stroke: color(i),
        width: 1.5,
        points: { show: x.length <= 200 },
      })),
    ],
    legend: { live: true },
    // The chart's cursor picks the view's frame.
    hooks: { setCursor: [(u) => { if (!syncing && u.cursor.idx != null) showFrame(u.cursor.idx, 'chart'); }] },
  };
  plot = new uPlot(opts, [x, ...chosen.map(([name]) => series[name])], plotEl);
}

// Follow the page width (the height is fixed, so this cannot feed back on itself).
let plotWidth = 0;
new ResizeObserver(() => {
  if (plot && plotEl.clientWidth !== plotWidth) {
    plotWidth = plotEl.clientWidth;
    plot.setSize(plotSize());
  }
}).observe(plotEl);

// ---------------------------------------------------------------- frames: slider, play, cursor

let syncing = false; // set while the chart's cursor is moved from here
let playing = 0; // the requestAnimationFrame handle while playing

/** Show recorded frame `k` in the view, on the slider and (unless it came from there) on the chart. */
function showFrame(k, from) {
  if (!last) return;
  const n = last.times.length;
  const frame = Math.min(Math.max(k | 0, 0), n - 1);
  view.setFrame(frame);
  frameEl.value = String(frame);
  frameTimeEl.textContent = `t = ${+last.times[frame].toPrecision(6)} s`;
  if (plot && from !== 'chart') {
    syncing = true;
    plot.setCursor({ left: plot.valToPos(last.times[frame], 'x'), top: plot.over.clientHeight / 2 });
    syncing = false;
  }
}

function play() {
  if (!last || last.times.length < 2) return;
  playBtn.textContent = 'Pause';
  const step = () => {
    showFrame((view.frame + 1) % last.times.length);
    playing = requestAnimationFrame(step);
  };
  playing = requestAnimationFrame(step);
}

function pause() {
  cancelAnimationFrame(playing);
  playing = 0;
  playBtn.textContent = 'Play';
}

playBtn.addEventListener('click', () => (playing ? pause() : play()));
frameEl.addEventListener('input', () => showFrame(Number(frameEl.value)));

window.fhsimView = {
  frame: () => view.frame,
  setFrame: (k) => showFrame(k),
  projectedBounds: () => view.projectedBounds(),
  cursor: () => plot?.cursor.idx ?? null,
  get frames() { return last?.times.length ?? 0; },
};

// ---------------------------------------------------------------- start

runBtn.addEventListener('click', run);
stopBtn.addEventListener('click', stop);
startWorker();
initFixtures().catch(failLoad);
