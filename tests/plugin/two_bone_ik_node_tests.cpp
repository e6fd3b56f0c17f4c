// The TwoBoneIK graph node: in a graph over small skeletons and the bundled character, statically
// registered and loaded from the plugin module.
#include <cmath>
#include <string>
#include <vector>

#include "graph/graph_test_util.h"
#include "ikg/graph/plugin_loader.h"
#include "ikg/ik/nodes.h"

namespace ikg {
namespace {

using test::compile_errors;
using test::compile_ok;

const NodeRegistry& ik_registry() {
  static const NodeRegistry registry = [] {
    NodeRegistry r;
    register_core_nodes(r);
    Status s = ik::register_ik_nodes(r);
    REQUIRE(s.ok());
    return r;
  }();
  return registry;
}

std::string graph_json(const std::string& ik_fields, const std::string& clip = "\"Walk\"") {
  return R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": )" +
         clip + R"(},
      "ik": {"type": "TwoBoneIK", "pose": "@clip", )" +
         ik_fields + R"(},
      "out": {"type": "OutputPose", "pose": "@ik"}}})";
}

std::string vec3_json(const Vec3& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "[%.9g, %.9g, %.9g]", v.x(), v.y(), v.z());
  return buf;
}

Vec3 position(const Mat4& m) {
  return m.block<3, 1>(0, 3);
}

// The graph's output and the same clip through SampleClip -> OutputPose, at one time.
struct Frame {
  Pose ik;
  Pose input;
};

Frame run_frame(const CompiledGraphPtr& graph, const Skeleton& skeleton,
                std::span<const Clip> clips, float time, const std::string& clip = "\"Walk\"") {
  const CompiledGraphPtr plain = compile_ok(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": )" +
                                                clip + R"(},
      "out": {"type": "OutputPose", "pose": "@clip"}}})",
                                            skeleton, clips);
  Frame f{Pose(skeleton), Pose(skeleton)};
  GraphInstance a(graph);
  GraphInstance b(plain);
  a.evaluate(FrameContext{.time = time}, f.ik);
  b.evaluate(FrameContext{.time = time}, f.input);
  return f;
}

// The clip's pose at `time` without IK (SampleClip -> OutputPose).
Pose input_pose(const Skeleton& skeleton, std::span<const Clip> clips, float time) {
  const CompiledGraphPtr plain = compile_ok(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": 0},
      "out": {"type": "OutputPose", "pose": "@clip"}}})",
                                            skeleton, clips);
  Pose pose(skeleton);
  GraphInstance(plain).evaluate(FrameContext{.time = time}, pose);
  return pose;
}

float distance(const Pose& pose, int a, int b) {
  return (position(pose.model[a]) - position(pose.model[b])).norm();
}

TEST_CASE("TwoBoneIK: the foot reaches a reachable target, the rest of the pose is untouched",
          "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const int thigh = skeleton.find("thigh_l"), shin = skeleton.find("shin_l");
  const int foot = skeleton.find("foot_l");
  const float leg = 0.9f;

  // The clip moves the hip; offsets from it within 0.85 m are reachable by the 0.9 m leg.
  const Vec3 hip = position(input_pose(skeleton, clips, 0.5f).model[thigh]);
  for (const Vec3& offset : {Vec3(0.0f, -0.7f, 0.15f), Vec3(0.2f, -0.5f, 0.5f),
                             Vec3(-0.2f, -0.8f, 0.1f), Vec3(0.0f, -0.2f, 0.1f)}) {
    const Vec3 target = hip + offset;
    CAPTURE(target.transpose());
    const CompiledGraphPtr graph =
        compile_ok(graph_json(R"("tip": "foot_l", "target": )" + vec3_json(target)), skeleton,
                   clips, ik_registry());
    const Frame f = run_frame(graph, skeleton, clips, 0.5f);
    CHECK((position(f.ik.model[foot]) - target).norm() <= 1e-5f * leg);
    // Bones keep their lengths (no stretch).
    CHECK(distance(f.ik, thigh, shin) == Approx(distance(f.input, thigh, shin)).epsilon(1e-5));
    CHECK(distance(f.ik, shin, foot) == Approx(distance(f.input, shin, foot)).epsilon(1e-5));
    // Joints outside the leg: exactly the input.
    for (const char* name : {"root", "pelvis", "thigh_r", "shin_r", "foot_r"}) {
      const int j = skeleton.find(name);
      CHECK(test::max_abs_diff(f.ik.model[j], f.input.model[j]) == 0.0f);
      CHECK(f.ik.local[j].rotation.coeffs() == f.input.local[j].rotation.coeffs());
    }
  }
}

