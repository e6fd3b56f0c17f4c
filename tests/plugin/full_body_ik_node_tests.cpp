// The FullBodyIK graph node: effector slots, rig settings and balance from the graph file,
// support weighted per frame, the warm start.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "ik_node_test_util.h"
#include "ikg/graph/baker.h"
#include "ikg/ik/full_body_ik.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/sampling.h"
#include "support/allocation_counter.h"
#include "support/test_support.h"

namespace ikg {
namespace {

using test::ik_registry;
using test::position;
using test::walker;
using test::Walker;

std::string body_graph(const std::string& fields) {
  return R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "ik": {"type": "FullBodyIK", "pose": "@clip", )" +
         fields + R"(},
      "out": {"type": "OutputPose", "pose": "@ik"}}})";
}

const auto vec = test::vec_text;

// The clip's pose at t = 0.5 s, as the node receives it.
Pose input_pose(const Skeleton& skeleton, const std::vector<Clip>& clips) {
  Pose input(skeleton);
  GraphInstance(test::compile_ok(body_graph(R"("alpha": 0)"), skeleton, clips, ik_registry()))
      .evaluate(FrameContext{.time = 0.5f}, input);
  return input;
}

template <class T>
T output(const GraphInstance& instance, const CompiledGraphPtr& graph, const char* pin) {
  const int ik = graph->find_node("ik");
  return std::get<T>(instance.output_value(ik, graph->nodes()[ik].descriptor().find_output(pin)));
}

TEST_CASE("FullBodyIK: both feet reach reachable targets within 1 mm, the slots report",
          "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const Pose input = input_pose(skeleton, clips);
  const int foot_l = skeleton.find("foot_l"), foot_r = skeleton.find("foot_r");
  std::mt19937 rng(5);
  for (int trial = 0; trial < 12; ++trial) {
    auto lift = [&] {
      return Vec3(std::uniform_real_distribution<float>(-0.06f, 0.06f)(rng),
                  std::uniform_real_distribution<float>(0.05f, 0.2f)(rng),
                  std::uniform_real_distribution<float>(-0.06f, 0.06f)(rng));
    };
    const Vec3 left = position(input.model[foot_l]) + lift();
    const Vec3 right = position(input.model[foot_r]) + lift();
    const CompiledGraphPtr graph = test::compile_ok(
        body_graph(R"("desired_weight": 1e-6, "max_iterations": 100, "bone_1": "foot_l", "target_1": )" +
                   vec(left) + R"(, "bone_2": "foot_r", "target_2": )" + vec(right)),
        skeleton, clips, ik_registry());
    GraphInstance instance(graph);
    Pose out(skeleton);
    instance.evaluate(FrameContext{.time = 0.5f}, out);
    CHECK((position(out.model[foot_l]) - left).norm() <= 1e-3f);
    CHECK((position(out.model[foot_r]) - right).norm() <= 1e-3f);
    const bool converged = output<bool>(instance, graph, "converged");
    const float error_1 = output<float>(instance, graph, "error_1");
    const float error_3 = output<float>(instance, graph, "error_3");
    const std::int32_t iterations = output<std::int32_t>(instance, graph, "iterations");
    CHECK(converged);
    CHECK(error_1 == Approx((position(out.model[foot_l]) - left).norm()).margin(1e-5));
    CHECK(error_3 == 0.0f);
    CHECK(iterations >= 1);
    // The root is pinned by default: it does not move.
    CHECK(test::max_abs_diff(out.model[0], input.model[0]) == 0.0f);
  }
}

TEST_CASE("FullBodyIK: alpha 0 gives the input exactly, weight 0 turns a goal off",
          "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const Pose input = input_pose(skeleton, clips);
  for (const char* fields : {R"("alpha": 0, "bone_1": "foot_l", "target_1": [0, 0.3, 0.2])",
                             R"("bone_1": "foot_l", "target_1": [0, 0.3, 0.2], "position_weight_1": 0)"}) {
    CAPTURE(fields);
    Pose out(skeleton);
    GraphInstance(test::compile_ok(body_graph(fields), skeleton, clips, ik_registry()))
        .evaluate(FrameContext{.time = 0.5f}, out);
    CHECK(test::max_pose_diff(out, input) == 0.0f);
  }
}

