// A capture: one folder holding one stereo shot (or one scan) of one cluster on one date.
//   capture.json     cluster_id, tag_id (int|null), date YYYY-MM-DD, camera_info (a file name
//                    inside the folder, "" for scans), source synthetic|real
//   camera_info.yml  rectified calibration, any form of camera_info.h (image captures)
//   left.png right.png  rectified 8-bit colour         (image captures)
//   masks.json       COCO instance masks               (image captures)
//   disparity.pfm    optional external disparity, <= 0 invalid
//   labels.json      optional ground truth (labels.h); synthetic adds gt_disparity.pfm
//   clouds.ply       scan captures: points with an instance id per organ (ply.h)
#pragma once
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pomona/camera_info.h"
#include "pomona/labels.h"
#include "pomona/mask.h"
#include "pomona/ply.h"
#include "pomona/status.h"

namespace pomona {

enum class CaptureSource { kSynthetic, kReal };
const char* ToString(CaptureSource s);

// Which pixel files Capture::Load decodes (metadata, camera, masks, labels and clouds are always
// read and checked; a file not decoded must still exist where the format requires it).
struct CaptureFiles {
  bool left = true, disparity = true;
  bool ground_truth = true;  // the labels' gt_disparity
  // right.png: always, or only where there is no disparity.pfm (the stereo matcher's input).
  bool right = true, right_only_without_disparity = false;
  // right.png's rows decoded: all (-1), or down to this many rows below the masks' lowest (the
  // rest zero; Capture::right_rows says how many were read). No masks: none.
  int right_rows_past_masks = -1;
  static constexpr int kMatcherRowsPastMasks = 64;  // the matcher's roi margin (48) + census window
  // What extracting clouds reads (CaptureExtractor): the left image (tag, matcher), the
  // disparity file, the right image only where there is no disparity file and only down to the
  // masks' band, never the ground truth. Skipping those saves a 6 MB PFM and a 4.7 MB PNG a capture.
  static CaptureFiles ForExtraction() {
    return {.ground_truth = false, .right_only_without_disparity = true, .right_rows_past_masks = kMatcherRowsPastMasks};
  }
  // Nothing but metadata (Load's load_images=false).
  static CaptureFiles None() { return {false, false, false, false, false}; }
};

struct Capture {
  std::string name;                 // folder name; pairs.json refers to captures by it
  std::string cluster_id;
  std::optional<int> tag_id;
  std::string date;                 // YYYY-MM-DD
  std::string camera_info_file = "camera_info.yml";  // "" when the capture has no camera
  CaptureSource source = CaptureSource::kReal;

  std::optional<CameraInfo> camera;
  cv::Mat3b left, right;            // BGR (OpenCV order); empty when not loaded
  int right_rows = -1;              // rows of `right` decoded from its file, the rest zero; -1: all
  std::vector<Mask> masks;
  cv::Mat1f disparity;              // empty when absent or not loaded
  std::optional<Labels> labels;
  cv::Mat1f gt_disparity;           // synthetic; empty when absent or not loaded
  std::optional<PlyCloud> clouds;   // scan captures

  bool IsScan() const { return clouds.has_value(); }
  int width() const { return camera ? camera->width : left.cols; }
  int height() const { return camera ? camera->height : left.rows; }

  // Reads the folder. load_images=false skips the pixel files (PNGs and PFMs) but still reads
  // and checks metadata, camera, masks, labels and clouds. One-line errors name the file.
  static Result<Capture> Load(const std::string& dir, bool load_images = true);
  // The same, reading only the pixel files `files` names.
  static Result<Capture> Load(const std::string& dir, const CaptureFiles& files);
  // Writes every present part into a temp folder beside dir, then renames it over dir.
  // png_compression: 0..9 (1 is fast and is what the synthesizer uses).
  Status Save(const std::string& dir, int png_compression = 1) const;
};

// Days from a to b (both YYYY-MM-DD); fails on a malformed date.
Result<int> DaysBetween(const std::string& a, const std::string& b);
bool IsValidDate(const std::string& date);

}  // namespace pomona
