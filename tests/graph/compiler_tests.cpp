// Compile errors: each class reported as one line naming file, node id and pin; all in one run.
#include <algorithm>

#include "graph_test_util.h"

using namespace ikg;
using namespace ikg::test;

namespace {

// A chain node the way IK plugins will write one: root and tip bones, validated at compile.
class ChainProbe final : public SkeletalControl {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "ChainProbe",
        .category = "Test",
        .doc = "Test node: a root-to-tip chain that must be valid",
        .inputs = input_pins({}),
        .outputs = output_pins({}),
        .params = {{.name = "root", .type = PinType::bone, .doc = "chain root"},
                   {.name = "tip", .type = PinType::bone, .doc = "chain tip, below root"}},
    };
    return d;
  }

 protected:
  void compile_control(NodeCompileContext& ctx) override {
    root_ = ctx.param<PinType::bone>("root");
    tip_ = ctx.param<PinType::bone>("tip");
    ctx.check_ancestor("root", root_, "tip", tip_);
  }
  void solve(EvalContext&, PoseEdit&, NodeState*) const noexcept override {}

 private:
  int root_ = -1, tip_ = -1;
};

// A node with an Int parameter of any value, as a plugin may declare one.
class IntProbe final : public Node {
 public:
  static const NodeDescriptor& descriptor() {
    static const NodeDescriptor d{
        .type = "IntProbe",
        .category = "Test",
        .doc = "Test node: an Int parameter without a range",
        .params = {{.name = "count",
                    .type = PinType::int_,
                    .default_value = std::int32_t{0},
                    .doc = "any Int"}},
    };
    return d;
  }
  void compile(NodeCompileContext& ctx) override { count_ = ctx.param<PinType::int_>("count"); }
  void evaluate(EvalContext&, NodeState*) const noexcept override {}

 private:
  std::int32_t count_ = 0;
};

const NodeRegistry& test_registry() {
  static const NodeRegistry registry = [] {
    NodeRegistry r;
    register_core_nodes(r);
    REQUIRE(r.add<ChainProbe>("tests").ok());
    REQUIRE(r.add<IntProbe>("tests").ok());
    return r;
  }();
  return registry;
}

struct Fixture {
  Skeleton skeleton = legs_skeleton();
  std::vector<Clip> clips{make_clip(skeleton, "Walk", 1.0f, 0.5f)};

  std::vector<std::string> errors(const std::string& nodes) {
    return compile_errors(R"({"ikgraph": 1, "nodes": {)" + nodes + "}}", skeleton, clips,
                          test_registry());
  }
  // The single error of a graph, which must start with `where`.
  std::string single(const std::string& nodes, const std::string& where) {
    const auto lines = errors(nodes);
    CAPTURE(lines);
    REQUIRE(lines.size() == 1);
    CHECK(lines[0].rfind(where, 0) == 0);
    return lines[0];
  }
};

const std::string clip_and_out =
    R"("clip": {"type": "SampleClip", "clip": "Walk"}, "out": {"type": "OutputPose", "pose": "@clip"})";

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("a valid graph compiles", "[graph]") {
  Fixture f;
  auto graph =
      compile_ok(R"({"ikgraph": 1, "nodes": {)" + clip_and_out + "}}", f.skeleton, f.clips);
  CHECK(graph->schedule().size() == 2);
  CHECK(graph->nodes()[graph->output_node()].id == "out");
}

TEST_CASE("compile error: unknown node type", "[graph]") {
  Fixture f;
  const auto e =
      f.single(clip_and_out + R"(, "x": {"type": "SampleClp"})", "walk_plant.json: nodes.x.type: ");
  CHECK(contains(e, "unknown node type \"SampleClp\""));
  CHECK(contains(e, "nearest: SampleClip"));
}

TEST_CASE("compile error: unknown pin or parameter", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk", "speed": 2},
                             "out": {"type": "OutputPose", "pose": "@clip"})",
                          "walk_plant.json: nodes.clip.speed: ");
  CHECK(contains(e, "unknown pin or parameter \"speed\""));
  CHECK(contains(e, "play_rate"));  // lists what the node has
}

