// BagFrameSource: topic selection, PointCloud2 decoding and the records' provenance for every
// ROS container.

#include "io/ros/bag_source.hpp"

#include <algorithm>
#include <iterator>
#include <utility>

#include <fmt/format.h>

namespace lidarq::ros {

namespace {

std::string topic_list(const std::vector<BagTopic>& topics, bool only_clouds) {
  std::string out;
  for (const auto& t : topics) {
    if (only_clouds && !is_pointcloud2_type(t.type)) continue;
    if (!out.empty()) out += ", ";
    out += fmt::format("{} ({}, {} messages)", quote_bytes(t.name), quote_bytes(t.type),
                       t.messages);
  }
  return out.empty() ? "none" : out;
}

Result<BagTopic> pick_topic(const std::vector<BagTopic>& topics, const std::string& wanted) {
  if (!wanted.empty()) {
    for (const auto& t : topics) {
      if (t.name != wanted) continue;
      if (!is_pointcloud2_type(t.type))
        return fail(Errc::invalid_argument,
                    fmt::format("topic {} is {}, not sensor_msgs/PointCloud2", quote_bytes(wanted),
                                quote_bytes(t.type)));
      return t;
    }
    return fail(Errc::invalid_argument, fmt::format("no topic {} (topics: {})",
                                                    quote_bytes(wanted), topic_list(topics, false)));
  }
  std::vector<const BagTopic*> clouds;
  for (const auto& t : topics)
    if (is_pointcloud2_type(t.type)) clouds.push_back(&t);
  if (clouds.empty())
    return fail(Errc::invalid_argument, fmt::format("no sensor_msgs/PointCloud2 topic (topics: {})",
                                                    topic_list(topics, false)));
  if (clouds.size() > 1)
    return fail(Errc::invalid_argument,
                fmt::format("{} PointCloud2 topics, pick one with --topic: {}", clouds.size(),
                            topic_list(topics, true)));
  return *clouds.front();
}

/// Times as integer nanoseconds: exact, where seconds in a double would lose the last digits.
std::string time_json(const std::optional<int64_t>& ns) {
  return ns ? std::to_string(*ns) : std::string("null");
}

class BagFrameSource final : public FrameSource {
 public:
  BagFrameSource(std::unique_ptr<MessageReader> reader, std::string path,
                 std::vector<BagTopic> topics, std::optional<BagTopic> topic,
                 std::string intensity_field)
      : reader_(std::move(reader)),
        path_(std::move(path)),
        topics_(std::move(topics)),
        done_(!topic),
        topic_(topic.value_or(BagTopic{})),
        topic_json_(json_string(topic_.name)),
        intensity_field_(std::move(intensity_field)),
        intensity_json_(intensity_field_.empty()
                            ? std::string()
                            : R"(, "intensity_field": )" + json_string(intensity_field_)) {}

  std::optional<Result<SourceFrame>> next() override { return next_of_next_into(); }

  /// The one reading path (next() wraps it): the message is parsed into msg_ and decoded into
  /// `frame`'s cloud, and the record rebuilt in its string, each reusing what it holds. After
  /// an error `frame` holds part of a frame.
  Result<bool> next_into(SourceFrame& frame) override {
    if (done_) return false;
    auto msg = reader_->next();
    if (!msg) {
      const bool fatal = reader_->fatal();
      if (fatal) done_ = true;
      return error(msg.error(), fatal, fatal ? stopped_fields() : topic_fields());
    }
    if (!msg->has_value()) {
      done_ = true;
      return false;
    }
    const int64_t index = index_++;
    Status decoded = parse_pointcloud2_into((*msg)->data, topic_.encoding, msg_);
    PointCloud* cloud = std::get_if<PointCloud>(&frame.frame);
    if (!cloud) cloud = &frame.frame.emplace<PointCloud>();
    if (decoded) decoded = decode_pointcloud2_into(msg_, *cloud, intensity_field_);
    if (!decoded) return error(decoded.error(), false, topic_fields(), index);
    frame.frame_index = index;
    frame.timestamp = static_cast<double>(msg_.stamp_sec) + msg_.stamp_nsec * 1e-9;
    frame.warnings.clear();
    // The double loses nanoseconds at epoch times: stamp_ns keeps them exactly.
    std::string& fields = frame.record_fields;
    fields.clear();
    fields += R"({"topic": )";
    fields += topic_json_;
    fields += R"(, "frame_id": )";
    append_json_string(fields, msg_.frame_id);
    fields += intensity_json_;  // the field named, as a capture's records name theirs
    fmt::format_to(std::back_inserter(fields), R"(, "stamp_ns": {}}})", msg_.stamp_ns());
    return true;
  }

