// Stream: records many dispatches, with the barriers between them, into one command buffer
// and submits it once (a submit costs ~50 us on lavapipe, a further dispatch ~30 us).
// Optional timestamp queries give each labelled dispatch its device time.
//
//   auto s = Stream::Create(ctx, {.timestamps = true}).value();
//   s->Dispatch(*kernel, {a, b, out}, push, groups_x, groups_y, groups_z, "gemm");
//   POMONA_TRY(s->Run());
//
// Recording never fails by itself: the first problem (a binding out of range, say) is kept
// and returned by Submit()/Run().
//
// The barrier rule every multi-dispatch op relies on: each Dispatch/Copy/Fill is ordered after
// every command recorded before it in the stream whose accesses meet its own: one
// compute+transfer memory barrier goes before a command that reads or writes a byte range an
// earlier, not yet barriered command wrote, or writes a range one read. The accesses come from
// the bindings (each binding's range, read or written as the shader declares it: `readonly`,
// `writeonly`, sampled texel buffers; runtime/spirv_reflect.h), a copy's source and destination,
// a fill's destination and an indirect dispatch's arguments. Wait() makes all writes visible to
// the host. So an op may hand data from one dispatch to the next through any buffer, but within
// one dispatch workgroups never read what other workgroups write, except through atomics
// (coord_hash inserts, voxel bounds). Synchronization validation (on with POMONA_VALIDATION)
// checks the barriers on any device; lavapipe runs dispatches in order and cannot show a
// missing one by itself.
#pragma once
#include <vulkan/vulkan.h>

#include <chrono>
#include <functional>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/dispatch.h"
#include "runtime/kernel.h"

namespace pomona {

struct StreamOptions {
  bool timestamps = false;
  uint32_t max_timestamps = 4096;
};

class Stream {
 public:
  static Result<std::unique_ptr<Stream>> Create(std::shared_ptr<Context> ctx, StreamOptions opts = {});
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  // Records one dispatch. A barrier orders it after everything recorded before.
  void Dispatch(const Kernel& k, std::initializer_list<BufferView> bindings, const void* push,
                uint32_t push_bytes, uint32_t gx, uint32_t gy = 1, uint32_t gz = 1, const char* label = nullptr) {
    Dispatch(k, std::span<const BufferView>(bindings.begin(), bindings.size()), push, push_bytes, gx, gy, gz, label);
  }
  void Dispatch(const Kernel& k, std::span<const BufferView> bindings, const void* push, uint32_t push_bytes,
                uint32_t gx, uint32_t gy, uint32_t gz, const char* label);
  template <typename P>
  void Dispatch(const Kernel& k, std::initializer_list<BufferView> bindings, const P& push, uint32_t gx,
                uint32_t gy = 1, uint32_t gz = 1, const char* label = nullptr) {
    Dispatch(k, bindings, &push, sizeof(P), gx, gy, gz, label);
  }
  template <typename P>
  void Dispatch(const Kernel& k, std::initializer_list<BufferView> bindings, const P& push, Grid g, const char* label) {
    Dispatch(k, bindings, &push, sizeof(P), g.x, g.y, 1, label);
  }
  // One dispatch whose workgroup counts (3 uint32: x, y, z) a dispatch recorded before wrote
  // into `args` at `offset`: sized by a count only the device knows (a list's length), so no
  // workgroup runs past it (llvmpipe runs a returned invocation's code masked, not skipped).
  void DispatchIndirect(const Kernel& k, std::initializer_list<BufferView> bindings, const void* push,
                        uint32_t push_bytes, const Buffer& args, uint64_t offset, const char* label = nullptr) {
    DispatchIndirect(k, std::span<const BufferView>(bindings.begin(), bindings.size()), push, push_bytes, args, offset,
                     label);
  }
  void DispatchIndirect(const Kernel& k, std::span<const BufferView> bindings, const void* push, uint32_t push_bytes,
                        const Buffer& args, uint64_t offset, const char* label);
  template <typename P>
  void DispatchIndirect(const Kernel& k, std::initializer_list<BufferView> bindings, const P& push, const Buffer& args,
                        uint64_t offset, const char* label) {
    DispatchIndirect(k, bindings, &push, sizeof(P), args, offset, label);
  }
  // Native CPU backend: records one host task (an op's native implementation); tasks run in
  // recording order at Submit, each free to use ctx.pool(). On Vulkan streams it is an error.
  void Host(std::function<void()> task, const char* label);
  bool native() const { return ctx_->native(); }
  Context& context() const { return *ctx_; }
  void Copy(const Buffer& src, uint64_t src_off, Buffer& dst, uint64_t dst_off, uint64_t bytes);
  // Many byte ranges from src to dst in one command (dst ranges must not overlap), e.g. a
  // gather of rows: one barrier and one vkCmdCopyBuffer whatever the count.
  struct CopyRegion {
    uint64_t src_off, dst_off, bytes;
  };
  void Copy(const Buffer& src, Buffer& dst, const std::vector<CopyRegion>& regions);
  // The first `bytes` of dst (whole words; all of it by default) set to `word`.
  void Fill(Buffer& dst, uint32_t word, uint64_t bytes = UINT64_MAX);
  // Transfers in the stream, so that a batch of work is one submit and one wait on any device:
  // Upload copies `bytes` of `src` now, into the stream's staging area (host-visible blocks,
  // grown on demand and kept across Reset), and records their copy into dst at `offset`;
  // Download records the copy of src's bytes into the stream's readback area and writes them to
  // `dst` (which must stay valid) at Wait. Both are ordered like any other command: a download
  // after the dispatch that wrote its range, an upload before the one that reads it.
  void Upload(const void* src, uint64_t bytes, Buffer& dst, uint64_t offset = 0);
  void Download(const Buffer& src, uint64_t offset, uint64_t bytes, void* dst);

