// The FootPlant and FootContacts nodes on the bundled walker: skate removed, nothing else broken,
// in-place clips in both output modes, terrain, written contacts, and bad graphs.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ik_node_test_util.h"
#include "ikg/graph/baker.h"
#include "ikg/runtime/exr.h"
#include "ikg/runtime/foot_contacts.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/motion_metrics.h"
#include "ikg/runtime/sampling.h"
#include "support/test_support.h"

namespace ikg {
namespace {

using test::ik_registry;
using test::in_place_walker;
using test::walker;
using test::Walker;

std::string graph_text(const std::string& before, const std::string& plant_fields,
                       const std::string& input = "@clip") {
  return R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"}, )" +
         before + R"(
      "plant": {"type": "FootPlant", "pose": ")" +
         input +
         R"(", "feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}])" +
         (plant_fields.empty() ? "" : ", " + plant_fields) + R"(},
      "out": {"type": "OutputPose", "pose": "@plant"}}})";
}

const OutputTrace& trace(const BakeResult& r, const CompiledGraphPtr& g, const std::string& pin) {
  const int node = g->find_node("plant");
  const int output = g->nodes()[node].descriptor().find_output(pin);
  for (const OutputTrace& t : r.traces)
    if (t.node == node && t.output == output) return t;
  FAIL("no trace " << pin);
  return r.traces.front();
}

// Frame f of a baked clip in model space.
void model_at(const Skeleton& s, const BakedClip& clip, std::size_t f, std::vector<Mat4>& model) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  local_to_model(s, std::span<const Transform>(clip.frames).subspan(f * joints, joints), model);
}

// The walker's lowest ankle or toe over a baked clip, height above `ground` (negative: in it).
float deepest_foot_point(const Skeleton& s, const BakedClip& clip, const Ground& ground) {
  std::vector<Mat4> model(static_cast<std::size_t>(s.joint_count()));
  float deepest = 0.0f;
  for (std::size_t f = 0; f < clip.times.size(); ++f) {
    model_at(s, clip, f, model);
    for (const char* bone : {"foot_l", "toe_l", "foot_r", "toe_r"})
      deepest = std::min(deepest, ground.height_above(test::position(model[s.find(bone)])));
  }
  return deepest;
}

// The node's planted frames as contacts: runs where contact_k is 1.
std::vector<FootContact> planted_runs(const BakeResult& r, const CompiledGraphPtr& g) {
  std::vector<FootContact> out;
  for (int k = 0; k < 2; ++k) {
    const auto& v = trace(r, g, "contact_" + std::to_string(k + 1)).values;
    for (int f = 0; f < static_cast<int>(v.size()); ++f) {
      if (v[f] == 0.0f) continue;
      const int first = f;
      while (f + 1 < static_cast<int>(v.size()) && v[f + 1] != 0.0f) ++f;
      out.push_back({k, first, f});
    }
  }
  return out;
}

// One planted run of a bake on terrain: the ankle's height above the terrain less the source's
// above flat ground (the contact's rise), lowest and highest over the run, and the least clearance
// of the ankle and the toe.
struct PlantedHeight {
  FootContact contact;
  float low_rise = 1e9f;
  float high_rise = -1e9f;
  float clearance = 1e9f;
};

std::vector<PlantedHeight> planted_heights(const BakeResult& out, const BakeResult& src,
                                           const CompiledGraphPtr& g, const Skeleton& s,
                                           const Ground& ground) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> a(joints), b(joints);
  std::vector<PlantedHeight> out_heights;
  for (const FootContact& c : planted_runs(out, g)) {
    const int ankle = s.find(c.foot == 0 ? "foot_l" : "foot_r");
    const int toe = s.find(c.foot == 0 ? "toe_l" : "toe_r");
    PlantedHeight h{c};
    for (std::size_t f = static_cast<std::size_t>(c.first); f <= static_cast<std::size_t>(c.last);
         ++f) {
      model_at(s, out.clip, f, a);
      model_at(s, src.clip, f, b);
      const float ankle_above = ground.height_above(test::position(a[ankle]));
      const float rise = ankle_above - test::position(b[ankle]).y();
      h.low_rise = std::min(h.low_rise, rise);
      h.high_rise = std::max(h.high_rise, rise);
      h.clearance =
          std::min({h.clearance, ankle_above, ground.height_above(test::position(a[toe]))});
    }
    out_heights.push_back(h);
  }
  return out_heights;
}

// looping: the clip loops, so pops are measured over its seam too (as bake --report does).
MotionMetrics metrics(const Skeleton& s, const BakedClip& clip, const BakedClip* source,
                      const std::vector<FootContact>& contacts, Vec3 velocity,
                      bool looping = false) {
  MotionMetricsInput in;
  in.skeleton = &s;
  in.frames = clip.frames;
  in.times = clip.times;
  if (source) in.source_frames = source->frames;
  in.looping = looping;
  in.ground.velocity = velocity;
  in.feet = {MetricsFoot{{BonePoint{s.find("foot_l"), Vec3::Zero()},
                          BonePoint{s.find("toe_l"), Vec3::Zero()}}},
             MetricsFoot{{BonePoint{s.find("foot_r"), Vec3::Zero()},
                          BonePoint{s.find("toe_r"), Vec3::Zero()}}}};
  in.contacts = contacts;
  in.legs = {MetricsLeg{s.find("thigh_l"), s.find("calf_l"), s.find("foot_l")},
             MetricsLeg{s.find("thigh_r"), s.find("calf_r"), s.find("foot_r")}};
  auto m = compute_motion_metrics(in);
  REQUIRE(m);
  return *m;
}

float max_contact_skate(const MotionMetrics& m) {
  float worst = 0.0f;
  for (const ContactMetrics& c : m.contacts) worst = std::max(worst, c.skate);
  return worst;
}

BakeResult bake_graph(const CompiledGraphPtr& g, const Walker& w = walker()) {
  BakeOptions o;
  o.fps = 30.0f;
  return bake(g, w.clips[0], o);
}

// The walker as the source: planted with alpha 0, so nothing moves.
BakeResult source_bake() {
  const Walker& w = walker();
  return bake_graph(
      test::compile_ok(graph_text("", R"("alpha": 0)"), w.skeleton, w.clips, ik_registry()));
}

// A heightfield for the walker's path: one texel across (constant along x), `rows` rows along z
// from -0.5 to 1.5 m, flat at 0 until the caller raises them.
Heightfield terrain_rows(int rows) {
  Heightfield field;
  field.width = 1;
  field.height = rows;
  field.origin = Vec2(0.0f, -0.5f);
  field.size = Vec2(0.0f, 2.0f);
  field.heights.assign(static_cast<std::size_t>(rows), 0.0f);
  return field;
}

// The walker planted on `field` (written to `file` for the graph to read), with the default
// max_tread_shift or with it off: the bake, its planted heights per contact, the deepest ankle or
// toe over all frames, and its metrics against `source`.
struct TerrainBake {
  BakeResult out;
  std::vector<FootContact> contacts;
  std::vector<PlantedHeight> heights;
  float deepest = 0.0f;
  MotionMetrics metrics;
};

TerrainBake bake_on_terrain(const Heightfield& field, const std::filesystem::path& file,
                            bool shift_off, const BakeResult& source) {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  REQUIRE(write_heightfield(file, field));
  auto ground = Ground::heightfield(field);
  REQUIRE(ground);
  const CompiledGraphPtr g = test::compile_ok(
      graph_text("", R"("ground": "heightfield", "ground_heightfield": ")" + file.string() + "\"" +
                         (shift_off ? R"(, "max_tread_shift": 0)" : "")),
      s, w.clips, ik_registry());
  TerrainBake t;
  t.out = bake_graph(g);
  t.contacts = planted_runs(t.out, g);
  REQUIRE(t.contacts.size() >= 2);
  t.heights = planted_heights(t.out, source, g, s, *ground);
  t.deepest = deepest_foot_point(s, t.out.clip, *ground);
  t.metrics = metrics(s, t.out.clip, &source.clip, t.contacts, Vec3::Zero());
  return t;
}

}  // namespace