TEST_CASE("compile error: value of the wrong type", "[graph]") {
  Fixture f;
  const auto lines =
      f.errors(clip_and_out + R"(, "v": {"type": "Vec3Add", "a": [1, 2], "b": "up"})");
  CAPTURE(lines);
  REQUIRE(lines.size() == 2);
  CHECK(lines[0] == "walk_plant.json: nodes.v.a: expected a Vec3 [x, y, z], got [1,2]");
  CHECK(lines[1] == "walk_plant.json: nodes.v.b: expected a Vec3 [x, y, z], got \"up\"");
  f.single(clip_and_out + R"(, "q": {"type": "ConstQuat", "value": [0, 0, 0, 0]})",
           "walk_plant.json: nodes.q.value: expected a Quat of non-zero length");
  f.single(clip_and_out + R"(, "t": {"type": "ConstTransform", "value": {"rotate": [0, 0, 0, 1]}})",
           "walk_plant.json: nodes.t.value: expected a Transform");
}

TEST_CASE("compile error: value out of range", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "mod": {"type": "ModifyBone", "pose": "@clip", "bone": "shin_l", "alpha": 1.5},
                             "out": {"type": "OutputPose", "pose": "@mod"})",
                          "walk_plant.json: nodes.mod.alpha: ");
  CHECK(contains(e, "1.5 is out of range [0, 1]"));
}

TEST_CASE("compile error: a number beyond float range names the number's element", "[graph]") {
  // 1e39 is a finite double but an infinite float: it read as "expected a finite Float" of a
  // finite number, and a Vec3's bad component was not named.
  Fixture f;
  const std::string beyond = " is out of float range";
  CHECK(contains(f.single(clip_and_out + R"(, "c": {"type": "ConstFloat", "value": 1e39})",
                          "walk_plant.json: nodes.c.value: "),
                 "1e+39" + beyond));
  CHECK(contains(f.single(clip_and_out + R"(, "c": {"type": "ConstFloat", "value": -4e38})",
                          "walk_plant.json: nodes.c.value: "),
                 "-4e+38" + beyond));
  CHECK(contains(f.single(clip_and_out + R"(, "v": {"type": "Vec3Add", "a": [0, 1e39, 0]})",
                          "walk_plant.json: nodes.v.a[1]: "),
                 beyond));
  CHECK(
      contains(f.single(clip_and_out + R"(, "q": {"type": "ConstQuat", "value": [0, 0, 0, 1e300]})",
                        "walk_plant.json: nodes.q.value[3]: "),
               beyond));
  CHECK(contains(f.single(clip_and_out + R"(, "t": {"type": "ConstTransform",
                                                  "value": {"scale": [1, 1, 1e39]}})",
                          "walk_plant.json: nodes.t.value.scale[2]: "),
                 beyond));
  // The largest floats themselves are values.
  compile_ok(R"({"ikgraph": 1, "nodes": {)" + clip_and_out +
                 R"(, "c": {"type": "ConstFloat", "value": -3.4e38},
                      "v": {"type": "ConstVec3", "value": [3.4e38, 0, 1e-50]}}})",
             f.skeleton, f.clips, test_registry());
}

TEST_CASE("compile error: an Int beyond 32 bits, however the JSON holds it", "[graph]") {
  // 18446744073709551615 is an unsigned in the JSON; read as a long long it wrapped to -1, which
  // a parameter without a range took.
  Fixture f;
  for (const char* count :
       {"18446744073709551615", "9223372036854775808", "4294967295", "2147483648", "-2147483649"}) {
    INFO(count);
    CHECK(contains(f.single(clip_and_out + R"(, "p": {"type": "IntProbe", "count": )" + count + "}",
                            "walk_plant.json: nodes.p.count: "),
                   std::string(count) + " is out of range"));
  }
  compile_ok(R"({"ikgraph": 1, "nodes": {)" + clip_and_out +
                 R"(, "p": {"type": "IntProbe", "count": -2147483648},
                      "q": {"type": "IntProbe", "count": 2147483647}}})",
             f.skeleton, f.clips, test_registry());
}

