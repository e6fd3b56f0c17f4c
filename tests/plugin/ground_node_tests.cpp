// The Ground node: its outputs on a plane and on a heightfield written by the test, compile errors
// named by parameter, and heightfield paths relative to the graph file.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "ikg/runtime/exr.h"
#include "plugin/ik_node_test_util.h"

namespace ikg {
namespace {

namespace fs = std::filesystem;
using test::compile_errors;
using test::compile_ok;
using test::ik_registry;
using test::vec_text;

// A graph where the Ground node "g" is live: its projection is the left foot's IK target.
std::string graph_json(const std::string& ground_fields) {
  return R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"},
      "g": {"type": "Ground")" +
         (ground_fields.empty() ? std::string() : ", " + ground_fields) + R"(},
      "ik": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "target": "@g.projected"},
      "out": {"type": "OutputPose", "pose": "@ik"}}})";
}

struct Outputs {
  float height = 0, above = 0;
  Vec3 normal, projected;
};

Outputs evaluate(const CompiledGraphPtr& graph) {
  GraphInstance instance(graph);
  instance.evaluate(FrameContext{});
  const int g = graph->find_node("g");
  REQUIRE(g >= 0);
  REQUIRE(graph->nodes()[g].live());
  return {std::get<float>(instance.output_value(g, 0)),
          std::get<float>(instance.output_value(g, 3)), std::get<Vec3>(instance.output_value(g, 1)),
          std::get<Vec3>(instance.output_value(g, 2))};
}

// 5 x 4 texels of 0.25 m from (-0.5, 0) with a ramp along z: height = 0.1 * row, scaled by 2.
Heightfield ramp_field() {
  Heightfield f;
  f.width = 5;
  f.height = 4;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 5; ++c) f.heights.push_back(0.1f * r);
  f.origin = Vec2(-0.5f, 0.0f);
  f.size = Vec2(1.0f, 0.75f);
  f.scale = 2.0f;
  f.offset = 0.05f;
  return f;
}

struct Fixture {
  Skeleton skeleton = test::legs_skeleton();
  std::vector<Clip> clips{test::make_clip(skeleton, "Walk", 1.0f, 0.5f)};
};

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("Ground on a tilted plane: height, normal, projection, height above",
          "[plugin][ground_node]") {
  Fixture f;
  const Vec3 normal(0.1f, 1.0f, -0.2f);
  const Vec3 point(0.3f, 0.9f, 0.4f);
  const Outputs o =
      evaluate(compile_ok(graph_json(R"("height": 0.2, "normal": )" + vec_text(normal) +
                                     R"(, "point": )" + vec_text(point)),
                          f.skeleton, f.clips, ik_registry()));
  const Vec3 n = normal.normalized();
  // The projection lies on the plane, straight below the point.
  CHECK(n.dot(o.projected) == Approx(0.2f).margin(1e-6));
  CHECK(o.projected.x() == point.x());
  CHECK(o.projected.z() == point.z());
  CHECK(o.height == o.projected.y());
  CHECK(o.above == Approx(point.y() - o.height).margin(1e-6));
  CHECK((o.normal - n).norm() < 1e-6f);

  // Defaults: the flat ground y = 0.
  const Outputs flat = evaluate(
      compile_ok(graph_json(R"("point": [1, 0.5, 2])"), f.skeleton, f.clips, ik_registry()));
  CHECK(flat.height == 0.0f);
  CHECK(flat.above == 0.5f);
  CHECK(flat.normal == Vec3::UnitY());
}

TEST_CASE("Ground on a heightfield file, relative to the graph file, with placement overrides",
          "[plugin][ground_node]") {
  Fixture f;
  test::TempDir dir("ikg-ground-node");
  fs::create_directories(dir / "graphs" / "terrain");
  REQUIRE(write_heightfield(dir / "graphs" / "terrain" / "ramp.exr", ramp_field()).ok());
  auto compile_at = [&](const std::string& fields) {
    test::write_file(dir / "graphs" / "g.json", graph_json(fields));
    auto graph =
        compile_file(dir / "graphs" / "g.json", CompileTarget{&f.skeleton, f.clips}, ik_registry());
    INFO((graph ? std::string() : graph.error().message));
    REQUIRE(graph.ok());
    return *graph;
  };

  // z = 0.375: halfway between rows 1 and 2 -> texel value 0.15 -> 2 * 0.15 + 0.05 = 0.35.
  const std::string field = R"("ground": "heightfield", "heightfield": "terrain/ramp.exr")";
  const Outputs o = evaluate(compile_at(field + R"(, "point": [0.1, 1.0, 0.375])"));
  CHECK(o.height == Approx(0.35f).margin(1e-6));
  CHECK(o.above == Approx(0.65f).margin(1e-6));
  CHECK((o.projected - Vec3(0.1f, 0.35f, 0.375f)).norm() < 1e-6f);
  // Slope along z: 2 * 0.1 per 0.25 m = 0.8.
  CHECK((o.normal - Vec3(0, 1, -0.8f).normalized()).norm() < 1e-6f);

  // Overrides replace the file's placement: 0.5 m texels along z, no scale, no offset.
  const Outputs moved = evaluate(compile_at(
      field +
      R"(, "size_z": 1.5, "height_scale": 1, "height_offset": 0, "origin_x": 5, "point": [0.1, 1.0, 0.75])"));
  CHECK(moved.height == Approx(0.15f).margin(1e-6));
  CHECK((moved.normal - Vec3(0, 1, -0.2f).normalized()).norm() < 1e-6f);
}

TEST_CASE("Ground compile errors name the parameter", "[plugin][ground_node]") {
  Fixture f;
  test::TempDir dir("ikg-ground-node");
  REQUIRE(write_heightfield(dir / "ramp.exr", ramp_field()).ok());
  const std::string ramp = R"("heightfield": ")" + (dir / "ramp.exr").generic_string() + "\"";
  auto single = [&](const std::string& fields, const std::string& where, const std::string& what) {
    const auto lines =
        compile_errors(graph_json(fields), f.skeleton, f.clips, ik_registry(), "terrain.json");
    CAPTURE(lines);
    REQUIRE(lines.size() == 1);
    CHECK(lines[0].rfind("terrain.json: nodes.g." + where + ": ", 0) == 0);
    CHECK(contains(lines[0], what));
  };
  single(R"("normal": [1, 0, 0])", "normal", "must point up");
  single(R"("normal": [0, 0, 0])", "normal", "no direction");
  single(R"("ground": "heightfield")", "heightfield", "name the .exr file");
  single(R"("ground": "heightfield", "heightfield": "no/such.exr")", "heightfield",
         "no/such.exr: no such file");
  single(R"("heightfield": "t.exr")", "heightfield", "set \"ground\": \"heightfield\"");
  single(R"("size_x": 2)", "size_x", "only for \"ground\": \"heightfield\"");
  single(R"("ground": "heightfield", "height": 1, )" + ramp, "height",
         "only for \"ground\": \"plane\"");
  single(R"("ground": "heightfield", "normal": [0, 1, 0], )" + ramp, "normal",
         "only for \"ground\": \"plane\"");
  single(R"("ground": "hills")", "ground", "hills");
  single(R"("ground": "heightfield", "heightfield": "t.exr", "size_z": 0)", "size_z", "");

  // A file that is not a heightfield: the message names the parameter and the file.
  test::write_file(dir / "t.exr", "not an exr");
  const std::string path = (dir / "t.exr").generic_string();
  single(R"("ground": "heightfield", "heightfield": ")" + path + "\"", "heightfield",
         path + ": cannot read");
}

}  // namespace ikg
