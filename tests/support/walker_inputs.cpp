#include "support/walker_inputs.h"

#include <catch2/catch.hpp>

namespace ikg::test {
namespace fs = std::filesystem;

// Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "'" + string.
std::string shell_quoted(const fs::path& p) {
  std::string quoted(1, '\'');
  quoted.append(p.string());
  quoted.push_back('\'');
  return quoted;
}

fs::path bake_file(const fs::path& graph, const fs::path& input, const fs::path& output,
                   const std::string& options) {
  const auto r = run_ikgraph("bake " + shell_quoted(graph) + " --input " + shell_quoted(input) +
                             " --output " + shell_quoted(output) + options);
  INFO("ikgraph bake " << graph << ": " << r.err);
  REQUIRE(r.exit_code == 0);
  return output;
}

const fs::path& in_place_walker_file() {
  static const TempDir dir("ikg_in_place");
  static const fs::path file = [] {
    write_file(dir / "hold.json", R"({"ikgraph": 1, "nodes": {
        "clip": {"type": "SampleClip", "clip": "Walk"},
        "hold": {"type": "ModifyBone", "pose": "@clip", "bone": "root", "translation_mode": "replace",
                 "translation": [0, 0, 0], "rotation_mode": "ignore"},
        "out": {"type": "OutputPose", "pose": "@hold"}}})");
    return bake_file(dir / "hold.json", sample_character(), dir / "in_place.glb", " --replace");
  }();
  return file;
}

fs::path walker_with_8_clips(const TempDir& dir) {
  struct Step {
    const char* suffix;
    const char* graph;
    const char* extra;
  };
  // The third at another rate, so that its twins differ from the second's.
  const Step steps[] = {
      {"_a", "samples/graphs/walker_root_offset.json", ""},
      {"_b", "tests/graph_specs/graphs/walker_feet_follow_twobone.json", ""},
      {"_c", "tests/graph_specs/graphs/walker_feet_follow_twobone.json", " --fps 24"}};
  fs::path current = sample_character();
  for (const Step& step : steps)
    current = bake_file(fs::path(IKG_SOURCE_DIR) / step.graph, current,
                        dir / (std::string("walker") + step.suffix + ".glb"),
                        std::string(" --all-clips --suffix ") + step.suffix + step.extra);
  return current;
}

}  // namespace ikg::test