TEST_CASE("compile error: enum value not among its values", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "mod": {"type": "ModifyBone", "pose": "@clip", "bone": "shin_l", "rotation_mode": "set"},
                             "out": {"type": "OutputPose", "pose": "@mod"})",
                          "walk_plant.json: nodes.mod.rotation_mode: ");
  CHECK(contains(e, "\"set\" is not one of: ignore, add, replace"));
}

TEST_CASE("compile error: missing required input", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "out": {"type": "OutputPose"})",
                          "walk_plant.json: nodes.out.pose: ");
  CHECK(contains(e, "missing required input (Pose"));
}

TEST_CASE("compile error: missing required parameter", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                  "mod": {"type": "ModifyBone", "pose": "@clip"},
                  "out": {"type": "OutputPose", "pose": "@mod"})",
                          "walk_plant.json: nodes.mod.bone: ");
  CHECK(contains(e, "missing required parameter (Bone"));
}

TEST_CASE("compile error: link to an unknown node", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "out": {"type": "OutputPose", "pose": "@clp"})",
                          "walk_plant.json: nodes.out.pose: ");
  CHECK(contains(e, "link @clp: no node \"clp\" (nearest: clip"));
}

TEST_CASE("compile error: link to an unknown pin", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "out": {"type": "OutputPose", "pose": "@clip.pos"})",
                          "walk_plant.json: nodes.out.pose: ");
  CHECK(contains(e, "has no output \"pos\" (outputs: pose, time)"));
}

TEST_CASE("compile error: link type mismatch", "[graph]") {
  Fixture f;
  const auto e = f.single(clip_and_out + R"(, "v": {"type": "Vec3Add", "a": "@clip.time"})",
                          "walk_plant.json: nodes.v.a: ");
  CHECK(contains(e, "link @clip.time is a Float, input \"a\" takes a Vec3"));
}

TEST_CASE("compile error: a parameter cannot be linked", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("t": {"type": "ConstFloat", "value": 2},
                             "clip": {"type": "SampleClip", "clip": "Walk", "play_rate": "@t"},
                             "out": {"type": "OutputPose", "pose": "@clip"})",
                          "walk_plant.json: nodes.clip.play_rate: ");
  CHECK(contains(e, "cannot be linked"));
}

TEST_CASE("compile error: a cycle names its nodes", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "a": {"type": "Blend", "a": "@clip", "b": "@c"},
                             "b": {"type": "Blend", "a": "@a", "b": "@clip"},
                             "c": {"type": "Blend", "a": "@b", "b": "@clip"},
                             "out": {"type": "OutputPose", "pose": "@c"})",
                          "walk_plant.json: nodes.a.b: ");
  CHECK(contains(e, "cycle: a -> b -> c -> a"));
}

TEST_CASE("compile error: a node linked to itself is a cycle", "[graph]") {
  Fixture f;
  const auto e = f.single(clip_and_out + R"(, "v": {"type": "Vec3Add", "a": "@v"})",
                          "walk_plant.json: nodes.v.a: ");
  CHECK(contains(e, "cycle: v -> v"));
}

TEST_CASE("compile error: not exactly one OutputPose", "[graph]") {
  Fixture f;
  SECTION("none") {
    const auto e =
        f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"})", "walk_plant.json: nodes: ");
    CHECK(contains(e, "no OutputPose node"));
  }
  SECTION("two") {
    const auto e = f.single(clip_and_out + R"(, "out2": {"type": "OutputPose", "pose": "@clip"})",
                            "walk_plant.json: nodes.out2: ");
    CHECK(contains(e, "a second OutputPose (the first is \"out\""));
  }
}

