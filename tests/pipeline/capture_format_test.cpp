// The capture format: round trips of every file kind, and one clear error per kind of bad
// input (missing file, corrupt PNG, RLE overrunning the image, camera_info without P, a pair
// naming a missing capture).
#include <random>
#include <tuple>
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pomona/capture.h"
#include "pipeline/capture/dataset.h"
#include "pipeline/capture/pfm.h"
#include "pomona/ply.h"
#include "pipeline/capture/png_rows.h"
#include "pipeline/capture/rle.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

namespace fs = std::filesystem;
using namespace pomona;

namespace {

using pomona::test::WriteText;
std::string TempDir(const std::string& tag) { return pomona::test::TempDir("pomona_capture_", tag); }

Capture SmallCapture() {
  Capture c;
  c.cluster_id = "c0007";
  c.tag_id = 7;
  c.date = "2022-05-24";
  c.source = CaptureSource::kSynthetic;
  c.camera = CameraInfo::FromIntrinsics(64, 48, 100.0, 31.5, 23.5, 0.06);
  c.left = cv::Mat3b(48, 64, cv::Vec3b(10, 20, 30));
  c.right = cv::Mat3b(48, 64, cv::Vec3b(40, 50, 60));
  cv::Mat1b full = cv::Mat1b::zeros(48, 64);
  cv::circle(full, {20, 20}, 6, cv::Scalar(255), cv::FILLED);
  c.masks.push_back(Mask::FromFullFrame(3, full));
  c.disparity = cv::Mat1f(48, 64, 12.5f);
  c.gt_disparity = cv::Mat1f(48, 64, 12.25f);
  Labels l;
  l.detection_fruitlet[3] = 1;
  l.gt_disparity = "gt_disparity.pfm";
  FruitletTruth t;
  t.fruitlet_id = 1;
  t.centre_m = {0.01, -0.02, 0.25};
  t.diameter_mm = 6.5;
  t.semi_axes_m = {0.0033, 0.0032, 0.0036};
  l.fruitlets.push_back(t);
  c.labels = l;
  return c;
}

}  // namespace

TEST(CaptureRle, RoundTripsBothCountForms) {
  cv::Mat1b m = cv::Mat1b::zeros(37, 53);
  cv::ellipse(m, {20, 15}, {12, 7}, 30, 0, 360, cv::Scalar(255), cv::FILLED);
  m(0, 0) = 255;
  m(36, 52) = 255;
  Rle r = EncodeRle(m);
  auto back = DecodeRle(r);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(cv::countNonZero(*back != m), 0);
  auto counts = RleFromString(RleToString(r.counts));
  ASSERT_TRUE(counts.ok()) << counts.error();
  EXPECT_EQ(*counts, r.counts);
}

// Random masks of random sizes (fresh seed): the decode equals the encoded mask, and its box is
// cv::boundingRect's (an empty mask's too).
TEST(CaptureRle, DecodeGivesTheMaskAndItsBox) {
  const uint64_t seed = test::FreshSeed();
  std::mt19937 rng{uint32_t(seed)};
  for (int trial = 0; trial < 40; ++trial) {
    const int h = 1 + int(rng() % 90), w = 1 + int(rng() % 120);
    cv::Mat1b m = cv::Mat1b::zeros(h, w);
    if (trial % 8) {
      cv::ellipse(m, {int(rng() % w), int(rng() % h)}, {1 + int(rng() % 30), 1 + int(rng() % 20)}, double(rng() % 180), 0,
                  360, cv::Scalar(255), cv::FILLED);
      for (int k = 0; k < 5; ++k) m(int(rng() % h), int(rng() % w)) = 255;
    }
    cv::Rect box(-1, -1, -1, -1), tight(-1, -1, -1, -1);
    auto back = DecodeRle(EncodeRle(m), &box);
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(cv::countNonZero(*back != m), 0) << "trial " << trial << " seed " << seed;
    EXPECT_EQ(box, cv::boundingRect(m)) << "trial " << trial << " seed " << seed;
    // Over its box only (how masks.json is read): the same pixels.
    auto boxed = DecodeRleBox(EncodeRle(m), &tight);
    ASSERT_TRUE(boxed.ok()) << boxed.error();
    EXPECT_EQ(tight, box) << "trial " << trial << " seed " << seed;
    EXPECT_EQ(boxed->size(), box.size());
    if (box.area() > 0) EXPECT_EQ(cv::countNonZero(*boxed != m(box)), 0) << "trial " << trial << " seed " << seed;
  }
}

