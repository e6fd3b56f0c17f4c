// The command line as a contract: output shapes, exit codes, one-line errors, nothing written on failure.
#include <catch2/catch.hpp>
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "ikg/runtime/exr.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using ikg::test::run_ikgraph;

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

int line_count(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("info lists the bundled character's skeleton and walk clip", "[tools][cli]") {
  const auto r = run_ikgraph("info " + quoted(ikg::test::sample_character()) + " --json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["skeletons"].size() == 1);
  CHECK(j["skeletons"][0]["joints"].get<int>() >= 20);
  CHECK(j["skeletons"][0]["joints"].get<int>() <= 30);
  REQUIRE(j["clips"].size() >= 1);
  CHECK(j["clips"][0]["name"] == "Walk");
  CHECK(j["clips"][0]["duration"].get<double>() > 0.9);
}

TEST_CASE("pose --json prints the contract's shape for every node at every time", "[tools][cli]") {
  const auto r = run_ikgraph("pose " + quoted(ikg::test::sample_character()) +
                             " --clip Walk --times 0,0.25,0.5 --json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["clip"] == "Walk");
  REQUIRE(j["frames"].size() == 3);
  CHECK(j["frames"][1]["t"].get<double>() == Approx(0.25));
  const auto& nodes = j["frames"][0]["nodes"];
  REQUIRE(nodes.size() >= 20);
  for (const auto& [index, node] : nodes.items()) {
    CHECK(std::stoi(index) >= 0);
    CHECK(node["name"].is_string());
    REQUIRE(node["world"].size() == 16);
    // Column-major affine matrix: the last row is (0, 0, 0, 1).
    CHECK(node["world"][3].get<double>() == Approx(0.0).margin(1e-6));
    CHECK(node["world"][15].get<double>() == Approx(1.0).margin(1e-6));
  }
  // The walk moves: the poses at two times differ.
  CHECK(j["frames"][0]["nodes"] != j["frames"][2]["nodes"]);
}

TEST_CASE("pose is deterministic byte for byte", "[tools][cli]") {
  const std::string args =
      "pose " + quoted(ikg::test::sample_character()) + " --times 0,0.1,0.77 --json";
  const auto a = run_ikgraph(args);
  const auto b = run_ikgraph(args);
  REQUIRE(a.exit_code == 0);
  CHECK(a.out == b.out);
}

TEST_CASE("bad input exits 2 with one line naming the file", "[tools][cli]") {
  ikg::test::TempDir dir;
  SECTION("missing file") {
    const auto r = run_ikgraph("info " + quoted(dir / "nope.glb"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("nope.glb") != std::string::npos);
  }
  SECTION("invalid JSON") {
    ikg::test::write_file(dir / "bad.gltf", "{\"asset\": {\"version\": \"2.0\"");
    const auto r = run_ikgraph("info " + quoted(dir / "bad.gltf"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("bad.gltf") != std::string::npos);
  }
  SECTION("unknown clip lists the available ones") {
    const auto r =
        run_ikgraph("pose " + quoted(ikg::test::sample_character()) + " --clip Run --times 0");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("Walk") != std::string::npos);
  }
  SECTION("unknown skin") {
    const auto r =
        run_ikgraph("pose " + quoted(ikg::test::sample_character()) + " --skin 7 --times 0");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
  }
  SECTION("a time that is not a number") {
    const auto r =
        run_ikgraph("pose " + quoted(ikg::test::sample_character()) + " --times 0,abc");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("abc") != std::string::npos);
  }
  SECTION("an unknown option") {
    const auto r = run_ikgraph("info --frobnicate");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
  }
}

TEST_CASE("resample writes a loadable copy, and nothing when it fails", "[tools][cli]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const std::string before = ikg::test::read_file(input);

  const auto ok = run_ikgraph("resample " + quoted(input) + " --output " + quoted(dir / "out.glb"));
  REQUIRE(ok.exit_code == 0);
  CHECK(fs::exists(dir / "out.glb"));
  const auto info = run_ikgraph("info " + quoted(dir / "out.glb") + " --json");
  REQUIRE(info.exit_code == 0);
  CHECK(nlohmann::json::parse(info.out)["clips"][0]["name"] == "Walk");

  const auto bad = run_ikgraph("resample " + quoted(input) + " --clip Nope --output " +
                               quoted(dir / "never.glb"));
  CHECK(bad.exit_code == 2);
  CHECK_FALSE(fs::exists(dir / "never.glb"));

  const auto missing_dir = run_ikgraph("resample " + quoted(input) + " --output " +
                                       quoted(dir / "no" / "such" / "dir" / "x.glb"));
  CHECK(missing_dir.exit_code == 2);
  CHECK(line_count(missing_dir.err) == 1);

  // Only out.glb was written, and the input is untouched.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file();
  CHECK(files == 1);
  CHECK(ikg::test::read_file(input) == before);
}

TEST_CASE("ikgraph test counts passes and failures and exits 1 on a failure", "[tools][cli]") {
  ikg::test::TempDir dir;
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_root_offset.json";
  const auto spec = [&](const std::string& position) {
    return "{\"ikgraph_test\": 1, \"input\": \"" + ikg::test::sample_character().string() +
           "\", \"graph\": \"" + graph + "\", \"expect\": [{\"bone\": \"root\", \"frame\": 3, " +
           "\"position\": " + position + ", \"tolerance\": 1e-4}]}";
  };
  ikg::test::write_file(dir / "good.json", spec("[0.25, 0, 1.5]"));
  ikg::test::write_file(dir / "bad.json", spec("[0.25, 0, 1.6]"));

  const auto good = run_ikgraph("test " + quoted(dir / "good.json"));
  CHECK(good.exit_code == 0);
  CHECK(good.out.find("\n1 passed, 0 failed\n") != std::string::npos);

  const auto both = run_ikgraph("test " + quoted(dir / "good.json") + " " + quoted(dir / "bad.json"));
  CHECK(both.exit_code == 1);
  CHECK(both.out.find("FAIL") != std::string::npos);
  CHECK(both.out.find("\n1 passed, 1 failed\n") != std::string::npos);

  ikg::test::write_file(dir / "broken.json", "{\"ikgraph_test\": 1, \"graph\": \"x.json\"}");
  const auto broken = run_ikgraph("test " + quoted(dir / "broken.json"));
  CHECK(broken.exit_code == 2);
  CHECK(broken.err.find("broken.json: input") != std::string::npos);
}

TEST_CASE("graph check reports every error of a broken graph, exit 2", "[tools][cli]") {
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "g.json", R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip", "clip": "Walk"},
    "mod": {"type": "ModifyBone", "pose": "@clip", "bone": "foot_left"},
    "x": {"type": "NoSuchNode"},
    "out": {"type": "OutputPose", "pose": "@mod"}}})");
  const auto r = run_ikgraph("graph check " + quoted(dir / "g.json") + " --input " +
                             quoted(ikg::test::sample_character()));
  CHECK(r.exit_code == 2);
  CHECK(line_count(r.err) == 2);
  CHECK(r.err.find("nodes.mod.bone") != std::string::npos);
  CHECK(r.err.find("foot_l") != std::string::npos);  // the nearest names are suggested
  CHECK(r.err.find("NoSuchNode") != std::string::npos);
}

