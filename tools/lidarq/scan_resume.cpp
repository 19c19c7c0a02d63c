// DoneFrames: what a resumed scan has recorded already (scan_resume.hpp).

#include "scan_resume.hpp"

namespace lidarq::cli {

namespace {

std::string topic_of(const Json& fields) {
  auto it = fields.find("topic");
  return it != fields.end() && it->is_string() ? it->get<std::string>() : std::string();
}

}  // namespace

void DoneFrames::add(const Json& r) {
  const std::string source = r.value("source", "");
  if (!r.contains("frame_index") || !r["frame_index"].is_number_integer()) {
    files_.insert(source);
    return;
  }
  const std::string topic = topic_of(r);
  frames_.emplace(source, topic, r["frame_index"].get<int64_t>());
  topics_[source].insert(topic);
}

bool DoneFrames::has_frame(const std::string& source, const std::string& record_fields,
                           int64_t index) const {
  const Json fields = Json::parse(record_fields, nullptr, false);
  const std::string topic = fields.is_object() ? topic_of(fields) : std::string();
  return frames_.count({source, topic, index}) > 0;
}

int64_t DoneFrames::first_to_read(const std::string& source, const std::string& topic) const {
  auto t = topics_.find(source);
  if (t == topics_.end() || t->second.size() != 1) return 0;
  const std::string& done_topic = *t->second.begin();
  if (!topic.empty() && topic != done_topic) return 0;
  int64_t n = 0;
  while (frames_.count({source, done_topic, n})) ++n;
  return n > 0 ? n - 1 : 0;
}

}  // namespace lidarq::cli
