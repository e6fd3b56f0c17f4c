// Foot contacts: when each foot of a clip is planted, found from the whole clip's motion, the
// walking speed of an in-place clip, and the legs of a skeleton guessed from its shape.
//
// Offline analysis (issue 6), like motion_metrics.h: deterministic, not allocation-free, no graph
// types. Frames are local poses, flat and frame-major (times.size() × joint_count, as
// ikg::BakedClip::frames); positions are in model space, metres; times in seconds.
#pragma once

#include <span>
#include <vector>

#include "ikg/runtime/motion_metrics.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg {

// When a foot counts as planted. A foot is planted at a frame when its first point, the contact
// point (the ankle: the joint foot planting holds), is low — its height above the ground,
// measured from the lowest height it reaches over the clip, is at most max_height, so an ankle
// 8 cm above the sole needs no setting — and slow: its horizontal speed in the ground frame is at
// most max_speed. Once planted, it stays planted until height or speed exceeds
// (1 + hysteresis) × its threshold. The foot's other points (toes) do not take part: a heel-off
// is still a contact of the ankle until the ankle leaves.
struct ContactDetectionSettings {
  float max_height = 0.04f;    // metres above the point's lowest height in the clip; > 0
  float max_speed = 0.35f;     // metres per second, horizontal, ground frame; > 0
  float hysteresis = 0.5f;     // >= 0
  // Seconds; shorter contacts are dropped, except those cut by the ends of a clip that does not
  // loop (they may be longer than what is seen). >= 0
  float min_duration = 0.1f;
  float max_gap = 0.05f;       // seconds; a shorter gap between two contacts of a foot is closed
};

// A planted interval of one foot: frames first..last inclusive. In a looping clip a contact that
// runs over the end into frame 0 is one contact with last < first (as ContactMetrics).
struct DetectedContact {
  int foot = 0;  // index into the feet given
  int first = 0;
  int last = 0;
};

struct ContactDetectionInput {
  const Skeleton* skeleton = nullptr;
  std::span<const Transform> frames;  // times.size() × joint_count local poses, frame-major
  std::span<const float> times;       // strictly increasing, at least 2
  // The clip loops: its last frame repeats the first (glTF convention); contacts may wrap.
  bool looping = false;
  // How far a looping clip travels over one loop (root motion), model space: its last frame is
  // its first moved by this, so the seam's speeds are taken across it. Zero in place.
  Vec3 loop_travel = Vec3::Zero();
  MetricsGround ground;  // plane and ground-frame velocity (estimate_ground_velocity)
  std::vector<MetricsFoot> feet;
  ContactDetectionSettings settings;
};

// The contacts of every foot, sorted by foot then first frame. An Error names the first invalid
// field (sizes, joint indices, times, settings).
Result<std::vector<DetectedContact>> detect_foot_contacts(const ContactDetectionInput& input);

// The velocity of the ground frame (MetricsGround::velocity) of a clip, in model space, m/s,
// horizontal. An in-place clip, whose stance feet slide backwards under a body that stays put,
// gives that sliding velocity: the median over frames of the horizontal velocity of the lowest
// foot's contact point. A root-motion clip gives zero: its body (the feet's mean travel over the
// clip) moves at least half as fast as the stance feet move relative to it, however much the
// stance feet slide. input.ground.velocity is ignored.
Result<Vec3> estimate_ground_velocity(const ContactDetectionInput& input);

// Contacts as motion_metrics.h takes them: a wrapping contact becomes its two parts (first..end,
// 0..last), which compute_motion_metrics merges back when MotionMetricsInput::looping.
std::vector<FootContact> metrics_contacts(std::span<const DetectedContact> contacts,
                                          int frame_count);

// Whether the first and last frames are the same pose (every joint within 1e-4 rad and 1e-5 m
// plus 1e-5 relative): such a clip loops.
bool frames_loop(std::span<const Transform> frames, int joint_count);

// How a clip loops: in place (frames_loop), or with root motion, its last frame its first moved
// by one horizontal travel: every joint keeps its model-space rotation (within 1e-4 rad) and
// either stays or, with everything below it, moves by that travel (within 1e-5 m plus 1e-5
// relative). Such a clip's poses repeat each cycle while its root walks on. A contact over the
// seam of a travelling loop stands on the ground at both of its ends, so the travel counts only
// where the ground is the same one travel on: not on a heightfield, on a plane only when the
// travel runs along it. `ground` null: the level plane.
struct ClipLoop {
  bool looping = false;
  Vec3 travel = Vec3::Zero();  // model space, horizontal (+Y up); zero for a loop in place
};
ClipLoop clip_loop(const Skeleton& skeleton, std::span<const Transform> frames,
                   const Ground* ground = nullptr);

// A leg found from the skeleton's shape: a chain from a branching joint down to a leaf whose
// rest-pose model height is within 15% of the skeleton's height span from its lowest joint (a
// foot or paw). Chains of 4 or more joints end hip, knee, ankle, toe; chains of 3 have no toe.
struct GuessedLeg {
  int hip = -1;
  int knee = -1;
  int ankle = -1;
  int toe = -1;  // -1: none
};

// Every leg, in joint order of the ankle; empty when the shape has none.
std::vector<GuessedLeg> guess_legs(const Skeleton& skeleton);

}  // namespace ikg
