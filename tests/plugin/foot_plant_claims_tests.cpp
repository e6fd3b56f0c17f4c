// Issue 6's FootPlant and FootContacts claims that the other node tests leave open: the contact's
// mean as the planted position, a ground motion given in the graph or none, the sole turned to the
// ground normal, the plant weight easing in and out, FootContacts on detected contacts, and a
// contact over the seam of an in-place loop kept as one.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "ik_node_test_util.h"
#include "ikg/graph/baker.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/motion_metrics.h"
#include "ikg/runtime/sampling.h"
#include "support/test_support.h"

namespace ikg {
namespace {

using test::ik_registry;
using test::Walker;

// SampleClip -> FootPlant on both of the walker's feet -> OutputPose, with extra FootPlant fields
// and extra nodes before it.
std::string plant_graph(const std::string& fields, const std::string& nodes = "") {
  return R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"}, )" + nodes +
         R"("plant": {"type": "FootPlant", "pose": "@clip",
                      "feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}])" +
         (fields.empty() ? "" : ", " + fields) + R"(},
      "out": {"type": "OutputPose", "pose": "@plant"}}})";
}

BakeResult bake_at(const CompiledGraphPtr& g, const Walker& w, float fps = 30.0f) {
  return bake(g, w.clips[0], BakeOptions{.fps = fps});
}

const std::vector<float>& trace_of(const BakeResult& r, const CompiledGraphPtr& g,
                                   const std::string& node, const std::string& pin) {
  const int n = g->find_node(node);
  REQUIRE(n >= 0);
  const int o = g->nodes()[n].descriptor().find_output(pin);
  REQUIRE(o >= 0);
  for (const OutputTrace& t : r.traces)
    if (t.node == n && t.output == o) return t.values;
  FAIL("no trace of " << node << "." << pin);
  return r.traces.front().values;
}

Vec3 vec3_at(const std::vector<float>& values, std::size_t f) {
  return Vec3(values[3 * f], values[3 * f + 1], values[3 * f + 2]);
}

// Model space of frame f of a baked clip.
std::vector<Mat4> model_at(const Skeleton& s, const BakedClip& clip, std::size_t f) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> model(joints);
  local_to_model(s, std::span<const Transform>(clip.frames).subspan(f * joints, joints), model);
  return model;
}

// Runs of frames where a contact trace is set (a run over the seam is left as its two parts).
std::vector<FootContact> runs(const std::vector<float>& contact, int foot) {
  std::vector<FootContact> out;
  const int n = static_cast<int>(contact.size());
  for (int f = 0; f < n; ++f) {
    if (contact[static_cast<std::size_t>(f)] == 0.0f) continue;
    const int first = f;
    while (f + 1 < n && contact[static_cast<std::size_t>(f + 1)] != 0.0f) ++f;
    out.push_back({foot, first, f});
  }
  return out;
}

Vec2 horizontal(const Vec3& p) {
  return Vec2(p.x(), p.z());
}

float angle_between(const Quat& a, const Quat& b) {
  return static_cast<float>(a.angularDistance(b));
}

const char* const ankles[] = {"foot_l", "foot_r"};

}  // namespace