TEST_CASE("bake is deterministic, keeps the last frame, and bakes every clip", "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  const std::string identity = std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json";
  const auto bake = [&](const std::string& g, const std::string& out, const std::string& extra) {
    return run_ikgraph("bake " + quoted(fs::path(g)) + " --input " + quoted(input) + " --output " +
                       quoted(dir / out) + " " + extra);
  };
  REQUIRE(bake(graph, "a.glb", "").exit_code == 0);
  REQUIRE(bake(graph, "b.glb", "").exit_code == 0);
  CHECK(ikg::test::read_file(dir / "a.glb") == ikg::test::read_file(dir / "b.glb"));

  // The identity bake's last frame is the source's last frame, root motion included.
  REQUIRE(bake(identity, "id.glb", "--replace").exit_code == 0);
  const auto source = run_ikgraph("pose " + quoted(input) + " --clip Walk --times 1.2 --json");
  const auto baked = run_ikgraph("pose " + quoted(dir / "id.glb") + " --clip Walk --times 1.2 --json");
  REQUIRE(source.exit_code == 0);
  REQUIRE(baked.exit_code == 0);
  const auto s = nlohmann::json::parse(source.out)["frames"][0]["nodes"];
  const auto b = nlohmann::json::parse(baked.out)["frames"][0]["nodes"];
  for (const auto& [index, node] : s.items())
    for (int k = 0; k < 16; ++k)
      CHECK(b[index]["world"][k].get<double>() ==
            Approx(node["world"][k].get<double>()).margin(1e-5));

  // --all-clips: every clip of the input gets its baked twin.
  REQUIRE(bake(identity, "all.glb", "--all-clips --suffix _baked").exit_code == 0);
  const auto info = nlohmann::json::parse(run_ikgraph("info " + quoted(dir / "all.glb") + " --json").out);
  REQUIRE(info["clips"].size() == 2);
  CHECK(info["clips"][1]["name"] == "Walk_baked");

  // A broken graph writes nothing.
  ikg::test::write_file(dir / "broken.json", R"({"ikgraph": 1, "nodes": {"out": {"type": "OutputPose"}}})");
  const auto broken = bake((dir / "broken.json").string(), "never.glb", "");
  CHECK(broken.exit_code == 2);
  CHECK_FALSE(fs::exists(dir / "never.glb"));
}

