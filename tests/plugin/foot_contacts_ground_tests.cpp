// FootContacts' ground_feet: the ground speed of an in-place clip estimated from all the
// character's feet, so that two FootContacts nodes of one character agree on the ground frame,
// and with FootPlant, instead of each seeing only its own foot's stance.
#include <string>

#include "ik_node_test_util.h"
#include "ikg/graph/evaluator.h"

namespace ikg {
namespace {

Vec3 output_vec3(const CompiledGraphPtr& g, const char* node, const char* pin) {
  GraphInstance probe(g);
  Pose pose(g->skeleton());
  probe.evaluate(FrameContext{.time = 0.1f}, pose);
  const int n = g->find_node(node);
  REQUIRE(n >= 0);
  const int o = g->nodes()[static_cast<std::size_t>(n)].descriptor().find_output(pin);
  REQUIRE(o >= 0);
  return std::get<Vec3>(probe.output_value(n, o));
}

}  // namespace

TEST_CASE("FootContacts with ground_feet: two feet's nodes agree with each other and FootPlant",
          "[plugin][foot_plant]") {
  const test::Walker& w = test::in_place_walker();
  const auto graph = [&](const std::string& ground_feet) {
    const std::string extra = ground_feet.empty() ? "" : R"(, "ground_feet": )" + ground_feet;
    return test::compile_ok(
        R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
            "left": {"type": "FootContacts", "foot": "foot_l")" +
            extra + R"(},
            "right": {"type": "FootContacts", "foot": "foot_r")" +
            extra + R"(},
            "plant": {"type": "FootPlant", "pose": "@clip", "alpha": "@left.weight",
                      "align_weight": "@right.weight",
                      "feet": [{"bone": "foot_l"}, {"bone": "foot_r"}]},
            "out": {"type": "OutputPose", "pose": "@plant"}}})",
        w.skeleton, w.clips, test::ik_registry());
  };
  // The premise: from one foot each, neither is FootPlant's (0.68 and 0.67 m/s against 0.87 from
  // both feet), nor quite the other's.
  {
    const CompiledGraphPtr g = graph("");
    const Vec3 left = output_vec3(g, "left", "ground_velocity");
    const Vec3 right = output_vec3(g, "right", "ground_velocity");
    const Vec3 plant = output_vec3(g, "plant", "ground_velocity");
    INFO("one foot each: left " << left.transpose() << ", right " << right.transpose()
                                << ", FootPlant " << plant.transpose());
    CHECK((left - plant).norm() > 0.1f);
    CHECK((right - plant).norm() > 0.1f);
    CHECK((left - right).norm() > 1e-3f);
  }
  // Naming both feet, in either order and with the node's own foot among them.
  for (const char* feet : {R"([{"bone": "foot_l"}, {"bone": "foot_r"}])",
                           R"([{"bone": "foot_r"}, {"bone": "foot_l"}])"}) {
    INFO("ground_feet " << feet);
    const CompiledGraphPtr g = graph(feet);
    const Vec3 left = output_vec3(g, "left", "ground_velocity");
    const Vec3 right = output_vec3(g, "right", "ground_velocity");
    const Vec3 plant = output_vec3(g, "plant", "ground_velocity");
    INFO("left " << left.transpose() << ", right " << right.transpose() << ", FootPlant "
                 << plant.transpose());
    CHECK(plant.norm() > 0.5f);  // in place: the stance feet slide back at about 0.87 m/s
    CHECK((left - right).norm() <= 1e-6f);
    CHECK((left - plant).norm() <= 1e-6f);
  }
}

TEST_CASE("FootContacts: a ground_feet bone that is not in the skeleton is an error naming it",
          "[plugin][foot_plant]") {
  const test::Walker& w = test::in_place_walker();
  auto file = parse_graph(
      R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
          "left": {"type": "FootContacts", "foot": "foot_l", "ground_feet": [{"bone": "paw"}]},
          "blend": {"type": "Blend", "a": "@clip", "b": "@clip", "alpha": "@left.weight"},
          "out": {"type": "OutputPose", "pose": "@blend"}}})",
      "test.json");
  REQUIRE(file);
  auto g = compile(*file, CompileTarget{&w.skeleton, w.clips}, test::ik_registry());
  REQUIRE_FALSE(g);
  INFO(g.error().message);
  CHECK(g.error().message.find("ground_feet[0]") != std::string::npos);
  CHECK(g.error().message.find("paw") != std::string::npos);
}

}  // namespace ikg
