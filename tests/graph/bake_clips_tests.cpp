// bake_clips: the same bits as baking one clip at a time for any thread count, errors in task order.
#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>

#include "graph_test_util.h"
#include "ikg/graph/bake_clips.h"

using namespace ikg;
using namespace ikg::test;

namespace {

// State carried across frames would expose a worker that mixed up clips: the pelvis is pushed
// by the clip time and the previous frame feeds nothing else, so every clip bakes differently.
const char* pushed_pelvis = R"({"ikgraph": 1, "nodes": {
    "clip": {"type": "SampleClip"},
    "push": {"type": "Vec3Scale", "v": [0, 0, 0.5], "s": "@clip.time"},
    "move": {"type": "ModifyBone", "pose": "@clip", "bone": "pelvis", "translation": "@push",
             "translation_mode": "add", "rotation_mode": "ignore"},
    "out": {"type": "OutputPose", "pose": "@move"}}})";

struct Library {
  Skeleton skeleton = legs_skeleton();
  std::vector<Clip> clips;
  GraphFile graph;
};

// Clips of random travel and swing (fixed seed), some stretched so that their lengths differ.
Library make_library(int count) {
  Library l;
  std::mt19937 rng(20261215);
  std::uniform_real_distribution<float> distance(0.0f, 2.0f), swing(-1.2f, 1.2f), stretch(0.5f, 3.0f);
  for (int c = 0; c < count; ++c) {
    Clip clip = make_clip(l.skeleton, "Clip" + std::to_string(c), distance(rng), swing(rng));
    const float s = stretch(rng);
    for (auto& timeline : clip.timelines)
      for (float& t : timeline) t *= s;
    clip.end *= s;
    prepare(clip);
    l.clips.push_back(std::move(clip));
  }
  auto file = parse_graph(pushed_pelvis, "pushed.json");
  REQUIRE(file.ok());
  l.graph = std::move(*file);
  return l;
}

std::vector<BakeTask> tasks_for(const Library& l) {
  std::vector<BakeTask> tasks;
  for (int c = 0; c < static_cast<int>(l.clips.size()); ++c) {
    BakeTask& task = tasks.emplace_back();
    task.clip = &l.clips[c];
    task.compile = [&l, c] { return compile(l.graph, CompileTarget{&l.skeleton, l.clips, c}); };
  }
  return tasks;
}

bool same_bits(const BakedClip& a, const BakedClip& b) {
  if (a.times != b.times || a.frames.size() != b.frames.size()) return false;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    const Transform &x = a.frames[i], &y = b.frames[i];
    if (std::memcmp(x.translation.data(), y.translation.data(), sizeof(float) * 3) != 0 ||
        std::memcmp(x.rotation.coeffs().data(), y.rotation.coeffs().data(), sizeof(float) * 4) != 0 ||
        std::memcmp(x.scale.data(), y.scale.data(), sizeof(float) * 3) != 0)
      return false;
  }
  return true;
}

}  // namespace

TEST_CASE("bake_clips gives each clip's serial bake, bit for bit, in task order, for any thread count",
          "[graph][bake_clips]") {
  const Library l = make_library(13);
  const auto tasks = tasks_for(l);
  const BakeOptions options{.fps = 24};

  // The reference: one clip at a time, without the pool.
  std::vector<BakedClip> serial;
  for (int c = 0; c < 13; ++c) {
    auto graph = compile(l.graph, CompileTarget{&l.skeleton, l.clips, c});
    REQUIRE(graph.ok());
    serial.push_back(bake(*graph, l.clips[c], options).clip);
  }
  // The clips really differ, so a result in the wrong slot would be caught.
  CHECK_FALSE(same_bits(serial[0], serial[1]));

  for (const int threads : {1, 2, 3, 8, 64}) {
    CAPTURE(threads);
    auto baked = bake_clips(tasks, options, threads);
    REQUIRE(baked.ok());
    REQUIRE(baked->size() == 13);
    for (int c = 0; c < 13; ++c) {
      CAPTURE(c);
      CHECK(same_bits((*baked)[c].result.clip, serial[c]));
      CHECK((*baked)[c].graph != nullptr);
    }
  }
}

