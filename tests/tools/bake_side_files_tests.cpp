// `ikgraph bake --output-dir` with --report, --html and --exr: one report, page and set of
// animation textures per baked output, named beside it (DIR/STEM.NAME), the same bytes for any
// --jobs, and nothing written when any input fails.
#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <nlohmann/json.hpp>

#include "support/test_support.h"
#include "support/walker_inputs.h"

namespace fs = std::filesystem;
using ikg::test::read_file;
using ikg::test::run_ikgraph;
using ikg::test::shell_quoted;

namespace {

int line_count(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

std::vector<std::string> file_names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

int file_count(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

// Wall times are the one part of a report that differs between runs; everything else must not.
nlohmann::json without_timing(nlohmann::json j) {
  if (j.is_object()) {
    j.erase("seconds");
    j.erase("milliseconds");
    for (auto& [key, value] : j.items()) value = without_timing(value);
  } else if (j.is_array()) {
    for (auto& value : j) value = without_timing(value);
  }
  return j;
}

// The walker with 4 clips, no two alike (Walk, Walk_b, Walk_c, Walk_b_c).
fs::path walker_with_4_clips(const fs::path& dir) {
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_root_offset.json";
  fs::path current = ikg::test::sample_character();
  for (const char* suffix : {"_b", "_c"}) {
    const fs::path next = dir / (std::string("walker") + suffix + ".glb");
    const auto r =
        run_ikgraph("bake " + shell_quoted(graph) + " --input " + shell_quoted(current) +
                    " --output " + shell_quoted(next) + " --all-clips --suffix " + suffix);
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    current = next;
  }
  return current;
}

// Legs on targets that follow each clip's ankles: every clip goes through the solvers.
const std::string follow_graph =
    std::string(IKG_SOURCE_DIR) + "/tests/graph_specs/graphs/walker_feet_follow_twobone.json";

const std::vector<std::string> clip_names = {"Walk", "Walk_b", "Walk_c", "Walk_b_c"};

}  // namespace

TEST_CASE(
    "bake --output-dir writes a report, a page and textures beside each output, the same for any "
    "--jobs",
    "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path four = walker_with_4_clips(dir.path());
  fs::create_directories(dir / "in");
  fs::copy_file(four, dir / "in" / "left.glb");
  fs::copy_file(four, dir / "in" / "right.glb");

  std::vector<std::string> expected = {"left.glb",  "left.q.html",  "left.q.json",
                                       "right.glb", "right.q.html", "right.q.json"};
  for (const char* stem : {"left", "right"})
    for (const std::string& clip : clip_names)
      expected.push_back(std::string(stem) + ".t_" + clip + ".exr");
  std::sort(expected.begin(), expected.end());

  std::map<std::string, std::string> first;  // file name -> bytes at --jobs 1
  for (const int jobs : {1, 2, 3}) {
    CAPTURE(jobs);
    const fs::path out = dir / ("out" + std::to_string(jobs));
    fs::create_directories(out);
    const auto r = run_ikgraph("bake " + shell_quoted(follow_graph) + " --input " +
                               shell_quoted(dir / "in" / "left.glb") + " --input " +
                               shell_quoted(dir / "in" / "right.glb") + " --output-dir " +
                               shell_quoted(out) + " --all-clips --report q.json --html q.html " +
                               "--exr t.exr --jobs " + std::to_string(jobs));
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.err.empty());
    REQUIRE(file_names(out) == expected);
    for (const std::string& name : expected) {
      CAPTURE(name);
      std::string bytes = read_file(out / name);
      if (name.ends_with(".json")) {
        auto report = without_timing(nlohmann::json::parse(bytes));
        report.erase("output");  // the folder differs by run
        bytes = report.dump();
      }
      if (jobs == 1)
        first[name] = bytes;
      else
        CHECK(bytes == first[name]);
    }
  }

  // Each report is the input's own: its output, and every clip measured.
  const auto left = nlohmann::json::parse(read_file(dir / "out1" / "left.q.json"));
  CHECK(left["output"] == (dir / "out1" / "left.glb").string());
  REQUIRE(left["clips"].size() == 4);
  for (std::size_t i = 0; i < clip_names.size(); ++i) {
    CHECK(left["clips"][i]["source"] == clip_names[i]);
    CHECK(left["clips"][i].contains("quality"));
  }
  const std::string page = read_file(dir / "out1" / "right.q.html");
  CHECK(page.find("right.glb") != std::string::npos);
  for (const std::string& clip : clip_names)
    CHECK(page.find("<h2>" + clip + " &#8594; " + clip + "_ik") != std::string::npos);

  // What a one-input bake with --output writes, but for the paths inside the report.
  const auto single = run_ikgraph(
      "bake " + shell_quoted(follow_graph) + " --input " + shell_quoted(dir / "in" / "left.glb") +
      " --output " + shell_quoted(dir / "single.glb") + " --all-clips --report " +
      shell_quoted(dir / "single.json") + " --exr " + shell_quoted(dir / "single.exr"));
  INFO(single.err);
  REQUIRE(single.exit_code == 0);
  CHECK(read_file(dir / "single.glb") == read_file(dir / "out1" / "left.glb"));
  for (const std::string& clip : clip_names)
    CHECK(read_file(dir / ("single_" + clip + ".exr")) ==
          read_file(dir / "out1" / ("left.t_" + clip + ".exr")));
  auto one = without_timing(nlohmann::json::parse(read_file(dir / "single.json")));
  auto many = without_timing(left);
  for (auto* j : {&one, &many}) j->erase("output"), j->erase("input");
  CHECK(one == many);

  // One input in --output-dir is named the same way: adding a second input moves nothing.
  fs::create_directories(dir / "alone");
  const auto alone = run_ikgraph("bake " + shell_quoted(follow_graph) + " --input " +
                                 shell_quoted(dir / "in" / "left.glb") + " --output-dir " +
                                 shell_quoted(dir / "alone") + " --report q.json --exr t.exr");
  REQUIRE(alone.exit_code == 0);
  CHECK(file_names(dir / "alone") ==
        std::vector<std::string>{"left.glb", "left.q.json", "left.t.exr"});
}

TEST_CASE("bake --output-dir with --report, --html or --exr fails with one line and writes nothing",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  for (const char* sub : {"a", "b", "out"}) fs::create_directories(dir / sub);
  fs::copy_file(walker, dir / "a" / "walk.glb");
  fs::copy_file(walker, dir / "a" / "other.glb");
  const auto bake = [&](const std::string& args) {
    return run_ikgraph("bake " + shell_quoted(follow_graph) + " " + args);
  };
  const auto in = [&](const fs::path& p) { return " --input " + shell_quoted(p); };
  const std::string two = in(dir / "a" / "walk.glb") + in(dir / "a" / "other.glb") +
                          " --output-dir " + shell_quoted(dir / "out");

  SECTION("a path instead of a file name") {
    for (const char* option : {"--report", "--html", "--exr"}) {
      CAPTURE(option);
      const auto r = bake(two + " " + option + " " + shell_quoted(dir / "b" / "q.json"));
      CHECK(r.exit_code == 2);
      CHECK(line_count(r.err) == 1);
      CHECK(r.err.find(std::string(option) + ": ") == 0);
      CHECK(r.err.find("file name") != std::string::npos);
    }
  }
  SECTION("two outputs whose reports would be one file") {
    // walk.glb and walk.gltf are different outputs, but both reports are out/walk.q.json.
    const auto gltf = run_ikgraph("resample " + shell_quoted(walker) + " --output " +
                                  shell_quoted(dir / "b" / "walk.gltf"));
    REQUIRE(gltf.exit_code == 0);
    const auto r = bake(in(dir / "a" / "walk.glb") + in(dir / "b" / "walk.gltf") +
                        " --output-dir " + shell_quoted(dir / "out") + " --report q.json");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("walk.q.json would overwrite another file of this bake") != std::string::npos);
    CHECK(r.out.empty());
  }
  SECTION("the second input's texture cannot be written: the first input's files are removed") {
    fs::create_directories(dir / "out" / "other.t.exr");  // a folder where the file would go
    const auto r = bake(two + " --report q.json --html q.html --exr t.exr --jobs 2");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("other.t.exr") != std::string::npos);
    CHECK(file_names(dir / "out") == std::vector<std::string>{"other.t.exr"});
  }
  CHECK(file_count(dir / "out") == 0);
  CHECK(read_file(dir / "a" / "walk.glb") == read_file(walker));
}