TEST_CASE("FootPlant: the walker's sliding feet stay planted, nothing else changes",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const CompiledGraphPtr source_graph =
      test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry());
  const CompiledGraphPtr g = test::compile_ok(graph_text("", ""), s, w.clips, ik_registry());
  const BakeResult src = bake_graph(source_graph);
  const BakeResult out = bake_graph(g);
  const std::vector<FootContact> contacts = planted_runs(out, g);
  REQUIRE(contacts.size() >= 2);
  for (int k = 0; k < 2; ++k) {
    int count = 0;
    for (const FootContact& c : contacts) count += c.foot == k;
    CHECK(count >= 1);
  }
  const MotionMetrics before = metrics(s, src.clip, nullptr, contacts, Vec3::Zero());
  const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, Vec3::Zero());
  INFO("skate before " << max_contact_skate(before) << " after " << max_contact_skate(after));
  CHECK(max_contact_skate(before) >= 0.01f);  // centimetres of designed slide
  CHECK(max_contact_skate(after) <= 1e-3f);
  CHECK(after.max_penetration <= before.max_penetration + 1e-3f);
  CHECK(after.peak_angular_acceleration <= 1.1f * before.peak_angular_acceleration);
  // Bones keep their lengths; only the pelvis moves against its parent (root -> hips).
  if (after.max_bone_length_change > 1e-4f)
    CHECK(s.names[after.max_bone_length_change_joint] == "hips");
  // Joints outside the legs and the pelvis are the source's, bit for bit.
  const int joints = s.joint_count();
  std::vector<char> leg(static_cast<std::size_t>(joints), 0);
  for (const char* name : {"hips", "thigh_l", "calf_l", "foot_l", "thigh_r", "calf_r", "foot_r"})
    leg[static_cast<std::size_t>(s.find(name))] = 1;
  for (std::size_t f = 0; f < out.clip.times.size(); ++f)
    for (int j = 0; j < joints; ++j) {
      if (leg[static_cast<std::size_t>(j)]) continue;
      const Transform& a = out.clip.frames[f * joints + j];
      const Transform& b = src.clip.frames[f * joints + j];
      REQUIRE(a.rotation.coeffs() == b.rotation.coeffs());
      REQUIRE(a.translation == b.translation);
    }
  // A root-motion clip has no ground motion.
  CHECK(std::get<Vec3>(
            GraphInstance(g).output_value(
                g->find_node("plant"),
                g->nodes()[g->find_node("plant")].descriptor().find_output("ground_velocity")))
            .norm() == 0.0f);
}

TEST_CASE("FootPlant plan_from incoming follows nodes before it that move the feet",
          "[plugin][foot_plant]") {
  // A ModifyBone before FootPlant moves the walker 30 cm sideways. Planned from the clip, the
  // plants stay where the clip's feet were; planned from the pose reaching the node, the bake is
  // the unshifted one, shifted.
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::string shift =
      R"("shift": {"type": "ModifyBone", "pose": "@clip", "bone": "root",
          "translation_mode": "add", "translation": [0.3, 0, 0], "rotation_mode": "ignore"},)";
  const CompiledGraphPtr plain = test::compile_ok(graph_text("", ""), s, w.clips, ik_registry());
  const CompiledGraphPtr plain_incoming =
      test::compile_ok(graph_text("", R"("plan_from": "incoming")"), s, w.clips, ik_registry());
  const CompiledGraphPtr from_clip =
      test::compile_ok(graph_text(shift, "", "@shift"), s, w.clips, ik_registry());
  const CompiledGraphPtr incoming = test::compile_ok(
      graph_text(shift, R"("plan_from": "incoming")", "@shift"), s, w.clips, ik_registry());
  const BakeResult base = bake_graph(plain);
  const BakeResult base_incoming = bake_graph(plain_incoming);
  const BakeResult shifted_clip = bake_graph(from_clip);
  const BakeResult shifted = bake_graph(incoming);
  const std::vector<FootContact> contacts = planted_runs(base, plain);
  REQUIRE(contacts.size() >= 2);
  CHECK(planted_runs(shifted, incoming).size() == contacts.size());

  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> a(joints), b(joints), c(joints), d(joints);
  float worst_incoming = 0.0f, worst_unshifted = 0.0f, least_from_clip = 1e9f;
  for (const FootContact& contact : contacts)
    for (int f = contact.first; f <= contact.last; ++f) {
      const auto frame = static_cast<std::size_t>(f);
      model_at(s, base.clip, frame, a);
      model_at(s, shifted.clip, frame, b);
      model_at(s, shifted_clip.clip, frame, c);
      model_at(s, base_incoming.clip, frame, d);
      const int foot = s.find(contact.foot == 0 ? "foot_l" : "foot_r");
      const Vec3 planted = a[foot].block<3, 1>(0, 3);
      const Vec3 moved = planted + Vec3(0.3f, 0.0f, 0.0f);
      worst_incoming = std::max(worst_incoming, (b[foot].block<3, 1>(0, 3) - moved).norm());
      worst_unshifted = std::max(worst_unshifted, (d[foot].block<3, 1>(0, 3) - planted).norm());
      least_from_clip = std::min(least_from_clip, (c[foot].block<3, 1>(0, 3) - moved).norm());
    }
  INFO("incoming " << worst_incoming << " m, unshifted " << worst_unshifted
                   << " m, planned from the clip at least " << least_from_clip << " m off");
  CHECK(worst_incoming <= 1e-4f);
  CHECK(worst_unshifted == 0.0f);
  // Nothing before the node: the same plan as from the clip, the same bake bit for bit.
  bool same = base.clip.frames.size() == base_incoming.clip.frames.size();
  for (std::size_t k = 0; same && k < base.clip.frames.size(); ++k)
    same = base.clip.frames[k].translation == base_incoming.clip.frames[k].translation &&
           base.clip.frames[k].rotation.coeffs() == base_incoming.clip.frames[k].rotation.coeffs();
  CHECK(same);
  CHECK(least_from_clip >= 0.25f);  // held where the unshifted clip's feet were

  // And the planted feet of the shifted bake do not skate.
  const MotionMetrics after = metrics(s, shifted.clip, nullptr, contacts, Vec3::Zero());
  CHECK(max_contact_skate(after) <= 1e-3f);
}

TEST_CASE("FootPlant plan_from incoming: one line when it cannot plan from the pose",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const auto errors = [&](const std::string& text) {
    auto g = parse_graph(text, "g.json");
    REQUIRE(g);
    CompileTarget target;
    target.skeleton = &w.skeleton;
    target.clips = w.clips;
    auto compiled = compile(*g, target, ik_registry());
    REQUIRE_FALSE(compiled);
    return compiled.error().message;
  };
  const std::string both = errors(graph_text("", R"("plan_from": "incoming", "clip": "Walk")"));
  CHECK(both ==
        "g.json: nodes.plant.clip: give either a clip to plan from or plan_from: "
        "incoming, not both");
  // A bone before it that is not in the skeleton: that one line, nothing said of plan_from.
  const std::string unbound = errors(
      graph_text(R"("shift": {"type": "ModifyBone", "pose": "@clip", "bone": "no_such_bone"},)",
                 R"("plan_from": "incoming")", "@shift"));
  CHECK(unbound.find("g.json: nodes.shift.bone: bone \"no_such_bone\"") == 0);
  CHECK(std::count(unbound.begin(), unbound.end(), '\n') == 0);
  // A node before it that fails its own compile: its line, then one on plan_from.
  const std::string broken = errors(graph_text(
      R"("ik": {"type": "TwoBoneIK", "pose": "@clip", "root": "foot_l", "mid": "calf_l",
          "tip": "thigh_l", "target": [0, 0, 0]},)",
      R"("plan_from": "incoming")", "@ik"));
  INFO(broken);
  CHECK(broken.find("g.json: nodes.ik.") == 0);
  CHECK(broken.find("\ng.json: nodes.plant.plan_from: the nodes before it do not compile, so the "
                    "pose reaching it is unknown") != std::string::npos);
  CHECK(broken.find("nodes.plant.plan_from") > broken.rfind("nodes.ik."));
}

TEST_CASE("FootPlant: an in-place walk, kept in place or turned into root motion",
          "[plugin][foot_plant]") {
  const Walker& w = in_place_walker();
  const Skeleton& s = w.skeleton;
  const CompiledGraphPtr source_graph =
      test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry());
  const BakeResult src = bake_graph(source_graph, w);
  for (const char* mode : {"in_place", "root_motion"}) {
    INFO(mode);
    const CompiledGraphPtr g = test::compile_ok(
        graph_text("", std::string(R"("output": ")") + mode + "\""), s, w.clips, ik_registry());
    const BakeResult out = bake_graph(g, w);
    const auto& vx = trace(out, g, "planted_feet").values;
    REQUIRE(vx.size() == out.clip.times.size());
    GraphInstance probe(g);
    Pose pose(s);
    probe.evaluate(FrameContext{.time = 0.1f}, pose);
    const int plant = g->find_node("plant");
    const Vec3 velocity = std::get<Vec3>(
        probe.output_value(plant, g->nodes()[plant].descriptor().find_output("ground_velocity")));
    const Vec3 output_velocity = std::get<Vec3>(
        probe.output_value(plant, g->nodes()[plant].descriptor().find_output("output_velocity")));
    // The walker walks at 1 m/s along +Z: held in place, its stance feet slide back at that speed.
    // (its stance feet also slide by design: up to 0.15 m/s more)
    CHECK(std::abs(velocity.z() + 1.0f) < 0.15f);
    CHECK(std::abs(velocity.x()) < 0.05f);
    const std::vector<FootContact> contacts = planted_runs(out, g);
    REQUIRE(contacts.size() >= 2);
    const MotionMetrics before = metrics(s, src.clip, nullptr, contacts, velocity, true);
    const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, output_velocity, true);
    INFO("skate before " << before.total_skate << " after " << after.total_skate << "; pops "
                         << after.peak_angular_acceleration << " ("
                         << s.names[after.peak_acceleration_joint] << ", frame "
                         << after.peak_acceleration_frame << "; source "
                         << before.peak_angular_acceleration << ")");
    CHECK(after.total_skate <= 0.1f * before.total_skate);
    CHECK(max_contact_skate(after) <= 1e-3f);
    // No new pops. The source foot, slower than the ground at the end of its stance, is 46 mm
    // behind the plant when the contact ends: bridged within blend_time, that ease ended where the
    // source pushes off, and the knee popped (1.104x the source's in either output).
    CHECK(after.peak_angular_acceleration <= 1.1f * before.peak_angular_acceleration);
    if (std::string(mode) == "root_motion") {
      CHECK(output_velocity.norm() == 0.0f);
      // The root travels forwards at the walking speed.
      const int root = s.find("root");
      const float travel =
          out.clip.frames[(out.clip.times.size() - 1) * s.joint_count() + root].translation.z() -
          out.clip.frames[static_cast<std::size_t>(root)].translation.z();
      CHECK(travel == Approx(-velocity.z() * out.clip.times.back()).epsilon(1e-3));
    } else {
      CHECK(output_velocity == velocity);
    }
  }
}