TEST_CASE("bake_clips uses a given graph as is and runs finish on every task", "[graph][bake_clips]") {
  const Library l = make_library(4);
  auto tasks = tasks_for(l);
  auto first = compile(l.graph, CompileTarget{&l.skeleton, l.clips, 0});
  REQUIRE(first.ok());
  tasks[0].graph = *first;
  tasks[0].compile = [] { return Result<CompiledGraphPtr>(Error{"must not be called"}); };
  for (BakeTask& task : tasks)
    task.finish = [](BakeResult& r) {
      r.clip.name = "finished";
      return Status(Ok{});
    };
  auto baked = bake_clips(tasks, BakeOptions{}, 2);
  REQUIRE(baked.ok());
  CHECK((*baked)[0].graph == *first);
  for (const BakedTask& b : *baked) CHECK(b.result.clip.name == "finished");
}

TEST_CASE("bake_clips: the first error in task order wins whatever the thread count",
          "[graph][bake_clips]") {
  const Library l = make_library(9);
  auto tasks = tasks_for(l);
  tasks[3].compile = [] { return Result<CompiledGraphPtr>(Error{"task 3 failed"}); };
  tasks[7].compile = [] { return Result<CompiledGraphPtr>(Error{"task 7 failed"}); };
  tasks[5].finish = [](BakeResult&) { return Status(Error{"task 5 failed"}); };
  for (const int threads : {1, 2, 4, 9}) {
    CAPTURE(threads);
    auto baked = bake_clips(tasks, BakeOptions{}, threads);
    REQUIRE_FALSE(baked.ok());
    CHECK(baked.error().message == "task 3 failed");
  }
  tasks[3] = tasks_for(l)[3];
  auto baked = bake_clips(tasks, BakeOptions{}, 3);
  REQUIRE_FALSE(baked.ok());
  CHECK(baked.error().message == "task 5 failed");
}

TEST_CASE("bake_clips rethrows a worker's exception on the calling thread", "[graph][bake_clips]") {
  const Library l = make_library(5);
  auto tasks = tasks_for(l);
  tasks[2].finish = [](BakeResult&) -> Status { throw std::runtime_error("boom"); };
  CHECK_THROWS_WITH(bake_clips(tasks, BakeOptions{}, 2), "boom");
}

TEST_CASE("bake_clips reports progress on the calling thread, up to every clip and frame",
          "[graph][bake_clips]") {
  const Library l = make_library(6);
  const auto tasks = tasks_for(l);
  const BakeOptions options{.fps = 200};
  std::size_t frames = 0;
  for (const Clip& c : l.clips) frames += frame_times(c, 200).size();

  const std::thread::id caller = std::this_thread::get_id();
  std::vector<std::pair<std::size_t, std::size_t>> seen;
  bool on_caller = true;
  const BakeProgress progress{[&](std::size_t clips_done, std::size_t frames_done) {
    on_caller = on_caller && std::this_thread::get_id() == caller;
    seen.emplace_back(clips_done, frames_done);
  }, 0.001};
  auto baked = bake_clips(tasks, options, 2, &progress);
  REQUIRE(baked.ok());
  CHECK(on_caller);
  REQUIRE_FALSE(seen.empty());
  CHECK(seen.back() == std::make_pair(std::size_t{6}, frames));
  for (std::size_t i = 1; i < seen.size(); ++i) {
    CHECK(seen[i].first >= seen[i - 1].first);
    CHECK(seen[i].second >= seen[i - 1].second);
  }
  // The counter is the baker's: it is not part of the result, which stays the serial one.
  auto plain = bake_clips(tasks, options, 1);
  REQUIRE(plain.ok());
  for (int c = 0; c < 6; ++c) CHECK(same_bits((*baked)[c].result.clip, (*plain)[c].result.clip));
}

TEST_CASE("bake_clips of no tasks is an empty result", "[graph][bake_clips]") {
  auto baked = bake_clips({}, BakeOptions{}, 4);
  REQUIRE(baked.ok());
  CHECK(baked->empty());
  CHECK(default_thread_count() >= 1);
}
