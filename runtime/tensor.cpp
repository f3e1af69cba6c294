#include "runtime/tensor.h"

#include <algorithm>

namespace pomona {

const char* DTypeName(DType t) {
  switch (t) {
    case DType::kF32: return "f32";
    case DType::kI32: return "i32";
    case DType::kU32: return "u32";
  }
  return "?";
}

Result<Tensor> Tensor::Create(std::shared_ptr<Context> ctx, DType dtype, std::vector<uint64_t> shape, MemoryUse use) {
  Tensor t;
  t.dtype_ = dtype;
  t.shape_ = std::move(shape);
  POMONA_ASSIGN(auto b, Buffer::Create(std::move(ctx), std::max<uint64_t>(t.bytes(), 16), use));
  t.buffer_ = std::move(b);
  return t;
}

uint64_t Tensor::numel() const {
  uint64_t n = 1;
  for (uint64_t d : shape_) n *= d;
  return n;
}

std::string Tensor::ShapeString() const {
  std::string s = "[";
  for (size_t i = 0; i < shape_.size(); ++i) s += (i ? ", " : "") + std::to_string(shape_[i]);
  return s + "]";
}

Tensor Tensor::Rows(uint64_t r0, uint64_t n) const {
  Tensor t = *this;
  const uint64_t row = shape_.empty() ? 1 : numel() / std::max<uint64_t>(shape_[0], 1);
  t.offset_ = offset_ + r0 * row * DTypeBytes(dtype_);
  if (t.shape_.empty()) t.shape_ = {n};
  else t.shape_[0] = n;
  return t;
}

Result<Tensor> Tensor::Reshape(std::vector<uint64_t> shape) const {
  Tensor t = *this;
  t.shape_ = std::move(shape);
  if (t.numel() != numel()) return Fail("Tensor::Reshape: " + ShapeString() + " to " + t.ShapeString());
  return t;
}

}  // namespace pomona
