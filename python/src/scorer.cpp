// lidarq._lidarq.Scorer: one FallbackScorer (device, pipelines and buffers kept across calls)
// and one FrameSetup; every record is built by the CLI's own record code (tools/lidarq/).

#include <cstdlib>
#include <mutex>
#include <string_view>

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "cpu/cpu_scorer.hpp"
#include "frame_loader.hpp"
#include "lidarq/fallback_scorer.hpp"
#include "lidarq/validation_log.hpp"
#include "scan_journal.hpp"
#include "scan_record.hpp"

namespace lidarq::python {

namespace {

bool validation_requested() {  // as the CLI: LIDARQ_VALIDATION=1 turns the layers on
  const char* env = std::getenv("LIDARQ_VALIDATION");
  return env && *env && std::string_view(env) != "0";
}

// `body` with `fields` inserted after its "source".
Json after_source(const Json& body, const Json& fields) {
  if (fields.empty()) return body;
  Json r;
  r["source"] = body.at("source");
  for (const auto& [k, v] : fields.items()) r[k] = v;
  for (const auto& [k, v] : body.items())
    if (k != "source") r[k] = v;
  return r;
}

// A Python `cells` record's per-cell values as (grid rows, grid cols) NumPy arrays: n as
// int32, the others as float64 with NaN where the JSON has null.
void cells_as_arrays(py::dict& record, const FrameScore& score) {
  if (!record.contains("cells")) return;
  const auto shape = std::vector<py::ssize_t>{score.grid.rows, score.grid.cols};
  auto doubles = [&](const std::vector<double>& v) {
    py::array_t<double> a(shape);
    std::copy(v.begin(), v.end(), a.mutable_data());
    return a;
  };
  py::array_t<int32_t> n(shape);
  std::copy(score.n.begin(), score.n.end(), n.mutable_data());
  py::dict cells = record["cells"].cast<py::dict>();
  cells["n"] = n;
  cells["moran"] = doubles(score.moran);
  cells["multiplier"] = doubles(score.multiplier);
  cells["mean_intensity"] = doubles(score.mean_intensity);
}

}  // namespace

FrameSetup setup_of(const std::vector<std::pair<std::string, std::string>>& options,
                    const std::string& config,
                    const std::optional<std::vector<double>>& elevation_table) {
  SetupRequest request;
  for (const auto& [name, text] : options) check(set_option(request.flags, name, text));
  if (elevation_table) request.flags.elevation_table = *elevation_table;
  request.config_file = config;
  // A config file written for the CLI may hold these; the Scorer takes them as arguments.
  request.caller_keys = {"backend", "device", "cells", "threshold"};
  return value_or_raise(make_frame_setup(request));
}

class PyScorer {
 public:
  PyScorer(const std::string& backend, const std::string& device, const std::string& config,
           int threads, const std::vector<std::pair<std::string, std::string>>& options,
           const std::optional<std::vector<double>>& elevation_table)
      : setup_(setup_of(options, config, elevation_table)), setup_json_(cli::setup_json(setup_)) {
    const Backend requested = value_or_raise(parse_backend(backend));
    FallbackOptions fo;
    fo.scorer.device = device;
    if (validation_requested()) fo.scorer.validation = log_ = std::make_shared<ValidationLog>();
    if (threads > 0)
      fo.factory = [threads, so = fo.scorer](Backend b) -> Result<std::unique_ptr<Scorer>> {
        if (b == Backend::cpu) return make_cpu_scorer(threads);
        return make_scorer(b, so);
      };
    Result<std::unique_ptr<FallbackScorer>> made = fail(Errc::internal, "not made");
    {
      py::gil_scoped_release release;
      made = FallbackScorer::create(requested, std::move(fo));
    }
    scorer_ = value_or_raise(std::move(made));
    warn();
  }

  py::dict score_points(py::handle points, bool cells, const std::string& source) {
    PointsArg p = points_arg(points);
    return score_released(source, cells, [&] { return frame_image(p.rows, setup_); });
  }

  py::dict score_image(py::handle range, py::handle intensity, bool cells,
                       const std::string& source) {
    RangeImage image = image_arg(range, intensity, setup_);
    return score_released(source, cells, [&] { return frame_image(std::move(image), setup_); });
  }

  py::dict score_frame(const PyFrame& f, bool cells) {
    const Frame& frame = f.frame.frame;
    return score_released(
        f.source, cells,
        [&]() -> Result<SetupFrame> {
          if (const auto* cloud = std::get_if<PointCloud>(&frame)) return frame_image(*cloud, setup_);
          return frame_image(std::get<RangeImage>(frame), setup_);
        },
        frame_fields(f));
  }

