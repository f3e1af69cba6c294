// Runs jobs 0..n-1 on a few worker threads and hands their results to the calling thread in job
// order, so that a command's output is the same whatever the number of workers. `batch` runs
// one associator per worker this way: a Vulkan CPU driver (lavapipe) executes each device's
// queue on one thread, so two devices keep two cores busy; each worker's own state (its context
// and model) lives in the worker's closure.
#pragma once
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace pomona::cli {

// run(worker, job) computes a job's result on worker `worker`'s thread; consume(job, result)
// takes them in job order on the calling thread and returns false to stop: no job starts after
// that, the ones in flight finish and are dropped.
template <class R>
void RunInOrder(size_t jobs, size_t workers, const std::function<R(size_t worker, size_t job)>& run,
                const std::function<bool(size_t job, R& result)>& consume) {
  if (workers <= 1) {
    for (size_t j = 0; j < jobs; ++j) {
      R r = run(0, j);
      if (!consume(j, r)) return;
    }
    return;
  }
  std::mutex mu;
  std::condition_variable cv;
  std::map<size_t, R> done;  // finished, not yet consumed
  size_t next = 0;           // the next job to start
  bool stop = false;
  std::vector<std::thread> pool;
  for (size_t w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      for (;;) {
        size_t j;
        {
          std::lock_guard<std::mutex> lock(mu);
          if (stop || next >= jobs) return;
          j = next++;
        }
        R r = run(w, j);
        std::lock_guard<std::mutex> lock(mu);
        done.emplace(j, std::move(r));
        cv.notify_all();
      }
    });
  for (size_t consumed = 0; consumed < jobs; ++consumed) {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done.count(consumed) > 0; });
    R r = std::move(done.at(consumed));
    done.erase(consumed);
    lock.unlock();
    if (!consume(consumed, r)) {
      std::lock_guard<std::mutex> l(mu);
      stop = true;
      break;
    }
  }
  for (auto& t : pool) t.join();
}

}  // namespace pomona::cli