TEST_CASE("FullBodyIK: a hinge knee from the graph file stays within its limits",
          "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  const int shin = skeleton.find("shin_l");
  std::mt19937 rng(9);
  for (int trial = 0; trial < 12; ++trial) {
    const Vec3 target(std::uniform_real_distribution<float>(-0.3f, 0.4f)(rng),
                      std::uniform_real_distribution<float>(0.3f, 0.9f)(rng),
                      std::uniform_real_distribution<float>(-0.5f, 0.5f)(rng));
    const CompiledGraphPtr graph = test::compile_ok(
        body_graph(R"("bone_1": "foot_l", "target_1": )" + vec(target) + R"(,
            "joints": [{"bone": "shin_l", "dof": "hinge", "axis": [1, 0, 0], "reference": "rest",
                        "min": [-2.4, 0, 0], "max": [0, 0, 0]}])"),
        skeleton, clips, ik_registry());
    Pose out(skeleton);
    GraphInstance(graph).evaluate(FrameContext{.time = 0.5f}, out);
    // The knee turns about x only, by an angle in [-2.4, 0] from its rest rotation (identity).
    const Eigen::AngleAxisf knee(out.local[shin].rotation);
    const float angle = knee.angle() * (knee.axis().x() < 0 ? -1.0f : 1.0f);
    CHECK((std::abs(knee.angle()) < 1e-4f || std::abs(std::abs(knee.axis().x()) - 1.0f) < 1e-3f));
    CHECK(angle >= -2.4f - 1e-4f);
    CHECK(angle <= 1e-4f);
    for (const Transform& t : out.local) REQUIRE(t.rotation.coeffs().allFinite());
  }
}

TEST_CASE("FullBodyIK: the temporal term lowers frame-to-frame jitter in a bake",
          "[plugin][full_body_ik_node]") {
  // A target that jitters by +-1 cm from frame to frame; the foot follows it less with the
  // temporal term.
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.0f)};
  std::mt19937 rng(3);
  std::vector<Vec3> targets;
  for (int f = 0; f < 60; ++f) {
    targets.push_back(Vec3(0.1f, 0.25f, 0.15f) +
                      Vec3(std::uniform_real_distribution<float>(-0.01f, 0.01f)(rng),
                           std::uniform_real_distribution<float>(-0.01f, 0.01f)(rng),
                           std::uniform_real_distribution<float>(-0.01f, 0.01f)(rng)));
  }
  const int foot = skeleton.find("foot_l");
  auto jitter = [&](float temporal) {
    // The target comes in through a ConstVec3 node whose value we cannot change per frame, so each
    // frame compiles its own graph; the instance's warm start is what the previous pose carries.
    Pose previous(skeleton);
    float sum = 0.0f;
    Vec3 last = Vec3::Zero();
    for (int f = 0; f < 60; ++f) {
      const CompiledGraphPtr graph = test::compile_ok(
          body_graph(R"("bone_1": "foot_l", "target_1": )" + vec(targets[f]) +
                     R"(, "warm_start": false, "temporal_weight": )" + std::to_string(temporal)),
          skeleton, clips, ik_registry());
      Pose out(skeleton);
      GraphInstance(graph).evaluate(
          FrameContext{.time = 0.0f, .frame = f, .previous = f == 0 ? nullptr : &previous}, out);
      const Vec3 p = position(out.model[foot]);
      if (f > 0) sum += (p - last).norm();
      last = p;
      previous = out;
    }
    return sum / 59.0f;
  };
  const float without = jitter(0.0f);
  const float with = jitter(1.0f);
  INFO("mean foot step without the temporal term " << without << " m, with " << with << " m");
  CHECK(without > 0.005f);
  CHECK(with < 0.6f * without);
}

