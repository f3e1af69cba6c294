#include "runtime/weights.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

namespace pomona {

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

float HalfToFloat(uint16_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1f, mant = h & 0x3ffu, bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      exp = 127 - 15 + 1;
      while (!(mant & 0x400u)) { mant <<= 1; --exp; }
      bits = sign | (exp << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

float BFloat16ToFloat(uint16_t h) {
  const uint32_t bits = uint32_t{h} << 16;  // bfloat16 is the high half of a float32: exact
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

// Slicing-by-8 (Intel's CRC32 "slicing" tables): eight table lookups a 64-bit word instead of
// one a byte, ~6x the byte loop's rate (the shape encoder's 5 MB are checked at every load).
uint32_t Crc32(const uint8_t* data, uint64_t n, uint32_t crc) {
  static const auto table = [] {
    std::array<std::array<uint32_t, 256>, 8> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xff];
    return t;
  }();
  crc = ~crc;
  uint64_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint32_t lo, hi;  // little-endian words, as the table order assumes
    std::memcpy(&lo, data + i, 4);
    std::memcpy(&hi, data + i + 4, 4);
    lo ^= crc;
    crc = table[7][lo & 0xff] ^ table[6][(lo >> 8) & 0xff] ^ table[5][(lo >> 16) & 0xff] ^ table[4][lo >> 24] ^
          table[3][hi & 0xff] ^ table[2][(hi >> 8) & 0xff] ^ table[1][(hi >> 16) & 0xff] ^ table[0][hi >> 24];
  }
  for (; i < n; ++i) crc = table[0][(crc ^ data[i]) & 0xff] ^ (crc >> 8);
  return ~crc;
}

uint16_t FloatToHalf(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint32_t sign = (x >> 16) & 0x8000u;
  int32_t exp = static_cast<int32_t>((x >> 23) & 0xff) - 127 + 15;
  uint32_t mant = x & 0x7fffffu;
  if (((x >> 23) & 0xff) == 0xff) return static_cast<uint16_t>(sign | 0x7c00u | (mant ? 0x200u : 0));
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00u);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    mant |= 0x800000u;
    const uint32_t shift = static_cast<uint32_t>(14 - exp);
    uint32_t h = mant >> shift;
    const uint32_t rem = mant & ((1u << shift) - 1), half = 1u << (shift - 1);
    if (rem > half || (rem == half && (h & 1))) ++h;
    return static_cast<uint16_t>(sign | h);
  }
  uint32_t h = sign | (static_cast<uint32_t>(exp) << 10) | (mant >> 13);
  const uint32_t rem = mant & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (h & 1))) ++h;  // round to nearest even
  return static_cast<uint16_t>(h);
}

Result<std::unique_ptr<Weights>> Weights::Open(const std::string& path) {
  POMONA_ASSIGN(auto w, OpenFile(path));
  POMONA_TRY(w->AttachSharedEncoder());
  return w;
}

Status Weights::AttachSharedEncoder() {
  auto it = metadata_.find("shape_encoder_file");
  if (it == metadata_.end()) return {};
  const std::string where = path_ + ": ";
  if (it->second.empty()) return Fail(where + "shape_encoder_file is empty");
  std::filesystem::path enc(it->second);
  if (enc.is_relative()) enc = std::filesystem::path(path_).parent_path() / enc;
  encoder_path_ = enc.lexically_normal().string();
  const std::string both = where + "its shape_encoder_file " + encoder_path_;
  for (const auto& [name, info] : tensors_)
    if (name.rfind("shape_encoder.", 0) == 0)
      return Fail(both + " is named but the file holds shape encoder tensor '" + name + "' itself");
  auto r = OpenFile(encoder_path_);
  if (!r.ok()) return Fail(both + " cannot be used: " + r.error());
  encoder_ = std::move(*r);
  if (encoder_->metadata_.count("shape_encoder_file"))
    return Fail(both + " names a further shape_encoder_file (chains are not supported)");
  if (auto c = metadata_.find("shape_encoder_crc32"); c != metadata_.end()) {
    const auto* base = static_cast<const uint8_t*>(encoder_->map_);
    const uint64_t begin = encoder_->data_begin_;
    char got[16];
    std::snprintf(got, sizeof got, "%08x", Crc32(base + begin, encoder_->size_ - begin));
    if (c->second != got)
      return Fail(both + " is corrupt or another encoder: its data has CRC-32 " + got + ", the model expects " +
                  c->second);
  }
  int n = 0;
  for (const auto& [name, info] : encoder_->tensors_)
    if (name.rfind("shape_encoder.", 0) == 0) {
      tensors_[name] = info;
      ++n;
    }
  if (!n) return Fail(both + " holds no shape_encoder.* tensor");
  return {};
}

