// walkview: walk a lit model live, as the paper's viewer does.
//
// The model is the .glb that mkgltf writes (walklib/display/gltf.py): per
// cell group, both hierarchy levels over one vertex pool, and per circuit
// a 16-bit colour on a square-root curve. The page gathers every group's
// vertices into one pool and every circuit's colours into one integer
// texture. When the dimmers change, a pass on the GPU combines the circuits
// with their levels (the paper's linear combination) into one colour per
// vertex, kept in a float texture that the vertex shader reads; the
// fragment shader tone-maps as render does: min(c 2^EV / W, 1) through the
// sRGB curve.
//
// Each frame draws only the potentially visible set of the cell holding
// the eye (found by descending the partition tree), in one draw call per
// level: an index buffer rewritten only when the eye changes cell, its
// polygons nearest the cell's centre first, so that less of what lies
// behind them is shaded. While the viewer moves,
// the coarse level is drawn straight to the canvas. Standing still, the
// page refines as render does (walklib/display/refine.py): the coarse and
// fine (radiosity patch) images are each drawn once and kept, the fine one
// blended in over 50 frames; then one jittered linear image of the fine
// level a frame (render's Halton offsets and Gaussian filter weights) is
// added into a float accumulator, up to 64 samples (anti-aliasing); then
// nothing is drawn until the view, the levels or the exposure change. A
// viewer path (/path.json, sampled by the server with render's own cameras
// and refinement schedule, samples included) plays frame by frame.
//
// In software WebGL (SwiftShader) a frame costs what its fragments cost:
// the sRGB curve is most of a fragment's shading and a texture read of a
// whole screen costs about half of a frame, so the moving frame is one pass
// with the curve in it, and the passes over whole screens come only while
// standing.
//
// window.walk is the page's interface for scripts and tests.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

const LEVELS = ["coarse", "fine"];
const BLEND_FRAMES = 50;
const AA_MAX = 64;          // anti-aliasing samples at most (render's --aa-max)
const ORDERS_KEPT = 64;     // drawing orders kept, the oldest dropped first
const EYE_HEIGHT_M = 1.6;   // eye above the floor
const RADIUS_M = 0.25;      // how close the eye comes to a wall
const STEP_M = 0.45;        // the highest step walked up
const FALL_M = 0.6;         // the deepest step walked down
const WALK_M_S = 1.4;
const LOOK_RAD_PX = 0.0025;
const TEXTURE_WIDTH = 4096;

const canvas = document.getElementById("view");
const mapCanvas = document.getElementById("map");
const hud = document.getElementById("hud");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
renderer.setPixelRatio(1);
renderer.setClearColor(0x000000, 1);
renderer.autoClear = false;

const state = {
  model: null, path: null, playing: false, frame: 0, pvs: true, frozen: false,
  fixedSize: null, exposure: 0, still: 0, eye: new THREE.Vector3(), yaw: 0, pitch: 0, floor: null,
  keys: new Set(), look: [0, 0], dragging: false, info: null, redraw: null, last: 0, frameMs: 0,
  mapKey: "", hudAt: -Infinity, hudDone: false,
};

// ---------------------------------------------------------------- shaders

// The sRGB curve, for linear x in [0, 1]: 12.92 x below 0.0031308, else a fit in
// x^(1/4), x^(1/2), x^(3/4) and x of 1.055 x^(1/2.4) - 0.055 that is off by at most
// 0.009 of an 8-bit level (two square roots instead of pow, which costs a software
// renderer more than all the rest of a fragment)
const SRGB = `
  vec3 srgb(vec3 x) {
    vec3 s = sqrt(x), t = sqrt(s);
    vec3 curve = 0.19613976 * t + 1.12267286 * s - 0.33549419 * t * s + 0.08132818 * x
      - 0.06461210;
    return mix(12.92 * x, curve, step(vec3(0.0031308), x));
  }`;

function combineMaterial(count, rows, circuits) {
  // One texel per vertex: the sum over circuits of weight_c (q_c / 65535)^2, drawn
  // again only when the levels change (the paper's linear combination, on the GPU)
  const k = Math.max(count, 1);
  return new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms: { circuits: { value: circuits }, weights: { value: new Float32Array(k) } },
    vertexShader: `
      precision highp float;
      in vec3 position;
      void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }`,
    fragmentShader: `
      precision highp float; precision highp int; precision highp usampler2D;
      uniform usampler2D circuits; uniform float weights[${k}];
      layout(location = 0) out vec4 outColour;
      void main() {
        ivec2 at = ivec2(gl_FragCoord.xy);
        vec3 sum = vec3(0.0);
        for (int c = 0; c < ${count}; c++) {
          if (weights[c] == 0.0) continue;
          vec3 q = vec3(texelFetch(circuits, at + ivec2(0, c * ${rows}), 0).rgb) / 65535.0;
          sum += weights[c] * q * q;
        }
        outColour = vec4(sum, 1.0);
      }`,
    depthTest: false, depthWrite: false,
  });
}

function sceneMaterial(uniforms, linear) {
  // Gouraud-shaded vertex colours, times the exposure's gain: tone-mapped as render does
  // (to the canvas), or linear (into a float target, for the refinements to combine)
  const width = uniforms.colours.value.image.width;
  return new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms,
    vertexShader: `
      precision highp float; precision highp int; precision highp sampler2D;
      uniform mat4 modelViewMatrix; uniform mat4 projectionMatrix;
      uniform sampler2D colours; uniform float gain;
      in vec3 position;
      out vec3 colour;
      void main() {
        colour = gain * texelFetch(colours, ivec2(gl_VertexID % ${width}, gl_VertexID / ${width}), 0).rgb;
        gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
      }`,
    fragmentShader: linear ? `
      precision highp float;
      in vec3 colour;
      layout(location = 0) out vec4 outColour;
      void main() { outColour = vec4(colour, 1.0); }` : `
      precision highp float;
      in vec3 colour;
      layout(location = 0) out vec4 outColour;
      ${SRGB}
      void main() { outColour = vec4(srgb(clamp(colour, 0.0, 1.0)), 1.0); }`,
    depthFunc: THREE.LessDepth,
    side: THREE.FrontSide,
  });
}

