#include "runtime/weights.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <unistd.h>

namespace pomona::test {
namespace {

namespace fs = std::filesystem;

// Writes a safetensors file from a header object and raw data.
std::string Write(const std::string& name, const std::string& header, const std::string& data,
                  int64_t header_len_override = -1) {
  const fs::path p = fs::temp_directory_path() / ("pomona_weights_" + std::to_string(::getpid()) + "_" + name);
  std::ofstream f(p, std::ios::binary);
  const uint64_t n = header_len_override >= 0 ? static_cast<uint64_t>(header_len_override) : header.size();
  for (int i = 0; i < 8; ++i) f.put(static_cast<char>((n >> (8 * i)) & 0xff));
  f << header << data;
  return p.string();
}

std::string Floats(const std::vector<float>& v) { return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4); }

TEST(Weights, ReadsF32AndF16AndMetadata) {
  nlohmann::json h;
  h["a"] = {{"dtype", "F32"}, {"shape", {2, 3}}, {"data_offsets", {0, 24}}};
  h["b"] = {{"dtype", "F16"}, {"shape", {2}}, {"data_offsets", {24, 28}}};
  h["__metadata__"] = {{"model_card", "{\"threshold\": 0.2}"}};
  std::vector<float> a = {1.5f, -2.f, 3.25f, 0.f, 1e-3f, -7.f};
  std::string data = Floats(a);
  for (float f : {0.5f, -3.f}) {
    uint16_t hbits = FloatToHalf(f);
    data.append(reinterpret_cast<const char*>(&hbits), 2);
  }
  auto path = Write("ok.safetensors", h.dump(), data);
  auto w = Weights::Open(path);
  ASSERT_TRUE(w.ok()) << w.error();
  EXPECT_EQ((*w)->Get("a", {2, 3}).value(), a);
  EXPECT_EQ((*w)->Get("b").value(), (std::vector<float>{0.5f, -3.f}));
  EXPECT_EQ((*w)->metadata().at("model_card"), "{\"threshold\": 0.2}");
  EXPECT_EQ((*w)->names().size(), 2u);
  fs::remove(path);
}

// I8 with per-row scales, as tools/train/safetensors_io.py writes it: q * scale per row, the
// scales hidden from names(); an I8 tensor without its scales (or of one dim) is refused.
TEST(Weights, ReadsI8WithPerRowScales) {
  std::mt19937 rng(::getpid());
  std::uniform_int_distribution<int> qd(-127, 127);
  std::uniform_real_distribution<float> sd(1e-4f, 2.f);
  std::vector<int8_t> q(3 * 4);
  for (auto& v : q) v = static_cast<int8_t>(qd(rng));
  std::vector<float> scale = {sd(rng), sd(rng), sd(rng)};
  nlohmann::json h;
  h["w"] = {{"dtype", "I8"}, {"shape", {3, 2, 2}}, {"data_offsets", {0, 12}}};
  h["w.scale"] = {{"dtype", "F32"}, {"shape", {3}}, {"data_offsets", {12, 24}}};
  std::string data(reinterpret_cast<const char*>(q.data()), q.size());
  data += Floats(scale);
  auto path = Write("i8.safetensors", h.dump(), data);
  auto w = Weights::Open(path);
  ASSERT_TRUE(w.ok()) << w.error();
  auto got = (*w)->Get("w", {3, 2, 2}).value();
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], float(q[i]) * scale[i / 4]) << i;
  EXPECT_EQ((*w)->names(), std::vector<std::string>{"w"});
  fs::remove(path);

  nlohmann::json bad;
  bad["w"] = h["w"];
  path = Write("i8_noscale.safetensors", bad.dump(), data.substr(0, 12));
  auto e = Weights::Open(path);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("needs an F32 'w.scale' of shape [3]"), std::string::npos) << e.error();
  fs::remove(path);
  bad["w"] = {{"dtype", "I8"}, {"shape", {12}}, {"data_offsets", {0, 12}}};
  bad["w.scale"] = {{"dtype", "F32"}, {"shape", {12}}, {"data_offsets", {12, 60}}};
  path = Write("i8_1d.safetensors", bad.dump(), data.substr(0, 12) + Floats(std::vector<float>(12, 1.f)));
  e = Weights::Open(path);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().find("two or more dims"), std::string::npos) << e.error();
  fs::remove(path);
}

// Each malformed file gives an error that names the file and, where there is one, the tensor.
struct BadCase {
  const char* name;
  std::string header;
  std::string data;
  int64_t header_len;
  const char* expect;  // substring of the error
};