TEST_CASE("FullBodyIK: bad slots and rig settings are one line each", "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  auto errors = [&](const std::string& fields) {
    return test::compile_errors(body_graph(fields), skeleton, clips, ik_registry());
  };
  auto lines = errors(R"("bone_1": "foot_l")");
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] == "walk_plant.json: nodes.ik.target_1: missing: bone_1 is set, so it needs a "
                    "target (or position_weight_1 0)");
  lines = errors(R"("target_2": [0, 1, 0])");
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] == "walk_plant.json: nodes.ik.target_2: given without bone_2: set bone_2 to the "
                    "bone it is for");
  lines = errors(R"("joints": [{"bone": "shin_l", "dof": "free_root"}, {"bone": "pelvis"},
      {"bone": "pelvis", "dof": "hinge"}, {"bone": "thigh_l", "dof": "universal", "axis": [1, 0, 0],
       "axis2": [1, 1, 0]}, {"bone": "thigh_r", "min": [0, 1, 0], "max": [0, 0, 0]}])");
  REQUIRE(lines.size() == 4);
  CHECK(lines[0] == "walk_plant.json: nodes.ik.joints[0].dof: free_root on \"shin_l\", which has a "
                    "parent: only a skeleton root can translate");
  CHECK(lines[1] == "walk_plant.json: nodes.ik.joints[2].bone: bone \"pelvis\" is already set by "
                    "joints[1]");
  CHECK(lines[2] == "walk_plant.json: nodes.ik.joints[3].axis2: a universal joint's axes must be "
                    "perpendicular");
  CHECK(lines[3] == "walk_plant.json: nodes.ik.joints[4].min: min is above max for DOF 1");
}

}  // namespace
}  // namespace ikg

namespace ikg {
namespace {

// One frame (t = 0.5 s) of a FullBodyIK graph; the balance_error output through `balance_error`.
Pose solve_once(const std::string& fields, const Skeleton& skeleton, const std::vector<Clip>& clips,
                float* balance_error = nullptr) {
  const CompiledGraphPtr graph =
      test::compile_ok(body_graph(fields), skeleton, clips, ik_registry());
  GraphInstance instance(graph);
  Pose out(skeleton);
  instance.evaluate(FrameContext{.time = 0.5f}, out);
  if (balance_error) {
    const int ik = graph->find_node("ik");
    *balance_error = std::get<float>(
        instance.output_value(ik, graph->nodes()[ik].descriptor().find_output("balance_error")));
  }
  return out;
}

bool finite_pose(const Pose& pose) {
  for (const Transform& t : pose.local)
    if (!t.rotation.coeffs().allFinite() || !t.translation.allFinite()) return false;
  return true;
}

TEST_CASE(
    "FullBodyIK: support weights per frame: only weighted points support, none turns balance off",
    "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  // Both feet held, the root free to carry the centre of mass over the support.
  const std::string goals =
      R"("bone_1": "foot_l", "target_1": [0.12, 0.05, 0.6], "bone_2": "foot_r",
      "target_2": [-0.12, 0.05, 0.3], "root": "free", "max_iterations": 60, )";
  const std::string pinned = R"("support": [{"bone": "foot_l", "weight_pin": 1},
                                            {"bone": "foot_r", "weight_pin": 2}], )";
  auto with_pins = [&](float w1, float w2, float balance = 1.0f) {
    return goals + pinned + "\"balance_weight\": " + std::to_string(balance) +
           ", \"support_weight_1\": " + std::to_string(w1) +
           ", \"support_weight_2\": " + std::to_string(w2);
  };
  float error = -1.0f;
  const Pose off = solve_once(goals + R"("balance_weight": 0)", skeleton, clips);
  const Pose both = solve_once(with_pins(1, 1), skeleton, clips, &error);
  // Balance does something here (so the comparisons below can fail).
  REQUIRE(test::max_pose_diff(both, off) > 1e-3f);
  CHECK(error >= 0.0f);

  SECTION("a point whose pin is 0 (or negative) does not count") {
    const Pose right_only = solve_once(
        goals + R"("balance_weight": 1, "support": [{"bone": "foot_r"}])", skeleton, clips);
    CHECK(test::max_pose_diff(solve_once(with_pins(0, 1), skeleton, clips), right_only) <= 1e-6f);
    // A negative linked value (constants are range-checked at compile) counts as 0.
    const CompiledGraphPtr negative = test::compile_ok(
        R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
            "minus": {"type": "ConstFloat", "value": -2},
            "ik": {"type": "FullBodyIK", "pose": "@clip", )" +
            goals + pinned +
            R"("balance_weight": 1, "support_weight_1": "@minus", "support_weight_2": 1},
            "out": {"type": "OutputPose", "pose": "@ik"}}})",
        skeleton, clips, ik_registry());
    Pose out(skeleton);
    GraphInstance(negative).evaluate(FrameContext{.time = 0.5f}, out);
    CHECK(test::max_pose_diff(out, right_only) <= 1e-6f);
    CHECK(test::max_pose_diff(solve_once(with_pins(0, 1), skeleton, clips), both) > 1e-3f);
  }
  SECTION("no point with weight: balance is off for the frame, no NaN") {
    const Pose none = solve_once(with_pins(0, 0), skeleton, clips, &error);
    REQUIRE(finite_pose(none));
    CHECK(test::max_pose_diff(none, off) == 0.0f);
    CHECK(error == 0.0f);
  }
  SECTION("balance fades with the strongest support weight") {
    // Pins (0.5, 0.5): the same support centre as (1, 1), at half the balance weight.
    const Pose half = solve_once(with_pins(0.5f, 0.5f), skeleton, clips);
    CHECK(test::max_pose_diff(half, solve_once(with_pins(1, 1, 0.5f), skeleton, clips)) <= 1e-5f);
    CHECK(test::max_pose_diff(half, both) > 1e-4f);
    // Above 1 the weights still set the centre, but the term is not made stronger than
    // balance_weight.
    CHECK(test::max_pose_diff(solve_once(with_pins(3, 3), skeleton, clips), both) <= 1e-5f);
  }
}