function flatMaterial(uniforms, fragment, blending = {}) {
  // A full-screen pass over kept images (texelFetch at the fragment's pixel)
  return new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    uniforms,
    vertexShader: `
      precision highp float;
      in vec3 position;
      void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }`,
    fragmentShader: `
      precision highp float; precision highp sampler2D;
      layout(location = 0) out vec4 outColour;
      ${SRGB}
      ${fragment}`,
    depthTest: false, depthWrite: false,
    ...blending,
  });
}

function refineMaterials() {
  // mix: the coarse and fine tone-mapped images blended (step 1 of the refinement, in
  // display values, so that a blended frame reads 8-bit images and needs no sRGB curve);
  // add: one jittered image into the accumulator with its filter weight (in alpha);
  // show: the accumulator's filtered mean, tone-mapped (step 3, anti-aliasing)
  const mix = flatMaterial({ coarse: { value: null }, fine: { value: null }, blend: { value: 0 } }, `
      uniform sampler2D coarse, fine; uniform float blend;
      void main() {
        ivec2 at = ivec2(gl_FragCoord.xy);
        outColour = vec4(mix(texelFetch(coarse, at, 0).rgb, texelFetch(fine, at, 0).rgb, blend), 1.0);
      }`);
  const add = flatMaterial({ image: { value: null }, weight: { value: 1 } }, `
      uniform sampler2D image; uniform float weight;
      void main() { outColour = vec4(weight * texelFetch(image, ivec2(gl_FragCoord.xy), 0).rgb, weight); }`,
  { blending: THREE.CustomBlending, blendSrc: THREE.OneFactor, blendDst: THREE.OneFactor,
    blendEquation: THREE.AddEquation, blendSrcAlpha: THREE.OneFactor, blendDstAlpha: THREE.OneFactor });
  const show = flatMaterial({ sum: { value: null } }, `
      uniform sampler2D sum;
      void main() {
        vec4 s = texelFetch(sum, ivec2(gl_FragCoord.xy), 0);
        outColour = vec4(srgb(clamp(s.rgb / s.a, 0.0, 1.0)), 1.0);
      }`);
  return { mix, add, show };
}

function fullScreen(material) {
  const scene = new THREE.Scene();
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), material);
  quad.frustumCulled = false;
  scene.add(quad);
  return scene;
}

// ---------------------------------------------------------------- the model

function copyColours(attribute, out, at) {
  // The raw 16-bit values of a circuit attribute (stride 4), into texel rows
  const interleaved = attribute.isInterleavedBufferAttribute;
  const src = interleaved ? attribute.data.array : attribute.array;
  const stride = interleaved ? attribute.data.stride : attribute.itemSize;
  const offset = interleaved ? attribute.offset : 0;
  for (let i = 0; i < attribute.count; i++) {
    for (let j = 0; j < 3; j++) out[at + 4 * i + j] = src[i * stride + offset + j];
  }
}

