// The three.js view: one BufferGeometry whose attributes are the typed arrays the loader
// made (positions, normals, colours, uv), and four looks over it: a field's colour map,
// plain grey, reflection lines (zebra stripes: the reflection of a set of parallel line
// lights, Tosun, Gingold, Reisman and Zorin 2007 — a kink in the stripes is a kink in the
// surface's normal, a corner in the stripes a jump in curvature), and a checkerboard
// textured through the `uv` field. The colour map can draw iso-lines, the level sets of
// the field (a geodesic distance's rings), the way the reflection lines are drawn: a
// fract() of the interpolated value, antialiased with fwidth. A second mesh can stand
// beside the first (a simplified mesh and its input). Renders on demand (on a camera move
// or a change), never in a loop.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const ZEBRA_VERTEX = /* glsl */ `
  varying vec3 vNormal;
  varying vec3 vView;
  void main() {
    vec4 mv = modelViewMatrix * vec4(position, 1.0);
    vView = -mv.xyz;
    vNormal = normalMatrix * normal;
    gl_Position = projectionMatrix * mv;
  }`;

// Stripes are a function of the reflected view ray's elevation (in view space, so the
// line lights stay put while the model turns): s = stripes * asin(r.y) / pi.
const ZEBRA_FRAGMENT = /* glsl */ `
  uniform float stripes;
  varying vec3 vNormal;
  varying vec3 vView;
  void main() {
    vec3 n = normalize(vNormal);
    if (!gl_FrontFacing) n = -n;
    vec3 v = normalize(vView);
    vec3 r = reflect(-v, n);
    float s = stripes * asin(clamp(r.y, -1.0, 1.0)) / 3.14159265;
    float d = abs(fract(s) - 0.5) * 2.0;            // 0 at a stripe's middle, 1 at its edge
    float w = clamp(fwidth(s) * 2.0, 0.0001, 0.5);  // antialiasing
    float c = smoothstep(0.5 - w, 0.5 + w, d);
    float shade = 0.55 + 0.45 * max(dot(n, v), 0.0);
    gl_FragColor = vec4(vec3(mix(0.06, 0.97, c) * shade), 1.0);
  }`;

// The colour map's material with iso-lines: the vertex attribute `iso` (the field scaled
// to the colour bar, 0..1) interpolated, and a dark line wherever iso * isoCount crosses an
// integer; isoCount 0 draws none.
function fieldMaterial(surface) {
  const m = new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.75, metalness: 0, ...surface });
  m.userData.isoCount = { value: 0 };
  m.onBeforeCompile = (shader) => {
    shader.uniforms.isoCount = m.userData.isoCount;
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', '#include <common>\nattribute float iso;\nvarying float vIso;')
      .replace('#include <begin_vertex>', '#include <begin_vertex>\nvIso = iso;');
    shader.fragmentShader = shader.fragmentShader
      .replace('#include <common>', '#include <common>\nuniform float isoCount;\nvarying float vIso;')
      .replace('#include <dithering_fragment>', `#include <dithering_fragment>
        if (isoCount > 0.0) {
          float s = vIso * isoCount;
          float d = abs(fract(s) - 0.5) * 2.0;             // 1 on a level set, 0 between
          float w = clamp(fwidth(s) * 1.5, 0.0001, 0.5);
          float line = smoothstep(1.0 - 2.0 * w, 1.0 - 0.5 * w, d);
          gl_FragColor.rgb = mix(gl_FragColor.rgb, vec3(0.04, 0.05, 0.08), 0.85 * line);
        }`);
  };
  return m;
}

function checkerTexture() {
  const size = 512, squares = 16;
  const c = document.createElement('canvas');
  c.width = c.height = size;
  const g = c.getContext('2d');
  const q = size / squares;
  for (let i = 0; i < squares; i++)
    for (let j = 0; j < squares; j++) {
      g.fillStyle = (i + j) % 2 ? '#f2f2f2' : '#d9534f';
      if ((i + j) % 2 === 0 && (i < squares / 2) !== (j < squares / 2)) g.fillStyle = '#3b6fb6';
      g.fillRect(i * q, j * q, q, q);
    }
  const t = new THREE.CanvasTexture(c);
  t.wrapS = t.wrapT = THREE.RepeatWrapping;
  t.colorSpace = THREE.SRGBColorSpace;
  t.anisotropy = 8;
  return t;
}

function softwareGl() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
    const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : '';
    if (gl) gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software/i.test(name);
  } catch {
    return false;
  }
}

export class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    // multisampling, except on a software rasterizer (SwiftShader, llvmpipe: headless
    // Chromium, machines without a GPU), where it doubles the cost of every frame
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !softwareGl() });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.setClearColor(0xf4f5f7);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.001, 1000);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.1));
    const key = new THREE.DirectionalLight(0xffffff, 1.5);
    key.position.set(0.5, 0.8, 1);
    this.camera.add(key);
    this.scene.add(this.camera);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('change', () => this.render());
    const surface = { side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 };
    this.materials = {
      field: fieldMaterial(surface),
      plain: new THREE.MeshStandardMaterial({ color: 0xb9c3d3, roughness: 0.6, metalness: 0, ...surface }),
      zebra: new THREE.ShaderMaterial({ uniforms: { stripes: { value: 14 } }, vertexShader: ZEBRA_VERTEX,
        fragmentShader: ZEBRA_FRAGMENT, ...surface }),
      checker: new THREE.MeshStandardMaterial({ map: checkerTexture(), roughness: 0.8, metalness: 0, ...surface }),
    };
    this.wireMaterial = new THREE.LineBasicMaterial({ color: 0x1a1f2b, transparent: true, opacity: 0.35 });
    this.mesh = null;
    this.wire = null;
    this.companion = null;   // {mesh, wire}: a second mesh beside the first
    this.mode = 'plain';
    new ResizeObserver(() => this.resize()).observe(canvas.parentElement);
    this.resize();
  }

  resize() {
    const el = this.canvas.parentElement;
    const w = el.clientWidth || 1, h = el.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  // Show a loaded mesh ({positions, index, normals, ...}); resets the view when asked.
  setMesh(m, resetView = true) {
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.mesh.geometry.dispose();
    }
    this.clearWire();
    this.setCompanion(null);
    const g = new THREE.BufferGeometry();
    g.setIndex(new THREE.BufferAttribute(m.index, 1));
    this.positions = { after: new THREE.BufferAttribute(m.positions, 3) };
    this.normals = { after: new THREE.BufferAttribute(m.normals, 3) };
    g.setAttribute('position', this.positions.after);
    g.setAttribute('normal', this.normals.after);
    this.colors = new THREE.BufferAttribute(new Float32Array(m.positions.length), 3);
    g.setAttribute('color', this.colors);
    this.iso = new THREE.BufferAttribute(new Float32Array(m.positions.length / 3), 1);
    g.setAttribute('iso', this.iso);
    g.computeBoundingSphere();
    this.sphere = g.boundingSphere.clone();
    this.geometry = g;
    this.mesh = new THREE.Mesh(g, this.materials[this.mode]);
    this.scene.add(this.mesh);
    this.shape = 'after';
    if (resetView) this.fit(this.sphere, false);
    this.render();
  }

  fit(sphere, flat) {
    const r = sphere.radius || 1;
    const d = (r / Math.sin(THREE.MathUtils.degToRad(this.camera.fov / 2))) * 1.05;
    const dir = flat ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(-0.6, 0.3, -1).normalize();
    this.camera.position.copy(sphere.center).addScaledVector(dir, d);
    this.camera.near = d / 100;
    this.camera.far = d * 100;
    this.camera.up.set(0, 1, 0);
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(sphere.center);
    this.controls.update();
  }

  setColors(bytes) {
    this.colors.array.set(bytes);
    this.colors.needsUpdate = true;
    this.render();
  }

  setMode(mode) {
    this.mode = mode;
    if (this.mesh) this.mesh.material = this.materials[mode];
    // the companion has none of the result's fields or uv: plain where the result is coloured
    if (this.companion) this.companion.mesh.material = this.materials[mode === 'zebra' ? 'zebra' : 'plain'];
    this.render();
  }

  // Iso-lines of the coloured field: t (Float32Array, per vertex, the value on the colour
  // bar's 0..1) and how many lines span the bar (0: none).
  setIsolines(t, count) {
    if (t) { this.iso.array.set(t); this.iso.needsUpdate = true; }
    this.materials.field.userData.isoCount.value = t ? count : 0;
    this.render();
  }

  // A second mesh ({positions, index, normals}) beside the first, to its left on the screen
  // as the view starts, their bounding spheres apart (null: none); the view fits both.
  setCompanion(m) {
    if (this.companion) {
      for (const o of [this.companion.mesh, this.companion.wire]) {
        if (!o) continue;
        this.scene.remove(o);
        o.geometry.dispose();
      }
      this.companion = null;
    }
    if (!m) return;
    const g = new THREE.BufferGeometry();
    g.setIndex(new THREE.BufferAttribute(m.index, 1));
    g.setAttribute('position', new THREE.BufferAttribute(m.positions, 3));
    g.setAttribute('normal', new THREE.BufferAttribute(m.normals, 3));
    g.computeBoundingSphere();
    this.fit(this.sphere, false);
    this.camera.updateMatrixWorld();
    const right = new THREE.Vector3().setFromMatrixColumn(this.camera.matrixWorld, 0);
    const mesh = new THREE.Mesh(g, this.materials[this.mode === 'zebra' ? 'zebra' : 'plain']);
    const apart = 1.05 * (this.sphere.radius + g.boundingSphere.radius);
    mesh.position.copy(this.sphere.center).addScaledVector(right, -apart).sub(g.boundingSphere.center);
    this.scene.add(mesh);
    this.companion = { mesh, wire: null };
    if (this.wire) this.companion.wire = this.wireOf(g, mesh.position);
    const both = this.sphere.clone().union(g.boundingSphere.clone().translate(mesh.position));
    this.fit(both, false);
    this.render();
  }

  // The index of the vertex nearest to where the ray through canvas pixel (x, y) first hits
  // the shown mesh, or -1.
  pick(x, y) {
    if (!this.mesh) return -1;
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObject(this.mesh, false)[0];
    if (!hit || !hit.face) return -1;
    const p = this.positions[this.shape];
    let best = -1, bd = Infinity;
    for (const v of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = new THREE.Vector3().fromBufferAttribute(p, v).distanceToSquared(hit.point);
      if (d < bd) { bd = d; best = v; }
    }
    return best;
  }

  setStripes(n) {
    this.materials.zebra.uniforms.stripes.value = n;
    this.render();
  }

  // uv: Float32Array (2 per vertex), normalized here to the unit square for the texture
  setUv(uv) {
    if (!uv) {
      this.uvFlat = null;
      if (this.geometry) this.geometry.deleteAttribute('uv');
      return;
    }
    let u0 = Infinity, u1 = -Infinity, v0 = Infinity, v1 = -Infinity;
    for (let i = 0; i < uv.length; i += 2) {
      u0 = Math.min(u0, uv[i]); u1 = Math.max(u1, uv[i]);
      v0 = Math.min(v0, uv[i + 1]); v1 = Math.max(v1, uv[i + 1]);
    }
    const s = 1 / (Math.max(u1 - u0, v1 - v0) || 1);
    const n = new Float32Array(uv.length);
    for (let i = 0; i < uv.length; i += 2) { n[i] = (uv[i] - u0) * s; n[i + 1] = (uv[i + 1] - v0) * s; }
    this.geometry.setAttribute('uv', new THREE.BufferAttribute(n, 2));
    // the flat layout: (u, v, 0) at the size of the model, facing +z
    const size = 2 * this.sphere.radius;
    const flat = new Float32Array((n.length / 2) * 3);
    const flatNormals = new Float32Array(flat.length);
    for (let i = 0, j = 0; i < n.length; i += 2, j += 3) {
      flat[j] = this.sphere.center.x + (n[i] - 0.5) * size;
      flat[j + 1] = this.sphere.center.y + (n[i + 1] - 0.5) * size;
      flat[j + 2] = this.sphere.center.z;
      flatNormals[j + 2] = 1;
    }
    this.positions.uv = new THREE.BufferAttribute(flat, 3);
    this.normals.uv = new THREE.BufferAttribute(flatNormals, 3);
  }

  // The shape before smoothing: positions - displacement, with its own normals.
  setBefore(positions, normals) {
    this.positions.before = new THREE.BufferAttribute(positions, 3);
    this.normals.before = new THREE.BufferAttribute(normals, 3);
  }

  // Which positions to show: 'after' (the result), 'before' (the input), 'uv' (the layout)
  setShape(shape) {
    if (!this.positions[shape]) shape = 'after';
    const flatChange = (shape === 'uv') !== (this.shape === 'uv');
    this.shape = shape;
    this.geometry.setAttribute('position', this.positions[shape]);
    this.geometry.setAttribute('normal', this.normals[shape]);
    if (this.wire) this.wire.geometry.setAttribute('position', this.positions[shape]);
    if (flatChange) this.fit(this.sphere, shape === 'uv');
    this.render();
  }

  clearWire() {
    for (const owner of [this, this.companion]) {
      if (!owner || !owner.wire) continue;
      this.scene.remove(owner.wire);
      owner.wire.geometry.dispose();
      owner.wire = null;
    }
  }

  // Wireframe of a geometry as line segments over its position buffer (the edge index, two
  // per triangle side, built once in a typed array), placed at `at`.
  wireOf(geometry, at) {
    const tri = geometry.index.array;
    const edges = new Uint32Array(tri.length * 2);
    for (let t = 0, e = 0; t < tri.length; t += 3) {
      const a = tri[t], b = tri[t + 1], c = tri[t + 2];
      edges[e++] = a; edges[e++] = b; edges[e++] = b; edges[e++] = c; edges[e++] = c; edges[e++] = a;
    }
    const g = new THREE.BufferGeometry();
    g.setIndex(new THREE.BufferAttribute(edges, 1));
    g.setAttribute('position', geometry.getAttribute('position'));
    g.boundingSphere = geometry.boundingSphere;
    const wire = new THREE.LineSegments(g, this.wireMaterial);
    if (at) wire.position.copy(at);
    this.scene.add(wire);
    return wire;
  }

  setWireframe(on) {
    if (!on) { this.clearWire(); this.render(); return; }
    if (!this.mesh || this.wire) return;
    this.wire = this.wireOf(this.geometry, null);
    if (this.companion) this.companion.wire = this.wireOf(this.companion.mesh.geometry, this.companion.mesh.position);
    this.render();
  }
}