TEST_CASE("FullBodyIK: a support_weight pin no point uses is an error",
          "[plugin][full_body_ik_node]") {
  const Skeleton skeleton = test::legs_skeleton();
  const std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.6f)};
  auto lines = test::compile_errors(
      body_graph(R"("balance_weight": 1, "support": [{"bone": "foot_l", "weight_pin": 1}],
                   "support_weight_1": 0.5, "support_weight_3": 1)"),
      skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0] ==
        "walk_plant.json: nodes.ik.support_weight_3: given, but no support point has "
        "weight_pin 3: add \"weight_pin\": 3 to the points it weighs");
  lines = test::compile_errors(body_graph(R"("support": [{"bone": "foot_l", "weight_pin": 5}])"),
                               skeleton, clips, ik_registry());
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].find("support[0].weight_pin") != std::string::npos);
}

std::string read_text(const std::filesystem::path& path) {
  return test::read_file(path);
}

// The balance term's mass model (docs/full-body-ik.md): each segment parent -> joint a point mass
// at its midpoint, default_mass_per_metre(part) * length, the part from the walker's joint names.
Vec3 centre_of_mass(const Skeleton& s, std::span<const Mat4> model) {
  auto part = [](const std::string& name) {
    auto has = [&](const char* w) { return name.find(w) != std::string::npos; };
    if (has("toe")) return ik::BodyPart::toe;
    if (has("foot")) return ik::BodyPart::foot;
    if (has("calf")) return ik::BodyPart::shin;
    if (has("thigh")) return ik::BodyPart::thigh;
    if (has("hand")) return ik::BodyPart::hand;
    if (has("lowerarm")) return ik::BodyPart::forearm;
    if (has("upperarm")) return ik::BodyPart::upper_arm;
    if (has("clavicle")) return ik::BodyPart::clavicle;
    if (has("head")) return ik::BodyPart::head;
    if (has("neck")) return ik::BodyPart::neck;
    if (has("spine")) return ik::BodyPart::spine;
    if (has("hips")) return ik::BodyPart::pelvis;
    return ik::BodyPart::other;
  };
  Vec3 sum = Vec3::Zero();
  float mass = 0.0f;
  for (int j = 0; j < s.joint_count(); ++j) {
    const int p = s.parents[j];
    if (p < 0) continue;
    const Vec3 a = position(model[p]), b = position(model[j]);
    const float m = ik::default_mass_per_metre(part(s.names[j])) * (b - a).norm();
    sum += m * 0.5f * (a + b);
    mass += m;
  }
  return sum / mass;
}