Result<std::unique_ptr<Weights>> Weights::OpenFile(const std::string& path) {
  std::unique_ptr<Weights> w(new Weights());
  w->path_ = path;
  const std::string where = path + ": ";
  int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return Fail(where + "cannot open (" + std::strerror(errno) + ")");
  struct stat st{};
  if (fstat(fd, &st) != 0) {
    ::close(fd);
    return Fail(where + "cannot stat");
  }
  w->size_ = static_cast<uint64_t>(st.st_size);
  if (w->size_ < 8) {
    ::close(fd);
    return Fail(where + "truncated: " + std::to_string(w->size_) + " bytes, not even a header length");
  }
  // Every tensor is read at load: the whole file mapped in one go, not a fault a page.
  w->map_ = mmap(nullptr, w->size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
  ::close(fd);
  if (w->map_ == MAP_FAILED) {
    w->map_ = nullptr;
    return Fail(where + "mmap failed");
  }
  const auto* base = static_cast<const uint8_t*>(w->map_);
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | base[i];
  if (header_len > w->size_ - 8)
    return Fail(where + "truncated: header of " + std::to_string(header_len) + " bytes but only " +
                std::to_string(w->size_ - 8) + " follow");
  nlohmann::json header;
  int depth = 0;  // a header nests 3 levels; dumping a deeply nested metadata value would recurse
  try {
    header = nlohmann::json::parse(base + 8, base + 8 + header_len,
                                   [&](int d, nlohmann::json::parse_event_t, nlohmann::json&) {
                                     depth = std::max(depth, d);
                                     return true;
                                   });
  } catch (const std::exception& e) {
    return Fail(where + "header is not JSON (" + std::string(e.what()).substr(0, 120) + ")");
  }
  if (depth > 64) return Fail(where + "header nests " + std::to_string(depth) + " levels deep (64 at most)");
  if (!header.is_object()) return Fail(where + "header is not a JSON object");
  w->data_begin_ = 8 + header_len;
  const uint8_t* data = base + 8 + header_len;
  const uint64_t data_size = w->size_ - 8 - header_len;
  for (auto it = header.begin(); it != header.end(); ++it) {
    const std::string& name = it.key();
    const auto& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) return Fail(where + "__metadata__ is not an object");
      for (auto m = v.begin(); m != v.end(); ++m)
        w->metadata_[m.key()] = m.value().is_string() ? m.value().get<std::string>() : m.value().dump();
      continue;
    }
    const std::string t = where + "tensor '" + name + "': ";
    if (!v.is_object() || !v.contains("dtype") || !v.contains("shape") || !v.contains("data_offsets"))
      return Fail(t + "entry lacks dtype, shape or data_offsets");
    TensorInfo info;
    info.name = name;
    const auto dtype = v["dtype"].is_string() ? v["dtype"].get<std::string>() : std::string("?");
    size_t elem = 0;
    if (dtype == "F32") {
      info.dtype = WeightDType::kF32;
      elem = 4;
    } else if (dtype == "F16") {
      info.dtype = WeightDType::kF16;
      elem = 2;
    } else if (dtype == "BF16") {
      info.dtype = WeightDType::kBF16;
      elem = 2;
    } else if (dtype == "I8") {
      info.dtype = WeightDType::kI8;
      elem = 1;
    } else {
      return Fail(t + "unknown dtype '" + dtype + "' (F32, F16, BF16 and I8 are supported)");
    }
    if (!v["shape"].is_array()) return Fail(t + "shape is not a list");
    for (const auto& d : v["shape"]) {
      if (!d.is_number_integer() || d.get<int64_t>() < 0) return Fail(t + "shape holds a non-integer or negative size");
      info.shape.push_back(d.get<int64_t>());
    }
    int64_t sizes = 1;  // product of the non-zero sizes: bounds numel() and numel() * elem
    for (int64_t d : info.shape) {
      if (d == 0) continue;
      if (sizes > std::numeric_limits<int64_t>::max() / 8 / d) return Fail(t + "shape " + ShapeString(info.shape) + " is too large");
      sizes *= d;
    }
    const auto& off = v["data_offsets"];
    if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
      return Fail(t + "data_offsets is not two non-negative integers");
    const uint64_t b = off[0].get<uint64_t>(), e = off[1].get<uint64_t>();
    if (b > e || e > data_size)
      return Fail(t + "data [" + std::to_string(b) + ", " + std::to_string(e) + ") lies outside the file's " +
                  std::to_string(data_size) + " data bytes");
    if (e - b != static_cast<uint64_t>(info.numel()) * elem)
      return Fail(t + "holds " + std::to_string(e - b) + " bytes but shape " + ShapeString(info.shape) + " of " +
                  dtype + " needs " + std::to_string(info.numel() * elem));
    info.data = data + b;
    info.bytes = e - b;
    info.file = path;
    w->tensors_[name] = std::move(info);
  }
  for (const auto& [name, info] : w->tensors_) {
    if (info.dtype != WeightDType::kI8) continue;
    const std::string t = where + "I8 tensor '" + name + "': ";
    if (info.shape.size() < 2) return Fail(t + "needs two or more dims (one scale per row)");
    auto s = w->tensors_.find(name + kScaleSuffix);
    if (s == w->tensors_.end() || s->second.dtype != WeightDType::kF32 ||
        s->second.shape != std::vector<int64_t>{info.shape[0]})
      return Fail(t + "needs an F32 '" + name + kScaleSuffix + "' of shape [" + std::to_string(info.shape[0]) + "]");
  }
  return w;
}