TEST_CASE("TwoBoneIK: a hinge turns the knee about that axis only", "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const int thigh = skeleton.find("thigh_l"), shin = skeleton.find("shin_l");
  const int foot = skeleton.find("foot_l");
  const Vec3 hip = position(input_pose(skeleton, clips, 0.5f).model[thigh]);
  const Vec3 target = hip + Vec3(0.05f, -0.7f, 0.15f);
  const Vec3 hinge = Vec3(1.0f, 0.0f, 0.3f).normalized();
  // How far the knee's correction moves the hinge (made perpendicular to the upper bone, as the
  // solver does), in the knee's own frame.
  const auto hinge_moved = [&](const char* extra) {
    const CompiledGraphPtr graph = compile_ok(
        graph_json(std::string(R"("tip": "foot_l", "target": )") + vec3_json(target) + extra),
        skeleton, clips, ik_registry());
    const Frame f = run_frame(graph, skeleton, clips, 0.5f);
    CHECK((position(f.ik.model[foot]) - target).norm() <= 1e-5f);
    const Quat in = f.input.local[shin].rotation, out = f.ik.local[shin].rotation;
    const Vec3 upper = (in.conjugate() * f.input.local[shin].translation).normalized();
    const Vec3 axis = (hinge - upper * hinge.dot(upper)).normalized();
    return ((in.conjugate() * out) * axis - axis).norm();
  };
  const float with_hinge = hinge_moved(R"(, "hinge": [1, 0, 0.3])");
  const float without = hinge_moved("");
  INFO("the hinge moves by " << with_hinge << " about it, " << without << " about the incoming plane");
  CHECK(with_hinge < 1e-5f);
  CHECK(without > 1e-3f);
}

TEST_CASE("TwoBoneIK: alpha 0 gives the input pose exactly, outputs report the solve",
          "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const CompiledGraphPtr off =
      compile_ok(graph_json(R"("tip": "foot_l", "target": [0.1, 0.3, 0.15], "alpha": 0)"), skeleton,
                 clips, ik_registry());
  const Frame f = run_frame(off, skeleton, clips, 0.5f);
  CHECK(test::max_pose_diff(f.ik, f.input) == 0.0f);
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    CHECK(f.ik.local[j].rotation.coeffs() == f.input.local[j].rotation.coeffs());
    CHECK(f.ik.local[j].translation == f.input.local[j].translation);
  }

  // Unreachable: not reached, distance reported, the leg straight toward the target.
  const CompiledGraphPtr far = compile_ok(
      graph_json(R"("tip": "foot_l", "target": [0.1, -1.0, 0.3])"), skeleton, clips, ik_registry());
  GraphInstance instance(far);
  instance.evaluate(FrameContext{.time = 0.5f});
  const int ik = far->find_node("ik");
  const NodeDescriptor& d = far->nodes()[ik].descriptor();
  CHECK_FALSE(std::get<bool>(instance.output_value(ik, d.find_output("reached"))));
  const Vec3 hip = position(input_pose(skeleton, clips, 0.5f).model[skeleton.find("thigh_l")]);
  const float hip_to_target = (Vec3(0.1f, -1.0f, 0.3f) - hip).norm();
  CHECK(std::get<float>(instance.output_value(ik, d.find_output("distance"))) ==
        Approx(hip_to_target - 0.9f).epsilon(1e-4));
  CHECK(instance.diagnostics()[ik].frames_evaluated == 1);

  // Reachable: reached, distance ~ 0.
  const CompiledGraphPtr near = compile_ok(
      graph_json(R"("tip": "foot_l", "target": [0.1, 0.3, 0.15])"), skeleton, clips, ik_registry());
  GraphInstance near_instance(near);
  near_instance.evaluate(FrameContext{.time = 0.5f});
  CHECK(std::get<bool>(near_instance.output_value(ik, d.find_output("reached"))));
  CHECK(std::get<float>(near_instance.output_value(ik, d.find_output("distance"))) < 1e-5f);
}

