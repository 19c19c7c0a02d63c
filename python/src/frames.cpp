// lidarq._lidarq.frames(): every input lidarq reads (a frame file, and the captures and bags
// whose readers register in open_frame_source) as an iterator of Frame objects.

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "source_frames.hpp"

namespace lidarq::python {

void add_frame_fields(Json& record, const PyFrame& f) {
  if (f.kind == "frame-file") return;
  // As the CLI adds them (cli::add_source_fields), so the records are scan's byte for byte.
  cli::InputFrame input;
  input.container = true;
  input.frame_index = f.frame.frame_index;
  input.timestamp = f.frame.timestamp;
  input.record_fields = f.frame.record_fields;
  input.warnings = f.frame.warnings;
  cli::add_source_fields(record, input);
}

Json frame_fields(const PyFrame& f) {
  Json r = Json::object();
  add_frame_fields(r, f);
  return r;
}

namespace {

// The cloud as an (N, 4) or, with rings, (N, 5) float32 array: x, y, z, intensity[, ring].
py::array_t<float> points_array(const PointCloud& c) {
  const std::size_t n = c.size(), k = c.has_ring() ? 5 : 4;
  py::array_t<float> a({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(k)});
  float* out = a.mutable_data();
  for (std::size_t i = 0; i < n; ++i) {
    float* row = out + i * k;
    row[0] = c.x[i];
    row[1] = c.y[i];
    row[2] = c.z[i];
    row[3] = c.intensity.size() == n ? c.intensity[i] : 0.0f;
    if (k == 5) row[4] = static_cast<float>(c.ring[i]);
  }
  return a;
}

py::array_t<float> plane(const RangeImage& im, const std::vector<float>& v) {
  py::array_t<float> a({static_cast<py::ssize_t>(im.rows()), static_cast<py::ssize_t>(im.cols())});
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// An open input read front to back, the GIL released while it reads.
class FrameIterator {
 public:
  FrameIterator(std::string path, std::unique_ptr<FrameSource> source)
      : path_(std::move(path)), source_(std::move(source)) {}

  PyFrame next() {
    std::optional<Result<SourceFrame>> got;
    {
      py::gil_scoped_release release;
      got = source_->next();
    }
    if (!got) throw py::stop_iteration();
    if (!*got) raise_error(got->error());
    return PyFrame{path_, source_->kind(), std::move(got->value())};
  }
  std::string kind() const { return source_->kind(); }

 private:
  std::string path_;
  std::unique_ptr<FrameSource> source_;
};

}  // namespace

void add_frames(py::module_& m) {
  py::class_<PyFrame>(m, "Frame",
                      "One frame of an input: its points (or range image) and where it came from.")
      .def_readonly("source", &PyFrame::source, "The input's path.")
      .def_readonly("kind", &PyFrame::kind, "The input's kind: \"frame-file\", a capture's, a bag's.")
      .def_property_readonly("frame_index", [](const PyFrame& f) { return f.frame.frame_index; },
                             "0-based position of the frame in its input.")
      .def_property_readonly("timestamp", [](const PyFrame& f) { return f.frame.timestamp; },
                             "Seconds (sensor or header time), or None.")
      .def_property_readonly("is_image", [](const PyFrame& f) {
        return std::holds_alternative<RangeImage>(f.frame.frame);
      }, "True for a range image (.npy, sensor-native captures), False for points.")
      .def_property_readonly("points", [](const PyFrame& f) -> py::object {
        if (const auto* c = std::get_if<PointCloud>(&f.frame.frame)) return points_array(*c);
        return py::none();
      }, "(N, 4) float32 x, y, z, intensity, or (N, 5) with the ring; None for an image.")
      .def_property_readonly("image", [](const PyFrame& f) -> py::object {
        if (const auto* im = std::get_if<RangeImage>(&f.frame.frame))
          return py::make_tuple(plane(*im, im->range), plane(*im, im->intensity));
        return py::none();
      }, "(range, intensity) as two (rows, cols) float32 arrays; None for points.")
      .def_property_readonly("fields", [](const PyFrame& f) { return to_python(frame_fields(f)); },
                             "What the frame's record adds after \"source\" (frame_index, "
                             "timestamp, the source's fields, warnings); {} for a frame file.")
      .def_property_readonly("warnings", [](const PyFrame& f) {
        py::list l;
        for (const auto& w : f.frame.warnings) {
          py::dict d;
          d["kind"] = w.kind;
          d["message"] = w.message;
          l.append(d);
        }
        return l;
      }, "[{\"kind\", \"message\"}]: what is wrong with the frame that did not stop it.")
      .def("__repr__", [](const PyFrame& f) {
        return "<lidarq.Frame " + f.source + " #" + std::to_string(f.frame.frame_index) + ">";
      });

  py::class_<FrameIterator>(m, "FrameIterator")
      .def("__iter__", [](FrameIterator& it) -> FrameIterator& { return it; })
      .def("__next__", &FrameIterator::next)
      .def_property_readonly("kind", &FrameIterator::kind);

  m.def("open_frames",
        [](const std::string& path, const std::string& config, const OptionTexts& options,
           const std::optional<std::vector<double>>& elevation_table, const OptionTexts& sources) {
          const FrameSetup setup = setup_of(options, config, elevation_table);
          const CallOptions call = value_or_raise(
              call_options(options, sources, config, std::nullopt, std::nullopt, setup));
          auto source = value_or_raise(open_frame_source(path, setup, call.sources));
          return FrameIterator(path, std::move(source));
        },
        py::arg("path"), py::arg("config"), py::arg("options"), py::arg("elevation_table"),
        py::arg("sources"));
}

}  // namespace lidarq::python
