// Small helpers over the glTF JSON, shared by the node-side checks. They read
// the file directly (not through three), so the scripts can pick skeletons,
// clips and key times independently of the implementations they compare.
import { readFileSync } from 'node:fs';
import path from 'node:path';

export class InputError extends Error {}

// Reads a .gltf or .glb and returns its JSON with all buffers inlined as data: URIs.
export function readGltfJson(file) {
  let bytes;
  try {
    bytes = readFileSync(file);
  } catch (err) {
    throw new InputError(`${file}: cannot read: ${err.code ?? err.message}`);
  }
  let json;
  let binChunk = null;
  if (bytes.length >= 12 && bytes.readUInt32LE(0) === 0x46546c67 /* 'glTF' */) {
    // GLB: 12-byte header, then chunks of (length, type, data).
    for (let offset = 12; offset + 8 <= bytes.length;) {
      const length = bytes.readUInt32LE(offset);
      const type = bytes.readUInt32LE(offset + 4);
      const data = bytes.subarray(offset + 8, offset + 8 + length);
      if (type === 0x4e4f534a /* JSON */) json = JSON.parse(data.toString('utf8'));
      else if (type === 0x004e4942 /* BIN */) binChunk = data;
      offset += 8 + length;
    }
    if (!json) throw new InputError(`${file}: GLB without a JSON chunk`);
  } else {
    try {
      json = JSON.parse(bytes.toString('utf8'));
    } catch (err) {
      throw new InputError(`${file}: invalid JSON: ${err.message}`);
    }
  }
  const folder = path.dirname(path.resolve(file));
  (json.buffers ?? []).forEach((buffer, i) => {
    if (buffer.uri === undefined) {
      if (i !== 0 || !binChunk) throw new InputError(`${file}: buffers[${i}]: no uri and no GLB binary chunk`);
      buffer.uri = 'data:application/octet-stream;base64,' + binChunk.toString('base64');
    } else if (!buffer.uri.startsWith('data:')) {
      const data = readFileSync(path.resolve(folder, decodeURIComponent(buffer.uri)));
      buffer.uri = 'data:application/octet-stream;base64,' + data.toString('base64');
    }
  });
  return json;
}

// parent[i] = index of node i's parent, or -1 for a root.
export function parentsOf(json) {
  const parent = new Array(json.nodes?.length ?? 0).fill(-1);
  (json.nodes ?? []).forEach((node, i) => {
    for (const child of node.children ?? []) parent[child] = i;
  });
  return parent;
}

// Resolves NAME|INDEX against a glTF array (skins, animations); throws with the list of choices.
export function pick(file, list, what, key) {
  const items = list ?? [];
  const choices = () => items.map((item, i) => (item.name ? `${i} (${item.name})` : `${i}`)).join(', ') || 'none';
  let index = items.findIndex((item) => item.name !== undefined && item.name === key);
  if (index < 0 && /^\d+$/.test(key)) index = Number(key);
  if (index < 0 || index >= items.length) {
    throw new InputError(`${file}: no ${what} '${key}'; available: ${choices()}`);
  }
  return index;
}

// The glTF node indices of the selected skeleton, ascending.
export function skeletonNodes(json, skinIndex) {
  const parent = parentsOf(json);
  const seeds = skinIndex === null
    ? (json.animations ?? []).flatMap((a) => a.channels.map((c) => c.target.node)).filter((n) => n !== undefined)
    : json.skins[skinIndex].joints;
  const nodes = new Set();
  for (let n of seeds) {
    for (; n >= 0 && !nodes.has(n); n = parent[n]) nodes.add(n);
  }
  return [...nodes].sort((a, b) => a - b);
}

// The clip's key times (union of its samplers' inputs), ascending, as stored (float32).
export function keyTimes(json, clipIndex) {
  const times = new Set();
  for (const sampler of json.animations[clipIndex].samplers) {
    for (const t of readFloatAccessor(json, sampler.input)) times.add(t);
  }
  return [...times].sort((a, b) => a - b);
}

// Decodes a FLOAT SCALAR accessor (animation inputs are always that) from a
// document whose buffers were inlined by readGltfJson.
function readFloatAccessor(json, index) {
  const accessor = json.accessors[index];
  if (accessor.componentType !== 5126 || accessor.type !== 'SCALAR') {
    throw new InputError(`accessors[${index}]: animation input is not FLOAT SCALAR`);
  }
  const out = new Float32Array(accessor.count);
  if (accessor.bufferView !== undefined) {
    const view = json.bufferViews[accessor.bufferView];
    const bytes = bufferBytes(json, view.buffer);
    const stride = view.byteStride ?? 4;
    const base = (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
    const data = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    for (let i = 0; i < accessor.count; i++) out[i] = data.getFloat32(base + i * stride, true);
  }
  if (accessor.sparse) throw new InputError(`accessors[${index}]: sparse animation input not supported here`);
  return out;
}

// Skin `skinIndex`'s inverse bind matrices (column-major, 16 numbers) by joint node; identity
// when the skin has none.
export function inverseBindMatrices(json, skinIndex) {
  const skin = json.skins[skinIndex];
  const out = new Map();
  if (skin.inverseBindMatrices === undefined) return out;
  const accessor = json.accessors[skin.inverseBindMatrices];
  if (accessor.componentType !== 5126 || accessor.type !== 'MAT4' || accessor.sparse || accessor.bufferView === undefined) {
    throw new InputError(`accessors[${skin.inverseBindMatrices}]: inverse bind matrices are not dense FLOAT MAT4`);
  }
  const view = json.bufferViews[accessor.bufferView];
  const bytes = bufferBytes(json, view.buffer);
  const data = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const base = (view.byteOffset ?? 0) + (accessor.byteOffset ?? 0);
  const stride = view.byteStride ?? 64;
  skin.joints.forEach((node, i) => {
    out.set(node, Array.from({ length: 16 }, (_, k) => data.getFloat32(base + i * stride + 4 * k, true)));
  });
  return out;
}

const bufferCache = new WeakMap();
function bufferBytes(json, index) {
  let cached = bufferCache.get(json.buffers[index]);
  if (!cached) {
    const uri = json.buffers[index].uri;
    cached = Buffer.from(uri.slice(uri.indexOf(',') + 1), 'base64');
    bufferCache.set(json.buffers[index], cached);
  }
  return cached;
}