TEST_CASE("TwoBoneIK: stretch lengthens the leg to an out-of-reach target",
          "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const Vec3 target(0.1f, 0.05f, 0.2f);  // 0.97 m from the hip: 8% beyond the 0.9 m leg
  const CompiledGraphPtr graph = compile_ok(
      graph_json(R"("tip": "foot_l", "stretch": true, "stretch_max_scale": 1.2, "target": )" +
                 vec3_json(target)),
      skeleton, clips, ik_registry());
  const Frame f = run_frame(graph, skeleton, clips, 0.5f);
  CHECK((position(f.ik.model[skeleton.find("foot_l")]) - target).norm() <= 1e-5f * 0.9f * 1.2f);
}

TEST_CASE("TwoBoneIK: bone errors are compile errors naming the node and the pin",
          "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  std::vector<std::string> lines = compile_errors(
      graph_json(R"("tip": "foot_x", "target": [0, 0, 0])"), skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].starts_with(
      "walk_plant.json: nodes.ik.tip: bone \"foot_x\" not in skeleton \"Armature\" (nearest: "));

  // The tip is not below the mid (another leg's foot).
  lines = compile_errors(graph_json(R"("root": "thigh_l", "mid": "shin_l", "tip": "foot_r",
                                       "target": [0, 0, 0])"),
                         skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] ==
        "walk_plant.json: nodes.ik.tip: bone \"foot_r\" is not below mid \"shin_l\" in skeleton "
        "\"Armature\"");

  // The root is not above the default mid (the tip's parent).
  lines = compile_errors(graph_json(R"("root": "thigh_r", "tip": "foot_l", "target": [0, 0, 0])"),
                         skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] ==
        "walk_plant.json: nodes.ik.mid: bone \"shin_l\" is not below root \"thigh_r\" in skeleton "
        "\"Armature\"");

  // A tip without a grandparent has no default root.
  lines = compile_errors(graph_json(R"("tip": "pelvis", "target": [0, 0, 0])"), skeleton, clips,
                         ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] ==
        "walk_plant.json: nodes.ik.mid: bone \"root\" has no parent: name the root bone");

  // The target is required; a bone-space target needs its bone.
  lines = compile_errors(graph_json(R"("tip": "foot_l")"), skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].starts_with("walk_plant.json: nodes.ik.target: "));
  lines =
      compile_errors(graph_json(R"("tip": "foot_l", "target_space": "bone", "target": [0, 0, 0])"),
                     skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] ==
        "walk_plant.json: nodes.ik.target_bone: target_space is \"bone\": name the bone the "
        "target is relative to");
}

TEST_CASE("TwoBoneIK: a target in a bone's frame", "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  // 0.7 m below the pelvis, which the clip moves along +z: the target follows it.
  const CompiledGraphPtr graph = compile_ok(
      graph_json(
          R"("tip": "foot_l", "target_space": "bone", "target_bone": "pelvis", "target": [0.1, -0.7, 0.1])"),
      skeleton, clips, ik_registry());
  const Frame f = run_frame(graph, skeleton, clips, 0.5f);
  const Vec3 target =
      (f.input.model[skeleton.find("pelvis")] * Eigen::Vector4f(0.1f, -0.7f, 0.1f, 1)).head<3>();
  CHECK((position(f.ik.model[skeleton.find("foot_l")]) - target).norm() <= 1e-5f * 0.9f);
}

