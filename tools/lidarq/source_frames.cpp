#include "source_frames.hpp"

#include <variant>

#include <fmt/format.h>

#include "lidarq/labels.hpp"

namespace lidarq::cli {

void add_source_options(CLI::App& app, SourceCli& o) {
  const char* group = "Captures";
  app.add_option("--port", o.options.capture.port,
                 "UDP port of the sensor's packets in a capture (default: Velodyne 2368, "
                 "Ouster the metadata's udp_port_lidar, 7502)")
      ->check(CLI::Range(1, 65535))
      ->group(group);
  app.add_option("--meta", o.options.capture.meta,
                 "Ouster metadata JSON (default: NAME.json beside the capture)")
      ->group(group);
  app.add_option("--calibration", o.options.capture.calibration,
                 "Velodyne HDL-64E calibration file (db.xml)")
      ->group(group);
  app.add_option("--return", o.return_choice,
                 "Dual-return streams: which return a pixel keeps (strongest, last, nearest; "
                 "default strongest)")
      ->group(group);
  app.add_option("--cut-azimuth", o.options.capture.cut_azimuth_deg,
                 "Velodyne: the azimuth in degrees where a rotation is cut into frames "
                 "(default 0)")
      ->check(CLI::Range(0.0, 360.0))
      ->group(group);
}

Result<SourceOptions> source_options(const SourceCli& o, const FrameInputOptions& inputs) {
  const SetupCli& setup = inputs.setup;
  SourceOptions out = o.options;
  out.bag = inputs.bag;  // --topic
  auto choice = parse_return_choice(o.return_choice);
  if (!choice)
    return fail(Errc::invalid_argument,
                "--return: '" + o.return_choice + "' is not strongest, last or nearest");
  out.capture.return_choice = *choice;
  if (auto it = setup.values.find("sensor"); it != setup.values.end())
    out.capture.sensor = it->second;
  // --intensity-field (a setup option) picks Ouster's signal or reflectivity too. A bag's
  // PointCloud2 field is the setup's own (open_frame_source), a --config's included.
  if (auto it = setup.values.find("intensity-field"); it != setup.values.end())
    out.capture.intensity_field = it->second;
  return out;
}

namespace {

// A frame of a source under the setup, as load_frame turns a file's frame into its image.
Result<SetupFrame> to_image(Frame frame, const FrameSetup& setup, const std::string& path,
                            bool container, bool keep_points, FrameReader* reader) {
  if (auto* image = std::get_if<RangeImage>(&frame)) {
    if (setup.labels && !container)
      return fail(Errc::invalid_argument,
                  path + ": labels: a .npy range image has no points to label");
    auto out = frame_image(std::move(*image), setup);
    if (!out) return out.error().with_context(path);
    return out;
  }
  auto& cloud = std::get<PointCloud>(frame);
  const bool labels = setup.labels && !container;  // labels live beside plain files only
  if (labels)
    if (auto ok = attach_labels(cloud, label_path_for(path)); !ok)
      return ok.error().with_context(path);
  if (keep_points && !container) {
    auto out = frame_points(std::move(cloud), setup);
    if (!out) return out.error().with_context(path);
    return out;
  }
  if (reader && container) {
    SetupFrame out;
    if (auto ok = reader->image_of(cloud, out); !ok) return ok.error().with_context(path);
    return out;
  }
  auto out = frame_image(cloud, setup);
  if (!out) return out.error().with_context(path);
  if (labels) out->cloud = std::move(cloud);
  return out;
}

}  // namespace

void for_each_frame(const std::string& path, const FrameSetup& setup,
                    const SourceOptions& options, int64_t first,
                    const std::function<bool(InputFrame&)>& body, bool keep_points,
                    FrameReader* reader) {
  const bool container = is_container_file(path);
  auto source = open_frame_source(path, setup, options);
  if (!source) {
    InputFrame f;
    f.container = container;
    f.frame_index = first;
    f.image = source.error();
    body(f);
    return;
  }
  FrameSource& s = **source;
  if (first > 0) {
    if (auto ok = s.skip_to(first); !ok) {
      InputFrame f;
      f.container = container;
      f.frame_index = first;
      f.image = ok.error().message.find(quote_bytes(path)) == std::string::npos
                    ? ok.error().with_context(path)
                    : ok.error();
      body(f);
      return;
    }
  }
  bool any = false;
  while (auto next = s.next()) {
    any = true;
    InputFrame f;
    f.container = container;
    if (!*next) {
      const auto& e = s.last_error();
      f.frame_index = e ? e->frame_index : first;
      if (e) f.record_fields = e->record_fields;
      f.image = next->error();
      if (!body(f) || (e && e->fatal)) return;
      continue;
    }
    SourceFrame& sf = **next;
    f.frame_index = sf.frame_index;
    f.timestamp = sf.timestamp;
    f.record_fields = std::move(sf.record_fields);
    f.warnings = std::move(sf.warnings);
    f.image = to_image(std::move(sf.frame), setup, path, container, keep_points, reader);
    if (!body(f)) return;
  }
  if (!any && first > 0) {  // skip_to stopped exactly at the end
    InputFrame f;
    f.container = container;
    f.frame_index = first;
    f.image = fail(Errc::invalid_argument,
                   fmt::format("frame {} is past the end (the source has {} frames)", first, first))
                  .with_context(path);
    body(f);
  }
}

void add_fields_and_warnings(Json& record, const std::string& record_fields,
                             const std::vector<FrameWarning>& warnings) {
  Json fields = Json::parse(record_fields, nullptr, false);
  if (fields.is_object())
    for (auto& [k, v] : fields.items()) record[k] = v;
  // The input checks may have listed the frame's warnings already: the source's join them.
  Json& list = record["warnings"];
  if (!list.is_array()) list = Json::array();
  for (const auto& w : warnings) list.push_back({{"kind", w.kind}, {"message", w.message}});
}

void add_source_fields(Json& record, const InputFrame& frame) {
  if (!frame.container) return;
  record["frame_index"] = frame.frame_index;
  record["timestamp"] = frame.timestamp ? Json(*frame.timestamp) : Json(nullptr);
  add_fields_and_warnings(record, frame.record_fields, frame.warnings);
}

}  // namespace lidarq::cli
