// WorkQueue: every task and every task it pushes runs once, lowest order first, on any thread
// count.
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <functional>
#include <mutex>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "ikg/runtime/work_queue.h"

using ikg::WorkQueue;

namespace {

// A random forest of tasks: task k pushes its children when it runs, with random orders.
struct Forest {
  std::vector<std::vector<int>> children;
  std::vector<std::uint64_t> order;
  std::vector<int> roots;
};

Forest random_forest(std::mt19937& rng, int size) {
  Forest f;
  f.children.resize(size);
  f.order.resize(size);
  std::uniform_int_distribution<std::uint64_t> order(0, 20);
  for (int k = 0; k < size; ++k) {
    f.order[k] = order(rng);
    if (k == 0 || rng() % 4 == 0)
      f.roots.push_back(k);
    else
      f.children[std::uniform_int_distribution<int>(0, k - 1)(rng)].push_back(k);
  }
  return f;
}

}  // namespace

TEST_CASE("WorkQueue runs every task and every task it pushes exactly once, for any thread count",
          "[runtime][work_queue]") {
  std::mt19937 rng(7);
  for (int draw = 0; draw < 40; ++draw) {
    const Forest f = random_forest(rng, 1 + static_cast<int>(rng() % 300));
    for (int threads : {1, 2, 3, 8}) {
      CAPTURE(draw, threads);
      WorkQueue queue;
      std::vector<std::atomic<int>> runs(f.children.size());
      std::function<void(int)> run_task = [&](int k) {
        ++runs[k];
        for (int c : f.children[k]) queue.push(f.order[c], [&, c] { run_task(c); });
      };
      for (int r : f.roots) queue.push(f.order[r], [&, r] { run_task(r); });
      queue.run(threads);
      int wrong = 0;
      for (const auto& n : runs) wrong += n.load() != 1;
      CHECK(wrong == 0);
      CHECK(queue.finished() == f.children.size());
    }
  }
}

TEST_CASE("WorkQueue on one thread runs the lowest order first, ties in push order",
          "[runtime][work_queue]") {
  std::mt19937 rng(11);
  for (int draw = 0; draw < 20; ++draw) {
    const Forest f = random_forest(rng, 200);
    WorkQueue queue;
    std::vector<std::pair<std::uint64_t, int>> ran;  // (order, task) as run
    // What was queued when each task started: it must have had the lowest (order, push) of all.
    std::vector<std::pair<std::uint64_t, std::uint64_t>> queued;  // (order, push number)
    std::uint64_t pushes = 0;
    int violations = 0;
    std::function<void(int, std::uint64_t)> run_task = [&](int k, std::uint64_t push) {
      const auto me = std::pair{f.order[k], push};
      for (const auto& q : queued) violations += q < me;
      std::erase(queued, me);
      ran.emplace_back(f.order[k], k);
      for (int c : f.children[k]) {
        const std::uint64_t p = pushes++;
        queued.emplace_back(f.order[c], p);
        queue.push(f.order[c], [&, c, p] { run_task(c, p); });
      }
    };
    for (int r : f.roots) {
      const std::uint64_t p = pushes++;
      queued.emplace_back(f.order[r], p);
      queue.push(f.order[r], [&, r, p] { run_task(r, p); });
    }
    queue.run(1);
    CHECK(violations == 0);
    CHECK(ran.size() == f.children.size());
  }
}

TEST_CASE("WorkQueue calls on_wait on the calling thread, last after every task",
          "[runtime][work_queue]") {
  WorkQueue queue;
  std::atomic<int> done{0};
  for (int k = 0; k < 50; ++k)
    queue.push(k, [&] {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      ++done;
    });
  const auto caller = std::this_thread::get_id();
  int calls = 0, elsewhere = 0, last_seen = -1;
  queue.run(2, [&] {
    ++calls;
    elsewhere += std::this_thread::get_id() != caller;
    last_seen = done.load();
  });
  CHECK(calls >= 2);
  CHECK(elsewhere == 0);
  CHECK(last_seen == 50);
}

TEST_CASE("WorkQueue rethrows a task's exception after the pool joins and drops unstarted tasks",
          "[runtime][work_queue]") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    WorkQueue queue;
    std::atomic<int> ran{0};
    queue.push(0, [&] { throw std::runtime_error("boom"); });
    // On one thread nothing after the throwing task starts; on two, only what the other thread
    // started before the throw (not 100 ms of work, however the threads are scheduled).
    for (int k = 1; k <= 1000; ++k)
      queue.push(k, [&] {
        std::this_thread::sleep_for(std::chrono::microseconds(100));
        ++ran;
      });
    CHECK_THROWS_WITH(queue.run(threads), "boom");
    if (threads == 1)
      CHECK(ran.load() == 0);
    else
      CHECK(ran.load() < 1000);
    // The queue is empty and usable again.
    int after = 0;
    queue.push(0, [&] { ++after; });
    queue.run(threads);
    CHECK(after == 1);
  }
}

TEST_CASE("WorkQueue with nothing queued returns at once", "[runtime][work_queue]") {
  WorkQueue queue;
  int calls = 0;
  queue.run(4, [&] { ++calls; });
  CHECK(calls == 1);
  CHECK(queue.finished() == 0);
}

TEST_CASE("WorkQueue runs the thread-start hook once on every thread, before its first task",
          "[runtime][work_queue]") {
  for (int threads : {1, 3}) {
    CAPTURE(threads);
    WorkQueue queue;
    std::mutex mutex;
    std::set<std::thread::id> started;
    int hooks = 0;
    bool task_on_unstarted_thread = false;
    queue.on_thread_start([&] {
      std::lock_guard lock(mutex);
      ++hooks;
      started.insert(std::this_thread::get_id());
    });
    for (int k = 0; k < 200; ++k)
      queue.push(k, [&] {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
        std::lock_guard lock(mutex);
        task_on_unstarted_thread |= started.count(std::this_thread::get_id()) == 0;
      });
    queue.run(threads);
    CHECK(hooks == threads);
    CHECK(started.size() == static_cast<std::size_t>(threads));
    CHECK_FALSE(task_on_unstarted_thread);
  }
}

TEST_CASE("WorkQueue stops when a thread-start hook throws, and rethrows it",
          "[runtime][work_queue]") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    WorkQueue queue;
    std::atomic<int> ran{0};
    std::atomic<int> hooks{0};
    queue.on_thread_start([&] {
      if (hooks++ == 0) throw std::runtime_error("no setup");
    });
    for (int k = 0; k < 1000; ++k)
      queue.push(k, [&] {
        std::this_thread::sleep_for(std::chrono::microseconds(100));
        ++ran;
      });
    CHECK_THROWS_WITH(queue.run(threads), "no setup");
    CHECK(ran.load() < 1000);
  }
}