  // `lidarq score FILE`'s record of a plain frame file (labels and all), or one record per
  // frame of a container (an error record for a frame that cannot be read).
  py::list score_path(const std::string& path, bool cells) {
    py::list out;
    if (!is_container_file(path)) {
      out.append(score_released(path, cells, [&] {
        auto loaded = load_frame(path, setup_);
        return loaded;
      }));
      return out;
    }
    auto source = value_or_raise(open_frame_source(path, setup_));
    for (;;) {
      std::optional<Result<SourceFrame>> next;
      {
        py::gil_scoped_release release;
        next = source->next();
      }
      if (!next) break;
      if (!*next) {
        const SourceError& e = *source->last_error();
        Json fields = Json::parse(e.record_fields);
        fields["frame_index"] = e.frame_index;
        out.append(to_python(after_source(cli::error_record(path, e.error, &setup_json_, &scorer_->choice()), fields)));
        continue;
      }
      PyFrame f{path, source->kind(), std::move(next->value())};
      out.append(score_frame(f, cells));
    }
    return out;
  }

  // Each item: (N, 4|5) points, a (range, intensity) pair, or a Frame. All are turned into
  // images first, then scored by the backend's batch (one submission on a device).
  py::list score_batch(const py::list& items, bool cells, const std::string& source) {
    std::vector<SetupFrame> frames;
    std::vector<std::string> sources;
    std::vector<Json> fields;
    std::vector<PointsArg> held;  // the arrays the frames are read from, alive until projected
    held.reserve(items.size());
    std::vector<std::function<Result<SetupFrame>()>> make;
    for (py::handle item : items) {
      if (py::isinstance<PyFrame>(item)) {
        const PyFrame& f = item.cast<const PyFrame&>();
        sources.push_back(f.source);
        fields.push_back(frame_fields(f));
        make.push_back([this, &f]() -> Result<SetupFrame> {
          if (const auto* c = std::get_if<PointCloud>(&f.frame.frame)) return frame_image(*c, setup_);
          return frame_image(std::get<RangeImage>(f.frame.frame), setup_);
        });
      } else if (py::isinstance<py::tuple>(item) && py::len(item) == 2) {
        auto t = item.cast<py::tuple>();
        auto image = std::make_shared<RangeImage>(image_arg(t[0], t[1], setup_));
        sources.push_back(source);
        fields.push_back(Json::object());
        make.push_back([this, image] { return frame_image(std::move(*image), setup_); });
      } else {
        held.push_back(points_arg(item));
        sources.push_back(source);
        fields.push_back(Json::object());
        make.push_back([this, rows = held.back().rows] { return frame_image(rows, setup_); });
      }
    }
    Result<std::vector<FrameScore>> scores = std::vector<FrameScore>{};
    Backend backend = Backend::cpu;
    std::string device;
    std::optional<Error> failed;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      live();
      std::vector<RangeImage> images;
      for (std::size_t i = 0; i < make.size() && !failed; ++i) {
        auto f = make[i]();
        if (!f) failed = f.error().with_context(sources[i]);
        else {
          frames.push_back(std::move(f).value());
          images.push_back(frames.back().image);
        }
      }
      if (!failed) {
        scores = scorer_->score_batch(images, setup_.metric);
        backend = scorer_->backend();
        device = scorer_->device();
      }
      take_warning();
    }
    warn();
    if (failed) raise_error(*failed);
    if (!scores) raise_error(scores.error());
    py::list out;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      ScoredFrame s;
      s.score = (*scores)[i];
      s.backend = backend;
      s.device = device;
      out.append(to_dict(sources[i], frames[i], s, cells, fields[i]));
    }
    return out;
  }

  // The fleet job's unit of work: the records `lidarq scan` writes for one input of its
  // sequence (an error record when it cannot be scored), as JSON Lines text.
  std::vector<std::string> scan_records(const std::string& path, int index,
                                        std::optional<double> timestamp, bool cells) {
    const cli::ScanInput input{path, index, timestamp};
    std::vector<std::string> out;
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    live();
    auto error = [&](const Error& e, const Json& fields) {
      return cli::dump_line(cli::sequence_record(
          input, after_source(cli::error_record(path, e, &setup_json_, &scorer_->choice()), fields)));
    };
    auto scored = [&](Result<SetupFrame> frame, const Json& fields) {
      if (!frame) return error(frame.error(), fields);
      ScoredFrame s = scorer_->score_frame(frame->image, setup_.metric);
      take_warning();
      if (!s.score) return error(s.score.error().with_context(path), fields);
      return cli::dump_line(cli::sequence_record(input, after_source(body(path, *frame, s, cells), fields)));
    };
    if (!is_container_file(path)) {
      out.push_back(scored(load_frame(path, setup_), Json::object()));
      return out;
    }
    auto source = open_frame_source(path, setup_);
    if (!source) {
      out.push_back(error(source.error(), Json::object()));
      return out;
    }
    while (auto next = (*source)->next()) {
      if (!*next) {
        const SourceError& e = *(*source)->last_error();
        Json fields = Json::parse(e.record_fields);
        fields["frame_index"] = e.frame_index;
        out.push_back(error(e.error, fields));
        continue;
      }
      PyFrame f{path, (*source)->kind(), std::move(next->value())};
      const Json fields = frame_fields(f);
      const Frame& frame = f.frame.frame;
      if (const auto* cloud = std::get_if<PointCloud>(&frame))
        out.push_back(scored(frame_image(*cloud, setup_), fields));
      else
        out.push_back(scored(frame_image(std::get<RangeImage>(frame), setup_), fields));
    }
    return out;
  }

  std::string backend() const { return to_string(live_scorer().backend()); }
  std::string device() const { return live_scorer().device(); }
  py::dict choice() const {
    const BackendChoice& c = live_scorer().choice();
    py::dict d;
    d["requested"] = to_string(c.requested);
    d["backend"] = to_string(c.backend);
    d["reason"] = c.reason;
    return d;
  }
  py::object setup() const { return to_python(setup_json_); }
  std::string setup_json() const { return setup_json_.dump(); }
  std::vector<std::string> validation_messages() const {
    return log_ ? log_->messages() : std::vector<std::string>{};
  }
  void close() {
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    scorer_.reset();
  }

 private:
  const FallbackScorer& live_scorer() const {
    if (!scorer_) throw py::value_error("the Scorer is closed");
    return *scorer_;
  }
  // With or without the GIL: a C++ exception, translated once the GIL is back.
  void live() const {
    if (!scorer_) throw py::value_error("the Scorer is closed");
  }

  // Makes the frame's image and scores it without the GIL, one call at a time.
  template <class MakeFrame>
  py::dict score_released(const std::string& source, bool cells, MakeFrame make,
                          const Json& fields = Json::object()) {
    std::optional<Error> failed;
    SetupFrame frame;
    ScoredFrame s;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      live();
      auto made = make();
      if (!made) {
        failed = made.error();
      } else {
        frame = std::move(made).value();
        s = scorer_->score_frame(frame.image, setup_.metric);
        take_warning();
        if (!s.score) failed = s.score.error().with_context(source);
      }
    }
    warn();
    if (failed) raise_error(*failed);
    return to_dict(source, frame, s, cells, fields);
  }

  Json body(const std::string& source, const SetupFrame& frame, const ScoredFrame& s,
            bool cells) const {
    const ProjectionStats& st = frame.stats;
    Json r = cli::frame_record(source, *s.score,
                               {st.points_in, st.points_used, st.out_of_fov, st.invalid},
                               {&setup_.metric, s.backend, s.device, &scorer_->choice(), cells,
                                &setup_json_});
    if (frame.cloud) cli::add_label_counts(r, *frame.cloud);
    cli::add_input_findings(r, frame, *s.score, setup_.metric);  // "warnings", "trouble"
    return r;
  }

  py::dict to_dict(const std::string& source, const SetupFrame& frame, const ScoredFrame& s,
                   bool cells, const Json& fields) const {
    py::dict d = to_python(after_source(body(source, frame, s, cells), fields));
    cells_as_arrays(d, *s.score);
    return d;
  }

  // Called with the lock held: keeps the fallback's one warning for warn().
  void take_warning() {
    if (auto w = scorer_->take_warning()) warnings_.push_back(*w);
  }
  // Called with the GIL: each kept warning as a Python RuntimeWarning.
  void warn() {
    std::vector<std::string> w;
    {
      std::lock_guard lock(mutex_);
      w.swap(warnings_);
      if (scorer_)
        if (auto now = scorer_->take_warning()) w.push_back(*now);
    }
    for (const auto& m : w)
      PyErr_WarnEx(PyExc_RuntimeWarning, ("lidarq: warning: " + m).c_str(), 1);
  }

  FrameSetup setup_;
  Json setup_json_;
  std::shared_ptr<ValidationLog> log_;
  std::unique_ptr<FallbackScorer> scorer_;
  std::mutex mutex_;
  std::vector<std::string> warnings_;
};

