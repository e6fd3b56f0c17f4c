// Ground node: the ground below a point — height, normal, the point on the ground and its height
// above it — over a plane or an OpenEXR heightfield bound at compile (ground_params.h).
#include "ground_params.h"
#include "ikg/ik/nodes.h"
#include "node_util.h"

namespace ikg::ik::nodes {
namespace {

class GroundNode final : public Node {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "Ground",
        .category = "IK",
        .doc = "The ground below a point (plane or heightfield): height, normal, projection",
        .inputs = {{.name = "point",
                    .type = PinType::vec3,
                    .default_value = Vec3(Vec3::Zero()),
                    .units = model_length_units,
                    .doc = "component space (the space the ground is given in)"}},
        .outputs = {{.name = "height",
                     .type = PinType::float_,
                     .units = model_length_units,
                     .doc = "the ground's height straight below (or above) the point"},
                    {.name = "normal",
                     .type = PinType::vec3,
                     .doc = "the ground's unit upward normal there"},
                    {.name = "projected",
                     .type = PinType::vec3,
                     .units = model_length_units,
                     .doc = "the point moved vertically onto the ground"},
                    {.name = "above",
                     .type = PinType::float_,
                     .units = model_length_units,
                     .doc = "the point's height above the ground (negative: below it)"}},
        .params = ground_params(),
    };
    return d;
  }

  const Ground* ground() const override { return &ground_; }

  void compile(NodeCompileContext& ctx) override {
    point_ = ctx.input<PinType::vec3>("point");
    height_ = ctx.output<PinType::float_>("height");
    normal_ = ctx.output<PinType::vec3>("normal");
    projected_ = ctx.output<PinType::vec3>("projected");
    above_ = ctx.output<PinType::float_>("above");
    if (Result<Ground> g = compile_ground(ctx); g) ground_ = std::move(*g);
  }

  void evaluate(EvalContext& ctx, NodeState*) const noexcept override {
    const Vec3& p = ctx.in(point_);
    const float h = ground_.height_at(p.x(), p.z());
    ctx.set(height_, h);
    ctx.set(normal_, ground_.normal_at(p.x(), p.z()));
    ctx.set(projected_, Vec3(p.x(), h, p.z()));
    ctx.set(above_, ground_.height_above(p));
  }

 private:
  Input<PinType::vec3> point_;
  Output<PinType::float_> height_;
  Output<PinType::vec3> normal_;
  Output<PinType::vec3> projected_;
  Output<PinType::float_> above_;
  Ground ground_;
};

}  // namespace

Status register_ground(NodeRegistry& registry) {
  return registry.add<GroundNode>(module_name);
}

}  // namespace ikg::ik::nodes