TEST_CASE("a side file that names the output by another path is refused: links, '.' and '..'",
          "[tools][cli][bake]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  fs::create_directories(dir / "out" / "sub");
  fs::create_directory_symlink(dir / "out", dir / "link");  // a folder reached two ways
  const fs::path output = dir / "out" / "walk.glb";
  fs::copy_file(walker, output);  // the output exists: a link to it resolves to it
  fs::create_symlink(output, dir / "out" / "alias.glb");
  fs::create_symlink("walk.glb", dir / "out" / "relative.glb");  // relative to its own folder
  const std::string bake = "bake " + shell_quoted(follow_graph) + " --input " +
                           shell_quoted(walker) + " --output " + shell_quoted(output);
  for (const fs::path& same :
       {dir / "link" / "walk.glb", dir / "out" / "alias.glb", dir / "out" / "relative.glb",
        dir / "out" / "sub" / ".." / "walk.glb", dir / "out" / "." / "walk.glb",
        dir / "link" / "sub" / ".." / "alias.glb"})
    for (const char* option : {"--report", "--html"}) {
      CAPTURE(same, option);
      const auto r = run_ikgraph(bake + " " + option + " " + shell_quoted(same));
      CHECK(r.exit_code == 2);
      CHECK(line_count(r.err) == 1);
      CHECK(r.err.find(" would overwrite another file of this bake") != std::string::npos);
    }
  CHECK(read_file(output) == read_file(walker));  // never written
  // A different file in the linked folder is not the output.
  const auto r = run_ikgraph(bake + " --report " + shell_quoted(dir / "link" / "q.json"));
  CHECK(r.exit_code == 0);
  CHECK(fs::exists(dir / "out" / "q.json"));
}