  // Lanes: independent sequences of commands (chunks of pairs in disjoint rows of the same
  // buffers, say) recorded one lane after another and issued interleaved: every lane's first
  // command, then every lane's second, and so on. Each lane keeps its own order, and the barrier
  // rule above still holds for the interleaved order, so lanes that run the same steps share
  // each step's barrier instead of paying one per lane. Dispatches, host tasks, copies and
  // fills may be recorded in lanes; uploads, downloads and phases may not. On Vulkan, a lane that
  // reads or writes a range another lane wrote is reported at Submit (the lanes were not
  // independent, and interleaving them would change what they compute).
  // On the native backend, with at least twice as many lanes as the pool has threads, the
  // lanes run at once instead: each pool thread takes whole lanes and runs their tasks in order
  // (each op inline on that thread), so that a lane's rows stay in its core's caches and no op
  // waits for the others' threads; with timestamps, each task's time is kept (summed over the
  // threads, not wall time).
  void BeginLanes();
  void NextLane();  // the commands recorded from here on go to a new lane
  void EndLanes();  // issues the lanes' commands

  // Keeps `p` (a buffer an op replaced by a larger one while recording, say) alive until the
  // stream is reset or destroyed, since recorded commands may still use it.
  void Keep(std::shared_ptr<const void> p) { kept_.push_back(std::move(p)); }

  Status Submit();
  Status Wait();
  Status Run() {  // Submit + Wait
    POMONA_TRY(Submit());
    return Wait();
  }
  // Ready to record again (keeps its pools).
  Status Reset();

  uint32_t dispatches() const { return dispatches_; }
  // What was recorded since the last Reset: dispatches, barriers, copies and fills.
  // staged_bytes: what Upload and Download moved through the staging area.
  struct Counters {
    uint32_t dispatches = 0, barriers = 0, copies = 0, fills = 0;
    uint64_t staged_bytes = 0;
  };
  Counters counters() const { return {dispatches_, barriers_, copies_, fills_, staged_bytes_}; }
  // After Wait(): device time of each labelled dispatch, in recording order.
  std::vector<KernelTiming> timings() const { return timings_; }
  bool timed() const { return opts_.timestamps; }
  // Native: a host task that ran streams of its own adds their timings to this stream's.
  void AddTimings(const std::vector<KernelTiming>& t) { timings_.insert(timings_.end(), t.begin(), t.end()); }

  // Names the commands recorded from here on (until the next Phase, or Submit) as one phase,
  // for a time split of a stream that carries several stages (the matcher's encoder and
  // transformer): on the native backend the host clock around its tasks, on Vulkan two
  // timestamps around its commands (devices without timestamps report no phases). At most
  // kMaxPhases; after Wait(), phases() gives each one's milliseconds in recording order.
  static constexpr uint32_t kMaxPhases = 8;
  void Phase(const char* name);
  const std::vector<KernelTiming>& phases() const { return phase_ms_; }

