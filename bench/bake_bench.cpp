// Parallel baking (bake_clips): many clips of the 65-joint humanoid through an IK graph, on one
// thread and on several; the issue asks for >= 1.8x on 2 cores.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/resource.h>

#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

#include "humanoid.h"
#include "ikg/graph/bake_clips.h"
#include "ikg/graph/graph.h"
#include "ikg/ik/nodes.h"

namespace {

using namespace ikg;

constexpr int clip_count = 16;
constexpr float bake_fps = 120.0f;

// The humanoid's walk slowed to 4 s under 16 names: 481 frames each at 120 fps, so that one
// iteration is ~16 ms of work (on one core, memory reused) and the pool's start and join are a
// small part of it, as in a real library bake.
struct Library {
  const bench::Humanoid& h;
  std::vector<Clip> clips;
  NodeRegistry registry;
  GraphFile graph;
};

const Library& library() {
  static const Library lib = [] {
    static const bench::Humanoid h = bench::make_humanoid65();
    Library l{h, {}, {}, {}};
    for (int c = 0; c < clip_count; ++c) {
      Clip clip = h.clip;
      clip.name = "Walk" + std::to_string(c);
      for (auto& timeline : clip.timelines)
        for (float& t : timeline) t *= 4.0f;
      clip.start *= 4.0f;
      clip.end *= 4.0f;
      prepare(clip);  // the packed keys hold no times, but prepare() is the rule after an edit
      l.clips.push_back(std::move(clip));
    }
    register_core_nodes(l.registry);
    if (!ik::register_ik_nodes(l.registry)) throw std::runtime_error("IK nodes did not register");
    // SampleClip without "clip" plays the clip each task compiles for.
    auto file = parse_graph(R"({"ikgraph": 1, "nodes": {
        "clip": {"type": "SampleClip"},
        "left": {"type": "TwoBoneIK", "pose": "@clip", "tip": "foot_l", "target": [0.09, 0.20, 0.15],
                 "bend_source": "pole_vector", "pole": [0, 0, 1]},
        "right": {"type": "TwoBoneIK", "pose": "@left", "tip": "foot_r", "target": [-0.09, 0.18, -0.12],
                  "bend_source": "pole_vector", "pole": [0, 0, 1]},
        "out": {"type": "OutputPose", "pose": "@right"}}})",
                            "bake_bench.json");
    if (!file) throw std::runtime_error(file.error().message);
    l.graph = std::move(*file);
    return l;
  }();
  return lib;
}

// As `ikgraph bake --all-clips` does it: one task per clip, compiled on the worker.
std::vector<BakeTask> library_tasks(const Library& l) {
  std::vector<BakeTask> tasks;
  for (int c = 0; c < clip_count; ++c) {
    BakeTask& task = tasks.emplace_back();
    task.clip = &l.clips[c];
    task.compile = [&l, c] {
      return compile(l.graph, CompileTarget{&l.h.skeleton, l.clips, c}, l.registry);
    };
  }
  return tasks;
}

// Process CPU time (user + system) and minor page faults so far.
struct Usage {
  double cpu_seconds = 0.0;
  double faults = 0.0;
};
Usage usage_now() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto seconds = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return Usage{seconds(u.ru_utime) + seconds(u.ru_stime), double(u.ru_minflt)};
}

// How the memory a bake writes its 16 x 1.5 MB of frames into is found.
enum class Memory {
  // Reused: what earlier bakes freed stays in the process, so a bake touches no fresh page (the
  // bake's own work).
  reused,
  // Fresh: every bake writes into newly mapped pages, as one `ikgraph bake` process does (each
  // first touch is a page fault, ~14 us each on the 2-core VM measured).
  fresh,
};

