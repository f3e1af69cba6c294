#include "runtime/thread_pool.h"

#include <algorithm>
#include <atomic>

namespace pomona {

namespace {
thread_local bool t_in_pool = false;
}

ThreadPool::ThreadPool(unsigned threads) {
  for (unsigned i = 1; i < std::max(threads, 1u); ++i)
    workers_.emplace_back([this] {
      t_in_pool = true;
      uint64_t seen = 0;
      for (;;) {
        std::unique_lock<std::mutex> lock(mu_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        ++busy_;
        lock.unlock();
        Work(seen);
        lock.lock();
        if (--busy_ == 0) done_.notify_all();
      }
    });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::Work(uint64_t generation) {
  for (;;) {
    uint64_t b;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (generation != generation_ || next_ >= n_) return;
      b = next_;
      next_ = std::min(n_, next_ + chunk_);
    }
    (*job_)(b, std::min(n_, b + chunk_));
  }
}

void ThreadPool::ParallelFor(uint64_t n, uint64_t grain, const std::function<void(uint64_t, uint64_t)>& fn) {
  if (n == 0) return;
  grain = std::max<uint64_t>(grain, 1);
  if (workers_.empty() || t_in_pool || n <= grain) return fn(0, n);
  // A few chunks per thread balance uneven rows without much locking.
  const uint64_t chunk = std::max(grain, (n + 4 * size() - 1) / (4 * size()));
  uint64_t gen;
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = &fn, n_ = n, chunk_ = chunk, next_ = 0;
    gen = ++generation_;
  }
  wake_.notify_all();
  t_in_pool = true;
  Work(gen);
  t_in_pool = false;
  std::unique_lock<std::mutex> lock(mu_);
  done_.wait(lock, [&] { return busy_ == 0 && next_ >= n_; });
  job_ = nullptr;
}

void ForEachOnCores(size_t n, const std::function<void(size_t)>& fn) {
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (size_t i; (i = next++) < n;) fn(i);
  };
  const size_t workers = std::min<size_t>(n, std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> threads;
  for (size_t t = 1; t < workers; ++t) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
}

}  // namespace pomona