TEST_CASE(
    "FullBodyIK: the walker's full-body foot planting brings the centre of mass over the "
    "planted feet",
    "[plugin][full_body_ik_node]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::filesystem::path file =
      std::filesystem::path(IKG_SOURCE_DIR) / "samples/graphs/walker_foot_plant_full_body.json";
  auto parsed = parse_graph(read_text(file), file.string());
  REQUIRE(parsed);
  auto graph = compile(*parsed, CompileTarget{&s, w.clips}, ik_registry());
  INFO((graph ? std::string() : graph.error().message));
  REQUIRE(graph);
  const BakeResult baked = bake(*graph, w.clips[0], BakeOptions{});
  const int plant = (*graph)->find_node("plant");
  const auto& outputs = (*graph)->nodes()[plant].descriptor();
  const std::vector<float>* weight[2] = {nullptr, nullptr};
  for (const OutputTrace& t : baked.traces) {
    if (t.node != plant) continue;
    if (t.output == outputs.find_output("weight_1")) weight[0] = &t.values;
    if (t.output == outputs.find_output("weight_2")) weight[1] = &t.values;
  }
  REQUIRE(weight[0]);
  REQUIRE(weight[1]);

  // The support centre: each foot's heel and ball (the sample's support points) weighted by its
  // plant weight, on the ground plane; the same weights for source and baked.
  const int feet[2] = {s.find("foot_l"), s.find("foot_r")};
  const Vec3 points[2] = {Vec3(0, -0.08f, -0.04f), Vec3(0, -0.06f, 0.13f)};
  auto distance = [&](std::span<const Mat4> model, std::size_t f) {
    Vec3 centre = Vec3::Zero();
    float total = 0.0f;
    for (int k = 0; k < 2; ++k) {
      const float wk = (*weight[k])[f];
      for (const Vec3& p : points) {
        centre += wk * (model[feet[k]] * p.homogeneous()).head<3>();
        total += wk;
      }
    }
    REQUIRE(total > 0.0f);  // the walk always has a foot down
    const Vec3 d = centre_of_mass(s, model) - centre / total;
    return std::hypot(d.x(), d.z());
  };
  const int n = s.joint_count();
  const std::size_t frames = baked.clip.times.size();
  std::vector<Transform> source(s.rest);
  std::vector<Mat4> a(n), b(n);
  SamplingCache cache;
  cache.reset(w.clips[0]);
  double before = 0.0, after = 0.0;
  float worst_root_turn = 0.0f;
  const int root = s.find("root");
  for (std::size_t f = 0; f < frames; ++f) {
    sample(w.clips[0], s, baked.clip.times[f], cache, source);
    const std::span<const Transform> out(baked.clip.frames.data() + f * n, n);
    local_to_model(s, source, a);
    local_to_model(s, out, b);
    before += distance(a, f);
    after += distance(b, f);
    worst_root_turn =
        std::max(worst_root_turn, out[root].rotation.angularDistance(source[root].rotation));
  }
  before /= frames;
  after /= frames;
  INFO("mean ground distance from the centre of mass to the planted feet: source "
       << before << " m, baked " << after << " m");
  CHECK(after < 0.85 * before);
  // Balance moves the body by the root's translation only: its rotation is locked by the limits.
  CHECK(worst_root_turn <= 1e-6f);
}

// Bakes `frames` frames of a graph at 30 fps (the clip loops), each frame's previous pose passed
// back, and returns every output pose, the iterations and the largest position error.
struct Run {
  std::vector<Pose> poses;
  long iterations = 0;
  float max_error = 0.0f;
};

Run run_frames(const std::string& text, const Skeleton& s, const std::vector<Clip>& clips,
               int frames, float fps) {
  Result<GraphFile> file = parse_graph(text, "warm.json");
  REQUIRE(file);
  auto graph = compile(*file, CompileTarget{&s, clips}, ik_registry());
  INFO((graph ? std::string() : graph.error().message));
  REQUIRE(graph);
  const int ik = (*graph)->find_node("ik");
  const auto& d = (*graph)->nodes()[ik].descriptor();
  GraphInstance instance(*graph);
  Run run;
  Pose out(s), previous(s);
  for (int f = 0; f < frames; ++f) {
    instance.evaluate(FrameContext{.time = f / fps,
                                   .dt = f == 0 ? 0.0f : 1.0f / fps,
                                   .frame = f,
                                   .previous = f == 0 ? nullptr : &previous},
                      out);
    run.poses.push_back(out);
    run.iterations +=
        std::get<std::int32_t>(instance.output_value(ik, d.find_output("iterations")));
    run.max_error = std::max(
        run.max_error, std::get<float>(instance.output_value(ik, d.find_output("position_error"))));
    previous = out;
  }
  return run;
}

// The largest model-space rotation difference of any joint at any frame, radians.
float max_turn(const Run& a, const Run& b) {
  float worst = 0.0f;
  for (std::size_t f = 0; f < a.poses.size(); ++f)
    for (std::size_t j = 0; j < a.poses[f].model.size(); ++j) {
      const Quat qa(Mat3(a.poses[f].model[j].block<3, 3>(0, 0)));
      const Quat qb(Mat3(b.poses[f].model[j].block<3, 3>(0, 0)));
      worst = std::max(worst, qa.angularDistance(qb));
    }
  return worst;
}

