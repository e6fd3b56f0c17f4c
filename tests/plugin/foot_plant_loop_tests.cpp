// FootPlant on a looping clip with root motion (issue 6): the walker's poses repeat each cycle
// while its root travels, so a contact over the seam is one contact and the bake loops relative
// to the root.
#include <algorithm>
#include <string>
#include <vector>

#include "ik_node_test_util.h"
#include "ikg/graph/baker.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/sampling.h"
#include "support/test_support.h"

namespace ikg {
namespace {

const std::vector<float>& trace(const BakeResult& r, const CompiledGraphPtr& g,
                                const std::string& pin) {
  const int n = g->find_node("plant");
  REQUIRE(n >= 0);
  const int o = g->nodes()[n].descriptor().find_output(pin);
  REQUIRE(o >= 0);
  for (const OutputTrace& t : r.traces)
    if (t.node == n && t.output == o) return t.values;
  FAIL("no trace of plant." << pin);
  return r.traces.front().values;
}

std::vector<Mat4> model_of(const Skeleton& s, std::span<const Transform> frames, std::size_t f) {
  const std::size_t joints = static_cast<std::size_t>(s.joint_count());
  std::vector<Mat4> model(joints);
  local_to_model(s, frames.subspan(f * joints, joints), model);
  return model;
}

TEST_CASE("FootPlant: a root-motion loop keeps its seam contact whole and its bake loops",
          "[plugin][foot_plant]") {
  const test::Walker& w = test::walker();
  const Skeleton& s = w.skeleton;
  const CompiledGraphPtr g = test::compile_ok(
      R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
          "plant": {"type": "FootPlant", "pose": "@clip",
                    "feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}]},
          "out": {"type": "OutputPose", "pose": "@plant"}}})",
      s, w.clips, test::ik_registry());
  const BakeResult out = bake(g, w.clips[0], BakeOptions{.fps = 30.0f});
  const std::size_t last = out.clip.times.size() - 1;
  const int root = s.find("root");
  REQUIRE(root >= 0);

  // The source travels (root motion) but loops relative to its root: the premise.
  std::vector<Transform> first(s.rest), end(s.rest);
  SamplingCache cache;
  sample(w.clips[0], s, out.clip.times.front(), cache, first);
  sample(w.clips[0], s, out.clip.times.back(), cache, end);
  REQUIRE((first[root].translation - end[root].translation).norm() > 0.1f);

  // Relative to the root, every joint below it is where it was at frame 0: rotations within
  // 1e-4 rad, positions within 0.1 mm.
  const std::vector<Mat4> a = model_of(s, std::span<const Transform>(out.clip.frames), 0),
                          b = model_of(s, std::span<const Transform>(out.clip.frames), last);
  float angle = 0.0f, distance = 0.0f;
  for (int j = 0; j < s.joint_count(); ++j) {
    if (!s.is_ancestor(root, j)) continue;
    const Transform da = Transform::from_matrix(a[root].inverse() * a[j]);
    const Transform db = Transform::from_matrix(b[root].inverse() * b[j]);
    angle = std::max(angle, da.rotation.angularDistance(db.rotation));
    distance = std::max(distance, (da.translation - db.translation).norm());
  }
  INFO("baked first and last frames differ by " << angle << " rad, " << distance << " m");
  CHECK(angle <= 1e-4f);
  CHECK(distance <= 1e-4f);

  // The contact that wraps over the end is one contact: planted at both the last and the first
  // frame, at one point of the ground (model space moves back by the loop's travel at the seam).
  const Vec3 travel = b[root].col(3).head<3>() - a[root].col(3).head<3>();
  int over_seam = 0;
  for (int k = 1; k <= 2; ++k) {
    const std::vector<float>& c = trace(out, g, "contact_" + std::to_string(k));
    if (c.front() != 1.0f || c.back() != 1.0f) continue;
    ++over_seam;
    const std::vector<float>& t = trace(out, g, "target_" + std::to_string(k));
    const Vec3 at_first(t[0], t[1], t[2]);
    const Vec3 at_last(t[3 * last], t[3 * last + 1], t[3 * last + 2]);
    INFO("foot " << k << ": target " << (at_last - travel - at_first).norm() << " m off");
    CHECK((at_last - travel - at_first).norm() <= 1e-4f);
  }
  CHECK(over_seam >= 1);
}

}  // namespace
}  // namespace ikg