async function loadModel() {
  const data = await (await fetch("model.glb")).arrayBuffer();
  const gltf = await new GLTFLoader().parseAsync(data, "");
  const parser = gltf.parser, json = parser.json, ex = json.extras.walkthrough;
  const pool = (g) => json.meshes[g.meshes.coarse ?? g.meshes.fine].primitives[0].attributes;
  const starts = [];
  let total = 0;
  for (const g of ex.groups) { starts.push(total); total += json.accessors[pool(g).POSITION].count; }
  const count = ex.circuits.length;
  const width = Math.min(TEXTURE_WIDTH, renderer.capabilities.maxTextureSize);
  const rows = Math.max(1, Math.ceil(total / width));
  if (rows * Math.max(count, 1) > renderer.capabilities.maxTextureSize) {
    throw new Error(`${total} vertices x ${count} circuits do not fit one texture`);
  }
  const positions = new Float32Array(3 * total);
  const texels = new Uint16Array(width * rows * Math.max(count, 1) * 4);
  const circuitOf = new Map(ex.circuits.map((c, k) => [c.attribute, k]));
  const polygons = ex.polygons.ids.length;
  const triangles = {}, parts = {}, base = {};
  for (const level of LEVELS) {
    triangles[level] = { start: new Uint32Array(polygons), count: new Uint32Array(polygons) };
    parts[level] = [];
    base[level] = 0;
  }
  const colliders = [], solid = new THREE.MeshBasicMaterial({ side: THREE.DoubleSide });
  for (let gi = 0; gi < ex.groups.length; gi++) {
    const g = ex.groups[gi], attributes = pool(g), start = starts[gi];
    positions.set((await parser.getDependency("accessor", attributes.POSITION)).array, 3 * start);
    for (const [name, accessor] of Object.entries(attributes)) {
      if (!circuitOf.has(name)) continue;
      const attribute = await parser.getDependency("accessor", accessor);
      copyColours(attribute, texels, 4 * (circuitOf.get(name) * rows * width + start));
    }
    for (const level of LEVELS) {
      if (g.meshes[level] === undefined) continue;
      const mesh = json.meshes[g.meshes[level]];
      const index = (await parser.getDependency("accessor", mesh.primitives[0].indices)).array;
      const shifted = new Uint32Array(index.length);
      for (let i = 0; i < index.length; i++) shifted[i] = index[i] + start;
      parts[level].push(shifted);
      const { polygons: ids, triangle_offsets: offsets } = mesh.extras;
      ids.forEach((p, j) => {
        triangles[level].start[p] = base[level] + offsets[j];
        triangles[level].count[p] = offsets[j + 1] - offsets[j];
      });
      base[level] += index.length / 3;
    }
    if (g.meshes.coarse !== undefined) {
      // The coarse level, in model coordinates (outside the scene's y-up root), to walk against
      const geometry = (await parser.getDependency("mesh", g.meshes.coarse)).geometry;
      geometry.computeBoundingSphere();
      colliders.push(new THREE.Mesh(geometry, solid));
    }
  }
  const texture = new THREE.DataTexture(texels, width, rows * Math.max(count, 1),
    THREE.RGBAIntegerFormat, THREE.UnsignedShortType);
  texture.internalFormat = "RGBA16UI";
  texture.minFilter = texture.magFilter = THREE.NearestFilter;
  texture.generateMipmaps = false;
  texture.needsUpdate = true;
  const combined = new THREE.WebGLRenderTarget(width, rows, {
    type: THREE.FloatType, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
    depthBuffer: false,
  });
  const combine = combineMaterial(count, rows, texture);
  const uniforms = { colours: { value: combined.texture }, gain: { value: 1 } };
  const material = sceneMaterial(uniforms, false), linear = sceneMaterial(uniforms, true);
  const position = new THREE.BufferAttribute(positions, 3);
  const meshes = {}, scenes = {}, all = {};
  for (const level of LEVELS) {
    const merged = new Uint32Array(3 * base[level]);
    let at = 0;
    for (const part of parts[level]) { merged.set(part, at); at += part.length; }
    all[level] = merged;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", position);
    const index = new THREE.BufferAttribute(new Uint32Array(merged.length), 1);
    geometry.setIndex(index.setUsage(THREE.DynamicDrawUsage));
    meshes[level] = new THREE.Mesh(geometry, material);
    meshes[level].frustumCulled = false;
    scenes[level] = new THREE.Scene();
    scenes[level].add(meshes[level]);
  }
  // Each coarse polygon's box, for drawing a cell's PVS nearest first
  const boxes = new Float32Array(6 * polygons);
  {
    const { start, count } = triangles.coarse, index = all.coarse;
    for (let p = 0; p < polygons; p++) {
      const b = 6 * p;
      boxes.fill(Infinity, b, b + 3);
      boxes.fill(-Infinity, b + 3, b + 6);
      for (let i = 3 * start[p]; i < 3 * (start[p] + count[p]); i++) {
        const v = 3 * index[i];
        for (let a = 0; a < 3; a++) {
          boxes[b + a] = Math.min(boxes[b + a], positions[v + a]);
          boxes[b + 3 + a] = Math.max(boxes[b + 3 + a], positions[v + a]);
        }
      }
    }
  }
  const unit = 1 / ex.meters_per_unit;
  const [lo, hi] = ex.bounds;
  const diagonal = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
  return {
    ex, material, linear, passes: refineMaterials(), quad: fullScreen(material), combine, combined,
    combineScene: fullScreen(combine), recombine: true, version: 0, still: null, targets: null,
    meshes, scenes, triangles, all, colliders, unit, diagonal, boxes, orders: new Map(),
    pvs: ex.cells.map((c) => Uint32Array.from(c.pvs).sort()),
    everything: Uint32Array.from({ length: polygons }, (_, i) => i),
    shown: { coarse: undefined, fine: undefined }, shownCount: { coarse: 0, fine: 0 },
    levels: ex.circuits.map((c) => c.level),
  };
}

function locate(model, p) {
  // The cell holding world point p (ties on a plane go above), null outside the bounds.
  // A partition cut in the model's own axes has a frame (rows: its axes in world
  // coordinates): the point is turned into it, and the bounds are the cells' there.
  const { tree, offsets, frame } = model.ex.partition;
  let [lo, hi] = model.ex.bounds;
  if (frame) {
    p = frame.map((row) => row[0] * p[0] + row[1] * p[1] + row[2] * p[2]);
    const boxes = model.ex.cells.map((c) => c.box);
    lo = [0, 1, 2].map((i) => Math.min(...boxes.map((b) => b[0][i])));
    hi = [0, 1, 2].map((i) => Math.max(...boxes.map((b) => b[1][i])));
  }
  for (let i = 0; i < 3; i++) if (p[i] < lo[i] || p[i] > hi[i]) return null;
  let node = 0;
  while (tree[node][0] >= 0) {
    const [axis, below, above] = tree[node];
    node = p[axis] < offsets[node] ? below : above;
  }
  return tree[node][1];
}

function nearestFirst(model, drawn, cell, eye) {
  // The polygons of a cell's PVS (everything for drawn null) nearest first to the centre
  // of the eye's cell (to the eye outside every cell), so that less of what lies behind
  // them is shaded; kept per pair of cells
  const key = `${drawn} ${cell}`;
  if (model.orders.has(key)) return model.orders.get(key);
  const polygons = drawn === null ? model.everything : model.pvs[drawn];
  let centre = eye;
  if (cell !== null) {
    const [a, b] = model.ex.cells[cell].box;
    centre = [0, 1, 2].map((i) => (a[i] + b[i]) / 2);
    const frame = model.ex.partition.frame;   // the box is in the partition's frame
    if (frame) {
      const local = centre;
      centre = [0, 1, 2].map((i) => frame.reduce((sum, row, r) => sum + local[r] * row[i], 0));
    }
  }
  const boxes = model.boxes, distance = new Float64Array(polygons.length);
  polygons.forEach((p, j) => {
    let d = 0;
    for (let a = 0; a < 3; a++) {
      const lo = boxes[6 * p + a] - centre[a], hi = centre[a] - boxes[6 * p + 3 + a];
      if (lo > 0) d += lo * lo; else if (hi > 0) d += hi * hi;
    }
    distance[j] = d;
  });
  const order = Uint32Array.from(polygons.keys()).sort((i, j) => distance[i] - distance[j] || i - j);
  const result = order.map((j) => polygons[j]);
  if (model.orders.size >= ORDERS_KEPT) model.orders.delete(model.orders.keys().next().value);
  model.orders.set(key, result);
  return result;
}

