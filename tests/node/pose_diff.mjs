// Running `ikgraph pose --json` and comparing two pose outputs of the shape
// {"clip", "frames": [{"t", "nodes": {"<glTF node>": {"name", "world": [16]}}}]}.
import { execFileSync } from 'node:child_process';
import { InputError } from './gltf_json.mjs';

// Agreement required, relative to the model (see matrixError).
export const TOLERANCE = 1e-5;

// Runs `ikgraph pose` and returns its parsed JSON; a failure becomes an InputError
// carrying ikgraph's one-line message.
export function runIkgraphPose(exe, file, { skin = null, clip = null, times }) {
  const args = ['pose', file, '--times', times.join(','), '--json'];
  if (skin !== null) args.push('--skin', skin);
  if (clip !== null) args.push('--clip', clip);
  let stdout;
  try {
    stdout = execFileSync(exe, args, { encoding: 'utf8', maxBuffer: 1 << 30, stdio: ['ignore', 'pipe', 'pipe'] });
  } catch (err) {
    const why = String(err.stderr ?? '').trim() || (err.signal ? `killed by ${err.signal}` : 'no message');
    throw new InputError(`ikgraph ${args.slice(0, 2).join(' ')} failed (exit ${err.status}): ${why}`);
  }
  try {
    return JSON.parse(stdout);
  } catch (err) {
    throw new InputError(`ikgraph pose ${file}: output is not JSON: ${err.message}`);
  }
}

// The largest extent of the nodes' world positions over all frames, at least 1e-3.
export function modelSize(pose) {
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (const frame of pose.frames) {
    for (const { world } of Object.values(frame.nodes)) {
      for (let c = 0; c < 3; c++) {
        lo[c] = Math.min(lo[c], world[12 + c]);
        hi[c] = Math.max(hi[c], world[12 + c]);
      }
    }
  }
  return Math.max(1e-3, ...hi.map((h, c) => h - lo[c]));
}

// Error of matrix `b` against reference `a`, relative to the model: the
// translation column in units of the model size, the linear 3x3 part relative
// to its own scale (the largest column length of `a`). Comparing rotation
// entries against a length would make the check meaningless for models in
// centimetres (Fox) and impossible for tiny ones; this way 1e-5 means "moves
// a point of the model by at most 1e-5 of the model's size" in both parts.
export function matrixError(a, b, size) {
  let translation = 0;
  for (let r = 0; r < 3; r++) translation = Math.max(translation, Math.abs(a[12 + r] - b[12 + r]));
  let scale = 0;
  for (let c = 0; c < 3; c++) scale = Math.max(scale, Math.hypot(a[4 * c], a[4 * c + 1], a[4 * c + 2]));
  let linear = 0;
  for (let c = 0; c < 3; c++) {
    for (let r = 0; r < 4; r++) {
      const d = Math.abs(a[4 * c + r] - b[4 * c + r]);
      linear = Math.max(linear, r === 3 ? d : d / Math.max(scale, 1e-12)); // row 3 must stay 0
    }
  }
  const w = Math.abs(a[15] - b[15]);
  return Math.max(translation / size, linear, w);
}

const fmt = (m) => '[' + m.map((x) => Number(x).toPrecision(7)).join(', ') + ']';

// Compares `actual` against `reference` frame by frame. Returns {ok, size,
// summary, problems}: structural problems (clip name, frames, times, node
// sets, node names) fail as well as matrices beyond TOLERANCE.
export function compareFrames(reference, actual, { size = modelSize(reference) } = {}) {
  const problems = [];
  let worst = { error: -1 };
  if (actual?.clip !== reference.clip) problems.push(`clip: expected '${reference.clip}', got '${actual?.clip}'`);
  if (!Array.isArray(actual?.frames) || actual.frames.length !== reference.frames.length) {
    problems.push(`frames: expected ${reference.frames.length}, got ${actual?.frames?.length}`);
    return { ok: false, size, summary: 'FAIL (shape)', problems };
  }
  reference.frames.forEach((refFrame, f) => {
    const frame = actual.frames[f];
    if (Math.abs(frame.t - refFrame.t) > 1e-6 * Math.max(1, Math.abs(refFrame.t))) {
      problems.push(`frames[${f}].t: expected ${refFrame.t}, got ${frame.t}`);
    }
    const refKeys = Object.keys(refFrame.nodes);
    const keys = Object.keys(frame.nodes ?? {});
    if (f === 0) {
      const missing = refKeys.filter((k) => !(k in frame.nodes));
      const extra = keys.filter((k) => !(k in refFrame.nodes));
      if (missing.length) problems.push(`nodes missing: ${missing.join(', ')}`);
      if (extra.length) problems.push(`unexpected nodes: ${extra.join(', ')}`);
    }
    for (const k of refKeys) {
      const node = frame.nodes?.[k];
      if (!node) continue;
      if (f === 0 && node.name !== refFrame.nodes[k].name) {
        problems.push(`node ${k}: name expected '${refFrame.nodes[k].name}', got '${node.name}'`);
      }
      if (!Array.isArray(node.world) || node.world.length !== 16 || !node.world.every(Number.isFinite)) {
        problems.push(`t=${refFrame.t} node ${k}: world is not 16 finite numbers`);
        continue;
      }
      const error = matrixError(refFrame.nodes[k].world, node.world, size);
      if (error > worst.error) worst = { error, t: refFrame.t, node: k, name: refFrame.nodes[k].name, ref: refFrame.nodes[k].world, got: node.world };
    }
  });
  const structuralOk = problems.length === 0;
  const ok = structuralOk && worst.error <= TOLERANCE;
  const where = worst.error >= 0 ? `worst ${worst.error.toExponential(2)} × model size at node ${worst.node} '${worst.name}', t=${worst.t}` : 'no matrices';
  if (worst.error > TOLERANCE) {
    problems.push(`expected world ${fmt(worst.ref)}`);
    problems.push(`got      world ${fmt(worst.got)}`);
  }
  return { ok, size, summary: `${ok ? 'ok' : 'FAIL'} (${where}; tolerance ${TOLERANCE})`, problems };
}
