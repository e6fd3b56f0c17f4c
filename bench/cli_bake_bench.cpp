// `ikgraph bake` of a library of inputs, the whole process timed: --jobs 1 against --jobs 2.
// The figure (>= 1.8x on 2 cores) is for what a user runs, loading and writing included.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

constexpr int input_count = 16;

// Runs ikgraph with `args` (stdout to /dev/null) and returns its wall time, start to exit.
double run_seconds(std::vector<std::string> args) {
  args.insert(args.begin(), IKGRAPH_EXE);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  const auto start = std::chrono::steady_clock::now();
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start " + std::string(IKGRAPH_EXE));
  int status = 0;
  waitpid(pid, &status, 0);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  posix_spawn_file_actions_destroy(&actions);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("ikgraph failed in the benchmark");
  return seconds;
}

// What is baked, in a temporary folder: 16 copies of the bundled walker, or (all_clips) one copy
// holding 16 walk clips, each a bake of the one before with the root moved (walker_root_offset),
// made by baking the file onto itself four times (1, 2, 4, 8, 16 clips).
struct Library {
  fs::path dir;
  std::vector<std::string> inputs;
  bool all_clips = false;
  explicit Library(bool all) : all_clips(all) {
    dir = fs::temp_directory_path() / ("ikg-cli-bench-" + std::to_string(getpid()));
    fs::create_directories(dir / "in");
    fs::create_directories(dir / "out");
    if (!all_clips) {
      for (int i = 0; i < input_count; ++i) {
        const fs::path p = dir / "in" / ("walk" + std::to_string(i) + ".glb");
        fs::copy_file(IKG_SAMPLE_WALKER, p, fs::copy_options::overwrite_existing);
        inputs.push_back(p.string());
      }
      return;
    }
    fs::path from = IKG_SAMPLE_WALKER;
    for (const char* suffix : {"_a", "_b", "_c", "_d"}) {
      const fs::path to = dir / "in" / ("walk" + std::string(suffix) + ".glb");
      run_seconds({"bake", IKG_SOURCE_DIR "/samples/graphs/walker_root_offset.json", "--input",
                   from.string(), "--all-clips", "--suffix", suffix, "--output", to.string()});
      from = to;
    }
    inputs.push_back(from.string());
  }
  ~Library() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

// One `ikgraph bake` of the library on `jobs` threads. The walk (1.2 s) at 1000 fps: 1201 frames
// per clip, as a 20 s clip at 60 fps, so that the bake is the larger part, as in a library of long
// takes; loading and writing are timed too.
// `full_body`: the full-body graph (FullBodyIK legs and balance), about ten times the work per
// frame of the two-bone graph, whose bake is light next to loading and writing.
double bake_seconds(const Library& l, int jobs, bool full_body) {
  const std::string graph =
      std::string(IKG_SOURCE_DIR "/samples/graphs/") +
      (full_body ? "walker_foot_plant_full_body.json" : "walker_foot_plant.json");
  std::vector<std::string> args = {"bake", graph, "--fps", "1000", "--jobs", std::to_string(jobs)};
  for (const std::string& in : l.inputs) {
    args.push_back("--input");
    args.push_back(in);
  }
  if (l.all_clips) {
    args.insert(args.end(), {"--all-clips", "--output", (l.dir / "out" / "all.glb").string()});
  } else {
    args.insert(args.end(), {"--output-dir", (l.dir / "out").string()});
  }
  return run_seconds(std::move(args));
}

// --jobs 1 and --jobs 2 alternating, so that the machine's load falls on both alike; the time is
// the two-job run's and `speedup` the one-job time over it. Arguments: all_clips 0 for 16 inputs,
// 1 for --all-clips of one 16-clip input; full_body 0 for the two-bone graph, 1 for full body.
void BM_CliBakeSpeedup(benchmark::State& state) {
  const Library library(state.range(0) != 0);
  const bool full_body = state.range(1) != 0;
  bake_seconds(library, 1, full_body);  // the page cache holds the program, plugin and inputs
  double one = 0.0, two = 0.0;
  for (auto _ : state) {
    one += bake_seconds(library, 1, full_body);
    const double t = bake_seconds(library, 2, full_body);
    two += t;
    state.SetIterationTime(t);
  }
  state.counters["jobs1_ms"] = benchmark::Counter(1e3 * one, benchmark::Counter::kAvgIterations);
  state.counters["speedup"] = one / two;
}
BENCHMARK(BM_CliBakeSpeedup)
    ->ArgNames({"all_clips", "full_body"})
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace
