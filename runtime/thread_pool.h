// ThreadPool: the native CPU backend's workers. ParallelFor splits [0, n) into chunks that every
// thread (the caller included) takes in turn; a ParallelFor inside a task runs inline, so ops
// may nest them freely.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace pomona {

class ThreadPool {
 public:
  explicit ThreadPool(unsigned threads);  // threads - 1 workers; the caller is the last thread
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  unsigned size() const { return static_cast<unsigned>(workers_.size()) + 1; }
  // fn(begin, end) over chunks of at least `grain` items; returns when every chunk is done.
  void ParallelFor(uint64_t n, uint64_t grain, const std::function<void(uint64_t, uint64_t)>& fn);

 private:
  void Work(uint64_t generation);
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable wake_, done_;
  const std::function<void(uint64_t, uint64_t)>* job_ = nullptr;
  uint64_t n_ = 0, chunk_ = 0, next_ = 0, generation_ = 0;
  unsigned busy_ = 0;
  bool stop_ = false;
};

// fn(i) for every i in [0, n), items taken in turn by up to one thread per core (the caller
// included), started for this call: for the host stages of a batch of captures (decoding,
// semi-global matching, AprilTag), which must not wait behind the native backend's pool.
void ForEachOnCores(size_t n, const std::function<void(size_t)>& fn);

}  // namespace pomona
