// Hostile input to the command line, found by fuzzing: each exits 2 with one line, writes nothing.
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>

#include "ikg/runtime/exr.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using ikg::test::run_ikgraph;

namespace {

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

int line_count(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// The contract for every bad input: exit 2, one line on stderr naming `element`, and neither a JSON
// library message nor the last-resort handler's.
void check_rejected(const ikg::test::CommandResult& r, const std::string& element) {
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK(line_count(r.err) == 1);
  CHECK(r.err.find(element) != std::string::npos);
  CHECK(r.err.find("json.exception") == std::string::npos);
  CHECK(r.err.find("internal error") == std::string::npos);
}

std::string spec_text(const std::string& extra, const std::string& expect) {
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";
  return "{\"ikgraph_test\": 1, \"input\": \"" + ikg::test::sample_character().string() +
         "\", \"graph\": \"" + graph + "\"" + extra + ", \"expect\": [" + expect + "]}";
}

}  // namespace

TEST_CASE("a time that overflows float is not a time", "[tools][cli]") {
  // 1e39 is a finite double but an infinite float: it printed "t": null and sampled at infinity.
  const auto r = run_ikgraph("pose " + quoted(ikg::test::sample_character()) + " --times 0,1e39");
  check_rejected(r, "1e39");
}

TEST_CASE("bake and resample reject --fps nan, never taking it as the default", "[tools][cli]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const fs::path graph = fs::path(IKG_SOURCE_DIR) / "samples/graphs/identity.json";
  for (const char* fps : {"nan", "-nan", "-1", "1001"}) {
    INFO(fps);
    check_rejected(run_ikgraph("resample " + quoted(input) + " --output " + quoted(dir / "r.glb") +
                               " --fps " + fps),
                   "--fps");
    check_rejected(run_ikgraph("bake " + quoted(graph) + " --input " + quoted(input) +
                               " --output " + quoted(dir / "b.glb") + " --fps " + fps),
                   "--fps");
  }
  CHECK(fs::is_empty(dir.path()));
}

TEST_CASE("bake never writes over its graph file", "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  const fs::path graph = dir / "g.json";
  ikg::test::write_file(
      graph, ikg::test::read_file(std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json"));
  const std::string before = ikg::test::read_file(graph);
  const std::string bake = "bake " + quoted(graph) + " --input " + quoted(input);
  SECTION("--output") {
    check_rejected(run_ikgraph(bake + " --output " + quoted(graph)), "graph file");
  }
  SECTION("--report") {
    check_rejected(
        run_ikgraph(bake + " --output " + quoted(dir / "o.glb") + " --report " + quoted(graph)),
        "--report");
  }
  SECTION("--exr") {
    check_rejected(
        run_ikgraph(bake + " --output " + quoted(dir / "o.glb") + " --exr " + quoted(graph)),
        "--exr");
  }
  CHECK(ikg::test::read_file(graph) == before);
  CHECK_FALSE(fs::exists(dir / "o.glb"));
}

TEST_CASE("bake's side files never take the name of a .gltf output's buffer",
          "[tools][cli][bake]") {
  // Found by fuzzing: -o out/o.gltf --exr out/o.bin (or --report, --html) exited 0, the texture
  // written over the buffer the .gltf had just been given, so the baked file no longer loaded.
  ikg::test::TempDir dir;
  const std::string bake = "bake " +
                           quoted(fs::path(IKG_SOURCE_DIR) / "samples/graphs/identity.json") +
                           " --input " + quoted(ikg::test::sample_character()) + " --fps 5";
  for (const std::string option : {"--exr", "--report", "--html"})
    for (const std::string output : {"o.gltf", "o.GLTF"}) {
      INFO(option << " " << output);
      check_rejected(run_ikgraph(bake + " -o " + quoted(dir / output) + " " + option + " " +
                                 quoted(dir / "o.bin")),
                     option + ": ");
      CHECK(fs::is_empty(dir.path()));
    }
  // The same names apart still bake, and the .gltf loads.
  const auto r =
      run_ikgraph(bake + " -o " + quoted(dir / "o.gltf") + " --exr " + quoted(dir / "t.bin"));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(run_ikgraph("info " + quoted(dir / "o.gltf")).exit_code == 0);
}

TEST_CASE("a folder given as a graph or a spec is one line", "[tools][cli]") {
  ikg::test::TempDir dir;
  check_rejected(run_ikgraph("graph dot " + quoted(dir.path())), "not a regular file");
  // It was an uncaught filebuf exception: exit 1, "internal error".
  check_rejected(run_ikgraph("test " + quoted(dir.path())), dir.path().filename().string());
}

TEST_CASE("bake --units takes only the units it knows", "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const std::string bake = "bake " +
                           quoted(fs::path(IKG_SOURCE_DIR) / "samples/graphs/identity.json") +
                           " --input " + quoted(ikg::test::sample_character()) + " --fps 5 -o " +
                           quoted(dir / "o.glb") + " --feet foot_l --units ";
  for (const std::string bad : {"km", "M", "''", "metres"}) {
    INFO(bad);
    check_rejected(run_ikgraph(bake + bad), "--units");
    CHECK(fs::is_empty(dir.path()));
  }
  for (const std::string good : {"auto", "m", "cm", "mm", "model"}) {
    INFO(good);
    CHECK(run_ikgraph(bake + good).exit_code == 0);
  }
}

TEST_CASE("ikgraph test rejects bad spec fields by name", "[tools][cli]") {
  ikg::test::TempDir dir;
  const std::string position = R"({"bone": "foot_l", "frame": 0, "position": [0.1, 0.25, 0.2]})";
  const auto run_spec = [&](const std::string& extra, const std::string& expect) {
    ikg::test::write_file(dir / "x.test.json", spec_text(extra, expect));
    return run_ikgraph("test " + quoted(dir / "x.test.json"));
  };
  SECTION("fps out of range: a billion frames per second was baked") {
    check_rejected(run_spec(", \"fps\": 1e9", position), "x.test.json: fps");
    check_rejected(run_spec(", \"fps\": -30", position), "x.test.json: fps");
    check_rejected(run_spec(", \"fps\": \"30\"", position), "x.test.json: fps");
  }
  SECTION("a frame range past the clip is refused before it is listed") {
    const auto start = std::chrono::steady_clock::now();
    const auto r = run_spec(
        "", R"({"bone": "foot_l", "frames": {"from": 0, "to": 1000000000000}, "max_step": 1})");
    check_rejected(r, "expect[0].frames.to");
    // Listing 1e12 frames first took all the memory there is.
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(60));
  }
  SECTION("negative or fractional frames") {
    check_rejected(run_spec("", R"({"bone": "foot_l", "frame": -1, "position": [0, 0, 0]})"),
                   "expect[0].frame");
    check_rejected(run_spec("", R"({"bone": "foot_l", "frames": [0, 2.5], "position": [0, 0, 0]})"),
                   "expect[0].frames");
  }
  SECTION("a field of the wrong JSON type names its expectation") {
    check_rejected(run_spec("", position + ", " +
                                    R"({"bone": "foot_l", "frame": 0, "position": [0, 0, 0],
                                        "tolerance": "tight"})"),
                   "x.test.json: expect[1]");
    check_rejected(run_spec("", "5"), "x.test.json: expect[0]");
  }
  SECTION("bone and equals_source of the wrong type are named") {
    // They were "expect[0]: a field of the wrong type", and equals_source false an unknown kind.
    for (const std::string bone : {"5", "null", "[\"foot_l\"]"})
      check_rejected(
          run_spec("", R"({"bone": )" + bone + R"(, "frame": 0, "position": [0, 0, 0]})"),
          "x.test.json: expect[0].bone: expected a bone name");
    for (const std::string flag : {"1", "false", "\"yes\"", "null"})
      check_rejected(run_spec("", R"({"equals_source": )" + flag + "}"),
                     "x.test.json: expect[0].equals_source: expected true");
  }
}

TEST_CASE("bake never writes over a file its graph reads", "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const fs::path terrain = ikg::test::sample_character().parent_path() / "terrain.exr";
  REQUIRE(fs::exists(terrain));
  fs::copy_file(terrain, dir / "terrain.exr");
  const std::string before = ikg::test::read_file(dir / "terrain.exr");
  // The graph names the heightfield relative to its own folder, as the terrain samples do.
  ikg::test::write_file(dir / "g.json", R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip"},
    "plant": {"type": "FootPlant", "pose": "@clip",
              "feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}],
              "ground": "heightfield", "ground_heightfield": "terrain.exr"},
    "out": {"type": "OutputPose", "pose": "@plant"}}})");
  const auto r = run_ikgraph("bake " + quoted(dir / "g.json") + " --input " +
                             quoted(ikg::test::sample_character()) + " --output " +
                             quoted(dir / "o.glb") + " --exr " + quoted(dir / "terrain.exr"));
  check_rejected(r, "nodes.plant.ground_heightfield");
  CHECK(ikg::test::read_file(dir / "terrain.exr") == before);
  CHECK_FALSE(fs::exists(dir / "o.glb"));
}

