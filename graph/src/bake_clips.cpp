#include "ikg/graph/bake_clips.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <limits>
#include <optional>
#include <thread>

#include "ikg/runtime/work_queue.h"

namespace ikg {

int default_thread_count() {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(std::min(n, 1024u));
}

Result<std::vector<BakedTask>> bake_clips(std::span<const BakeTask> tasks,
                                          const BakeOptions& options, int threads,
                                          const BakeProgress* progress) {
  constexpr std::size_t none = std::numeric_limits<std::size_t>::max();
  const std::size_t count = tasks.size();
  std::vector<BakedTask> baked(count);
  std::vector<std::optional<Error>> errors(count);
  std::vector<std::exception_ptr> exceptions(count);

  std::atomic<std::size_t> frames_done{0};
  std::atomic<std::size_t> clips_done{0};
  // The lowest failed task so far: later tasks cannot change the outcome and are skipped.
  std::atomic<std::size_t> first_failure{none};

  BakeOptions task_options = options;
  if (progress && progress->report) task_options.frames_done = &frames_done;

  const auto fail_at = [&](std::size_t i) {
    std::size_t seen = first_failure.load();
    while (i < seen && !first_failure.compare_exchange_weak(seen, i)) {
    }
  };
  const auto run_task = [&](std::size_t i) {
    const BakeTask& task = tasks[i];
    CompiledGraphPtr graph = task.graph;
    if (!graph) {
      auto compiled = task.compile();
      if (!compiled) {
        errors[i] = compiled.error();
        return fail_at(i);
      }
      graph = std::move(*compiled);
    }
    BakeResult result = bake(graph, *task.clip, task_options);
    if (task.finish) {
      if (auto finished = task.finish(result); !finished) {
        errors[i] = finished.error();
        return fail_at(i);
      }
    }
    baked[i] = BakedTask{std::move(graph), std::move(result)};
  };

  // Exceptions are kept per task, not left to the queue, so that the lowest task's is rethrown
  // whatever the thread count.
  WorkQueue queue;
  for (std::size_t i = 0; i < count; ++i)
    queue.push(i, [&, i] {
      if (i < first_failure.load()) {
        try {
          run_task(i);
        } catch (...) {
          exceptions[i] = std::current_exception();
          fail_at(i);
        }
      }
      ++clips_done;
    });
  std::size_t shown_clips = none, shown_frames = none;
  const auto report = [&] {
    // A snapshot: the last report, made after every clip is done, shows the totals.
    const std::size_t clips = clips_done.load(), frames = frames_done.load();
    if (clips == shown_clips && frames == shown_frames) return;
    progress->report(clips, frames);
    shown_clips = clips;
    shown_frames = frames;
  };
  const int pool_size = static_cast<int>(
      std::min<std::size_t>(std::max(threads, 1), std::max<std::size_t>(count, 1)));
  queue.run(pool_size, progress && progress->report ? std::function<void()>(report) : nullptr,
            progress ? progress->interval_seconds : 0.1);

  for (std::size_t i = 0; i < count; ++i) {
    if (exceptions[i]) std::rethrow_exception(exceptions[i]);
    if (errors[i]) return *errors[i];
  }
  return baked;
}

}  // namespace ikg
