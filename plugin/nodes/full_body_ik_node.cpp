// FullBodyIK node: binds up to six effector slots, the rig settings (`joints`) and the balance
// support (`support`) once, then runs ik::FullBodyIK over the whole skeleton per frame, blended by
// alpha through SkeletalControl (in the spirit of Unreal's full-body IK, PBIK).
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "ikg/graph/skeletal_control.h"
#include "ikg/ik/full_body_ik.h"
#include "ikg/ik/nodes.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

constexpr int slot_count = 6;
// Per-frame support weights (support_weight_k): one per foot a graph links, four like FootPlant's
// weight_k outputs (a quadruped).
constexpr int support_pin_count = 4;
constexpr float pi = std::numbers::pi_v<float>;

// "target_3": the pins and parameters of effector slot k (1-based in files).
std::string slot(const char* name, int k) {
  return std::string(name) + "_" + std::to_string(k);
}

// The body part of a joint from its name, for the balance term's default masses. Names are
// matched by the words rigs commonly use (thigh, calf / shin, upperarm / forearm, ...).
BodyPart guess_body_part(std::string name) {
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  auto has = [&](const char* word) { return name.find(word) != std::string::npos; };
  if (has("toe")) return BodyPart::toe;
  if (has("foot") || has("ankle")) return BodyPart::foot;
  if (has("calf") || has("shin") || has("knee") || has("lowerleg")) return BodyPart::shin;
  if (has("thigh") || has("upperleg") || has("upleg")) return BodyPart::thigh;
  if (has("finger") || has("thumb") || has("index") || has("pinky") || has("ring")) return BodyPart::finger;
  if (has("hand") || has("wrist")) return BodyPart::hand;
  if (has("lowerarm") || has("forearm") || has("elbow")) return BodyPart::forearm;
  if (has("upperarm") || has("arm")) return BodyPart::upper_arm;
  if (has("clavicle") || has("shoulder") || has("collar")) return BodyPart::clavicle;
  if (has("head")) return BodyPart::head;
  if (has("neck")) return BodyPart::neck;
  if (has("spine") || has("chest") || has("torso")) return BodyPart::spine;
  if (has("pelvis") || has("hips") || has("hip")) return BodyPart::pelvis;
  return BodyPart::other;
}

// One effector slot: its pins and the constraints (position, orientation, direction) it feeds.
struct Slot {
  int bone = -1;
  Input<PinType::vec3> target;
  Input<PinType::quat> target_rotation;
  Input<PinType::float_> position_weight;
  Input<PinType::float_> rotation_weight;
  Input<PinType::vec3> align_to;
  Input<PinType::float_> align_weight;
  Output<PinType::float_> error;
  int position = -1, orientation = -1, direction = -1;  // indices into the constraints
};

// Per instance: the job, its workspace and every per-frame buffer, sized in make_state().
struct FullBodyState final : NodeState {
  FullBodyIK job;
  FullBodyIKWorkspace workspace;
  // This frame's incoming pose, the baker's previous output (temporal term without a warm start),
  // the solve's output (kept to the next frame: the previous correction) and the warm start.
  std::vector<LocalTransform> locals, previous, output, start;
  // The incoming pose of the frame `output` was solved for.
  std::vector<LocalTransform> last_locals;
  std::int64_t last_frame = 0;
  bool has_last = false;              // output and last_locals hold the frame before this one
  std::vector<SupportPoint> support;  // the support points with this frame's weights
  std::vector<FullBodyConstraint> constraints;
  std::vector<float> errors;
  FullBodyResult result;
};

