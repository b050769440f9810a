// The 3-D view of a run: the library's geometry (Simulation::geometry, returned by the wasm
// `simulate` as `result.geometry`) drawn with three.js, one recorded frame at a time.
//
// The model's frame is NED (x north, y east, z down); everything is drawn inside one group
// rotated +90° about x, which takes (x, y, z) to three.js's (x, −z, y): a proper rotation, so
// the sea surface is at the top, the seabed below it and depth grows downwards, as a marine
// engineer reads a mooring. Lines and nets are coloured by their bars' tension,
// EA (|Δx| / L − 1) when stretched, on one scale over the whole run (the legend, in N).
import * as THREE from 'three';
import { OrbitControls } from './node_modules/three/examples/jsm/controls/OrbitControls.js';

const BACKGROUND = 0xf4f6f8;

/** A coordinate of a shape (a column index, or { value }) in a row of the recorded values. */
const at = (c, row, base) => (typeof c === 'number' ? row[base + c] : c.value);

/** Blue (slack) to red (the run's largest tension), in 256 steps computed once. */
const PALETTE = (() => {
  const p = new Float32Array(3 * 256);
  const c = new THREE.Color();
  for (let i = 0; i < 256; i++) {
    c.setHSL((1 - i / 255) * 0.66, 0.85, 0.45);
    p.set([c.r, c.g, c.b], 3 * i);
  }
  return p;
})();

function tensionColor(f, out, k) {
  const i = 3 * Math.round(255 * Math.min(Math.max(f, 0), 1));
  out[k] = PALETTE[i];
  out[k + 1] = PALETTE[i + 1];
  out[k + 2] = PALETTE[i + 2];
}

function formatNewton(v) {
  if (v === 0) return '0 N';
  const units = [[1e6, 'MN'], [1e3, 'kN'], [1, 'N']];
  const [s, u] = units.find(([s]) => Math.abs(v) >= s) ?? [1, 'N'];
  return `${+(v / s).toPrecision(3)} ${u}`;
}