TEST(CaptureRle, CocoCompressedStringKnownValue) {
  // pycocotools: encode of a 3x3 mask with only the centre set gives counts [4, 1, 4] -> "414".
  cv::Mat1b m = cv::Mat1b::zeros(3, 3);
  m(1, 1) = 1;
  Rle r = EncodeRle(m);
  EXPECT_EQ(r.counts, (std::vector<uint32_t>{4, 1, 4}));
  EXPECT_EQ(RleToString(r.counts), "414");
}

TEST(CaptureRle, OverrunIsAnError) {
  Rle r{4, 4, {3, 20}};
  auto d = DecodeRle(r);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("more than the 4x4 image"), std::string::npos) << d.error();
}

TEST(CaptureFormat, SaveLoadRoundTrip) {
  const std::string dir = TempDir("roundtrip") + "/cap";
  Capture c = SmallCapture();
  ASSERT_TRUE(c.Save(dir).ok());
  auto back = Capture::Load(dir);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->cluster_id, "c0007");
  EXPECT_EQ(*back->tag_id, 7);
  EXPECT_EQ(back->date, "2022-05-24");
  EXPECT_EQ(back->source, CaptureSource::kSynthetic);
  EXPECT_DOUBLE_EQ(back->camera->f(), 100.0);
  EXPECT_NEAR(back->camera->baseline(), 0.06, 1e-12);
  EXPECT_EQ(cv::countNonZero(back->left.reshape(1) != c.left.reshape(1)), 0);
  ASSERT_EQ(back->masks.size(), 1u);
  EXPECT_EQ(back->masks[0].id, 3);
  EXPECT_EQ(cv::countNonZero(back->masks[0].mask != c.masks[0].mask), 0);
  EXPECT_EQ(back->masks[0].bbox, c.masks[0].bbox);
  EXPECT_EQ(static_cast<int>(back->masks[0].Pixels().size()), back->masks[0].Area());
  EXPECT_FLOAT_EQ(back->disparity(5, 5), 12.5f);
  EXPECT_FLOAT_EQ(back->gt_disparity(47, 63), 12.25f);
  ASSERT_TRUE(back->labels);
  EXPECT_EQ(back->labels->FruitletOf(3), 1);
  EXPECT_EQ(back->labels->FruitletOf(99), -1);
  ASSERT_NE(back->labels->Truth(1), nullptr);
  EXPECT_DOUBLE_EQ(back->labels->Truth(1)->diameter_mm, 6.5);
  auto meta_only = Capture::Load(dir, false);
  ASSERT_TRUE(meta_only.ok()) << meta_only.error();
  EXPECT_TRUE(meta_only->left.empty());
  EXPECT_EQ(meta_only->masks.size(), 1u);
}

