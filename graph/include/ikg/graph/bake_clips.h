// bake_clips: many clips baked on a pool of threads, the results in task order whatever the count.
#pragma once

#include <cstddef>
#include <functional>
#include <span>
#include <vector>

#include "ikg/graph/baker.h"

namespace ikg {

// One clip to bake. Tasks share nothing mutable: each has its own compiled graph (node objects
// and evaluator state are per graph), and whatever they read (clips, skeleton, document) is only
// read while the pool runs.
struct BakeTask {
  const Clip* clip = nullptr;  // the clip the frames follow (see bake())
  // The graph to bake with; when null, compile() gives it, on the worker (compiling is part of the
  // work, so it is spread over the threads too).
  CompiledGraphPtr graph;
  std::function<Result<CompiledGraphPtr>()> compile;
  // Optional, on the worker after the bake: per-clip work that belongs with it (e.g. key
  // reduction). An error fails the task like a compile error.
  std::function<Status(BakeResult&)> finish;
};

struct BakedTask {
  CompiledGraphPtr graph;  // the graph the clip was baked with
  BakeResult result;
};

// What the calling thread sees while it waits: called on that thread only, after each finished
// clip and at most every `interval` as frames finish, with the totals so far.
struct BakeProgress {
  std::function<void(std::size_t clips_done, std::size_t frames_done)> report;
  double interval_seconds = 0.1;
};

// The thread count a pool uses by default: every core the system reports (at least 1).
int default_thread_count();

// Bakes every task on min(threads, tasks) threads (at least one; the calling thread waits and
// reports progress). The result holds one entry per task, in task order, each bit for bit what a
// single-threaded run gives. The first error in task order wins (tasks after a failed one may be
// skipped; tasks before it still run, so the same input always names the same error). An
// exception on a worker is rethrown on the calling thread after the pool has stopped.
Result<std::vector<BakedTask>> bake_clips(std::span<const BakeTask> tasks,
                                          const BakeOptions& options, int threads,
                                          const BakeProgress* progress = nullptr);

}  // namespace ikg
