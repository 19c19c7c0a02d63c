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
#include "lidarq/frame_reader.hpp"
#include "lidarq/validation_log.hpp"
#include "scan_journal.hpp"
#include "scan_record.hpp"
#include "source_frames.hpp"
#include "verdict_record.hpp"

namespace lidarq::python {

namespace {

bool validation_requested() {  // as the CLI: LIDARQ_VALIDATION=1 turns the layers on
  const char* env = std::getenv("LIDARQ_VALIDATION");
  return env && *env && std::string_view(env) != "0";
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

FrameSetup setup_of(const OptionTexts& options,
                    const std::string& config,
                    const std::optional<std::vector<double>>& elevation_table) {
  SetupRequest request;
  for (const auto& [name, text] : options) check(set_option(request.flags, name, text));
  if (elevation_table) request.flags.elevation_table = *elevation_table;
  request.config_file = config;
  // A config file written for the CLI may hold these; the Scorer takes them as arguments.
  request.caller_keys = scorer_config_keys();
  return value_or_raise(make_frame_setup(request));
}

class PyScorer {
 public:
  PyScorer(const std::string& backend, const std::string& device, const std::string& config,
           int threads, const OptionTexts& options,
           const std::optional<std::vector<double>>& elevation_table, const OptionTexts& sources,
           std::optional<double> threshold, const std::optional<CalibrationEntries>& calibration,
           const std::optional<OptionTexts>& source_setup)
      : setup_(setup_of(options, config, elevation_table)),
        setup_json_(cli::setup_json(setup_)),
        call_(value_or_raise(call_options(source_setup.value_or(options), sources, config,
                                          threshold, calibration, setup_))),
        threads_(threads) {
    if (!call_.warning.empty())
      PyErr_WarnEx(PyExc_RuntimeWarning, ("lidarq: warning: " + call_.warning).c_str(), 1);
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
    return score_released(
        f.source, cells, [&] { return image_of(f); },
        [&](Json& record) { add_frame_fields(record, f); });
  }

  // `lidarq score FILE`'s record of a plain frame file (labels and all), or its records of
  // every frame of a container (an error record for a frame that cannot be read).
  py::list score_path(const std::string& path, bool cells) {
    py::list out;
    if (!is_container_file(path)) {
      out.append(score_released(path, cells, [&] { return load_frame(path, setup_); }));
      return out;
    }
    std::vector<std::pair<Json, std::optional<FrameScore>>> records;
    {
      py::gil_scoped_release release;
      std::lock_guard lock(mutex_);
      live();
      cli::for_each_frame(path, setup_, call_.sources, 0, [&](cli::InputFrame& f) {
        auto [record, score] = record_of(path, f.image, cells);
        cli::add_source_fields(record, f);
        records.emplace_back(std::move(record), std::move(score));
        return true;
      }, false, &reader());
    }
    warn();
    for (auto& [record, score] : records) out.append(to_dict(record, score ? &*score : nullptr));
    return out;
  }

  // Each item: (N, 4|5) points, a (range, intensity) pair, or a Frame. All are turned into
  // images first, then scored by the backend's batch (one submission on a device).
  py::list score_batch(const py::list& items, bool cells, const std::string& source) {
    std::vector<SetupFrame> frames;
    std::vector<std::string> sources;
    std::vector<const PyFrame*> of_frame;  // the Frame each item is, or null
    std::vector<PointsArg> held;  // the arrays the frames are read from, alive until projected
    held.reserve(items.size());
    std::vector<std::function<Result<SetupFrame>()>> make;
    for (py::handle item : items) {
      if (py::isinstance<PyFrame>(item)) {
        const PyFrame& f = item.cast<const PyFrame&>();
        sources.push_back(f.source);
        of_frame.push_back(&f);
        make.push_back([this, &f] { return image_of(f); });
      } else if (py::isinstance<py::tuple>(item) && py::len(item) == 2) {
        auto t = item.cast<py::tuple>();
        auto image = std::make_shared<RangeImage>(image_arg(t[0], t[1], setup_));
        sources.push_back(source);
        of_frame.push_back(nullptr);
        make.push_back([this, image] { return frame_image(std::move(*image), setup_); });
      } else {
        held.push_back(points_arg(item));
        sources.push_back(source);
        of_frame.push_back(nullptr);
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
      Json record = body(sources[i], frames[i], s, cells);
      if (of_frame[i]) add_frame_fields(record, *of_frame[i]);
      out.append(to_dict(record, &*s.score));
    }
    return out;
  }

  // The fleet job's unit of work: the records `lidarq scan` writes for one input of its
  // sequence (an error record for what cannot be scored), as JSON Lines text; of a container,
  // those of `count` frames from frame `first` on (all the rest when count < 0).
  std::vector<std::string> scan_records(const std::string& path, int index,
                                        std::optional<double> timestamp, bool cells,
                                        int64_t first, int64_t count) {
    const cli::ScanInput input{path, index, timestamp};
    std::vector<std::string> out;
    py::gil_scoped_release release;
    std::lock_guard lock(mutex_);
    live();
    if (!is_container_file(path)) {
      // As scan reads its files: into one kept frame.
      Status loaded = reader().load(path, file_frame_);
      Json record = loaded ? record_of(path, file_frame_, cells).first
                           : error_of(path, loaded.error()).first;
      out.push_back(cli::dump_line(cli::sequence_record(input, record)));
      return out;
    }
    int64_t read = 0;
    cli::for_each_frame(path, setup_, call_.sources, first, [&](cli::InputFrame& f) {
      Json record = cli::sequence_record(input, record_of(path, f.image, cells).first);
      cli::add_source_fields(record, f);
      out.push_back(cli::dump_line(record));
      return count < 0 || ++read < count;
    }, false, &reader());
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

  // Called with the lock held: the reader every cloud of a path is projected by, on the
  // scorer's threads (not on the process's projector of one thread per core).
  FrameReader& reader() {
    if (!reader_) reader_ = std::make_unique<FrameReader>(setup_, threads_);
    return *reader_;
  }

  // A Frame's image under the setup.
  Result<SetupFrame> image_of(const PyFrame& f) const {
    if (const auto* cloud = std::get_if<PointCloud>(&f.frame.frame)) return frame_image(*cloud, setup_);
    return frame_image(std::get<RangeImage>(f.frame.frame), setup_);
  }

  // Called with the lock held: the record scan writes of a frame (an error record, with the
  // verdict of a failure, when it has no image or cannot be scored), and its score.
  std::pair<Json, std::optional<FrameScore>> record_of(const std::string& path,
                                                       const Result<SetupFrame>& frame, bool cells) {
    if (!frame) return error_of(path, frame.error());
    return record_of(path, *frame, cells);
  }
  std::pair<Json, std::optional<FrameScore>> record_of(const std::string& path,
                                                       const SetupFrame& frame, bool cells) {
    ScoredFrame s = scorer_->score_frame(frame.image, setup_.metric);
    take_warning();
    if (!s.score) return error_of(path, s.score.error().with_context(path));
    return {body(path, frame, s, cells), *s.score};
  }
  // Called with the lock held: scan's error record of a frame, with the verdict of a failure.
  std::pair<Json, std::optional<FrameScore>> error_of(const std::string& path, const Error& e) {
    Json r = cli::error_record(path, e, &setup_json_, &scorer_->choice());
    cli::add_verdict(r, call_.verdicts, nullptr);
    return {std::move(r), std::nullopt};
  }

  // Makes the frame's image and scores it without the GIL, one call at a time; `add_fields`
  // adds to its record what the frame's source says.
  template <class MakeFrame>
  py::dict score_released(const std::string& source, bool cells, MakeFrame make,
                          const std::function<void(Json&)>& add_fields = {}) {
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
    Json record = body(source, frame, s, cells);
    if (add_fields) add_fields(record);
    return to_dict(record, &*s.score);
  }

  // `lidarq score`'s record of a scored frame, its verdict included when there is a rule.
  Json body(const std::string& source, const SetupFrame& frame, const ScoredFrame& s,
            bool cells) const {
    const ProjectionStats& st = frame.stats;
    Json r = cli::frame_record(source, *s.score,
                               {st.points_in, st.points_used, st.out_of_fov, st.invalid},
                               {&setup_.metric, s.backend, s.device, &scorer_->choice(), cells,
                                &setup_json_});
    if (frame.cloud) cli::add_label_counts(r, *frame.cloud);
    cli::add_verdict(r, call_.verdicts, &*s.score);
    cli::add_input_findings(r, frame, *s.score, setup_.metric);  // "warnings", "trouble"
    return r;
  }

  // The record as a dict, its per-cell values (when it has them) as arrays.
  static py::dict to_dict(const Json& record, const FrameScore* score) {
    py::dict d = to_python(record);
    if (score) cells_as_arrays(d, *score);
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
  CallOptions call_;
  std::shared_ptr<ValidationLog> log_;
  std::unique_ptr<FallbackScorer> scorer_;
  int threads_;  // the cpu scorer's threads, and the projection's (0: one per core)
  // scan_records' frame files, read as scan reads them (made on the first)
  std::unique_ptr<FrameReader> reader_;
  SetupFrame file_frame_;
  std::mutex mutex_;
  std::vector<std::string> warnings_;
};

void add_scorer(py::module_& m) {
  py::class_<PyScorer>(m, "Scorer", "The compiled scorer behind lidarq.Scorer (see there).")
      .def(py::init<const std::string&, const std::string&, const std::string&, int,
                    const OptionTexts&, const std::optional<std::vector<double>>&,
                    const OptionTexts&, std::optional<double>,
                    const std::optional<CalibrationEntries>&,
                    const std::optional<OptionTexts>&>(),
           py::arg("backend"), py::arg("device"), py::arg("config"), py::arg("threads"),
           py::arg("options"), py::arg("elevation_table"), py::arg("sources") = OptionTexts{},
           py::arg("threshold") = std::nullopt, py::arg("calibration") = std::nullopt,
           // a fleet worker's: the setup options the client's command line gave (scan reads
           // the sources' --sensor from those, not from the config file)
           py::arg("source_setup") = std::nullopt)
      .def("score_points", &PyScorer::score_points, py::arg("points"), py::arg("cells"),
           py::arg("source"))
      .def("score_image", &PyScorer::score_image, py::arg("range"), py::arg("intensity"),
           py::arg("cells"), py::arg("source"))
      .def("score_frame", &PyScorer::score_frame, py::arg("frame"), py::arg("cells"))
      .def("score_path", &PyScorer::score_path, py::arg("path"), py::arg("cells"))
      .def("score_batch", &PyScorer::score_batch, py::arg("items"), py::arg("cells"),
           py::arg("source"))
      .def("scan_records", &PyScorer::scan_records, py::arg("path"), py::arg("index"),
           py::arg("timestamp"), py::arg("cells"), py::arg("first") = 0, py::arg("count") = -1)
      .def_property_readonly("backend", &PyScorer::backend)
      .def_property_readonly("device", &PyScorer::device)
      .def_property_readonly("choice", &PyScorer::choice)
      .def_property_readonly("setup", &PyScorer::setup)
      .def_property_readonly("setup_json", &PyScorer::setup_json)
      .def("validation_messages", &PyScorer::validation_messages)
      .def("close", &PyScorer::close);
}

}  // namespace lidarq::python
