// TwoBoneIK node: binds a root -> mid -> tip limb, reads its pins, runs ik::TwoBoneIK, blends by
// alpha through SkeletalControl (Unreal's Two Bone IK node, with the fixes its users ask for).
#include <numbers>
#include <string>
#include <vector>

#include "ikg/graph/skeletal_control.h"
#include "ikg/ik/nodes.h"
#include "ikg/ik/two_bone_ik.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

enum TargetSpace : std::int32_t { component_space = 0, bone_space = 1 };

// The solver job lives in the instance state: it is filled in can_evaluate() (so that a frame whose
// inputs fail validate() passes through with the reason) and run in solve(); the previous frame's
// bend feeds the flip guard.
struct TwoBoneState final : NodeState {
  TwoBoneIK job;
  TwoBoneIKOutput out;
  Vec3 previous_bend = Vec3::Zero();
  bool has_previous_bend = false;
  Vec3 hinge = Vec3::Zero();  // the job's mid_hinge points here when the graph gives one
};

class TwoBoneIKNode final : public SkeletalControl {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "TwoBoneIK",
        .category = "IK",
        .doc = "Analytic two-bone IK (thigh-calf-foot, upper arm-forearm-hand) toward a target",
        .inputs = input_pins({
            {.name = "target",
             .type = PinType::vec3,
             .units = "m",
             .doc = "where the tip goes: component space, or in target_bone's frame"},
            {.name = "target_rotation",
             .type = PinType::quat,
             .default_value = Quat(Quat::Identity()),
             .doc = "the tip's rotation when tip_rotation is match_target, same space as target"},
            {.name = "pole",
             .type = PinType::vec3,
             .default_value = Vec3(Vec3::UnitZ()),
             .units = "m",
             .doc = "component space: the bend direction (pole_vector) or a point the knee points "
                    "at (joint_target); unused with bend_source incoming"},
            {.name = "pole_weight",
             .type = PinType::float_,
             .default_value = 1.0f,
             .min = 0.0f,
             .max = 1.0f,
             .units = "1",
             .doc = "bend plane from the incoming pose's (0) to the pole's (1)"},
            {.name = "twist",
             .type = PinType::float_,
             .default_value = 0.0f,
             .units = "rad",
             .doc = "extra turn of the bend plane about the root -> target axis"},
            {.name = "position_weight",
             .type = PinType::float_,
             .default_value = 1.0f,
             .min = 0.0f,
             .max = 1.0f,
             .units = "1",
             .doc = "from the incoming tip position (0) to the target (1)"},
            {.name = "rotation_weight",
             .type = PinType::float_,
             .default_value = 1.0f,
             .min = 0.0f,
             .max = 1.0f,
             .units = "1",
             .doc = "tip rotation from keep_local (0) to tip_rotation (1)"},
            {.name = "soften",
             .type = PinType::float_,
             .default_value = 1.0f,
             .min = 0.01f,
             .max = 1.0f,
             .units = "1",
             .doc = "beyond this fraction of the reach the tip eases into full extension (no "
                    "knee pop); 1 disables, 0.97 is typical"},
        }),
        .outputs = output_pins({
            {.name = "reached",
             .type = PinType::bool_,
             .doc = "the tip is within reach_tolerance x limb length of the target"},
            {.name = "distance",
             .type = PinType::float_,
             .units = "m",
             .doc = "tip to target after the solve, component space; 0 when passed through"},
            {.name = "flip_guard_acted",
             .type = PinType::bool_,
             .doc = "the pole's bend was replaced by the solution continuous with the last one"},
            {.name = "soften_acted",
             .type = PinType::bool_,
             .doc = "the target was pulled in by soften"},
            {.name = "stretch_scale",
             .type = PinType::float_,
             .units = "1",
             .doc = "how much the bones were lengthened (1: not at all)"},
        }),
        .params =
            {
                {.name = "tip", .type = PinType::bone, .doc = "the end of the limb (foot, hand)"},
                {.name = "mid",
                 .type = PinType::bone,
                 .default_value = std::string(),
                 .doc = "the middle joint (knee, elbow); default: the tip's parent"},
                {.name = "root",
                 .type = PinType::bone,
                 .default_value = std::string(),
                 .doc = "the top of the limb (thigh, upper arm); default: the mid's parent"},
                {.name = "target_space",
                 .type = PinType::enum_,
                 .default_value = std::string("component"),
                 .doc = "what target and target_rotation are relative to",
                 .enum_values = {"component", "bone"}},
                {.name = "target_bone",
                 .type = PinType::bone,
                 .default_value = std::string(),
                 .doc = "with target_space bone: the bone whose frame target is in"},
                {.name = "tip_rotation",
                 .type = PinType::enum_,
                 .default_value = std::string("keep_local"),
                 .doc =
                     "the tip turns with the mid (keep_local), keeps its component-space rotation "
                     "(keep_component) or takes target_rotation (match_target)",
                 .enum_values = {"keep_local", "keep_component", "match_target"}},
                {.name = "bend_source",
                 .type = PinType::enum_,
                 .default_value = std::string("incoming"),
                 .doc = "the bend plane: the incoming pose's, or the pole's (pole_vector, "
                        "joint_target)",
                 .enum_values = {"incoming", "pole_vector", "joint_target"}},
                {.name = "hinge",
                 .type = PinType::vec3,
                 .default_value = Vec3(Vec3::Zero()),
                 .doc = "the mid joint's hinge axis in its own frame (a knee's or an elbow's; "
                        "its sign is the way the limb folds): the mid turns about it, which "
                        "stays smooth where the incoming limb is nearly straight and its plane "
                        "is noise; zero: the incoming plane's normal"},
                {.name = "flip_guard",
                 .type = PinType::bool_,
                 .default_value = true,
                 .doc =
                     "keep the bend continuous with the previous frame when the target crosses the "
                     "pole line"},
                {.name = "pole_fade_angle",
                 .type = PinType::float_,
                 .default_value = 0.15f,
                 .min = 0.0f,
                 .max = std::numbers::pi_v<float> / 2,
                 .units = "rad",
                 .doc =
                     "near the pole line the pole's influence fades to the incoming plane; 0: off"},
                {.name = "stretch",
                 .type = PinType::bool_,
                 .default_value = false,
                 .doc = "lengthen the bones toward targets out of reach"},
                {.name = "stretch_start",
                 .type = PinType::float_,
                 .default_value = 1.0f,
                 .min = 0.01f,
                 .max = 1.0f,
                 .units = "1",
                 .doc = "extension ratio the stretched limb keeps"},
                {.name = "stretch_max_scale",
                 .type = PinType::float_,
                 .default_value = 1.2f,
                 .min = 1.0f,
                 .max = 10.0f,
                 .units = "1",
                 .doc = "longest stretch, as a factor of the bone lengths"},
                {.name = "cap_at_input_extension",
                 .type = PinType::bool_,
                 .default_value = false,
                 .doc = "never straighten the limb beyond the incoming pose's extension"},
                {.name = "reach_tolerance",
                 .type = PinType::float_,
                 .default_value = 1e-5f,
                 .min = 1e-9f,
                 .max = 1.0f,
                 .units = "1",
                 .doc = "reached: distance <= this x limb length"},
            },
    };
    return d;
  }

  std::unique_ptr<NodeState> make_state(const Skeleton&) const override {
    auto state = std::make_unique<TwoBoneState>();
    TwoBoneIK& job = state->job;
    job.tip_rotation = tip_rotation_;
    job.bend_source = bend_source_;
    job.flip_guard = flip_guard_;
    job.pole_fade_angle = pole_fade_angle_;
    job.stretch = stretch_;
    job.stretch_start = stretch_start_;
    job.stretch_max_scale = stretch_max_scale_;
    job.cap_at_input_extension = cap_;
    job.reach_tolerance = reach_tolerance_;
    if (hinge_ != Vec3::Zero()) {
      state->hinge = hinge_;
      job.mid_hinge = &state->hinge;
    }
    return state;
  }

 protected:
  void compile_control(NodeCompileContext& ctx) override {
    target_ = ctx.input<PinType::vec3>("target");
    target_rotation_ = ctx.input<PinType::quat>("target_rotation");
    pole_ = ctx.input<PinType::vec3>("pole");
    pole_weight_ = ctx.input<PinType::float_>("pole_weight");
    twist_ = ctx.input<PinType::float_>("twist");
    position_weight_ = ctx.input<PinType::float_>("position_weight");
    rotation_weight_ = ctx.input<PinType::float_>("rotation_weight");
    soften_ = ctx.input<PinType::float_>("soften");
    reached_ = ctx.output<PinType::bool_>("reached");
    distance_ = ctx.output<PinType::float_>("distance");
    flip_acted_ = ctx.output<PinType::bool_>("flip_guard_acted");
    soften_acted_ = ctx.output<PinType::bool_>("soften_acted");
    stretch_scale_ = ctx.output<PinType::float_>("stretch_scale");

    target_space_ = ctx.param<PinType::enum_>("target_space");
    target_bone_ = ctx.param<PinType::bone>("target_bone");
    tip_rotation_ = static_cast<TipRotation>(ctx.param<PinType::enum_>("tip_rotation"));
    bend_source_ = static_cast<BendSource>(ctx.param<PinType::enum_>("bend_source"));
    flip_guard_ = ctx.param<PinType::bool_>("flip_guard");
    pole_fade_angle_ = ctx.param<PinType::float_>("pole_fade_angle");
    stretch_ = ctx.param<PinType::bool_>("stretch");
    stretch_start_ = ctx.param<PinType::float_>("stretch_start");
    stretch_max_scale_ = ctx.param<PinType::float_>("stretch_max_scale");
    cap_ = ctx.param<PinType::bool_>("cap_at_input_extension");
    reach_tolerance_ = ctx.param<PinType::float_>("reach_tolerance");
    hinge_ = ctx.param<PinType::vec3>("hinge");
    if (target_space_ == bone_space && target_bone_ < 0)
      ctx.error("target_bone", "target_space is \"bone\": name the bone the target is relative to");

    bind_chain(ctx);
  }

  const char* can_evaluate(EvalContext& ctx, GraphPose& pose,
                           NodeState* state) const noexcept override {
    assert(state != nullptr && root_ >= 0);
    auto& s = static_cast<TwoBoneState&>(*state);
    TwoBoneIK& job = s.job;
    job.root_parent_ms = parent_model(pose, root_);
    job.root_local = to_solver(pose.local(root_));
    job.mid_in_root = product_along(pose, mid_path_);
    job.tip_in_mid = product_along(pose, tip_path_);

    const Vec3& target = ctx.in(target_);
    const Quat& target_rotation = ctx.in(target_rotation_);
    if (target_space_ == bone_space) {
      const Mat4& frame = pose.model(target_bone_);
      job.target_ms = (frame * target.homogeneous()).head<3>();
      job.target_rotation_ms = Transform::from_matrix(frame).rotation * target_rotation;
    } else {
      job.target_ms = target;
      job.target_rotation_ms = target_rotation;
    }
    job.pole_ms = ctx.in(pole_);
    job.pole_weight = ctx.in(pole_weight_);
    job.twist_angle = ctx.in(twist_);
    job.position_weight = ctx.in(position_weight_);
    job.rotation_weight = ctx.in(rotation_weight_);
    job.soften = ctx.in(soften_);
    job.previous_bend_ms = s.has_previous_bend ? &s.previous_bend : nullptr;
    // Linked inputs are not range-checked at compile: the solver's rules decide, per frame.
    const IkStatus status = job.validate();
    return status ? nullptr : status.message;
  }

  void solve(EvalContext& ctx, PoseEdit& edit, NodeState* state) const noexcept override {
    auto& s = static_cast<TwoBoneState&>(*state);
    TwoBoneIKOutput& out = s.out;
    const IkStatus status = s.job.run(out);
    assert(status.ok());  // can_evaluate() validated this job
    (void)status;

    const GraphPose& pose = edit.pose();
    edit.set_local_rotation(root_, (pose.local(root_).rotation * out.root_correction).normalized());
    edit.set_local_rotation(mid_, (pose.local(mid_).rotation * out.mid_correction).normalized());
    edit.set_local_rotation(tip_, (pose.local(tip_).rotation * out.tip_correction).normalized());
    if (out.stretch_scale != 1.0f) {
      for (int j : mid_path_)
        edit.set_local_translation(j, pose.local(j).translation * out.stretch_scale);
      for (int j : tip_path_)
        edit.set_local_translation(j, pose.local(j).translation * out.stretch_scale);
    }
    s.previous_bend = out.bend_direction_ms;
    s.has_previous_bend = true;

    ctx.set(reached_, out.reached);
    ctx.set(distance_, out.distance_ms);
    ctx.set(flip_acted_, out.flip_guard_acted);
    ctx.set(soften_acted_, out.soften_acted);
    ctx.set(stretch_scale_, out.stretch_scale);
  }

  void on_pass_through(EvalContext& ctx, NodeState* state) const noexcept override {
    // The limb did not move this frame: a later solve must not keep a stale bend continuous.
    static_cast<TwoBoneState&>(*state).has_previous_bend = false;
    ctx.set(reached_, false);
    ctx.set(distance_, 0.0f);
    ctx.set(flip_acted_, false);
    ctx.set(soften_acted_, false);
    ctx.set(stretch_scale_, 1.0f);
  }

 private:
  // tip, then mid and root defaulting to the tip's parent and grandparent as in Unreal; each must
  // lie strictly above the next.
  void bind_chain(NodeCompileContext& ctx) {
    const Skeleton& skeleton = ctx.skeleton();
    const int tip = ctx.param<PinType::bone>("tip");
    int mid = ctx.param<PinType::bone>("mid");
    int root = ctx.param<PinType::bone>("root");
    if (tip < 0) return;  // missing bone, reported by the compiler
    // An unset mid or root (-1) takes its default. A named but missing one is -1 too; its error is
    // already reported, so the default only keeps the chain checks below meaningful.
    if (mid < 0) {
      mid = skeleton.parents[tip];
      if (mid < 0) {
        ctx.error("tip", "bone \"" + skeleton.names[tip] +
                             "\" has no parent to bend at: name the mid and root bones");
        return;
      }
    }
    if (root < 0) {
      root = skeleton.parents[mid];
      if (root < 0) {
        ctx.error("mid", "bone \"" + skeleton.names[mid] + "\" has no parent: name the root bone");
        return;
      }
    }
    bool ok = ctx.check_ancestor("mid", mid, "tip", tip);
    ok = ctx.check_ancestor("root", root, "mid", mid) && ok;
    if (!ok) return;
    root_ = root;
    mid_ = mid;
    tip_ = tip;
    mid_path_ = path_below(skeleton, root, mid);
    tip_path_ = path_below(skeleton, mid, tip);
  }

  Input<PinType::vec3> target_;
  Input<PinType::quat> target_rotation_;
  Input<PinType::vec3> pole_;
  Input<PinType::float_> pole_weight_;
  Input<PinType::float_> twist_;
  Input<PinType::float_> position_weight_;
  Input<PinType::float_> rotation_weight_;
  Input<PinType::float_> soften_;
  Output<PinType::bool_> reached_;
  Output<PinType::float_> distance_;
  Output<PinType::bool_> flip_acted_;
  Output<PinType::bool_> soften_acted_;
  Output<PinType::float_> stretch_scale_;

  std::int32_t target_space_ = component_space;
  int target_bone_ = -1;
  TipRotation tip_rotation_ = TipRotation::keep_local;
  BendSource bend_source_ = BendSource::incoming;
  bool flip_guard_ = true;
  float pole_fade_angle_ = 0.15f;
  bool stretch_ = false;
  float stretch_start_ = 1.0f;
  float stretch_max_scale_ = 1.2f;
  bool cap_ = false;
  float reach_tolerance_ = 1e-5f;
  Vec3 hinge_ = Vec3::Zero();

  int root_ = -1;
  int mid_ = -1;
  int tip_ = -1;
  std::vector<int> mid_path_;  // root's child ... mid: mid in the root's frame
  std::vector<int> tip_path_;  // mid's child ... tip
};

}  // namespace

Status register_two_bone_ik(NodeRegistry& registry) {
  return registry.add<TwoBoneIKNode>(module_name);
}

}  // namespace ikg::ik::nodes