// glibc's defaults make the two thread counts unequal: its mmap and trim thresholds adapt to what
// was freed before, and each thread bakes into its own arena, so how many of a bake's pages are
// fresh depends on the thread count and on the bakes before it (one run: 5.9k faults per bake on
// one thread, 1.6k on two). Fixed thresholds make it the same for both: reused, freed memory stays
// in the arenas; fresh, every large buffer is mapped anew and unmapped when freed. This sets the
// process's allocator for the benchmarks that run after these too, and fresh memory must be
// measured before reused memory (pages freed into the arenas stay there): false when it was not.
bool fix_allocator(Memory memory) {
  static bool reusing = false;
  if (memory == Memory::reused) {
    reusing = true;
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    return true;
  }
  mallopt(M_MMAP_THRESHOLD, 128 << 10);  // glibc's initial value, here not adapted
  return !reusing;
}

// Wall time of one bake; its CPU time and page faults are added to `usage`.
double bake_seconds(const std::vector<BakeTask>& tasks, int threads, Usage& usage) {
  const Usage before = usage_now();
  const auto start = std::chrono::steady_clock::now();
  double seconds = 0.0;
  {
    auto baked = bake_clips(tasks, BakeOptions{.fps = bake_fps}, threads);
    if (!baked) throw std::runtime_error(baked.error().message);
    benchmark::DoNotOptimize(baked->data());
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  const Usage after = usage_now();
  usage.cpu_seconds += after.cpu_seconds - before.cpu_seconds;
  usage.faults += after.faults - before.faults;
  return seconds;
}

// The allocator for `memory`, and one untimed bake per thread count (every arena the timed bakes
// use then exists and, for reused memory, holds their pages).
bool warm_up(benchmark::State& state, const std::vector<BakeTask>& tasks, Memory memory) {
  if (!fix_allocator(memory)) {
    state.SkipWithError("fresh memory after reused memory in one process: run it first or alone");
    return false;
  }
  Usage ignored;
  for (int threads : {1, 2}) bake_seconds(tasks, threads, ignored);
  return true;
}

void set_usage_counters(benchmark::State& state, const Usage& u, const std::string& suffix) {
  state.counters["cpu_ms" + suffix] =
      benchmark::Counter(1e3 * u.cpu_seconds, benchmark::Counter::kAvgIterations);
  state.counters["faults" + suffix] =
      benchmark::Counter(u.faults, benchmark::Counter::kAvgIterations);
}

// Wall time of the 16-clip bake on state.range(0) threads, memory reused (range(1) = 0) or fresh
// (1); cpu_ms and faults per bake say whether the two counts did the same work.
void BM_BakeClips(benchmark::State& state) {
  const auto tasks = library_tasks(library());
  const int threads = static_cast<int>(state.range(0));
  const Memory memory = state.range(1) ? Memory::fresh : Memory::reused;
  if (!warm_up(state, tasks, memory)) return;
  Usage usage;
  for (auto _ : state) state.SetIterationTime(bake_seconds(tasks, threads, usage));
  set_usage_counters(state, usage, "");
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * clip_count * (4 * bake_fps + 1),
                         benchmark::Counter::kIsRate);
}
// One thread and two, alternating within each iteration so that the machine's load falls on both
// alike; the time is the two-thread bake's, and `speedup` is the one-thread time over it.
void BM_BakeClipsSpeedup(benchmark::State& state) {
  const auto tasks = library_tasks(library());
  const Memory memory = state.range(0) ? Memory::fresh : Memory::reused;
  if (!warm_up(state, tasks, memory)) return;
  double one = 0.0, two = 0.0;
  Usage u1, u2;
  for (auto _ : state) {
    one += bake_seconds(tasks, 1, u1);
    const double t = bake_seconds(tasks, 2, u2);
    two += t;
    state.SetIterationTime(t);
  }
  state.counters["speedup"] = two > 0.0 ? one / two : 0.0;
  set_usage_counters(state, u1, "_1");
  set_usage_counters(state, u2, "_2");
}
// Fresh memory first (fix_allocator()).
BENCHMARK(BM_BakeClips)
    ->Args({1, 1})
    ->Args({2, 1})
    ->ArgNames({"threads", "fresh"})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BakeClipsSpeedup)
    ->Arg(1)
    ->ArgName("fresh")
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BakeClips)
    ->Args({1, 0})
    ->Args({2, 0})
    ->ArgNames({"threads", "fresh"})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BakeClipsSpeedup)
    ->Arg(0)
    ->ArgName("fresh")
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