void add_scorer(py::module_& m) {
  py::class_<PyScorer>(m, "Scorer", "The compiled scorer behind lidarq.Scorer (see there).")
      .def(py::init<const std::string&, const std::string&, const std::string&, int,
                    const std::vector<std::pair<std::string, std::string>>&,
                    const std::optional<std::vector<double>>&>(),
           py::arg("backend"), py::arg("device"), py::arg("config"), py::arg("threads"),
           py::arg("options"), py::arg("elevation_table"))
      .def("score_points", &PyScorer::score_points, py::arg("points"), py::arg("cells"),
           py::arg("source"))
      .def("score_image", &PyScorer::score_image, py::arg("range"), py::arg("intensity"),
           py::arg("cells"), py::arg("source"))
      .def("score_frame", &PyScorer::score_frame, py::arg("frame"), py::arg("cells"))
      .def("score_path", &PyScorer::score_path, py::arg("path"), py::arg("cells"))
      .def("score_batch", &PyScorer::score_batch, py::arg("items"), py::arg("cells"),
           py::arg("source"))
      .def("scan_records", &PyScorer::scan_records, py::arg("path"), py::arg("index"),
           py::arg("timestamp"), py::arg("cells"))
      .def_property_readonly("backend", &PyScorer::backend)
      .def_property_readonly("device", &PyScorer::device)
      .def_property_readonly("choice", &PyScorer::choice)
      .def_property_readonly("setup", &PyScorer::setup)
      .def_property_readonly("setup_json", &PyScorer::setup_json)
      .def("validation_messages", &PyScorer::validation_messages)
      .def("close", &PyScorer::close);
}

}  // namespace lidarq::python
