// The files of a split rosbag2 recording read one after another.

#include "io/ros/split_bag.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include <fmt/format.h>

namespace lidarq::ros {

namespace {

class SplitReader final : public MessageReader {
 public:
  explicit SplitReader(std::vector<std::pair<std::string, std::unique_ptr<MessageReader>>> files)
      : files_(std::move(files)) {}

  std::string kind() const override { return files_.front().second->kind(); }

  Result<std::vector<BagTopic>> topics() override {
    std::map<std::string, BagTopic> by_name;
    per_file_.clear();
    for (auto& [path, reader] : files_) {
      auto topics = reader->topics();
      if (!topics) return topics.error().with_context(name_of(path));
      for (const auto& t : *topics) {
        auto [it, fresh] = by_name.emplace(t.name, t);
        if (fresh) continue;
        BagTopic& sum = it->second;
        sum.messages += t.messages;
        if (t.start_ns) sum.start_ns = sum.start_ns ? std::min(*sum.start_ns, *t.start_ns) : t.start_ns;
        if (t.end_ns) sum.end_ns = sum.end_ns ? std::max(*sum.end_ns, *t.end_ns) : t.end_ns;
      }
      per_file_.push_back(std::move(topics).value());
    }
    std::vector<BagTopic> out;
    for (auto& [name, t] : by_name) out.push_back(std::move(t));
    return out;
  }

  Status select(const BagTopic& topic) override {
    if (per_file_.size() != files_.size())
      if (auto t = topics(); !t) return t.error();
    has_topic_.assign(files_.size(), false);
    for (std::size_t i = 0; i < files_.size(); ++i) {
      for (const auto& t : per_file_[i]) {
        if (t.name != topic.name) continue;
        if (auto st = files_[i].second->select(t); !st)
          return st.error().with_context(name_of(files_[i].first));
        has_topic_[i] = true;
      }
    }
    current_ = 0;
    return {};
  }

  Result<std::optional<BagMessage>> next() override {
    for (; current_ < files_.size(); ++current_) {
      if (!has_topic_[current_]) continue;
      auto m = files_[current_].second->next();
      if (!m) return m.error().with_context(name_of(files_[current_].first));
      if (m->has_value()) return m;
    }
    return std::optional<BagMessage>();
  }

  Result<int64_t> skip(int64_t n) override {
    int64_t done = 0;
    for (; current_ < files_.size() && done < n; ++current_) {
      if (!has_topic_[current_]) continue;
      auto k = files_[current_].second->skip(n - done);
      if (!k) return k.error().with_context(name_of(files_[current_].first));
      done += *k;
      if (done == n) break;  // this file may hold more
    }
    return done;
  }

  bool fatal() const override {
    return current_ < files_.size() && files_[current_].second->fatal();
  }
  uint64_t position() const override {
    return current_ < files_.size() ? files_[current_].second->position() : 0;
  }

  std::string summary_members() override {
    std::string names;
    for (const auto& [path, reader] : files_)
      names += (names.empty() ? "" : ", ") + json_string(name_of(path));
    return fmt::format(R"("files": [{}])", names);
  }

 private:
  static std::string name_of(const std::string& path) {
    return std::filesystem::path(path).filename().string();
  }

  std::vector<std::pair<std::string, std::unique_ptr<MessageReader>>> files_;
  std::vector<std::vector<BagTopic>> per_file_;
  std::vector<bool> has_topic_;
  std::size_t current_ = 0;
};

}  // namespace

std::unique_ptr<MessageReader> split_bag_reader(
    std::vector<std::pair<std::string, std::unique_ptr<MessageReader>>> files) {
  return std::make_unique<SplitReader>(std::move(files));
}

}  // namespace lidarq::ros