TEST_CASE("TwoBoneIK on the bundled character: the left foot reaches, nothing else moves",
          "[plugin][two_bone_ik_node]") {
  const auto path = test::sample_character();
  if (!std::filesystem::exists(path)) IKG_SKIP("no " << path.string());
  Result<GltfDocument> doc = load_gltf(path);
  REQUIRE(doc.ok());
  const Skeleton& skeleton = doc->skeletons[0];
  std::vector<Clip> clips;
  for (const Clip& c : doc->clips) clips.push_back(bind(c, skeleton));
  REQUIRE_FALSE(clips.empty());
  const int thigh = skeleton.find("thigh_l"), calf = skeleton.find("calf_l");
  const int foot = skeleton.find("foot_l");
  REQUIRE(thigh >= 0);
  REQUIRE(calf >= 0);
  REQUIRE(foot >= 0);

  for (float t : {0.0f, 0.3f, 0.6f}) {
    CAPTURE(t);
    // The foot's own position, lifted 5 cm and pulled 3 cm forward: reachable by bending more.
    const CompiledGraphPtr plain = compile_ok(R"({"ikgraph": 1, "nodes": {
        "clip": {"type": "SampleClip", "clip": 0},
        "out": {"type": "OutputPose", "pose": "@clip"}}})",
                                              skeleton, clips);
    GraphInstance in(plain);
    Pose input(skeleton);
    in.evaluate(FrameContext{.time = t}, input);
    const float leg = distance(input, thigh, calf) + distance(input, calf, foot);
    const Vec3 target = position(input.model[foot]) + Vec3(0.0f, 0.05f, 0.03f);

    const CompiledGraphPtr graph =
        compile_ok(graph_json(R"("tip": "foot_l", "target": )" + vec3_json(target), "0"), skeleton,
                   clips, ik_registry());
    const Frame f = run_frame(graph, skeleton, clips, t, "0");
    CHECK((position(f.ik.model[foot]) - target).norm() <= 1e-5f * leg);
    CHECK(distance(f.ik, thigh, calf) == Approx(distance(input, thigh, calf)).epsilon(1e-5));
    CHECK(distance(f.ik, calf, foot) == Approx(distance(input, calf, foot)).epsilon(1e-5));
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      if (skeleton.is_ancestor(thigh, j) || j == thigh) continue;
      CAPTURE(skeleton.names[j]);
      CHECK(test::max_abs_diff(f.ik.model[j], f.input.model[j]) == 0.0f);
    }
  }
}

#ifdef IKG_IK_PLUGIN_DIR
TEST_CASE("The IK module loads from the plugins folder and registers TwoBoneIK", "[plugin]") {
  ::unsetenv("IKGRAPH_PLUGIN_PATH");
  NodeRegistry registry;
  register_core_nodes(registry);
  // IKG_IK_PLUGIN_DIR is <build>/tools/ikgraph/plugins: its parent is where ikgraph lives.
  const std::filesystem::path exe_dir = std::filesystem::path(IKG_IK_PLUGIN_DIR).parent_path();
  Result<PluginSet> plugins = load_plugins({}, exe_dir, registry);
  INFO((plugins ? std::string() : plugins.error().message));
  REQUIRE(plugins.ok());
  REQUIRE(plugins->plugins().size() == 1);
  CHECK(plugins->plugins()[0].descriptor.name == "IK");
  const NodeType* type = registry.find("TwoBoneIK");
  REQUIRE(type != nullptr);
  CHECK(type->module == "IK");

  // The module's node solves like the statically linked one, bit for bit.
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const std::string json = graph_json(R"("tip": "foot_l", "target": [0.1, 0.3, 0.15])");
  const Frame a = run_frame(compile_ok(json, skeleton, clips, registry), skeleton, clips, 0.5f);
  const Frame b =
      run_frame(compile_ok(json, skeleton, clips, ik_registry()), skeleton, clips, 0.5f);
  CHECK(test::max_pose_diff(a.ik, b.ik) == 0.0f);
  CHECK(test::max_pose_diff(a.ik, a.input) > 0.01f);

  // Loaded twice: the second is refused, naming both.
  PluginSet again;
  Status twice = again.load(plugins->plugins()[0].descriptor.file, registry);
  REQUIRE_FALSE(twice.ok());
  CHECK(twice.error().message.find("\"TwoBoneIK\" of module ikg_ik_plugin is already registered "
                                   "by module IK") != std::string::npos);
}
#endif

}  // namespace
}  // namespace ikg