// A graph file with FullBodyIK settings added to its node "ik".
std::string with_settings(std::string text, const std::string& settings) {
  const std::string key = "\"type\": \"FullBodyIK\",";
  const std::size_t at = text.find(key);
  REQUIRE(at != std::string::npos);
  return text.insert(at + key.size(), " " + settings + ",");
}

// Warm start against stateless over three loops of a clip: the warm start takes fewer iterations,
// meets the goals as well, and lands nearer the optimum of the objective than the stateless solve
// (which stops at the tolerance on its way from the incoming pose), within `near` of it.
void check_warm_start(const std::string& text, const Skeleton& s, const std::vector<Clip>& clips,
                      int frames, float fps, float near) {
  const Run warm = run_frames(text, s, clips, frames, fps);
  const Run cold = run_frames(with_settings(text, R"("warm_start": false)"), s, clips, frames, fps);
  const Run optimum =
      run_frames(with_settings(text, R"("warm_start": false, "position_tolerance": 1e-7,
                             "angle_tolerance": 1e-7, "max_iterations": 2000)"),
                 s, clips, frames, fps);
  const float deg = 180.0f / 3.14159265f;
  INFO("iterations: warm " << warm.iterations << ", stateless " << cold.iterations
                           << "; largest joint turn from the optimum: warm "
                           << max_turn(warm, optimum) * deg << " deg, stateless "
                           << max_turn(cold, optimum) * deg << " deg; warm from stateless "
                           << max_turn(warm, cold) * deg << " deg; position error: warm "
                           << warm.max_error << " m, stateless " << cold.max_error << " m");
  CHECK(warm.iterations < 0.7 * cold.iterations);
  CHECK(warm.max_error <= 1e-3f);
  CHECK(max_turn(warm, optimum) <= max_turn(cold, optimum));
  CHECK(max_turn(warm, optimum) <= near / deg);
}

TEST_CASE(
    "FullBodyIK: the warm start keeps the animation, nearer the optimum in fewer iterations "
    "(walker, feet and hands)",
    "[plugin][full_body_ik_node]") {
  const Walker& w = walker();
  const std::string text = read_text(std::filesystem::path(IKG_SOURCE_DIR) /
                                     "tests/graph_specs/graphs/walker_fullbody_feet_hands.json");
  check_warm_start(text, w.skeleton, w.clips, 3 * 36 + 1, 30.0f, 2.5f);
}

TEST_CASE(
    "FullBodyIK: the warm start keeps the animation, nearer the optimum in fewer iterations "
    "(CesiumMan's feet)",
    "[plugin][full_body_ik_node]") {
  const auto path = test::asset("CesiumMan/CesiumMan.glb");
  if (!path) IKG_SKIP("shared glTF assets not found (CesiumMan/CesiumMan.glb)");
  auto doc = load_gltf(*path);
  REQUIRE(doc);
  const Skeleton& s = doc->skeletons[0];
  const std::vector<Clip> clips{bind(doc->clips[0], s)};
  const std::string text = read_text(std::filesystem::path(IKG_SOURCE_DIR) /
                                     "tests/graph_specs/graphs/cesiumman_fullbody_feet.json");
  check_warm_start(text, s, clips, 3 * 48 + 1, 24.0f, 4.0f);
}

TEST_CASE(
    "FullBodyIK: stateless frames do not depend on history, the warm start restarts cold "
    "after a gap",
    "[plugin][full_body_ik_node]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::string text = read_text(std::filesystem::path(IKG_SOURCE_DIR) /
                                     "tests/graph_specs/graphs/walker_fullbody_feet_hands.json");
  auto compiled = [&](const std::string& t) {
    Result<GraphFile> file = parse_graph(t, "warm.json");
    REQUIRE(file);
    auto graph = compile(*file, CompileTarget{&s, w.clips}, ik_registry());
    REQUIRE(graph);
    return *graph;
  };
  const CompiledGraphPtr stateless = compiled(with_settings(text, R"("warm_start": false)"));
  const CompiledGraphPtr warm = compiled(text);
  auto frame = [](GraphInstance& instance, int f, Pose& out) {
    instance.evaluate(FrameContext{.time = f / 30.0f, .frame = f}, out);
  };
  Pose alone(s), after(s), jumped(s), continued(s);
  {
    GraphInstance fresh(stateless);
    frame(fresh, 20, alone);
  }
  GraphInstance sequence(stateless), warm_sequence(warm);
  for (int f = 0; f <= 20; ++f) frame(sequence, f, after);
  CHECK(test::max_pose_diff(after, alone) == 0.0f);
  // Continuous warm frames carry the correction (frame 20 differs from the stateless one) ...
  for (int f = 0; f <= 20; ++f) frame(warm_sequence, f, continued);
  CHECK(test::max_pose_diff(continued, alone) > 0.0f);
  // ... a gap (frame 12, then 20) starts cold: frame 20 is the stateless one exactly.
  GraphInstance gap(warm);
  for (int f = 0; f <= 12; ++f) frame(gap, f, continued);
  frame(gap, 20, jumped);
  CHECK(test::max_pose_diff(jumped, alone) == 0.0f);
}

