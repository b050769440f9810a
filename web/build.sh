#!/usr/bin/env bash
# Build the fhsim-wasm package twice: for the page and its worker (web/pkg, ES module) and
# for Node's tests (web/pkg-node, CommonJS). Needs the wasm-bindgen CLI of the version
# wasm/Cargo.toml pins (.ci/run installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p fhsim-wasm --target wasm32-unknown-unknown
wasm=target/wasm32-unknown-unknown/release/fhsim_wasm.wasm
wasm-bindgen --target web --out-dir web/pkg "$wasm"
wasm-bindgen --target nodejs --out-dir web/pkg-node "$wasm"
# web/package.json says "type": "module"; the nodejs target is CommonJS.
echo '{ "type": "commonjs" }' > web/pkg-node/package.json