// plant_at mean: the foot is held at the mean of the source's contact point over the contact,
// not where the contact starts. The walker's planted feet slide by centimetres, so the two differ.
TEST_CASE("FootPlant: plant_at mean holds each foot at its contact's mean position",
          "[plugin][foot_plant]") {
  const Walker& w = test::walker();
  const Skeleton& s = w.skeleton;
  const BakeResult src =
      bake_at(test::compile_ok(plant_graph(R"("alpha": 0)"), s, w.clips, ik_registry()), w);
  float largest_difference = 0.0f;
  int contacts = 0;
  for (const char* mode : {"start", "mean"}) {
    INFO("plant_at " << mode);
    const CompiledGraphPtr g = test::compile_ok(
        plant_graph(std::string(R"("plant_at": ")") + mode + "\""), s, w.clips, ik_registry());
    const BakeResult out = bake_at(g, w);
    // The walker loops with root motion: a contact over the seam is one, its frames past the seam
    // (from frame 1: frame 0 is the last one a loop on) one loop's travel further.
    const int n = static_cast<int>(out.clip.times.size());
    const int root = s.find("root");
    const Vec2 travel = horizontal(test::position(model_at(s, src.clip, n - 1)[root]) -
                                   test::position(model_at(s, src.clip, 0)[root]));
    for (int k = 0; k < 2; ++k) {
      const int ankle = s.find(ankles[k]);
      std::vector<FootContact> contacts_k =
          runs(trace_of(out, g, "plant", "contact_" + std::to_string(k + 1)), k);
      if (contacts_k.size() >= 2 && contacts_k.front().first == 0 &&
          contacts_k.back().last == n - 1) {
        contacts_k.back().last = contacts_k.front().last;
        contacts_k.erase(contacts_k.begin());
      }
      for (const FootContact& c : contacts_k) {
        std::vector<int> frames;  // in the order walked, n + f for frames past the seam
        for (int f = c.first; f != (c.last >= c.first ? c.last + 1 : n + c.last + 1); ++f)
          if (f != n) frames.push_back(f);
        const auto at = [&](const BakedClip& clip, int f) {
          const Vec2 p = horizontal(test::position(model_at(s, clip, f % n)[ankle]));
          return f >= n ? Vec2(p + travel) : p;
        };
        Vec2 mean = Vec2::Zero();
        for (int f : frames) mean += at(src.clip, f);
        mean /= static_cast<float>(frames.size());
        const Vec2 start = at(src.clip, c.first);
        const Vec2 expected = std::string(mode) == "mean" ? mean : start;
        float worst = 0.0f;
        for (int f : frames) worst = std::max(worst, (at(out.clip, f) - expected).norm());
        if (c.last < c.first)
          worst = std::max(worst, (at(out.clip, 0) + travel - expected).norm());
        INFO("foot " << k << " frames " << c.first << ".." << c.last << ": held " << worst
                     << " m from the expected point; mean to start " << (mean - start).norm());
        CHECK(worst <= 1e-3f);
        largest_difference = std::max(largest_difference, (mean - start).norm());
        ++contacts;
      }
    }
  }
  CHECK(contacts >= 4);
  CHECK(largest_difference > 0.01f);  // the two settings are told apart by centimetres
}

// ground_motion: given takes the graph's velocity (its horizontal part) instead of the estimate,
// and the planted feet of an in-place output move at exactly it; none makes the ground frame
// the model space, so planted feet stand still there and root motion adds no travel.
TEST_CASE("FootPlant: ground_motion given or none replaces the estimated ground velocity",
          "[plugin][foot_plant]") {
  const Walker& w = test::in_place_walker();
  const Skeleton& s = w.skeleton;
  const Vec3 given(0.0f, 0.0f, -0.5f);  // the estimate is about -0.87 m/s along z
  struct Case {
    std::string fields;
    Vec3 velocity;  // expected ground_velocity
    bool root_motion;
  };
  for (const Case& c :
       {Case{R"("ground_motion": "given", "ground_velocity": [0, 0.3, -0.5])", given, false},
        Case{
            R"("ground_motion": "given", "ground_velocity": [0, 0, -0.5], "output": "root_motion")",
            given, true},
        Case{R"("ground_motion": "none")", Vec3::Zero(), false},
        Case{R"("ground_motion": "none", "output": "root_motion")", Vec3::Zero(), true}}) {
    INFO(c.fields);
    const CompiledGraphPtr g = test::compile_ok(plant_graph(c.fields), s, w.clips, ik_registry());
    const BakeResult out = bake_at(g, w);
    const std::vector<float>& ground = trace_of(out, g, "plant", "ground_velocity");
    const std::vector<float>& moving = trace_of(out, g, "plant", "output_velocity");
    CHECK(vec3_at(ground, 0) == c.velocity);
    CHECK(vec3_at(moving, 0) == (c.root_motion ? Vec3(Vec3::Zero()) : c.velocity));
    // The planted ankle, less the output's ground travel, stands still.
    const Vec3 v = vec3_at(moving, 0);
    int checked = 0;
    for (int k = 0; k < 2; ++k) {
      const int ankle = s.find(ankles[k]);
      for (const FootContact& run :
           runs(trace_of(out, g, "plant", "contact_" + std::to_string(k + 1)), k)) {
        const auto at = [&](int f) {
          return horizontal(test::position(model_at(s, out.clip, f)[ankle]) -
                            v * out.clip.times[static_cast<std::size_t>(f)]);
        };
        float worst = 0.0f;
        for (int f = run.first; f <= run.last; ++f)
          worst = std::max(worst, (at(f) - at(run.first)).norm());
        INFO("foot " << k << " frames " << run.first << ".." << run.last << ": moves " << worst
                     << " m in the output's ground frame");
        CHECK(worst <= 1e-3f);
        ++checked;
      }
    }
    CHECK(checked >= 2);
    // Root motion carries the ground's travel: none for ground_motion none.
    const int root = s.find("root");
    const std::size_t last = out.clip.times.size() - 1;
    const float travel = out.clip.frames[last * s.joint_count() + root].translation.z() -
                         out.clip.frames[static_cast<std::size_t>(root)].translation.z();
    CHECK(travel ==
          Approx(c.root_motion ? -c.velocity.z() * out.clip.times.back() : 0.0f).margin(1e-4));
  }
}

