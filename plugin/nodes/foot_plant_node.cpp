// FootPlant node: feet held where the whole clip says they are planted, on a plane or a
// heightfield, with the pelvis lowered or raised so the legs reach, legs solved by ik::TwoBoneIK
// (or the targets handed to FullBodyIK). Contacts, planted positions and the pelvis drop are
// planned once at compile (foot_plan.h); a frame looks them up and solves, allocating nothing.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "foot_plan.h"
#include "ground_params.h"
#include "ikg/graph/baker.h"
#include "ikg/graph/skeletal_control.h"
#include "ikg/ik/nodes.h"
#include "ikg/ik/two_bone_ik.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/sampling.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

constexpr int reported_feet = 4;  // feet with their own output pins
enum OutputMode : std::int32_t { in_place = 0, root_motion = 1 };
enum Legs : std::int32_t { two_bone = 0, targets_only = 1 };
enum KneeAxis : std::int32_t { knee_from_clip = 0, knee_incoming = 1 };
enum PlanFrom : std::int32_t { plan_from_clip = 0, plan_from_incoming = 1 };

// The leg of one foot, bound at compile.
struct Leg {
  int hip = -1;
  int knee = -1;
  int ankle = -1;
  int toe = -1;
  int contact = -1;             // the point held on the ground: the ankle or the toe
  std::vector<int> knee_path;   // hip's child ... knee
  std::vector<int> ankle_path;  // knee's child ... ankle
  Vec3 hinge = Vec3::Zero();    // the knee's axis in its own frame (knee_axis clip); zero: none
};

// Per instance: the solver job per leg, the previous bend for its flip guard, and this frame's
// targets (sized at make_state).
struct FootPlantState final : NodeState {
  TwoBoneIK job;
  TwoBoneIKOutput out;
  std::vector<Vec3> previous_bend;
  std::vector<std::uint8_t> has_previous_bend;
  std::vector<Vec3> target;
  std::vector<float> weight;
  std::vector<std::uint8_t> planted;
  std::vector<float> written_start;  // the planted contact's written start, -1: none
  std::vector<Vec3> normal;
  std::vector<float> guard_lift;  // how far the last guard lifted each foot this frame
};

// Rotation taking unit a onto unit b along the shortest arc (identity for a == b).
Quat arc(const Vec3& a, const Vec3& b) {
  Quat q = Quat::FromTwoVectors(a, b);
  return q.coeffs().allFinite() ? q.normalized() : Quat(Quat::Identity());
}

std::vector<PinDesc> foot_outputs() {
  std::vector<PinDesc> out;
  for (int k = 1; k <= reported_feet; ++k) {
    const std::string n = std::to_string(k);
    out.push_back({.name = "contact_" + n,
                   .type = PinType::bool_,
                   .doc = "feet[" + std::to_string(k - 1) + "] is planted (weight 1) this frame"});
    out.push_back({.name = "weight_" + n,
                   .type = PinType::float_,
                   .units = "1",
                   .doc = "its plant weight: 0 in the swing, easing to 1 over blend_time"});
    out.push_back({.name = "target_" + n,
                   .type = PinType::vec3,
                   .units = model_length_units,
                   .doc = "where its ankle goes, component space (for FullBodyIK's target_k)"});
    out.push_back({.name = "normal_" + n,
                   .type = PinType::vec3,
                   .units = "1",
                   .doc = "the ground normal below it (for FullBodyIK's align_to_k)"});
    out.push_back({.name = "written_start_" + n,
                   .type = PinType::float_,
                   .units = "s",
                   .doc = "while it is planted in a contact written in the graph: the start "
                          "written (the contact is held from the source's landing when that is "
                          "later); -1 otherwise"});
  }
  return out;
}