TEST_CASE("compile error: bone missing, with the nearest names", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "ik": {"type": "ModifyBone", "pose": "@clip", "bone": "foot_left"},
                             "out": {"type": "OutputPose", "pose": "@ik"})",
                          "walk_plant.json: nodes.ik.bone: ");
  CHECK(e ==
        "walk_plant.json: nodes.ik.bone: bone \"foot_left\" not in skeleton \"Armature\" "
        "(nearest: foot_l, foot_r, root, ...)");
}

TEST_CASE("compile error: a required bone given as an empty name", "[graph]") {
  // "" binds to "no bone"; TwoBoneIK's tip "" compiled and then asserted in its first frame.
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "ik": {"type": "ChainProbe", "pose": "@clip", "root": "thigh_r", "tip": ""},
                             "out": {"type": "OutputPose", "pose": "@ik"})",
                          "walk_plant.json: nodes.ik.tip: ");
  CHECK(contains(e, "empty bone name"));
}

TEST_CASE("compile error: bone chain invalid for its node", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Walk"},
                             "ik": {"type": "ChainProbe", "pose": "@clip", "root": "thigh_r", "tip": "foot_l"},
                             "out": {"type": "OutputPose", "pose": "@ik"})",
                          "walk_plant.json: nodes.ik.tip: ");
  CHECK(contains(e, "bone \"foot_l\" is not below root \"thigh_r\""));
}

TEST_CASE("compile error: clip not found", "[graph]") {
  Fixture f;
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": "Wlak"},
                             "out": {"type": "OutputPose", "pose": "@clip"})",
                          "walk_plant.json: nodes.clip.clip: ");
  CHECK(contains(e, "clip \"Wlak\" not found (nearest: Walk"));
}

TEST_CASE("a clip is found by index too", "[graph]") {
  Fixture f;
  compile_ok(R"({"ikgraph": 1, "nodes": {"clip": {"type": "SampleClip", "clip": 0},
                "out": {"type": "OutputPose", "pose": "@clip"}}})",
             f.skeleton, f.clips);
  const auto e = f.single(R"("clip": {"type": "SampleClip", "clip": 3},
                             "out": {"type": "OutputPose", "pose": "@clip"})",
                          "walk_plant.json: nodes.clip.clip: ");
  CHECK(contains(e, "or an index 0..0"));
}

TEST_CASE("all errors are reported in one run, in file order", "[graph]") {
  Fixture f;
  const auto lines = f.errors(R"(
      "clip": {"type": "SampleClip", "clip": "Walk", "loop": "yes"},
      "bad": {"type": "NoSuchNode"},
      "ik": {"type": "ChainProbe", "pose": "@clip", "root": "pelvis", "tip": "foot_left"},
      "chain": {"type": "ChainProbe", "pose": "@ik", "root": "foot_l", "tip": "pelvis"},
      "v": {"type": "Vec3Add", "a": "@clip", "c": 1},
      "out": {"type": "OutputPose", "pose": "@chain"},
      "out2": {"type": "OutputPose", "pose": "@nowhere"})");
  CAPTURE(lines);
  REQUIRE(lines.size() == 8);
  CHECK(lines[0].rfind("walk_plant.json: nodes.clip.loop: expected a Bool", 0) == 0);
  CHECK(lines[1].rfind("walk_plant.json: nodes.bad.type: unknown node type", 0) == 0);
  CHECK(lines[2].rfind("walk_plant.json: nodes.ik.tip: bone \"foot_left\" not in skeleton", 0) ==
        0);
  CHECK(lines[3].rfind("walk_plant.json: nodes.chain.tip: bone \"pelvis\" is not below root", 0) ==
        0);
  CHECK(lines[4].rfind("walk_plant.json: nodes.v.c: unknown pin or parameter", 0) == 0);
  CHECK(lines[5].rfind("walk_plant.json: nodes.v.a: link @clip is a Pose", 0) == 0);
  CHECK(lines[6].rfind("walk_plant.json: nodes.out2.pose: link @nowhere: no node", 0) == 0);
  CHECK(lines[7].rfind("walk_plant.json: nodes.out2: a second OutputPose", 0) == 0);
}