std::vector<PinDesc> slot_inputs() {
  std::vector<PinDesc> pins;
  for (int k = 1; k <= slot_count; ++k) {
    const std::string bone = slot("bone", k);
    pins.push_back({.name = slot("target", k),
                    .type = PinType::vec3,
                    .default_value = Vec3(Vec3::Zero()),
                    .units = "m",
                    .doc = "where " + bone + "'s point goes, component space; required with " + bone});
    pins.push_back({.name = slot("position_weight", k),
                    .type = PinType::float_,
                    .default_value = 1.0f,
                    .min = 0.0f,
                    .units = "1",
                    .doc = "strength of the position goal; 0 turns it off this frame"});
    pins.push_back({.name = slot("target_rotation", k),
                    .type = PinType::quat,
                    .default_value = Quat(Quat::Identity()),
                    .doc = bone + "'s component-space rotation goal"});
    pins.push_back({.name = slot("rotation_weight", k),
                    .type = PinType::float_,
                    .default_value = 0.0f,
                    .min = 0.0f,
                    .units = "1",
                    .doc = "strength of the rotation goal; 0 (default) off"});
    pins.push_back({.name = slot("align_to", k),
                    .type = PinType::vec3,
                    .default_value = Vec3(Vec3::UnitY()),
                    .units = "1",
                    .doc = "component-space vector that bone_vector aligns with or is "
                           "perpendicular to (the ground normal)"});
    pins.push_back({.name = slot("align_weight", k),
                    .type = PinType::float_,
                    .default_value = 0.0f,
                    .min = 0.0f,
                    .units = "1",
                    .doc = "strength of the direction goal; 0 (default) off"});
  }
  return pins;
}

std::vector<PinDesc> slot_params() {
  std::vector<PinDesc> params;
  for (int k = 1; k <= slot_count; ++k) {
    params.push_back({.name = slot("bone", k),
                      .type = PinType::bone,
                      .default_value = std::string(),
                      .doc = "the bone of effector slot " + std::to_string(k) + "; default: none"});
    params.push_back({.name = slot("offset", k),
                      .type = PinType::vec3,
                      .default_value = Vec3(Vec3::Zero()),
                      .units = "m",
                      .doc = "the point on the bone that reaches the target, bone-local"});
    params.push_back({.name = slot("bone_vector", k),
                      .type = PinType::vec3,
                      .default_value = Vec3(Vec3::UnitY()),
                      .units = "1",
                      .doc = "bone-local vector of the direction goal (a foot's up)"});
    params.push_back({.name = slot("align", k),
                      .type = PinType::enum_,
                      .default_value = std::string("aligned"),
                      .doc = "bone_vector along align_to (aligned) or at right angles to it",
                      .enum_values = {"aligned", "perpendicular"}});
  }
  return params;
}

std::vector<PinDesc> slot_outputs() {
  std::vector<PinDesc> pins;
  for (int k = 1; k <= slot_count; ++k) {
    pins.push_back({.name = slot("error", k),
                    .type = PinType::float_,
                    .units = "m",
                    .doc = "slot " + std::to_string(k) + "'s point to its target after the solve"});
  }
  return pins;
}

PinDesc joints_param() {
  auto vec = [](const char* name, float v, const char* doc) {
    return PinDesc{.name = name,
                   .type = PinType::vec3,
                   .default_value = Vec3(Vec3::Constant(v)),
                   .units = "rad",
                   .doc = doc};
  };
  return {
      .name = "joints",
      .type = PinType::list,
      .doc = "rig settings per joint (joints not listed take other_joints)",
      .fields =
          {
              {.name = "bone", .type = PinType::bone, .doc = "the joint"},
              {.name = "dof",
               .type = PinType::enum_,
               .default_value = std::string("ball"),
               .doc = "ball (3), universal (axis then axis2), hinge (axis), locked, or free_root "
                      "(translation + ball; a skeleton root only)",
               .enum_values = {"ball", "universal", "hinge", "locked", "free_root"}},
              {.name = "axis",
               .type = PinType::vec3,
               .default_value = Vec3(Vec3::UnitX()),
               .units = "1",
               .doc = "hinge axis, universal first axis; in the reference frame"},
              {.name = "axis2",
               .type = PinType::vec3,
               .default_value = Vec3(Vec3::UnitY()),
               .units = "1",
               .doc = "universal second axis, perpendicular to axis"},
              {.name = "reference",
               .type = PinType::enum_,
               .default_value = std::string("input"),
               .doc = "what limits and preferred angles are measured from: the incoming pose's "
                      "local rotation each frame (input) or the rest pose (rest)",
               .enum_values = {"input", "rest"}},
              vec("min", -1e9f, "per-DOF lower limits (hinge: x; universal: x, y; ball: the "
                                "exponential-map coordinates); default: none"),
              vec("max", 1e9f, "per-DOF upper limits; default: none"),
              {.name = "stiffness",
               .type = PinType::float_,
               .default_value = 1.0f,
               .min = 0.0f,
               .units = "1",
               .doc = "multiplies desired_weight for this joint"},
              vec("preferred", 0.0f, "preferred coordinates (same space as the limits)"),
              {.name = "preferred_weight",
               .type = PinType::float_,
               .default_value = 0.0f,
               .min = 0.0f,
               .units = "1",
               .doc = "pull toward preferred (a knee that must not bend backwards); 0 off"},
              {.name = "mass",
               .type = PinType::float_,
               .default_value = 0.0f,
               .min = 0.0f,
               .units = "kg",
               .doc = "mass of the segment ending at this joint; default: from the body-part "
                      "table by bone name and length"},
          },
  };
}