TEST_CASE("FootPlant: planted feet follow a sloped plane, the pelvis follows the ground",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const CompiledGraphPtr source_graph =
      test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry());
  // A 5 degree slope rising along +Z, through the origin.
  const float angle = 5.0f * 3.14159265f / 180.0f;
  const Vec3 normal(0.0f, std::cos(angle), -std::sin(angle));
  const CompiledGraphPtr g = test::compile_ok(
      graph_text("", R"("ground_normal": )" + test::vec_text(normal)), s, w.clips, ik_registry());
  const BakeResult src = bake_graph(source_graph);
  const BakeResult out = bake_graph(g);
  const int joints = s.joint_count();
  const std::vector<FootContact> contacts = planted_runs(out, g);
  REQUIRE_FALSE(contacts.empty());
  std::vector<Mat4> a(static_cast<std::size_t>(joints)), b(static_cast<std::size_t>(joints));
  for (const FootContact& c : contacts) {
    const int ankle = s.find(c.foot == 0 ? "foot_l" : "foot_r");
    for (int f = c.first; f <= c.last; ++f) {
      model_at(s, out.clip, f, a);
      model_at(s, src.clip, f, b);
      const Vec3 p = test::position(a[ankle]);
      const Vec3 q = test::position(b[ankle]);
      // Height above the slope (measured straight up) equals the source's above flat ground.
      const float ground = p.z() * std::tan(angle);
      INFO("frame " << f << " foot " << c.foot);
      CHECK(std::abs((p.y() - ground) - q.y()) <= 1e-3f);
    }
  }
}

TEST_CASE("FootPlant and FootContacts: contacts written in the graph are honoured",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const CompiledGraphPtr g = test::compile_ok(
      graph_text("", R"("contacts": [{"foot": 0, "start": 0.2, "end": 0.5}], "blend_time": 0.1)"),
      w.skeleton, w.clips, ik_registry());
  const BakeResult out = bake_graph(g);
  const auto& contact = trace(out, g, "contact_1").values;
  const auto& weight = trace(out, g, "weight_1").values;
  for (std::size_t f = 0; f < out.clip.times.size(); ++f) {
    const float t = out.clip.times[f];
    INFO("t " << t);
    const bool inside = t >= 0.2f - 1e-5f && t <= 0.5f + 1e-5f;
    if (std::abs(t - 0.2f) > 1e-4f && std::abs(t - 0.5f) > 1e-4f)
      CHECK((contact[f] != 0.0f) == inside);
    if (t < 0.1f - 1e-4f || t > 0.6f + 1e-4f) CHECK(weight[f] == 0.0f);
    if (inside) CHECK(weight[f] == 1.0f);
  }

  const CompiledGraphPtr c = test::compile_ok(
      R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
          "contacts": {"type": "FootContacts", "foot": "foot_l",
                       "contacts": [{"foot": 0, "start": 0.3, "end": 0.6}]},
          "leg": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l",
                  "target": "@contacts.planted", "alpha": "@contacts.weight"},
          "out": {"type": "OutputPose", "pose": "@leg"}}})",
      w.skeleton, w.clips, ik_registry());
  GraphInstance instance(c);
  Pose pose(w.skeleton);
  const int node = c->find_node("contacts");
  // Driving a TwoBoneIK: the ankle stands on the planted point through the contact.
  const int ankle = w.skeleton.find("foot_l");
  instance.evaluate(FrameContext{.time = 0.3f}, pose);
  const Vec3 planted = test::position(pose.model[ankle]);
  for (float t : {0.35f, 0.45f, 0.55f}) {
    instance.evaluate(FrameContext{.time = t}, pose);
    CHECK(std::get<bool>(instance.output_value(node, 0)));
    CHECK(std::get<float>(instance.output_value(node, 1)) == 1.0f);
    CHECK((test::position(pose.model[ankle]) - planted).norm() <= 1e-4f);
  }
  instance.evaluate(FrameContext{.time = 0.9f}, pose);
  CHECK_FALSE(std::get<bool>(instance.output_value(node, 0)));
  CHECK(std::get<float>(instance.output_value(node, 1)) == 0.0f);
}

// A foot cannot be stopped in the air without a pop: a written contact that starts while the
// source foot swings is held from where the source foot lands in it, at the point where it lands.
// One the source foot never lands in keeps its written start.
TEST_CASE(
    "FootPlant and FootContacts: a contact written before the source foot lands holds from "
    "the landing",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const BakeResult src = source_bake();
  // The source's own landing of the right foot: its detected contact's first frame.
  const CompiledGraphPtr detected = test::compile_ok(graph_text("", ""), s, w.clips, ik_registry());
  const BakeResult detected_bake = bake_graph(detected);
  const auto& source_contact = trace(detected_bake, detected, "contact_2").values;
  int landing = 1;
  while (landing < static_cast<int>(source_contact.size()) &&
         !(source_contact[landing] != 0.0f && source_contact[landing - 1] == 0.0f))
    ++landing;
  REQUIRE(landing < static_cast<int>(source_contact.size()));
  const float landed = src.clip.times[static_cast<std::size_t>(landing)];
  INFO("the source's right foot lands at " << landed << " s");
  const int ankle = s.find("foot_r");
  std::vector<Mat4> model(static_cast<std::size_t>(s.joint_count()));
  model_at(s, src.clip, static_cast<std::size_t>(landing), model);
  const Vec3 landing_point = test::position(model[ankle]);
  for (const float early : {0.02f, 0.07f, 0.15f}) {
    const float start = landed - early;
    INFO("written from " << start << " s");
    // From start to 1.1 s, for a foot given by its index.
    const auto written = [&](int foot) {
      return std::string(R"("contacts": [{"foot": )") + std::to_string(foot) + R"(, "start": )" +
             std::to_string(start) + R"(, "end": 1.1}])";
    };
    const CompiledGraphPtr g =
        test::compile_ok(graph_text("", written(1)), s, w.clips, ik_registry());
    const BakeResult out = bake_graph(g);
    const auto& contact = trace(out, g, "contact_2").values;
    // written_start_k says what was written while the foot is planted in it, and -1 elsewhere
    // and for the left foot's detected contacts.
    const auto& written_start = trace(out, g, "written_start_2").values;
    const auto& left_written = trace(out, g, "written_start_1").values;
    for (std::size_t f = 0; f < out.clip.times.size(); ++f) {
      const float t = out.clip.times[f];
      CHECK(left_written[f] == -1.0f);
      if (std::abs(t - 1.1f) < 1e-4f) continue;
      CHECK((contact[f] != 0.0f) == (t >= landed - 1e-5f && t < 1.1f));
      // (The graph writes the start with six decimals.)
      if (contact[f] != 0.0f)
        CHECK(written_start[f] == Approx(start).margin(1e-6));
      else
        CHECK(written_start[f] == -1.0f);
    }
    model_at(s, out.clip, static_cast<std::size_t>(landing), model);
    CHECK((test::position(model[ankle]) - landing_point).norm() <= 1e-3f);
    const std::vector<FootContact> contacts = planted_runs(out, g);
    const MotionMetrics before = metrics(s, src.clip, nullptr, contacts, Vec3::Zero(), true);
    const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, Vec3::Zero(), true);
    INFO("pops " << after.peak_angular_acceleration << ", source "
                 << before.peak_angular_acceleration);
    CHECK(after.peak_angular_acceleration <= 1.1f * before.peak_angular_acceleration);
    CHECK(max_contact_skate(after) <= 1e-3f);

    // FootContacts plans the same contact.
    const CompiledGraphPtr c = test::compile_ok(
        R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
            "contacts": {"type": "FootContacts", "foot": "foot_r", )" +
            written(0) + R"(},
            "leg": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_r",
                    "target": "@contacts.planted", "alpha": "@contacts.weight"},
            "out": {"type": "OutputPose", "pose": "@leg"}}})",
        s, w.clips, ik_registry());
    GraphInstance instance(c);
    Pose pose(s);
    const int node = c->find_node("contacts");
    instance.evaluate(FrameContext{.time = landed - 0.5f * early}, pose);
    CHECK_FALSE(std::get<bool>(instance.output_value(node, 0)));
    instance.evaluate(FrameContext{.time = landed + 0.01f}, pose);
    CHECK(std::get<bool>(instance.output_value(node, 0)));
  }
  // The right foot swings through 0.3..0.45 s and lands after it: the written start is kept.
  const CompiledGraphPtr g =
      test::compile_ok(graph_text("", R"("contacts": [{"foot": 1, "start": 0.3, "end": 0.45}])"), s,
                       w.clips, ik_registry());
  const BakeResult out = bake_graph(g);
  const auto& contact = trace(out, g, "contact_2").values;
  for (std::size_t f = 0; f < out.clip.times.size(); ++f) {
    const float t = out.clip.times[f];
    if (std::abs(t - 0.3f) > 1e-4f && std::abs(t - 0.45f) > 1e-4f)
      CHECK((contact[f] != 0.0f) == (t >= 0.3f && t <= 0.45f));
  }
}

