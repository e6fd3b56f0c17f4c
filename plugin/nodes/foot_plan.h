// FootPlan: when and where each foot of a clip is planted, worked out once at compile from the
// whole clip (look ahead and behind), then looked up per frame by FootPlant and FootContacts.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "ikg/graph/node.h"
#include "ikg/runtime/clip.h"
#include "ikg/runtime/foot_contacts.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/skeleton.h"

namespace ikg::ik::nodes {

enum class GroundMotion : std::int32_t { automatic = 0, none = 1, given = 2 };
enum class PlantAt : std::int32_t { start = 0, mean = 1 };

// A contact written in the graph file: seconds of clip time; end < start wraps over the end of a
// looping clip.
struct GivenContact {
  int foot = 0;
  float start = 0.0f;
  float end = 0.0f;
};

struct FootPlanSettings {
  ContactDetectionSettings detection;
  // Seconds of easing between the source and the planted foot, before a contact starts and after
  // it ends (shortened to half the gap when two contacts of a foot are closer).
  float blend_time = 0.15f;
  PlantAt plant_at = PlantAt::start;
  GroundMotion motion = GroundMotion::automatic;
  Vec3 velocity = Vec3::Zero();  // GroundMotion::given, m/s, model space (horizontal part used)
  float source_ground = 0.0f;    // height of the flat ground the source clip walks on, +Y up
  // The ground the feet are planted on, for clip_loop: a root-motion loop is planned as a loop
  // only where a loop's travel on the ground is the same ground. Null: level. Not owned.
  const Ground* ground = nullptr;
};

// One contact of a foot. Inside [start, end] the foot is planted (weight 1); the weight eases in
// over ease_in seconds before it and out over ease_out after it.
struct PlannedContact {
  // Where the foot is held from: a contact written while the source foot still swings starts
  // where the source foot lands in it (plan_feet).
  float start = 0.0f;
  float end = 0.0f;  // < start: wraps over the seam of a looping clip
  // The start written in the graph (its contacts), which `start` is later than when the contact
  // is held from the landing; -1 for a detected contact.
  float written_start = -1.0f;
  float ease_in = 0.0f;
  float ease_out = 0.0f;
  // The planted position in the ground frame (the source's model space moving with the ground:
  // p - velocity * (t - start_time), t unwrapped across the seam), and the source's height of the
  // contact point above its ground there.
  Vec3 ground_position = Vec3::Zero();
  // How far the planted foot stands above the source's height over the terrain, the same all
  // through the contact (plan_terrain_rise): 0 on flat ground.
  float rise = 0.0f;
  // How far plan_terrain_rise moved the planted position along the foot so that the sole rests
  // on one tread (max_tread_shift); 0 when it did not.
  float tread_shift = 0.0f;
  // The planted position less the source's contact point where the contact starts (arrival) and
  // where it ends (departure), ground frame; arrival is zero with plant_at start. The swings carry
  // these (swing_offset), so that the ease windows bridge only the source's slide within them and
  // the rest is spread over the whole swing; FootPlant keeps of a departure only its part toward
  // the hip (keep_departures_toward_hips), and its ease-out bridges the rest.
  Vec3 arrival_offset = Vec3::Zero();
  Vec3 departure_offset = Vec3::Zero();
};

struct FootPlan {
  std::vector<std::vector<PlannedContact>> contacts;  // per foot, by start
  Vec3 velocity = Vec3::Zero();  // ground-frame velocity, model space, horizontal, m/s
  float start_time = 0.0f;       // the clip's first frame time
  float period = 0.0f;           // duration of the loop (last - first frame time)
  // First and last frames agree, or agree but for a horizontal travel of the whole body (root
  // motion): every joint that moves over the loop moves by loop_travel.
  bool looping = false;
  // Model space, horizontal: how far a looping clip travels over one loop, so that whatever is
  // reached across the seam (a contact's planted point, a swing's end) lies that far on, one loop
  // later. Zero in place.
  Vec3 loop_travel = Vec3::Zero();
  // Per foot: the contact point at the clip's first and last analysed frames, ground frame (where
  // a swing of a clip that does not loop comes from before the first contact, or goes after the
  // last).
  std::vector<Vec3> first_position;
  std::vector<Vec3> last_position;
};

// Where one foot stands at a time t.
struct FootAtTime {
  float weight = 0.0f;   // plant weight, 0..1, smooth
  bool planted = false;  // inside a contact: weight 1
  int contact = -1;      // the contact the weight belongs to, -1 when weight is 0
  // t moved by whole periods so that it is continuous from `contact`'s ease-in through its
  // ease-out (a contact that wraps over the seam): the time for the ground frame.
  float contact_time = 0.0f;
  // Whole loops from t to contact_time (1: the contact began before the seam and t is past it;
  // -1: t is before the seam and the contact begins past it): planted_in_model moves the point
  // back by that many loops' travel.
  int contact_cycle = 0;
  // The swing's ends: the contact before t and the one after it (both the contact t is inside).
  // In a loop they are cyclic, and previous_cycle / next_cycle say in which loop they lie (-1: the
  // one before, 1: the one after), so their ground positions move by -velocity * period per
  // loop. -1 when there is none (a clip that does not loop): the swing then runs from the clip's
  // first frame, or to its last.
  int previous = -1;
  int next = -1;
  int previous_cycle = 0;
  int next_cycle = 0;
  float swing = 0.0f;  // 0 at previous's end (or the clip's start), 1 at next's start (or its end)
};

// Where the swing of `at` comes from and goes to, ground frame: the neighbouring contacts'
// planted positions moved to their loop, or the foot's own position at the clip's ends.
Vec3 swing_from(const FootPlan& plan, int foot, const FootAtTime& at);
Vec3 swing_to(const FootPlan& plan, int foot, const FootAtTime& at);
// The planned rises of those two contacts (0 at the clip's ends), which the swing eases between.
float rise_from(const FootPlan& plan, int foot, const FootAtTime& at);
float rise_to(const FootPlan& plan, int foot, const FootAtTime& at);
// How far the foot's swing at `at` is moved off the source, ground frame: from the previous
// contact's departure_offset to the next one's arrival_offset, eased by the swing's quintic (zero
// at the clip's ends). Inside a contact it is that contact's departure_offset.
Vec3 swing_offset(const FootPlan& plan, int foot, const FootAtTime& at);

// Analyses the clip (bound to the skeleton) at its key rate: contacts from detect_foot_contacts
// or the given ones (a foot with given contacts is not detected), the ground velocity, and the
// planted positions. feet: the contact point of each foot (the ankle). An Error is one line.
Result<FootPlan> plan_feet(const Skeleton& skeleton, const Clip& clip, std::span<const int> feet,
                           std::span<const GivenContact> given, const FootPlanSettings& settings);

// The bones of one foot the terrain must not swallow.
struct FootBones {
  int contact = -1;  // the point held on the ground (the ankle or the toe)
  int ankle = -1;
  int toe = -1;  // -1: none
};

struct TerrainRiseSettings {
  float source_ground = 0.0f;  // FootPlanSettings::source_ground
  // FootPlant's hold_height: the planted foot keeps its planted height, not the source's.
  bool hold_height = false;
  // How far a planted foot turns to the slope (FootPlant's align_weight). A linked input may vary
  // per frame: both ends of its range are tried.
  float align_min = 1.0f;
  float align_max = 1.0f;
  // How far (metres) the planted position may move along the foot, forwards or
  // backwards, so that the whole sole rests on one tread at the source's height above it instead
  // of rising onto the next (FootPlant's max_tread_shift); 0: off.
  float max_tread_shift = 0.0f;
  // The rise still counted as resting on the tread (terrain texels are bilinear: an edge is a
  // ramp one texel wide).
  float rise_tolerance = 5e-4f;
};

// Sets each contact's rise: the least height its planted foot must stand above the source's
// height over the terrain so that the ankle and the toe, the foot turned to the slope as the leg
// will turn it, are on or above `ground` at every moment of the contact. The whole contact is
// known, so the foot stands at one height through it rather than rising per frame, where an edge
// reaches it (a pop). Time is sampled at twice the clip's key rate (at least 60 per second) and at
// both ends of the contact. Where a move of the planted position along the foot by at most
// max_tread_shift needs no rise, the contact is moved instead (the least such move).
void plan_terrain_rise(FootPlan& plan, const Skeleton& skeleton, const Clip& clip,
                       std::span<const FootBones> feet, const Ground& ground,
                       const TerrainRiseSettings& settings);

// A contact's planted position in the source's model space at `contact_time` (FootAtTime's): the
// ground frame carried along by the ground's travel since the clip's first frame, and, `cycle`
// loops away across the seam of a travelling loop (FootAtTime::contact_cycle), back by their
// travel, as the clip's model space jumps back at the seam.
inline Vec3 planted_in_model(const FootPlan& plan, const PlannedContact& contact,
                             float contact_time, int cycle) {
  Vec3 p = contact.ground_position + plan.velocity * (contact_time - plan.start_time);
  if (cycle != 0 && plan.loop_travel != Vec3::Zero())
    p -= plan.loop_travel * static_cast<float>(cycle);
  return p;
}

// Each contact's departure_offset less its part that points horizontally away from the foot's
// hip where the contact ends. There the source leg pushes off behind the body, nearly straight: a
// foot carried further from the hip through the swing stretches that knee as the foot lifts (a
// written contact ending before the source's, plant_at mean: up to 1.19x the source's pops),
// while the ease-out window, which bridges the part taken out, puts the foot back on the source
// by then. The part toward the hip bends the knee and is carried: bridged in blend_time, its ease
// ends where the source pushes off (the in-place walker, plant_at start: 1.104x).
// feet and hips: the contact point and hip of each foot.
void keep_departures_toward_hips(FootPlan& plan, const Skeleton& skeleton, const Clip& clip,
                                 std::span<const int> feet, std::span<const int> hips);

// The knee's hinge axis in the knee's own frame, over the whole clip: the mean normal of the
// hip -> knee -> ankle plane, each frame weighted by the sine of its bend (a straight leg's plane
// is noise). Its sign follows the bend: hip->knee x knee->ankle. Zero when the leg never bends.
Vec3 knee_hinge(const Skeleton& skeleton, const Clip& clip, int hip, int knee, int ankle);

// Allocation-free lookup for frame time t.
FootAtTime foot_at(const FootPlan& plan, int foot, float t) noexcept;

// The parameters shared by FootPlant and FootContacts (detection, blending, ground motion), and
// their binding; the clip is the node's `clip` parameter or the clip being baked.
std::vector<PinDesc> plan_params();
// The `contacts` List parameter: {foot (Int index into the feet), start, end} in seconds.
PinDesc given_contacts_param();
FootPlanSettings compile_plan_settings(NodeCompileContext& ctx);
std::vector<GivenContact> compile_given_contacts(NodeCompileContext& ctx, int foot_count,
                                                 const Clip* clip);
// The clip the plan follows: the `clip` parameter (a name or an index) or the clip being baked;
// nullptr after reporting why not.
const Clip* compile_plan_clip(NodeCompileContext& ctx);

// Curves planned over the whole clip (the pelvis drop, a swing's clearance over edges), sampled
// at equal steps from the clip's start; in a looping clip the last sample is the first.
//
// A smooth curve never below `need`: the need widened to its maximum over +-w samples, then eased
// by a kernel shaped like the quintic's slope, so each step of it becomes smoothstep01 over 2w
// samples (C2). Cyclic when `looping`.
std::vector<float> smooth_envelope(const std::vector<float>& need, int w, bool looping);
// Such a curve at time t: linear between its samples (`step` seconds apart from `start`), wrapped
// in a loop, clamped otherwise. 0 for an empty curve. Allocation-free.
float sample_curve(std::span<const float> curve, float start, float step, bool looping,
                   float t) noexcept;

// 0 at x <= 0, 1 at x >= 1, smooth between: zero slope and zero curvature at both ends, so a
// blend through it adds no jump in acceleration (no pop) where it starts or stops.
inline float smoothstep01(float x) {
  x = x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x);
  return x * x * x * (x * (6.0f * x - 15.0f) + 10.0f);
}

}  // namespace ikg::ik::nodes