class FootPlantNode final : public SkeletalControl {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d = [] {
      NodeDescriptor n{
          .type = "FootPlant",
          .category = "IK",
          .doc =
              "Holds each foot where the whole clip says it is planted, on a plane or a "
              "heightfield, lowers the pelvis so the legs reach, and solves the legs",
          .inputs = input_pins({
              {.name = "align_weight",
               .type = PinType::float_,
               .default_value = 1.0f,
               .min = 0.0f,
               .max = 1.0f,
               .units = "1",
               .doc = "how far a planted foot turns from the source's pitch to the ground's slope"},
          }),
          .outputs = output_pins(concat(
              foot_outputs(),
              {
                  {.name = "planted_feet",
                   .type = PinType::int_,
                   .doc = "how many feet are planted (weight 1) this frame"},
                  {.name = "pelvis_offset",
                   .type = PinType::float_,
                   .units = model_length_units,
                   .doc = "how far the pelvis moved up (+) or down (-) this frame"},
                  {.name = "ground_velocity",
                   .type = PinType::vec3,
                   .units = model_speed_units,
                   .doc = "the source's ground-frame velocity: zero for root motion, the stance "
                          "feet's sliding velocity for an in-place clip"},
                  {.name = "output_velocity",
                   .type = PinType::vec3,
                   .units = model_speed_units,
                   .doc = "the output's ground-frame velocity: ground_velocity in place, zero "
                          "once converted to root motion"},
              })),
          .params = concat(
              std::vector<PinDesc>{
                  {.name = "feet",
                   .type = PinType::list,
                   .doc = "the feet, any number: each an ankle with its knee and hip",
                   .fields =
                       {
                           {.name = "bone",
                            .type = PinType::bone,
                            .doc = "the ankle: the legs' IK tip, and by default the point held "
                                   "on the ground"},
                           {.name = "toe",
                            .type = PinType::bone,
                            .default_value = std::string(),
                            .doc = "the toe or ball, for the report's penetration check"},
                           {.name = "contact",
                            .type = PinType::enum_,
                            .default_value = std::string("ankle"),
                            .doc = "the point found planted and held on the ground: the ankle, "
                                   "or the toe (the ankle then moves with it, so the heel can "
                                   "lift about a planted toe); toe needs the foot's toe",
                            .enum_values = {"ankle", "toe"}},
                           {.name = "knee",
                            .type = PinType::bone,
                            .default_value = std::string(),
                            .doc = "default: the ankle's parent"},
                           {.name = "hip",
                            .type = PinType::bone,
                            .default_value = std::string(),
                            .doc = "default: the knee's parent"},
                       }},
                  given_contacts_param(),
              },
              concat(
                  plan_params(),
                  {
                      {.name = "legs",
                       .type = PinType::enum_,
                       .default_value = std::string("two_bone"),
                       .doc = "solve each leg with TwoBoneIK, or only compute the targets "
                              "(target_k, weight_k, normal_k) for a FullBodyIK after it",
                       .enum_values = {"two_bone", "targets_only"}},
                      {.name = "plan_from",
                       .type = PinType::enum_,
                       .default_value = std::string("clip"),
                       .doc = "what the contacts, plants and pelvis drop are planned from: the "
                              "clip (`clip`, or the one baked), or the pose reaching the node over "
                              "the whole clip, so that nodes before it that move the legs are "
                              "followed (`clip` must then be left out)",
                       .enum_values = {"clip", "incoming"}},
                      {.name = "knee_axis",
                       .type = PinType::enum_,
                       .default_value = std::string("clip"),
                       .doc = "the axis TwoBoneIK turns each knee about: the knee's hinge found "
                              "over the whole clip (stable where the source leg is nearly "
                              "straight), or the incoming pose's hip-knee-ankle plane per frame",
                       .enum_values = {"clip", "incoming"}},
                      {.name = "output",
                       .type = PinType::enum_,
                       .default_value = std::string("in_place"),
                       .doc = "in_place: stance feet move at exactly the ground velocity; "
                              "root_motion: the root travels at the walking speed and "
                              "planted feet stand still",
                       .enum_values = {"in_place", "root_motion"}},
                      {.name = "root",
                       .type = PinType::bone,
                       .default_value = std::string(),
                       .doc = "the joint that carries root motion; default: the skeleton's "
                              "first root"},
                      {.name = "pelvis",
                       .type = PinType::bone,
                       .default_value = std::string(),
                       .doc = "the joint moved up and down; default: the lowest common "
                              "ancestor of the hips"},
                      {.name = "adjust_pelvis",
                       .type = PinType::bool_,
                       .default_value = true,
                       .doc = "lower the pelvis so planted legs reach, raise it with the ground"},
                      {.name = "max_pelvis_drop",
                       .type = PinType::float_,
                       .default_value = 0.5f,
                       .min = 0.0f,
                       .max = 1.0f,
                       .units = "1",
                       .doc = "a leg lowers the pelvis by at most this fraction of its length"},
                      {.name = "shift_pelvis",
                       .type = PinType::bool_,
                       .default_value = false,
                       .doc = "move the pelvis sideways (horizontally) toward planted feet "
                              "their legs cannot reach within max_extension, before lowering it "
                              "for what is left"},
                      {.name = "max_extension",
                       .type = PinType::float_,
                       .default_value = 0.98f,
                       .min = 0.5f,
                       .max = 1.0f,
                       .units = "1",
                       .doc = "a leg reaches at most this fraction of its length (or the "
                              "source's own extension when straighter): beyond, the pelvis "
                              "lowers"},
                      {.name = "soften",
                       .type = PinType::float_,
                       .default_value = 1.0f,
                       .min = 0.5f,
                       .max = 1.0f,
                       .units = "1",
                       .doc = "TwoBoneIK's soften: beyond this fraction of a leg's reach the "
                              "ankle eases into full extension (no knee pop) and falls short of "
                              "its target by up to a few mm; 1: off"},
                      {.name = "max_tread_shift",
                       .type = PinType::float_,
                       .default_value = 0.025f,
                       .min = 0.0f,
                       .max = 1.0f,
                       .units = model_length_units,
                       .doc = "on a heightfield, a planted foot whose sole lies over two treads "
                              "moves along itself by at most this, forwards or backwards, to rest "
                              "on one tread at the source's height above it, instead of rising "
                              "onto the higher one; 0: off"},
                      {.name = "hold_height",
                       .type = PinType::bool_,
                       .default_value = false,
                       .doc = "hold the planted height too; by default the ankle keeps the "
                              "source's height above the ground (the heel roll)"},
                  }))};
      append_ground_params(n.params, "ground_");
      return n;
    }();
    return d;
  }

  bool travels() const override {
    return output_ == root_motion && plan_.velocity.squaredNorm() > 0.0f;
  }

  std::unique_ptr<NodeState> make_state(const Skeleton&) const override {
    auto s = std::make_unique<FootPlantState>();
    const std::size_t n = legs_.size();
    s->previous_bend.assign(n, Vec3::Zero());
    s->has_previous_bend.assign(n, 0);
    s->target.assign(n, Vec3::Zero());
    s->weight.assign(n, 0.0f);
    s->planted.assign(n, 0);
    s->written_start.assign(n, -1.0f);
    s->normal.assign(n, Vec3::UnitY());
    s->guard_lift.assign(n, 0.0f);
    s->job.tip_rotation = TipRotation::match_target;
    s->job.bend_source = BendSource::incoming;
    s->job.flip_guard = true;
    return s;
  }

 protected:
  void compile_control(NodeCompileContext& ctx) override {
    align_weight_ = ctx.input<PinType::float_>("align_weight");
    for (int k = 0; k < reported_feet; ++k) {
      const std::string n = std::to_string(k + 1);
      contact_out_[k] = ctx.output<PinType::bool_>("contact_" + n);
      weight_out_[k] = ctx.output<PinType::float_>("weight_" + n);
      target_out_[k] = ctx.output<PinType::vec3>("target_" + n);
      normal_out_[k] = ctx.output<PinType::vec3>("normal_" + n);
      written_start_out_[k] = ctx.output<PinType::float_>("written_start_" + n);
    }
    planted_out_ = ctx.output<PinType::int_>("planted_feet");
    pelvis_out_ = ctx.output<PinType::float_>("pelvis_offset");
    ground_velocity_out_ = ctx.output<PinType::vec3>("ground_velocity");
    output_velocity_out_ = ctx.output<PinType::vec3>("output_velocity");

    legs_mode_ = ctx.param<PinType::enum_>("legs");
    const bool knee_from_clip_axis = ctx.param<PinType::enum_>("knee_axis") == knee_from_clip;
    output_ = ctx.param<PinType::enum_>("output");
    adjust_pelvis_ = ctx.param<PinType::bool_>("adjust_pelvis");
    max_extension_ = ctx.param<PinType::float_>("max_extension");
    max_pelvis_drop_ = ctx.param<PinType::float_>("max_pelvis_drop");
    shift_pelvis_ = ctx.param<PinType::bool_>("shift_pelvis");
    hold_height_ = ctx.param<PinType::bool_>("hold_height");
    max_tread_shift_ = ctx.param<PinType::float_>("max_tread_shift");
    soften_ = ctx.param<PinType::float_>("soften");
    FootPlanSettings settings = compile_plan_settings(ctx);
    source_ground_ = settings.source_ground;

    auto ground = compile_ground(ctx, "ground_");
    if (ground) ground_ = *ground;

    const Skeleton& skeleton = ctx.skeleton();
    bool ok = bind_legs(ctx);
    root_ = ctx.param<PinType::bone>("root");
    if (root_ < 0) root_ = 0;
    pelvis_ = ctx.param<PinType::bone>("pelvis");
    if (pelvis_ < 0 && !legs_.empty() && ok) {
      int common = legs_[0].hip;
      for (const Leg& leg : legs_)
        while (common >= 0 && !skeleton.is_ancestor(common, leg.hip))
          common = skeleton.parents[common];
      // The hips' own common ancestor, strictly above every hip.
      for (const Leg& leg : legs_)
        if (common == leg.hip) common = skeleton.parents[common];
      pelvis_ = common;
      if (pelvis_ < 0) ctx.error("pelvis", "the hips have no common ancestor: name the pelvis");
    }
    if (pelvis_ >= 0)
      for (std::size_t k = 0; k < legs_.size(); ++k)
        if (legs_[k].hip >= 0 && !skeleton.is_ancestor(pelvis_, legs_[k].hip))
          ctx.error("pelvis", "bone \"" + skeleton.names[pelvis_] + "\" is not above feet[" +
                                  std::to_string(k) + "]'s hip \"" + skeleton.names[legs_[k].hip] +
                                  "\"");

    const Clip* clip = nullptr;
    const bool incoming = ctx.param<PinType::enum_>("plan_from") == plan_from_incoming;
    if (incoming) {
      if (ctx.param_given("clip"))
        ctx.error("clip", "give either a clip to plan from or plan_from: incoming, not both");
      else
        clip = ctx.incoming_clip("pose", "plan_from");
    } else {
      clip = compile_plan_clip(ctx);
    }
    const std::vector<GivenContact> given =
        compile_given_contacts(ctx, static_cast<int>(legs_.size()), clip);
    if (!ok || !clip || !ground) return;
    // The pelvis drop and terrain rises sample the whole clip at twice its key rate, at least 60
    // times a second: a damaged key time (two keys 1e7 s apart) would be billions of samples.
    const float plan_rate = 2.0f * std::max(key_rate(*clip), 30.0f);
    if (auto why = bake_too_large(*clip, plan_rate, skeleton.joint_count())) {
      ctx.error(incoming ? "plan_from" : "clip",
                "clip \"" + clip->name + "\" is too long to plan over: " + *why);
      return;
    }
    std::vector<int> points;
    for (const Leg& leg : legs_) points.push_back(leg.contact);
    settings.ground = &ground_;
    auto plan = plan_feet(skeleton, *clip, points, given, settings);
    if (!plan) {
      ctx.error("feet", plan.error().message);
      return;
    }
    plan_ = std::move(*plan);
    {
      std::vector<int> hips;
      for (const Leg& leg : legs_) hips.push_back(leg.hip);
      keep_departures_toward_hips(plan_, skeleton, *clip, points, hips);
    }
    // On terrain, each contact's height is planned over the whole contact, so that a toe reaching
    // over a step's edge lifts the foot for all of it, eased in through the swing before it.
    if (ground_.kind() == Ground::Kind::heightfield) {
      std::vector<FootBones> bones;
      for (const Leg& leg : legs_) bones.push_back({leg.contact, leg.ankle, leg.toe});
      TerrainRiseSettings rise;
      rise.source_ground = source_ground_;
      rise.hold_height = hold_height_;
      rise.align_min = 0.0f;
      rise.align_max = 1.0f;
      rise.max_tread_shift = max_tread_shift_;
      if (const PinValue* align = ctx.constant("align_weight"))
        if (const float* value = std::get_if<float>(align))
          rise.align_min = rise.align_max = std::clamp(*value, 0.0f, 1.0f);
      plan_terrain_rise(plan_, skeleton, *clip, bones, ground_, rise);
    }
    if (knee_from_clip_axis)
      for (Leg& leg : legs_) leg.hinge = knee_hinge(skeleton, *clip, leg.hip, leg.knee, leg.ankle);
    {
      float align = 1.0f;
      if (const PinValue* value = ctx.constant("align_weight"))
        if (const float* constant = std::get_if<float>(value))
          align = std::clamp(*constant, 0.0f, 1.0f);
      plan_pelvis_drop(skeleton, *clip, settings.blend_time, align);
    }
  }

  // The ground the feet are planted on, for reports that measure heights on it.
  const Ground* ground() const override { return &ground_; }

  void solve(EvalContext& ctx, PoseEdit& edit, NodeState* state) const noexcept override {
    auto& s = static_cast<FootPlantState&>(*state);
    GraphPose& pose = edit.pose();
    const float t = ctx.frame().time;
    const Vec3 up = Vec3::UnitY();
    const Vec3 v = plan_.velocity;

    // Root motion: the root travels against the ground's motion, so the source's model space
    // becomes the ground frame.
    if (output_ == root_motion && v.squaredNorm() > 0.0f) {
      const int parent = pose.skeleton().parents[root_];
      Vec3 local_travel = root_travel(t);
      if (parent >= 0)
        local_travel = pose.model(parent).topLeftCorner<3, 3>().inverse() * local_travel;
      edit.set_local_translation(root_, pose.local(root_).translation + local_travel);
    }

    const auto position = [&](int joint) { return Vec3(edit.model(joint).col(3).head<3>()); };
    const float align = std::clamp(ctx.in(align_weight_), 0.0f, 1.0f);
    const std::size_t n = legs_.size();
    const FeetPlaced placed = place_feet(t, align, position, s);

    // The pelvis: with the ground (the lowest foot's offset), sideways with shift_pelvis, then
    // down by the drop planned over the whole clip, or by more where this frame's legs need it
    // (the last guard: the plan is made from the clip, and the pose reaching the node may differ).
    float pelvis_offset = 0.0f;
    if (adjust_pelvis_ && pelvis_ >= 0 && n > 0) {
      Vec3 delta = Vec3::Zero();
      const float need = pelvis_need(position, s, placed.lowest_lift, delta);
      const float drop = std::max(planned(drop_curve_, t), need);
      pelvis_offset = placed.lowest_lift - drop;
      delta -= up * drop;
      for (std::size_t k = 0; k < n; ++k)
        if (easing(s, k)) s.target[k] = within_reach(position, k, delta, s.target[k]);
      if (delta != Vec3::Zero()) {
        const int parent = pose.skeleton().parents[pelvis_];
        if (parent >= 0) delta = edit.model(parent).topLeftCorner<3, 3>().inverse() * delta;
        edit.set_local_translation(pelvis_, pose.local(pelvis_).translation + delta);
      }
    }

    // The legs.
    if (legs_mode_ == two_bone) {
      TwoBoneIK& job = s.job;
      for (std::size_t k = 0; k < n; ++k) {
        const Leg& leg = legs_[k];
        job.root_parent_ms = parent_model(pose, leg.hip);
        job.root_local = to_solver(pose.local(leg.hip));
        job.mid_in_root = product_along(pose, leg.knee_path);
        job.tip_in_mid = product_along(pose, leg.ankle_path);
        job.target_ms = s.target[k];
        job.soften = soften_;
        // The foot turns from the source's slope (flat) to the ground's, by the plant weight.
        const Quat incoming = Transform::from_matrix(edit.model(leg.ankle)).rotation;
        const Quat tilt = Quat::Identity().slerp(s.weight[k] * align, arc(up, s.normal[k]));
        job.target_rotation_ms = (tilt * incoming).normalized();
        job.previous_bend_ms = s.has_previous_bend[k] ? &s.previous_bend[k] : nullptr;
        job.mid_hinge = leg.hinge.squaredNorm() > 0.0f ? &leg.hinge : nullptr;
        if (!job.validate()) continue;  // non-finite pose: leave the leg as it is
        TwoBoneIKOutput& out = s.out;
        job.run(out);
        edit.set_local_rotation(leg.hip,
                                (pose.local(leg.hip).rotation * out.root_correction).normalized());
        edit.set_local_rotation(leg.knee,
                                (pose.local(leg.knee).rotation * out.mid_correction).normalized());
        edit.set_local_rotation(leg.ankle,
                                (pose.local(leg.ankle).rotation * out.tip_correction).normalized());
        s.previous_bend[k] = out.bend_direction_ms;
        s.has_previous_bend[k] = 1;
      }
    }

    for (int k = 0; k < reported_feet; ++k) {
      const bool have = static_cast<std::size_t>(k) < n;
      ctx.set(contact_out_[k], have && s.planted[static_cast<std::size_t>(k)] != 0);
      ctx.set(weight_out_[k], have ? s.weight[static_cast<std::size_t>(k)] : 0.0f);
      ctx.set(target_out_[k], have ? s.target[static_cast<std::size_t>(k)] : Vec3(Vec3::Zero()));
      ctx.set(normal_out_[k], have ? s.normal[static_cast<std::size_t>(k)] : Vec3(Vec3::UnitY()));
      ctx.set(written_start_out_[k], have ? s.written_start[static_cast<std::size_t>(k)] : -1.0f);
    }
    ctx.set(planted_out_, placed.planted);
    ctx.set(pelvis_out_, pelvis_offset);
    ctx.set(ground_velocity_out_, v);
    ctx.set(output_velocity_out_, output_ == root_motion ? Vec3(Vec3::Zero()) : v);
  }

  void on_pass_through(EvalContext& ctx, NodeState* state) const noexcept override {
    auto& s = static_cast<FootPlantState&>(*state);
    std::fill(s.has_previous_bend.begin(), s.has_previous_bend.end(), 0);
    for (int k = 0; k < reported_feet; ++k) {
      ctx.set(contact_out_[k], false);
      ctx.set(weight_out_[k], 0.0f);
      ctx.set(target_out_[k], Vec3(Vec3::Zero()));
      ctx.set(normal_out_[k], Vec3(Vec3::UnitY()));
      ctx.set(written_start_out_[k], -1.0f);
    }
    ctx.set(planted_out_, 0);
    ctx.set(pelvis_out_, 0.0f);
    ctx.set(ground_velocity_out_, plan_.velocity);
    ctx.set(output_velocity_out_, plan_.velocity);
  }

 private:
  // The root's travel at time t once converted to root motion, model space (zero in place).
  Vec3 root_travel(float t) const noexcept {
    if (output_ != root_motion || plan_.velocity.squaredNorm() <= 0.0f) return Vec3::Zero();
    return -plan_.velocity * (t - plan_.start_time);
  }

  struct FeetPlaced {
    float lowest_lift = 0.0f;  // the lowest foot's ground offset, which the pelvis follows
    int planted = 0;           // feet planted (weight 1)
  };

  // Each foot's target, plant weight and ground normal at time t, into s, for a pose whose joint
  // positions `position` gives (model space, the root's travel included): its contact point
  // lifted by the ground under it, blended toward the planted position by the plant weight; the
  // ankle moves as the contact point does. Shared by the frame and the pelvis plan at compile, so
  // that the plan sees the targets the frame will use.
  template <class Position>
  FeetPlaced place_feet(float t, float align, const Position& position,
                        FootPlantState& s) const noexcept {
    const Vec3 up = Vec3::UnitY();
    const Vec3 v = plan_.velocity;
    const Vec3 travel = root_travel(t);
    // The world is the ground frame: model space minus `drift`, the ground's travel so far when
    // the output stays in place (nothing once the root carries it). Terrain is looked up there.
    const Vec3 drift =
        output_ == root_motion ? Vec3(Vec3::Zero()) : Vec3(v * (t - plan_.start_time));
    const auto lift_at = [&](const Vec3& world) {
      return ground_.height_at(world.x(), world.z()) - source_ground_;
    };
    FeetPlaced placed;
    for (std::size_t k = 0; k < legs_.size(); ++k) {
      const Leg& leg = legs_[k];
      const Vec3 source = position(leg.contact);
      const FootAtTime at = foot_at(plan_, static_cast<int>(k), t);
      const auto& contacts = plan_.contacts[k];
      float lift = lift_at(source - drift);
      // The planned rise (plan_terrain_rise) in the foot's lift. The pelvis follows the ground
      // only: a contact that rises to clear an edge bends its own knee, while the pelvis raised
      // with it would stretch the other leg as it lands (terrain steps, plant_at mean: 1.23x).
      float rise = 0.0f;
      if (!contacts.empty() && ground_.kind() == Ground::Kind::heightfield) {
        // In the swing, ease from the last plant's ground offset and rise to the next one's (or
        // to the ground where the foot is at the clip's ends), so that a step edge under the
        // swinging foot does not make it jump: the same quintic as the plant weight, so the
        // height's velocity and acceleration stay continuous where the swing meets the plants.
        const float la = lift_at(swing_from(plan_, static_cast<int>(k), at));
        const float lb = lift_at(swing_to(plan_, static_cast<int>(k), at));
        const float ra = rise_from(plan_, static_cast<int>(k), at);
        const float rb = rise_to(plan_, static_cast<int>(k), at);
        lift = la + (lb - la) * at.swing;
        rise = ra + (rb - ra) * at.swing;
      }
      Vec3 target = source + up * (lift + rise);
      {
        // The swing moves off the source by what the plants at its ends move it (swing_offset),
        // eased over the whole swing, so that the ease windows bridge only the source's own slide
        // in them: bridged in blend_time, the distance from where the source foot lands to a
        // plant_at mean popped the landing knee (CesiumMan: 1.19x the source's). Vertically only
        // with hold_height: otherwise a plant keeps the source's height.
        Vec3 offset = swing_offset(plan_, static_cast<int>(k), at);
        if (!hold_height_) offset.y() = 0.0f;
        target += offset;
      }
      Vec3 normal = ground_.normal_at(target.x() - drift.x(), target.z() - drift.z());
      if (at.contact >= 0) {
        const PlannedContact& c = contacts[static_cast<std::size_t>(at.contact)];
        // Ground frame -> model space: the ground's travel up to this moment of the contact
        // (continuous over the seam of a loop), less the root's travel.
        Vec3 planted = planted_in_model(plan_, c, at.contact_time, at.contact_cycle) + travel;
        const float ground_here = ground_.height_at(c.ground_position.x(), c.ground_position.z());
        const float above = (hold_height_ ? c.ground_position.y() : source.y()) - source_ground_;
        planted.y() = ground_here + above + c.rise;
        lift += (ground_here - source_ground_ - lift) * at.weight;
        target += (planted - target) * at.weight;
        normal = ground_.normal_at(c.ground_position.x(), c.ground_position.z());
      }
      s.guard_lift[k] = 0.0f;
      if (ground_.kind() == Ground::Kind::heightfield) {
        // The swing's clearance planned at compile (plan_clearance): the foot lifts over an edge
        // ahead of it, eased, rather than where the toe meets it. Only off the plant.
        target.y() += (1.0f - at.weight) * planned(clearance_[k], t);
        const float before_guard = target.y();
        // The last guard, never into the terrain: where the ankle or the toe (moved with the
        // contact point, the foot turned to the slope as the legs will turn it) would still end
        // below it, the foot rises to stand on it. The planned rise keeps planted feet clear, so
        // this only acts on what the plan did not see (a swing the source carries low over an
        // edge, a pose that differs from the clip planned from); it rises where the edge is, so
        // it can pop there.
        const Vec3 ankle = position(leg.ankle);
        const Vec3 moved_ankle = ankle + (target - source);
        const Quat tilt = Quat::Identity().slerp(at.weight * align, arc(up, normal));
        for (const int point : {leg.ankle, leg.toe}) {
          if (point < 0) continue;
          const Vec3 p = moved_ankle + tilt * (position(point) - ankle) - drift;
          target.y() += std::max(0.0f, ground_.height_at(p.x(), p.z()) - p.y());
        }
        s.guard_lift[k] = target.y() - before_guard;
      }
      s.target[k] = target + (position(leg.ankle) - source);
      s.weight[k] = at.weight;
      s.planted[k] = at.planted ? 1 : 0;
      s.written_start[k] =
          at.planted && at.contact >= 0
              ? plan_.contacts[k][static_cast<std::size_t>(at.contact)].written_start
              : -1.0f;
      s.normal[k] = normal;
      placed.planted += at.planted ? 1 : 0;
      placed.lowest_lift = k == 0 ? lift : std::min(placed.lowest_lift, lift);
    }
    return placed;
  }

  // A foot easing in or out of a plant does not lower the pelvis. Its target leaves the source for
  // a planted position the source only reaches at the contact (a sliding source foot arrives
  // late), so the leg would have to stretch further than the source's for a few frames: a
  // pelvis drop that comes and goes within them is a pop in the other knees, and a smooth drop
  // around them bends the stretched knee, nearly straight there, even more sharply. The foot
  // reaches as far as the leg allows instead; it is not yet planted, so nothing skates.
  static bool easing(const FootPlantState& s, std::size_t k) {
    return s.weight[k] > 0.0f && s.weight[k] < 1.0f;
  }

  // target moved toward leg k's hip (the pelvis moved by delta, model space) until the leg reaches
  // it within max_extension of its length, or the source's own extension.
  template <class Position>
  Vec3 within_reach(const Position& position, std::size_t k, const Vec3& delta,
                    const Vec3& target) const noexcept {
    const Leg& leg = legs_[k];
    const Vec3 hip = position(leg.hip);
    const Vec3 knee = position(leg.knee);
    const Vec3 ankle = position(leg.ankle);
    const float length = (knee - hip).norm() + (ankle - knee).norm();
    const float reach = std::max(max_extension_ * length, (ankle - hip).norm());
    const Vec3 moved_hip = hip + delta;
    const Vec3 d = target - moved_hip;
    const float distance = d.norm();
    // Saturated smoothly over a band below the reach, not clipped: a knee that stops dead at the
    // reach pops.
    const float band = 0.01f * length;
    const float over = distance - (reach - band);
    if (!(over > 0.0f) || !(distance > 0.0f)) return target;
    const float eased =
        over >= 2.0f * band ? reach : reach - band + over - over * over / (4.0f * band);
    return moved_hip + d * (eased / distance);
  }

  // How far below `lowest_lift` the pelvis must go for every leg to reach its target (s.target)
  // within max_extension of its length (or the source's own extension), by at most
  // max_pelvis_drop of the leg's length. delta gets the pelvis's move before the drop: up by
  // lowest_lift and, with shift_pelvis, sideways toward planted feet their legs cannot reach.
  template <class Position>
  float pelvis_need(const Position& position, const FootPlantState& s, float lowest_lift,
                    Vec3& delta) const noexcept {
    const Vec3 up = Vec3::UnitY();
    const std::size_t n = legs_.size();
    // Hip and reach of leg k, before the pelvis moves.
    const auto reach_of = [&](std::size_t k) {
      const Leg& leg = legs_[k];
      const Vec3 hip = position(leg.hip);
      const Vec3 knee = position(leg.knee);
      const Vec3 ankle = position(leg.ankle);
      const float length = (knee - hip).norm() + (ankle - knee).norm();
      return std::pair{length, std::max(max_extension_ * length, (ankle - hip).norm())};
    };
    delta = up * lowest_lift;
    // Sideways first (shift_pelvis): each planted leg still short of its target with the pelvis
    // where it is pulls it horizontally by its shortfall, times its plant weight; a few rounds
    // settle legs that pull apart on a compromise, and the drop takes what is left.
    if (shift_pelvis_) {
      for (int round = 0; round < 4; ++round) {
        Vec3 pull = Vec3::Zero();
        float pulling = 0.0f;
        for (std::size_t k = 0; k < n; ++k) {
          const float reach = reach_of(k).second;
          const Vec3 d = s.target[k] - (position(legs_[k].hip) + delta);
          const float vertical = d.dot(up);
          const Vec3 horizontal = d - up * vertical;
          const float h = horizontal.norm();
          const float allowed = std::sqrt(std::max(0.0f, reach * reach - vertical * vertical));
          if (h > allowed && h > 0.0f && s.weight[k] > 0.0f) {
            pull += horizontal * ((h - allowed) / h * s.weight[k]);
            pulling += 1.0f;
          }
        }
        if (pulling == 0.0f) break;
        delta += pull / pulling;
      }
    }
    float drop = 0.0f;
    for (std::size_t k = 0; k < n; ++k) {
      if (easing(s, k)) continue;
      const auto [length, reach] = reach_of(k);
      const Vec3 d = position(legs_[k].hip) + delta - s.target[k];
      const float vertical = d.dot(up);
      const float horizontal2 = std::max(0.0f, d.squaredNorm() - vertical * vertical);
      const float room = reach * reach - horizontal2;
      const float need = room > 0.0f ? vertical - std::sqrt(room) : vertical;
      drop = std::max(drop, std::min(need, max_pelvis_drop_ * length));
    }
    return drop;
  }

  // The pelvis drop planned over the whole clip. Worked out per frame as a maximum over the
  // legs, the drop comes and goes wherever one leg needs it for a few frames. The whole clip is
  // known, so the per-frame need (pelvis_need, the frame's own targets) is taken at twice the key
  // rate (at least 60 per second), widened to its maximum over +-ease/2 seconds, and eased by a
  // kernel shaped like the quintic's slope: each step of the widened need becomes the plant
  // weight's quintic easing over `ease` seconds, C2, and never below the need at any sample
  // (every sample under the kernel is at least it). Cyclic in a loop. Wider is not better: the
  // pelvis held low around a need bends the legs that did not need it, and a nearly straight knee
  // bends sharply for a few millimetres (on the walker the peak rose to 1.5x the source's with a
  // 0.3 s ease, counting the easing legs).
  void plan_pelvis_drop(const Skeleton& skeleton, const Clip& clip, float ease, float align) {
    drop_curve_.clear();
    clearance_.assign(legs_.size(), {});
    const std::size_t joints = static_cast<std::size_t>(skeleton.joint_count());
    std::vector<Transform> local(joints);
    std::vector<Mat4> model(joints);
    SamplingCache cache;
    const float rate = 2.0f * std::max(key_rate(clip), 30.0f);
    const int steps =
        plan_.period > 0.0f ? std::max(1, static_cast<int>(std::ceil(plan_.period * rate))) : 0;
    drop_step_ = steps > 0 ? plan_.period / static_cast<float>(steps) : 0.0f;
    const int w =
        steps > 0 ? std::max(1, static_cast<int>(std::lround(0.5f * ease / drop_step_))) : 0;
    auto scratch = make_state(skeleton);
    auto& s = static_cast<FootPlantState&>(*scratch);
    std::vector<float> need(static_cast<std::size_t>(steps) + 1, 0.0f);
    std::vector<std::vector<float>> guard(legs_.size(), need);
    // Two passes: the swings' clearance first (where the last guard lifts a foot, eased), then
    // the drop for the targets with it.
    for (int pass = 0; pass < 2; ++pass) {
      for (int i = 0; i <= steps; ++i) {
        const float t = plan_.start_time + drop_step_ * static_cast<float>(i);
        sample(clip, skeleton, t, cache, local);
        local_to_model(skeleton, local, model);
        const Vec3 travel = root_travel(t);
        if (travel != Vec3::Zero()) {
          const int parent = skeleton.parents[root_];
          const Vec3 moved =
              parent >= 0
                  ? Vec3(model[static_cast<std::size_t>(parent)].topLeftCorner<3, 3>().inverse() *
                         travel)
                  : travel;
          local[static_cast<std::size_t>(root_)].translation += moved;
          local_to_model(skeleton, local, model);
        }
        const auto position = [&](int joint) {
          return Vec3(model[static_cast<std::size_t>(joint)].col(3).head<3>());
        };
        const FeetPlaced placed = place_feet(t, align, position, s);
        if (pass == 0) {
          for (std::size_t k = 0; k < legs_.size(); ++k)
            guard[k][static_cast<std::size_t>(i)] = s.guard_lift[k];
          continue;
        }
        Vec3 delta = Vec3::Zero();
        need[static_cast<std::size_t>(i)] = pelvis_need(position, s, placed.lowest_lift, delta);
      }
      if (pass == 0 && ground_.kind() == Ground::Kind::heightfield)
        for (std::size_t k = 0; k < legs_.size(); ++k)
          clearance_[k] = smooth_envelope(guard[k], 2 * w, plan_.looping);
    }
    if (adjust_pelvis_ && pelvis_ >= 0) drop_curve_ = smooth_envelope(need, w, plan_.looping);
  }

  // A planned curve (drop_step_ apart from the clip's start) at time t.
  float planned(const std::vector<float>& curve, float t) const noexcept {
    return sample_curve(curve, plan_.start_time, drop_step_, plan_.looping, t);
  }

  bool bind_legs(NodeCompileContext& ctx) {
    const Skeleton& skeleton = ctx.skeleton();
    bool ok = true;
    const auto records = ctx.records("feet");
    if (records.empty()) {
      ctx.error("feet", "no feet: list at least one, e.g. [{\"bone\": \"foot_l\"}]");
      return false;
    }
    for (const Record& r : records) {
      const std::string at = "feet[" + std::to_string(r.index) + "]";
      Leg leg;
      leg.ankle = field<PinType::bone>(r, "bone");
      leg.toe = field<PinType::bone>(r, "toe");
      const bool toe_contact = field<PinType::enum_>(r, "contact") == 1;
      leg.knee = field<PinType::bone>(r, "knee");
      leg.hip = field<PinType::bone>(r, "hip");
      if (leg.ankle < 0) {
        ok = false;
        continue;
      }
      for (const Leg& other : legs_)
        if (other.ankle == leg.ankle) {
          ctx.error(at + ".bone", "bone \"" + skeleton.names[leg.ankle] + "\" is already a foot");
          ok = false;
        }
      if (leg.knee < 0) leg.knee = skeleton.parents[leg.ankle];
      if (leg.knee >= 0 && leg.hip < 0) leg.hip = skeleton.parents[leg.knee];
      if (leg.knee < 0 || leg.hip < 0) {
        ctx.error(at + ".bone", "bone \"" + skeleton.names[leg.ankle] +
                                    "\" has no knee and hip above it: name them");
        ok = false;
        continue;
      }
      bool chain = ctx.check_ancestor(at + ".knee", leg.knee, at + ".bone", leg.ankle);
      chain = ctx.check_ancestor(at + ".hip", leg.hip, at + ".knee", leg.knee) && chain;
      if (leg.toe >= 0 && (leg.toe == leg.ankle || !skeleton.is_ancestor(leg.ankle, leg.toe))) {
        ctx.error(at + ".toe", "bone \"" + skeleton.names[leg.toe] +
                                   "\" is not below the ankle \"" + skeleton.names[leg.ankle] +
                                   "\"");
        chain = false;
      }
      if (toe_contact && leg.toe < 0) {
        ctx.error(at + ".contact", "contact \"toe\" needs the foot's toe: name it in \"toe\"");
        chain = false;
      }
      if (!chain) {
        ok = false;
        continue;
      }
      leg.contact = toe_contact ? leg.toe : leg.ankle;
      leg.knee_path = path_below(skeleton, leg.hip, leg.knee);
      leg.ankle_path = path_below(skeleton, leg.knee, leg.ankle);
      legs_.push_back(std::move(leg));
    }
    return ok;
  }

  Input<PinType::float_> align_weight_;
  Output<PinType::bool_> contact_out_[reported_feet];
  Output<PinType::float_> weight_out_[reported_feet];
  Output<PinType::vec3> target_out_[reported_feet];
  Output<PinType::vec3> normal_out_[reported_feet];
  Output<PinType::float_> written_start_out_[reported_feet];
  Output<PinType::int_> planted_out_;
  Output<PinType::float_> pelvis_out_;
  Output<PinType::vec3> ground_velocity_out_;
  Output<PinType::vec3> output_velocity_out_;

  std::int32_t legs_mode_ = two_bone;
  std::int32_t output_ = in_place;
  bool adjust_pelvis_ = true;
  float max_extension_ = 0.98f;
  float max_pelvis_drop_ = 0.5f;
  bool shift_pelvis_ = false;
  bool hold_height_ = false;
  float max_tread_shift_ = 0.025f;
  float soften_ = 1.0f;
  float source_ground_ = 0.0f;
  Ground ground_;
  std::vector<Leg> legs_;
  int root_ = 0;
  int pelvis_ = -1;
  FootPlan plan_;
  // The pelvis drop planned at compile (plan_pelvis_drop), one sample every drop_step_ seconds
  // from the clip's start.
  std::vector<float> drop_curve_;
  // Per foot: the swing's planned lift over edges (the same samples), on a heightfield.
  std::vector<std::vector<float>> clearance_;
  float drop_step_ = 0.0f;
};

}  // namespace

Status register_foot_plant(NodeRegistry& registry) {
  return registry.add<FootPlantNode>(module_name);
}

}  // namespace ikg::ik::nodes