std::vector<PinDesc> support_inputs() {
  std::vector<PinDesc> pins;
  for (int k = 1; k <= support_pin_count; ++k) {
    pins.push_back({.name = slot("support_weight", k),
                    .type = PinType::float_,
                    .default_value = 1.0f,
                    .min = 0.0f,
                    .units = "1",
                    .doc = "multiplies the weight of the support points with weight_pin " +
                           std::to_string(k) + " this frame (link FootPlant's weight_k: only "
                           "planted feet support the body); negative counts as 0"});
  }
  return pins;
}

PinDesc support_param() {
  return {.name = "support",
          .type = PinType::list,
          .doc = "points of the support area for the balance term (heels, toes of the feet); "
                 "balance is off in a frame where none has weight",
          .fields = {
              {.name = "bone", .type = PinType::bone, .doc = "the bone the point is on"},
              {.name = "offset",
               .type = PinType::vec3,
               .default_value = Vec3(Vec3::Zero()),
               .units = "m",
               .doc = "the point, bone-local"},
              {.name = "weight",
               .type = PinType::float_,
               .default_value = 1.0f,
               .min = 0.0f,
               .units = "1",
               .doc = "its share of the support centre"},
              {.name = "weight_pin",
               .type = PinType::int_,
               .default_value = std::int32_t{0},
               .min = 0.0f,
               .max = static_cast<float>(support_pin_count),
               .doc = "k: the share is multiplied by support_weight_k every frame; 0 (default): "
                      "fixed"},
          }};
}