function showCell(model, level, drawn, cell, eye) {
  // Draw the triangles of a cell's PVS (of everything for drawn null), polygon by
  // polygon, nearest first: one index buffer per level, rewritten when the eye changes
  // cell; the count
  const index = model.meshes[level].geometry.index, key = `${drawn} ${cell}`;
  if (model.shown[level] === key) return model.shownCount[level];
  const polygons = nearestFirst(model, drawn, cell, eye);
  const { start, count } = model.triangles[level], source = model.all[level], out = index.array;
  let at = 0;
  for (const p of polygons) {
    out.set(source.subarray(3 * start[p], 3 * (start[p] + count[p])), at);
    at += 3 * count[p];
  }
  index.clearUpdateRanges();
  index.addUpdateRange(0, at);
  index.needsUpdate = true;
  model.meshes[level].geometry.setDrawRange(0, at);
  model.shown[level] = key;
  model.shownCount[level] = at / 3;
  return at / 3;
}

function setWeights(model) {
  // New circuit levels: the vertex colours are combined again before the next frame
  const weights = model.combine.uniforms.weights.value;
  model.ex.circuits.forEach((c, k) => {
    const weight = Math.fround(model.levels[k] * c.scale);
    if (weights[k] !== weight) model.recombine = true;
    weights[k] = weight;
  });
  const gain = 2 ** state.exposure / model.ex.white;
  if (model.recombine || model.material.uniforms.gain.value !== gain) model.version++;
  model.material.uniforms.gain.value = gain;
}

// ---------------------------------------------------------------- drawing

const flatCamera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
const pathCamera = new THREE.PerspectiveCamera();
pathCamera.matrixAutoUpdate = false;
pathCamera.matrixWorldAutoUpdate = false;
const walkCamera = new THREE.PerspectiveCamera(60, 1, 1, 2);
walkCamera.up.set(0, 0, 1);

function radicalInverse(i, base) {
  let f = 1, x = 0;
  for (let k = i; k > 0; k = Math.floor(k / base)) { f /= base; x += f * (k % base); }
  return x;
}

function jitter(sample) {
  // Sample s's offset in pixels, as render's (refine.jitter): none for the first, then
  // point s of the Halton (2, 3) sequence, in [-0.5, 0.5)^2
  return sample === 0 ? [0, 0] : [radicalInverse(sample, 2) - 0.5, radicalInverse(sample, 3) - 0.5];
}

function filterWeight([x, y]) {
  // render's Gaussian pixel filter (sigma 0.5 pixels)
  return Math.exp(-(x * x + y * y) / 0.5);
}

const bufferSize = new THREE.Vector2();

function refineTargets(model) {
  // The images a stop keeps, at the canvas's size: the coarse and fine levels tone-mapped
  // (8 bits), one jittered linear sample, and the anti-aliasing sum (weight in alpha)
  const size = renderer.getDrawingBufferSize(bufferSize);
  const t = model.targets;
  if (t && t.width === size.x && t.height === size.y) return t;
  if (t) for (const k of ["coarse", "fine", "sample", "sum"]) t[k].dispose();
  const options = (type, depth) => ({ type, depthBuffer: depth, minFilter: THREE.NearestFilter,
    magFilter: THREE.NearestFilter, generateMipmaps: false });
  const sumType = renderer.extensions.has("EXT_float_blend") ? THREE.FloatType : THREE.HalfFloatType;
  model.targets = {
    width: size.x, height: size.y,
    coarse: new THREE.WebGLRenderTarget(size.x, size.y, options(THREE.UnsignedByteType, true)),
    fine: new THREE.WebGLRenderTarget(size.x, size.y, options(THREE.UnsignedByteType, true)),
    sample: new THREE.WebGLRenderTarget(size.x, size.y, options(THREE.HalfFloatType, true)),
    sum: new THREE.WebGLRenderTarget(size.x, size.y, options(sumType, false)),
  };
  model.still = null;
  return model.targets;
}

const jitterCamera = new THREE.PerspectiveCamera();
jitterCamera.matrixAutoUpdate = false;
jitterCamera.matrixWorldAutoUpdate = false;

function renderLevel(model, level, camera, target, offset = null) {
  // One level's image into target: tone-mapped, or linear with its projection moved by
  // offset pixels (the sample point moves by +offset, x right and y down, as in render's
  // rasteriser)
  const t = model.targets;
  let cam = camera;
  if (offset && (offset[0] !== 0 || offset[1] !== 0)) {
    const dx = -2 * offset[0] / t.width, dy = 2 * offset[1] / t.height;
    jitterCamera.matrixWorld.copy(camera.matrixWorld);
    jitterCamera.matrixWorldInverse.copy(camera.matrixWorldInverse);
    const p = jitterCamera.projectionMatrix.copy(camera.projectionMatrix).elements;
    for (let c = 0; c < 4; c++) { p[4 * c] += dx * p[4 * c + 3]; p[4 * c + 1] += dy * p[4 * c + 3]; }
    jitterCamera.projectionMatrixInverse.copy(jitterCamera.projectionMatrix).invert();
    cam = jitterCamera;
  }
  if (offset) model.meshes[level].material = model.linear;
  renderer.setRenderTarget(target);
  renderer.clear();
  renderer.render(model.scenes[level], cam);
  model.meshes[level].material = model.material;
}

