#!/usr/bin/env node
// An animation texture (docs/exr-animation-texture.md) read by three.js's EXRLoader, against
// three's own skinning of the baked glTF file it was written beside: texel (3j + r, f) must hold
// row r of world(j) × inverseBind(j) at ikg.frameTimes[f], joint j named by ikg.jointNames.
// The ikg.* attributes are read from the header bytes here (EXRLoader skips vector types).
// Exit 1 on a mismatch, 2 on bad input or usage, with one line on stderr.
//
//   node exr_texture.mjs TEXTURE.exr BAKED.glb|.gltf
import { readFileSync } from 'node:fs';
import { FloatType } from 'three';
import { EXRLoader } from 'three/addons/loaders/EXRLoader.js';
import { InputError, inverseBindMatrices, readGltfJson } from './gltf_json.mjs';
import { matrixError, modelSize, TOLERANCE } from './pose_diff.mjs';
import { threePose } from './three_pose.mjs';

// The attributes of a single-part EXR header: name -> {type, bytes}.
function headerAttributes(file, bytes) {
  const attributes = new Map();
  const name = (at) => {
    const end = bytes.indexOf(0, at);
    if (end < 0) throw new InputError(`${file}: header cut off`);
    return [bytes.toString('latin1', at, end), end + 1];
  };
  for (let at = 8; ;) {
    const [key, afterKey] = name(at);
    if (key === '') return attributes;
    const [type, afterType] = name(afterKey);
    const size = bytes.readUInt32LE(afterType);
    attributes.set(key, { type, bytes: bytes.subarray(afterType + 4, afterType + 4 + size) });
    at = afterType + 4 + size;
  }
}

function attribute(file, attributes, key, type) {
  const found = attributes.get(key);
  if (!found || found.type !== type) throw new InputError(`${file}: ${key}: missing or not ${type}`);
  return found.bytes;
}

function stringVector(bytes) {
  const out = [];
  for (let at = 0; at < bytes.length; at += 4 + bytes.readUInt32LE(at)) {
    out.push(bytes.toString('utf8', at + 4, at + 4 + bytes.readUInt32LE(at)));
  }
  return out;
}

async function main(argv) {
  if (argv.length !== 2) throw new InputError('usage: node exr_texture.mjs TEXTURE.exr BAKED.glb|.gltf');
  const [textureFile, gltfFile] = argv;
  const bytes = readFileSync(textureFile);
  const attributes = headerAttributes(textureFile, bytes);
  const names = stringVector(attribute(textureFile, attributes, 'ikg.jointNames', 'stringvector'));
  const timesBytes = attribute(textureFile, attributes, 'ikg.frameTimes', 'floatvector');
  const times = Array.from({ length: timesBytes.length / 4 }, (_, i) => timesBytes.readFloatLE(4 * i));
  const clip = attribute(textureFile, attributes, 'ikg.clip', 'string').toString('utf8');

  const image = new EXRLoader().setDataType(FloatType).parse(
    bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length));
  if (image.width !== 3 * names.length || image.height !== times.length) {
    throw new InputError(`${textureFile}: ${image.width}x${image.height} texels for ${names.length} joints and ${times.length} frames`);
  }
  const channels = image.data.length / (image.width * image.height);

  const json = readGltfJson(gltfFile);
  const pose = await threePose(gltfFile, { clip, times });
  const nodeOf = new Map();
  for (const n of Object.keys(pose.frames[0].nodes).map(Number)) {
    const name = json.nodes[n].name ?? `node ${n}`;
    if (nodeOf.has(name)) throw new InputError(`${gltfFile}: two skeleton nodes named '${name}'`);
    nodeOf.set(name, n);
  }
  const inverseBind = inverseBindMatrices(json, 0);
  const size = modelSize(pose);
  let worst = { error: 0 };
  for (let f = 0; f < times.length; f++) {
    // EXRLoader puts the first scanline (frame 0) last, as WebGL's texture origin wants.
    const row = image.height - 1 - f;
    names.forEach((name, j) => {
      const node = nodeOf.get(name);
      if (node === undefined) throw new InputError(`${textureFile}: joint '${name}' is not a skeleton node of ${gltfFile}`);
      const world = pose.frames[f].nodes[node].world;
      const bind = inverseBind.get(node) ?? [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
      const expected = new Array(16).fill(0); // column-major world × inverseBind
      for (let c = 0; c < 4; c++)
        for (let r = 0; r < 4; r++)
          for (let k = 0; k < 4; k++) expected[4 * c + r] += world[4 * k + r] * bind[4 * c + k];
      const got = new Array(16).fill(0);
      got[15] = 1;
      for (let r = 0; r < 3; r++)
        for (let c = 0; c < 4; c++) got[4 * c + r] = image.data[(row * image.width + 3 * j + r) * channels + c];
      const error = matrixError(expected, got, size);
      if (error > worst.error) worst = { error, frame: f, name };
    });
  }
  const line = `${textureFile}: ${names.length} joints x ${times.length} frames of '${clip}' against three.js: ` +
    `worst ${worst.error.toExponential(2)}` + (worst.name ? ` (joint '${worst.name}', frame ${worst.frame})` : '');
  if (worst.error > TOLERANCE) {
    console.error(`${line}, above ${TOLERANCE}`);
    process.exit(1);
  }
  console.log(line);
}

main(process.argv.slice(2)).catch((err) => {
  console.error(err instanceof InputError ? err.message : `exr_texture: ${err?.stack ?? err}`);
  process.exit(2);
});
