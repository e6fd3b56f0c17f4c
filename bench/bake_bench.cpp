// Parallel baking (bake_clips): many clips of the 65-joint humanoid through an IK graph, on one
// thread and on several; the issue asks for >= 1.8x on 2 cores.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/resource.h>

#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "humanoid.h"
#include "ikg/graph/bake_clips.h"
#include "ikg/graph/graph.h"
#include "ikg/ik/nodes.h"
#include "ikg/runtime/large_buffer.h"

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

// How the memory a bake's buffers come from. The frames themselves, 16 x 1.5 MB, are
// LargeVectors on huge pages: kept for reuse when freed (large_buffer_cache_limit) with reused
// memory, released before each bake with fresh memory.
enum class Memory {
  // Reused: what earlier bakes freed stays in the process (the bake's own work).
  reused,
  // Fresh: every buffer glibc maps itself (>= 128 KiB) is mapped anew, as in one `ikgraph bake`
  // process, where each first touch of a 4 KiB page is a fault (~14 us each on the 2-core VM).
  fresh,
};

// glibc's defaults make the two thread counts unequal: its mmap and trim thresholds adapt to what
// was freed before, and each thread bakes into its own arena, so how many of a bake's pages are
// fresh depends on the thread count and on the bakes before it. Fixed thresholds make it the same
// for both: reused, freed memory stays in the arenas; fresh, every large buffer is mapped anew and
// unmapped when freed. This sets the process's allocator for the benchmarks that run after these
// too, and fresh memory must be measured before reused memory (pages freed into the arenas stay
// there): false when it was not.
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
double bake_seconds(const std::vector<BakeTask>& tasks, int threads, bool fresh_frames,
                    Usage& usage) {
  if (fresh_frames) release_large_buffer_cache();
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

// The 16-clip bake on each of `counts` threads in turn, every iteration: alternating spreads the
// machine's load over the counts alike. The time is the last count's; cpu_ms and faults per bake
// (suffixed with the count when there are several) say whether the counts did the same work, and
// `speedup` is the first count's time over the last's.
void bake_library(benchmark::State& state, std::initializer_list<int> counts, Memory memory) {
  const auto tasks = library_tasks(library());
  if (!fix_allocator(memory)) {
    state.SkipWithError("fresh memory after reused memory in one process: run it first or alone");
    return;
  }
  std::vector<double> seconds(counts.size(), 0.0);
  std::vector<Usage> usage(counts.size());
  // One untimed bake per count: every arena the timed bakes use then exists and, for reused
  // memory, holds their pages.
  const bool fresh = memory == Memory::fresh;
  for (int threads : counts) bake_seconds(tasks, threads, fresh, usage.front());
  usage.front() = Usage{};
  for (auto _ : state) {
    double last = 0.0;
    for (std::size_t k = 0; k < counts.size(); ++k) {
      last = bake_seconds(tasks, counts.begin()[k], fresh, usage[k]);
      seconds[k] += last;
    }
    state.SetIterationTime(last);
  }
  for (std::size_t k = 0; k < counts.size(); ++k) {
    const std::string suffix = counts.size() > 1 ? "_" + std::to_string(counts.begin()[k]) : "";
    state.counters["cpu_ms" + suffix] =
        benchmark::Counter(1e3 * usage[k].cpu_seconds, benchmark::Counter::kAvgIterations);
    state.counters["faults" + suffix] =
        benchmark::Counter(usage[k].faults, benchmark::Counter::kAvgIterations);
  }
  if (counts.size() > 1)
    state.counters["speedup"] = seconds.front() / seconds.back();
  else
    state.counters["frames_per_s"] = benchmark::Counter(
        static_cast<double>(state.iterations()) * clip_count * (4 * bake_fps + 1),
        benchmark::Counter::kIsRate);
}

Memory memory_arg(std::int64_t fresh) {
  return fresh ? Memory::fresh : Memory::reused;
}

// The bake on state.range(0) threads, memory fresh when range(1) is 1.
void BM_BakeClips(benchmark::State& state) {
  bake_library(state, {static_cast<int>(state.range(0))}, memory_arg(state.range(1)));
}
// One thread and two, alternating; the time is the two-thread bake's; fresh when range(0) is 1.
void BM_BakeClipsSpeedup(benchmark::State& state) {
  bake_library(state, {1, 2}, memory_arg(state.range(0)));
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