// The sole turns to the ground normal while planted (by the plant weight and align_weight): on a
// 5 degree slope the planted foot's model rotation is the source's turned by the arc from +Y to
// the normal; with align_weight 0 it keeps the source's.
TEST_CASE("FootPlant: a planted foot's sole is turned to the ground normal",
          "[plugin][foot_plant]") {
  const Walker& w = test::walker();
  const Skeleton& s = w.skeleton;
  const BakeResult src =
      bake_at(test::compile_ok(plant_graph(R"("alpha": 0)"), s, w.clips, ik_registry()), w);
  const float angle = 5.0f * 3.14159265f / 180.0f;
  const Vec3 normal(0.0f, std::cos(angle), -std::sin(angle));
  const Quat tilt = Quat::FromTwoVectors(Vec3::UnitY(), normal);
  for (const char* align : {"1", "0"}) {
    INFO("align_weight " << align);
    const CompiledGraphPtr g =
        test::compile_ok(plant_graph(R"("ground_normal": )" + test::vec_text(normal) +
                                     R"(, "align_weight": )" + align),
                         s, w.clips, ik_registry());
    const BakeResult out = bake_at(g, w);
    const bool turned = std::string(align) == "1";
    int checked = 0;
    for (int k = 0; k < 2; ++k) {
      const int ankle = s.find(ankles[k]);
      const std::string n = std::to_string(k + 1);
      const std::vector<float>& normals = trace_of(out, g, "plant", "normal_" + n);
      float worst = 0.0f, off_source = 0.0f;
      for (const FootContact& run : runs(trace_of(out, g, "plant", "contact_" + n), k))
        for (int f = run.first; f <= run.last; ++f) {
          const std::size_t frame = static_cast<std::size_t>(f);
          CHECK((vec3_at(normals, frame) - normal).norm() <= 1e-5f);
          const Quat source = Transform::from_matrix(model_at(s, src.clip, frame)[ankle]).rotation;
          const Quat baked = Transform::from_matrix(model_at(s, out.clip, frame)[ankle]).rotation;
          const Quat expected = turned ? Quat(tilt * source) : source;
          worst = std::max(worst, angle_between(baked, expected));
          off_source = std::max(off_source, angle_between(baked, source));
          ++checked;
        }
      INFO("foot " << k << ": " << worst << " rad from the expected sole, " << off_source
                   << " rad from the source's");
      CHECK(worst <= 2e-3f);
      if (turned) CHECK(off_source >= angle - 2e-3f);  // the expectation is not the source's
    }
    CHECK(checked > 10);
  }
}