TEST_CASE("parse errors name the file and the element, all at once", "[graph]") {
  SECTION("invalid JSON") {
    auto r = parse_graph("{\"ikgraph\": 1,", "g.json");
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().message.rfind("g.json: invalid JSON: ", 0) == 0);
    // A number beyond double is another exception type; it escaped as an internal error.
    auto huge = parse_graph(
        R"({"ikgraph": 1, "nodes": {"c": {"type": "ConstFloat", "value": 1e400}}})", "g.json");
    REQUIRE_FALSE(huge.ok());
    CHECK(huge.error().message.rfind("g.json: invalid JSON: ", 0) == 0);
  }
  SECTION("shape") {
    auto r = parse_graph(R"({"ikgraph": 2, "extra": 1, "nodes": {
                            "1x": {"type": "OutputPose"},
                            "a": {"doc": 3, "pose": "@b.c.d"},
                            "b": 5}})",
                         "g.json");
    REQUIRE_FALSE(r.ok());
    const auto lines = error_lines(r.error());
    CAPTURE(lines);
    REQUIRE(lines.size() == 7);
    CHECK(lines[0] ==
          "g.json: extra: unknown key (a graph has \"ikgraph\", \"doc\" and \"nodes\")");
    CHECK(lines[1] == "g.json: ikgraph: version 2 is not supported (this build reads 1)");
    CHECK(lines[2].rfind("g.json: nodes.1x: node id must be an identifier", 0) == 0);
    CHECK(lines[3] == "g.json: nodes.a.doc: must be a string");
    CHECK(lines[4].rfind("g.json: nodes.a.pose: bad link \"@b.c.d\"", 0) == 0);
    CHECK(lines[5] == "g.json: nodes.a: missing \"type\"");
    CHECK(lines[6].rfind("g.json: nodes.b: a node must be an object", 0) == 0);
  }
  SECTION("nested too deep for the JSON parser, or a value too long to quote") {
    // 100000 levels overflowed the stack in the JSON library (found by fuzzing under ASan).
    const std::string deep = R"({"ikgraph": 1, "nodes": {"c": {"type": "ConstFloat", "value": )" +
                             std::string(100000, '[') + std::string(100000, ']') + "}}}";
    auto r = parse_graph(deep, "g.json");
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().message == "g.json: invalid JSON: nested deeper than 256 levels");
    // A number of a million digits: the JSON library's message quotes all of it.
    auto overflow = parse_graph(R"({"ikgraph": )" + std::string(1 << 20, '9') + "}", "g.json");
    REQUIRE_FALSE(overflow.ok());
    CHECK(overflow.error().message.starts_with("g.json: invalid JSON: "));
    CHECK(overflow.error().message.size() < 240);
    // A link of a megabyte is quoted in 40 characters.
    auto link = parse_graph(R"({"ikgraph": 1, "nodes": {"a": {"type": "OutputPose", "pose": "@)" +
                                std::string(1 << 20, '.') + "\"}}}",
                            "g.json");
    REQUIRE_FALSE(link.ok());
    CHECK(link.error().message ==
          "g.json: nodes.a.pose: bad link \"@...................................... "
          "(expected \"@id\" or \"@id.pin\")");
  }
  SECTION("missing version and nodes") {
    auto r = parse_graph("{}", "g.json");
    REQUIRE_FALSE(r.ok());
    CHECK(error_lines(r.error()).size() == 2);
  }
  SECTION("a key given twice") {
    // The JSON library keeps the last of two equal keys: the first node vanished without a word.
    auto node = parse_graph(R"({"ikgraph": 1, "nodes": {
                               "ik": {"type": "TwoBoneIK", "tip": "foot_l"},
                               "ik": {"type": "TwoBoneIK", "tip": "hand_l"},
                               "out": {"type": "OutputPose", "pose": "@ik"}}})",
                            "g.json");
    REQUIRE_FALSE(node.ok());
    CHECK(node.error().message == "g.json: nodes.ik: given twice (keys of an object must differ)");
    auto pin = parse_graph(R"({"ikgraph": 1, "nodes": {
                              "ik": {"type": "TwoBoneIK", "tip": "foot_l", "tip": "hand_l"}}})",
                           "g.json");
    REQUIRE_FALSE(pin.ok());
    CHECK(pin.error().message ==
          "g.json: nodes.ik.tip: given twice (keys of an object must differ)");
    // Equal keys in different objects are fine.
    CHECK(parse_graph(R"({"ikgraph": 1, "nodes": {"a": {"type": "X", "doc": "d"},
                                                  "b": {"type": "X", "doc": "d"}}})",
                      "g.json")
              .ok());
  }
}