 private:
  Stream() = default;
  Status Begin();
  // Forgets what was recorded: accesses, counters, staging offsets, timings, the problem noted.
  void ClearRecorded();
  // A byte range of one buffer that a recorded command reads or writes.
  struct Range {
    VkBuffer buffer;
    uint64_t lo, hi;
  };
  // Checks and binds a dispatch's pipeline, descriptor set and push constants, after a barrier
  // where its accesses (and `also_reads`, an indirect dispatch's arguments) need one.
  bool Bind(const Kernel& k, std::span<const BufferView> bindings, const void* push, uint32_t push_bytes,
            const Range* also_reads = nullptr);
  // In lanes: the command for EndLanes to issue, true (the caller records nothing now).
  bool Defer(std::function<void()> command);
  VkDescriptorSet AllocateSet(VkDescriptorSetLayout layout);
  // Puts a barrier before the next command where it reads or writes what an earlier command
  // since the last barrier wrote, or writes what one read; then notes its accesses.
  void Order(const std::vector<Range>& reads, const std::vector<Range>& writes);
  void Stamp(const char* label);
  void DestroyViews();
  void Note(std::string problem) {
    if (problem_.empty()) problem_ = std::move(problem);
  }

  std::shared_ptr<Context> ctx_;
  StreamOptions opts_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool queries_ = VK_NULL_HANDLE;
  VkQueryPool phase_queries_ = VK_NULL_HANDLE;  // kMaxPhases + 1 timestamps (Phase)
  std::vector<VkDescriptorPool> set_pools_;
  std::vector<VkBufferView> views_;  // texel bindings' views, kept until the stream is reset
  size_t set_pool_in_use_ = 0;
  bool recording_ = false, submitted_ = false;
  std::vector<Range> reads_, writes_;  // accesses since the last barrier
  uint32_t dispatches_ = 0, barriers_ = 0, copies_ = 0, fills_ = 0;
  uint64_t staged_bytes_ = 0;
  // Staging: blocks of one use, filled from the front, all reused after Reset.
  struct StagingArea {
    std::vector<std::unique_ptr<Buffer>> blocks;
    size_t block = 0;   // the block being filled
    uint64_t used = 0;  // bytes of it taken
  };
  // `bytes` of the area (16-byte aligned): the block and the offset in it, or null on failure.
  Buffer* Stage(StagingArea& area, MemoryUse use, uint64_t bytes, uint64_t* offset);
  StagingArea uploads_, readbacks_;
  struct PendingRead {
    const Buffer* block;
    uint64_t offset, bytes;
    void* dst;
  };
  std::vector<PendingRead> pending_reads_;  // filled at Wait
  uint32_t stamps_ = 0;
  std::vector<std::string> stamp_labels_;  // label of the dispatch ending at stamp i (i >= 1)
  std::vector<KernelTiming> timings_;
  std::vector<std::string> phase_names_;
  std::vector<std::chrono::steady_clock::time_point> phase_starts_;  // native: set by the phases' tasks
  std::vector<KernelTiming> phase_ms_;
  // Phase bookkeeping at Submit (the end of the last phase) and Wait (the durations).
  void EndPhases();
  std::string problem_;
  struct HostTask {
    std::function<void()> run;
    const char* label;
  };
  std::vector<HostTask> tasks_;  // native CPU backend
  // Runs a host task, its time added to `timings` where timed and labelled.
  static void RunTask(HostTask& t, bool timed, std::vector<KernelTiming>& timings);
  std::vector<std::shared_ptr<const void>> kept_;
  bool in_lanes_ = false;
  std::vector<std::vector<std::function<void()>>> lanes_;
  // While EndLanes issues them (Vulkan): the lane of the command being issued, and each lane's
  // written ranges, so that a lane touching what another wrote is reported, not miscomputed.
  int issuing_lane_ = -1;
  struct LaneWrite {
    uint64_t lo, hi;
    int lane;
  };
  std::unordered_map<VkBuffer, std::vector<LaneWrite>> lane_writes_;
  void CheckLanes(const std::vector<Range>& reads, const std::vector<Range>& writes);
};

}  // namespace pomona