TEST_CASE("FootPlant: bad feet, contacts and bones are one line each", "[plugin][foot_plant]") {
  const Walker& w = walker();
  const auto errors = [&](const std::string& json) {
    return test::compile_errors(json, w.skeleton, w.clips, ik_registry());
  };
  const auto one = [](const std::vector<std::string>& lines, const std::string& text) {
    INFO(lines.size() << " lines; first: " << (lines.empty() ? "" : lines[0]));
    REQUIRE(lines.size() == 1);
    CHECK(lines[0].find(text) != std::string::npos);
  };
  one(errors(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
      "plant": {"type": "FootPlant", "pose": "@clip", "feet": []},
      "out": {"type": "OutputPose", "pose": "@plant"}}})"),
      "nodes.plant.feet: no feet");
  one(errors(graph_text("", R"("contacts": [{"foot": 2, "start": 0.1, "end": 0.2}])")),
      "nodes.plant.contacts[0].foot: foot 2 is not one of the 2 feet");
  one(errors(graph_text("", R"("contacts": [{"foot": 0, "start": 0.1, "end": 9}])")),
      "nodes.plant.contacts[0]: the contact");
  one(errors(graph_text("", R"("pelvis": "thigh_l")")), "nodes.plant.pelvis");
  one(errors(graph_text("", R"("clip": "Run")")), "nodes.plant.clip: clip \"Run\" not found");
  one(errors(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
      "plant": {"type": "FootPlant", "pose": "@clip", "feet": [{"bone": "foot_l", "contact": "toe"}]},
      "out": {"type": "OutputPose", "pose": "@plant"}}})"),
      "nodes.plant.feet[0].contact: contact \"toe\" needs the foot's toe");
  // The toe must lie below the ankle: the ankle itself is not its toe.
  one(errors(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
      "plant": {"type": "FootPlant", "pose": "@clip", "feet": [{"bone": "toe_l", "toe": "toe_l"}]},
      "out": {"type": "OutputPose", "pose": "@plant"}}})"),
      "nodes.plant.feet[0].toe: bone \"toe_l\" is not below the ankle \"toe_l\"");
  const auto bad_bone = errors(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip"},
      "plant": {"type": "FootPlant", "pose": "@clip", "feet": [{"bone": "foot_x"}]},
      "out": {"type": "OutputPose", "pose": "@plant"}}})");
  REQUIRE(bad_bone.size() == 1);
  CHECK(bad_bone[0].find("feet[0].bone") != std::string::npos);
  CHECK(bad_bone[0].find("foot_l") != std::string::npos);  // the nearest names
}

}  // namespace ikg

namespace ikg {

// Also with plant_at mean: before its swings carried the plants' offsets, the ease toward the
// contact's mean popped CesiumMan's knee (1.19x the source's; 0.99x now).
TEST_CASE(
    "FootPlant: CesiumMan and the Fox walk in place: skate falls by 90% in both output modes, no "
    "new pops, plant_at start or mean",
    "[plugin][foot_plant]") {
  struct Case {
    std::string file, graph, clip;
  };
  const auto cesium = test::asset("CesiumMan/CesiumMan.glb");
  const auto fox = test::asset("Fox/Fox.glb");
  if (!cesium || !fox) IKG_SKIP("../shared/assets/gltf is absent: CesiumMan and Fox not planted");
  for (const Case& c : {Case{cesium->string(), "cesiumman_foot_plant", ""},
                        Case{fox->string(), "fox_foot_plant", "Walk"}}) {
    auto doc = load_gltf(c.file);
    REQUIRE(doc);
    const Skeleton& s = doc->skeletons[0];
    std::vector<Clip> clips;
    for (const Clip& clip : doc->clips) clips.push_back(bind(clip, s));
    const int main = c.clip.empty() ? 0 : *doc->find_clip(c.clip);
    for (const auto& [mode, plant_at] :
         {std::pair{"", "start"}, std::pair{"_root_motion", "start"}, std::pair{"", "mean"},
          std::pair{"_root_motion", "mean"}}) {
      const std::string path =
          std::string(IKG_SOURCE_DIR) + "/samples/graphs/" + c.graph + mode + ".json";
      INFO(path << ", plant_at " << plant_at);
      std::string text = test::read_file(path);
      const std::string node_type = R"("type": "FootPlant",)";
      REQUIRE(text.find(node_type) != std::string::npos);
      text.insert(text.find(node_type) + node_type.size(),
                  std::string(R"( "plant_at": ")") + plant_at + R"(",)");
      auto file = parse_graph(text, path);
      REQUIRE(file);
      auto g = compile(*file, CompileTarget{&s, clips, main}, ik_registry());
      INFO((g ? std::string() : g.error().message));
      REQUIRE(g);
      const BakeResult out = bake(*g, clips[main], BakeOptions{});
      const int plant = (*g)->find_node("plant");
      const auto& d = (*g)->nodes()[plant].descriptor();
      std::vector<FootContact> contacts;
      for (int k = 0; k < 4; ++k) {
        const int o = d.find_output("contact_" + std::to_string(k + 1));
        for (const OutputTrace& t : out.traces) {
          if (t.node != plant || t.output != o) continue;
          for (int f = 0; f < static_cast<int>(t.values.size()); ++f) {
            if (t.values[f] == 0.0f) continue;
            const int first = f;
            while (f + 1 < static_cast<int>(t.values.size()) && t.values[f + 1] != 0.0f) ++f;
            contacts.push_back({k, first, f});
          }
        }
      }
      REQUIRE_FALSE(contacts.empty());
      GraphInstance probe(*g);
      Pose pose(s);
      probe.evaluate(FrameContext{}, pose);
      const Vec3 v = std::get<Vec3>(probe.output_value(plant, d.find_output("ground_velocity")));
      const Vec3 ov = std::get<Vec3>(probe.output_value(plant, d.find_output("output_velocity")));
      CHECK(v.norm() > 0.0f);  // in place: the ground moves
      MotionMetricsInput in;
      in.skeleton = &s;
      in.times = out.clip.times;
      in.ground.velocity = v;
      // The feet as the sample graphs list them (the Fox has four).
      for (int k = 0; k < 4; ++k) {
        const char* names_cesium[] = {"leg_joint_L_3", "leg_joint_R_3"};
        const char* names_fox[] = {"b_LeftFoot01_017", "b_RightFoot01_021", "b_LeftHand_011",
                                   "b_RightHand_08"};
        const bool is_fox = c.graph == "fox_foot_plant";
        if (!is_fox && k >= 2) break;
        in.feet.push_back(MetricsFoot{
            {BonePoint{s.find(is_fox ? names_fox[k] : names_cesium[k]), Vec3::Zero()}}});
      }
      in.contacts = contacts;
      // Source frames: sample the clip at the baked times.
      std::vector<Transform> source(out.clip.frames.size());
      SamplingCache cache;
      for (std::size_t f = 0; f < out.clip.times.size(); ++f)
        sample(clips[main], s, out.clip.times[f], cache,
               std::span<Transform>(source).subspan(f * s.joint_count(), s.joint_count()));
      in.frames = source;
      auto before = compute_motion_metrics(in);
      REQUIRE(before);
      in.frames = out.clip.frames;
      in.source_frames = source;
      in.ground.velocity = ov;
      auto after = compute_motion_metrics(in);
      REQUIRE(after);
      INFO("skate before " << before->total_skate << " after " << after->total_skate);
      INFO("peak at " << s.names[after->peak_acceleration_joint] << " frame "
                      << after->peak_acceleration_frame << " source peak at "
                      << s.names[before->peak_acceleration_joint] << " frame "
                      << before->peak_acceleration_frame);
      CHECK(after->total_skate <= 0.1f * before->total_skate);
      // No new pops: where a source leg is nearly straight its hip-knee-ankle plane is noise, and
      // a knee turned about it rose to 3x the source's peak (CesiumMan 124 -> 366 rad/s^2); the
      // knee turns about its hinge found over the clip (knee_axis clip).
      CHECK(after->peak_angular_acceleration <= 1.1f * before->peak_angular_acceleration);
      if (std::string(mode) == "_root_motion") {
        CHECK(ov.norm() == 0.0f);
        // Converted to root motion, a planted foot stands still in the world: 1 mm (in the
        // file's units: CesiumMan metres, the Fox centimetres).
        const float unit = c.graph == "fox_foot_plant" ? 100.0f : 1.0f;
        for (const ContactMetrics& m : after->contacts) CHECK(m.skate <= 1e-3f * unit);
      }
    }
  }
}

}  // namespace ikg

namespace ikg {

TEST_CASE(
    "FootPlant: on the terrain sample's slope and steps, planted feet stand on the heightfield at "
    "one planned height per contact, never in it, with no new pops",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::filesystem::path samples = IKG_SAMPLE_DIR;
  auto field = read_heightfield(samples / "terrain.exr");
  REQUIRE(field);
  const CompiledGraphPtr source_graph =
      test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry());
  const BakeResult src = bake_graph(source_graph);
  const int joints = s.joint_count();
  struct Case {
    std::string graph;
    float origin_z;
    // Parameters set on the steps instead of the sample graph's own: max_tread_shift 0 (contacts
    // rise instead of moving), plant_at mean.
    std::string fields;
    int raised;  // contacts standing higher than the source's float
  };
  for (const auto& [graph, origin_z, fields, expected_raised] :
       {Case{"walker_terrain_slope", -1.0f, "", 0}, Case{"walker_terrain_steps", -3.6f, "", 0},
        Case{"walker_terrain_steps", -3.6f, R"("max_tread_shift": 0)", 2},
        Case{"walker_terrain_steps", -3.6f, R"("plant_at": "mean")", 1}}) {
    INFO(graph << ", " << fields);
    Heightfield placed = *field;
    placed.origin.y() = origin_z;
    auto ground = Ground::heightfield(placed);
    REQUIRE(ground);
    auto file =
        fields.empty()
            ? load_graph(samples / "graphs" / (graph + ".json"))
            : parse_graph(graph_text("", R"("ground": "heightfield", "ground_heightfield": ")" +
                                             (samples / "terrain.exr").string() +
                                             R"(", "ground_origin_z": -3.6, )" + fields),
                          "steps_" + fields);
    REQUIRE(file);
    auto g = compile(*file, CompileTarget{&s, w.clips}, ik_registry());
    INFO((g ? std::string() : g.error().message));
    REQUIRE(g);
    const BakeResult out = bake_graph(*g);
    const std::vector<FootContact> contacts = planted_runs(out, *g);
    REQUIRE(contacts.size() >= 2);
    std::vector<Mat4> a(static_cast<std::size_t>(joints)), b(static_cast<std::size_t>(joints));
    int checked = 0, raised = 0;
    for (const FootContact& c : contacts) {
      const int ankle = s.find(c.foot == 0 ? "foot_l" : "foot_r");
      const int toe = s.find(c.foot == 0 ? "toe_l" : "toe_r");
      // The ankle's height above the terrain over the source's above flat ground: the contact's
      // rise, one value for the whole contact. Its least clearance: how near a foot point comes.
      float low_rise = 1e9f, high_rise = -1e9f, clearance = 1e9f;
      for (int f = c.first; f <= c.last; ++f) {
        model_at(s, out.clip, f, a);
        model_at(s, src.clip, f, b);
        const Vec3 p = test::position(a[ankle]);
        const Vec3 q = test::position(b[ankle]);
        const float toe_above = ground->height_above(test::position(a[toe]));
        const float ankle_above = ground->height_above(p);
        INFO("frame " << f << " foot " << c.foot << " ground " << ground->height_at(p.x(), p.z())
                      << " ankle above it " << ankle_above << " toe above it " << toe_above);
        CHECK(toe_above >= -1e-3f);
        CHECK(ankle_above >= -1e-3f);
        low_rise = std::min(low_rise, ankle_above - q.y());
        high_rise = std::max(high_rise, ankle_above - q.y());
        clearance = std::min({clearance, toe_above, ankle_above});
        ++checked;
      }
      INFO("contact of foot " << c.foot << " frames " << c.first << ".." << c.last << ": rise "
                              << low_rise << ".." << high_rise << " m, least clearance "
                              << clearance << " m");
      CHECK(low_rise >= -1e-3f);
      CHECK(high_rise - low_rise <= 1e-3f);  // no rise per frame: one height per contact
      // A raised foot rises no further than it must: at some moment a foot point stands on it.
      if (high_rise > 1e-3f) CHECK(clearance <= 1e-3f);
      raised += high_rise > 1e-3f ? 1 : 0;
    }
    CHECK(checked > 10);
    // On the slope the toes never reach over the ground. On the steps a planted heel's toe lies
    // about 1 cm over the next tread: moved back along the foot (max_tread_shift, 25 mm by
    // default) the whole sole rests on the lower tread at the source's height above it, so no
    // contact rises and the planted float is the source's; with the shift off that contact
    // stands 30 mm higher. With plant_at mean the left foot's mean puts its toe too far over the
    // next tread for the shift, and that contact rises 30 mm.
    CHECK(raised == expected_raised);

