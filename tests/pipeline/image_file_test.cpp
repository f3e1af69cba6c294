// Image files without imgcodecs (pipeline/capture/image_file.h) against OpenCV's own codecs, on
// fresh random images: ReadImage gives cv::imread's pixels for every kind of PNG and for JPEG,
// in colour and in grey; EncodePng gives cv::imencode's bytes; a file of another kind, or a
// torn one, is one line naming it.
#include <gtest/gtest.h>
#include <png.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "pipeline/capture/image_file.h"
#include "tests/cli_run.h"
#include "tests/harness.h"

using namespace pomona;

namespace {

std::string TempDir(const std::string& tag) { return pomona::test::TempDir("pomona_image_", tag); }

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a.reshape(1) != b.reshape(1)) == 0;
}

// Smooth random content (a JPEG of pure noise says little about its decoder).
cv::Mat RandomImage(cv::RNG& rng, int type) {
  cv::Mat small(5, 7, type), img;
  rng.fill(small, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  cv::resize(small, img, cv::Size(61 + rng.uniform(0, 20), 43 + rng.uniform(0, 20)), 0, 0, cv::INTER_LINEAR);
  cv::Mat noise(img.size(), type);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 8);
  return img + noise;
}

void WriteBytes(const std::string& path, const std::vector<uchar>& b) {
  pomona::test::WriteText(path, std::string(b.begin(), b.end()));
}

// An interlaced (Adam7) RGB PNG written with libpng: OpenCV writes none.
std::string InterlacedPng(const cv::Mat3b& bgr) {
  std::string out;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  png_set_write_fn(
      png, &out, [](png_structp p, png_bytep d, png_size_t n) {
        static_cast<std::string*>(png_get_io_ptr(p))->append(reinterpret_cast<const char*>(d), n);
      },
      nullptr);
  png_set_IHDR(png, info, bgr.cols, bgr.rows, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_ADAM7, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_set_bgr(png);
  png_set_interlace_handling(png);
  std::vector<png_bytep> rows(size_t(bgr.rows));
  for (int y = 0; y < bgr.rows; ++y) rows[size_t(y)] = const_cast<png_bytep>(bgr.ptr<uint8_t>(y));
  png_write_image(png, rows.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace

TEST(ImageFile, ReadsEveryPngKindAsImreadDoes) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  const std::string dir = TempDir("png");
  int k = 0;
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3}) {
    const cv::Mat img = RandomImage(rng, type);
    std::vector<uchar> buf;
    ASSERT_TRUE(cv::imencode(".png", img, buf));
    const std::string path = dir + "/" + std::to_string(k++) + ".png";
    WriteBytes(path, buf);
    for (auto [mode, flag] : {std::pair{ImageMode::kColor, cv::IMREAD_COLOR}, std::pair{ImageMode::kGray, cv::IMREAD_GRAYSCALE}}) {
      auto got = ReadImage(path, mode);
      ASSERT_TRUE(got.ok()) << got.error();
      EXPECT_TRUE(Same(*got, cv::imread(path, flag))) << "type " << type << " grey " << (flag == cv::IMREAD_GRAYSCALE)
                                                      << " seed " << seed;
    }
  }
  const cv::Mat3b bgr = RandomImage(rng, CV_8UC3);
  const std::string adam7 = dir + "/adam7.png";
  pomona::test::WriteText(adam7, InterlacedPng(bgr));
  for (auto [mode, flag] : {std::pair{ImageMode::kColor, cv::IMREAD_COLOR}, std::pair{ImageMode::kGray, cv::IMREAD_GRAYSCALE}}) {
    auto got = ReadImage(adam7, mode);
    ASSERT_TRUE(got.ok()) << got.error();
    EXPECT_TRUE(Same(*got, cv::imread(adam7, flag))) << "interlaced, seed " << seed;
  }
  auto colour = ReadImage(adam7);
  ASSERT_TRUE(colour.ok());
  EXPECT_TRUE(Same(*colour, cv::Mat(bgr)));
}