function flatPass(model, material, target) {
  model.quad.children[0].material = material;
  renderer.setRenderTarget(target);
  renderer.render(model.quad, flatCamera);
}

function stillKey(model, camera, drawn) {
  // What a stop's images depend on: the camera, the circuit levels and exposure, the
  // cell drawn
  return `${camera.matrixWorldInverse.elements.join()} ${camera.projectionMatrix.elements.join()} ` +
    `${model.version} ${drawn}`;
}

function drawFrame(camera, eye, blend, samples = 1, force = true) {
  // One frame: the eye's cell's PVS at the refinement step asked for. Moving (blend 0):
  // the coarse level, drawn to the canvas. Standing still, as render does it: each
  // level's image is drawn once and kept; the fine one is blended in over the coarse
  // (blend 0..1); then jittered images of the fine level are accumulated with filter
  // weights up to `samples` (anti-aliasing). A stop whose image is complete draws
  // nothing again unless forced.
  const model = state.model, t0 = performance.now();
  const cell = locate(model, eye);
  const drawn = state.pvs && cell !== null ? cell : null;
  const levels = blend <= 0 ? ["coarse"] : blend >= 1 ? ["fine"] : LEVELS;
  const triangles = { coarse: 0, fine: 0 };
  for (const level of levels) triangles[level] = showCell(model, level, drawn, cell, eye);
  if (model.recombine) {
    renderer.setRenderTarget(model.combined);
    renderer.render(model.combineScene, flatCamera);
    model.recombine = false;
  }
  samples = blend >= 1 ? Math.max(1, Math.min(samples, AA_MAX)) : 1;
  let drew = true;
  if (blend <= 0) {
    renderer.setRenderTarget(null);
    renderer.clear();
    renderer.render(model.scenes.coarse, camera);
  } else {
    const t = refineTargets(model), key = stillKey(model, camera, drawn);
    if (!model.still || model.still.key !== key) {
      model.still = { key, coarse: false, fine: false, samples: 0, shown: null };
    }
    const still = model.still, wanted = `${blend} ${samples}`;
    drew = force || still.shown !== wanted;
    for (const level of samples > 1 ? [] : levels) {
      if (!still[level]) { renderLevel(model, level, camera, t[level]); still[level] = true; }
    }
    if (samples > 1) {
      const add = model.passes.add;
      if (still.samples === 0) {
        renderer.setRenderTarget(t.sum);
        renderer.setClearColor(0x000000, 0);
        renderer.clear();
        renderer.setClearColor(0x000000, 1);
      }
      while (still.samples < samples) {
        const offset = jitter(still.samples);
        renderLevel(model, "fine", camera, t.sample, offset);
        add.uniforms.image.value = t.sample.texture;
        add.uniforms.weight.value = filterWeight(offset);
        flatPass(model, add, t.sum);
        still.samples++;
      }
    }
    if (drew) {
      if (samples > 1) {
        model.passes.show.uniforms.sum.value = t.sum.texture;
        flatPass(model, model.passes.show, null);
      } else {
        const mix = model.passes.mix.uniforms;
        mix.coarse.value = t[levels[0]].texture;
        mix.fine.value = t.fine.texture;
        mix.blend.value = Math.min(blend, 1);
        flatPass(model, model.passes.mix, null);
      }
      still.shown = wanted;
    }
  }
  const polygons = drawn === null ? model.everything.length : model.pvs[drawn].length;
  state.info = {
    cell, polygons, triangles, drawn: triangles.coarse + triangles.fine, blend,
    level: levels[levels.length - 1], samples, pvs: state.pvs, eye: [eye[0], eye[1], eye[2]],
    ms: drew ? performance.now() - t0 : state.info?.ms ?? 0, frameMs: state.frameMs, idle: !drew,
  };
  state.redraw = () => drawFrame(camera, eye, blend, samples);
  return state.info;
}

function showPathFrame(i, blend, samples, force = true) {
  // Frame i of the path: render's camera, circuit levels and refinement state (or
  // the blend given: 0 the coarse level, 1 the fine one, with the anti-aliasing
  // samples given, 1 without a blend given)
  const f = state.path.frames[i];
  pathCamera.matrixWorldInverse.fromArray(f.view);
  pathCamera.matrixWorld.copy(pathCamera.matrixWorldInverse).invert();
  pathCamera.projectionMatrix.fromArray(f.projection);
  pathCamera.projectionMatrixInverse.copy(pathCamera.projectionMatrix).invert();
  state.model.levels = f.levels.slice();
  setWeights(state.model);
  syncSliders();
  if (blend === undefined || blend === null) {
    return drawFrame(pathCamera, f.eye, f.level ? f.blend : 0, f.samples ?? 1, force);
  }
  return drawFrame(pathCamera, f.eye, blend, samples ?? 1, force);
}

// ---------------------------------------------------------------- walking

const raycaster = new THREE.Raycaster();

function nearest(origin, direction, far) {
  raycaster.set(origin, direction);
  raycaster.near = 0;
  raycaster.far = far;
  const hits = raycaster.intersectObjects(state.model.colliders, false);
  return hits.length ? hits[0] : null;
}

