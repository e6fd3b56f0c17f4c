// FootContacts node: one foot's contact state, plant weight and planted position per frame, from
// the contacts planned over the whole clip at compile (foot_plan.h).
#include <algorithm>
#include <vector>

#include "foot_plan.h"
#include "ikg/graph/node.h"
#include "ikg/ik/nodes.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

// FootContacts: one foot's contact state, plant weight and planted position per frame, for graphs
// that build their own planting from TwoBoneIK or FullBodyIK nodes.
class FootContactsNode final : public Node {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "FootContacts",
        .category = "IK",
        .doc = "When one foot is planted in the whole clip, its plant weight and planted position",
        .inputs = {},
        .outputs =
            {
                {.name = "contact", .type = PinType::bool_, .doc = "planted (weight 1) this frame"},
                {.name = "weight",
                 .type = PinType::float_,
                 .units = "1",
                 .doc = "plant weight: 0 in the swing, easing to 1 over blend_time"},
                {.name = "planted",
                 .type = PinType::vec3,
                 .units = model_length_units,
                 .doc = "the planted position of the current or nearest contact, component space, "
                        "moving with the ground frame of an in-place clip"},
                {.name = "ground_velocity",
                 .type = PinType::vec3,
                 .units = model_speed_units,
                 .doc = "the ground frame's velocity (zero for root motion)"},
            },
        .params = concat(
            std::vector<PinDesc>{
                {.name = "foot", .type = PinType::bone, .doc = "the foot's contact joint (ankle)"},
                given_contacts_param(),
                // One foot sees the ground only while it stands: the estimate from all of a
                // character's feet is FootPlant's, so that every FootContacts node of the
                // character and its FootPlant agree on one ground frame.
                {.name = "ground_feet",
                 .type = PinType::list,
                 .doc = "with ground_motion auto: the contact joints (ankles) of all the "
                        "character's feet, the ground speed estimated from them as FootPlant "
                        "does; default: from `foot` alone",
                 .fields = {{.name = "bone",
                             .type = PinType::bone,
                             .doc = "a foot's contact joint; `foot` may be among them"}}},
            },
            plan_params()),
    };
    return d;
  }

  void compile(NodeCompileContext& ctx) override {
    contact_ = ctx.output<PinType::bool_>("contact");
    weight_ = ctx.output<PinType::float_>("weight");
    planted_ = ctx.output<PinType::vec3>("planted");
    velocity_ = ctx.output<PinType::vec3>("ground_velocity");
    const int foot = ctx.param<PinType::bone>("foot");
    const FootPlanSettings settings = compile_plan_settings(ctx);
    const Clip* clip = compile_plan_clip(ctx);
    const std::vector<GivenContact> given = compile_given_contacts(ctx, 1, clip);
    if (foot < 0 || !clip) return;
    // The foot first (its contacts are the plan's foot 0), then the others the ground is
    // estimated from.
    std::vector<int> feet{foot};
    for (const Record& r : ctx.records("ground_feet")) {
      const int bone = field<PinType::bone>(r, "bone");
      if (bone >= 0 && std::find(feet.begin(), feet.end(), bone) == feet.end())
        feet.push_back(bone);
    }
    auto plan = plan_feet(ctx.skeleton(), *clip, feet, given, settings);
    if (!plan) {
      ctx.error("foot", plan.error().message);
      return;
    }
    plan_ = std::move(*plan);
  }

  void evaluate(EvalContext& ctx, NodeState*) const noexcept override {
    if (plan_.contacts.empty()) {
      ctx.pass_through("not compiled");
      return;
    }
    const float t = ctx.frame().time;
    const FootAtTime at = foot_at(plan_, 0, t);
    const auto& contacts = plan_.contacts[0];
    int c = at.contact >= 0 ? at.contact : (at.swing < 0.5f ? at.previous : at.next);
    Vec3 planted = Vec3::Zero();
    if (c >= 0) {
      const PlannedContact& pc = contacts[static_cast<std::size_t>(c)];
      const float time = at.contact >= 0 ? at.contact_time : pc.start;
      // A swing's neighbour in the loop before (previous_cycle -1) or after lies a loop's travel
      // away: contact_cycle counts the other way.
      const int cycle = at.contact >= 0   ? at.contact_cycle
                        : at.swing < 0.5f ? -at.previous_cycle
                                          : -at.next_cycle;
      planted = planted_in_model(plan_, pc, time, cycle);
    }
    ctx.set(contact_, at.planted);
    ctx.set(weight_, at.weight);
    ctx.set(planted_, planted);
    ctx.set(velocity_, plan_.velocity);
  }

 private:
  Output<PinType::bool_> contact_;
  Output<PinType::float_> weight_;
  Output<PinType::vec3> planted_;
  Output<PinType::vec3> velocity_;
  FootPlan plan_;
};

}  // namespace

Status register_foot_contacts(NodeRegistry& registry) {
  return registry.add<FootContactsNode>(module_name);
}

}  // namespace ikg::ik::nodes