TEST_CASE("a clip too long for memory at the asked rate is refused before it is baked",
          "[tools][cli]") {
  ikg::test::TempDir dir;
  // One joint turning over two keys 1e7 s apart (116 days): 3e8 frames at 30 fps, 12 GB of
  // transforms; it was a bad_alloc (exit 1, "internal error") or the machine's memory.
  ikg::test::write_file(dir / "long.gltf", R"({"asset": {"version": "2.0"}, "scene": 0,
    "scenes": [{"nodes": [0]}], "nodes": [{"name": "joint"}], "skins": [{"joints": [0]}],
    "buffers": [{"byteLength": 40,
      "uri": "data:application/octet-stream;base64,AAAAAICWGEsAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPw=="}],
    "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 32}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1e7]},
      {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC4"}],
    "animations": [{"name": "Long", "samplers": [{"input": 0, "output": 1}],
                    "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}]})");
  const fs::path identity = fs::path(IKG_SOURCE_DIR) / "samples/graphs/identity.json";
  // At its own key rate the clip is two frames, and fine.
  REQUIRE(
      run_ikgraph("resample " + quoted(dir / "long.gltf") + " --output " + quoted(dir / "ok.glb"))
          .exit_code == 0);
  fs::remove(dir / "ok.glb");
  check_rejected(run_ikgraph("resample " + quoted(dir / "long.gltf") + " --output " +
                             quoted(dir / "r.glb") + " --fps 30"),
                 "clip \"Long\"");
  check_rejected(run_ikgraph("bake " + quoted(identity) + " --input " + quoted(dir / "long.gltf") +
                             " --output " + quoted(dir / "b.glb") + " --fps 30"),
                 "clip \"Long\"");
  CHECK_FALSE(fs::exists(dir / "r.glb"));
  CHECK_FALSE(fs::exists(dir / "b.glb"));
}

TEST_CASE("planning from the incoming pose at a rate too high for the clip is refused at compile",
          "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  // A leg whose pelvis turns over two keys 1e7 s apart ("Long"): two frames at its key rate, 3e8 at
  // 30 fps, which FootPlant's plan_from: incoming would bake at compile, before the bake's own
  // check. "Short" is the same over one second.
  ikg::test::write_file(dir / "long.gltf", R"({"asset": {"version": "2.0"}, "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"name": "pelvis", "children": [1]},
              {"name": "thigh", "translation": [0.1, 0, 0], "children": [2]},
              {"name": "shin", "translation": [0, -0.4, 0], "children": [3]},
              {"name": "foot", "translation": [0, -0.4, 0.05]}],
    "skins": [{"joints": [0, 1, 2, 3]}],
    "buffers": [{"byteLength": 48,
      "uri": "data:application/octet-stream;base64,AAAAAICWGEsAAAAAAAAAAAAAAAAAAIA/AAAAAAAAAAAAAAAAAACAPwAAAAAAAIA/"}],
    "bufferViews": [{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 32},
                    {"buffer": 0, "byteOffset": 40, "byteLength": 8}],
    "accessors": [
      {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1e7]},
      {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC4"},
      {"bufferView": 2, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [1]}],
    "animations": [{"name": "Long", "samplers": [{"input": 0, "output": 1}],
                    "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]},
                   {"name": "Short", "samplers": [{"input": 2, "output": 1}],
                    "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}]})");
  ikg::test::write_file(dir / "g.json", R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip"},
    "plant": {"type": "FootPlant", "pose": "@clip", "feet": [{"bone": "foot"}],
              "legs": "two_bone", "plan_from": "incoming"},
    "out": {"type": "OutputPose", "pose": "@plant"}}})");
  const std::string bake =
      "bake " + quoted(dir / "g.json") + " --input " + quoted(dir / "long.gltf");
  // At its key rate it bakes in two frames, but FootPlant plans its pelvis over the whole clip at
  // 60 samples a second or more: refused in one line (it was billions of samples, a hang).
  check_rejected(run_ikgraph(bake + " --output " + quoted(dir / "k.glb")),
                 "g.json: nodes.plant.plan_from: clip \"Long reaching nodes.plant\" is too long to "
                 "plan over: 1e+07 s at 60 fps is 6e+08 frames of 4 joints");
  CHECK_FALSE(fs::exists(dir / "k.glb"));
  const auto r = run_ikgraph(bake + " --output " + quoted(dir / "b.glb") + " --fps 30");
  check_rejected(r,
                 "g.json: nodes.plant.plan_from: the pose reaching it cannot be baked over clip "
                 "\"Long\": 1e+07 s at 30 fps is 3e+08 frames of 4 joints");
  CHECK_FALSE(fs::exists(dir / "b.glb"));
  // The graph is planned over the clip asked for only: the long one cannot fail the short one.
  REQUIRE(run_ikgraph(bake + " --output " + quoted(dir / "s.glb") + " --fps 30 --clip Short")
              .exit_code == 0);
}

TEST_CASE("ikgraph test: a number beyond float, or a negative distance, is bad input",
          "[tools][cli]") {
  // 1e39 is a finite double but an infinite float: the position was read as infinity, the check
  // failed (exit 1) instead of naming the number.
  ikg::test::TempDir dir;
  const auto run_spec = [&](const std::string& extra, const std::string& expect) {
    ikg::test::write_file(dir / "x.test.json", spec_text(extra, expect));
    return run_ikgraph("test " + quoted(dir / "x.test.json"));
  };
  check_rejected(run_spec("", R"({"bone": "foot_l", "frame": 0, "position": [0, 1e39, 0]})"),
                 "x.test.json: expect[0].position[1]: 1e+39 is out of float range");
  check_rejected(run_spec("", R"({"bone": "foot_l", "frame": 0, "position": [-4e38, 0, 0]})"),
                 "x.test.json: expect[0].position[0]");
  check_rejected(run_spec("", R"({"bone": "foot_l", "frame": 0,
                                  "follows": {"bone": "foot_l", "offset": [0, 0, 1e39]}})"),
                 "x.test.json: expect[0].follows.offset[2]");
  check_rejected(run_spec(", \"fps\": 1e39", R"({"bone": "foot_l", "frame": 0, "max_step": 1})"),
                 "x.test.json: fps");
  // A negative tolerance failed every check; a negative max_step turned the check off.
  check_rejected(run_spec("", R"({"bone": "foot_l", "frame": 0, "position": [0, 0, 0],
                                  "tolerance": -1})"),
                 "x.test.json: expect[0].tolerance");
  check_rejected(run_spec("", R"({"bone": "foot_l", "frames": "all", "max_step": -1})"),
                 "x.test.json: expect[0].max_step");
  check_rejected(
      run_spec("", R"({"bone": "foot_l", "frames": "all", "max_step_from_source": true})"),
      "x.test.json: expect[0].max_step_from_source");
  // "The first frame at or after" a time past the clip is no frame, as a frame past it is none.
  check_rejected(run_spec("", R"({"bone": "foot_l", "time": 1e39, "position": [0, 0, 0]})"),
                 "x.test.json: expect[0].time");
  // The version compared as JSON: 1e39 as an int is undefined behaviour.
  ikg::test::write_file(dir / "v.test.json", R"({"ikgraph_test": 1e39})");
  check_rejected(run_ikgraph("test " + quoted(dir / "v.test.json")), "v.test.json: ikgraph_test");
  // In range, the same kinds of values run.
  const auto ok =
      run_spec(", \"fps\": 1", R"({"bone": "foot_l", "time": 0, "position": [0, 3.4e38, 0],
                                               "tolerance": 1e39})");
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
}