Weights::~Weights() {
  if (map_) munmap(map_, size_);
}

std::vector<std::string> Weights::names() const {
  std::vector<std::string> n;
  for (const auto& [k, v] : tensors_) {
    const size_t suffix = std::char_traits<char>::length(kScaleSuffix);
    const bool scale = k.size() > suffix && k.compare(k.size() - suffix, suffix, kScaleSuffix) == 0 &&
                       tensors_.count(k.substr(0, k.size() - suffix)) &&
                       tensors_.at(k.substr(0, k.size() - suffix)).dtype == WeightDType::kI8;
    if (!scale) n.push_back(k);  // an I8 tensor's scales are part of it
  }
  return n;
}

Result<const TensorInfo*> Weights::Info(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    std::string msg = path_ + ": missing tensor '" + name + "'";
    if (!encoder_path_.empty() && name.rfind("shape_encoder.", 0) == 0)
      msg += " (shape encoder tensors come from " + encoder_path_ + ")";
    return Fail(msg);
  }
  return &it->second;
}

Result<std::vector<float>> Weights::Get(const std::string& name, const std::vector<int64_t>& shape) const {
  POMONA_ASSIGN(const TensorInfo* info, Info(name));
  if (!shape.empty() && shape != info->shape)
    return Fail(info->file + ": tensor '" + name + "' has shape " + ShapeString(info->shape) + ", expected " +
                ShapeString(shape) + (info->file != path_ ? " (shape encoder of " + path_ + ")" : std::string()));
  std::vector<float> out(static_cast<size_t>(info->numel()));
  if (info->dtype == WeightDType::kF32) {
    if (info->bytes) std::memcpy(out.data(), info->data, info->bytes);  // an empty tensor has no data to copy
  } else if (info->dtype == WeightDType::kI8) {
    POMONA_ASSIGN(const TensorInfo* si, Info(name + kScaleSuffix));
    const int64_t rows = info->shape[0], cols = rows ? info->numel() / rows : 0;
    for (int64_t r = 0; r < rows; ++r) {
      float s;
      std::memcpy(&s, si->data + 4 * r, 4);
      for (int64_t c = 0; c < cols; ++c) out[r * cols + c] = float(int8_t(info->data[r * cols + c])) * s;
    }
  } else {
    const bool bf16 = info->dtype == WeightDType::kBF16;
    // fp16 through a table of all 65536 values (exact: HalfToFloat's), ~5x the branchy
    // conversion: the shipped models are fp16, 7 M weights at every load.
    static const std::vector<float> half = [] {
      std::vector<float> t(65536);
      for (uint32_t h = 0; h < 65536; ++h) t[h] = HalfToFloat(uint16_t(h));
      return t;
    }();
    const float* table = half.data();
    for (size_t i = 0; i < out.size(); ++i) {
      uint16_t h;
      std::memcpy(&h, info->data + 2 * i, 2);
      out[i] = bf16 ? BFloat16ToFloat(h) : table[h];
    }
  }
  return out;
}

}  // namespace pomona