namespace ikg {
namespace {

// The smallest angle between two rotations, radians.
float angle_between(const Mat4& a, const Mat4& b) {
  const Quat qa(Transform::from_matrix(a).rotation), qb(Transform::from_matrix(b).rotation);
  return qa.angularDistance(qb);
}

TEST_CASE("TwoBoneIK: a target swept through the pole line moves the leg continuously",
          "[plugin][two_bone_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  // A nearly still clip (the root bobs 2 cm), so that every change of the leg comes from the IK.
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 0.0f, 0.0f)};
  // The target sweeps past the hip's pole line (hip + s * +z) from below to above, in 60 frames,
  // driven by the clip time through Vec3Lerp; the knee points along +z.
  const Vec3 hip = position(input_pose(skeleton, clips, 0.0f).model[skeleton.find("thigh_l")]);
  const Vec3 a = hip + Vec3(0.0f, -0.3f, 0.5f), b = hip + Vec3(0.0f, 0.3f, 0.5f);
  for (const char* guard : {"true", "false"}) {
    CAPTURE(guard);
    const CompiledGraphPtr graph = compile_ok(
        R"({"ikgraph": 1, "nodes": {
        "clip": {"type": "SampleClip", "clip": "Walk", "loop": false},
        "target": {"type": "Vec3Lerp", "a": )" +
            vec3_json(a) + R"(, "b": )" + vec3_json(b) + R"(, "alpha": "@clip.time"},
        "ik": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "target": "@target",
               "bend_source": "pole_vector", "pole": [0, 0, 1], "flip_guard": )" +
            guard + R"(},
        "out": {"type": "OutputPose", "pose": "@ik"}}})",
        skeleton, clips, ik_registry());
    GraphInstance instance(graph);
    Pose previous(skeleton), pose(skeleton);
    float largest_step = 0.0f;
    const int thigh = skeleton.find("thigh_l"), shin = skeleton.find("shin_l");
    const int foot = skeleton.find("foot_l");
    for (int f = 0; f <= 60; ++f) {
      const float t = f / 60.0f;
      instance.evaluate(FrameContext{.time = t, .dt = f ? 1 / 60.0f : 0.0f, .frame = f}, pose);
      const Vec3 target = a + (b - a) * t;
      CHECK((position(pose.model[foot]) - target).norm() <= 1e-5f * 0.9f);
      if (f > 0) {
        largest_step =
            std::max(largest_step, angle_between(pose.model[thigh], previous.model[thigh]));
        largest_step =
            std::max(largest_step, angle_between(pose.model[shin], previous.model[shin]));
      }
      std::swap(previous, pose);
    }
    // The target moves 1 cm per frame at about 0.55 m from the hip: about 0.02 rad per frame for
    // the thigh. Without the guard the pole's side flips as the target crosses its line and the
    // knee swings over (the Unreal complaint): proof that this measure sees flips.
    if (std::string(guard) == "true")
      CHECK(largest_step < 0.1f);
    else
      CHECK(largest_step > 1.0f);
  }
}

}  // namespace
}  // namespace ikg
