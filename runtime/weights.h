// Weights: a memory-mapped safetensors file (8-byte little-endian header length, JSON header,
// raw tensors). F32, F16 and BF16 tensors (read as float32, widened exactly), and I8 tensors
// of two or more dims with one F32 scale per row in `<name>.scale` (read as q * scale, as
// tools/train/safetensors_io.py writes them); every read is checked and names the tensor.
//
// Shared shape encoder: a model file whose `__metadata__` has `shape_encoder_file` (a path
// relative to the model file's folder, tools/train/shrink_models.py) takes every
// `shape_encoder.*` tensor from that file instead of holding them itself; with
// `shape_encoder_crc32` (CRC-32 of that file's tensor data, 8 hex digits) the data is checked.
// A missing, malformed or mismatching encoder file fails Open with one line naming both files.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/result.h"

namespace pomona {

// The stored element type (distinct from runtime/tensor.h's DType, which device tensors use).
enum class WeightDType { kF32, kF16, kBF16, kI8 };
inline constexpr const char* kScaleSuffix = ".scale";  // an I8 tensor's per-row scales

struct TensorInfo {
  std::string name;
  WeightDType dtype = WeightDType::kF32;
  std::vector<int64_t> shape;
  const uint8_t* data = nullptr;
  uint64_t bytes = 0;
  std::string file;  // the file that holds the data (the shared encoder file for shape_encoder.*)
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
  // The resolved shared shape encoder file, empty when the file holds its own (or none).
  const std::string& shape_encoder_path() const { return encoder_path_; }
  bool Has(const std::string& name) const { return tensors_.count(name) > 0; }
  std::vector<std::string> names() const;
  Result<const TensorInfo*> Info(const std::string& name) const;
  // The tensor as float32, checked against `shape` (empty = any shape).
  Result<std::vector<float>> Get(const std::string& name, const std::vector<int64_t>& shape = {}) const;
  // `__metadata__` of the header (string to string), e.g. the model card.
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

 private:
  Weights() = default;
  static Result<std::unique_ptr<Weights>> OpenFile(const std::string& path);
  Status AttachSharedEncoder();
  std::string path_, encoder_path_;
  std::unique_ptr<Weights> encoder_;  // owns the shared encoder's mapping
  void* map_ = nullptr;
  uint64_t size_ = 0, data_begin_ = 0;
  std::map<std::string, TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

float HalfToFloat(uint16_t h);
uint16_t FloatToHalf(float f);
float BFloat16ToFloat(uint16_t h);
// CRC-32 (IEEE 802.3, as zlib.crc32) of bytes, continuing from crc.
uint32_t Crc32(const uint8_t* data, uint64_t n, uint32_t crc = 0);

}  // namespace pomona