TEST_CASE("bake --exr writes a readable animation texture, a failing bake writes nothing",
          "[tools][cli][bake][exr]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  const auto bake = [&](const std::string& g, const std::string& extra) {
    return run_ikgraph("bake " + quoted(fs::path(g)) + " --input " + quoted(input) + " " + extra);
  };
  const auto r = bake(graph, "--output " + quoted(dir / "out.glb") + " --exr " + quoted(dir / "walk.exr"));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("walk.exr") != std::string::npos);
  const auto texture = ikg::read_animation_texture(dir / "walk.exr");
  INFO((texture.ok() ? std::string() : texture.error().message));
  REQUIRE(texture.ok());
  const auto info = nlohmann::json::parse(run_ikgraph("info " + quoted(input) + " --json").out);
  CHECK(texture->joint_count() == info["skeletons"][0]["joints"].get<int>());
  CHECK(texture->frame_count() == 37);
  CHECK(texture->clip == "Walk_ik");
  CHECK(texture->fps > 0.0f);
  CHECK(texture->width() == 3 * texture->joint_count());

  // Deterministic: a second bake gives the same bytes.
  REQUIRE(bake(graph, "--output " + quoted(dir / "again.glb") + " --exr " + quoted(dir / "again.exr"))
              .exit_code == 0);
  CHECK(ikg::test::read_file(dir / "walk.exr") == ikg::test::read_file(dir / "again.exr"));

  // --all-clips: one file per clip, the source clip's name appended to the stem.
  REQUIRE(bake(graph, "--all-clips --output " + quoted(dir / "all.glb") + " --exr " +
                          quoted(dir / "crowd.exr")).exit_code == 0);
  CHECK(ikg::read_animation_texture(dir / "crowd_Walk.exr").ok());
  CHECK_FALSE(fs::exists(dir / "crowd.exr"));

  // A broken graph writes neither file.
  ikg::test::write_file(dir / "broken.json", R"({"ikgraph": 1, "nodes": {"out": {"type": "OutputPose"}}})");
  const auto broken = bake((dir / "broken.json").string(),
                           "--output " + quoted(dir / "never.glb") + " --exr " + quoted(dir / "never.exr"));
  CHECK(broken.exit_code == 2);
  CHECK_FALSE(fs::exists(dir / "never.glb"));
  CHECK_FALSE(fs::exists(dir / "never.exr"));

  // A texture that cannot be written: one line naming it, and the glTF written before it is removed.
  const auto unwritable = bake(graph, "--output " + quoted(dir / "lost.glb") + " --exr " +
                                          quoted(dir / "no such folder" / "lost.exr"));
  CHECK(unwritable.exit_code == 2);
  CHECK(line_count(unwritable.err) == 1);
  CHECK(unwritable.err.find("lost.exr") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "lost.glb"));
}

