// Foot planting throughput: whole graph frames (SampleClip -> FootPlant -> OutputPose) on the
// 65-joint humanoid, with the legs solved by TwoBoneIK inside FootPlant (target >= 150k frames/s
// on one core) and by a FullBodyIK after it (>= 40k frames/s). The `frames_per_s` counter is the
// figure; the plain graph frame (SampleClip -> OutputPose) is the baseline in the same run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "humanoid.h"
#include "ikg/graph/graph.h"
#include "ikg/ik/nodes.h"
#include "ikg/runtime/runtime.h"

namespace {

using namespace ikg;

constexpr float step = 1.0f / 60.0f;

const bench::Humanoid& humanoid() {
  static const bench::Humanoid h = bench::make_humanoid65();
  return h;
}

const NodeRegistry& registry() {
  static const NodeRegistry r = [] {
    NodeRegistry out;
    register_core_nodes(out);
    if (!ik::register_ik_nodes(out)) throw std::runtime_error("IK nodes did not register");
    return out;
  }();
  return r;
}

CompiledGraphPtr compile_text(const std::string& json) {
  const bench::Humanoid& h = humanoid();
  auto file = parse_graph(json, "foot_plant_bench.json");
  if (!file) throw std::runtime_error(file.error().message);
  auto graph =
      compile(*file, CompileTarget{&h.skeleton, std::span<const Clip>(&h.clip, 1)}, registry());
  if (!graph) throw std::runtime_error(graph.error().message);
  return *graph;
}

void run_frames(benchmark::State& state, const CompiledGraphPtr& graph) {
  GraphInstance instance(graph);
  Pose previous(graph->skeleton());
  float t = 0.0f;
  std::int64_t frame = 0;
  for (auto _ : state) {
    instance.evaluate(FrameContext{.time = t, .dt = step, .frame = frame++, .previous = &previous});
    benchmark::DoNotOptimize(instance.output().model.data());
    t = std::fmod(t + step, 1.0f);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// The feet of the humanoid, planted where its clip has them low and slow.
const std::string feet =
    R"("feet": [{"bone": "foot_l", "toe": "toe_l"}, {"bone": "foot_r", "toe": "toe_r"}],
    "max_height": 0.05, "max_speed": 0.6)";

void BM_PlainFrame(benchmark::State& state) {
  run_frames(state, compile_text(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": 0},
      "out": {"type": "OutputPose", "pose": "@clip"}}})"));
}
BENCHMARK(BM_PlainFrame);

void BM_FootPlantTwoBoneFrame(benchmark::State& state) {
  run_frames(state, compile_text(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": 0},
      "plant": {"type": "FootPlant", "pose": "@clip", )" +
                                 feet + R"(},
      "out": {"type": "OutputPose", "pose": "@plant"}}})"));
}
BENCHMARK(BM_FootPlantTwoBoneFrame);

void BM_FootPlantFullBodyFrame(benchmark::State& state) {
  run_frames(state, compile_text(R"({"ikgraph": 1, "nodes": {
      "clip": {"type": "SampleClip", "clip": 0},
      "plant": {"type": "FootPlant", "pose": "@clip", "legs": "targets_only", )" +
                                 feet + R"(},
      "body": {"type": "FullBodyIK", "pose": "@plant",
               "bone_1": "foot_l", "target_1": "@plant.target_1", "position_weight_1": 1000,
               "bone_2": "foot_r", "target_2": "@plant.target_2", "position_weight_2": 1000},
      "out": {"type": "OutputPose", "pose": "@body"}}})"));
}
BENCHMARK(BM_FootPlantFullBodyFrame);

}  // namespace
