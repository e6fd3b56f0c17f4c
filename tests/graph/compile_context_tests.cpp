// NodeCompileContext: paths in a graph resolve against the graph file's folder; param_given tells a
// parameter the file gives from one left at its default; incoming_clip bakes what reaches a node at
// the frames the graph will be baked at.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "graph_test_util.h"
#include "ikg/graph/baker.h"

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

// What the incoming probe was handed at its last compile (a copy: the clip lives in the graph).
std::optional<Clip> incoming;

// A node with a Pose input that asks, at compile, for the clip of what reaches it.
class IncomingProbe final : public Node {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "IncomingProbe",
        .category = "Test",
        .doc = "Test node: takes the incoming clip of its pose input",
        .inputs = {{.name = "pose", .type = PinType::pose, .doc = "in"}},
        .outputs = {{.name = "value", .type = PinType::float_, .doc = "out"}},
    };
    return d;
  }
  void compile(NodeCompileContext& ctx) override {
    out_ = ctx.output<PinType::float_>("value");
    const Clip* clip = ctx.incoming_clip("pose", "pose");
    incoming = clip ? std::optional<Clip>(*clip) : std::nullopt;
  }
  void evaluate(EvalContext&, NodeState*) const noexcept override {}

 private:
  Output<PinType::float_> out_;
};

const NodeRegistry& probe_registry() {
  static const NodeRegistry registry = [] {
    NodeRegistry r;
    register_core_nodes(r);
    REQUIRE(r.add<PathProbe>("tests").ok());
    REQUIRE(r.add<IncomingProbe>("tests").ok());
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

namespace {

// The probe reads a ModifyBone's pose: the clip, its root lifted and the left thigh turned.
const std::string incoming_graph = R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip", "clip": "Walk"},
    "lift": {"type": "ModifyBone", "pose": "@clip", "bone": "thigh_l",
             "rotation": [0.2588190, 0, 0, 0.9659258], "translation": [0, 0.1, 0]},
    "probe": {"type": "IncomingProbe", "pose": "@lift"},
    "out": {"type": "OutputPose", "pose": "@lift"}}})";

Result<CompiledGraphPtr> compile_at(const std::string& json, const Skeleton& skeleton,
                                    std::span<const Clip> clips, float fps) {
  Result<GraphFile> file = parse_graph(json, "g.json");
  REQUIRE(file.ok());
  CompileTarget target{&skeleton, clips};
  target.fps = fps;
  return compile(*file, target, probe_registry());
}

}  // namespace

TEST_CASE("incoming_clip bakes what reaches a node at the frames the graph will be baked at",
          "[graph]") {
  const Skeleton skeleton = legs_skeleton();
  const std::vector<Clip> clips{make_clip(skeleton, "Walk", 1.0f, 0.5f)};
  const int joints = skeleton.joint_count();
  for (const float fps : {0.0f, 7.0f, 120.0f}) {
    INFO("fps " << fps);
    incoming.reset();
    auto graph = compile_at(incoming_graph, skeleton, clips, fps);
    INFO((graph ? std::string() : graph.error().message));
    REQUIRE(graph.ok());
    REQUIRE(incoming.has_value());
    // Keyed at the bake's frames (0: the clip's key rate, as a bake), every joint, every path.
    BakeOptions options;
    options.fps = fps;
    const BakeResult baked = bake(*graph, clips[0], options);
    REQUIRE(incoming->timelines.size() == 1);
    CHECK(incoming->timelines[0] == baked.clip.times);
    CHECK(incoming->timelines[0] == frame_times(clips[0], fps > 0.0f ? fps : key_rate(clips[0])));
    REQUIRE(incoming->tracks.size() == static_cast<std::size_t>(3 * joints));
    // Its keys are the poses the node receives at those frames, bit for bit.
    const std::size_t frames = baked.clip.times.size();
    for (const Track& track : incoming->tracks) {
      REQUIRE(track.values.size() == frames * track.width());
      for (std::size_t f = 0; f < frames; ++f) {
        const Transform& x = baked.clip.frames[f * joints + track.joint];
        const float* v = track.path == TrackPath::translation ? x.translation.data()
                         : track.path == TrackPath::rotation  ? x.rotation.coeffs().data()
                                                              : x.scale.data();
        for (int k = 0; k < track.width(); ++k)
          REQUIRE(track.values[f * track.width() + k] == v[k]);
      }
    }
  }
}

TEST_CASE("incoming_clip refuses, in one line, a bake of more frames than a bake holds",
          "[graph]") {
  const Skeleton skeleton = legs_skeleton();
  std::vector<Clip> clips{make_clip(skeleton, "Walk", 1.0f, 0.5f)};
  clips[0].timelines = {{0.0f, 5e4f, 1e5f}};  // three keys over 28 hours
  clips[0].end = 1e5f;
  prepare(clips[0]);
  // At its key rate it is three frames; at 1000 fps, 1e8.
  REQUIRE(compile_at(incoming_graph, skeleton, clips, 0.0f).ok());
  incoming = Clip{};
  auto graph = compile_at(incoming_graph, skeleton, clips, 1000.0f);
  REQUIRE_FALSE(graph.ok());
  CHECK_FALSE(incoming.has_value());
  CHECK(
      graph.error().message ==
      "g.json: nodes.probe.pose: the pose reaching it cannot be baked over clip \"Walk\": 100000 s "
      "at 1000 fps is 1e+08 frames of " +
          std::to_string(skeleton.joint_count()) + " joints, more than a bake holds");
}
