// Parallel baking (bake_clips): many clips of the 65-joint humanoid through an IK graph, on one
// thread and on several; the issue asks for >= 1.8x on 2 cores.
#include <benchmark/benchmark.h>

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
// iteration is ~10 ms of work and the pool's start and join are a small part of it, as in a real
// library bake.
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

double bake_seconds(const std::vector<BakeTask>& tasks, int threads) {
  const auto start = std::chrono::steady_clock::now();
  auto baked = bake_clips(tasks, BakeOptions{.fps = bake_fps}, threads);
  if (!baked) throw std::runtime_error(baked.error().message);
  benchmark::DoNotOptimize(baked->data());
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Wall time of the 16-clip bake on state.range(0) threads.
void BM_BakeClips(benchmark::State& state) {
  const auto tasks = library_tasks(library());
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) state.SetIterationTime(bake_seconds(tasks, threads));
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * clip_count * (4 * bake_fps + 1),
      benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BakeClips)->Arg(1)->Arg(2)->UseManualTime()->Unit(benchmark::kMillisecond);

// One thread and two, alternating within each iteration so that the machine's load falls on both
// alike; the time is the two-thread bake's, and `speedup` is the one-thread time over it.
void BM_BakeClipsSpeedup(benchmark::State& state) {
  const auto tasks = library_tasks(library());
  double one = 0.0, two = 0.0;
  for (auto _ : state) {
    one += bake_seconds(tasks, 1);
    const double t = bake_seconds(tasks, 2);
    two += t;
    state.SetIterationTime(t);
  }
  state.counters["speedup"] = two > 0.0 ? one / two : 0.0;
}
BENCHMARK(BM_BakeClipsSpeedup)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
