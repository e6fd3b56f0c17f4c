// IK nodes allocate nothing per frame: counted by tests/support/allocation_counter, armed only
// around the frames under test.
#include <atomic>
#include <cstdlib>
#include <new>
#include <string>
#include <vector>

#include "graph/graph_test_util.h"
#include "support/allocation_counter.h"
#include "ikg/ik/nodes.h"

namespace {

std::atomic<bool>& armed = ikg::test::allocation_counting_armed();
std::atomic<long>& allocations = ikg::test::allocation_count();

}  // namespace

namespace ikg {
namespace {

TEST_CASE("TwoBoneIK, FABRIK, CCDIK, FullBodyIK, Ground, FootContacts and FootPlant frames allocate nothing", "[plugin][ik_node_allocation]") {
  // The Ground node samples a heightfield read at compile; CCDIK's target is the point on it.
  test::TempDir dir("ikg-alloc");
  Heightfield field{.width = 3, .height = 3, .heights = {0, 0.1f, 0, 0.2f, 0.3f, 0.1f, 0, 0.05f, 0},
                    .origin = Vec2(-0.5f, 0.0f), .size = Vec2(1.0f, 1.0f)};
  REQUIRE(write_heightfield(dir / "ground.exr", field).ok());
  NodeRegistry registry;
  register_core_nodes(registry);
  REQUIRE(ik::register_ik_nodes(registry).ok());
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  // Every option that has a per-frame cost: pole, soften, stretch, a bone-space target, a
  // component-space tip rotation, then two chain solves on the other leg.
  const CompiledGraphPtr graph = test::compile_ok(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "leg_l": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "bend_source": "pole_vector",
                "pole": [0, 0, 1], "soften": 0.97, "stretch": true, "target_space": "bone",
                "target_bone": "pelvis", "target": [0.1, -0.8, 0.2], "tip_rotation": "keep_component",
                "alpha": 0.7},
      "leg_r": {"type": "FABRIK", "pose": "@leg_l", "root": "thigh_r", "tip": "foot_r",
                "target": [-0.1, 0.3, 0.4], "tolerance": 1e-5, "max_iterations": 50},
      "ground": {"type": "Ground", "ground": "heightfield", "heightfield": ")" +
                                                      (dir / "ground.exr").generic_string() + R"(",
                 "point": [-0.1, 0.3, 0.45]},
      "leg_r2": {"type": "CCDIK", "pose": "@leg_r", "root": "thigh_r", "tip": "foot_r",
                 "target": "@ground.projected", "alpha": 0.5},
      "body": {"type": "FullBodyIK", "pose": "@leg_r2", "bone_1": "foot_l", "target_1": [0.1, 0.2, 0.1],
               "align_weight_1": 1, "bone_2": "foot_r", "target_2": [-0.1, 0.25, 0.2],
               "rotation_weight_2": 0.5, "temporal_weight": 0.1, "balance_weight": 1, "root": "free",
               "support": [{"bone": "foot_l"}, {"bone": "foot_r"}],
               "joints": [{"bone": "shin_l", "dof": "hinge", "min": [0, 0, 0], "max": [2.5, 0, 0]},
                          {"bone": "thigh_l", "dof": "universal", "axis": [1, 0, 0], "axis2": [0, 0, 1]}]},
      "contacts": {"type": "FootContacts", "foot": "foot_l", "max_speed": 5},
      "plant": {"type": "FootPlant", "pose": "@body", "feet": [{"bone": "foot_l"}, {"bone": "foot_r"}],
                "max_speed": 5, "align_weight": "@contacts.weight", "output": "root_motion",
                "ground": "heightfield", "ground_heightfield": ")" +
                                                      (dir / "ground.exr").generic_string() + R"("},
      "out": {"type": "OutputPose", "pose": "@plant"}}})",
                                                  skeleton, clips, registry);
  GraphInstance instance(graph);
  Pose out(skeleton);
  instance.evaluate(FrameContext{}, out);  // the first frame may fill lazy caches of the runtime

  Pose previous = out;  // FullBodyIK's warm start and temporal term read the previous frame
  allocations = 0;
  armed = true;
  for (int f = 1; f <= 30; ++f) {
    instance.evaluate(
        FrameContext{.time = f / 30.0f, .dt = 1 / 30.0f, .frame = f, .previous = &previous}, out);
    previous.local = out.local;
    previous.model = out.model;
  }
  armed = false;
  CHECK(allocations.load() == 0);
  for (const char* id : {"leg_l", "leg_r", "ground", "leg_r2", "body", "contacts", "plant"})
    CHECK(instance.diagnostics()[graph->find_node(id)].frames_evaluated == 31);

  // The counter counts (so the check above can fail).
  armed = true;
  std::vector<int>* v = new std::vector<int>(10);
  armed = false;
  delete v;
  CHECK(allocations.load() >= 2);
}

}  // namespace
}  // namespace ikg