class FullBodyIKNode final : public SkeletalControl {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "FullBodyIK",
        .category = "IK",
        .doc = "Full-body penalty IK: the whole skeleton meets position, rotation and direction "
               "goals near the incoming pose, with limits, stiffness and balance",
        .inputs = input_pins(concat<PinDesc>(
            {
                {.name = "desired_weight",
                 .type = PinType::float_,
                 .default_value = 1e-5f,
                 .min = 0.0f,
                 .units = "1",
                 .doc = "pull toward the incoming pose (per rad^2, against m^2 of the goals)"},
                {.name = "temporal_weight",
                 .type = PinType::float_,
                 .default_value = 0.0f,
                 .min = 0.0f,
                 .units = "1",
                 .doc = "pull toward the previous frame's output (less jitter)"},
                {.name = "balance_weight",
                 .type = PinType::float_,
                 .default_value = 0.0f,
                 .min = 0.0f,
                 .units = "1",
                 .doc = "pull of the centre of mass over the support points; 0 off"},
            },
            concat(support_inputs(), slot_inputs()))),
        .outputs = output_pins(concat<PinDesc>(
            {
                {.name = "converged",
                 .type = PinType::bool_,
                 .doc = "every goal within its tolerance"},
                {.name = "iterations", .type = PinType::int_, .doc = "iterations the solve used"},
                {.name = "position_error",
                 .type = PinType::float_,
                 .units = "m",
                 .doc = "the largest position goal error"},
                {.name = "angle_error",
                 .type = PinType::float_,
                 .units = "rad",
                 .doc = "the largest rotation or direction goal error"},
                {.name = "balance_error",
                 .type = PinType::float_,
                 .units = "m",
                 .doc = "ground distance from the centre of mass to the support centre"},
                {.name = "limits_hit",
                 .type = PinType::int_,
                 .doc = "solved DOFs lying on a limit"},
            },
            slot_outputs())),
        .params = concat<PinDesc>(
            {
                {.name = "solver",
                 .type = PinType::enum_,
                 .default_value = std::string("levenberg_marquardt"),
                 .doc = "damped Gauss-Newton with adaptive damping, Gauss-Newton with a line "
                        "search, or gradient descent with a line search",
                 .enum_values = {"levenberg_marquardt", "gauss_newton", "gradient_descent"}},
                {.name = "jacobian",
                 .type = PinType::enum_,
                 .default_value = std::string("analytic"),
                 .doc = "analytic, or finite differences (to check the analytic one)",
                 .enum_values = {"analytic", "forward_difference", "central_difference"}},
                {.name = "max_iterations",
                 .type = PinType::int_,
                 .default_value = std::int32_t{30},
                 .min = 1.0f,
                 .max = 10000.0f,
                 .doc = "most iterations per frame"},
                {.name = "position_tolerance",
                 .type = PinType::float_,
                 .default_value = 1e-3f,
                 .min = 1e-7f,
                 .max = 1.0f,
                 .units = "m",
                 .doc = "converged when every position goal is this close"},
                {.name = "angle_tolerance",
                 .type = PinType::float_,
                 .default_value = 1e-3f,
                 .min = 1e-7f,
                 .max = 1.0f,
                 .units = "rad",
                 .doc = "converged when every rotation and direction goal is this close"},
                // Not the previous output itself: the solve stops once the goals are met, so that
                // keeps the previous frame's pose on the solved joints and drops this frame's
                // animation there (measured: up to 22 deg of foot yaw drift).
                {.name = "warm_start",
                 .type = PinType::bool_,
                 .default_value = true,
                 .doc = "start from the incoming pose with the previous frame's correction (true; "
                        "fewer iterations) or from the incoming pose alone, every frame alike "
                        "(false: stateless, each frame's result independent of the others)"},
                {.name = "other_joints",
                 .type = PinType::enum_,
                 .default_value = std::string("ball"),
                 .doc = "joints not in `joints`: balls, or locked",
                 .enum_values = {"ball", "locked"}},
                {.name = "root",
                 .type = PinType::enum_,
                 .default_value = std::string("pinned"),
                 .doc = "the skeleton root's translation and rotation: pinned to the input, free, "
                        "or free against root_weight",
                 .enum_values = {"pinned", "free", "weighted"}},
                {.name = "root_weight",
                 .type = PinType::float_,
                 .default_value = 1.0f,
                 .min = 0.0f,
                 .units = "1",
                 .doc = "with root weighted: its stiffness"},
                {.name = "up",
                 .type = PinType::vec3,
                 .default_value = Vec3(Vec3::UnitY()),
                 .units = "1",
                 .doc = "the ground normal for balance, component space"},
                joints_param(),
                support_param(),
            },
            slot_params()),
    };
    return d;
  }

  std::unique_ptr<NodeState> make_state(const Skeleton& skeleton) const override {
    auto state = std::make_unique<FullBodyState>();
    const int n = skeleton.joint_count();
    state->workspace.prepare(n, static_cast<int>(constraints_.size()),
                             std::max<int>(1, static_cast<int>(support_.size())));
    state->locals.resize(n);
    state->previous.resize(n);
    state->output.resize(n);
    state->start.resize(n);
    state->last_locals.resize(n);
    state->support = support_;
    state->constraints = constraints_;
    state->errors.assign(constraints_.size(), 0.0f);
    FullBodyIK& job = state->job;
    job.parents = skeleton.parents;
    job.locals = state->locals;
    job.joints = joints_;
    job.constraints = state->constraints;
    job.balance.up_ms = up_;
    job.balance.support = state->support;
    job.settings = settings_;
    job.workspace = &state->workspace;
    job.output = state->output;
    job.constraint_errors = state->errors;
    return state;
  }

 protected:
  void compile_control(NodeCompileContext& ctx) override {
    const Skeleton& skeleton = ctx.skeleton();
    desired_ = ctx.input<PinType::float_>("desired_weight");
    temporal_ = ctx.input<PinType::float_>("temporal_weight");
    balance_ = ctx.input<PinType::float_>("balance_weight");
    converged_ = ctx.output<PinType::bool_>("converged");
    iterations_ = ctx.output<PinType::int_>("iterations");
    position_error_ = ctx.output<PinType::float_>("position_error");
    angle_error_ = ctx.output<PinType::float_>("angle_error");
    balance_error_ = ctx.output<PinType::float_>("balance_error");
    limits_hit_ = ctx.output<PinType::int_>("limits_hit");

    settings_.solver = static_cast<FullBodySolver>(ctx.param<PinType::enum_>("solver"));
    settings_.jacobian = static_cast<JacobianMode>(ctx.param<PinType::enum_>("jacobian"));
    settings_.max_iterations = ctx.param<PinType::int_>("max_iterations");
    settings_.position_tolerance = ctx.param<PinType::float_>("position_tolerance");
    settings_.angle_tolerance = ctx.param<PinType::float_>("angle_tolerance");
    settings_.warm_start = ctx.param<PinType::bool_>("warm_start");
    up_ = ctx.param<PinType::vec3>("up");
    if (!(up_.norm() > 1e-6f)) ctx.error("up", "the ground normal must not be zero");

    bind_joints(ctx, skeleton);
    bind_slots(ctx);
    bind_support(ctx);
  }

  const char* can_evaluate(EvalContext& ctx, GraphPose& pose,
                           NodeState* state) const noexcept override {
    auto& s = static_cast<FullBodyState&>(*state);
    const int n = static_cast<int>(s.locals.size());
    for (int j = 0; j < n; ++j) s.locals[j] = to_solver(pose.local(j));
    FullBodyIK& job = s.job;
    const float temporal = ctx.in(temporal_);
    const bool warm = settings_.warm_start && s.has_last && ctx.frame().frame == s.last_frame + 1;
    const Pose* previous = ctx.frame().previous;
    if (warm) {
      warm_start_pose(s);
      job.previous = s.start;
    } else if (previous != nullptr && previous->local.size() == s.previous.size() &&
               temporal > 0.0f) {
      for (int j = 0; j < n; ++j) s.previous[j] = to_solver(previous->local[j]);
      job.previous = s.previous;
    } else {
      job.previous = {};
    }
    // previous is the start only with a warm start; otherwise it only feeds the temporal term.
    job.settings.warm_start = warm;
    job.desired_weight = ctx.in(desired_);
    job.temporal_weight = job.previous.empty() ? 0.0f : temporal;
    const float strength = support_strength(ctx, s);
    job.balance.weight = strength > 0.0f ? ctx.in(balance_) * strength : 0.0f;
    for (const Slot& slot : slots_) {
      if (slot.position >= 0) {
        FullBodyConstraint& c = s.constraints[slot.position];
        c.target_ms = ctx.in(slot.target);
        c.weight = ctx.in(slot.position_weight);
        c.enabled = c.weight > 0.0f;
      }
      FullBodyConstraint& o = s.constraints[slot.orientation];
      o.target_rotation_ms = ctx.in(slot.target_rotation);
      o.weight = ctx.in(slot.rotation_weight);
      o.enabled = o.weight > 0.0f;
      FullBodyConstraint& a = s.constraints[slot.direction];
      a.target_ms = ctx.in(slot.align_to);
      a.weight = ctx.in(slot.align_weight);
      a.enabled = a.weight > 0.0f;
    }
    // A warm start is near the solution, where the Gauss-Newton step is right: the default initial
    // damping (1e-2, far above desired_weight) would freeze the redundant DOFs where the carried
    // correction left them. Damping is relative to the goals' weights (J^T J scales with them), so
    // the warm start's is 3e-6 of the heaviest goal: much lower loses the float small system's
    // precision under heavy goals (weight 1000 at 1e-6 absolute: 4.5x the iterations). Figures
    // in docs/full-body-ik.md.
    if (warm) {
      float heaviest = job.balance.weight;
      for (const FullBodyConstraint& c : s.constraints)
        if (c.enabled) heaviest = std::max(heaviest, c.weight);
      job.settings.damping = std::clamp(3e-6f * heaviest, settings_.damping_min, settings_.damping);
    } else {
      job.settings.damping = settings_.damping;
    }
    const IkStatus status = job.validate();
    return status ? nullptr : status.message;
  }

  void solve(EvalContext& ctx, PoseEdit& edit, NodeState* state) const noexcept override {
    auto& s = static_cast<FullBodyState&>(*state);
    const IkStatus status = s.job.run(s.result);
    assert(status.ok());  // can_evaluate() validated this job
    (void)status;
    const int n = static_cast<int>(s.output.size());
    for (int j = 0; j < n; ++j) {
      // Only what moved is written: the base blends and updates model space below those joints.
      if (s.output[j].rotation.coeffs() != s.locals[j].rotation.coeffs())
        edit.set_local_rotation(j, s.output[j].rotation);
      if (s.output[j].translation != s.locals[j].translation)
        edit.set_local_translation(j, s.output[j].translation);
    }
    write_outputs(ctx, s.result, s.errors);
    std::copy(s.locals.begin(), s.locals.end(), s.last_locals.begin());
    s.last_frame = ctx.frame().frame;
    s.has_last = true;
  }

  void on_pass_through(EvalContext& ctx, NodeState* state) const noexcept override {
    auto& s = static_cast<FullBodyState&>(*state);
    s.has_last = false;  // the next frame's warm start would carry a correction not applied here
    std::fill(s.errors.begin(), s.errors.end(), 0.0f);
    write_outputs(ctx, FullBodyResult{}, s.errors);
  }

 private:
  // The warm start: this frame's incoming pose with the previous frame's correction on each
  // joint, the correction taken in the joint's local frame (last incoming^-1 * last output), the
  // frame the solver's coordinates are increments in. A free root's translation carries its
  // offset the same way. The animation of this frame stays; only the correction is carried.
  static void warm_start_pose(FullBodyState& s) noexcept {
    const int n = static_cast<int>(s.locals.size());
    for (int j = 0; j < n; ++j) {
      const LocalTransform& in = s.locals[j];
      const LocalTransform& last_in = s.last_locals[j];
      const LocalTransform& last_out = s.output[j];
      LocalTransform& start = s.start[j];
      start = in;
      // Joints the last solve left alone start exactly where they come in.
      if (last_out.rotation.coeffs() != last_in.rotation.coeffs())
        start.rotation =
            (in.rotation * (last_in.rotation.conjugate() * last_out.rotation)).normalized();
      if (last_out.translation != last_in.translation)
        start.translation = in.translation + (last_out.translation - last_in.translation);
    }
  }

  // Sets this frame's support weights; returns the factor on balance_weight: the strongest
  // support point's per-frame weight (at most 1), so the term fades out with the last planted foot
  // and is off (0) in a frame where no point has weight, instead of jumping off.
  float support_strength(EvalContext& ctx, FullBodyState& s) const noexcept {
    if (support_.empty()) return 0.0f;
    float strongest = 0.0f;
    for (std::size_t i = 0; i < support_.size(); ++i) {
      const int k = support_pin_[i];
      // Negative reads as 0; NaN is kept for validate() to refuse (the frame passes through).
      const float scale = k < 0 ? 1.0f : std::max(ctx.in(support_weight_[k]), 0.0f);
      s.support[i].weight = support_[i].weight * scale;
      if (support_[i].weight > 0.0f && scale > strongest) strongest = std::min(scale, 1.0f);
    }
    return strongest;
  }

  void write_outputs(EvalContext& ctx, const FullBodyResult& r,
                     const std::vector<float>& errors) const noexcept {
    ctx.set(converged_, r.converged);
    ctx.set(iterations_, r.iterations);
    ctx.set(position_error_, r.max_position_error);
    ctx.set(angle_error_, r.max_angle_error);
    ctx.set(balance_error_, r.balance_error);
    ctx.set(limits_hit_, r.limits_hit);
    for (const Slot& slot : slots_) ctx.set(slot.error, slot.position >= 0 ? errors[slot.position] : 0.0f);
    for (const Output<PinType::float_>& unused : unused_errors_) ctx.set(unused, 0.0f);
  }

  void bind_joints(NodeCompileContext& ctx, const Skeleton& skeleton) {
    const int n = skeleton.joint_count();
    const bool lock_others = ctx.param<PinType::enum_>("other_joints") == 1;
    joints_.assign(n, FullBodyJoint{});
    for (int j = 0; j < n; ++j) {
      joints_[j].type = lock_others ? DofType::locked : DofType::ball;
      joints_[j].body_part = guess_body_part(skeleton.names[j]);
    }
    // The root: pinned (locked), free (free_root, no pull), weighted (free_root with a stiffness).
    const int root_mode = ctx.param<PinType::enum_>("root");
    for (int j = 0; j < n; ++j) {
      if (skeleton.parents[j] >= 0) continue;
      if (root_mode == 0) {
        joints_[j].type = DofType::locked;
      } else {
        joints_[j].type = DofType::free_root;
        joints_[j].stiffness = root_mode == 1 ? 0.0f : ctx.param<PinType::float_>("root_weight");
      }
    }
    std::vector<int> listed(n, -1);
    for (const Record& r : ctx.records("joints")) {
      const std::string where = "joints[" + std::to_string(r.index) + "]";
      const int bone = field<PinType::bone>(r, "bone");
      if (bone < 0) continue;
      if (listed[bone] >= 0) {
        ctx.error(where + ".bone", "bone \"" + skeleton.names[bone] + "\" is already set by joints[" +
                                       std::to_string(listed[bone]) + "]");
        continue;
      }
      listed[bone] = r.index;
      FullBodyJoint& joint = joints_[bone];
      static constexpr DofType types[] = {DofType::ball, DofType::universal, DofType::hinge,
                                          DofType::locked, DofType::free_root};
      joint.type = types[field<PinType::enum_>(r, "dof")];
      if (joint.type == DofType::free_root && skeleton.parents[bone] >= 0) {
        ctx.error(where + ".dof", "free_root on \"" + skeleton.names[bone] +
                                      "\", which has a parent: only a skeleton root can translate");
        continue;
      }
      const Vec3 axis = field<PinType::vec3>(r, "axis");
      const Vec3 axis2 = field<PinType::vec3>(r, "axis2");
      if (!(axis.norm() > 1e-6f) || !(axis2.norm() > 1e-6f)) {
        ctx.error(where + (axis.norm() > 1e-6f ? ".axis2" : ".axis"), "the axis must not be zero");
        continue;
      }
      joint.axis0 = axis.normalized();
      joint.axis1 = axis2.normalized();
      if (joint.type == DofType::universal && std::abs(joint.axis0.dot(joint.axis1)) > 1e-3f) {
        ctx.error(where + ".axis2", "a universal joint's axes must be perpendicular");
        continue;
      }
      if (field<PinType::enum_>(r, "reference") == 1) {
        joint.has_reference = true;
        joint.reference = skeleton.rest[bone].rotation.normalized();
      }
      const Vec3 lo = field<PinType::vec3>(r, "min");
      const Vec3 hi = field<PinType::vec3>(r, "max");
      for (int k = 0; k < 3; ++k) {
        // The defaults (+-1e9) read as "no limit".
        joint.min_angle[k] = r.has("min") ? lo[k] : -std::numeric_limits<float>::infinity();
        joint.max_angle[k] = r.has("max") ? hi[k] : std::numeric_limits<float>::infinity();
        if (joint.min_angle[k] > joint.max_angle[k]) {
          ctx.error(where + ".min", "min is above max for DOF " + std::to_string(k));
          break;
        }
      }
      joint.stiffness = field<PinType::float_>(r, "stiffness");
      const Vec3 preferred = field<PinType::vec3>(r, "preferred");
      joint.preferred = {preferred.x(), preferred.y(), preferred.z()};
      joint.preferred_weight = field<PinType::float_>(r, "preferred_weight");
      if (r.has("mass")) joint.mass = field<PinType::float_>(r, "mass");
    }
  }

  void bind_support(NodeCompileContext& ctx) {
    bool used[support_pin_count] = {};
    for (const Record& r : ctx.records("support")) {
      const int bone = field<PinType::bone>(r, "bone");
      if (bone < 0) continue;
      support_.push_back(
          {bone, field<PinType::vec3>(r, "offset"), field<PinType::float_>(r, "weight")});
      // Out of range is already reported (the field's range); such a point stays fixed.
      const int k = field<PinType::int_>(r, "weight_pin");
      const bool pinned = k >= 1 && k <= support_pin_count;
      support_pin_.push_back(pinned ? k - 1 : -1);
      if (pinned) used[k - 1] = true;
    }
    for (int k = 0; k < support_pin_count; ++k) {
      support_weight_[k] = ctx.input<PinType::float_>(slot("support_weight", k + 1));
      if (ctx.given(slot("support_weight", k + 1)) && !used[k]) {
        ctx.error(slot("support_weight", k + 1),
                  "given, but no support point has weight_pin " + std::to_string(k + 1) +
                      ": add \"weight_pin\": " + std::to_string(k + 1) +
                      " to the points it weighs");
      }
    }
  }

  void bind_slots(NodeCompileContext& ctx) {
    for (int k = 1; k <= slot_count; ++k) {
      Slot s;
      s.bone = ctx.param<PinType::bone>(slot("bone", k));
      s.error = ctx.output<PinType::float_>(slot("error", k));
      if (s.bone < 0) {
        for (const char* pin : {"target", "target_rotation", "rotation_weight", "align_to",
                                "align_weight"}) {
          if (ctx.given(slot(pin, k)))
            ctx.error(slot(pin, k), "given without " + slot("bone", k) + ": set " +
                                        slot("bone", k) + " to the bone it is for");
        }
        unused_errors_.push_back(s.error);
        continue;
      }
      s.target = ctx.input<PinType::vec3>(slot("target", k));
      s.target_rotation = ctx.input<PinType::quat>(slot("target_rotation", k));
      s.position_weight = ctx.input<PinType::float_>(slot("position_weight", k));
      s.rotation_weight = ctx.input<PinType::float_>(slot("rotation_weight", k));
      s.align_to = ctx.input<PinType::vec3>(slot("align_to", k));
      s.align_weight = ctx.input<PinType::float_>(slot("align_weight", k));
      // The position goal needs a target, unless its weight is a constant 0 (a rotation-only slot).
      const PinValue* weight = ctx.constant(slot("position_weight", k));
      const bool position_off = weight != nullptr && std::get<float>(*weight) == 0.0f;
      if (!position_off) {
        if (!ctx.given(slot("target", k))) {
          ctx.error(slot("target", k), "missing: " + slot("bone", k) +
                                           " is set, so it needs a target (or position_weight_" +
                                           std::to_string(k) + " 0)");
        }
        s.position = static_cast<int>(constraints_.size());
        constraints_.push_back({.kind = ConstraintKind::position,
                                .bone = s.bone,
                                .offset = ctx.param<PinType::vec3>(slot("offset", k))});
      }
      s.orientation = static_cast<int>(constraints_.size());
      constraints_.push_back({.kind = ConstraintKind::orientation, .bone = s.bone, .enabled = false});
      const Vec3 v = ctx.param<PinType::vec3>(slot("bone_vector", k));
      if (!(v.norm() > 1e-6f)) ctx.error(slot("bone_vector", k), "the vector must not be zero");
      s.direction = static_cast<int>(constraints_.size());
      constraints_.push_back({.kind = ctx.param<PinType::enum_>(slot("align", k)) == 0
                                          ? ConstraintKind::aligned
                                          : ConstraintKind::perpendicular,
                              .bone = s.bone,
                              .target_ms = Vec3::UnitY(),
                              .bone_vector = v.norm() > 1e-6f ? Vec3(v.normalized()) : Vec3::UnitY(),
                              .enabled = false});
      slots_.push_back(s);
    }
  }

  Input<PinType::float_> desired_, temporal_, balance_;
  Output<PinType::bool_> converged_;
  Output<PinType::int_> iterations_;
  Output<PinType::float_> position_error_, angle_error_, balance_error_;
  Output<PinType::int_> limits_hit_;
  std::vector<Slot> slots_;                            // the slots in use
  std::vector<Output<PinType::float_>> unused_errors_;  // error pins of unused slots (stay 0)
  std::vector<FullBodyJoint> joints_;                  // one per skeleton joint
  std::vector<FullBodyConstraint> constraints_;        // templates: bones, kinds, offsets
  std::vector<SupportPoint> support_;                  // weights as in the file
  std::vector<int> support_pin_;                       // per point: its support_weight pin, or -1
  Input<PinType::float_> support_weight_[support_pin_count];
  Vec3 up_ = Vec3::UnitY();
  FullBodySettings settings_;
};

}  // namespace

Status register_full_body_ik(NodeRegistry& registry) {
  return registry.add<FullBodyIKNode>(module_name);
}

}  // namespace ikg::ik::nodes
