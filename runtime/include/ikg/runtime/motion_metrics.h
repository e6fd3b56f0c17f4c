// Motion-quality metrics of a baked motion (issue 6): foot skate, penetration, float, target
// error, pops, deviation from a source clip, leg over-extension and bone-length change.
//
// Offline and deterministic: the same input gives bit-identical output (fixed iteration order, no
// threads). Not allocation-free. No graph types: the input is a Skeleton, frames of local poses
// (flat, frame-major, frames × joints, as ikg::BakedClip::frames) and their times.
//
// Spaces and units: positions are in the model space of the skeleton (the space of
// local_to_model), in metres; times in seconds; angles in radians. Contacts are given as input
// (contact detection is elsewhere).
//
// Looping clips (MotionMetricsInput::looping) follow the glTF convention that the last frame
// duplicates the first (the period is times.back() - times.front()). Then:
//  - a contact of a foot that ends on the last frame and one of the same foot that starts on
//    frame 0 are one contact (reported with first > last); its travel is the sum of both parts,
//    with no step across the seam (the two seam frames are the same pose at the same ground-frame
//    place);
//  - the angular acceleration is also measured at the seam frame, from frames N-2, 0 (= N-1), 1.
#pragma once

#include <span>
#include <vector>

#include "ikg/runtime/ground.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

// The ground plane: points p with dot(normal, p) == height (model space). Above is +normal.
struct MetricsGround {
  float height = 0.0f;
  Vec3 normal = Vec3::UnitY();  // normalised by the metrics; must not be zero
  // Velocity of the ground frame in model space (m/s), for in-place clips: a treadmill moving at
  // -v under a character walking in place at +v. The ground-frame position of a point at time t
  // is p - velocity * (t - times.front()). Its component along the normal is ignored.
  Vec3 velocity = Vec3::Zero();
};

// A point fixed to a bone: the joint's model matrix applied to `offset` (joint-local, metres).
struct BonePoint {
  int joint = -1;
  Vec3 offset = Vec3::Zero();
};

// One foot: the points tested against the ground (e.g. ankle and toe). Skate and float are taken
// at the first point, the contact point; penetration at every point.
struct MetricsFoot {
  std::vector<BonePoint> points;
};

// A planted interval of a foot: frames first..last inclusive (indices into the frames).
struct FootContact {
  int foot = 0;  // index into MotionMetricsInput::feet
  int first = 0;
  int last = 0;
};

// A leg for the over-extension ratio |hip - ankle| / (rest thigh + rest shin length), where the
// rest lengths come from the skeleton's rest pose. 1 is a straight leg at rest bone lengths; above
// 1 the bones are stretched.
struct MetricsLeg {
  int hip = -1;
  int knee = -1;
  int ankle = -1;
};

// A goal for a bone point: per frame a model-space position; frames whose position has a NaN
// component have no goal. `positions` is empty or one entry per frame.
struct MetricsTarget {
  BonePoint point;
  std::vector<Vec3> positions;
};

struct MotionMetricsInput {
  const Skeleton* skeleton = nullptr;
  std::span<const Transform> frames;  // times.size() × joint_count local poses, frame-major
  std::span<const float> times;       // strictly increasing, seconds
  // The source clip the motion was made from, for the deviation metric: the same frame count and
  // skeleton; empty skips the metric (deviation fields stay 0).
  std::span<const Transform> source_frames;
  bool looping = false;  // see the header comment

  MetricsGround ground;
  // The surface the feet stand on (a plane or a heightfield), or null for ground's plane. When
  // set, a point's height (penetration, float) is p.y - surface->height_at(g.x, g.z), the
  // surface sampled below its ground-frame position g = p - velocity * (t - times.front()), and
  // horizontal is the XZ plane: ground.height and ground.normal are not used, ground.velocity is
  // (its Y component ignored). Not owned.
  const Ground* surface = nullptr;
  std::vector<MetricsFoot> feet;
  std::vector<FootContact> contacts;
  std::vector<MetricsLeg> legs;
  std::vector<MetricsTarget> targets;
  // Bone-length change ignores bones whose rest length is below this (metres): a joint at its
  // parent's origin has no length to change.
  float min_bone_length = 1e-4f;
};

// One contact after looping contacts were merged.
struct ContactMetrics {
  int foot = 0;
  int first = 0;
  int last = 0;          // < first when the contact wraps around the end of a looping clip
  float skate = 0.0f;    // horizontal travel of the contact point in the ground frame, metres
  float max_float = 0.0f;  // highest height of the contact point above the ground, metres (>= 0)
};

struct MotionMetrics {
  std::vector<ContactMetrics> contacts;  // in input order (a merged contact at its first part)
  float total_skate = 0.0f;              // sum of the contacts' skate, metres

  // Deepest point of any foot point below the ground over all frames, metres (>= 0).
  float max_penetration = 0.0f;
  int max_penetration_frame = -1;
  // Highest contact point above the ground while planted, over all contacts, metres (>= 0).
  float max_float = 0.0f;

  // Distance from a target's bone point to its goal, metres, over frames that have a goal.
  float max_target_error = 0.0f;
  float mean_target_error = 0.0f;

  // Peak angular acceleration of a joint's local (parent-relative) rotation, rad/s^2: the change
  // of angular velocity between consecutive frame pairs over the mean of their durations, where
  // the angular velocity of a pair is the rotation vector of q[f+1] * q[f]^-1 over its duration.
  float peak_angular_acceleration = 0.0f;
  int peak_acceleration_joint = -1;
  int peak_acceleration_frame = -1;

  // Angle between the local rotation of each joint and the source's, over all frames and joints.
  float mean_rotation_deviation = 0.0f;
  float max_rotation_deviation = 0.0f;

  float max_leg_extension = 0.0f;  // largest over-extension ratio over legs and frames
  int max_leg_extension_frame = -1;

  // Largest |model-space length / rest length - 1| of a bone (joint to its parent's origin).
  float max_bone_length_change = 0.0f;
  int max_bone_length_change_joint = -1;
};

// Computes every metric; an Error names the first invalid field (sizes, indices, times).
Result<MotionMetrics> compute_motion_metrics(const MotionMetricsInput& input);

}  // namespace ikg
