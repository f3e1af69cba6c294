#include "pipeline/capture/tag_detect.h"

#include <memory>
#include <mutex>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

namespace pomona {
namespace {

// Adding the family builds its decode table (tens of ms for tag36h11 with 2-bit correction), so
// detectors are made once and kept for the process in a free list: a call takes one (or makes
// one when all are in use) and puts it back. A detector is not safe to share across threads,
// and thread_local ones were rebuilt for every batch's fresh threads (ForEachOnCores).
struct Detector {
  apriltag_family_t* tf = tag36h11_create();
  apriltag_detector_t* td = apriltag_detector_create();
  Detector() {
    apriltag_detector_add_family(td, tf);
    td->nthreads = 1;
  }
  ~Detector() {
    apriltag_detector_destroy(td);
    tag36h11_destroy(tf);
  }
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;
};

class DetectorPool {
 public:
  std::unique_ptr<Detector> Take() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        auto d = std::move(free_.back());
        free_.pop_back();
        return d;
      }
    }
    return std::make_unique<Detector>();
  }
  void Give(std::unique_ptr<Detector> d) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(d));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<Detector>> free_;
};

DetectorPool& Pool() {
  static DetectorPool pool;
  return pool;
}

}  // namespace

void WarmTagDetectors(int count) {
  std::vector<std::unique_ptr<Detector>> made;
  for (int i = 0; i < count; ++i) made.push_back(Pool().Take());
  for (auto& d : made) Pool().Give(std::move(d));
}

std::vector<TagDetection> DetectTags36h11(const cv::Mat1b& gray, float decimate) {
  std::vector<TagDetection> out;
  if (gray.empty()) return out;
  std::unique_ptr<Detector> det = Pool().Take();
  apriltag_detector_t* td = det->td;
  td->quad_decimate = decimate;
  cv::Mat1b g = gray.isContinuous() ? gray : gray.clone();
  image_u8_t im = {g.cols, g.rows, static_cast<int32_t>(g.step[0]), g.data};
  zarray_t* dets = apriltag_detector_detect(td, &im);
  for (int i = 0; i < zarray_size(dets); ++i) {
    apriltag_detection_t* d;
    zarray_get(dets, i, &d);
    TagDetection t;
    t.id = d->id;
    t.hamming = d->hamming;
    t.decision_margin = d->decision_margin;
    t.centre = {d->c[0], d->c[1]};
    for (int k = 0; k < 4; ++k) t.corners[k] = {d->p[k][0], d->p[k][1]};
    out.push_back(t);
  }
  apriltag_detections_destroy(dets);
  Pool().Give(std::move(det));
  return out;
}

}  // namespace pomona