TEST_CASE("resample's --fps and a spec's fps are rates in [1, 1000] frames per second",
          "[tools][cli]") {
  // 1e-30 passed the old (0, 1000] and baked two frames; 0 was taken as the default.
  ikg::test::TempDir dir;
  const auto input = ikg::test::sample_character();
  for (const char* fps : {"1e-30", "0", "0.5", "-0", "1000.5", "inf"}) {
    INFO(fps);
    check_rejected(run_ikgraph("resample " + quoted(input) + " --output " + quoted(dir / "r.glb") +
                               " --fps " + fps),
                   "--fps: ");
    ikg::test::write_file(
        dir / "x.test.json",
        spec_text(std::string(", \"fps\": ") + (fps == std::string("inf") ? "1e39" : fps),
                  R"({"bone": "foot_l", "frame": 0, "max_step": 1})"));
    check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json")), "x.test.json: fps: ");
  }
  CHECK_FALSE(fs::exists(dir / "r.glb"));
  for (const char* fps : {"1", "1000"}) {
    INFO(fps);
    const auto r = run_ikgraph("resample " + quoted(input) + " --output " + quoted(dir / "r.glb") +
                               " --fps " + fps);
    CHECK(r.exit_code == 0);
    CHECK(fs::exists(dir / "r.glb"));
  }
}