    // No new pops: the peak joint angular acceleration within 10% of the source's. (The steps with
    // plant_at mean reached 1.23x while the pelvis rose with a contact's rise: the other leg
    // landed over-stretched.)
    const MotionMetrics before = metrics(s, src.clip, nullptr, contacts, Vec3::Zero());
    const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, Vec3::Zero());
    INFO("peak angular acceleration: source "
         << before.peak_angular_acceleration << ", planted " << after.peak_angular_acceleration
         << " rad/s2 (" << s.names[after.peak_acceleration_joint] << ", frame "
         << after.peak_acceleration_frame << ")");
    CHECK(after.peak_angular_acceleration <= 1.1f * before.peak_angular_acceleration);
  }
}

}  // namespace ikg

namespace ikg {

// Property: on random flights of steps up and down (fixed seed), whatever the treads under the
// toes, each contact stands at one height, the least that keeps its ankle and toe on the terrain,
// no foot point goes into it at any frame, and the terrain adds no pops to the planting.
TEST_CASE(
    "FootPlant: on random steps (fixed seed) each contact stands at its least height, "
    "nothing goes into the terrain, the terrain adds no pops",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const BakeResult src = source_bake();
  // Pops are bounded against the same planting on flat ground (the terrain must add none) and
  // against the source. With the pelvis drop worked out per frame, the worst draw reached 1.11x
  // the source's; planned over the clip, 1.04x. The flat ground is a heightfield too: on one the
  // walker's root-motion loop is planned as not looping (its two ends stand on different ground),
  // on a plane as looping, which takes the seam's pop away.
  test::TempDir dir("ikg_random_steps");
  const float flat_peak = bake_on_terrain(terrain_rows(201), dir / "flat.exr", false, src)
                              .metrics.peak_angular_acceleration;
  const float source_peak =
      metrics(s, src.clip, nullptr, {}, Vec3::Zero()).peak_angular_acceleration;
  CHECK(flat_peak <= 1.1f * source_peak);
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> riser_count(2, 4);
  std::uniform_int_distribution<int> riser_cm(-10, 130);  // along the walk, z from -0.1 to 1.3 m
  std::uniform_int_distribution<int> rise_mm(-60, 80);
  int raised_contacts = 0;
  int raised_without_shift = 0;
  for (int trial = 0; trial < 8; ++trial) {
    // 1 cm rows.
    Heightfield field = terrain_rows(201);
    const int risers = riser_count(rng);
    std::string layout;
    for (int r = 0; r < risers; ++r) {
      const int at = riser_cm(rng);
      const float rise = 0.001f * static_cast<float>(rise_mm(rng));
      layout += " " + std::to_string(rise) + " m at z " + std::to_string(at) + " cm;";
      for (int row = at + 50; row < field.height; ++row)
        field.heights[static_cast<std::size_t>(row)] += rise;
    }
    INFO("trial " << trial << ": steps" << layout);
    const std::filesystem::path file = dir / ("steps_" + std::to_string(trial) + ".exr");
    // With the default max_tread_shift, and with it off (contacts only rise).
    for (const bool shift_off : {false, true}) {
      INFO((shift_off ? "max_tread_shift 0" : "max_tread_shift default"));
      const TerrainBake t = bake_on_terrain(field, file, shift_off, src);
      CHECK(t.deepest >= -1e-3f);  // every frame: no ankle or toe below the terrain
      for (const PlantedHeight& h : t.heights) {
        INFO("contact of foot " << h.contact.foot << " frames " << h.contact.first << ".."
                                << h.contact.last << ": rise " << h.low_rise << ".." << h.high_rise
                                << " m, least clearance " << h.clearance << " m");
        CHECK(h.low_rise >= -1e-3f);
        CHECK(h.high_rise - h.low_rise <= 1e-3f);
        if (h.high_rise > 1e-3f) CHECK(h.clearance <= 1e-3f);
        (shift_off ? raised_without_shift : raised_contacts) += h.high_rise > 1e-3f ? 1 : 0;
      }
      INFO("peak angular acceleration: source "
           << source_peak << ", planted on flat ground " << flat_peak << ", planted "
           << t.metrics.peak_angular_acceleration << " rad/s2 ("
           << s.names[t.metrics.peak_acceleration_joint] << ", frame "
           << t.metrics.peak_acceleration_frame << ")");
      CHECK(t.metrics.peak_angular_acceleration <= 1.1f * flat_peak);
      CHECK(t.metrics.peak_angular_acceleration <= 1.1f * source_peak);
    }
  }
  INFO("raised contacts: " << raised_contacts << " with the tread shift, " << raised_without_shift
                           << " without");
  CHECK(raised_without_shift > 0);  // the draw does put toes over higher treads
  CHECK(raised_contacts <= raised_without_shift);
}

}  // namespace ikg