// DecodePngRows gives cv::imdecode's rows exactly, for each kind of PNG OpenCV writes (BGR,
// grey, 16-bit), and zeros past them; a truncated stream is one clear line.
TEST(CapturePngRows, FirstRowsAsOpenCvDecodesThem) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  cv::Mat3b bgr(57, 83);
  rng.fill(bgr, cv::RNG::UNIFORM, 0, 256);
  cv::Mat1b grey(57, 83);
  rng.fill(grey, cv::RNG::UNIFORM, 0, 256);
  cv::Mat_<cv::Vec3w> deep(57, 83);
  rng.fill(deep, cv::RNG::UNIFORM, 0, 65536);
  for (const cv::Mat& img : {cv::Mat(bgr), cv::Mat(grey), cv::Mat(deep)}) {
    std::vector<uchar> buf;
    ASSERT_TRUE(cv::imencode(".png", img, buf, {cv::IMWRITE_PNG_COMPRESSION, 1}));
    const std::string bytes(buf.begin(), buf.end());
    const cv::Mat3b whole = cv::imdecode(buf, cv::IMREAD_COLOR);
    for (int rows : {0, 1, 30, 57, 99}) {
      auto got = DecodePngRows(bytes, rows, "x.png");
      ASSERT_TRUE(got.ok()) << got.error();
      ASSERT_EQ(got->size(), whole.size());
      const int n = std::min(rows, whole.rows);
      if (n > 0)
        EXPECT_EQ(cv::countNonZero(got->rowRange(0, n).reshape(1) != whole.rowRange(0, n).reshape(1)), 0)
            << "depth " << img.depth() << " channels " << img.channels() << " rows " << rows << " seed " << seed;
      if (n < whole.rows) EXPECT_EQ(cv::countNonZero(got->rowRange(n, whole.rows).reshape(1)), 0);
    }
    auto torn = DecodePngRows(bytes.substr(0, bytes.size() / 2), 57, "x.png");
    ASSERT_FALSE(torn.ok());
    EXPECT_EQ(torn.error(), "x.png: cannot decode image (corrupt or not a PNG)");
    // A header claiming 2^30 pixels (with a valid CRC) is refused before any allocation.
    std::string huge = bytes;
    const uint32_t side = 1u << 15;
    for (int k = 0; k < 4; ++k) huge[16 + k] = char(side >> (24 - 8 * k)), huge[20 + k] = char(side >> (24 - 8 * k));
    uint32_t crc = ~0u;  // PNG's CRC-32 of the chunk type and data
    for (int i = 12; i < 29; ++i) {
      crc ^= uint8_t(huge[i]);
      for (int b = 0; b < 8; ++b) crc = crc & 1u ? (crc >> 1) ^ 0xedb88320u : crc >> 1;
    }
    crc = ~crc;
    for (int k = 0; k < 4; ++k) huge[29 + k] = char(crc >> (24 - 8 * k));
    auto big = DecodePngRows(huge, 10, "x.png");
    ASSERT_FALSE(big.ok());
    EXPECT_EQ(big.error(), "x.png: image of 32768x32768 pixels is too large");
  }
}

// A PNG of img (8-bit, 3 or 4 channels, BGR(A) as OpenCV holds it) whose row y carries filter
// filters[y % size] (PNG spec 9.2), written here because encoders choose filters themselves;
// the IDAT stream split into chunks of `chunk` bytes.
std::string PngWithFilters(const cv::Mat& img, const std::vector<uint8_t>& filters, size_t chunk) {
  const int ch = img.channels(), w = img.cols, h = img.rows;
  const size_t stride = size_t(w) * ch;
  std::vector<uint8_t> raw, prev(stride, 0), cur(stride);
  for (int y = 0; y < h; ++y) {
    const uint8_t* p = img.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x)  // BGR(A) -> RGB(A)
      for (int c = 0; c < ch; ++c) cur[size_t(x) * ch + c] = p[x * ch + (c < 3 ? 2 - c : c)];
    const uint8_t f = filters[size_t(y) % filters.size()];
    raw.push_back(f);
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= size_t(ch) ? cur[i - ch] : 0, b = prev[i], c = i >= size_t(ch) ? prev[i - ch] : 0;
      const int pp = a + b - c, pa = std::abs(pp - a), pb = std::abs(pp - b), pc = std::abs(pp - c);
      const int pred = f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : f == 4 ? (pa <= pb && pa <= pc ? a : pb <= pc ? b : c) : 0;
      raw.push_back(uint8_t(cur[i] - pred));
    }
    prev = cur;
  }
  std::vector<uint8_t> z(compressBound(raw.size()));
  uLongf zn = z.size();
  EXPECT_EQ(compress2(z.data(), &zn, raw.data(), raw.size(), 6), Z_OK);
  std::string out("\x89PNG\r\n\x1a\n", 8);
  auto put32 = [&](uint32_t v) { for (int k = 0; k < 4; ++k) out.push_back(char(v >> (24 - 8 * k))); };
  auto chunk_out = [&](const char* type, const std::string& data) {
    put32(uint32_t(data.size()));
    const std::string body = type + data;
    out += body;
    put32(uint32_t(crc32(0, reinterpret_cast<const Bytef*>(body.data()), uInt(body.size()))));
  };
  std::string ihdr;
  for (uint32_t v : {uint32_t(w), uint32_t(h)})
    for (int k = 0; k < 4; ++k) ihdr.push_back(char(v >> (24 - 8 * k)));
  ihdr += std::string{char(8), char(ch == 3 ? 2 : 6), 0, 0, 0};
  chunk_out("IHDR", ihdr);
  for (size_t i = 0; i < zn; i += chunk) chunk_out("IDAT", std::string(reinterpret_cast<const char*>(z.data()) + i, std::min(chunk, zn - i)));
  chunk_out("IEND", "");
  return out;
}