TEST(ImageFile, ReadsJpegAsImreadDoes) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  const std::string dir = TempDir("jpeg");
  int k = 0;
  for (int type : {CV_8UC1, CV_8UC3})
    for (int quality : {60, 95}) {
      std::vector<uchar> buf;
      ASSERT_TRUE(cv::imencode(".jpg", RandomImage(rng, type), buf, {cv::IMWRITE_JPEG_QUALITY, quality}));
      const std::string path = dir + "/" + std::to_string(k++) + ".jpg";
      WriteBytes(path, buf);
      for (auto [mode, flag] :
           {std::pair{ImageMode::kColor, cv::IMREAD_COLOR}, std::pair{ImageMode::kGray, cv::IMREAD_GRAYSCALE}}) {
        auto got = ReadImage(path, mode);
        ASSERT_TRUE(got.ok()) << got.error();
        EXPECT_TRUE(Same(*got, cv::imread(path, flag))) << "type " << type << " q " << quality << " seed " << seed;
      }
    }
}

TEST(ImageFile, EncodesPngAsImencodeDoes) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC4}) {
    const cv::Mat img = RandomImage(rng, type);
    for (int level : {-1, 0, 1, 6, 9}) {
      std::vector<uchar> want;
      ASSERT_TRUE(level < 0 ? cv::imencode(".png", img, want)
                            : cv::imencode(".png", img, want, {cv::IMWRITE_PNG_COMPRESSION, level}));
      auto got = EncodePng(img, level);
      ASSERT_TRUE(got.ok()) << got.error();
      EXPECT_EQ(*got, std::string(want.begin(), want.end())) << "type " << type << " level " << level << " seed " << seed;
    }
  }
  EXPECT_FALSE(EncodePng(cv::Mat(4, 4, CV_32FC1, cv::Scalar(1))).ok());
  EXPECT_FALSE(EncodePng(cv::Mat()).ok());
}

// The thumbnails' JPEG: OpenCV decodes it to what it encodes within JPEG's loss, and with the
// same quality it writes the same bytes.
TEST(ImageFile, EncodesJpegAsImencodeDoes) {
  const uint64_t seed = pomona::test::FreshSeed();
  cv::RNG rng(seed);
  const cv::Mat3b img = RandomImage(rng, CV_8UC3);
  auto got = EncodeJpeg(img, 85);
  ASSERT_TRUE(got.ok()) << got.error();
  std::vector<uchar> want;
  ASSERT_TRUE(cv::imencode(".jpg", img, want, {cv::IMWRITE_JPEG_QUALITY, 85}));
  EXPECT_EQ(*got, std::string(want.begin(), want.end())) << "seed " << seed;
  const cv::Mat back = cv::imdecode(std::vector<uchar>(got->begin(), got->end()), cv::IMREAD_COLOR);
  ASSERT_EQ(back.size(), img.size());
  EXPECT_LT(cv::norm(back, img, cv::NORM_L1) / double(img.total() * 3), 6.0);
  EXPECT_FALSE(EncodeJpeg(cv::Mat1b(4, 4, uchar(1)), 85).ok());
}

TEST(ImageFile, BadFilesAreOneLineNamingThem) {
  const std::string dir = TempDir("bad");
  const std::string text = dir + "/notes.png", torn_png = dir + "/torn.png", torn_jpg = dir + "/torn.jpg";
  pomona::test::WriteText(text, "just some text, not an image\n");
  std::vector<uchar> png, jpg;
  cv::RNG rng(pomona::test::FreshSeed());
  const cv::Mat img = RandomImage(rng, CV_8UC3);
  ASSERT_TRUE(cv::imencode(".png", img, png));
  ASSERT_TRUE(cv::imencode(".jpg", img, jpg));
  png.resize(png.size() / 2);
  jpg.resize(jpg.size() / 3);
  WriteBytes(torn_png, png);
  WriteBytes(torn_jpg, jpg);
  auto a = ReadImage(text);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error(), text + ": not a PNG or JPEG image");
  auto b = ReadImage(torn_png);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error(), torn_png + ": cannot decode image (corrupt or not a PNG)");
  auto c = ReadImage(torn_jpg);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().rfind(torn_jpg + ": cannot decode JPEG (", 0), 0u) << c.error();
  EXPECT_EQ(c.error().find('\n'), std::string::npos);
  auto d = ReadImage(dir + "/absent.png");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find(dir + "/absent.png"), std::string::npos) << d.error();
}