namespace ikg {

// align_weight linked to another node may change per frame, so the plan tries both no turn and the
// full turn. On the slope a foot left flat (align_weight 0) digs its toe into the ground uphill and
// must stand higher; linked, even to a constant 1, a contact stands at least that high.
TEST_CASE("FootPlant: with align_weight linked, planted feet stand clear at any turn",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::filesystem::path terrain = std::filesystem::path(IKG_SAMPLE_DIR) / "terrain.exr";
  auto field = read_heightfield(terrain);
  REQUIRE(field);
  Heightfield placed = *field;
  placed.origin.y() = -1.0f;
  auto ground = Ground::heightfield(placed);
  REQUIRE(ground);
  const BakeResult src = source_bake();
  const std::string on_slope =
      R"("ground": "heightfield", "ground_heightfield": ")" + terrain.string() + "\"";
  const auto heights = [&](const std::string& before, const std::string& align) {
    const CompiledGraphPtr g = test::compile_ok(
        graph_text(before, on_slope + R"(, "align_weight": )" + align), s, w.clips, ik_registry());
    return planted_heights(bake_graph(g), src, g, s, *ground);
  };
  const std::vector<PlantedHeight> turned = heights("", "1");
  const std::vector<PlantedHeight> flat = heights("", "0");
  const std::vector<PlantedHeight> linked =
      heights(R"("align": {"type": "ConstFloat", "value": 1},)", R"("@align.value")");
  REQUIRE(turned.size() >= 2);
  REQUIRE(flat.size() == turned.size());
  REQUIRE(linked.size() == turned.size());
  float flat_rise = 0.0f;
  for (std::size_t i = 0; i < turned.size(); ++i) {
    INFO("contact " << i << ": rise turned " << turned[i].high_rise << ", flat "
                    << flat[i].high_rise << ", linked " << linked[i].high_rise
                    << " m; clearance turned " << turned[i].clearance << ", flat "
                    << flat[i].clearance << ", linked " << linked[i].clearance << " m");
    for (const std::vector<PlantedHeight>* run : {&turned, &flat, &linked}) {
      CHECK((*run)[i].clearance >= -1e-3f);
      CHECK((*run)[i].high_rise - (*run)[i].low_rise <= 1e-3f);
    }
    CHECK(turned[i].high_rise <= 1e-3f);  // turned to the slope, the walker's feet fit it
    if (flat[i].high_rise > 1e-3f) CHECK(flat[i].clearance <= 1e-3f);  // the least height
    CHECK(linked[i].low_rise >= flat[i].low_rise - 1e-4f);
    flat_rise = std::max(flat_rise, flat[i].high_rise);
  }
  CHECK(flat_rise > 0.002f);  // 3 mm: the toe of a flat foot over the rising slope
}

}  // namespace ikg

namespace ikg {

namespace {

// Over the planted frames of a bake: the largest distance between an ankle and its target, and
// the largest leg extension (hip to ankle over the leg's length) beyond the larger of `allowed`
// and the source's own extension at that frame.
struct PlantedLegs {
  float miss = 0.0f;
  float over_extension = 0.0f;
};

PlantedLegs planted_legs(const BakeResult& r, const CompiledGraphPtr& g, const Skeleton& s,
                         const BakeResult& source, float allowed, int feet) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> model(joints), src(joints);
  PlantedLegs out;
  const char* legs[2][3] = {{"thigh_l", "calf_l", "foot_l"}, {"thigh_r", "calf_r", "foot_r"}};
  for (int k = 0; k < feet; ++k) {
    const OutputTrace& planted = trace(r, g, "contact_" + std::to_string(k + 1));
    const OutputTrace& target = trace(r, g, "target_" + std::to_string(k + 1));
    REQUIRE(target.width == 3);
    const auto at = [&](const std::vector<Mat4>& m, int leg_joint) {
      return Vec3(m[static_cast<std::size_t>(s.find(legs[k][leg_joint]))].col(3).head<3>());
    };
    for (std::size_t f = 0; f < planted.values.size(); ++f) {
      if (planted.values[f] == 0.0f) continue;
      model_at(s, r.clip, f, model);
      model_at(s, source.clip, f, src);
      const Vec3 want(target.values[3 * f], target.values[3 * f + 1], target.values[3 * f + 2]);
      out.miss = std::max(out.miss, (at(model, 2) - want).norm());
      const float length =
          (at(model, 1) - at(model, 0)).norm() + (at(model, 2) - at(model, 1)).norm();
      const float source_extension = (at(src, 2) - at(src, 0)).norm() / length;
      const float extension = (at(model, 2) - at(model, 0)).norm() / length;
      out.over_extension =
          std::max(out.over_extension, extension - std::max(allowed, source_extension));
    }
  }
  return out;
}

}  // namespace

TEST_CASE(
    "FootPlant: shift_pelvis moves the pelvis sideways so planted legs reach without "
    "over-extending",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const BakeResult source =
      bake_graph(test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry()));
  // One planted leg (the left): nothing pulls the pelvis the other way. In double stance two
  // legs pulling apart meet in a compromise and the drop does the rest.
  const auto run = [&](const std::string& fields) {
    const CompiledGraphPtr g = test::compile_ok(R"({"ikgraph": 1, "nodes": {
        "clip": {"type": "SampleClip", "clip": "Walk"},
        "plant": {"type": "FootPlant", "pose": "@clip", "feet": [{"bone": "foot_l", "toe": "toe_l"}], )" +
                                                    fields + R"(},
        "out": {"type": "OutputPose", "pose": "@plant"}}})",
                                                s, w.clips, ik_registry());
    const BakeResult r = bake_graph(g);
    return std::pair{planted_legs(r, g, s, source, 0.9f, 1), r};
  };
  const auto [capped, capped_bake] = run(R"("max_pelvis_drop": 0, "max_extension": 0.9)");
  const auto [shifted, shifted_bake] =
      run(R"("max_pelvis_drop": 0, "max_extension": 0.9, "shift_pelvis": true)");
  REQUIRE(capped_bake.clip.frames.size() == shifted_bake.clip.frames.size());
  INFO("no drop: miss " << capped.miss << " m, over-extension " << capped.over_extension
                        << "; shifted: miss " << shifted.miss << " m, over-extension "
                        << shifted.over_extension);
  CHECK(capped.miss <= 1e-3f);
  CHECK(capped.over_extension > 0.01f);  // the pelvis must move for the legs to stay bent
  CHECK(shifted.miss <= 1e-3f);
  CHECK(shifted.over_extension <= 1e-3f);
  // The shift is horizontal: with no drop on flat ground the pelvis keeps the source's height.
  const int pelvis = s.find("hips");
  for (std::size_t f = 0; f < shifted_bake.clip.times.size(); ++f) {
    const std::size_t i =
        f * static_cast<std::size_t>(s.joint_count()) + static_cast<std::size_t>(pelvis);
    CHECK(shifted_bake.clip.frames[i].translation.y() ==
          Approx(capped_bake.clip.frames[i].translation.y()).margin(1e-6));
  }
}

}  // namespace ikg

namespace ikg {

TEST_CASE("FootPlant: contact toe finds and holds the toes, the heels lift about them",
          "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const CompiledGraphPtr g = test::compile_ok(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "plant": {"type": "FootPlant", "pose": "@clip",
                "feet": [{"bone": "foot_l", "toe": "toe_l", "contact": "toe"},
                         {"bone": "foot_r", "toe": "toe_r", "contact": "toe"}]},
      "out": {"type": "OutputPose", "pose": "@plant"}}})",
                                              s, w.clips, ik_registry());
  const CompiledGraphPtr source_graph =
      test::compile_ok(graph_text("", R"("alpha": 0)"), s, w.clips, ik_registry());
  const BakeResult out = bake_graph(g);
  const BakeResult src = bake_graph(source_graph);
  const std::vector<FootContact> contacts = planted_runs(out, g);
  REQUIRE(contacts.size() >= 2);
  const auto toes = [&](const BakedClip& clip) {
    MotionMetricsInput in;
    in.skeleton = &s;
    in.frames = clip.frames;
    in.times = clip.times;
    in.feet = {MetricsFoot{{BonePoint{s.find("toe_l"), Vec3::Zero()}}},
               MetricsFoot{{BonePoint{s.find("toe_r"), Vec3::Zero()}}}};
    in.contacts = contacts;
    auto m = compute_motion_metrics(in);
    REQUIRE(m);
    return *m;
  };
  const MotionMetrics before = toes(src.clip);
  const MotionMetrics after = toes(out.clip);
  INFO("toe skate per contact, worst: source " << max_contact_skate(before) << " m, planted "
                                               << max_contact_skate(after) << " m");
  CHECK(max_contact_skate(before) > 0.01f);
  CHECK(max_contact_skate(after) <= 1e-3f);
  // A toe contact outlasts the heel's: during it the ankle rises as in the source (the heel roll),
  // so the ankle is not held at one height.
  std::vector<Mat4> model(static_cast<std::size_t>(s.joint_count()));
  bool heel_lifted = false;
  for (const FootContact& c : contacts) {
    float low = 1e9f, high = -1e9f;
    for (int f = c.first; f <= c.last; ++f) {
      local_to_model(s,
                     std::span<const Transform>(out.clip.frames)
                         .subspan(static_cast<std::size_t>(f * s.joint_count()),
                                  static_cast<std::size_t>(s.joint_count())),
                     model);
      const float y =
          model[static_cast<std::size_t>(s.find(c.foot == 0 ? "foot_l" : "foot_r"))](1, 3);
      low = std::min(low, y);
      high = std::max(high, y);
    }
    heel_lifted = heel_lifted || high - low > 0.01f;
  }
  CHECK(heel_lifted);
}

}  // namespace ikg