// The captures' own kind of PNG (8-bit RGB or RGBA: libdeflate's path) under every filter
// type, alone and mixed row by row, in one IDAT chunk or many: cv::imdecode's rows exactly.
TEST(CapturePngRows, EveryFilterTypeAsOpenCvDecodesIt) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  for (int ch : {3, 4}) {
    // Smooth rows plus noise, so that each predictor has something to predict.
    cv::Mat img(41, 67, CV_8UC(ch));
    rng.fill(img, cv::RNG::UNIFORM, 0, 40);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols * ch; ++x) img.ptr<uint8_t>(y)[x] += uint8_t((x * 3 + y * 5) % 200);
    for (const auto& filters : std::vector<std::vector<uint8_t>>{{0}, {1}, {2}, {3}, {4}, {4, 3, 0, 2, 1, 3, 4}}) {
      for (size_t chunk : {size_t(1) << 20, size_t(97)}) {
        const std::string bytes = PngWithFilters(img, filters, chunk);
        const cv::Mat3b whole = cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
        ASSERT_FALSE(whole.empty());
        for (int rows : {0, 1, 20, 41}) {
          auto got = DecodePngRows(bytes, rows, "x.png");
          ASSERT_TRUE(got.ok()) << got.error();
          const int n = std::min(rows, whole.rows);
          if (n > 0)
            EXPECT_EQ(cv::countNonZero(got->rowRange(0, n).reshape(1) != whole.rowRange(0, n).reshape(1)), 0)
                << "channels " << ch << " filter " << int(filters[0]) << " of " << filters.size() << " rows " << rows;
          if (n < whole.rows) EXPECT_EQ(cv::countNonZero(got->rowRange(n, whole.rows).reshape(1)), 0);
        }
      }
    }
    // A flipped bit in the stream: its chunk's CRC fails, and so does libpng's reader.
    std::string bytes = PngWithFilters(img, {1}, 1 << 20);
    std::string flipped = bytes;
    flipped[33 + 8 + 40] ^= 0x10;
    auto bad = DecodePngRows(flipped, 41, "x.png");
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error(), "x.png: cannot decode image (corrupt or not a PNG)");
  }
}