TEST_CASE("bake --report has per-node counts and per-frame solver diagnostics", "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  const auto r = run_ikgraph("bake " + quoted(fs::path(graph)) + " --input " +
                             quoted(ikg::test::sample_character()) + " --output " +
                             quoted(dir / "out.glb") + " --report " + quoted(dir / "report.json"));
  REQUIRE(r.exit_code == 0);
  const auto report = nlohmann::json::parse(ikg::test::read_file(dir / "report.json"));
  const auto& clip = report["clips"][0];
  const std::size_t frames = clip["frames"].get<std::size_t>();
  REQUIRE(frames == 37);
  bool saw_ik = false;
  for (const auto& node : clip["nodes"]) {
    CHECK(node["frames_evaluated"].get<std::size_t>() + node["frames_passed_through"].get<std::size_t>() == frames);
    if (node["type"] != "TwoBoneIK") continue;
    saw_ik = true;
    REQUIRE(node["per_frame"]["reached"].size() == frames);
    for (const auto& d : node["per_frame"]["distance"]) CHECK(d.get<double>() < 1e-5);
    for (const auto& reached : node["per_frame"]["reached"]) CHECK(reached.get<double>() == 1.0);
  }
  CHECK(saw_ik);
}

TEST_CASE("a baked loop stays loopable: first and last frames agree where the source's do",
          "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  REQUIRE(run_ikgraph("bake " + quoted(fs::path(graph)) + " --input " +
                      quoted(ikg::test::sample_character()) + " --output " + quoted(dir / "o.glb") +
                      " --replace")
              .exit_code == 0);
  const auto r = run_ikgraph("pose " + quoted(dir / "o.glb") + " --clip Walk --times 0,1.2 --json");
  REQUIRE(r.exit_code == 0);
  const auto frames = nlohmann::json::parse(r.out)["frames"];
  const auto matrix = [](const nlohmann::json& w) {
    Eigen::Matrix4d m;
    for (int k = 0; k < 16; ++k) m.data()[k] = w[k].get<double>();
    return m;
  };
  // The walker's source loop differs only in the root's travel: relative to the root, every joint
  // must be where it was at frame 0.
  const auto root_index = [&](const nlohmann::json& nodes) {
    for (const auto& [index, node] : nodes.items())
      if (node["name"] == "root") return index;
    return std::string();
  };
  const std::string root = root_index(frames[0]["nodes"]);
  REQUIRE_FALSE(root.empty());
  const Eigen::Matrix4d root0 = matrix(frames[0]["nodes"][root]["world"]).inverse();
  const Eigen::Matrix4d root1 = matrix(frames[1]["nodes"][root]["world"]).inverse();
  for (const auto& [index, node] : frames[0]["nodes"].items()) {
    const Eigen::Matrix4d a = root0 * matrix(node["world"]);
    const Eigen::Matrix4d b = root1 * matrix(frames[1]["nodes"][index]["world"]);
    CHECK((a - b).cwiseAbs().maxCoeff() < 1e-5);
  }
}

TEST_CASE("a plugin that cannot be loaded is one line and exit 2", "[tools][cli][plugin]") {
  ikg::test::TempDir dir;
  const auto missing = run_ikgraph("graph nodes --plugin " + quoted(dir / "nope.plugin.json"));
  CHECK(missing.exit_code == 2);
  CHECK(line_count(missing.err) == 1);
  CHECK(missing.err.find("nope.plugin.json") != std::string::npos);
  ikg::test::write_file(dir / "bad.plugin.json", "{\"FileVersion\": 1, \"Name\": \"Bad\"");
  const auto bad = run_ikgraph("graph nodes --plugin " + quoted(dir / "bad.plugin.json"));
  CHECK(bad.exit_code == 2);
  CHECK(bad.err.find("bad.plugin.json") != std::string::npos);
}

