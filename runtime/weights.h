// Weights: a memory-mapped safetensors file (8-byte little-endian header length, JSON header,
// raw tensors). F32 and F16 tensors; every read is checked and names the tensor on failure.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

// The stored element type (distinct from runtime/tensor.h's DType, which device tensors use).
enum class WeightDType { kF32, kF16 };

struct TensorInfo {
  std::string name;
  WeightDType dtype = WeightDType::kF32;
  std::vector<int64_t> shape;
  const uint8_t* data = nullptr;
  uint64_t bytes = 0;
  int64_t numel() const;
};

std::string ShapeString(const std::vector<int64_t>& shape);  // "[2, 3]"

class Weights {
 public:
  static Result<std::unique_ptr<Weights>> Open(const std::string& path);
  ~Weights();
  Weights(const Weights&) = delete;
  Weights& operator=(const Weights&) = delete;

  const std::string& path() const { return path_; }
  bool Has(const std::string& name) const { return tensors_.count(name) > 0; }
  std::vector<std::string> names() const;
  Result<const TensorInfo*> Info(const std::string& name) const;
  // The tensor as float32, checked against `shape` (empty = any shape).
  Result<std::vector<float>> Get(const std::string& name, const std::vector<int64_t>& shape = {}) const;
  // `__metadata__` of the header (string to string), e.g. the model card.
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

 private:
  Weights() = default;
  std::string path_;
  void* map_ = nullptr;
  uint64_t size_ = 0;
  std::map<std::string, TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

float HalfToFloat(uint16_t h);
uint16_t FloatToHalf(float f);

}  // namespace pomona
