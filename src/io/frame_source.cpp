// open_frame_source: the container formats by name (each in its own folder of src/io/), and
// the plain frame files as sources of one frame.

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <utility>

#include <fmt/format.h>

#include "io/ros/open_bag.hpp"
#include "lidarq/frame_source.hpp"

#include "io/pcap/capture_source.hpp"

namespace lidarq {

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

/// A plain frame file: one frame, index 0, read when asked for.
class SingleFrameSource final : public FrameSource {
 public:
  SingleFrameSource(std::string path, FrameSetup setup)
      : path_(std::move(path)), setup_(std::move(setup)) {}

  std::optional<Result<SourceFrame>> next() override {
    if (done_) return std::nullopt;
    done_ = true;
    auto frame = read_frame(path_, setup_);
    if (!frame) {
      error_ = SourceError{0, frame.error(), true, "{}"};
      return Result<SourceFrame>(frame.error());
    }
    SourceFrame out;
    out.frame = std::move(frame).value();
    return Result<SourceFrame>(std::move(out));
  }
  const std::optional<SourceError>& last_error() const override { return error_; }
  std::string kind() const override { return "frame-file"; }

 private:
  std::string path_;
  FrameSetup setup_;
  bool done_ = false;
  std::optional<SourceError> error_;
};

}  // namespace

Status FrameSource::skip_to(int64_t index) {
  for (int64_t i = 0; i < index; ++i) {
    auto frame = next();
    if (!frame) {
      return fail(Errc::invalid_argument,
                  fmt::format("frame {} is past the end (the source has {} frames)", index, i));
    }
    if (!*frame && last_error() && last_error()->fatal) return frame->error();
  }
  return {};
}

Result<bool> FrameSource::next_into(SourceFrame& frame) {
  auto next_frame = next();
  if (!next_frame) return false;
  if (!*next_frame) return next_frame->error();
  frame = std::move(*next_frame).value();
  return true;
}

std::optional<Result<SourceFrame>> FrameSource::next_of_next_into() {
  SourceFrame frame;
  auto got = next_into(frame);
  if (!got) return Result<SourceFrame>(got.error());
  if (!*got) return std::nullopt;
  return Result<SourceFrame>(std::move(frame));
}

Result<std::string> FrameSource::summary_json() {
  return fmt::format("{{\"kind\": \"{}\"}}", kind());
}

bool is_container_file(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".pcap" || ext == ".pcapng" || ext == ".bag" || ext == ".mcap" || ext == ".db3") {
    return true;
  }
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) &&
         std::filesystem::is_regular_file(std::filesystem::path(path) / "metadata.yaml", ec);
}

Result<std::unique_ptr<FrameSource>> open_frame_source(const std::string& path,
                                                       const FrameSetup& setup,
                                                       const SourceOptions& options) {
  // A bag's intensity field is its own option, else the setup's, as PCD and PLY read it.
  BagOptions bag_options = options.bag;
  if (bag_options.intensity_field.empty()) bag_options.intensity_field = setup.intensity_field;
  if (auto bag = ros::open_bag_source(path, bag_options)) return std::move(*bag);
  const std::string ext = lower_extension(path);
  if (ext == ".pcap" || ext == ".pcapng") return pcap::open_capture(path, setup, options.capture);
  if (is_container_file(path)) {
    return fail(Errc::unsupported,
                fmt::format("{}: this build does not read {} files yet", quote_bytes(path),
                            quote_bytes(lower_extension(path))));
  }
  return std::unique_ptr<FrameSource>(std::make_unique<SingleFrameSource>(path, setup));
}

}  // namespace lidarq