TEST_CASE("a third-party module drives a bake through ikgraph", "[tools][cli][plugin]") {
  // The module is built as a user's would be, against the shared C++ runtime; with
  // IKG_STATIC_CXX_RUNTIME ikgraph has a copy of its own, so strings, vectors and node objects
  // made on one side are read, evaluated and freed on the other.
  ikg::test::TempDir dir;
  const auto graph = [&](const std::string& name, const std::string& alpha, bool scale_node) {
    const std::string scale =
        scale_node ? R"("half": {"type": "ScaleFloat", "value": 0.25, "scale": 2.0},)" : "";
    ikg::test::write_file(dir / name, R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": "Walk"}, )" + scale + R"(
      "left": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "alpha": )" + alpha + R"(,
               "target": [0.1, 0.25, 0.2], "bend_source": "pole_vector"},
      "out": {"type": "OutputPose", "pose": "@left"}}})");
    return dir / name;
  };
  const auto bake = [&](const fs::path& g, const std::string& out) {
    return run_ikgraph("bake " + quoted(g) + " --input " + quoted(ikg::test::sample_character()) +
                       " --output " + quoted(dir / out) + " --plugin " +
                       quoted(IKG_FIXTURE_PLUGINS_DIR));
  };
  const auto linked = bake(graph("linked.json", "\"@half.value\"", true), "linked.glb");
  REQUIRE(linked.exit_code == 0);
  REQUIRE(bake(graph("literal.json", "0.5", false), "literal.glb").exit_code == 0);
  REQUIRE(bake(graph("full.json", "1.0", false), "full.glb").exit_code == 0);
  // 0.25 * 2 reached TwoBoneIK's alpha: the same bytes as alpha 0.5 written in the graph.
  CHECK(ikg::test::read_file(dir / "linked.glb") == ikg::test::read_file(dir / "literal.glb"));
  CHECK(ikg::test::read_file(dir / "linked.glb") != ikg::test::read_file(dir / "full.glb"));
  const auto nodes = run_ikgraph("graph nodes --plugin " + quoted(IKG_FIXTURE_PLUGINS_DIR));
  REQUIRE(nodes.exit_code == 0);
  CHECK(nodes.out.find("ScaleFloat (Math, ScaleFloat): value * scale (third-party test plugin)") !=
        std::string::npos);
}

TEST_CASE("an exception thrown in a third-party module is one line and no crash",
          "[tools][cli][plugin]") {
  // The module throws from a node's compile() through its own C++ runtime into ikgraph's.
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "g.json", R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip", "clip": "Walk"},
    "boom": {"type": "ThrowOnCompile"},
    "left": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "alpha": "@boom.value",
             "target": [0.1, 0.25, 0.2]},
    "out": {"type": "OutputPose", "pose": "@left"}}})");
  const std::string plugin =
      " --plugin " + quoted(fs::path(IKG_FIXTURE_BAD_PLUGINS_DIR) / "Throwing");
  for (const std::string& command :
       {"graph check " + quoted(dir / "g.json") + " --input " +
            quoted(ikg::test::sample_character()),
        "bake " + quoted(dir / "g.json") + " --input " + quoted(ikg::test::sample_character()) +
            " --output " + quoted(dir / "out.glb")}) {
    INFO(command);
    const auto r = run_ikgraph(command + plugin);
    CHECK(r.exit_code == 1);
    CHECK(r.err == "ikgraph: internal error: ThrowOnCompile: thrown in the module\n");
    CHECK_FALSE(fs::exists(dir / "out.glb"));
  }
}

namespace {

// "PASS" or "FAIL" for expectation k of a spec, from `ikgraph test` output ("" when absent).
std::string verdict(const std::string& out, int k) {
  const std::string tag = ": expect[" + std::to_string(k) + "]";
  const std::size_t at = out.find(tag);
  if (at == std::string::npos) return "";
  const std::size_t line = out.rfind('\n', at);
  return out.substr(line == std::string::npos ? 0 : line + 1, 4);
}

std::string walker_spec(const std::string& graph, const std::string& expect) {
  return "{\"ikgraph_test\": 1, \"input\": \"" + ikg::test::sample_character().string() +
         "\", \"graph\": \"" + std::string(IKG_SOURCE_DIR) + "/" + graph +
         "\", \"expect\": [" + expect + "]}";
}

}  // namespace

