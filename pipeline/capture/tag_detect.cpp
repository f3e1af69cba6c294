#include "pipeline/capture/tag_detect.h"

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

namespace pomona {
namespace {

// Adding the family builds its decode table (tens of ms for tag36h11 with 2-bit correction), so
// each thread keeps one detector for the process; a detector is not safe to share across threads.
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

}  // namespace

std::vector<TagDetection> DetectTags36h11(const cv::Mat1b& gray, float decimate) {
  std::vector<TagDetection> out;
  if (gray.empty()) return out;
  thread_local Detector det;
  apriltag_detector_t* td = det.td;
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
  return out;
}

}  // namespace pomona