TEST_CASE("FullBodyIK: with the warm start the temporal term still lowers frame-to-frame jitter",
          "[plugin][full_body_ik_node]") {
  // One instance over a clip whose right foot jitters by +-1 cm a frame; the left foot's target is
  // the right foot plus an offset, so the target jitters while the rest of the pose holds still.
  const Skeleton skeleton = test::legs_skeleton();
  Clip clip;
  clip.name = "Walk";
  clip.timelines.emplace_back();
  Track jitter;
  jitter.joint = skeleton.find("foot_r");
  jitter.node = skeleton.gltf_node[jitter.joint];
  jitter.path = TrackPath::translation;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> noise(-0.01f, 0.01f);
  constexpr int frames = 60;
  for (int f = 0; f < frames; ++f) {
    clip.timelines[0].push_back(f / 30.0f);
    jitter.values.insert(jitter.values.end(), {noise(rng), -0.45f + noise(rng), noise(rng)});
  }
  clip.tracks.push_back(jitter);
  clip.end = (frames - 1) / 30.0f;
  prepare(clip);
  const std::vector<Clip> clips{clip};
  const int foot = skeleton.find("foot_l");
  auto jitter_of = [&](float temporal) {
    const CompiledGraphPtr graph = test::compile_ok(
        R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk", "loop": false},
            "right": {"type": "BoneTransform", "pose": "@clip", "bone": "foot_r"},
            "target": {"type": "Vec3Add", "a": "@right.position", "b": [0.25, 0.35, 0.1]},
            "ik": {"type": "FullBodyIK", "pose": "@clip", "bone_1": "foot_l", "target_1": "@target",
                   "temporal_weight": )" +
            std::to_string(temporal) + R"(},
            "out": {"type": "OutputPose", "pose": "@ik"}}})",
        skeleton, clips, ik_registry());
    GraphInstance instance(graph);
    Pose out(skeleton), previous(skeleton);
    float sum = 0.0f;
    Vec3 last = Vec3::Zero();
    for (int f = 0; f < frames; ++f) {
      instance.evaluate(
          FrameContext{.time = f / 30.0f, .frame = f, .previous = f == 0 ? nullptr : &previous},
          out);
      const Vec3 p = position(out.model[foot]);
      if (f > 0) sum += (p - last).norm();
      last = p;
      previous = out;
    }
    return sum / (frames - 1);
  };
  const float without = jitter_of(0.0f);
  const float with = jitter_of(1.0f);
  INFO("mean foot step without the temporal term " << without << " m, with " << with << " m");
  CHECK(without > 0.005f);
  CHECK(with < 0.6f * without);
}

TEST_CASE("FullBodyIK: frames with the warm start and linked support weights allocate nothing",
          "[plugin][full_body_ik_node]") {
  const Walker& w = walker();
  const std::filesystem::path file =
      std::filesystem::path(IKG_SOURCE_DIR) / "samples/graphs/walker_foot_plant_full_body.json";
  auto parsed = parse_graph(with_settings(read_text(file), R"("warm_start": true)"), file.string());
  REQUIRE(parsed);
  auto graph = compile(*parsed, CompileTarget{&w.skeleton, w.clips}, ik_registry());
  REQUIRE(graph);
  GraphInstance instance(*graph);
  Pose out(w.skeleton);
  instance.evaluate(FrameContext{}, out);  // the first frame may fill lazy caches of the runtime
  Pose previous = out;
  std::atomic<bool>& armed = test::allocation_counting_armed();
  std::atomic<long>& allocations = test::allocation_count();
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
  CHECK(instance.diagnostics()[(*graph)->find_node("body")].frames_evaluated == 31);
}

}  // namespace
}  // namespace ikg
