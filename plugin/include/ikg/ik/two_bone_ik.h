// TwoBoneIK: the analytic (law of cosines) solver for a root -> mid -> tip limb.
#pragma once

#include <numbers>

#include "ikg/ik/chain.h"

namespace ikg::ik {

// How the bend plane (the side the knee or elbow points to) is chosen.
enum class BendSource : std::uint8_t {
  incoming,      // keep the incoming pose's bend plane
  pole_vector,   // bend toward pole_ms, a model-space direction from the root
  joint_target,  // bend toward pole_ms, a model-space position (Unreal's JointTarget)
};

// What a TwoBoneIK run did. The corrections are post-multiplied onto the joints' local
// rotations: new_local.rotation = local.rotation * correction. They are rotations of the joint's
// own frame, so they stay right when twist joints sit between root, mid and tip. Each has w >= 0
// (the short way round), so a correction changes continuously with the target.
struct TwoBoneIKOutput {
  Quat root_correction = Quat::Identity();
  Quat mid_correction = Quat::Identity();
  Quat tip_correction = Quat::Identity();
  // Stretch: multiply the local translations of the joints after the root up to and including the
  // tip (mid, tip and any twist joints between) by this. 1 without stretch.
  float stretch_scale = 1.0f;
  // The bend direction of the result (unit, model space, perpendicular to root -> tip): feed it
  // back as previous_bend_ms next frame so the flip guard can keep the bend continuous.
  Vec3 bend_direction_ms = Vec3::Zero();
  float distance_ms = 0.0f;       // tip to target after the solve, model space, metres
  bool reached = false;           // distance_ms <= reach_tolerance * chain length (model space)
  bool flip_guard_acted = false;  // the pole's bend was replaced by the other analytic solution
  bool soften_acted = false;      // the target was pulled in by the soft approach to extension
  bool stretch_acted = false;     // stretch_scale > 1
};

// The job. Fill the inputs, call validate() once when the bones are bound (and whenever settings
// change), then run() per frame. run() allocates nothing and never produces NaN for inputs that
// pass validate(): a target at the root, zero-length bones, a pole on the chain's line and
// unreachable targets all give finite, continuous results.
//
// Space: the solve happens in root space, the space of the root joint's parent. The root's parent
// may be any invertible affine map (translated, rotated, non-uniformly scaled, mirrored): targets
// and poles are mapped into root space by its inverse, so reaching, bone lengths in the parent's
// metric, and "the knee lies in the pole plane" hold exactly in model space too (affine maps keep
// planes planes). Inside the limb (root, mid and the joints between) scales are assumed uniform.
struct TwoBoneIK {
  // --- chain -----------------------------------------------------------------------------------
  // Model matrix of the root's parent: root space -> model space. Affine, invertible. Default I.
  Mat4 root_parent_ms = Mat4::Identity();
  // The root's local transform (relative to its parent).
  LocalTransform root_local;
  // The mid joint relative to the root's frame: mid's local transform, or the product of the
  // locals from the root's child down to mid when twist joints sit between.
  LocalTransform mid_in_root;
  // The tip relative to the mid's frame, built the same way.
  LocalTransform tip_in_mid;

  // --- effector --------------------------------------------------------------------------------
  // Where the tip should go, model space, metres.
  Vec3 target_ms = Vec3::Zero();
  // Blend from the input pose (0) to the full position solve (1). Range [0, 1]. Default 1.
  float position_weight = 1.0f;
  // The tip's target rotation, model space; read when tip_rotation is match_target. Unit.
  Quat target_rotation_ms = Quat::Identity();
  // What the tip's rotation does. Default keep_local (the tip turns with the mid).
  TipRotation tip_rotation = TipRotation::keep_local;
  // Blend of the tip rotation from keep_local (0) to tip_rotation (1). Range [0, 1]. Default 1.
  float rotation_weight = 1.0f;

