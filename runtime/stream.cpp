#include "runtime/stream.h"

#include "runtime/thread_pool.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "runtime/spirv_reflect.h"

namespace pomona {

namespace {
constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kDescriptorsPerPool = kSetsPerPool * 8;
}  // namespace

Result<std::unique_ptr<Stream>> Stream::Create(std::shared_ptr<Context> ctx, StreamOptions opts) {
  std::unique_ptr<Stream> s(new Stream());
  s->ctx_ = ctx;
  s->opts_ = opts;
  s->opts_.timestamps = opts.timestamps && ctx->caps().timestamps;
  if (ctx->native()) {
    s->recording_ = true;
    return s;
  }
  VkDevice dev = ctx->device();
  VkCommandPoolCreateInfo cpci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cpci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpci.queueFamilyIndex = ctx->queue_family();
  POMONA_VK(vkCreateCommandPool(dev, &cpci, nullptr, &s->pool_), "vkCreateCommandPool");
  VkCommandBufferAllocateInfo cbai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cbai.commandPool = s->pool_;
  cbai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cbai.commandBufferCount = 1;
  POMONA_VK(vkAllocateCommandBuffers(dev, &cbai, &s->cmd_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  POMONA_VK(vkCreateFence(dev, &fci, nullptr, &s->fence_), "vkCreateFence");
  if (s->opts_.timestamps) {
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = s->opts_.max_timestamps;
    POMONA_VK(vkCreateQueryPool(dev, &qci, nullptr, &s->queries_), "vkCreateQueryPool");
  }
  if (ctx->caps().timestamps) {
    VkQueryPoolCreateInfo qci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = kMaxPhases + 1;
    POMONA_VK(vkCreateQueryPool(dev, &qci, nullptr, &s->phase_queries_), "vkCreateQueryPool");
  }
  POMONA_TRY(s->Begin());
  return s;
}

Stream::~Stream() {
  if (!ctx_ || ctx_->native()) return;
  VkDevice dev = ctx_->device();
  if (submitted_) vkWaitForFences(dev, 1, &fence_, VK_TRUE, UINT64_MAX);
  DestroyViews();
  for (auto p : set_pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
  if (phase_queries_) vkDestroyQueryPool(dev, phase_queries_, nullptr);
  if (fence_) vkDestroyFence(dev, fence_, nullptr);
  if (pool_) vkDestroyCommandPool(dev, pool_, nullptr);
}

Status Stream::Begin() {
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  POMONA_VK(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  recording_ = true;
  ClearRecorded();
  stamps_ = 0;
  stamp_labels_.clear();
  if (queries_) {
    vkCmdResetQueryPool(cmd_, queries_, 0, opts_.max_timestamps);
    Stamp(nullptr);
  }
  if (phase_queries_) vkCmdResetQueryPool(cmd_, phase_queries_, 0, kMaxPhases + 1);
  return {};
}

void Stream::ClearRecorded() {
  in_lanes_ = false;
  lanes_.clear();
  reads_.clear();
  writes_.clear();
  dispatches_ = barriers_ = copies_ = fills_ = 0;
  staged_bytes_ = 0;
  uploads_.block = readbacks_.block = 0;
  uploads_.used = readbacks_.used = 0;
  pending_reads_.clear();
  phase_names_.clear();
  phase_starts_.clear();
  timings_.clear();
  problem_.clear();
}

Status Stream::Reset() {
  if (ctx_->native()) {
    tasks_.clear();
    ClearRecorded();
    recording_ = true;
    submitted_ = false;
    return {};
  }
  if (submitted_) POMONA_TRY(Wait());
  if (recording_) vkEndCommandBuffer(cmd_);
  POMONA_VK(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
  for (auto p : set_pools_) vkResetDescriptorPool(ctx_->device(), p, 0);
  set_pool_in_use_ = 0;
  DestroyViews();
  kept_.clear();
  return Begin();
}

void Stream::DestroyViews() {
  for (auto v : views_) vkDestroyBufferView(ctx_->device(), v, nullptr);
  views_.clear();
}

VkDescriptorSet Stream::AllocateSet(VkDescriptorSetLayout layout) {
  VkDevice dev = ctx_->device();
  for (;;) {
    if (set_pool_in_use_ == set_pools_.size()) {
      const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kDescriptorsPerPool},
                                            {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kDescriptorsPerPool},
                                            {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kDescriptorsPerPool}};
      VkDescriptorPoolCreateInfo dpci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
      dpci.maxSets = kSetsPerPool;
      dpci.poolSizeCount = 3;
      dpci.pPoolSizes = sizes;
      VkDescriptorPool p = VK_NULL_HANDLE;
      if (vkCreateDescriptorPool(dev, &dpci, nullptr, &p) != VK_SUCCESS) return VK_NULL_HANDLE;
      set_pools_.push_back(p);
    }
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = set_pools_[set_pool_in_use_];
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkResult r = vkAllocateDescriptorSets(dev, &ai, &set);
    if (r == VK_SUCCESS) return set;
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL) return VK_NULL_HANDLE;
    ++set_pool_in_use_;  // this pool is full: move to the next one
  }
}

void Stream::CheckLanes(const std::vector<Range>& reads, const std::vector<Range>& writes) {
  auto clash = [&](const Range& r) {
    auto it = lane_writes_.find(r.buffer);
    if (it == lane_writes_.end()) return false;
    return std::any_of(it->second.begin(), it->second.end(),
                       [&](const LaneWrite& w) { return w.lane != issuing_lane_ && w.lo < r.hi && r.lo < w.hi; });
  };
  for (const auto* set : {&reads, &writes})
    for (const auto& r : *set)
      if (clash(r)) return Note("Stream lanes are not independent: lane " + std::to_string(issuing_lane_) +
                                " touches bytes another lane wrote");
  for (const auto& w : writes) lane_writes_[w.buffer].push_back({w.lo, w.hi, issuing_lane_});
}

void Stream::Order(const std::vector<Range>& reads, const std::vector<Range>& writes) {
  if (issuing_lane_ >= 0) CheckLanes(reads, writes);
  const auto meets = [](const std::vector<Range>& seen, const Range& r) {
    return std::any_of(seen.begin(), seen.end(),
                       [&](const Range& x) { return x.buffer == r.buffer && x.lo < r.hi && r.lo < x.hi; });
  };
  bool hazard = false;
  for (const auto& r : reads) hazard = hazard || meets(writes_, r);
  for (const auto& w : writes) hazard = hazard || meets(writes_, w) || meets(reads_, w);
  if (hazard) {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    // Writes made visible to later reads and writes; a write after a read needs only the
    // execution dependency.
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT |
                       VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
    // Indirect dispatches read their sizes at DRAW_INDIRECT: after earlier writes, before later ones.
    const VkPipelineStageFlags all =
        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT;
    vkCmdPipelineBarrier(cmd_, all, all, 0, 1, &mb, 0, nullptr, 0, nullptr);
    ++barriers_;
    reads_.clear();
    writes_.clear();
  }
  reads_.insert(reads_.end(), reads.begin(), reads.end());
  writes_.insert(writes_.end(), writes.begin(), writes.end());
}

void Stream::Phase(const char* name) {
  if (in_lanes_) return Note("Stream::Phase inside lanes");
  if (!recording_) return Note("Stream::Phase after Submit without Reset");
  if (phase_names_.size() >= kMaxPhases) return Note("Stream::Phase: more than " + std::to_string(kMaxPhases) + " phases");
  const size_t i = phase_names_.size();
  phase_names_.push_back(name);
  if (ctx_->native()) {
    phase_starts_.resize(kMaxPhases + 1);
    tasks_.push_back({[this, i] { phase_starts_[i] = std::chrono::steady_clock::now(); }, nullptr});
  } else if (phase_queries_) {
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, phase_queries_, uint32_t(i));
  }
}

void Stream::EndPhases() {
  const uint32_t n = uint32_t(phase_names_.size());
  if (!n) return;
  if (ctx_->native()) {
    phase_starts_[n] = std::chrono::steady_clock::now();
    for (uint32_t i = 0; i < n; ++i)
      phase_ms_.push_back({phase_names_[i], std::chrono::duration<double, std::milli>(phase_starts_[i + 1] - phase_starts_[i]).count()});
    return;
  }
  if (!phase_queries_) return;
  uint64_t t[kMaxPhases + 1];
  if (vkGetQueryPoolResults(ctx_->device(), phase_queries_, 0, n + 1, sizeof(t), t, 8,
                            VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT) != VK_SUCCESS)
    return;
  const double period = ctx_->caps().timestamp_period_ns;
  for (uint32_t i = 0; i < n; ++i) phase_ms_.push_back({phase_names_[i], double(t[i + 1] - t[i]) * period * 1e-6});
}

void Stream::Stamp(const char* label) {
  if (!queries_ || stamps_ >= opts_.max_timestamps) return;
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries_, stamps_++);
  stamp_labels_.push_back(label ? label : "");
}

bool Stream::Defer(std::function<void()> command) {
  if (!in_lanes_) return false;
  if (lanes_.empty()) lanes_.emplace_back();
  lanes_.back().push_back(std::move(command));
  return true;
}

void Stream::BeginLanes() {
  if (in_lanes_) return Note("Stream::BeginLanes inside lanes");
  in_lanes_ = true;
  lanes_.clear();
}

void Stream::NextLane() {
  if (!in_lanes_) return Note("Stream::NextLane outside lanes");
  lanes_.emplace_back();
}

void Stream::RunTask(HostTask& t, bool timed, std::vector<KernelTiming>& timings) {
  const auto t0 = std::chrono::steady_clock::now();
  t.run();
  if (timed && t.label)
    timings.push_back({t.label, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()});
}

void Stream::EndLanes() {
  if (!in_lanes_) return Note("Stream::EndLanes outside lanes");
  in_lanes_ = false;
  auto lanes = std::move(lanes_);
  lanes_.clear();
  if (ctx_->native() && ctx_->pool().size() > 1 && lanes.size() >= 2 * size_t{ctx_->pool().size()}) {
    // Each lane's commands record into a task list of its own; one task runs the lists.
    auto lists = std::make_shared<std::vector<std::vector<HostTask>>>(lanes.size());
    std::vector<HostTask> before;
    std::swap(before, tasks_);
    for (size_t l = 0; l < lanes.size(); ++l) {
      for (auto& command : lanes[l]) command();
      std::swap((*lists)[l], tasks_);
    }
    std::swap(before, tasks_);
    const bool timed = opts_.timestamps;
    ThreadPool& pool = ctx_->pool();
    tasks_.push_back({[this, lists, timed, &pool] {
                        std::vector<std::vector<KernelTiming>> times(lists->size());
                        pool.ParallelFor(lists->size(), 1, [&](uint64_t l0, uint64_t l1) {
                          for (uint64_t l = l0; l < l1; ++l)
                            for (auto& t : (*lists)[l]) RunTask(t, timed, times[l]);
                        });
                        for (const auto& v : times) timings_.insert(timings_.end(), v.begin(), v.end());
                      },
                      nullptr});
    return;
  }
  size_t longest = 0;
  for (const auto& l : lanes) longest = std::max(longest, l.size());
  lane_writes_.clear();
  for (size_t k = 0; k < longest; ++k)
    for (size_t l = 0; l < lanes.size(); ++l)
      if (k < lanes[l].size()) {
        issuing_lane_ = int(l);
        lanes[l][k]();
      }
  issuing_lane_ = -1;
  lane_writes_.clear();
}

namespace {
// A dispatch's push constants and bindings, kept for a lane's later issue.
std::vector<uint8_t> PushCopy(const void* push, uint32_t bytes) {
  const auto* p = static_cast<const uint8_t*>(push);
  return p ? std::vector<uint8_t>(p, p + bytes) : std::vector<uint8_t>();
}
}  // namespace

void Stream::Dispatch(const Kernel& k, std::span<const BufferView> bindings, const void* push, uint32_t push_bytes,
                      uint32_t gx, uint32_t gy, uint32_t gz, const char* label) {
  if (in_lanes_) {
    Defer([this, &k, b = std::vector<BufferView>(bindings.begin(), bindings.end()), p = PushCopy(push, push_bytes),
           push_bytes, gx, gy, gz, label] { Dispatch(k, b, p.empty() ? nullptr : p.data(), push_bytes, gx, gy, gz, label); });
    return;
  }
  if (!recording_) return Note("Stream::Dispatch after Submit without Reset");
  const auto& spec = k.spec();
  const auto& caps = ctx_->caps();
  if (gx > caps.max_workgroup_count[0] || gy > caps.max_workgroup_count[1] || gz > caps.max_workgroup_count[2])
    return Note(spec.shader + ": dispatch of " + std::to_string(gx) + "x" + std::to_string(gy) + "x" +
                std::to_string(gz) + " workgroups exceeds the device's maximum");
  if (gx == 0 || gy == 0 || gz == 0) return;  // nothing to do
  if (!Bind(k, bindings, push, push_bytes)) return;
  vkCmdDispatch(cmd_, gx, gy, gz);
  ++dispatches_;
  Stamp(label ? label : spec.shader.c_str());
}

void Stream::DispatchIndirect(const Kernel& k, std::span<const BufferView> bindings, const void* push,
                              uint32_t push_bytes, const Buffer& args, uint64_t offset, const char* label) {
  if (in_lanes_) {
    Defer([this, &k, b = std::vector<BufferView>(bindings.begin(), bindings.end()), p = PushCopy(push, push_bytes),
           push_bytes, &args, offset, label] {
      DispatchIndirect(k, b, p.empty() ? nullptr : p.data(), push_bytes, args, offset, label);
    });
    return;
  }
  if (!recording_) return Note("Stream::DispatchIndirect after Submit without Reset");
  const auto& spec = k.spec();
  if (offset % 4 || offset + 12 > args.bytes())
    return Note(spec.shader + ": indirect arguments at byte " + std::to_string(offset) + " are outside their buffer");
  const Range sizes{args.handle(), offset, offset + 12};
  if (!Bind(k, bindings, push, push_bytes, &sizes)) return;
  vkCmdDispatchIndirect(cmd_, args.handle(), offset);
  ++dispatches_;
  Stamp(label ? label : spec.shader.c_str());
}

bool Stream::Bind(const Kernel& k, std::span<const BufferView> bindings, const void* push, uint32_t push_bytes,
                  const Range* also_reads) {
  const auto& spec = k.spec();
  auto fail = [&](std::string problem) {
    Note(std::move(problem));
    return false;
  };
  if (ctx_->native()) return fail(spec.shader + ": this op has no native CPU implementation yet");
  if (bindings.size() != spec.bindings)
    return fail(spec.shader + ": " + std::to_string(bindings.size()) + " bindings given, " +
                std::to_string(spec.bindings) + " expected");
  if (push_bytes != spec.push_constant_bytes)
    return fail(spec.shader + ": push constants of " + std::to_string(push_bytes) + " bytes, " +
                std::to_string(spec.push_constant_bytes) + " expected");
  const auto& caps = ctx_->caps();
  VkDescriptorSet set = AllocateSet(k.set_layout());
  if (!set) return fail(spec.shader + ": descriptor set allocation failed");
  std::vector<VkDescriptorBufferInfo> infos;
  std::vector<VkBufferView> views(bindings.size(), VK_NULL_HANDLE);
  infos.reserve(bindings.size());
  std::vector<Range> read_ranges, write_ranges;
  if (also_reads) read_ranges.push_back(*also_reads);
  const auto note_access = [&](uint32_t i, uint64_t lo, uint64_t bytes) {
    const Range r{bindings.begin()[i].buffer->handle(), lo, lo + bytes};
    if (k.access(i) & kAccessRead) read_ranges.push_back(r);
    if (k.access(i) & kAccessWrite) write_ranges.push_back(r);
  };
  for (const auto& b : bindings) {
    if (!b.buffer) return fail(spec.shader + ": null buffer binding");
    uint64_t range = b.range == VK_WHOLE_SIZE ? b.buffer->bytes() - b.offset : b.range;
    const uint32_t i = static_cast<uint32_t>(infos.size());
    if (const VkFormat f = spec.texel_format(i); f != VK_FORMAT_UNDEFINED) {
      const uint64_t texel = TexelBytes(f), elements = std::max<uint64_t>(range / texel, 1);
      if (b.offset % std::max<uint64_t>(caps.min_texel_buffer_offset_alignment, 1))
        return fail(spec.shader + ": texel binding offset " + std::to_string(b.offset) + " is not aligned");
      if (elements > caps.max_texel_buffer_elements)
        return fail(spec.shader + ": texel binding of " + std::to_string(elements) +
                    " texels exceeds maxTexelBufferElements (" + std::to_string(caps.max_texel_buffer_elements) +
                    "); the kernel must split it");
      // (a view of one texel may reach into the 16 bytes every buffer has at least)
      if (b.offset + elements * texel > std::max<uint64_t>(b.buffer->bytes(), 16))
        return fail(spec.shader + ": binding overruns its buffer");
      VkBufferViewCreateInfo vci{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
      vci.buffer = b.buffer->handle();
      vci.format = f;
      vci.offset = b.offset;
      vci.range = elements * texel;
      if (vkCreateBufferView(ctx_->device(), &vci, nullptr, &views[i]) != VK_SUCCESS)
        return fail(spec.shader + ": vkCreateBufferView failed");
      views_.push_back(views[i]);
      infos.push_back({});
      note_access(i, b.offset, elements * texel);
      continue;
    }
    const uint64_t align = std::max<uint64_t>(caps.min_storage_buffer_offset_alignment, 1);
    if (b.offset % align)
      return fail(spec.shader + ": binding offset " + std::to_string(b.offset) + " is not a multiple of " +
                  std::to_string(align));
    if (range > ctx_->storage_range())
      return fail(spec.shader + ": binding of " + std::to_string(range) + " bytes exceeds maxStorageBufferRange (" +
                  std::to_string(ctx_->storage_range()) + "); the kernel must split it");
    if (b.offset + range > b.buffer->bytes()) return fail(spec.shader + ": binding overruns its buffer");
    infos.push_back({b.buffer->handle(), b.offset, std::max<uint64_t>(range, 4)});
    note_access(i, b.offset, std::max<uint64_t>(range, 4));
  }
  std::vector<VkWriteDescriptorSet> writes(infos.size());
  for (uint32_t i = 0; i < infos.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    if (views[i]) {
      writes[i].descriptorType = spec.descriptor_type(i);
      writes[i].pTexelBufferView = &views[i];
    } else {
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(ctx_->device(), static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);

  Order(read_ranges, write_ranges);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, k.layout(), 0, 1, &set, 0, nullptr);
  if (push_bytes) vkCmdPushConstants(cmd_, k.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes, push);
  return true;
}

void Stream::Host(std::function<void()> task, const char* label) {
  if (in_lanes_) {
    Defer([this, task = std::move(task), label]() mutable { Host(std::move(task), label); });
    return;
  }
  if (!recording_) return Note("Stream::Host after Submit without Reset");
  if (!ctx_->native()) return Note(std::string(label ? label : "host task") + ": host task on a Vulkan stream");
  tasks_.push_back({std::move(task), label});
  ++dispatches_;
}

void Stream::Copy(const Buffer& src, uint64_t src_off, Buffer& dst, uint64_t dst_off, uint64_t bytes) {
  Copy(src, dst, {{src_off, dst_off, bytes}});
}

void Stream::Copy(const Buffer& src, Buffer& dst, const std::vector<CopyRegion>& regions) {
  if (in_lanes_) {
    Defer([this, &src, &dst, regions] { Copy(src, dst, regions); });
    return;
  }
  if (!recording_) return Note("Stream::Copy after Submit without Reset");
  std::vector<VkBufferCopy> r;
  r.reserve(regions.size());
  for (const auto& x : regions)
    if (x.bytes) r.push_back({x.src_off, x.dst_off, x.bytes});
  if (r.empty()) return;
  if (ctx_->native()) {
    for (const auto& x : r)
      if (x.srcOffset + x.size > src.bytes() || x.dstOffset + x.size > dst.bytes())
        return Note("Stream::Copy: a region overruns its buffer");
    tasks_.push_back({[&src, &dst, r] {
                        for (const auto& x : r)
                          std::memcpy(static_cast<char*>(dst.host()) + x.dstOffset,
                                      static_cast<const char*>(src.host()) + x.srcOffset, x.size);
                      },
                      nullptr});
    return;
  }
  std::vector<Range> reads, writes;
  for (const auto& x : r) {
    reads.push_back({src.handle(), x.srcOffset, x.srcOffset + x.size});
    writes.push_back({dst.handle(), x.dstOffset, x.dstOffset + x.size});
  }
  Order(reads, writes);
  vkCmdCopyBuffer(cmd_, src.handle(), dst.handle(), static_cast<uint32_t>(r.size()), r.data());
  ++copies_;
  Stamp(nullptr);  // keep copy time out of the next dispatch's timing
}

void Stream::Fill(Buffer& dst, uint32_t word, uint64_t bytes) {
  if (in_lanes_) {
    Defer([this, &dst, word, bytes] { Fill(dst, word, bytes); });
    return;
  }
  if (!recording_) return Note("Stream::Fill after Submit without Reset");
  const bool whole = bytes >= dst.bytes();
  if (!whole && bytes % 4) return Note("Stream::Fill: " + std::to_string(bytes) + " bytes is not whole words");
  if (ctx_->native()) {
    tasks_.push_back({[&dst, word, whole, bytes] {
                        auto* p = static_cast<uint32_t*>(dst.host());
                        std::fill(p, p + (whole ? std::max<uint64_t>(dst.bytes(), 16) : bytes) / 4, word);
                      },
                      nullptr});
    return;
  }
  Order({}, {{dst.handle(), 0, whole ? dst.bytes() : bytes}});
  vkCmdFillBuffer(cmd_, dst.handle(), 0, whole ? VK_WHOLE_SIZE : bytes, word);
  ++fills_;
  Stamp(nullptr);
}

Buffer* Stream::Stage(StagingArea& area, MemoryUse use, uint64_t bytes, uint64_t* offset) {
  constexpr uint64_t kMinBlock = 1 << 20;
  area.used = (area.used + 15) & ~uint64_t{15};
  while (area.block < area.blocks.size() && area.used + bytes > area.blocks[area.block]->bytes()) {
    ++area.block;
    area.used = 0;
  }
  if (area.block == area.blocks.size()) {
    const uint64_t last = area.blocks.empty() ? 0 : area.blocks.back()->bytes();
    auto b = Buffer::Create(ctx_, std::max({bytes, kMinBlock, 2 * last}), use);
    if (!b.ok()) {
      Note("Stream staging: " + b.error());
      return nullptr;
    }
    area.blocks.push_back(std::move(*b));
    area.used = 0;
  }
  *offset = area.used;
  area.used += bytes;
  return area.blocks[area.block].get();
}

void Stream::Upload(const void* src, uint64_t bytes, Buffer& dst, uint64_t offset) {
  if (in_lanes_) return Note("Stream::Upload inside lanes");
  if (!recording_) return Note("Stream::Upload after Submit without Reset");
  if (auto st = CheckRange(offset, bytes, dst.bytes()); !st.ok()) return Note("Stream::Upload: " + st.error());
  if (bytes == 0) return;
  staged_bytes_ += bytes;
  if (ctx_->native()) {  // in order with the other tasks: the bytes are kept until then
    auto copy = std::make_shared<std::vector<char>>(static_cast<const char*>(src), static_cast<const char*>(src) + bytes);
    tasks_.push_back({[copy, &dst, offset] { std::memcpy(static_cast<char*>(dst.host()) + offset, copy->data(), copy->size()); },
                      nullptr});
    return;
  }
  uint64_t at = 0;
  Buffer* block = Stage(uploads_, MemoryUse::kUpload, bytes, &at);
  if (!block) return;
  std::memcpy(static_cast<char*>(block->host()) + at, src, bytes);
  Copy(*block, at, dst, offset, bytes);
}

void Stream::Download(const Buffer& src, uint64_t offset, uint64_t bytes, void* dst) {
  if (in_lanes_) return Note("Stream::Download inside lanes");
  if (!recording_) return Note("Stream::Download after Submit without Reset");
  if (auto st = CheckRange(offset, bytes, src.bytes()); !st.ok()) return Note("Stream::Download: " + st.error());
  if (bytes == 0) return;
  staged_bytes_ += bytes;
  if (ctx_->native()) {
    tasks_.push_back({[&src, offset, bytes, dst] { std::memcpy(dst, static_cast<const char*>(src.host()) + offset, bytes); },
                      nullptr});
    return;
  }
  uint64_t at = 0;
  Buffer* block = Stage(readbacks_, MemoryUse::kReadback, bytes, &at);
  if (!block) return;
  Copy(src, offset, *block, at, bytes);
  pending_reads_.push_back({block, at, bytes, dst});
}

Status Stream::Submit() {
  if (in_lanes_) Note("Stream::Submit inside lanes (EndLanes first)");
  if (!problem_.empty()) return Fail(problem_);
  if (!recording_) return Fail("Stream::Submit: nothing recorded (call Reset first)");
  phase_ms_.clear();
  if (ctx_->native()) {  // tasks run here, in order: Wait has nothing left to wait for
    recording_ = false;
    for (auto& t : tasks_) RunTask(t, opts_.timestamps, timings_);
    tasks_.clear();
    EndPhases();
    return {};
  }
  if (phase_queries_ && !phase_names_.empty())
    vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, phase_queries_, uint32_t(phase_names_.size()));
  // Make results visible to host reads of mapped memory.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  POMONA_VK(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  recording_ = false;
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  POMONA_VK(vkResetFences(ctx_->device(), 1, &fence_), "vkResetFences");
  POMONA_VK(vkQueueSubmit(ctx_->queue(), 1, &si, fence_), "vkQueueSubmit");
  submitted_ = true;
  ++ctx_->submits_;
  return {};
}

Status Stream::Wait() {
  if (!submitted_ || ctx_->native()) return {};
  POMONA_VK(vkWaitForFences(ctx_->device(), 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  submitted_ = false;
  ++ctx_->host_waits_;
  for (const auto& r : pending_reads_)
    std::memcpy(r.dst, static_cast<const char*>(r.block->host()) + r.offset, r.bytes);
  pending_reads_.clear();
  EndPhases();
  if (queries_ && stamps_ > 1) {
    std::vector<uint64_t> t(stamps_);
    POMONA_VK(vkGetQueryPoolResults(ctx_->device(), queries_, 0, stamps_, t.size() * 8, t.data(), 8,
                                    VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
              "vkGetQueryPoolResults");
    const double period = ctx_->caps().timestamp_period_ns;
    for (uint32_t i = 1; i < stamps_; ++i)
      if (!stamp_labels_[i].empty())
        timings_.push_back({stamp_labels_[i], static_cast<double>(t[i] - t[i - 1]) * period * 1e-6});
  }
  return {};
}

}  // namespace pomona
