// Key reduction: which frames of a baked clip to keep as LINEAR keys, per joint and channel, so
// that the reduced clip stays within a model-space error bound (and a tighter one at planted feet).
//
// Offline (issue 6, `ikgraph bake --reduce`), deterministic (same input, same keys), no graph
// types. Frames are local poses, flat and frame-major (times.size() × joint_count, as
// ikg::BakedClip::frames); errors are model-space distances in metres.
//
// What is measured. The reduced clip is re-sampled the way glTF players do (LINEAR keys: lerp for
// translation and scale, shortest-arc slerp for rotation) at every baked frame, then run through
// forward kinematics, and compared with the baked frames in model space:
//  - every joint's position, and for each joint with no children three points one bone length
//    (its rest distance from its parent) along its local axes, so that the rotation of an end
//    joint (a head, a hand, a toe), which moves the mesh but no other joint, counts too: at most
//    joint_tolerance;
//  - the position of each contact joint during its contacts: at most contact_tolerance.
// An error at a joint is what an animator sees: errors of the channels above it add up along the
// chain, which a per-channel tolerance would miss.
//
// Tolerances below the float resolution of the clip (1e-6 of the largest model-space distance of a
// joint from the origin) act as that resolution, so tolerance 0 keeps every key whose removal
// moves a joint by more than rounding, and drops the rest (constant or exactly linear stretches).
//
// How. Per channel, a Douglas–Peucker pass with the channel's error converted to an estimated
// model-space displacement of the joints it moves (translation: scaled by the parents; rotation:
// the chord of the angle error at the farthest descendant; scale: relative error times that
// distance), at half the tolerances. Then the exact check above at every frame, and a fix-up loop:
// at the frame and point with the largest excess, the channel on the point's chain whose exact
// value at that frame reduces the point's error most gains that frame as a key (lowest channel
// first on ties), until no frame exceeds a tolerance. The loop ends: a frame at which every
// channel of a chain is a key reproduces the baked pose there exactly. Last, keys that later keys
// made redundant are dropped, channel by channel, wherever every frame stays within.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

// A planted interval of a foot joint: frames first..last inclusive. last < first: the contact runs
// over the end of a looping clip (frames first..end and 0..last), as detect_foot_contacts() gives.
struct ReductionContact {
  int joint = -1;
  int first = 0;
  int last = 0;
};

struct KeyReductionInput {
  const Skeleton* skeleton = nullptr;
  std::span<const Transform> frames;       // times.size() × joint_count local poses, frame-major
  std::span<const float> times;            // strictly increasing, at least 1
  float joint_tolerance = 0.001f;          // metres, >= 0
  float contact_tolerance = 0.0001f;       // metres, >= 0
  std::vector<ReductionContact> contacts;  // may be empty
};

struct KeyReduction {
  // Per joint and path, at [joint * 3 + path] (TrackPath order: translation, rotation, scale): the
  // frames kept as keys, increasing; always the first and the last frame.
  std::vector<std::vector<int>> kept;
  // The largest errors of the reduced clip as the reducer measured them (see above), metres.
  float joint_error = 0.0f;
  float contact_error = 0.0f;
  // Keys over all joint_count × 3 channels: before (frames × channels) and after.
  std::size_t keys_before = 0;
  std::size_t keys_after = 0;
};

// An Error names the first invalid field (sizes, times, tolerances, contacts).
Result<KeyReduction> reduce_keys(const KeyReductionInput& input);

}  // namespace ikg
