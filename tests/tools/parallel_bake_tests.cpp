// `ikgraph bake` on many clips and inputs: the same bytes for any --jobs, several inputs into
// --output-dir, errors before anything is written, and a progress bar only on a terminal.
#include <sys/resource.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support/test_support.h"
#include "support/walker_inputs.h"

namespace fs = std::filesystem;
using ikg::test::read_file;
using ikg::test::run_ikgraph;
using ikg::test::shell_quoted;
using ikg::test::walker_with_8_clips;

namespace {

int line_count(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

int file_count(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

const std::string identity = std::string(IKG_SOURCE_DIR) + "/samples/graphs/identity.json";

}  // namespace

TEST_CASE("bake --all-clips writes the same bytes for any --jobs, and prints the same lines",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path input = walker_with_8_clips(dir);
  const auto info =
      nlohmann::json::parse(run_ikgraph("info " + shell_quoted(input) + " --json").out);
  REQUIRE(info["clips"].size() == 8);

  // Two IK legs on targets that follow each clip's ankles: every clip goes through the solvers.
  const std::string graph =
      std::string(IKG_SOURCE_DIR) + "/tests/graph_specs/graphs/walker_feet_follow_twobone.json";
  std::string first_bytes, first_out;
  for (const int jobs : {1, 2, 3, 8}) {
    CAPTURE(jobs);
    const fs::path out = dir / ("jobs" + std::to_string(jobs) + ".glb");
    const auto r = run_ikgraph("bake " + shell_quoted(graph) + " --input " + shell_quoted(input) +
                               " --output " + shell_quoted(out) + " --all-clips --jobs " +
                               std::to_string(jobs));
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK(r.err.empty());  // not a terminal: no progress bar, nothing else
    CHECK(line_count(r.out) == 8);
    // One line per clip, in the file's clip order.
    CHECK(r.out.find("\"Walk\" -> \"Walk_ik\"") < r.out.find("\"Walk_a\" -> \"Walk_a_ik\""));
    std::string out_lines = r.out;
    for (std::size_t at; (at = out_lines.find(out.string())) != std::string::npos;)
      out_lines.erase(at, out.string().size());
    if (jobs == 1) {
      first_bytes = read_file(out);
      first_out = out_lines;
    } else {
      CHECK(read_file(out) == first_bytes);
      CHECK(out_lines == first_out);
    }
  }
  const auto baked =
      nlohmann::json::parse(run_ikgraph("info " + shell_quoted(dir / "jobs2.glb") + " --json").out);
  CHECK(baked["clips"].size() == 16);
}

TEST_CASE("bake with several inputs writes each into --output-dir, as one-input bakes would",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  fs::create_directories(dir / "in");
  fs::create_directories(dir / "out");
  fs::copy_file(walker, dir / "in" / "left.glb");
  fs::copy_file(walker, dir / "in" / "right.glb");
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_legs_fixed.json";

  const auto r = run_ikgraph("bake " + shell_quoted(graph) + " --input " +
                             shell_quoted(dir / "in" / "left.glb") + " --input " +
                             shell_quoted(dir / "in" / "right.glb") + " --output-dir " +
                             shell_quoted(dir / "out") + " --jobs 2");
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.empty());
  REQUIRE(fs::exists(dir / "out" / "left.glb"));
  REQUIRE(fs::exists(dir / "out" / "right.glb"));
  CHECK(file_count(dir / "out") == 2);
  CHECK(line_count(r.out) == 2);
  CHECK(r.out.find("left.glb") < r.out.find("right.glb"));  // input order

  const auto single =
      run_ikgraph("bake " + shell_quoted(graph) + " --input " + shell_quoted(walker) +
                  " --output " + shell_quoted(dir / "single.glb"));
  REQUIRE(single.exit_code == 0);
  CHECK(read_file(dir / "out" / "left.glb") == read_file(dir / "single.glb"));
  CHECK(read_file(dir / "out" / "right.glb") == read_file(dir / "single.glb"));
  CHECK(read_file(dir / "in" / "left.glb") == read_file(walker));  // inputs untouched
}

TEST_CASE("bake with several inputs fails with one line, exit 2, before writing anything",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  for (const char* sub : {"a", "b", "out"}) fs::create_directories(dir / sub);
  fs::copy_file(walker, dir / "a" / "walk.glb");
  fs::copy_file(walker, dir / "b" / "walk.glb");
  fs::copy_file(walker, dir / "a" / "other.glb");
  const auto bake = [&](const std::string& args) {
    return run_ikgraph("bake " + shell_quoted(identity) + " " + args);
  };
  const auto in = [&](const fs::path& p) { return " --input " + shell_quoted(p); };
  const int files_before = file_count(dir.path());

  SECTION("two inputs with the same file name") {
    const auto r = bake(in(dir / "a" / "walk.glb") + in(dir / "b" / "walk.glb") + " --output-dir " +
                        shell_quoted(dir / "out"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("would both be baked") != std::string::npos);
  }
  SECTION("an output that is an input") {
    const auto r = bake(in(dir / "b" / "walk.glb") + in(dir / "a" / "other.glb") +
                        " --output-dir " + shell_quoted(dir / "a"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("would overwrite the input") != std::string::npos);
  }
  SECTION("a missing input, after one that bakes") {
    const auto r = bake(in(dir / "a" / "walk.glb") + in(dir / "a" / "missing.glb") +
                        " --output-dir " + shell_quoted(dir / "out") + " --all-clips");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("missing.glb") != std::string::npos);
    CHECK(r.out.empty());
  }
  SECTION("several inputs and --output") {
    const auto r = bake(in(dir / "a" / "walk.glb") + in(dir / "a" / "other.glb") + " --output " +
                        shell_quoted(dir / "out" / "x.glb"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("--output-dir") != std::string::npos);
  }
  SECTION("an --output-dir that does not exist") {
    const auto r =
        bake(in(dir / "a" / "walk.glb") + " --output-dir " + shell_quoted(dir / "nowhere"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("nowhere") != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "nowhere"));
  }
  SECTION("neither --output nor --output-dir") {
    const auto r = bake(in(dir / "a" / "walk.glb"));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
  }
  SECTION("a negative --jobs") {
    const auto r = bake(in(dir / "a" / "walk.glb") + " --output " +
                        shell_quoted(dir / "out" / "x.glb") + " --jobs -1");
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("--jobs") != std::string::npos);
  }
  CHECK(file_count(dir.path()) == files_before);
}

TEST_CASE("bake draws a progress bar on a terminal and erases it", "[tools][cli][bake][parallel]") {
  if (std::system("command -v script >/dev/null 2>&1") != 0)
    IKG_SKIP("no `script` (util-linux) to run ikgraph on a pseudo-terminal");
  ikg::test::TempDir dir;
  const fs::path log = dir / "tty.txt";
  // script(1) gives the child a pseudo-terminal for stdin, stdout and stderr and logs all of it.
  const std::string command = "'" + std::string(IKGRAPH_EXE) + "' bake " + shell_quoted(identity) +
                              " --input " + shell_quoted(ikg::test::sample_character()) +
                              " --output " + shell_quoted(dir / "o.glb");
  const std::string script =
      "script -qec \"" + command + "\" /dev/null >" + shell_quoted(log) + " 2>&1 </dev/null";
  REQUIRE(std::system(script.c_str()) == 0);
  const std::string tty = read_file(log);
  INFO(tty);
  const std::size_t bar = tty.find("baking [");
  REQUIRE(bar != std::string::npos);
  CHECK(tty.find("1/1 clips") != std::string::npos);
  // Erased (carriage return, erase to end of line) before the clip's line is printed.
  const std::size_t erased = tty.rfind("\r\033[K");
  REQUIRE(erased != std::string::npos);
  CHECK(erased > bar);
  CHECK(tty.find("\"Walk\" -> \"Walk_ik\"") > erased);
}

TEST_CASE("bake with several failing inputs names the first in input order, for any --jobs",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  for (const char* sub : {"in", "out"}) fs::create_directories(dir / sub);
  for (const char* name : {"a.glb", "b.glb", "d.glb", "f.glb"})
    fs::copy_file(walker, dir / "in" / name);
  {
    std::ofstream bad(dir / "in" / "c.glb", std::ios::binary);
    bad << "not a glTF";
  }
  // Good inputs before, between and after two bad ones: c cannot be read, e does not exist.
  std::string inputs;
  for (const char* name : {"a.glb", "b.glb", "c.glb", "d.glb", "e.glb", "f.glb"})
    inputs += " --input " + shell_quoted(dir / "in" / name);
  std::string first_error;
  for (int round = 0; round < 3; ++round)
    for (int jobs : {1, 2, 3}) {
      CAPTURE(round, jobs);
      const auto r = run_ikgraph("bake " + shell_quoted(identity) + inputs + " --output-dir " +
                                 shell_quoted(dir / "out") + " --jobs " + std::to_string(jobs));
      CHECK(r.exit_code == 2);
      CHECK(line_count(r.err) == 1);
      CHECK(r.err.find("c.glb") != std::string::npos);
      CHECK(r.out.empty());
      CHECK(file_count(dir / "out") == 0);  // a and b were baked, and removed
      if (first_error.empty()) first_error = r.err;
      CHECK(r.err == first_error);
    }
}

TEST_CASE("bake with a plugin that fails names the plugin first, however far the inputs loaded",
          "[tools][cli][bake][parallel][plugin]") {
  // While one thread loads the plugins the others load inputs ahead, the first of them bad; the
  // plugin's error still comes first, the same for any --jobs, and nothing is written.
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  for (const char* sub : {"in", "out"}) fs::create_directories(dir / sub);
  std::string inputs;
  for (int k = 0; k < 8; ++k) {
    const fs::path p = dir / "in" / ("walk" + std::to_string(k) + ".glb");
    if (k == 0) {
      std::ofstream bad(p, std::ios::binary);
      bad << "not a glTF";
    } else {
      fs::copy_file(walker, p);
    }
    inputs += " --input " + shell_quoted(p);
  }
  ikg::test::write_file(dir / "bad.plugin.json", "{\"FileVersion\": 1, \"Name\": \"Bad\"");
  std::string first_error;
  for (int jobs : {1, 2, 3}) {
    CAPTURE(jobs);
    const auto r = run_ikgraph(
        "bake " + shell_quoted(identity) + inputs + " --output-dir " + shell_quoted(dir / "out") +
        " --plugin " + shell_quoted(dir / "bad.plugin.json") + " --jobs " + std::to_string(jobs));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("bad.plugin.json") != std::string::npos);
    CHECK(r.out.empty());
    CHECK(file_count(dir / "out") == 0);
    if (first_error.empty()) first_error = r.err;
    CHECK(r.err == first_error);
  }
}

TEST_CASE("bake --all-clips --exr: two inputs whose textures would be one file fail with one line",
          "[tools][cli][bake][parallel]") {
  ikg::test::TempDir dir;
  const fs::path walker = ikg::test::sample_character();
  for (const char* sub : {"a", "b", "out"}) fs::create_directories(dir / sub);
  fs::copy_file(walker, dir / "a" / "walk.glb");
  // walk.glb and walk.gltf are different outputs, but both textures are out/walk.t_Walk.exr: only
  // known once the clips are loaded.
  const auto gltf = run_ikgraph("resample " + shell_quoted(walker) + " --output " +
                                shell_quoted(dir / "b" / "walk.gltf"));
  REQUIRE(gltf.exit_code == 0);
  for (int jobs : {1, 2}) {
    CAPTURE(jobs);
    const auto r = run_ikgraph(
        "bake " + shell_quoted(identity) + " --input " + shell_quoted(dir / "a" / "walk.glb") +
        " --input " + shell_quoted(dir / "b" / "walk.gltf") + " --output-dir " +
        shell_quoted(dir / "out") + " --all-clips --exr t.exr --jobs " + std::to_string(jobs));
    CHECK(r.exit_code == 2);
    CHECK(line_count(r.err) == 1);
    CHECK(r.err.find("walk.t_Walk.exr: the animation texture would overwrite another file of this "
                     "bake") != std::string::npos);
    CHECK(file_count(dir / "out") == 0);
  }
}

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
TEST_CASE("an --all-clips bake faults its memory in a huge page at a time",
          "[tools][cli][bake][parallel]") {
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(thp, modes);
  if (modes.empty() || modes.find("[never]") != std::string::npos) {
    WARN("transparent huge pages are off here: page faults not checked");
    return;
  }
  ikg::test::TempDir dir;
  const fs::path input = walker_with_8_clips(dir);
  const std::string graph = std::string(IKG_SOURCE_DIR) + "/samples/graphs/walker_foot_plant.json";
  const std::string output = (dir / "all.glb").string();
  for (const char* jobs : {"1", "2"}) {
    CAPTURE(jobs);
    // The faults of the shell run_ikgraph starts (about 80) and of ikgraph, once both are reaped.
    rusage before{}, after{};
    getrusage(RUSAGE_CHILDREN, &before);
    const auto r =
        run_ikgraph("bake " + shell_quoted(graph) + " --input " + shell_quoted(input) +
                    " --all-clips --fps 1000 --jobs " + jobs + " --output " + shell_quoted(output));
    getrusage(RUSAGE_CHILDREN, &after);
    REQUIRE(r.exit_code == 0);
    // 8 clips of 1201 frames: 1,200 faults on 4 KiB pages, 300 with the threads' huge-page
    // reserves (batch_heap.h), most of them the program's own start.
    CHECK(after.ru_minflt - before.ru_minflt < 600);
  }
}
#endif
