// Issue 6's claims about `ikgraph bake`'s outputs that the other CLI tests leave open: the report
// states the ground speed it estimated for an in-place clip, and `--exr` holds the baked clip.
#include <catch2/catch.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "ikg/runtime/runtime.h"
#include "support/test_support.h"
#include "support/walker_inputs.h"

namespace fs = std::filesystem;
using ikg::test::run_ikgraph;

namespace {

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

const std::string samples_graphs = std::string(IKG_SOURCE_DIR) + "/samples/graphs/";

std::string speed_text(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3f m/s", v);
  return buffer;
}

}  // namespace

TEST_CASE("bake --report states the ground speed estimated for an in-place clip",
          "[tools][cli][bake][quality]") {
  ikg::test::TempDir dir;
  const fs::path& input = ikg::test::in_place_walker_file();
  // The walker walks at about 1 m/s; held in place its stance feet slide back at that speed, less
  // the slide designed into them.
  ikg::test::write_file(dir / "root_motion.json", R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "plant": {"type": "FootPlant", "pose": "@clip", "output": "root_motion",
                "feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}]},
      "out": {"type": "OutputPose", "pose": "@plant"}}})");
  struct Case {
    std::string graph, tag;
    bool root_motion, by_node;
  };
  double node_speed = 0.0;
  for (const Case& c : {Case{samples_graphs + "walker_foot_plant.json", "in_place", false, true},
                        Case{(dir / "root_motion.json").string(), "root_motion", true, true},
                        Case{samples_graphs + "identity.json", "identity", false, false}}) {
    INFO(c.tag);
    const auto r = run_ikgraph("bake " + quoted(fs::path(c.graph)) + " --input " + quoted(input) +
                               " --output " + quoted(dir / ("baked_" + c.tag + ".glb")) +
                               " --report " + quoted(dir / ("report_" + c.tag + ".json")));
    INFO(r.out << r.err);
    REQUIRE(r.exit_code == 0);
    const auto q = nlohmann::json::parse(
        ikg::test::read_file(dir / ("report_" + c.tag + ".json")))["clips"][0]["quality"];
    const double source = q["ground_velocity"]["source_speed"].get<double>();
    const double baked = q["ground_velocity"]["baked_speed"].get<double>();
    CHECK(source > 0.7);
    CHECK(source < 1.1);
    CHECK(q["ground_velocity"]["source"][2].get<double>() < 0.0);  // backwards: the walk is +Z
    // Root motion turns the ground's motion into the root's travel: the output stands on still
    // ground. In place, the output keeps it; an identity bake too, estimated on each clip.
    CHECK(baked == Approx(c.root_motion ? 0.0 : source).margin(1e-6));
    CHECK(q["velocity_from"].get<std::string>().find(c.by_node ? "FootPlant" : "estimated") == 0);
    // The table printed on stdout states the same speeds.
    CHECK(r.out.find("ground speed " + speed_text(source) + " source, " + speed_text(baked) +
                     " baked") != std::string::npos);
    if (c.by_node) {
      if (node_speed == 0.0) node_speed = source;
      CHECK(source == node_speed);  // one estimate, whatever the output mode
    }
  }
}

TEST_CASE("bake --exr holds the baked clip's skinning matrices, not the source's",
          "[tools][cli][bake][exr]") {
  ikg::test::TempDir dir;
  const auto r = run_ikgraph("bake " + quoted(fs::path(samples_graphs + "walker_foot_plant.json")) +
                             " --input " + quoted(ikg::test::sample_character()) + " --output " +
                             quoted(dir / "planted.glb") + " --exr " + quoted(dir / "planted.exr"));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const auto texture = ikg::read_animation_texture(dir / "planted.exr");
  INFO((texture.ok() ? std::string() : texture.error().message));
  REQUIRE(texture.ok());
  auto doc = ikg::load_gltf(dir / "planted.glb");
  REQUIRE(doc.ok());
  const ikg::Skeleton& s = doc->skeletons[0];
  CHECK(texture->layout_version == 1);
  CHECK(texture->joint_names == s.names);
  CHECK(texture->clip == "Walk_ik");
  CHECK(texture->fps == Approx(30.0f));
  REQUIRE(texture->frame_count() == 37);
  const int joints = s.joint_count();
  float baked_error = 0.0f, source_difference = 0.0f;
  for (const char* name : {"Walk_ik", "Walk"}) {
    const ikg::Clip clip = ikg::bind(doc->clips[doc->find_clip(name).value()], s);
    ikg::SamplingCache cache;
    std::vector<ikg::Transform> pose(s.rest);
    std::vector<ikg::Mat4> model(static_cast<std::size_t>(joints));
    for (int f = 0; f < texture->frame_count(); ++f) {
      ikg::sample(clip, s, texture->times[static_cast<std::size_t>(f)], cache, pose);
      ikg::local_to_model(s, pose, model);
      for (int j = 0; j < joints; ++j) {
        const ikg::Mat4 expected =
            model[static_cast<std::size_t>(j)] * s.inverse_bind[static_cast<std::size_t>(j)];
        const float d = (texture->matrix(f, j) - expected.topRows<3>()).cwiseAbs().maxCoeff();
        float& worst = std::string(name) == "Walk_ik" ? baked_error : source_difference;
        worst = std::max(worst, d);
      }
    }
  }
  INFO("texture vs the baked clip " << baked_error << ", vs the source " << source_difference);
  CHECK(baked_error <= 1e-5f);
  CHECK(source_difference > 0.01f);  // the planted feet moved by centimetres
}