TEST_CASE("ikgraph test --update-snapshots replaces a snapshot whole, or fails", "[tools][cli]") {
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "x.test.json", spec_text("", R"({"snapshot": "snap.json"})"));
  const std::string old_snapshot = "{\"ikgraph_snapshot\": 1}\n";
  ikg::test::write_file(dir / "snap.json", old_snapshot);
  // A second name for the old file: written in place (a crash mid-write tears it), the new bytes
  // show through both names; renamed into place, the old file keeps its bytes under the other.
  fs::create_hard_link(dir / "snap.json", dir / "old.json");
  const auto r = run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(ikg::test::read_file(dir / "old.json") == old_snapshot);
  CHECK(ikg::test::read_file(dir / "snap.json").starts_with("{"));
  // Nothing else left beside it, and what was written checks.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"old.json", "snap.json", "x.test.json"});
  CHECK(run_ikgraph("test " + quoted(dir / "x.test.json")).exit_code == 0);
  // A snapshot that cannot be written is bad input, not "rewritten".
  ikg::test::write_file(dir / "y.test.json", spec_text("", R"({"snapshot": "no/such/snap.json"})"));
  check_rejected(run_ikgraph("test " + quoted(dir / "y.test.json") + " --update-snapshots"),
                 "snap.json: cannot write the snapshot");
}