// The plant weight eases from 0 at the start of the blend window to 1 where the contact starts,
// and back after it ends: monotonic, half way at the window's middle, and flat at both ends (a
// linear ramp would jerk the foot there). FootPlant and FootContacts give the same weight (the
// TwoBoneIK at alpha 0 only keeps FootContacts in the graph).
TEST_CASE("FootPlant and FootContacts: the plant weight eases in and out over blend_time",
          "[plugin][foot_plant]") {
  const Walker& w = test::walker();
  const float fps = 120.0f;
  const CompiledGraphPtr g = test::compile_ok(
      R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
          "contacts": {"type": "FootContacts", "foot": "foot_l", "blend_time": 0.1,
                       "contacts": [{"foot": 0, "start": 0.3, "end": 0.6}]},
          "keep": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l",
                   "target": "@contacts.planted", "alpha": 0},
          "plant": {"type": "FootPlant", "pose": "@keep",
                    "feet": [{"bone": "foot_l", "toe": "toe_l"}], "blend_time": 0.1,
                    "contacts": [{"foot": 0, "start": 0.3, "end": 0.6}]},
          "out": {"type": "OutputPose", "pose": "@plant"}}})",
      w.skeleton, w.clips, ik_registry());
  const BakeResult out = bake_at(g, w, fps);
  const std::vector<float>& plant = trace_of(out, g, "plant", "weight_1");
  const std::vector<float>& node = trace_of(out, g, "contacts", "weight");
  const std::vector<float>& contact = trace_of(out, g, "contacts", "contact");
  REQUIRE(plant.size() == out.clip.times.size());
  const float step = 1.0f / fps;
  float previous = -1.0f;
  for (std::size_t f = 0; f < out.clip.times.size(); ++f) {
    const float t = out.clip.times[f];
    INFO("t " << t << ": FootPlant " << plant[f] << ", FootContacts " << node[f]);
    CHECK(plant[f] == Approx(node[f]).margin(1e-6));
    CHECK(plant[f] >= 0.0f);
    CHECK(plant[f] <= 1.0f);
    if (t < 0.2f - 1e-4f || t > 0.7f + 1e-4f) CHECK(plant[f] == 0.0f);
    if (t > 0.3f + 1e-4f && t < 0.6f - 1e-4f) {
      CHECK(plant[f] == 1.0f);
      CHECK(contact[f] == 1.0f);
    }
    if (t > 0.2f + 1e-4f && t < 0.3f - 1e-4f) {  // easing in
      CHECK(plant[f] > 0.0f);
      CHECK(plant[f] < 1.0f);
      CHECK(contact[f] == 0.0f);
      CHECK(plant[f] >= previous);
    }
    if (t > 0.6f + 1e-4f && t < 0.7f - 1e-4f) {  // easing out
      CHECK(plant[f] > 0.0f);
      CHECK(plant[f] < 1.0f);
      CHECK(plant[f] <= previous);
    }
    if (std::abs(t - 0.25f) < 1e-4f || std::abs(t - 0.65f) < 1e-4f)
      CHECK(plant[f] == Approx(0.5f).margin(0.01f));
    // One step into either window: a linear ramp would be at 1/12; an ease is far below.
    if (std::abs(t - (0.2f + step)) < 1e-4f || std::abs(t - (0.7f - step)) < 1e-4f)
      CHECK(plant[f] < 0.02f);
    if (std::abs(t - (0.3f - step)) < 1e-4f || std::abs(t - (0.6f + step)) < 1e-4f)
      CHECK(plant[f] > 0.98f);
    previous = plant[f];
  }
}