  // --- bend ------------------------------------------------------------------------------------
  BendSource bend_source = BendSource::incoming;
  // Pole direction (pole_vector) or joint-target position (joint_target), model space.
  Vec3 pole_ms = Vec3::UnitZ();
  // Blend of the bend direction from the incoming pose's plane (0) to the pole's (1). [0, 1].
  float pole_weight = 1.0f;
  // Near the pole line (root -> target almost parallel to root -> pole) the pole's plane is
  // undefined and spins fast; within this angle, radians, the pole's influence fades smoothly to
  // the incoming pose's plane (the test compares sines, sin a ~ a). Range [0, pi/2]; 0 disables
  // the fade. Default 0.15 (8.6 degrees).
  float pole_fade_angle = 0.15f;
  // Flip guard: of the two analytic solutions (knee on the pole's side or the opposite side),
  // keep the one continuous with the reference bend: previous_bend_ms when given, else the
  // incoming pose's bend. Without a previous bend, a pole more than 90 degrees away from the
  // incoming bend reads as a flip: pass the previous result, or switch the guard off. Default on.
  bool flip_guard = true;
  // The previous frame's TwoBoneIKOutput::bend_direction_ms, model space, or nullptr.
  const Vec3* previous_bend_ms = nullptr;
  // Extra rotation of the bend plane about the root -> target axis, radians, right-handed.
  float twist_angle = 0.0f;

  // --- reach -----------------------------------------------------------------------------------
  // Soften: beyond soften * reach the tip approaches full extension asymptotically (ozz's idea),
  // so the knee never snaps straight. Range (0, 1]; 1 disables. Typical 0.97. Default 1.
  float soften = 1.0f;
  // Stretch: when the target is farther than stretch_start * reach, the bones lengthen so the
  // limb keeps that ratio of extension, up to stretch_max_scale. Off by default.
  bool stretch = false;
  float stretch_start = 1.0f;      // range (0, 1]
  float stretch_max_scale = 1.2f;  // range [1, 10]
  // Never extend the limb beyond the incoming pose's own root -> tip distance (keeps an
  // animator's bent knee bent). Off by default.
  bool cap_at_input_extension = false;
  // reached means distance_ms <= reach_tolerance * chain length (model space). Range > 0.
  float reach_tolerance = 1e-5f;

  // --- hinge -----------------------------------------------------------------------------------
  // (Last, so the settings above keep the layout run()'s screen loads them by.)
  // The mid joint's hinge (a knee's or an elbow's axis): a direction in the mid's own frame (the
  // frame mid_in_root.rotation turns into the root's), or nullptr. Given, the mid turns about it
  // (made perpendicular to the upper bone) and the incoming bend side is the one it defines; the
  // incoming triangle's plane is noise when the incoming limb is nearly straight, and a knee
  // turning about it there pops. Its sign says which way the limb folds: a turn about +hinge
  // swings the lower bone toward hinge x upper bone. A hinge along a bone falls back to the
  // triangle. When the lower bone is not perpendicular to the hinge the full reach is a little
  // shorter than the bone lengths' sum. Default nullptr.
  const Vec3* mid_hinge = nullptr;

  // Rules checked, in order: every number finite; rotations unit (|q| within 1e-3 of 1);
  // root_parent_ms affine (last row 0 0 0 1) with |det| > 1e-12; weights in [0, 1];
  // pole_fade_angle in [0, pi/2]; soften in (0, 1]; stretch_start in (0, 1];
  // stretch_max_scale in [1, 10]; reach_tolerance > 0; previous_bend_ms and mid_hinge finite
  // when given.
  IkStatus validate() const;

  // Solves. Returns validate()'s status, or IkError::overflow when finite inputs overflow the
  // solve's float arithmetic (a target or pole ~1e19 away, or brought there by a parent that
  // magnifies); on failure `out` holds identity corrections, never NaN or infinity.
  IkStatus run(TwoBoneIKOutput& out) const;

  // run() on its one general path, which every case takes. run() takes a shorter one in the common
  // case (a bent limb, a full-weight pole or the incoming plane, no hinge, cap, twist, partial
  // weights or tip rotation) that must give the same bits; tests hold the two against each other.
  IkStatus run_reference(TwoBoneIKOutput& out) const;
};

}  // namespace ikg::ik