function collide(move) {
  // The move, slid along what it would walk into at knee and eye height, or none
  const m = state.model, radius = RADIUS_M * m.unit;
  const floor = state.floor ?? state.eye.z - EYE_HEIGHT_M * m.unit;
  const heights = [floor + STEP_M * m.unit, state.eye.z];
  for (let attempt = 0; attempt < 2; attempt++) {
    const length = move.length();
    if (length === 0) return move;
    const direction = move.clone().divideScalar(length);
    let hit = null;
    for (const z of heights) {
      const h = nearest(new THREE.Vector3(state.eye.x, state.eye.y, z), direction, length + radius);
      if (h && (!hit || h.distance < hit.distance)) hit = h;
    }
    if (!hit) return move;
    const normal = hit.face.normal.clone();
    normal.z = 0;
    if (normal.lengthSq() === 0) return new THREE.Vector3();
    normal.normalize();
    move = move.clone().addScaledVector(normal, -move.dot(normal));
  }
  return new THREE.Vector3();
}

function settle() {
  // Stand on the floor under the eye: the highest surface within a step up or down
  const m = state.model, eyeHeight = EYE_HEIGHT_M * m.unit;
  const floor = state.floor ?? state.eye.z - eyeHeight;
  const top = floor + STEP_M * m.unit;
  const hit = nearest(new THREE.Vector3(state.eye.x, state.eye.y, top), new THREE.Vector3(0, 0, -1),
    (STEP_M + FALL_M) * m.unit);
  if (hit) {
    state.floor = hit.point.z;
    state.eye.z = state.floor + eyeHeight;
  }
}

function gaze() {
  return new THREE.Vector3(Math.cos(state.pitch) * Math.cos(state.yaw),
    Math.cos(state.pitch) * Math.sin(state.yaw), Math.sin(state.pitch));
}

function placeWalkCamera() {
  const m = state.model;
  walkCamera.near = 1e-3 * m.diagonal;
  walkCamera.far = 2 * m.diagonal;
  const size = renderer.getDrawingBufferSize(new THREE.Vector2());
  walkCamera.aspect = size.x / size.y;
  walkCamera.updateProjectionMatrix();
  walkCamera.position.copy(state.eye);
  walkCamera.lookAt(state.eye.clone().add(gaze()));
  walkCamera.updateMatrixWorld(true);
}

function setPose(eye, lookAt) {
  // Stand at eye looking at lookAt (model coordinates); the floor is found again
  state.eye.set(eye[0], eye[1], eye[2]);
  const d = new THREE.Vector3(lookAt[0] - eye[0], lookAt[1] - eye[1], lookAt[2] - eye[2]).normalize();
  state.yaw = Math.atan2(d.y, d.x);
  state.pitch = Math.asin(Math.max(-1, Math.min(1, d.z)));
  state.floor = null;
  state.still = 0;
}

function walkStep(dt) {
  // Keys and mouse since the last frame; true when the viewer moved
  const m = state.model, k = state.keys;
  const ahead = (k.has("KeyW") || k.has("ArrowUp") ? 1 : 0) - (k.has("KeyS") || k.has("ArrowDown") ? 1 : 0);
  const aside = (k.has("KeyD") || k.has("ArrowRight") ? 1 : 0) - (k.has("KeyA") || k.has("ArrowLeft") ? 1 : 0);
  const [dx, dy] = state.look;
  state.look = [0, 0];
  state.yaw -= dx * LOOK_RAD_PX;
  state.pitch = Math.max(-1.5, Math.min(1.5, state.pitch - dy * LOOK_RAD_PX));
  let moved = dx !== 0 || dy !== 0;
  if (ahead || aside) {
    const speed = WALK_M_S * m.unit * (k.has("ShiftLeft") || k.has("ShiftRight") ? 3 : 1);
    const forward = new THREE.Vector3(Math.cos(state.yaw), Math.sin(state.yaw), 0);
    const right = new THREE.Vector3(Math.sin(state.yaw), -Math.cos(state.yaw), 0);
    const move = forward.multiplyScalar(ahead).addScaledVector(right, aside).normalize()
      .multiplyScalar(speed * Math.min(dt, 0.1));
    const allowed = collide(move);
    if (allowed.lengthSq() > 0) {
      state.eye.add(allowed);
      moved = true;
    }
    settle();
  }
  return moved;
}

// ---------------------------------------------------------------- the map inset

function drawMap(info) {
  const m = state.model, [lo, hi] = m.ex.bounds, ctx = mapCanvas.getContext("2d");
  const eye = info.eye, g = gaze();
  const key = `${eye.map((x) => x.toFixed(2))} ${info.cell} ${g.x.toFixed(3)} ${g.y.toFixed(3)}`;
  if (key === state.mapKey) return;
  state.mapKey = key;
  const w = mapCanvas.width, h = mapCanvas.height;
  const sx = w / (hi[0] - lo[0] || 1), sy = h / (hi[1] - lo[1] || 1), s = Math.min(sx, sy);
  const X = (x) => (x - lo[0]) * s, Y = (y) => h - (y - lo[1]) * s;
  ctx.fillStyle = "#111";
  ctx.fillRect(0, 0, w, h);
  ctx.lineWidth = 1;
  m.ex.cells.forEach((c, i) => {
    const [a, b] = c.box;
    if (!(a[2] <= eye[2] && eye[2] <= b[2]) || i === info.cell) return;
    ctx.strokeStyle = "#666";
    ctx.strokeRect(X(a[0]) + 0.5, Y(b[1]) + 0.5, (b[0] - a[0]) * s, (b[1] - a[1]) * s);
  });
  if (info.cell !== null) {
    const [a, b] = m.ex.cells[info.cell].box;
    ctx.fillStyle = "rgba(255, 255, 0, 0.25)";
    ctx.strokeStyle = "#ff0";
    ctx.fillRect(X(a[0]), Y(b[1]), (b[0] - a[0]) * s, (b[1] - a[1]) * s);
    ctx.strokeRect(X(a[0]) + 0.5, Y(b[1]) + 0.5, (b[0] - a[0]) * s, (b[1] - a[1]) * s);
  }
  const reach = 0.05 * m.diagonal;
  ctx.strokeStyle = "#fff";
  ctx.beginPath();
  ctx.moveTo(X(eye[0]), Y(eye[1]));
  ctx.lineTo(X(eye[0] + reach * g.x), Y(eye[1] + reach * g.y));
  ctx.stroke();
  ctx.fillStyle = "#f00";
  ctx.fillRect(X(eye[0]) - 3, Y(eye[1]) - 3, 7, 7);
}