// FootContacts on the contacts it detects (none written) gives, frame by frame, the state, weight
// and planted point FootPlant uses for the same foot with the same settings, on a root-motion
// clip and on an in-place one, where the planted point moves with the ground. (One foot each: the
// ground velocity of an in-place clip is estimated from the feet a node is given, so a
// FootContacts node, which has one, estimates it from that foot alone: on the in-place walker
// 0.68 m/s, against 0.87 m/s from both feet.)
TEST_CASE("FootContacts: detected contacts, weight and planted point agree with FootPlant's",
          "[plugin][foot_plant]") {
  for (const Walker* w : {&test::walker(), &test::in_place_walker()}) {
    const bool moving = w == &test::in_place_walker();
    INFO((moving ? "in place" : "root motion"));
    const CompiledGraphPtr g = test::compile_ok(
        R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
            "contacts": {"type": "FootContacts", "foot": "foot_l"},
            "leg": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l",
                    "target": "@contacts.planted", "alpha": 0},
            "plant": {"type": "FootPlant", "pose": "@leg", "feet": [{"bone": "foot_l", "toe": "toe_l"}]},
            "out": {"type": "OutputPose", "pose": "@plant"}}})",
        w->skeleton, w->clips, ik_registry());
    const BakeResult out = bake_at(g, *w);
    const std::vector<float>& contact = trace_of(out, g, "contacts", "contact");
    const std::vector<float>& weight = trace_of(out, g, "contacts", "weight");
    const std::vector<float>& planted = trace_of(out, g, "contacts", "planted");
    const std::vector<float>& velocity = trace_of(out, g, "contacts", "ground_velocity");
    CHECK(contact == trace_of(out, g, "plant", "contact_1"));
    CHECK(weight == trace_of(out, g, "plant", "weight_1"));
    CHECK(vec3_at(velocity, 0) == vec3_at(trace_of(out, g, "plant", "ground_velocity"), 0));
    CHECK((vec3_at(velocity, 0).norm() > 0.5f) == moving);
    const std::vector<float>& target = trace_of(out, g, "plant", "target_1");
    const Vec3 v = vec3_at(velocity, 0);
    const std::vector<FootContact> found = runs(contact, 0);
    REQUIRE_FALSE(found.empty());
    for (const FootContact& c : found)
      for (int f = c.first; f <= c.last; ++f) {
        const std::size_t frame = static_cast<std::size_t>(f);
        INFO("frame " << f);
        // FootPlant's target keeps the source's ankle height (the heel roll): compare across.
        CHECK((horizontal(vec3_at(planted, frame)) - horizontal(vec3_at(target, frame))).norm() <=
              1e-5f);
        // One point per contact, carried by the ground's motion.
        const Vec3 still = vec3_at(planted, frame) - v * out.clip.times[frame];
        const Vec3 first = vec3_at(planted, static_cast<std::size_t>(c.first)) -
                           v * out.clip.times[static_cast<std::size_t>(c.first)];
        CHECK((still - first).norm() <= 1e-5f);
      }
  }
}

// In a looping in-place clip the contact that runs over the end into frame 0 is one contact: the
// foot stays planted through the seam, and the baked clip still loops (its first and last frames
// are one pose), in both output modes.
TEST_CASE("FootPlant: a contact over the seam of an in-place loop is one, and the bake loops",
          "[plugin][foot_plant]") {
  const Walker& w = test::in_place_walker();
  const Skeleton& s = w.skeleton;
  for (const char* mode : {"in_place", "root_motion"}) {
    INFO(mode);
    const CompiledGraphPtr g = test::compile_ok(
        plant_graph(std::string(R"("output": ")") + mode + "\""), s, w.clips, ik_registry());
    const BakeResult out = bake_at(g, w);
    const std::size_t last = out.clip.times.size() - 1;
    int over_seam = 0;
    for (int k = 0; k < 2; ++k) {
      const std::vector<float>& c = trace_of(out, g, "plant", "contact_" + std::to_string(k + 1));
      if (c.front() == 1.0f && c.back() == 1.0f) {
        ++over_seam;
        const std::vector<float>& t = trace_of(out, g, "plant", "target_" + std::to_string(k + 1));
        // Model space gains the root's travel over the loop (none in place): the ground's
        // velocity less the output's, backwards.
        const Vec3 travel = (vec3_at(trace_of(out, g, "plant", "output_velocity"), 0) -
                             vec3_at(trace_of(out, g, "plant", "ground_velocity"), 0)) *
                            (out.clip.times[last] - out.clip.times[0]);
        // The same planted point on both sides of the seam, once the root's travel is undone.
        CHECK((vec3_at(t, last) - travel - vec3_at(t, 0)).norm() <= 1e-4f);
      }
    }
    CHECK(over_seam >= 1);
    // Relative to the root, every joint is where it was at frame 0.
    const std::vector<Mat4> a = model_at(s, out.clip, 0), b = model_at(s, out.clip, last);
    const int root = s.find("root");
    float worst = 0.0f;
    for (int j = 0; j < s.joint_count(); ++j) {
      const Mat4 da = a[root].inverse() * a[j], db = b[root].inverse() * b[j];
      worst = std::max(worst, (da - db).cwiseAbs().maxCoeff());
    }
    INFO("first and last frames differ by " << worst);
    CHECK(worst <= 1e-4f);
  }
}

}  // namespace ikg