TEST(Weights, RejectsMalformedFilesClearly) {
  const std::string good_data = Floats({1, 2, 3, 4});
  std::vector<BadCase> cases = {
      {"truncated", "", "", -1, "truncated"},
      {"header_overrun", R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", "", 5000, "truncated"},
      {"not_json", "this is not json", "", -1, "not JSON"},
      {"outside", R"({"w":{"dtype":"F32","shape":[8],"data_offsets":[0,32]}})", good_data, -1, "tensor 'w'"},
      {"dtype", R"({"w":{"dtype":"I64","shape":[2],"data_offsets":[0,16]}})", good_data, -1, "unknown dtype"},
      {"mis_sized", R"({"w":{"dtype":"F32","shape":[3],"data_offsets":[0,16]}})", good_data, -1, "needs 12"},
  };
  for (const auto& c : cases) {
    std::string path;
    if (std::string(c.name) == "truncated") {
      path = (fs::temp_directory_path() / "pomona_weights_truncated").string();
      std::ofstream(path, std::ios::binary) << "abc";
    } else {
      path = Write(c.name, c.header, c.data, c.header_len);
    }
    auto w = Weights::Open(path);
    ASSERT_FALSE(w.ok()) << c.name;
    EXPECT_NE(w.error().find(path), std::string::npos) << w.error();
    EXPECT_NE(w.error().find(c.expect), std::string::npos) << c.name << ": " << w.error();
    EXPECT_EQ(w.error().find('\n'), std::string::npos) << "one line";
    fs::remove(path);
  }
}

TEST(Weights, MissingAndMisShapedTensorsNameTheTensor) {
  nlohmann::json h;
  h["layer.weight"] = {{"dtype", "F32"}, {"shape", {2, 2}}, {"data_offsets", {0, 16}}};
  auto path = Write("shape.safetensors", h.dump(), Floats({1, 2, 3, 4}));
  auto w = Weights::Open(path).value();
  auto missing = w->Get("layer.bias");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("missing tensor 'layer.bias'"), std::string::npos) << missing.error();
  auto shaped = w->Get("layer.weight", {4, 1});
  ASSERT_FALSE(shaped.ok());
  EXPECT_NE(shaped.error().find("'layer.weight' has shape [2, 2], expected [4, 1]"), std::string::npos)
      << shaped.error();
  fs::remove(path);
}

TEST(Weights, MissingFile) {
  auto w = Weights::Open("/nonexistent/model.safetensors");
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("/nonexistent/model.safetensors: cannot open"), std::string::npos);
}

TEST(Weights, HalfConversionRoundTrips) {
  for (float f : {0.f, 1.f, -1.f, 0.5f, 65504.f, 6.1035156e-05f, 5.9604645e-08f, -1234.f, 0.099975586f})
    EXPECT_EQ(HalfToFloat(FloatToHalf(f)), f) << f;
}


// Every one of the 65536 half values against the IEEE definition: subnormals m * 2^-24,
// normals (1024 + m) * 2^(e-25), infinities, NaNs (sign and payload kept).
TEST(Weights, HalfToFloatIsExactForEveryValue) {
  for (uint32_t h = 0; h < 65536; ++h) {
    const uint32_t e = (h >> 10) & 0x1f, m = h & 0x3ff;
    const double sign = (h & 0x8000) ? -1.0 : 1.0;
    const float f = HalfToFloat(static_cast<uint16_t>(h));
    uint32_t fb;
    std::memcpy(&fb, &f, 4);
    EXPECT_EQ(fb >> 31, h >> 15) << h;
    if (e == 31) {
      if (m == 0) {
        EXPECT_TRUE(std::isinf(f)) << h;
      } else {
        ASSERT_TRUE(std::isnan(f)) << h;
        EXPECT_EQ((fb >> 13) & 0x3ff, m) << "payload of " << h;
      }
      continue;
    }
    const double want = e == 0 ? sign * std::ldexp(double(m), -24) : sign * std::ldexp(double(1024 + m), int(e) - 25);
    EXPECT_EQ(double(f), want) << h;
    if (e < 31) EXPECT_EQ(FloatToHalf(f), h) << "round trip of " << h;
  }
}

