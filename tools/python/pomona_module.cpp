// The Python module `pomona` (pybind11; tools/python/pomona/__init__.py re-exports it): the
// devices, a capture's fruitlet clouds, association by any method (the paper's transformer or a
// baseline) and the season tracker, numpy arrays in and out. Errors raise pomona.Error with the
// one-line message the CLI prints; the GIL is released while a device or the host pipeline works.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/assoc/association_json.h"
#include "pipeline/assoc/association.h"
#include "pipeline/assoc/capture_cluster.h"
#include "pipeline/assoc/dataset_clouds.h"
#include "pipeline/methods/evaluate.h"
#include "pomona/capture.h"
#include "pipeline/methods/methods.h"
#include "pomona/tracker.h"
#include "runtime/device_report.h"

namespace py = pybind11;

namespace pomona::python {
namespace {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// ErrorCode::kNoDevice: pomona.NoDeviceError, a pomona.Error, so a caller can fall back to
// another device without reading the message.
struct NoDeviceError : Error {
  using Error::Error;
};

template <typename T>
T Take(Result<T> r) {
  if (!r.ok()) {
    if (r.code() == ErrorCode::kNoDevice) throw NoDeviceError(r.error());
    throw Error(r.error());
  }
  return std::move(r).value();
}

py::object FromJson(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

std::shared_ptr<Context> MakeContext(const std::optional<std::string>& device) {
  ContextOptions o;
  if (device) o.device = *device;
  return Take(Context::Create(o));
}

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// {mask id: N x 3 array} -> the fruitlets of one capture, sorted by id.
ClusterCloud ToCluster(const py::dict& clouds, const std::string& what) {
  ClusterCloud c;
  c.source = what;
  for (const auto& [key, value] : clouds) {
    const int id = py::cast<int>(key);
    auto a = FloatArray::ensure(value);
    if (!a || a.ndim() != 2 || a.shape(1) != 3)
      throw Error(what + ": fruitlet " + std::to_string(id) + " is not an N x 3 array of points");
    Fruitlet f;
    f.id = id;
    auto v = a.unchecked<2>();
    f.points.resize(size_t(a.shape(0)));
    for (py::ssize_t i = 0; i < a.shape(0); ++i) f.points[size_t(i)] = {v(i, 0), v(i, 1), v(i, 2)};
    c.fruitlets.push_back(std::move(f));
  }
  std::sort(c.fruitlets.begin(), c.fruitlets.end(), [](const Fruitlet& a, const Fruitlet& b) { return a.id < b.id; });
  return c;
}

py::dict FromCluster(const ClusterCloud& c) {
  py::dict d;
  for (const auto& f : c.fruitlets) {
    FloatArray a({py::ssize_t(f.points.size()), py::ssize_t(3)});
    auto v = a.mutable_unchecked<2>();
    for (size_t i = 0; i < f.points.size(); ++i)
      for (int k = 0; k < 3; ++k) v(py::ssize_t(i), k) = f.points[i][k];
    d[py::int_(f.id)] = std::move(a);
  }
  return d;
}

bool IsPath(const py::handle& h) {
  return py::isinstance<py::str>(h) || py::isinstance(h, py::module_::import("os").attr("PathLike"));
}

// Fruitlet clouds of capture folders (extracted on the device for image captures).
std::vector<ClusterCloud> ClustersOfCaptures(const std::vector<std::string>& dirs, std::shared_ptr<Context>& ctx,
                                             const std::optional<std::string>& device) {
  std::vector<Capture> caps;
  for (const auto& d : dirs) caps.push_back(Take(Capture::Load(d, CaptureFiles::ForExtraction())));
  const bool images = std::any_of(caps.begin(), caps.end(), [](const Capture& c) { return !c.IsScan(); });
  if (images && !ctx) ctx = MakeContext(device);
  std::vector<const Capture*> ptrs;
  for (const auto& c : caps) ptrs.push_back(&c);
  py::gil_scoped_release nogil;
  return Take(CaptureClusters(ctx, ptrs));
}

py::list Devices() {
  auto listing = Take(Context::ListDevices());
  return FromJson(DevicesJson(listing, -1));
}

py::dict Extract(const py::object& capture, std::optional<std::string> device) {
  std::shared_ptr<Context> ctx;
  auto clusters = ClustersOfCaptures({py::str(capture)}, ctx, device);
  return FromCluster(clusters.at(0));
}

// Matcher(method="transformer", model=None, device=None): one method and its device context for
// the object's life (the model loaded once); match(a, b) and match_many([(a, b), ...]) take
// captures as folders or as {mask id: N x 3 array} dicts of fruitlet clouds (centred, metres).
class PyMatcher {
 public:
  PyMatcher(std::string method, std::optional<std::string> model, std::optional<std::string> device, bool scans)
      : device_(std::move(device)) {
    AssociatorOptions o;
    o.method = std::move(method);
    if (model) o.model = *model;
    o.scans = scans;
    if (UsesDevice(o)) ctx_ = MakeContext(device_);
    assoc_ = Take(MakeAssociator(o, ctx_));
  }

  std::string name() const { return assoc_->name(); }

  py::list MatchMany(const py::list& pairs) {
    // Each side a capture folder or a dict of clouds. The folders are extracted together, each
    // once however many pairs it is in (one device batch, as `pomona batch` extracts).
    std::vector<std::pair<py::object, py::object>> sides;
    std::vector<std::string> dirs;
    std::map<std::string, size_t> dir_index;
    for (const auto& item : pairs) {
      auto pair = py::cast<py::tuple>(item);
      if (pair.size() != 2) throw Error("match_many: each item is a pair (a, b)");
      sides.emplace_back(py::object(pair[0]), py::object(pair[1]));
      for (const py::handle h : {sides.back().first, sides.back().second})
        if (IsPath(h) && dir_index.emplace(py::str(h), dirs.size()).second) dirs.push_back(py::str(h));
    }
    std::vector<ClusterCloud> captured;
    if (!dirs.empty()) captured = ClustersOfCaptures(dirs, ctx_, device_);
    std::vector<ClusterCloud> given;  // the dict sides, converted
    given.reserve(2 * sides.size());
    std::vector<CloudPair> in;
    auto cloud_of = [&](py::handle h, const char* what) -> const ClusterCloud* {
      if (IsPath(h)) return &captured[dir_index.at(py::str(h))];
      given.push_back(ToCluster(py::cast<py::dict>(h), what));
      return &given.back();
    };
    for (const auto& [a, b] : sides) {
      const ClusterCloud* ca = cloud_of(a, "a");
      in.emplace_back(ca, cloud_of(b, "b"));
    }
    std::vector<Association> res;
    {
      py::gil_scoped_release nogil;
      res = Take(assoc_->Run(in));
    }
    py::list out;
    for (const auto& r : res) out.append(FromJson(ToJson(r).dump()));
    return out;
  }

  py::object Match(const py::object& a, const py::object& b) {
    py::list pairs;
    pairs.append(py::make_tuple(a, b));
    return MatchMany(pairs)[0];
  }

 private:
  std::optional<std::string> device_;
  std::shared_ptr<Context> ctx_;
  std::unique_ptr<Associator> assoc_;
};

// Tracker(store, method="transformer", history=9, device=None): the season store (SQLite) and
// its tracker; add_capture(folder) gives each fruitlet its persistent id and diameter (the
// `pomona track` JSON line as a dict).
class PyTracker {
 public:
  PyTracker(const std::string& store, std::string method, int history, std::optional<std::string> device) {
    TrackerOptions o;
    o.method.method = std::move(method);
    o.history = history;
    std::shared_ptr<Context> ctx;  // null: the tracker makes one as Context::Create picks it
    if (device) ctx = MakeContext(device);
    tracker_ = Take(Tracker::Open(store, o, ctx));
  }

  py::object AddCapture(const py::object& folder) {
    const std::string dir = py::str(folder);
    TrackResult r;
    {
      py::gil_scoped_release nogil;
      r = Take(tracker_->AddCaptureFolder(dir));
    }
    return FromJson(TrackResultJson(r));
  }

  py::list Observations(const std::string& capture) {
    py::list out;
    for (const auto& o : Take(tracker_->CaptureObservations(capture))) {
      py::dict d;
      d["mask"] = o.mask;
      d["fruitlet"] = o.fruitlet;
      d["number"] = o.number;
      d["diameter_mm"] = o.diameter_mm ? py::object(py::float_(*o.diameter_mm)) : py::none();
      d["score"] = o.score;
      d["centroid"] = py::make_tuple(o.centroid.x(), o.centroid.y(), o.centroid.z());
      out.append(d);
    }
    return out;
  }

 private:
  std::unique_ptr<Tracker> tracker_;
};

py::object Evaluate(const py::object& dataset, const std::string& method, const std::string& split,
                    std::optional<std::string> model, std::optional<std::string> device) {
  EvalOptions o;
  o.split = split;
  o.method.method = method;
  if (model) o.method.model = *model;
  std::shared_ptr<Context> ctx;
  if (UsesDevice(o.method)) ctx = MakeContext(device);
  const std::string dir = py::str(dataset);
  EvalReport r;
  {
    py::gil_scoped_release nogil;
    // The split's captures without extracted clouds are extracted first (DATASET/clouds/), as
    // `pomona eval` does; on the given device, else the best one.
    const Dataset ds = Take(Dataset::Load(dir));
    const auto missing = CapturesToExtract(ds, Take(SplitPairs(ds, split)));
    if (!missing.empty()) {
      if (!ctx) ctx = MakeContext(device);
      Take(ExtractDatasetClouds(ds, missing, ctx));
    }
    r = Take(EvaluateDataset(dir, o, ctx));
  }
  return FromJson(EvalReportJson(r).dump());
}

}  // namespace
}  // namespace pomona::python

PYBIND11_MODULE(_pomona, m) {
  using namespace pomona::python;
  m.doc() = "Pomona: association of apple fruitlets across days (the C++ engine's Python module)";
  m.attr("__version__") = POMONA_VERSION;
  auto& error = py::register_exception<Error>(m, "Error", PyExc_RuntimeError);
  py::register_exception<NoDeviceError>(m, "NoDeviceError", error.ptr());
  m.def("devices", &Devices, "The Vulkan devices (and the native CPU backend) with their capabilities, as dicts.");
  m.def("extract", &Extract, py::arg("capture"), py::arg("device") = py::none(),
        "A capture folder's fruitlet clouds: {mask id: N x 3 float32 array, centred, metres}.");
  py::class_<PyMatcher>(m, "Matcher")
      .def(py::init<std::string, std::optional<std::string>, std::optional<std::string>, bool>(),
           py::arg("method") = "transformer", py::arg("model") = py::none(), py::arg("device") = py::none(),
           py::arg("scans") = false)
      .def_property_readonly("name", &PyMatcher::name)
      .def("match", &PyMatcher::Match, py::arg("a"), py::arg("b"),
           "Which fruitlet of A (earlier) is which of B: {matches: [{a_mask, b_mask, score}], unmatched_a, unmatched_b}.")
      .def("match_many", &PyMatcher::MatchMany, py::arg("pairs"), "match() over many pairs in one device submission.");
  py::class_<PyTracker>(m, "Tracker")
      .def(py::init<const std::string&, std::string, int, std::optional<std::string>>(), py::arg("store"),
           py::arg("method") = "transformer", py::arg("history") = 9, py::arg("device") = py::none())
      .def("add_capture", &PyTracker::AddCapture, py::arg("folder"))
      .def("observations", &PyTracker::Observations, py::arg("capture"));
  m.def("evaluate", &Evaluate, py::arg("dataset"), py::arg("method") = "transformer", py::arg("split") = "test",
        py::arg("model") = py::none(), py::arg("device") = py::none(),
        "Precision / recall / F1 of a method on a dataset's split, overall and by day gap (as `pomona eval --json`); "
        "image captures need their clouds extracted first (`pomona extract-dataset DATASET`).");
}