  const std::optional<SourceError>& last_error() const override { return error_; }
  std::string kind() const override { return reader_->kind(); }

  Status skip_to(int64_t index) override {
    if (!done_ && index > index_) {
      // The reader passes the messages undecoded, whole chunks at a time where it has an index.
      auto skipped = reader_->skip(index - index_);
      if (!skipped) {
        done_ = true;
        return error(skipped.error(), true, stopped_fields());
      }
      index_ += *skipped;
    }
    if (index_ < index || done_)
      return fail(Errc::invalid_argument,
                  fmt::format("frame {} is past the end (the source has {} frames)", index, index_));
    return {};
  }

  Result<std::string> summary_json() override {
    std::string topics;
    int64_t total = 0;
    std::optional<int64_t> start, end;
    for (const auto& t : topics_) {
      if (!topics.empty()) topics += ", ";
      topics += fmt::format(R"({{"topic": {}, "type": {}, "messages": {}, "start_ns": {}, "end_ns": {}}})",
                            json_string(t.name), json_string(t.type), t.messages,
                            time_json(t.start_ns), time_json(t.end_ns));
      total += t.messages;
      if (t.start_ns) start = start ? std::min(*start, *t.start_ns) : *t.start_ns;
      if (t.end_ns) end = end ? std::max(*end, *t.end_ns) : *t.end_ns;
    }
    std::string duration = "null";
    if (start && end) duration = time_json(*end - *start);
    std::string extra = reader_->summary_members();
    if (!extra.empty()) extra = ", " + extra;
    return fmt::format(
        R"({{"kind": {}, "path": {}, "topic": {}, "messages": {}, "start_ns": {}, "end_ns": {}, )"
        R"("duration_ns": {}{}, "topics": [{}]}})",
        json_string(kind()), json_string(path_), topic_.name.empty() ? "null" : json_string(topic_.name), total,
        time_json(start),
        time_json(end), duration, extra, topics);
  }

 private:
  std::string topic_fields() const { return fmt::format(R"({{"topic": {}}})", topic_json_); }
  /// After a fatal error: the topic and where the file stopped.
  std::string stopped_fields() const {
    return fmt::format(R"({{"topic": {}, "stopped_at_byte": {}}})", topic_json_,
                       reader_->position());
  }

  Error error(const Error& e, bool fatal, std::string fields,
              std::optional<int64_t> index = std::nullopt) {
    const int64_t at = index.value_or(index_);
    Error out = e;
    out.message = fmt::format("{}: topic {}: message {}: {}", quote_bytes(path_),
                              quote_bytes(topic_.name), at, e.message);
    error_ = SourceError{at, out, fatal, std::move(fields)};
    return out;
  }

  std::unique_ptr<MessageReader> reader_;
  std::string path_;
  std::vector<BagTopic> topics_;
  bool done_;  // set from the start when no topic was picked (summary only)
  BagTopic topic_;
  std::string topic_json_;  // json_string(topic_.name), made once for every record
  std::string intensity_field_;  // --intensity-field; empty: the decoder's default names
  std::string intensity_json_;   // the records' "intensity_field" member, "" when not named
  PointCloud2Msg msg_;      // the message being decoded, its strings and fields reused
  int64_t index_ = 0;
  std::optional<SourceError> error_;
};

}  // namespace

Result<std::unique_ptr<FrameSource>> make_bag_source(std::unique_ptr<MessageReader> reader,
                                                     const std::string& path,
                                                     const BagOptions& options) {
  auto topics = reader->topics();
  if (!topics) return topics.error().with_context(path);
  auto topic = pick_topic(*topics, options.topic);
  if (!topic && options.summary_only) {
    return std::unique_ptr<FrameSource>(std::make_unique<BagFrameSource>(
        std::move(reader), path, std::move(topics).value(), std::nullopt,
        options.intensity_field));
  }
  if (!topic) return topic.error().with_context(path);
  if (auto selected = reader->select(*topic); !selected) return selected.error().with_context(path);
  return std::unique_ptr<FrameSource>(std::make_unique<BagFrameSource>(
      std::move(reader), path, std::move(topics).value(), std::move(topic).value(),
      options.intensity_field));
}

}  // namespace lidarq::ros
