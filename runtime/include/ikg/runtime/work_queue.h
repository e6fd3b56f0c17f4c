// WorkQueue: tasks run on a pool of threads, the lowest-ordered ready task first; tasks add tasks.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <utility>
#include <vector>

namespace ikg {

// A pipeline of dependent stages (load a file, bake its clips, write it) is a queue whose tasks
// push their successors. Running the lowest order first lets the earliest work finish first, so
// that its memory is released while later work is still only queued: with orders by input, a
// pool holds about one input per thread in flight, not every input at once.
class WorkQueue {
 public:
  using Task = std::function<void()>;

  // Adds a task; safe from any thread, also from a running task. Among queued tasks the lowest
  // `order` runs first; equal orders run in the order they were pushed.
  void push(std::uint64_t order, Task task);

  // Runs every queued task, and every task they push, on `threads` threads (at least 1), and
  // returns when none is left. The calling thread only waits: it calls `on_wait` (when given) after
  // each finished task and at least every `interval_seconds`, for progress that must be drawn on
  // one thread. A task that throws stops the queue: tasks not yet started are dropped, and the
  // first exception is rethrown here after every thread has joined.
  void run(int threads, const std::function<void()>& on_wait = {}, double interval_seconds = 0.1);

  // Runs `hook` on each thread that run() starts, before its first task: per-thread setup such as
  // reserve_thread_heap. A hook that throws stops the queue like a task.
  void on_thread_start(Task hook) { thread_start_ = std::move(hook); }

  // How many tasks have finished since construction (any thread).
  std::size_t finished() const;

 private:
  struct Entry {
    std::uint64_t order;
    std::uint64_t sequence;
    Task task;
  };
  static bool later(const Entry& a, const Entry& b);  // heap order: lowest (order, sequence) on top
  void work();

  mutable std::mutex mutex_;
  std::condition_variable ready_;    // a task was pushed, or the queue stopped
  std::condition_variable changed_;  // a task finished (wakes run()'s caller)
  std::vector<Entry> heap_;
  std::uint64_t pushed_ = 0;
  std::size_t running_ = 0;
  std::size_t finished_ = 0;
  bool stopped_ = false;
  bool watched_ = false;  // run() was given on_wait: wake it after every task
  std::exception_ptr exception_;
  Task thread_start_;
};

}  // namespace ikg