TEST_CASE("ikgraph test: follows checks a bone against the source's bone plus an offset",
          "[tools][cli][graph_tests]") {
  ikg::test::TempDir dir;
  // The graph lifts the left ankle to the source's ankle + [0, 0.06, 0.02] by TwoBoneIK.
  ikg::test::write_file(dir / "s.json", walker_spec("tests/graph_specs/graphs/walker_feet_follow_twobone.json", R"(
    {"bone": "foot_l", "frames": "all", "follows": {"bone": "foot_l", "offset": [0, 0.06, 0.02]}, "tolerance": 1e-5},
    {"bone": "foot_l", "frames": "all", "follows": {"bone": "foot_l", "offset": [0, 0.07, 0.02]}, "tolerance": 1e-5},
    {"bone": "foot_l", "frames": "all", "follows": {"bone": "foot_l"}, "tolerance": 1e-5},
    {"bone": "foot_l", "frames": "all", "follows": {"bone": "foot_r", "offset": [0, 0.06, 0.02]}, "tolerance": 1e-5},
    {"bone": "foot_l", "frame": 20, "follows": {"bone": "foot_l", "offset": [0, 0.06, 0.02]}, "tolerance": 1e-5},
    {"bone": "foot_l", "frames": {"from": 10, "to": 20}, "follows": {"bone": "foot_l", "offset": [0, 0.06, 0.021]}, "tolerance": 1e-5},
    {"bone": "foot_l", "frames": [0, 36], "follows": {"bone": "foot_l", "offset": [0, 0.06, 0.02]}, "tolerance": 1e-5})"));
  const auto r = run_ikgraph("test " + quoted(dir / "s.json"));
  INFO(r.out << r.err);
  CHECK(r.exit_code == 1);
  CHECK(verdict(r.out, 0) == "PASS");
  CHECK(verdict(r.out, 1) == "FAIL");  // a wrong offset
  CHECK(verdict(r.out, 2) == "FAIL");  // no offset: the foot was moved
  CHECK(verdict(r.out, 3) == "FAIL");  // the wrong source bone
  CHECK(verdict(r.out, 4) == "PASS");
  CHECK(verdict(r.out, 5) == "FAIL");  // 1 mm off over a range of frames
  CHECK(verdict(r.out, 6) == "PASS");
  CHECK(r.out.find("\n3 passed, 4 failed\n") != std::string::npos);

  // The identity graph: every bone follows itself with no offset, and a 1 mm offset fails.
  ikg::test::write_file(dir / "id.json", walker_spec("samples/graphs/identity.json", R"(
    {"bone": "hand_r", "frames": "all", "follows": {"bone": "hand_r"}, "tolerance": 1e-6},
    {"bone": "hand_r", "frames": "all", "follows": {"bone": "hand_r", "offset": [0.001, 0, 0]}, "tolerance": 1e-6})"));
  const auto id = run_ikgraph("test " + quoted(dir / "id.json"));
  INFO(id.out << id.err);
  CHECK(verdict(id.out, 0) == "PASS");
  CHECK(verdict(id.out, 1) == "FAIL");
}

TEST_CASE("ikgraph test: equals_source on the joints a graph leaves alone", "[tools][cli][graph_tests]") {
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "s.json", walker_spec("tests/graph_specs/graphs/walker_feet_follow_twobone.json", R"(
    {"equals_source": true, "tolerance": 1e-6},
    {"equals_source": true, "except": ["thigh_l", "calf_l", "foot_l", "thigh_r", "calf_r", "foot_r"], "tolerance": 1e-6},
    {"equals_source": true, "except": ["thigh_l", "foot_l", "thigh_r", "calf_r", "foot_r"], "tolerance": 1e-6},
    {"equals_source": true, "bones": ["spine", "head", "toe_l", "toe_r"], "tolerance": 1e-6},
    {"equals_source": true, "bones": ["spine", "calf_r"], "tolerance": 1e-6})"));
  const auto r = run_ikgraph("test " + quoted(dir / "s.json"));
  INFO(r.out << r.err);
  CHECK(r.exit_code == 1);
  CHECK(verdict(r.out, 0) == "FAIL");  // the legs moved
  CHECK(verdict(r.out, 1) == "PASS");
  CHECK(verdict(r.out, 2) == "FAIL");  // calf_l is not excepted
  CHECK(r.out.find("(calf_l)") != std::string::npos);  // and is named
  CHECK(verdict(r.out, 3) == "PASS");
  CHECK(verdict(r.out, 4) == "FAIL");

  ikg::test::write_file(dir / "bad.json", walker_spec("samples/graphs/identity.json",
                                                     R"({"equals_source": true, "except": ["calf_left"]})"));
  const auto bad = run_ikgraph("test " + quoted(dir / "bad.json"));
  CHECK(bad.exit_code == 2);
  CHECK(bad.err.find("bad.json: expect[0].except: \"calf_left\" not in the skeleton") != std::string::npos);
}

TEST_CASE("ikgraph test: max_step and max_step_from_source catch jumps", "[tools][cli][graph_tests]") {
  ikg::test::TempDir dir;
  // The identity graph: the source's ankle moves a few cm a frame (root motion and swing), never 20.
  ikg::test::write_file(dir / "s.json", walker_spec("samples/graphs/identity.json", R"(
    {"bone": "foot_l", "frames": "all", "max_step": 0.2},
    {"bone": "foot_l", "frames": "all", "max_step": 0.01},
    {"bone": "foot_l", "frames": "all", "max_step_from_source": 1e-6},
    {"bone": "foot_l", "frames": [0, 36], "max_step": 0.001})"));
  const auto r = run_ikgraph("test " + quoted(dir / "s.json"));
  INFO(r.out << r.err);
  CHECK(verdict(r.out, 0) == "PASS");
  CHECK(verdict(r.out, 1) == "FAIL");
  CHECK(verdict(r.out, 2) == "PASS");  // the offset from the source stays zero
  CHECK(verdict(r.out, 3) == "PASS");  // frames 0 and 36 are not consecutive: no step checked

  // The root pulled halfway back to the origin (ModifyBone at alpha 0.5): the walker's root
  // travels 1 m/s along z, so its offset from the source grows by 0.5 / 30 m a frame.
  ikg::test::write_file(dir / "g.json", R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip"},
    "half": {"type": "ModifyBone", "pose": "@clip", "bone": "root", "alpha": 0.5,
             "translation_mode": "replace", "translation": [0, 0, 0], "rotation_mode": "ignore"},
    "out": {"type": "OutputPose", "pose": "@half"}}})");
  ikg::test::write_file(dir / "half.json",
                        "{\"ikgraph_test\": 1, \"input\": \"" + ikg::test::sample_character().string() +
                            "\", \"graph\": \"g.json\", \"expect\": [" + R"(
    {"bone": "root", "frames": "all", "max_step_from_source": 0.0175},
    {"bone": "root", "frames": "all", "max_step_from_source": 0.016},
    {"bone": "root", "frame": 30, "position": [0, 0, 0.5], "tolerance": 1e-5}]})");
  const auto half = run_ikgraph("test " + quoted(dir / "half.json"));
  INFO(half.out << half.err);
  CHECK(verdict(half.out, 0) == "PASS");
  CHECK(verdict(half.out, 1) == "FAIL");
  CHECK(verdict(half.out, 2) == "PASS");

  // Bad input: both kinds at once, both position and follows, a frame past the end.
  for (const std::string expect :
       {R"({"bone": "foot_l", "frames": "all", "max_step": 1, "max_step_from_source": 1})",
        R"({"bone": "foot_l", "frame": 3, "position": [0, 0, 0], "follows": {"bone": "foot_l"}})",
        R"({"bone": "foot_l", "frames": {"from": 30, "to": 40}, "position": [0, 0, 0]})",
        R"({"bone": "foot_l", "frames": "some", "position": [0, 0, 0]})",
        R"({"bone": "foot_l", "frames": "all"})"}) {
    ikg::test::write_file(dir / "bad.json", walker_spec("samples/graphs/identity.json", expect));
    const auto bad = run_ikgraph("test " + quoted(dir / "bad.json"));
    INFO(expect << "\n" << bad.out << bad.err);
    CHECK(bad.exit_code == 2);
    CHECK(line_count(bad.err) == 1);
    CHECK(bad.err.find("bad.json: expect[0]") != std::string::npos);
  }
}