// Extraction's reading of a capture decodes right.png only down to the masks' band.
TEST(CaptureFormat, ExtractionReadsTheRightImageDownToTheMasks) {
  const std::string dir = TempDir("rightrows") + "/cap";
  Capture c = SmallCapture();
  // 160 rows, the mask near the top: the band ends well above the last row.
  c.camera = CameraInfo::FromIntrinsics(64, 160, 100.0, 31.5, 79.5, 0.06);
  cv::RNG rng(pomona::test::FreshSeed());
  c.left = cv::Mat3b(160, 64), c.right = cv::Mat3b(160, 64);
  rng.fill(c.left, cv::RNG::UNIFORM, 0, 256), rng.fill(c.right, cv::RNG::UNIFORM, 0, 256);
  cv::Mat1b m = cv::Mat1b::zeros(160, 64);
  c.masks[0].FullFrame().copyTo(m(cv::Rect(0, 0, 64, 48)));
  c.masks[0] = Mask::FromFullFrame(c.masks[0].id, m);
  c.disparity.release();
  c.gt_disparity = cv::Mat1f(160, 64, 12.25f);
  ASSERT_TRUE(c.Save(dir).ok());
  auto whole = Capture::Load(dir);
  ASSERT_TRUE(whole.ok()) << whole.error();
  EXPECT_EQ(whole->right_rows, -1);
  auto part = Capture::Load(dir, CaptureFiles::ForExtraction());
  ASSERT_TRUE(part.ok()) << part.error();
  const cv::Rect box = part->masks[0].bbox;
  const int rows = std::min(part->right.rows, box.y + box.height + CaptureFiles::kMatcherRowsPastMasks);
  ASSERT_LT(rows, part->right.rows);
  EXPECT_EQ(part->right_rows, rows);
  EXPECT_EQ(cv::countNonZero(part->right.rowRange(rows, part->right.rows).reshape(1)), 0);
  EXPECT_EQ(cv::countNonZero(part->right.rowRange(0, rows).reshape(1) != whole->right.rowRange(0, rows).reshape(1)), 0);
}

TEST(CaptureFormat, MissingFileNamesIt) {
  const std::string dir = TempDir("missing") + "/cap";
  ASSERT_TRUE(SmallCapture().Save(dir).ok());
  fs::remove(dir + "/right.png");
  auto r = Capture::Load(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("right.png: missing file"), std::string::npos) << r.error();
  fs::remove(dir + "/capture.json");
  r = Capture::Load(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("capture.json"), std::string::npos) << r.error();
}

TEST(CaptureFormat, CorruptPngIsAnError) {
  const std::string dir = TempDir("corrupt") + "/cap";
  ASSERT_TRUE(SmallCapture().Save(dir).ok());
  WriteText(dir + "/left.png", "\x89PNG\r\n\x1a\nthis is not image data");
  auto r = Capture::Load(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("left.png: cannot decode image"), std::string::npos) << r.error();
}

TEST(CaptureFormat, RleOverrunInMasksJsonIsAnError) {
  const std::string dir = TempDir("overrun") + "/cap";
  ASSERT_TRUE(SmallCapture().Save(dir).ok());
  WriteText(dir + "/masks.json", R"([{"id": 1, "bbox": [0,0,1,1], "segmentation": {"size": [48, 64], "counts": [3000, 500]}}])");
  auto r = Capture::Load(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("masks.json: mask id 1: RLE runs cover 3500 pixels, more than"), std::string::npos) << r.error();
}

TEST(CaptureFormat, CameraInfoWithoutPIsAnError) {
  const std::string dir = TempDir("nop");
  WriteText(dir + "/cam.yml", "height: 1080\nwidth: 1440\nK: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n");
  auto r = CameraInfo::Load(dir + "/cam.yml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cam.yml: camera_info has no P"), std::string::npos) << r.error();
  WriteText(dir + "/cam2.yml", "height: 1080\nwidth: 1440\nP: [1, 0, 0]\n");
  r = CameraInfo::Load(dir + "/cam2.yml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("has 3 numbers, expected 12"), std::string::npos) << r.error();
  EXPECT_FALSE(CameraInfo::Load(dir + "/absent.yml").ok());
}

TEST(CaptureFormat, CameraInfoWithNanOrAbsurdNumbersIsAnError) {
  const std::string dir = TempDir("nanp");
  const std::string head = "height: 1080\nwidth: 1440\n";
  for (const auto& [name, P, want] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"nan.yml", "[nan, 0, 728, -101, 0, 1701, 488, 0, 0, 0, 1, 0]", "holds a NaN or infinite number"},
           {"inf.yml", "[1701, 0, 728, -inf, 0, 1701, 488, 0, 0, 0, 1, 0]", "holds a NaN or infinite number"},
           {"zero.yml", "[0, 0, 728, -101, 0, 1701, 488, 0, 0, 0, 1, 0]", "non-positive focal length"},
           {"huge.yml", "[1e30, 0, 728, -101, 0, 1e30, 488, 0, 0, 0, 1, 0]", "absurd focal length"}}) {
    WriteText(dir + "/" + name, head + "P: " + P + "\n");
    auto r = CameraInfo::Load(dir + "/" + name);
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_NE(r.error().find(name + ": camera_info P"), std::string::npos) << r.error();
    EXPECT_NE(r.error().find(want), std::string::npos) << r.error();
  }
}

