// Module worker: runs fhsim's wasm `simulate` off the main thread, so the page stays
// responsive during long runs (the page stops a run by terminating this worker).
//
// Messages in:  { id, xml, options }
// Messages out: { type: 'ready', version } once, then per run
//               { id, ok: true, result: { times, names, states, stats, info, geometry,
//                                         surface }, elapsedMs }
//               { id, ok: false, error: { message, kind, errors, t, stats }, elapsedMs }
import init, { simulate, version } from './pkg/fhsim_wasm.js';

// The package builds stats and info with JSON.parse, so they are plain objects already; a
// Map (what serde_wasm_bindgen would give) is turned into one too, so the page never cares.
function plain(v) {
  if (v instanceof Map) return Object.fromEntries([...v].map(([k, x]) => [k, plain(x)]));
  if (Array.isArray(v)) return v.map(plain);
  if (v && typeof v === 'object' && !ArrayBuffer.isView(v)) {
    return Object.fromEntries(Object.entries(v).map(([k, x]) => [k, plain(x)]));
  }
  return v;
}

// A Float64Array that owns its whole buffer (so transferring it detaches nothing else, such
// as the wasm memory); anything else is copied into one.
function owned(a) {
  if (a instanceof Float64Array && a.byteOffset === 0 && a.byteLength === a.buffer.byteLength) return a;
  return Float64Array.from(a);
}

// Error objects lose their extra properties (kind, errors, t, stats) when posted, so copy them.
function errorRecord(e) {
  if (!(e instanceof Error)) return { message: String(e), kind: 'internal' };
  return {
    message: e.message,
    kind: e.kind ?? 'internal',
    errors: e.errors ? plain(Array.from(e.errors)) : undefined,
    t: e.t,
    stats: e.stats ? plain(e.stats) : undefined,
  };
}

const ready = init().then(
  () => {
    self.postMessage({ type: 'ready', version: typeof version === 'function' ? version() : '' });
  },
  (e) => {
    self.postMessage({
      type: 'init-error',
      message: `could not load the wasm package web/pkg/ (build it with: bash web/build.sh): ${e.message ?? e}`,
    });
    throw e;
  },
);

self.onmessage = async ({ data: { id, xml, options } }) => {
  await ready;
  const t0 = performance.now();
  try {
    const r = simulate(xml, options ?? {});
    const result = {
      times: owned(r.times),
      names: Array.from(r.names),
      states: owned(r.states),
      stats: plain(r.stats),
      info: plain(r.info),
      geometry: r.geometry ? plain(r.geometry) : null,
      surface: r.surface ? owned(r.surface) : null,
    };
    // Transfer the big arrays instead of copying them.
    const transfer = [result.times.buffer, result.states.buffer];
    if (result.surface) transfer.push(result.surface.buffer);
    self.postMessage({ id, ok: true, result, elapsedMs: performance.now() - t0 }, transfer);
  } catch (e) {
    self.postMessage({ id, ok: false, error: errorRecord(e), elapsedMs: performance.now() - t0 });
  }
};