TEST_CASE("ikgraph test --update-snapshots never writes over a file the test reads",
          "[tools][cli]") {
  // Found by fuzzing: a snapshot path naming the spec, the input or the graph was rewritten as a
  // snapshot (the walker became JSON, and every later run failed on it).
  ikg::test::TempDir dir;
  fs::copy_file(ikg::test::sample_character(), dir / "walker.glb");
  fs::copy_file(std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json", dir / "g.json");
  // The terrain graph reads its heightfield, named relative to the graph's folder.
  fs::create_directory(dir / "terrain");
  fs::copy_file(ikg::test::sample_character().parent_path() / "terrain.exr",
                dir / "terrain" / "h.exr");
  std::string terrain = ikg::test::read_file(std::string(IKG_SOURCE_DIR) +
                                             "/samples/graphs/walker_terrain_slope.json");
  const auto at = terrain.find("../terrain.exr");
  REQUIRE(at != std::string::npos);
  ikg::test::write_file(dir / "h.json", terrain.replace(at, 14, "terrain/h.exr"));
  const auto spec = [&](const std::string& graph, const std::string& snapshot) {
    return "{\"ikgraph_test\": 1, \"input\": \"walker.glb\", \"graph\": \"" + graph +
           "\", \"expect\": [{\"snapshot\": \"" + snapshot + "\"}]}";
  };
  for (const std::string snapshot : {"x.test.json", "walker.glb", "g.json", "./walker.glb"}) {
    INFO(snapshot);
    ikg::test::write_file(dir / "x.test.json", spec("g.json", snapshot));
    const std::string before_walker = ikg::test::read_file(dir / "walker.glb");
    const std::string before_spec = ikg::test::read_file(dir / "x.test.json");
    const std::string before_graph = ikg::test::read_file(dir / "g.json");
    check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots"),
                   "x.test.json: expect[0].snapshot");
    CHECK(ikg::test::read_file(dir / "walker.glb") == before_walker);
    CHECK(ikg::test::read_file(dir / "x.test.json") == before_spec);
    CHECK(ikg::test::read_file(dir / "g.json") == before_graph);
  }
  const std::string heightfield = ikg::test::read_file(dir / "terrain" / "h.exr");
  ikg::test::write_file(dir / "y.test.json", spec("h.json", "terrain/h.exr"));
  const auto r = run_ikgraph("test " + quoted(dir / "y.test.json") + " --update-snapshots");
  check_rejected(r, "nodes.plant.ground_heightfield");
  CHECK(ikg::test::read_file(dir / "terrain" / "h.exr") == heightfield);
  // Nor a buffer of a .gltf input, nor any other file that is not a snapshot already.
  if (const auto simple = ikg::test::asset("SimpleSkin/SimpleSkin.gltf")) {
    for (const auto& e : fs::directory_iterator(simple->parent_path()))
      fs::copy_file(e.path(), dir / e.path().filename());
    const std::string buffer = ikg::test::read_file(dir / "skinAnimation.bin");
    ikg::test::write_file(dir / "z.test.json",
                          "{\"ikgraph_test\": 1, \"input\": \"SimpleSkin.gltf\", \"graph\": "
                          "\"g.json\", \"expect\": [{\"snapshot\": \"skinAnimation.bin\"}]}");
    check_rejected(run_ikgraph("test " + quoted(dir / "z.test.json") + " --update-snapshots"),
                   "z.test.json: expect[0].snapshot");
    CHECK(ikg::test::read_file(dir / "skinAnimation.bin") == buffer);
  } else {
    WARN("skipped the .gltf buffer case: shared glTF assets not found");
  }
  ikg::test::write_file(dir / "notes.txt", "mine\n");
  ikg::test::write_file(dir / "x.test.json", spec("g.json", "notes.txt"));
  check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots"),
                 "notes.txt exists and is not a snapshot file");
  CHECK(ikg::test::read_file(dir / "notes.txt") == "mine\n");
  // A snapshot of its own is still written, and rewritten.
  ikg::test::write_file(dir / "x.test.json", spec("g.json", "snap.json"));
  CHECK(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots").exit_code == 0);
  CHECK(ikg::test::read_file(dir / "snap.json").starts_with("{"));
  CHECK(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots").exit_code == 0);
}

TEST_CASE("ikgraph test: a damaged snapshot file is one line naming it", "[tools][cli]") {
  // A frame short of its joints, or a joint short of its ten numbers, was read past its end.
  ikg::test::TempDir dir;
  ikg::test::write_file(dir / "x.test.json", spec_text("", R"({"snapshot": "snap.json"})"));
  REQUIRE(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots").exit_code ==
          0);
  auto good = nlohmann::json::parse(ikg::test::read_file(dir / "snap.json"));
  const auto damaged = [&](const std::function<void(nlohmann::json&)>& damage) {
    nlohmann::json j = good;
    damage(j);
    ikg::test::write_file(dir / "snap.json", j.dump());
    return run_ikgraph("test " + quoted(dir / "x.test.json"));
  };
  check_rejected(damaged([](auto& j) { j["frames"][3].erase(0); }), "snap.json: frames[3]");
  check_rejected(damaged([](auto& j) { j["frames"][0][1] = {1, 2}; }), "snap.json: frames[0][1]");
  check_rejected(damaged([](auto& j) { j["frames"][2][0][4] = "x"; }), "snap.json: frames[2][0]");
  check_rejected(damaged([](auto& j) { j.erase("frames"); }), "snap.json: frames");
  check_rejected(damaged([](auto& j) { j.erase("joints"); }), "snap.json: joints");
  check_rejected(damaged([](auto& j) { j["ikgraph_snapshot"] = 1e39; }),
                 "snap.json: ikgraph_snapshot");
  check_rejected(damaged([](auto& j) { j = nlohmann::json::array(); }), "snap.json");
  fs::remove(dir / "snap.json");
  fs::create_directory(dir / "snap.json");
  check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json")), "snap.json");
  // Fewer frames than the bake, well formed: a failed check, as before.
  const auto fewer = [&] {
    fs::remove(dir / "snap.json");
    return damaged([](auto& j) { j["frames"].erase(0); });
  }();
  CHECK(fewer.exit_code == 1);
}

TEST_CASE("JSON nested 100000 deep is one line for every file the CLI reads", "[tools][cli]") {
  // Each overflowed the stack in the JSON library under ASan (found by fuzzing).
  ikg::test::TempDir dir;
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string message = ": invalid JSON: nested deeper than 256 levels";
  const auto input = ikg::test::sample_character();
  ikg::test::write_file(dir / "deep.json", deep);
  check_rejected(run_ikgraph("graph dot " + quoted(dir / "deep.json")), "deep.json" + message);
  check_rejected(run_ikgraph("bake " + quoted(dir / "deep.json") + " --input " + quoted(input) +
                             " --output " + quoted(dir / "out.glb")),
                 "deep.json" + message);
  ikg::test::write_file(dir / "deep.test.json", deep);
  check_rejected(run_ikgraph("test " + quoted(dir / "deep.test.json")), "deep.test.json" + message);
  ikg::test::write_file(dir / "Deep.plugin.json", deep);
  check_rejected(run_ikgraph("graph nodes --plugin " + quoted(dir / "Deep.plugin.json")),
                 "Deep.plugin.json" + message);
  // A snapshot: read to compare, and read before --update-snapshots replaces it.
  ikg::test::write_file(dir / "x.test.json", spec_text("", R"({"snapshot": "snap.json"})"));
  ikg::test::write_file(dir / "snap.json", deep);
  check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json")), "snap.json" + message);
  check_rejected(run_ikgraph("test " + quoted(dir / "x.test.json") + " --update-snapshots"),
                 "snap.json exists and is not a snapshot file");
  CHECK(ikg::test::read_file(dir / "snap.json") == deep);
  CHECK_FALSE(fs::exists(dir / "out.glb"));
}

TEST_CASE("a spec value of a megabyte is quoted in a short line", "[tools][cli]") {
  ikg::test::TempDir dir;
  std::string huge = "[1";
  for (int i = 0; i < (1 << 18); ++i) huge += ",1";
  huge += "]";
  ikg::test::write_file(
      dir / "x.test.json",
      spec_text("", R"({"bone": "foot_l", "frame": )" + huge + R"(, "position": [0, 0, 0]})"));
  const auto r = run_ikgraph("test " + quoted(dir / "x.test.json"));
  check_rejected(r, "expect[0].frame");
  CHECK(r.err.size() < (dir / "x.test.json").string().size() + 120);
}

TEST_CASE("an empty path names its option, for every path of every command", "[tools][cli]") {
  // `ikgraph info ""` printed ": file not found".
  ikg::test::TempDir dir;
  const std::string in = quoted(ikg::test::sample_character());
  const std::string graph = quoted(fs::path(IKG_SOURCE_DIR) / "samples/graphs/identity.json");
  const std::string out = quoted(dir / "out.glb");
  const std::pair<std::string, std::string> cases[] = {
      {"info ''", "file"},
      {"pose '' --times 0", "file"},
      {"resample '' --output " + out, "file"},
      {"resample " + in + " --output ''", "--output"},
      {"graph check '' --input " + in, "graph"},
      {"graph check " + graph + " --input ''", "--input"},
      {"graph dot ''", "graph"},
      {"graph dot " + graph + " --input ''", "--input"},
      {"bake '' --input " + in + " --output " + out, "graph"},
      {"bake " + graph + " --input '' --output " + out, "--input"},
      {"bake " + graph + " --input " + in + " --input '' --output-dir " + quoted(dir.path()),
       "--input"},
      {"bake " + graph + " --input " + in + " --output ''", "--output"},
      {"bake " + graph + " --input " + in + " --output-dir ''", "--output-dir"},
      {"bake " + graph + " --input " + in + " --output " + out + " --exr ''", "--exr"},
      {"bake " + graph + " --input " + in + " --output " + out + " --report ''", "--report"},
      {"bake " + graph + " --input " + in + " --output " + out + " --html ''", "--html"},
      {"test ''", "specs"},
      {"info " + in + " --plugin ''", "--plugin"},
  };
  for (const auto& [args, option] : cases) {
    INFO(args);
    check_rejected(run_ikgraph(args), option + ": empty path");
  }
  CHECK(fs::is_empty(dir.path()));
}

TEST_CASE("a heightfield whose header claims 2 GB is refused at once, naming the attribute",
          "[tools][cli][bake]") {
  // OpenEXR allocated the 2 GB an attribute's size claimed before failing, 7-8 s later.
  ikg::test::TempDir dir;
  ikg::Heightfield field;
  field.width = field.height = 4;
  field.size = ikg::Vec2(3.0f, 3.0f);
  field.heights.assign(16, 0.0f);
  REQUIRE(ikg::write_heightfield(dir / "ground.exr", field).ok());
  std::string bytes = ikg::test::read_file(dir / "ground.exr");
  const std::string key("ikg.heightfield.scale\0float\0", 28);
  const std::size_t at = bytes.find(key);
  REQUIRE(at != std::string::npos);
  const std::uint32_t claimed = 0x7ffffff0u;
  std::memcpy(bytes.data() + at + key.size(), &claimed, 4);
  ikg::test::write_file(dir / "ground.exr", bytes);
  const std::string graph_text =
      ikg::test::read_file(fs::path(IKG_SOURCE_DIR) / "samples/graphs/walker_terrain_slope.json");
  std::string graph = graph_text;
  const std::string reference = "\"../terrain.exr\"";
  graph.replace(graph.find(reference), reference.size(), "\"ground.exr\"");
  ikg::test::write_file(dir / "g.json", graph);
  const auto start = std::chrono::steady_clock::now();
  const auto r =
      run_ikgraph("bake " + quoted(dir / "g.json") + " --input " +
                  quoted(ikg::test::sample_character()) + " --output " + quoted(dir / "out.glb"));
  // The whole process, which loads the walker and the IK plugin first: 0.1 s in a release build,
  // about 1.3 s under ASan on a busy machine.
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(4));
  check_rejected(r, "ground.exr: ikg.heightfield.scale: a float attribute of 2147483632 bytes");
  CHECK(ikg::test::read_file(dir / "ground.exr") == bytes);
  CHECK_FALSE(fs::exists(dir / "out.glb"));
}
