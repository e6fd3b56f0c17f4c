#include "ikg/runtime/work_queue.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <utility>

namespace ikg {

bool WorkQueue::later(const Entry& a, const Entry& b) {
  return a.order != b.order ? a.order > b.order : a.sequence > b.sequence;
}

void WorkQueue::push(std::uint64_t order, Task task) {
  {
    std::lock_guard lock(mutex_);
    heap_.push_back(Entry{order, pushed_++, std::move(task)});
    std::push_heap(heap_.begin(), heap_.end(), later);
  }
  ready_.notify_one();
}

std::size_t WorkQueue::finished() const {
  std::lock_guard lock(mutex_);
  return finished_;
}

void WorkQueue::work() {
  if (thread_start_) {
    try {
      thread_start_();
    } catch (...) {
      {
        std::lock_guard lock(mutex_);
        if (!exception_) exception_ = std::current_exception();
        stopped_ = true;
      }
      ready_.notify_all();
      changed_.notify_one();
    }
  }
  std::unique_lock lock(mutex_);
  while (true) {
    // Done when nothing is queued and nothing running could still push.
    ready_.wait(lock, [this] { return stopped_ || !heap_.empty() || running_ == 0; });
    if (stopped_ || heap_.empty()) break;
    std::pop_heap(heap_.begin(), heap_.end(), later);
    Task task = std::move(heap_.back().task);
    heap_.pop_back();
    ++running_;
    lock.unlock();
    std::exception_ptr thrown;
    try {
      task();
    } catch (...) {
      thrown = std::current_exception();
    }
    task = nullptr;  // its captures are released outside the lock
    lock.lock();
    --running_;
    ++finished_;
    if (thrown && !exception_) {
      exception_ = thrown;
      stopped_ = true;
    }
    // Idle workers wait for a push or for the last running task: either may end the run.
    const bool done = stopped_ || (heap_.empty() && running_ == 0);
    if (stopped_ || running_ == 0) ready_.notify_all();
    // Without progress to draw the caller sleeps until the end: a wake-up per task cost a
    // context switch on a core that a worker needed.
    if (watched_ || done) changed_.notify_one();
  }
}

void WorkQueue::run(int threads, const std::function<void()>& on_wait, double interval_seconds) {
  {
    std::lock_guard lock(mutex_);
    stopped_ = false;
    exception_ = nullptr;
    watched_ = static_cast<bool>(on_wait);
  }
  {
    std::vector<std::jthread> pool;
    const int count = std::max(threads, 1);
    pool.reserve(count);
    for (int t = 0; t < count; ++t) pool.emplace_back([this] { work(); });

    const auto interval = std::chrono::duration<double>(interval_seconds);
    std::unique_lock lock(mutex_);
    std::size_t seen = finished_;
    while (true) {
      const bool done = stopped_ || (heap_.empty() && running_ == 0);
      if (on_wait) {
        lock.unlock();  // workers must not wait on the terminal
        on_wait();
        lock.lock();
      }
      if (done) break;
      if (on_wait) {
        changed_.wait_for(lock, interval, [&] { return finished_ != seen; });
      } else {
        changed_.wait(lock, [&] { return stopped_ || (heap_.empty() && running_ == 0); });
      }
      seen = finished_;
    }
  }  // the pool joins here

  std::lock_guard lock(mutex_);
  heap_.clear();  // what a stop left unstarted
  if (exception_) std::rethrow_exception(std::exchange(exception_, nullptr));
}

}  // namespace ikg
