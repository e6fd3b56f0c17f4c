#include "ikg/graph/bake_clips.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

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
  std::atomic<std::size_t> next{0};
  // The lowest failed task so far: later tasks cannot change the outcome and are skipped.
  std::atomic<std::size_t> first_failure{none};
  std::mutex mutex;
  std::condition_variable changed;
  std::size_t clips_done = 0;  // guarded by mutex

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
  const auto worker = [&] {
    for (std::size_t i = next++; i < count; i = next++) {
      if (i < first_failure.load()) {
        try {
          run_task(i);
        } catch (...) {
          exceptions[i] = std::current_exception();
          fail_at(i);
        }
      }
      {
        std::lock_guard lock(mutex);
        ++clips_done;
      }
      changed.notify_one();
    }
  };

  const std::size_t pool_size =
      std::min<std::size_t>(std::max(threads, 1), std::max<std::size_t>(count, 1));
  {
    std::vector<std::jthread> pool;
    pool.reserve(pool_size);
    for (std::size_t t = 0; t < pool_size; ++t) pool.emplace_back(worker);

    const auto interval = std::chrono::duration<double>(progress ? progress->interval_seconds : 0.1);
    std::unique_lock lock(mutex);
    std::size_t shown_clips = none, shown_frames = none;
    while (true) {
      // A snapshot: the last report, made after every clip is done, shows the totals.
      const std::size_t clips = clips_done, frames = frames_done.load();
      if (progress && progress->report && (clips != shown_clips || frames != shown_frames)) {
        lock.unlock();  // workers must not wait on the terminal
        progress->report(clips, frames);
        lock.lock();
        shown_clips = clips;
        shown_frames = frames;
      }
      if (clips == count) break;
      changed.wait_for(lock, interval);
    }
  }  // the pool joins here

  for (std::size_t i = 0; i < count; ++i) {
    if (exceptions[i]) std::rethrow_exception(exceptions[i]);
    if (errors[i]) return *errors[i];
  }
  return baked;
}

}  // namespace ikg