export class View3D {
  constructor(container, legend) {
    this.container = container;
    this.legend = legend;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.setClearColor(BACKGROUND);
    container.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.1, 1e6);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, 2, 1.5);
    this.scene.add(sun);
    this.world = new THREE.Group();
    this.world.rotation.x = Math.PI / 2; // NED → three.js
    this.scene.add(this.world);
    this.frame = 0;
    this.model = null;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  resize() {
    const w = Math.max(200, this.container.clientWidth);
    const h = Math.max(200, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  clear() {
    for (const child of [...this.world.children]) {
      this.world.remove(child);
      child.traverse?.((o) => {
        o.geometry?.dispose();
        o.material?.dispose();
      });
    }
    this.model = null;
  }

  /** Build the scene for a run: `result` = { times, names, states, geometry, surface }. */
  setModel(result) {
    this.clear();
    const g = result.geometry;
    if (!g) {
      this.render();
      return;
    }
    const width = result.names.length;
    const frames = result.times.length;
    const model = { result, width, frames, meshes: [], bodies: [], points: [], surface: null, maxTension: 0 };
    for (const shape of g.shapes) {
      if (shape.type === 'mesh') model.meshes.push(this.addMesh(shape));
      else if (shape.type === 'body') model.bodies.push(this.addBody(shape));
      else if (shape.type === 'point') model.points.push(this.addPoint(shape));
    }
    // One tension scale over the whole run.
    for (let k = 0; k < frames; k++) {
      for (const m of model.meshes) {
        this.meshPositions(m, result.states, k * width);
        for (const b of m.shape.bars) model.maxTension = Math.max(model.maxTension, this.tension(m, b));
      }
    }
    const [lo, hi] = g.bounds;
    const span = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1);
    const margin = Math.max(0.2 * span, 5);
    // The seabed under the sea surface's grid, or under the model and a margin.
    const grid = g.surface;
    const [x0, x1] = grid ? [grid.x[0], grid.x[grid.x.length - 1]] : [lo[0] - margin, hi[0] + margin];
    const [y0, y1] = grid ? [grid.y[0], grid.y[grid.y.length - 1]] : [lo[1] - margin, hi[1] + margin];
    const planeAt = (z, color, opacity) => {
      const geo = new THREE.PlaneGeometry(x1 - x0, y1 - y0);
      const mat = new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity, side: THREE.DoubleSide, depthWrite: opacity >= 1 });
      const plane = new THREE.Mesh(geo, mat);
      plane.position.set((x0 + x1) / 2, (y0 + y1) / 2, z);
      this.world.add(plane);
      return plane;
    };
    if (g.seabed != null) planeAt(g.seabed, 0xc9b48a, 1);
    if (g.surface && result.surface) {
      model.surface = this.addSurface(g.surface);
    } else {
      planeAt(0, 0x3a8fd0, 0.25);
    }
    this.model = model;
    this.fit(g.bounds, margin);
    this.showLegend();
    this.setFrame(0);
  }

  addMesh(shape) {
    const n = shape.bars.length;
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.BufferAttribute(new Float32Array(6 * n), 3));
    geo.setAttribute('color', new THREE.BufferAttribute(new Float32Array(6 * n), 3));
    const mat = new THREE.LineBasicMaterial({ vertexColors: true });
    const lines = new THREE.LineSegments(geo, mat);
    lines.frustumCulled = false;
    this.world.add(lines);
    return { shape, lines, xyz: new Float64Array(3 * shape.nodes.length) };
  }

  addBody(shape) {
    const s = shape.solid;
    let geo;
    if (s.type === 'cylinder') {
      geo = new THREE.CylinderGeometry(s.radius, s.radius, s.height, 32);
      geo.rotateX(Math.PI / 2); // three.js's cylinder stands on y; the body's axis is z
    } else if (s.type === 'sphere') {
      geo = new THREE.SphereGeometry(s.radius, 24, 16);
    } else {
      geo = new THREE.BoxGeometry(...s.size);
    }
    geo.translate(...shape.centre);
    const mesh = new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color: 0xf2c230 }));
    const body = new THREE.Group();
    body.add(mesh);
    this.world.add(body);
    return { shape, body };
  }

  addPoint(shape) {
    const mesh = new THREE.Mesh(new THREE.SphereGeometry(shape.radius, 12, 8), new THREE.MeshLambertMaterial({ color: 0x444444 }));
    this.world.add(mesh);
    return { shape, mesh };
  }

  addSurface(grid) {
    const nx = grid.x.length;
    const ny = grid.y.length;
    const geo = new THREE.BufferGeometry();
    const pos = new Float32Array(3 * nx * ny);
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        pos[3 * (j * nx + i)] = grid.x[i];
        pos[3 * (j * nx + i) + 1] = grid.y[j];
      }
    }
    const index = [];
    for (let j = 0; j + 1 < ny; j++) {
      for (let i = 0; i + 1 < nx; i++) {
        const a = j * nx + i;
        index.push(a, a + 1, a + nx, a + 1, a + nx + 1, a + nx);
      }
    }
    geo.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    geo.setIndex(index);
    const mat = new THREE.MeshLambertMaterial({ color: 0x3a8fd0, transparent: true, opacity: 0.45, side: THREE.DoubleSide, depthWrite: false });
    const mesh = new THREE.Mesh(geo, mat);
    mesh.frustumCulled = false;
    this.world.add(mesh);
    return { mesh, n: nx * ny };
  }

  meshPositions(m, states, base) {
    const { nodes } = m.shape;
    for (let i = 0; i < nodes.length; i++) {
      for (let c = 0; c < 3; c++) m.xyz[3 * i + c] = at(nodes[i][c], states, base);
    }
  }

  tension(m, bar) {
    const a = 3 * bar.a;
    const b = 3 * bar.b;
    const dx = m.xyz[b] - m.xyz[a];
    const dy = m.xyz[b + 1] - m.xyz[a + 1];
    const dz = m.xyz[b + 2] - m.xyz[a + 2];
    const len = Math.sqrt(dx * dx + dy * dy + dz * dz);
    return Math.max(0, bar.ea * (len / bar.rest_length - 1));
  }

  /** Show recorded frame `k`. */
  setFrame(k) {
    const model = this.model;
    if (!model) return;
    this.frame = Math.min(Math.max(k | 0, 0), model.frames - 1);
    const { states, surface } = model.result;
    const base = this.frame * model.width;
    const scale = model.maxTension > 0 ? 1 / model.maxTension : 0;
    for (const m of model.meshes) {
      this.meshPositions(m, states, base);
      const pos = m.lines.geometry.attributes.position;
      const col = m.lines.geometry.attributes.color;
      const bars = m.shape.bars;
      for (let j = 0; j < bars.length; j++) {
        const bar = bars[j];
        for (let c = 0; c < 3; c++) {
          pos.array[6 * j + c] = m.xyz[3 * bar.a + c];
          pos.array[6 * j + 3 + c] = m.xyz[3 * bar.b + c];
        }
        const f = this.tension(m, bar) * scale;
        tensionColor(f, col.array, 6 * j);
        tensionColor(f, col.array, 6 * j + 3);
      }
      pos.needsUpdate = true;
      col.needsUpdate = true;
    }
    for (const { shape, body } of model.bodies) {
      const p = shape.position.map((c) => at(c, states, base));
      const [w, x, y, z] = shape.orientation.map((c) => at(c, states, base));
      body.position.set(...p);
      body.quaternion.set(x, y, z, w).normalize();
    }
    for (const { shape, mesh } of model.points) mesh.position.set(...shape.position.map((c) => at(c, states, base)));
    if (model.surface) {
      const pos = model.surface.mesh.geometry.attributes.position;
      const n = model.surface.n;
      // η is positive up; the surface is at z = −η in NED.
      for (let i = 0; i < n; i++) pos.array[3 * i + 2] = -surface[this.frame * n + i];
      pos.needsUpdate = true;
      model.surface.mesh.geometry.computeVertexNormals();
    }
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  fit(bounds, margin) {
    const [lo, hi] = bounds;
    const centre = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
    this.world.updateMatrixWorld(true);
    const target = centre.clone().applyMatrix4(this.world.matrixWorld);
    const radius = 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) + margin;
    const distance = radius / Math.sin((this.camera.fov * Math.PI) / 360);
    this.camera.position.copy(target).add(new THREE.Vector3(0.55, 0.45, 0.7).normalize().multiplyScalar(distance));
    this.camera.near = distance / 1000;
    this.camera.far = distance * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(target);
    this.controls.update();
  }

  /** The model's bounding box at the start, projected: [x0, y0, x1, y1] in canvas pixels. */
  projectedBounds() {
    const [lo, hi] = this.model?.result.geometry.bounds ?? [[0, 0, 0], [0, 0, 0]];
    const canvas = this.renderer.domElement;
    this.world.updateMatrixWorld(true);
    let box = [Infinity, Infinity, -Infinity, -Infinity];
    for (const x of [lo[0], hi[0]]) {
      for (const y of [lo[1], hi[1]]) {
        for (const z of [lo[2], hi[2]]) {
          const v = new THREE.Vector3(x, y, z).applyMatrix4(this.world.matrixWorld).project(this.camera);
          const px = ((v.x + 1) / 2) * canvas.width;
          const py = ((1 - v.y) / 2) * canvas.height;
          box = [Math.min(box[0], px), Math.min(box[1], py), Math.max(box[2], px), Math.max(box[3], py)];
        }
      }
    }
    return box.map((v, i) => Math.round(Math.min(Math.max(v, 0), i % 2 ? canvas.height : canvas.width)));
  }

  showLegend() {
    const max = this.model?.maxTension ?? 0;
    const has = this.model?.meshes.length > 0;
    this.legend.hidden = !has;
    if (!has) return;
    this.legend.innerHTML = '';
    const bar = document.createElement('div');
    bar.className = 'scale';
    const labels = document.createElement('div');
    labels.className = 'labels';
    labels.append(
      Object.assign(document.createElement('span'), { textContent: '0 N' }),
      Object.assign(document.createElement('span'), { textContent: formatNewton(max / 2) }),
      Object.assign(document.createElement('span'), { textContent: formatNewton(max) }),
    );
    this.legend.append(Object.assign(document.createElement('strong'), { textContent: 'tension' }), bar, labels);
  }
}