TEST(Weights, ReadsF16AndBF16TensorsExactly) {
  // F16: 1, -2, smallest subnormal, largest subnormal, largest normal, +inf, -inf, NaN.
  const std::vector<uint16_t> f16 = {0x3c00, 0xc000, 0x0001, 0x03ff, 0x7bff, 0x7c00, 0xfc00, 0x7e00};
  // BF16 (high half of float32): 1, -2, a subnormal, 1/3 rounded, +inf, NaN.
  const std::vector<uint16_t> bf16 = {0x3f80, 0xc000, 0x0001, 0x3eab, 0x7f80, 0x7fc0};
  nlohmann::json h;
  h["h"] = {{"dtype", "F16"}, {"shape", {8}}, {"data_offsets", {0, 16}}};
  h["b"] = {{"dtype", "BF16"}, {"shape", {2, 3}}, {"data_offsets", {16, 28}}};
  std::string data(reinterpret_cast<const char*>(f16.data()), 16);
  data.append(reinterpret_cast<const char*>(bf16.data()), 12);
  auto path = Write("half.safetensors", h.dump(), data);
  auto w = Weights::Open(path);
  ASSERT_TRUE(w.ok()) << w.error();
  auto a = (*w)->Get("h", {8}).value();
  EXPECT_EQ(a[0], 1.f);
  EXPECT_EQ(a[1], -2.f);
  EXPECT_EQ(a[2], std::ldexp(1.f, -24));
  EXPECT_EQ(a[3], std::ldexp(1023.f, -24));
  EXPECT_EQ(a[4], 65504.f);
  EXPECT_TRUE(std::isinf(a[5]) && a[5] > 0);
  EXPECT_TRUE(std::isinf(a[6]) && a[6] < 0);
  EXPECT_TRUE(std::isnan(a[7]));
  auto b = (*w)->Get("b", {2, 3}).value();
  EXPECT_EQ(b[0], 1.f);
  EXPECT_EQ(b[1], -2.f);
  EXPECT_EQ(b[2], std::ldexp(1.f, -133));  // float32 subnormal 2^-149 * 2^16
  EXPECT_EQ(b[3], 0.333984375f);
  EXPECT_TRUE(std::isinf(b[4]));
  EXPECT_TRUE(std::isnan(b[5]));
  EXPECT_EQ((*w)->Info("b").value()->dtype, WeightDType::kBF16);
  fs::remove(path);
}

TEST(Weights, Crc32MatchesZlib) {
  const std::string s = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(s.data()), s.size()), 0xcbf43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
}

// The table-driven CRC (eight bytes a step) against the bit-by-bit definition, on random bytes
// of every length 0-64 at every alignment, and chained over a buffer's two halves.
TEST(Weights, Crc32MatchesTheBitwiseDefinition) {
  auto bitwise = [](const uint8_t* p, size_t n, uint32_t crc) {
    crc = ~crc;
    for (size_t i = 0; i < n; ++i) {
      crc ^= p[i];
      for (int k = 0; k < 8; ++k) crc = (crc & 1) ? 0xedb88320u ^ (crc >> 1) : crc >> 1;
    }
    return ~crc;
  };
  std::mt19937 rng(std::random_device{}());
  std::vector<uint8_t> buf(4096 + 16);
  for (auto& b : buf) b = uint8_t(rng());
  for (size_t off = 0; off < 8; ++off)
    for (size_t n = 0; n <= 64; ++n)
      ASSERT_EQ(Crc32(buf.data() + off, n), bitwise(buf.data() + off, n, 0)) << "offset " << off << " length " << n;
  const size_t half = 1000 + rng() % 2000;
  const uint32_t whole = bitwise(buf.data() + 3, 4096, 0);
  EXPECT_EQ(Crc32(buf.data() + 3, 4096), whole);
  EXPECT_EQ(Crc32(buf.data() + 3 + half, 4096 - half, Crc32(buf.data() + 3, half)), whole);
}

// The shared shape encoder: a model file names it in shape_encoder_file (relative to its own
// folder) and gets its shape_encoder.* tensors; a missing, corrupt or mismatching file fails
// with one line naming both files.
class WeightsSharedEncoder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() / ("pomona_shared_enc_" + std::to_string(::getpid()));
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  std::string Put(const std::string& name, const nlohmann::json& header, const std::string& data) {
    const std::string p = (dir / name).string();
    std::ofstream f(p, std::ios::binary);
    const std::string h = header.dump();
    for (int i = 0; i < 8; ++i) f.put(static_cast<char>((uint64_t(h.size()) >> (8 * i)) & 0xff));
    f << h << data;
    return p;
  }
  // encoder file (F16 [2] + F32 [1]), returns its data bytes
  std::string Encoder(const std::string& name = "enc.safetensors") {
    nlohmann::json h;
    h["shape_encoder.stem.weight"] = {{"dtype", "F16"}, {"shape", {2}}, {"data_offsets", {0, 4}}};
    h["shape_encoder.stem.bias"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {4, 8}}};
    h["__metadata__"] = {{"format", "pomona-shape-encoder-1"}};
    std::string data;
    for (float f : {0.5f, -1.5f}) {
      const uint16_t b = FloatToHalf(f);
      data.append(reinterpret_cast<const char*>(&b), 2);
    }
    data += Floats({0.25f});
    Put(name, h, data);
    return data;
  }
  std::string Model(const std::string& enc_ref, const std::string& crc, bool own_encoder = false) {
    nlohmann::json h;
    h["layers.0.w"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {0, 4}}};
    std::string data = Floats({3.f});
    if (own_encoder) {
      h["shape_encoder.stem.bias"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {4, 8}}};
      data += Floats({9.f});
    }
    h["__metadata__"] = {{"model_card", "{}"}, {"shape_encoder_file", enc_ref}};
    if (!crc.empty()) h["__metadata__"]["shape_encoder_crc32"] = crc;
    return Put("model.safetensors", h, data);
  }
  static std::string Hex(uint32_t v) {
    char b[16];
    std::snprintf(b, sizeof b, "%08x", v);
    return b;
  }
  void ExpectOneLineNaming(const std::string& err, const std::vector<std::string>& parts) {
    for (const auto& p : parts) EXPECT_NE(err.find(p), std::string::npos) << "'" << p << "' not in: " << err;
    EXPECT_EQ(err.find('\n'), std::string::npos) << err;
  }
  fs::path dir;
};