namespace ikg {

namespace {

// The pelvis's model-space height at every frame of a bake.
std::vector<float> pelvis_heights(const BakeResult& r, const Skeleton& s) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> model(joints);
  std::vector<float> out;
  for (std::size_t f = 0; f < r.clip.times.size(); ++f) {
    model_at(s, r.clip, f, model);
    out.push_back(test::position(model[static_cast<std::size_t>(s.find("hips"))]).y());
  }
  return out;
}

float largest_second_difference(const std::vector<float>& y) {
  float worst = 0.0f;
  for (std::size_t f = 1; f + 1 < y.size(); ++f)
    worst = std::max(worst, std::abs(y[f + 1] - 2.0f * y[f] + y[f - 1]));
  return worst;
}

// At every frame, the largest leg extension (hip to ankle over the leg's length) beyond the
// larger of `allowed` and the source's own extension.
float over_extension(const BakeResult& r, const BakeResult& source, const Skeleton& s,
                     float allowed) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> a(joints), b(joints);
  float worst = -1.0f;
  const char* legs[2][3] = {{"thigh_l", "calf_l", "foot_l"}, {"thigh_r", "calf_r", "foot_r"}};
  for (std::size_t f = 0; f < r.clip.times.size(); ++f) {
    model_at(s, r.clip, f, a);
    model_at(s, source.clip, f, b);
    for (const auto& leg : legs) {
      const auto at = [&](const std::vector<Mat4>& m, int i) {
        return test::position(m[static_cast<std::size_t>(s.find(leg[i]))]);
      };
      const float length = (at(a, 1) - at(a, 0)).norm() + (at(a, 2) - at(a, 1)).norm();
      const float extension = (at(a, 2) - at(a, 0)).norm() / length;
      const float source_extension = (at(b, 2) - at(b, 0)).norm() / length;
      worst = std::max(worst, extension - std::max(allowed, source_extension));
    }
  }
  return worst;
}

}  // namespace

// The pelvis drop is planned over the whole clip: worked out per frame it came and went within
// two frames where a foot eased in (15 mm on the walker). Property over random settings (fixed
// seed): the pelvis height's largest second difference stays within 3 mm of the source's (the
// per-frame drop: 8-27 mm over it), no leg extends beyond max_extension (or the source's own
// extension) at any frame, feet stay planted, and pops stay within 1.1x the source's. (plant_at
// mean has its own test below.)
TEST_CASE(
    "FootPlant: the pelvis drop is planned over the clip, smooth, and legs never over-extend "
    "(walker and random settings, fixed seed)",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const BakeResult src = source_bake();
  const float source_bend = largest_second_difference(pelvis_heights(src, s));
  const float source_peak =
      metrics(s, src.clip, nullptr, {}, Vec3::Zero()).peak_angular_acceleration;
  std::mt19937 rng(66);
  std::uniform_real_distribution<float> extension(0.95f, 0.99f);
  std::uniform_real_distribution<float> blend(0.1f, 0.25f);
  float dropped = 0.0f;
  for (int trial = 0; trial < 7; ++trial) {
    // Trial 0 is the sample's settings.
    const float max_extension = trial == 0 ? 0.98f : extension(rng);
    const float blend_time = trial == 0 ? 0.15f : blend(rng);
    const std::string fields = "\"max_extension\": " + std::to_string(max_extension) +
                               ", \"blend_time\": " + std::to_string(blend_time);
    INFO("trial " << trial << ": " << fields);
    const CompiledGraphPtr g = test::compile_ok(graph_text("", fields), s, w.clips, ik_registry());
    const BakeResult out = bake_graph(g);
    const std::vector<float> heights = pelvis_heights(out, s);
    const std::vector<float> source_heights = pelvis_heights(src, s);
    float drop = 0.0f;
    for (std::size_t f = 0; f < heights.size(); ++f)
      drop = std::max(drop, source_heights[f] - heights[f]);
    dropped = std::max(dropped, drop);
    const float bend = largest_second_difference(heights);
    const std::vector<FootContact> contacts = planted_runs(out, g);
    const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, Vec3::Zero());
    INFO("pelvis: largest drop " << drop << " m, second difference " << bend << " m (source "
                                 << source_bend << "); over-extension "
                                 << over_extension(out, src, s, max_extension) << "; pops "
                                 << after.peak_angular_acceleration << " (source " << source_peak
                                 << ")");
    CHECK(bend <= source_bend + 0.003f);
    CHECK(over_extension(out, src, s, max_extension) <= 1e-3f);
    CHECK(max_contact_skate(after) <= 1e-3f);
    CHECK(after.peak_angular_acceleration <= 1.1f * source_peak);
  }
  CHECK(dropped > 0.01f);  // the draws do need the pelvis lowered
}

}  // namespace ikg

namespace ikg {

// Property: a riser drawn under the right foot's planted toe (fixed seed), the toe over it by
// 3-20 mm on flat ground. Within max_tread_shift (25 mm by default) the contact moves back along
// the foot and keeps the source's float within 3 mm, no foot point goes into the terrain, feet stay
// planted, and pops stay within 1.1x the source's; with the shift off the contact rises onto the
// higher tread where the planned sole reaches over it.
TEST_CASE(
    "FootPlant: a planted sole over two treads moves by at most max_tread_shift onto one, at the "
    "source's float (random risers under the toes, fixed seed)",
    "[plugin][foot_plant]") {
  const Walker& w = walker();
  const Skeleton& s = w.skeleton;
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  const BakeResult src = source_bake();
  const float source_peak =
      metrics(s, src.clip, nullptr, {}, Vec3::Zero()).peak_angular_acceleration;
  // Where the planted toes lie on flat ground: the furthest forward over each contact. The flat
  // ground is a heightfield, planned as the risers' are: not as a loop (on a plane the walker's
  // root-motion loop is one, and its contact over the seam one).
  test::TempDir dir("ikg_tread_shift");
  const TerrainBake flat_bake = bake_on_terrain(terrain_rows(2001), dir / "flat.exr", false, src);
  const BakeResult& flat = flat_bake.out;
  const std::vector<FootContact>& flat_contacts = flat_bake.contacts;
  REQUIRE(flat_contacts.size() >= 2);
  std::vector<Mat4> a(joints);
  std::vector<float> toe_z;
  for (const FootContact& c : flat_contacts) {
    float z = -1e9f;
    for (int f = c.first; f <= c.last; ++f) {
      model_at(s, flat.clip, f, a);
      z = std::max(z, test::position(a[s.find(c.foot == 0 ? "toe_l" : "toe_r")]).z());
    }
    toe_z.push_back(z);
  }
  std::mt19937 rng(25);
  std::uniform_int_distribution<int> over_mm(3, 20);
  std::uniform_int_distribution<int> rise_mm(20, 60);
  int risen = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const int which = 1;  // the right foot's, from heel strike to the clip's end
    const float over = 0.001f * static_cast<float>(over_mm(rng));
    const float rise = 0.001f * static_cast<float>(rise_mm(rng));
    const float riser = toe_z[static_cast<std::size_t>(which)] - over;
    INFO("trial " << trial << ": contact " << which << ", a " << rise << " m riser at z " << riser
                  << ", the toe " << over << " m over it");
    // 1 mm rows.
    Heightfield field = terrain_rows(2001);
    for (int row = 0; row < field.height; ++row)
      if (-0.5f + 0.001f * static_cast<float>(row) >= riser)
        field.heights[static_cast<std::size_t>(row)] = rise;
    const std::filesystem::path file = dir / ("riser_" + std::to_string(trial) + ".exr");
    for (const bool shift_off : {false, true}) {
      INFO((shift_off ? "max_tread_shift 0" : "max_tread_shift default"));
      const TerrainBake t = bake_on_terrain(field, file, shift_off, src);
      REQUIRE(t.heights.size() == flat_contacts.size());
      // The planted ankle's height above the terrain over the source's above flat ground.
      const float high_rise = t.heights[static_cast<std::size_t>(which)].high_rise;
      INFO("float over the source's " << high_rise << " m, deepest " << t.deepest << " m, pops "
                                      << t.metrics.peak_angular_acceleration << " (source "
                                      << source_peak << ")");
      CHECK(t.deepest >= -1e-3f);
      CHECK(max_contact_skate(t.metrics) <= 1e-3f);
      if (shift_off) {
        risen += high_rise > 0.01f ? 1 : 0;
      } else {
        CHECK(std::abs(high_rise) <= 3e-3f);
        // (Risen instead, a foot on a sharp riser pops: up to 1.3x the source's in these draws.)
        CHECK(t.metrics.peak_angular_acceleration <= 1.1f * source_peak);
      }
    }
  }
  CHECK(risen >= 2);  // with the shift off, the toe's tread lifts the foot in some draws
}

}  // namespace ikg

