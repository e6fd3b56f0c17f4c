// NodeCompileContext: paths in a graph resolve against the graph file's folder; param_given tells a
// parameter the file gives from one left at its default.
#include <filesystem>
#include <string>

#include "graph_test_util.h"

using namespace ikg;
using namespace ikg::test;

namespace {

namespace fs = std::filesystem;

// What the probe saw at its last compile.
struct Seen {
  fs::path resolved;
  bool given = false;
};
Seen seen;

// A node with a String path parameter: records what compile made of it.
class PathProbe final : public Node {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "PathProbe",
        .category = "Test",
        .doc = "Test node: resolves its path parameter",
        .inputs = {{.name = "v",
                    .type = PinType::vec3,
                    .default_value = Vec3(Vec3::Zero()),
                    .doc = "in"}},
        .outputs = {{.name = "value", .type = PinType::vec3, .doc = "out"}},
        .params = {{.name = "path",
                    .type = PinType::string,
                    .default_value = std::string("default.exr"),
                    .doc = "a file"}},
    };
    return d;
  }
  void compile(NodeCompileContext& ctx) override {
    seen.resolved = ctx.resolve(ctx.param<PinType::string>("path"));
    seen.given = ctx.param_given("path");
    out_ = ctx.output<PinType::vec3>("value");
  }
  void evaluate(EvalContext&, NodeState*) const noexcept override {}

 private:
  Output<PinType::vec3> out_;
};

const NodeRegistry& probe_registry() {
  static const NodeRegistry registry = [] {
    NodeRegistry r;
    register_core_nodes(r);
    REQUIRE(r.add<PathProbe>("tests").ok());
    return r;
  }();
  return registry;
}

std::string graph_with(const std::string& probe_fields) {
  return R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": "Walk"},
      "p": {"type": "PathProbe")" +
         probe_fields + R"(}, "out": {"type": "OutputPose", "pose": "@clip"}}})";
}

}  // namespace

TEST_CASE("a graph file's relative paths resolve against its folder", "[graph]") {
  const Skeleton skeleton = legs_skeleton();
  const std::vector<Clip> clips{make_clip(skeleton, "Walk", 1.0f, 0.5f)};
  TempDir dir("ikg-resolve");
  fs::create_directories(dir / "graphs");
  write_file(dir / "graphs" / "g.json", graph_with(R"(, "path": "../terrain/t.exr")"));
  seen = {};
  auto graph =
      compile_file(dir / "graphs" / "g.json", CompileTarget{&skeleton, clips}, probe_registry());
  INFO((graph ? std::string() : graph.error().message));
  REQUIRE(graph.ok());
  CHECK(seen.resolved == dir / "graphs" / "../terrain/t.exr");
  CHECK(seen.given);

  // Absolute paths are kept as written.
  const fs::path absolute = dir / "elsewhere.exr";
  write_file(dir / "graphs" / "abs.json",
             graph_with(R"(, "path": ")" + absolute.generic_string() + "\""));
  REQUIRE(
      compile_file(dir / "graphs" / "abs.json", CompileTarget{&skeleton, clips}, probe_registry())
          .ok());
  CHECK(seen.resolved == absolute);
}

TEST_CASE("an in-memory graph resolves against the current folder, and defaults are not given",
          "[graph]") {
  const Skeleton skeleton = legs_skeleton();
  const std::vector<Clip> clips{make_clip(skeleton, "Walk", 1.0f, 0.5f)};
  seen = {};
  compile_ok(graph_with(R"(, "path": "sub/t.exr")"), skeleton, clips, probe_registry());
  CHECK(seen.resolved == fs::path("sub/t.exr"));
  CHECK(seen.given);
  compile_ok(graph_with(""), skeleton, clips, probe_registry());
  CHECK(seen.resolved == fs::path("default.exr"));
  CHECK_FALSE(seen.given);
}