TEST_F(WeightsSharedEncoder, TakesEncoderTensorsFromTheNamedFile) {
  const std::string data = Encoder();
  const std::string model = Model("enc.safetensors", Hex(Crc32(reinterpret_cast<const uint8_t*>(data.data()), data.size())));
  auto w = Weights::Open(model);
  ASSERT_TRUE(w.ok()) << w.error();
  EXPECT_EQ((*w)->Get("shape_encoder.stem.weight", {2}).value(), (std::vector<float>{0.5f, -1.5f}));
  EXPECT_EQ((*w)->Get("shape_encoder.stem.bias").value(), (std::vector<float>{0.25f}));
  EXPECT_EQ((*w)->Get("layers.0.w").value(), (std::vector<float>{3.f}));
  EXPECT_EQ((*w)->shape_encoder_path(), (dir / "enc.safetensors").string());
  EXPECT_EQ((*w)->Info("shape_encoder.stem.bias").value()->file, (dir / "enc.safetensors").string());
  EXPECT_EQ((*w)->names().size(), 3u);
  auto bad_shape = (*w)->Get("shape_encoder.stem.weight", {3});
  ASSERT_FALSE(bad_shape.ok());
  ExpectOneLineNaming(bad_shape.error(), {(dir / "enc.safetensors").string(), model, "shape_encoder.stem.weight"});
  auto missing = (*w)->Get("shape_encoder.blocks.0.conv.weight");
  ASSERT_FALSE(missing.ok());
  ExpectOneLineNaming(missing.error(), {model, (dir / "enc.safetensors").string(), "missing tensor"});
}

TEST_F(WeightsSharedEncoder, MissingFileFailsNamingBoth) {
  const std::string model = Model("absent.safetensors", "");
  auto w = Weights::Open(model);
  ASSERT_FALSE(w.ok());
  ExpectOneLineNaming(w.error(), {model, (dir / "absent.safetensors").string(), "cannot open"});
}

TEST_F(WeightsSharedEncoder, CorruptFileFailsNamingBoth) {
  std::string data = Encoder();
  const std::string crc = Hex(Crc32(reinterpret_cast<const uint8_t*>(data.data()), data.size()));
  const std::string model = Model("enc.safetensors", crc);
  {  // one flipped data byte: only the checksum can tell
    std::fstream f(dir / "enc.safetensors", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(-1, std::ios::end);
    f.put('\x7f');
  }
  auto w = Weights::Open(model);
  ASSERT_FALSE(w.ok());
  ExpectOneLineNaming(w.error(), {model, (dir / "enc.safetensors").string(), "CRC-32", crc});
  // a truncated (malformed) encoder file
  std::ofstream(dir / "enc.safetensors", std::ios::binary | std::ios::trunc) << "abc";
  w = Weights::Open(model);
  ASSERT_FALSE(w.ok());
  ExpectOneLineNaming(w.error(), {model, (dir / "enc.safetensors").string(), "truncated"});
}

TEST_F(WeightsSharedEncoder, RejectsAmbiguousOrEmptyReferences) {
  Encoder();
  auto w = Weights::Open(Model("enc.safetensors", "", /*own_encoder=*/true));
  ASSERT_FALSE(w.ok());
  ExpectOneLineNaming(w.error(), {"shape_encoder.stem.bias", (dir / "enc.safetensors").string()});
  // a referenced file without any shape_encoder.* tensor
  nlohmann::json h;
  h["other"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {0, 4}}};
  Put("none.safetensors", h, Floats({1.f}));
  w = Weights::Open(Model("none.safetensors", ""));
  ASSERT_FALSE(w.ok());
  ExpectOneLineNaming(w.error(), {"no shape_encoder", (dir / "none.safetensors").string()});
}

}  // namespace
}  // namespace pomona::test