function sizeMap() {
  const [lo, hi] = state.model.ex.bounds;
  const aspect = (hi[1] - lo[1]) / (hi[0] - lo[0] || 1);
  mapCanvas.width = aspect > 1 ? Math.round(240 / aspect) : 240;
  mapCanvas.height = aspect > 1 ? 240 : Math.max(40, Math.round(240 * aspect));
}

// ---------------------------------------------------------------- the panel

const sliders = [];

function syncSliders() {
  sliders.forEach((s, k) => { s.value = String(state.model.levels[k]); });
}

function buildPanel() {
  const m = state.model, dimmers = document.getElementById("dimmers");
  m.ex.circuits.forEach((c, k) => {
    const label = document.createElement("label");
    const name = document.createElement("span");
    name.textContent = c.name;
    name.title = `circuit ${c.name}`;
    const input = document.createElement("input");
    Object.assign(input, { type: "range", min: "0", max: String(Math.max(1, c.level)), step: "0.01" });
    input.value = String(c.level);
    input.dataset.circuit = c.name;
    input.addEventListener("input", () => {
      m.levels[k] = Number(input.value);
      setWeights(m);
    });
    label.append(name, input);
    dimmers.append(label);
    sliders.push(input);
  });
  const presets = document.getElementById("presets");
  presets.hidden = !(m.ex.presets || []).length;
  for (const p of m.ex.presets || []) presets.append(new Option(p.name, p.name));
  presets.addEventListener("change", () => {
    const preset = m.ex.presets.find((p) => p.name === presets.value);
    m.ex.circuits.forEach((c, k) => { if (c.name in preset.levels) m.levels[k] = preset.levels[c.name]; });
    setWeights(m);
    syncSliders();
  });
  const exposure = document.getElementById("exposure");
  exposure.addEventListener("input", () => {
    state.exposure = Number(exposure.value);
    document.getElementById("ev").textContent = `${state.exposure >= 0 ? "+" : ""}${state.exposure} EV`;
    setWeights(m);
  });
  const pvs = document.getElementById("pvs");
  pvs.addEventListener("change", () => { state.pvs = pvs.checked; });
  const play = document.getElementById("play");
  play.addEventListener("click", () => (state.playing ? stopPath() : playPath()));
}

async function loadPath() {
  // The path's frames for the canvas's size, or null without a path
  const size = renderer.getDrawingBufferSize(new THREE.Vector2());
  if (state.path && state.path.width === size.x && state.path.height === size.y) return state.path;
  const response = await fetch(`path.json?width=${size.x}&height=${size.y}`);
  state.path = response.ok ? await response.json() : null;
  return state.path;
}

async function playPath() {
  if (!(await loadPath()) || !state.path.frames.length) return;
  state.playing = true;
  state.frame = 0;
  document.getElementById("play").textContent = "stop";
}

function stopPath() {
  // Walk on from the pose the path was at
  if (state.path && state.playing) {
    const f = state.path.frames[Math.min(state.frame, state.path.frames.length - 1)];
    setPose(f.eye, f.eye.map((x, i) => x + f.gaze[i]));
  }
  state.playing = false;
  document.getElementById("play").textContent = "play path";
}

// ---------------------------------------------------------------- the loop

function resize() {
  const [w, h] = state.fixedSize || [window.innerWidth, window.innerHeight];
  renderer.setSize(w, h, true);
}

function updateHud(info, now, force = false) {
  // A few times a second (a text change costs the page a layout and a repaint)
  if (!force && now - state.hudAt < 250) return;
  state.hudAt = now;
  const level = info.blend <= 0 ? "coarse" : info.blend >= 1
    ? `fine${info.samples > 1 ? `, ${info.samples} samples` : ""}`
    : `blending ${Math.round(100 * info.blend)}% fine`;
  const fps = state.frameMs > 0 ? ` (${(1000 / state.frameMs).toFixed(0)} fps)` : "";
  const timing = `frame ${state.frameMs.toFixed(1)} ms${fps}   ` +
    (info.idle ? "refined: nothing drawn until the view, levels or exposure change"
      : `draw ${info.ms.toFixed(1)} ms`) +
    `${state.playing ? `   path frame ${state.frame}` : ""}`;
  hud.textContent = `cell ${info.cell ?? "outside"}   ${info.polygons} polygons   ` +
    `${info.drawn} triangles   ${level}\n${timing}`;
}

function tick(now) {
  requestAnimationFrame(tick);
  const dt = state.last ? (now - state.last) / 1000 : 0;
  if (state.last) state.frameMs = 0.9 * state.frameMs + 0.1 * (now - state.last);
  state.last = now;
  if (state.frozen) return;
  let info;
  if (state.playing && state.keys.size) stopPath();
  if (state.playing) {
    info = showPathFrame(state.frame, undefined, undefined, false);
    if (++state.frame >= state.path.frames.length) stopPath();
  } else {
    state.still = walkStep(dt) ? 0 : state.still + 1;
    placeWalkCamera();
    // render's schedule at a stop: the fine level blended in over BLEND_FRAMES frames,
    // then one more anti-aliasing sample a frame
    const blend = Math.min((state.still - 1) / BLEND_FRAMES, 1);
    const samples = Math.max(1, state.still - BLEND_FRAMES);
    info = drawFrame(walkCamera, [state.eye.x, state.eye.y, state.eye.z], blend, samples, false);
  }
  if (info.idle) {
    // The stop's image is complete: its last state on the panel, then nothing to do
    if (!state.hudDone) updateHud(info, now, true);
    state.hudDone = true;
    return;
  }
  state.hudDone = false;
  drawMap(info);
  updateHud(info, now);
}