namespace ikg {

// plant_at mean holds a foot away from where the source foot lands and leaves. The swings carry
// that offset (eased over the whole swing), so the ease windows bridge only the source's own
// slide, as at start. Walker in root motion, held in place (both outputs), and random contact
// layouts written in the graph (fixed seed), in both plant_at modes: skate <= 1 mm per contact, no
// new penetration, pops within 1.1x the source's, and the foot held at the contact's mean. (On the
// walker the peak is the source's own swing knee, which masks the ease: 1.075x before the swings
// carried the offset, 1.072x after; CesiumMan's 1.19x is in the test above.)
TEST_CASE(
    "FootPlant: plant_at mean holds feet at the contact's mean with no new pops (walker, in "
    "place, random contact layouts, fixed seed)",
    "[plugin][foot_plant]") {
  struct Run {
    const Walker* walker;
    std::string fields;
    bool moving_ground;
  };
  std::vector<Run> runs = {
      {&walker(), R"("plant_at": "mean")", false},
      {&in_place_walker(), R"("plant_at": "mean", "output": "in_place")", true},
      {&in_place_walker(), R"("plant_at": "mean", "output": "root_motion")", true}};
  std::mt19937 rng(61);
  // The walker loops (root motion, 1.2 s) and its feet land at 0 s (left) and 0.6 s (right): each
  // written contact starts up to 0.15 s before its foot lands (the left's drawn before 0 s starts
  // past the seam and wraps) or after it, the left's ease-in window reaching back over the seam
  // and the right's ease-out over it, or the contact itself wrapping into the next loop (an end
  // drawn past 1.2 s). Ending before the source's own contact (0.03 s), a mean plant carried
  // behind the source through the swing stretched the knee as the source foot pushed off, up to
  // 1.19x the source's pops, until only a departure's part toward the hip was carried. Starting
  // while the source foot still swung, a plant held from the written start popped the knee as the
  // ease stopped the foot (10 of these 27 runs, up to 296 rad/s2 against 162.2, 1.82x), until it
  // was held from the source's landing.
  std::uniform_real_distribution<float> first_start(-0.15f, 0.12f), first_end(0.4f, 0.63f);
  std::uniform_real_distribution<float> second_start(0.45f, 0.8f), second_end(1.05f, 1.25f);
  std::uniform_real_distribution<float> blend(0.1f, 0.2f);
  for (int trial = 0; trial < 12; ++trial) {
    const float drawn = first_start(rng);
    const float a0 = drawn < 0.0f ? drawn + 1.2f : drawn, b0 = first_end(rng),
                a1 = second_start(rng), b1 = std::fmod(second_end(rng), 1.2f),
                blend_time = blend(rng);
    for (const char* mode : {"mean", "start"})
      runs.push_back({&walker(),
                      std::string(R"("plant_at": ")") + mode + R"(", "blend_time": )" +
                          std::to_string(blend_time) + R"(, "contacts": [{"foot": 0, "start": )" +
                          std::to_string(a0) + ", \"end\": " + std::to_string(b0) +
                          R"(}, {"foot": 1, "start": )" + std::to_string(a1) +
                          ", \"end\": " + std::to_string(b1) + "}]",
                      false});
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const Run& run = runs[i];
    const Skeleton& s = run.walker->skeleton;
    const std::string& fields = run.fields;
    INFO("run " << i << ": " << fields);
    const BakeResult src = bake_graph(
        test::compile_ok(graph_text("", R"("alpha": 0)"), s, run.walker->clips, ik_registry()),
        *run.walker);
    const CompiledGraphPtr g =
        test::compile_ok(graph_text("", fields), s, run.walker->clips, ik_registry());
    const BakeResult out = bake_graph(g, *run.walker);
    const std::vector<FootContact> contacts = planted_runs(out, g);
    REQUIRE(contacts.size() >= 2);
    Vec3 velocity = Vec3::Zero(), output_velocity = Vec3::Zero();
    if (run.moving_ground) {
      GraphInstance probe(g);
      Pose pose(s);
      probe.evaluate(FrameContext{}, pose);
      const int plant = g->find_node("plant");
      const auto& d = g->nodes()[plant].descriptor();
      velocity = std::get<Vec3>(probe.output_value(plant, d.find_output("ground_velocity")));
      output_velocity = std::get<Vec3>(probe.output_value(plant, d.find_output("output_velocity")));
    }
    // The walker loops in both kinds: pops are measured over the seam as well.
    const MotionMetrics before = metrics(s, src.clip, nullptr, contacts, velocity, true);
    const MotionMetrics after = metrics(s, out.clip, &src.clip, contacts, output_velocity, true);
    INFO("skate per contact, worst: "
         << max_contact_skate(after) << " m; pops " << after.peak_angular_acceleration << " ("
         << s.names[after.peak_acceleration_joint] << ", frame " << after.peak_acceleration_frame
         << "; source " << before.peak_angular_acceleration << ")");
    CHECK(max_contact_skate(after) <= 1e-3f);
    CHECK(after.max_penetration <= before.max_penetration + 1e-3f);
    CHECK(after.peak_angular_acceleration <= 1.1f * before.peak_angular_acceleration);
    // The last frame and the first are one moment of the loop: the same plant weight, so an ease
    // window over the seam wraps, and a contact over it is one, the foot held where it was (one
    // loop's travel on in a root-motion walker's last frame).
    const std::size_t last = out.clip.times.size() - 1;
    std::vector<Mat4> first_pose(static_cast<std::size_t>(s.joint_count())), last_pose = first_pose;
    model_at(s, out.clip, 0, first_pose);
    model_at(s, out.clip, last, last_pose);
    const Vec3 loop_travel = run.moving_ground ? Vec3(Vec3::Zero())
                                               : Vec3(test::position(last_pose[s.find("root")]) -
                                                      test::position(first_pose[s.find("root")]));
    for (int k = 0; k < 2; ++k) {
      const std::vector<float>& weight = trace(out, g, "weight_" + std::to_string(k + 1)).values;
      CHECK(weight[last] == Approx(weight[0]).margin(1e-5));
      if (weight[0] < 1.0f || run.moving_ground) continue;
      const int ankle = s.find(k == 0 ? "foot_l" : "foot_r");
      CHECK((test::position(last_pose[ankle]) - (test::position(first_pose[ankle]) + loop_travel))
                .norm() <= 1e-3f);
    }
    if (i != 0) continue;
    // Root motion, detected contacts on the clip's frames: each planted ankle stands at the
    // horizontal mean of the source's ankle over its contact.
    std::vector<Mat4> model(static_cast<std::size_t>(s.joint_count()));
    // The walker loops with root motion: a run ending on the last frame and one from frame 0 are
    // one contact, its frames past the seam (from frame 1) one loop's travel further.
    const int n = static_cast<int>(out.clip.times.size());
    model_at(s, src.clip, static_cast<std::size_t>(n - 1), model);
    Vec3 travel = test::position(model[s.find("root")]);
    model_at(s, src.clip, 0, model);
    travel -= test::position(model[s.find("root")]);
    std::vector<FootContact> held_contacts;
    for (const FootContact& c : contacts) {
      auto wrap =
          std::find_if(held_contacts.begin(), held_contacts.end(), [&](const FootContact& h) {
            return h.foot == c.foot &&
                   ((h.first == 0 && c.last == n - 1) || (h.last == n - 1 && c.first == 0));
          });
      if (wrap == held_contacts.end()) {
        held_contacts.push_back(c);
      } else if (c.first == 0) {
        wrap->last = c.last;
      } else {
        *wrap = FootContact{c.foot, c.first, wrap->last};
      }
    }
    for (const FootContact& c : held_contacts) {
      const int ankle = s.find(c.foot == 0 ? "foot_l" : "foot_r");
      Vec3 mean = Vec3::Zero();
      int count = 0;
      for (int f = c.first; f != (c.last >= c.first ? c.last + 1 : n + c.last + 1); ++f) {
        if (f == n) continue;
        model_at(s, src.clip, static_cast<std::size_t>(f % n), model);
        mean += test::position(model[ankle]) + (f >= n ? travel : Vec3(Vec3::Zero()));
        ++count;
      }
      mean /= static_cast<float>(count);
      model_at(s, out.clip, static_cast<std::size_t>(c.first), model);
      const Vec3 held = test::position(model[ankle]);
      INFO("foot " << c.foot << " held " << (held - mean).transpose() << " m off the mean");
      CHECK(Vec2(held.x() - mean.x(), held.z() - mean.z()).norm() <= 1e-3f);
    }
  }
}

}  // namespace ikg