TEST_CASE("a graph file keeps its docs, links and literals", "[graph]") {
  auto r = parse_graph(R"({"ikgraph": 1, "doc": "plant the feet", "nodes": {
                          "z": {"type": "SampleClip", "doc": "the walk", "clip": "@@Walk"},
                          "a": {"type": "OutputPose", "pose": "@z.pose"}}})",
                       "g.json");
  REQUIRE(r.ok());
  CHECK(r->doc == "plant the feet");
  REQUIRE(r->nodes.size() == 2);
  CHECK(r->nodes[0].id == "z");  // file order, not sorted
  CHECK(r->nodes[0].doc == "the walk");
  CHECK(r->nodes[0].fields[0].literal == "\"@Walk\"");  // "@@" escapes a literal '@'
  REQUIRE(r->nodes[1].fields[0].link.has_value());
  CHECK(r->nodes[1].fields[0].link->node == "z");
  CHECK(r->nodes[1].fields[0].link->pin == "pose");
}

TEST_CASE("load_graph reads a file and names it in messages", "[graph]") {
  TempDir dir("ikg-graph");
  write_file(dir / "walk.json", R"({"ikgraph": 1, "nodes": {"out": {"type": "OutputPose"}}})");
  Fixture f;
  auto r = compile_file(dir / "walk.json", CompileTarget{&f.skeleton, f.clips});
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().message == (dir / "walk.json").string() +
                                 ": nodes.out.pose: missing required input (Pose: the final pose)");
  auto missing = load_graph(dir / "nope.json");
  REQUIRE_FALSE(missing.ok());
  CHECK(contains(missing.error().message, "nope.json: cannot open"));
  // A folder opens as a stream on Linux and read as empty text: "invalid JSON" misled.
  auto folder = load_graph(dir.path());
  REQUIRE_FALSE(folder.ok());
  CHECK(contains(folder.error().message, "not a regular file"));
}

TEST_CASE("compile error: a constant nested too deep, in a graph built in code", "[graph]") {
  // A GraphFile made by a program skips the graph file's depth check: the compiler checks again.
  Fixture f;
  Result<GraphFile> file = parse_graph(R"({"ikgraph": 1, "nodes": {)" + clip_and_out +
                                           R"(, "c": {"type": "ConstFloat", "value": 1}}})",
                                       "built.json");
  REQUIRE(file.ok());
  const int c = file->find("c");
  REQUIRE(c >= 0);
  file->nodes[c].fields[0].literal = std::string(100000, '[') + std::string(100000, ']');
  Result<CompiledGraphPtr> graph =
      compile(*file, CompileTarget{&f.skeleton, f.clips}, test_registry());
  REQUIRE_FALSE(graph.ok());
  CHECK(graph.error().message ==
        "built.json: nodes.c.value: invalid JSON: nested deeper than 256 levels");
  // A number beyond double threw out of compile(); long constants are quoted short.
  file->nodes[c].fields[0].literal = "[" + std::string(1 << 20, '1') + "]";
  graph = compile(*file, CompileTarget{&f.skeleton, f.clips}, test_registry());
  REQUIRE_FALSE(graph.ok());
  CHECK(graph.error().message.size() < 120);
}