TEST(CaptureFormat, ReadsRealRigFiles) {
  POMONA_REQUIRE_DATA(dir, "camera_info/handheld");
  auto c = CameraInfo::Load(dir + "/2021_05_18.yml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->width, 1440);
  EXPECT_EQ(c->height, 1080);
  EXPECT_NEAR(c->f(), 1739.841467996796, 1e-9);
  EXPECT_NEAR(c->cx(), 790.8899154663086, 1e-9);
  EXPECT_NEAR(c->cy(), 459.0037231445312, 1e-9);
  EXPECT_NEAR(c->baseline(), 104.7332943357971 / 1739.841467996796, 1e-12);
  auto again = CameraInfo::Parse(c->ToYaml(), "round trip");
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->P, c->P);
}

TEST(CaptureDataset, PairNamingMissingCaptureIsAnError) {
  const std::string dir = TempDir("dataset");
  ASSERT_TRUE(SmallCapture().Save(dir + "/a").ok());
  Capture b = SmallCapture();
  b.date = "2022-05-26";
  ASSERT_TRUE(b.Save(dir + "/b").ok());
  ASSERT_TRUE(WritePairs(dir + "/pairs.json", {{"a", "b", 2, "train"}}).ok());
  auto ok = Dataset::Load(dir);
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->captures, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(ok->PairsOfSplit("train").size(), 1u);
  ASSERT_TRUE(WritePairs(dir + "/pairs.json", {{"a", "b", 2, "train"}, {"a", "zzz", 3, "val"}}).ok());
  auto bad = Dataset::Load(dir);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("pairs.json: pair 1 names capture 'zzz', which is not in the dataset"), std::string::npos)
      << bad.error();
  WriteText(dir + "/pairs.json", R"([{"a": "a", "b": "b", "day_gap": 2, "split": "holdout"}])");
  bad = Dataset::Load(dir);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("split 'holdout'"), std::string::npos) << bad.error();
}

TEST(CapturePfm, RoundTripAndTruncation) {
  const std::string dir = TempDir("pfm");
  cv::Mat1f img(5, 7);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) img(y, x) = y * 10.f + x - 3.f;
  ASSERT_TRUE(WritePfm(dir + "/d.pfm", img).ok());
  auto back = ReadPfm(dir + "/d.pfm");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(cv::countNonZero(*back != img), 0);
  WriteText(dir + "/t.pfm", "Pf\n7 5\n-1\nabc");
  auto bad = ReadPfm(dir + "/t.pfm");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("t.pfm: PFM data truncated"), std::string::npos) << bad.error();
}

TEST(CapturePly, RoundTripKeepsCommentsAndInstances) {
  const std::string dir = TempDir("ply");
  PlyCloud c;
  c.points = {{1.5f, -2.f, 3.25f}, {0.f, 0.f, 1e-3f}};
  c.instance = {4, -1};
  c.comments = {"made by a test", "units: metres"};
  ASSERT_TRUE(WritePly(dir + "/c.ply", c).ok());
  auto back = ReadPly(dir + "/c.ply");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->points, c.points);
  EXPECT_EQ(back->instance, c.instance);
  EXPECT_EQ(back->comments, c.comments);
  WriteText(dir + "/a.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                            "property uchar red\nproperty int instance\nend_header\n1 2 3 200 9\n");
  auto ascii = ReadPly(dir + "/a.ply");
  ASSERT_TRUE(ascii.ok()) << ascii.error();
  EXPECT_EQ(ascii->instance[0], 9);
  WriteText(dir + "/t.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\n"
                            "property float z\nproperty int instance\nend_header\nxx");
  auto bad = ReadPly(dir + "/t.ply");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("t.ply: PLY data truncated"), std::string::npos) << bad.error();
}
