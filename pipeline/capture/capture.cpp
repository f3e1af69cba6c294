#include "pomona/capture.h"

#include <condition_variable>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include "pipeline/capture/file_util.h"
#include "pipeline/capture/json_util.h"
#include "pipeline/capture/pfm.h"
#include "pipeline/capture/image_file.h"
#include "pipeline/capture/png_rows.h"

namespace fs = std::filesystem;

namespace pomona {
namespace {

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's days_from_civil).
long DaysFromCivil(int y, unsigned m, unsigned d) {
  y -= m <= 2;
  const long era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<long>(doe) - 719468;
}

bool ParseDate(const std::string& s, long* days) {
  int y, m, d;
  char tail;
  if (s.size() != 10 || s[4] != '-' || s[7] != '-' || std::sscanf(s.c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) != 3)
    return false;
  if (m < 1 || m > 12 || d < 1) return false;
  static const int mdays[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  if (d > mdays[m - 1] || (m == 2 && d == 29 && !leap)) return false;
  *days = DaysFromCivil(y, m, d);
  return true;
}

Result<cv::Mat3b> ReadPng(const std::string& path, int rows = -1) {
  if (!fs::exists(path)) return Fail(path + ": missing file");
  // Check the signature and the closing IEND chunk first: a truncated or foreign file then
  // gets our one-line error instead of libpng's own messages on stderr.
  POMONA_ASSIGN(const std::string_view bytes, ReadFileReused(path));
  static const char kSig[] = "\x89PNG\r\n\x1a\n";
  if (bytes.size() < 8 + 12 || bytes.compare(0, 8, std::string_view(kSig, 8)) != 0 ||
      bytes.compare(bytes.size() - 8, 4, "IEND") != 0)
    return Fail(path + ": cannot decode image (corrupt or not a PNG)");
  // libpng's sequential reader (png_rows.h): every row, or those down to `rows`.
  return DecodePngRows(bytes, rows >= 0 ? rows : std::numeric_limits<int>::max(), path);
}

// A thread kept for the life of the thread that owns it, running one task at a time for it: a
// capture's right image decodes there beside the left. Its per-thread buffers (the file's bytes,
// the inflate's rows) then stay warm from capture to capture, where a thread started per
// capture faulted in fresh pages for each right image.
class Helper {
 public:
  Helper() : thread_([this] { Loop(); }) {}
  ~Helper() {
    {
      std::lock_guard<std::mutex> l(mu_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  // Runs `task` there and returns when it is done.
  void Run(const std::function<void()>& task, const std::function<void()>& meanwhile) {
    {
      std::lock_guard<std::mutex> l(mu_);
      task_ = &task;
    }
    wake_.notify_all();
    meanwhile();
    std::unique_lock<std::mutex> l(mu_);
    done_.wait(l, [&] { return task_ == nullptr; });
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> l(mu_);
    for (;;) {
      wake_.wait(l, [&] { return task_ != nullptr || stop_; });
      if (!task_) return;
      l.unlock();
      (*task_)();
      l.lock();
      task_ = nullptr;
      done_.notify_all();
    }
  }
  std::mutex mu_;
  std::condition_variable wake_, done_;
  const std::function<void()>* task_ = nullptr;
  bool stop_ = false;
  std::thread thread_;  // last: started once the rest is constructed
};

// capture.json and labels.json name files of their capture: a path out of the folder would let
// a dataset read (and extract with) any file of the machine, or a save write anywhere.
bool InsideFolder(const std::string& name) {
  const fs::path p(name);
  bool up = false;
  for (const auto& part : p) up |= part == "..";
  return !p.is_absolute() && !up && !p.filename().empty() && name.find('\0') == std::string::npos;
}
constexpr const char* kNotInside = "' is not a file name inside the capture folder (no absolute path, no '..')";

}  // namespace

const char* ToString(CaptureSource s) { return s == CaptureSource::kSynthetic ? "synthetic" : "real"; }

bool IsValidDate(const std::string& date) {
  long d;
  return ParseDate(date, &d);
}

Result<int> DaysBetween(const std::string& a, const std::string& b) {
  long da, db;
  if (!ParseDate(a, &da)) return Fail("'" + a + "' is not a date YYYY-MM-DD");
  if (!ParseDate(b, &db)) return Fail("'" + b + "' is not a date YYYY-MM-DD");
  return static_cast<int>(db - da);
}

Result<Capture> Capture::Load(const std::string& dir, bool load_images) {
  return Load(dir, load_images ? CaptureFiles{} : CaptureFiles::None());
}

Result<Capture> Capture::Load(const std::string& dir, const CaptureFiles& files) {
  if (!fs::is_directory(dir)) return Fail(dir + ": capture folder does not exist");
  const std::string meta_path = (fs::path(dir) / "capture.json").string();
  POMONA_ASSIGN(nlohmann::json meta, ReadJson(meta_path));
  Capture c;
  c.name = fs::path(dir).filename().string();
  if (c.name.empty()) c.name = fs::path(dir).parent_path().filename().string();
  auto st = JsonGuard<int>(meta_path, [&]() -> Result<int> {
    c.cluster_id = meta.at("cluster_id").get<std::string>();
    const auto& tag = meta.at("tag_id");
    if (!tag.is_null()) c.tag_id = JsonGet<int>(tag);
    c.date = meta.at("date").get<std::string>();
    const auto& ci = meta.at("camera_info");
    c.camera_info_file = ci.is_null() ? "" : ci.get<std::string>();
    const std::string src = meta.at("source").get<std::string>();
    if (src == "synthetic") c.source = CaptureSource::kSynthetic;
    else if (src == "real") c.source = CaptureSource::kReal;
    else return Fail(meta_path + ": source '" + src + "' is neither synthetic nor real");
    return 0;
  });
  if (!st.ok()) return Fail(st.error());
  if (!c.camera_info_file.empty() && !InsideFolder(c.camera_info_file))
    return Fail(meta_path + ": camera_info '" + c.camera_info_file + kNotInside);
  if (!IsValidDate(c.date)) return Fail(meta_path + ": date '" + c.date + "' is not YYYY-MM-DD");
  auto file = [&](const char* n) { return (fs::path(dir) / n).string(); };

  if (fs::exists(file("clouds.ply"))) {
    POMONA_ASSIGN(PlyCloud cloud, ReadPly(file("clouds.ply")));
    c.clouds = std::move(cloud);
  }
  if (!c.camera_info_file.empty()) {
    POMONA_ASSIGN(CameraInfo cam, CameraInfo::Load(file(c.camera_info_file.c_str())));
    c.camera = cam;
  }
  const bool image_capture = !c.clouds;
  if (image_capture && !c.camera) return Fail(meta_path + ": an image capture needs camera_info");
  if (c.camera) {
    const int w = c.camera->width, h = c.camera->height;
    const bool has_disparity = fs::exists(file("disparity.pfm"));
    const bool right = files.right && !(files.right_only_without_disparity && has_disparity);
    POMONA_ASSIGN(c.masks, ReadMasks(file("masks.json"), w, h));
    // The right image down to the masks' band (plus the matcher's margin), where so asked.
    int right_rows = -1;
    if (right && files.right_rows_past_masks >= 0) {
      int bottom = 0;
      for (const auto& m : c.masks) bottom = std::max(bottom, m.bbox.y + m.bbox.height);
      right_rows = c.masks.empty() ? 0 : std::min(h, bottom + files.right_rows_past_masks);
      if (right_rows >= h) right_rows = -1;
    }
    // The two images decode at once (zlib's inflate is one thread a stream): a stereo capture's
    // read takes one image's time.
    const std::pair<const char*, bool> views[2] = {{"left.png", files.left}, {"right.png", right}};
    std::optional<Result<cv::Mat3b>> decoded[2];
    auto decode = [&](int v) { decoded[v].emplace(ReadPng(file(views[v].first), v == 1 ? right_rows : -1)); };
    if (views[0].second && views[1].second) {
      thread_local Helper helper;
      helper.Run([&] { decode(1); }, [&] { decode(0); });
    } else {
      for (int v = 0; v < 2; ++v)
        if (views[v].second) decode(v);
    }
    for (int v = 0; v < 2; ++v) {
      const std::string name = file(views[v].first);
      if (!views[v].second) {
        if (!fs::exists(name)) return Fail(name + ": missing file");
        continue;
      }
      POMONA_ASSIGN(cv::Mat3b img, std::move(*decoded[v]));
      if (img.cols != w || img.rows != h)
        return Fail(name + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                    ", camera_info says " + std::to_string(w) + "x" + std::to_string(h));
      (v == 0 ? c.left : c.right) = img;
    }
    if (!c.right.empty()) c.right_rows = right_rows;
    if (files.disparity && has_disparity) {
      POMONA_ASSIGN(c.disparity, ReadPfm(file("disparity.pfm")));
      if (c.disparity.cols != w || c.disparity.rows != h) return Fail(file("disparity.pfm") + ": size differs from the images");
    }
  }
  if (fs::exists(file("labels.json"))) {
    POMONA_ASSIGN(Labels labels, ReadLabels(file("labels.json")));
    for (auto [id, fid] : labels.detection_fruitlet) {
      bool known = false;
      if (c.clouds) known = std::find(c.clouds->instance.begin(), c.clouds->instance.end(), id) != c.clouds->instance.end();
      for (const auto& m : c.masks) known |= m.id == id;
      if (!known) return Fail(file("labels.json") + ": detection id " + std::to_string(id) + " is not in the capture");
    }
    if (!labels.gt_disparity.empty() && !InsideFolder(labels.gt_disparity))
      return Fail(file("labels.json") + ": gt_disparity '" + labels.gt_disparity + kNotInside);
    if (files.ground_truth && !labels.gt_disparity.empty()) {
      POMONA_ASSIGN(c.gt_disparity, ReadPfm(file(labels.gt_disparity.c_str())));
    }
    c.labels = std::move(labels);
  }
  return c;
}

Status Capture::Save(const std::string& dir, int png_compression) const {
  if (!IsValidDate(date)) return Fail(dir + ": date '" + date + "' is not YYYY-MM-DD");
  if (!camera_info_file.empty() && !InsideFolder(camera_info_file))
    return Fail(dir + ": camera_info '" + camera_info_file + kNotInside);
  if (labels && !labels->gt_disparity.empty() && !InsideFolder(labels->gt_disparity))
    return Fail(dir + ": gt_disparity '" + labels->gt_disparity + kNotInside);
  fs::path target = fs::path(dir);
  if (target.filename().empty()) target = target.parent_path();
  const std::string tmp = TempSibling(target.string());
  std::error_code ec;
  fs::create_directories(tmp, ec);
  if (ec) return Fail(tmp + ": cannot create folder: " + ec.message());
  auto file = [&](const std::string& n) { return (fs::path(tmp) / n).string(); };
  auto write_all = [&]() -> Status {
    nlohmann::json meta = {{"cluster_id", cluster_id},
                           {"tag_id", tag_id ? nlohmann::json(*tag_id) : nlohmann::json(nullptr)},
                           {"date", date},
                           {"camera_info", camera_info_file},
                           {"source", ToString(source)}};
    POMONA_TRY(WriteJson(file("capture.json"), meta));
    if (camera && !camera_info_file.empty()) POMONA_TRY(camera->Save(file(camera_info_file)));
    for (auto [name, img] : {std::pair{"left.png", &left}, std::pair{"right.png", &right}}) {
      if (img->empty()) continue;
      POMONA_TRY(WritePng(file(name), *img, png_compression));
    }
    if (camera) POMONA_TRY(WriteMasks(file("masks.json"), masks));
    if (!disparity.empty()) POMONA_TRY(WritePfm(file("disparity.pfm"), disparity));
    if (labels) {
      POMONA_TRY(WriteLabels(file("labels.json"), *labels));
      if (!gt_disparity.empty() && !labels->gt_disparity.empty()) POMONA_TRY(WritePfm(file(labels->gt_disparity), gt_disparity));
    }
    if (clouds) POMONA_TRY(WritePly(file("clouds.ply"), *clouds));
    return {};
  };
  if (auto s = write_all(); !s.ok()) {
    fs::remove_all(tmp, ec);
    return s;
  }
  // Swap the finished folder in; an older capture of the same name is replaced.
  std::string old;
  if (fs::exists(target)) {
    old = TempSibling(target.string());
    fs::rename(target, old, ec);
    if (ec) return Fail(target.string() + ": cannot move the old capture aside: " + ec.message());
  }
  fs::rename(tmp, target, ec);
  if (ec) return Fail(target.string() + ": cannot rename the new capture into place: " + ec.message());
  if (!old.empty()) fs::remove_all(old, ec);
  return {};
}

}  // namespace pomona
