// Tensor: a device buffer with an element type and a shape, row-major. Views share the buffer
// (Rows slices along the first dimension); a Tensor converts to the BufferView an op binds.
//
//   POMONA_ASSIGN(auto x, Tensor::Create(ctx, DType::kF32, {pairs * 2 * T, d}));
//   gemm.Record(s, x.Rows(r0, M), w, &b, y, M);
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "runtime/buffer.h"
#include "runtime/stream.h"

namespace pomona {

enum class DType { kF32, kI32, kU32 };
constexpr uint64_t DTypeBytes(DType) { return 4; }  // every dtype the shaders use is 32-bit
const char* DTypeName(DType t);
template <typename T>
constexpr DType DTypeOf();
template <> constexpr DType DTypeOf<float>() { return DType::kF32; }
template <> constexpr DType DTypeOf<int32_t>() { return DType::kI32; }
template <> constexpr DType DTypeOf<uint32_t>() { return DType::kU32; }

class Tensor {
 public:
  Tensor() = default;
  // A new buffer of the shape's size (at least 16 bytes: empty tensors still bind).
  static Result<Tensor> Create(std::shared_ptr<Context> ctx, DType dtype, std::vector<uint64_t> shape,
                               MemoryUse use = MemoryUse::kDevice);
  // A new tensor holding `v`; shape defaults to {v.size()}.
  template <typename T>
  static Result<Tensor> FromHost(std::shared_ptr<Context> ctx, const std::vector<T>& v, std::vector<uint64_t> shape = {}) {
    if (shape.empty()) shape = {v.size()};
    POMONA_ASSIGN(auto t, Create(std::move(ctx), DTypeOf<T>(), std::move(shape)));
    if (t.numel() != v.size()) return Fail("Tensor::FromHost: " + std::to_string(v.size()) + " values for shape " + t.ShapeString());
    POMONA_TRY(t.buffer_->Upload(v.data(), v.size() * sizeof(T), t.offset_));
    return t;
  }

  DType dtype() const { return dtype_; }
  const std::vector<uint64_t>& shape() const { return shape_; }
  uint64_t dim(size_t i) const { return i < shape_.size() ? shape_[i] : 1; }
  uint64_t numel() const;
  uint64_t bytes() const { return numel() * DTypeBytes(dtype_); }
  bool empty() const { return !buffer_; }
  std::string ShapeString() const;  // "[24, 256]"

  // Rows [r0, r0 + n) along the first dimension: a view of the same buffer.
  Tensor Rows(uint64_t r0, uint64_t n) const;
  // The same elements under another shape of equal size.
  Result<Tensor> Reshape(std::vector<uint64_t> shape) const;

  BufferView view() const { return BufferView(*buffer_, offset_, std::max<uint64_t>(bytes(), 4)); }
  operator BufferView() const { return view(); }  // NOLINT: tensors bind where views do
  const Buffer& buffer() const { return *buffer_; }
  Buffer& buffer() { return *buffer_; }
  uint64_t offset() const { return offset_; }

  template <typename T>
  Result<std::vector<T>> Read() const {
    if (DTypeOf<T>() != dtype_) return Fail(std::string("Tensor::Read: tensor is ") + DTypeName(dtype_));
    return buffer_->Read<T>(numel(), offset_);
  }
  template <typename T>
  Status Upload(const std::vector<T>& v) {
    if (v.size() != numel()) return Fail("Tensor::Upload: " + std::to_string(v.size()) + " values for shape " + ShapeString());
    return buffer_->Upload(v.data(), v.size() * sizeof(T), offset_);
  }
  // The same, recorded in a stream (Stream::Upload / Download): ordered with its dispatches,
  // one submit and one wait for the whole batch. Download fills `out` at the stream's Wait.
  template <typename T>
  Status Upload(Stream& s, const std::vector<T>& v) {
    if (v.size() != numel() || DTypeOf<T>() != dtype_)
      return Fail("Tensor::Upload: " + std::to_string(v.size()) + " values for " + DTypeName(dtype_) + " " + ShapeString());
    s.Upload(v.data(), v.size() * sizeof(T), *buffer_, offset_);
    return {};
  }
  template <typename T>
  Status Download(Stream& s, std::vector<T>& out) const {
    if (DTypeOf<T>() != dtype_) return Fail(std::string("Tensor::Download: tensor is ") + DTypeName(dtype_));
    out.resize(numel());
    s.Download(*buffer_, offset_, bytes(), out.data());
    return {};
  }

 private:
  std::shared_ptr<Buffer> buffer_;
  uint64_t offset_ = 0;
  DType dtype_ = DType::kF32;
  std::vector<uint64_t> shape_;
};

}  // namespace pomona