function listen() {
  window.addEventListener("resize", () => { if (!state.fixedSize) resize(); });
  window.addEventListener("keydown", (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    state.keys.add(e.code);
  });
  window.addEventListener("keyup", (e) => state.keys.delete(e.code));
  window.addEventListener("blur", () => state.keys.clear());
  canvas.addEventListener("click", () => { if (canvas.requestPointerLock) canvas.requestPointerLock(); });
  canvas.addEventListener("mousedown", () => { state.dragging = true; });
  window.addEventListener("mouseup", () => { state.dragging = false; });
  window.addEventListener("mousemove", (e) => {
    if (document.pointerLockElement === canvas || state.dragging) {
      state.look[0] += e.movementX;
      state.look[1] += e.movementY;
    }
  });
}

function startPose() {
  // The path's first frame, else the middle of the model at eye height, looking along +x
  if (state.path && state.path.frames.length) {
    const f = state.path.frames[0];
    setPose(f.eye, f.eye.map((x, i) => x + f.gaze[i]));
    return;
  }
  const [lo, hi] = state.model.ex.bounds;
  const eye = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + EYE_HEIGHT_M * state.model.unit];
  setPose(eye, [eye[0] + 1, eye[1], eye[2]]);
}

// ---------------------------------------------------------------- the interface

function bench(frames, options = {}) {
  // Mean time a frame (drawn and finished) over `frames` frames along the path from
  // frame options.from (0), each at the path's refinement state or at options.blend
  // (0 coarse, 1 fine); options.pvs false draws the whole model
  const saved = state.pvs, gl = renderer.getContext(), pixel = new Uint8Array(4);
  state.pvs = options.pvs ?? true;
  let triangles = 0;
  const frame = (i) => (state.path
    ? showPathFrame(i % state.path.frames.length, options.blend, options.samples)
    : drawFrame(walkCamera, [state.eye.x, state.eye.y, state.eye.z], options.blend ?? 0,
      options.samples ?? 1));
  frame(options.from ?? 0);   // shaders compiled, buffers uploaded
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
  // the page's own work a frame (issuing the draw calls) apart from the wait for the GPU
  // process to finish them; the draw calls a frame and the shader programs (three.js's
  // counts)
  renderer.info.autoReset = false;
  let issued = 0, calls = 0;
  const t0 = performance.now();
  for (let i = 0; i < frames; i++) {
    renderer.info.reset();
    const t1 = performance.now();
    const info = frame((options.from ?? 0) + i);
    issued += performance.now() - t1;
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
    triangles += info.drawn;
    calls += renderer.info.render.calls;
  }
  const ms = (performance.now() - t0) / frames;
  renderer.info.autoReset = true;
  state.pvs = saved;
  return { frames, ms, fps: 1000 / ms, triangles: triangles / frames, pvs: options.pvs ?? true,
    issuedMs: issued / frames, finishMs: ms - issued / frames, calls: calls / frames,
    programs: renderer.info.programs.length };
}

function shown(frames, options = {}) {
  // Mean time a frame (the page's frame rate) over `frames` moving frames along the path
  // from frame options.from (0), drawn one per animation frame as the page's loop draws
  // them, so that each is composited into the page too; options.pvs false draws the
  // whole model
  const saved = { pvs: state.pvs, frozen: state.frozen }, from = options.from ?? 0;
  state.pvs = options.pvs ?? true;
  state.frozen = true;
  const frame = (i) => (state.path
    ? showPathFrame((from + i) % state.path.frames.length, 0, 1)
    : drawFrame(walkCamera, [state.eye.x, state.eye.y, state.eye.z], 0, 1));
  return new Promise((done) => {
    let i = -3, t0 = 0, triangles = 0;   // three frames to settle first
    const step = (now) => {
      if (i === 0) t0 = now;
      if (i === frames) {
        Object.assign(state, saved);
        const ms = (now - t0) / frames;
        done({ frames, ms, fps: 1000 / ms, triangles: triangles / frames, pvs: options.pvs ?? true });
        return;
      }
      const info = frame(Math.max(i, 0));
      if (i >= 0) triangles += info.drawn;
      i++;
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  });
}

async function start() {
  listen();
  resize();
  state.model = await loadModel();
  setWeights(state.model);
  buildPanel();
  sizeMap();
  await loadPath();
  document.getElementById("play").disabled = !state.path;
  startPose();
  placeWalkCamera();
  requestAnimationFrame(tick);
}

window.walk = {
  ready: null,
  freeze(on = true) { state.frozen = on; if (on) stopPath(); },
  async resize(width, height) { state.fixedSize = [width, height]; resize(); await loadPath(); },
  pathLength: () => (state.path ? state.path.frames.length : 0),
  showPathFrame: (i, blend, samples) => showPathFrame(i, blend, samples),
  setPose(eye, lookAt) { setPose(eye, lookAt); placeWalkCamera(); },
  draw(blend = 0, samples = 1) {
    placeWalkCamera();
    return drawFrame(walkCamera, [state.eye.x, state.eye.y, state.eye.z], blend, samples);
  },
  capture() { state.redraw(); return canvas.toDataURL("image/png"); },
  info: () => state.info,
  bench,
  shown,
  levels: () => state.model.levels.slice(),
  circuits: () => state.model.ex.circuits.map((c) => c.name),
};
window.walk.ready = start().then(() => true);
