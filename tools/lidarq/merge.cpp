// `lidarq merge OUT.jsonl PART...`: the outputs of a scan run in parts (`scan --shard I/N` on
// a Slurm array or GNU parallel, the fleet job's completion-ordered file) as one, the way one
// `lidarq scan` would have written it: each frame once, in sequence order.

#include <algorithm>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "commands.hpp"
#include "scan_journal.hpp"
#include "scan_record.hpp"

namespace lidarq::cli {

namespace {

struct MergeOptions {
  std::string output;
  std::vector<std::string> parts;
  bool force = false;
};

constexpr const char* kFooter = R"(Each PART is a `lidarq scan` (or fleet job) output. Its complete lines are read; a partial
last line (a part still running, or killed) is left out with a warning, as --resume would
score that frame again. Every record must carry the same "setup" (parts made with other
settings are refused, naming the settings that differ). A frame (source and frame index) in
several parts is written once, from the first part that has it. OUT is written in sequence
order ("index", then "frame_index") via OUT.tmp and a rename, so it may be one of the parts.

Exit status: 0 merged, 1 a part could not be read or OUT written, 2 bad options or parts of
other settings.)";

struct Part {
  std::vector<Json> records;
  bool partial = false;
};

Result<Part> read_part(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(Errc::io, fmt::format("{}: cannot open", quote_bytes(path)));
  std::ostringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  Part part;
  std::size_t begin = 0;
  int line_no = 0;
  while (begin < text.size()) {
    const std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) {
      part.partial = true;
      break;
    }
    ++line_no;
    auto r = Json::parse(text.begin() + static_cast<std::ptrdiff_t>(begin),
                         text.begin() + static_cast<std::ptrdiff_t>(end), nullptr, false);
    if (r.is_discarded() || !r.is_object() || !r.contains("source"))
      return fail(Errc::parse,
                  fmt::format("{}: line {}: not a lidarq scan record", quote_bytes(path), line_no));
    part.records.push_back(std::move(r));
    begin = end + 1;
  }
  return part;
}

int run_merge(const MergeOptions& o) {
  std::vector<Json> merged;
  std::set<std::pair<std::string, int64_t>> seen;
  std::size_t duplicates = 0;
  std::optional<Json> setup;
  std::string setup_from;
  for (const auto& path : o.parts) {
    auto part = read_part(path);
    if (!part) return failed(part.error().message);
    if (part->partial)
      std::cerr << "lidarq: warning: " << quote_bytes(path)
                << ": a partial last line (a part still running, or killed) is left out\n";
    for (std::size_t i = 0; i < part->records.size(); ++i) {
      Json& r = part->records[i];
      const Json here = r.value("setup", Json());
      if (!setup) {
        setup = here;
        setup_from = path;
      } else if (here != *setup) {
        const std::string differ = setup_differences(*setup, here);
        return usage_error(fmt::format(
            "{}: line {}: made with other settings than {} ({}); not merging", path, i + 1,
            setup_from, differ.empty() ? "no setup" : differ));
      }
      auto key = std::make_pair(r.value("source", ""), r.value("frame_index", int64_t{0}));
      if (seen.count(key)) {
        ++duplicates;
        continue;
      }
      seen.insert(key);
      merged.push_back(std::move(r));
    }
  }
  std::stable_sort(merged.begin(), merged.end(), [](const Json& a, const Json& b) {
    const auto ka = std::make_pair(a.value("index", int64_t{0}), a.value("frame_index", int64_t{0}));
    const auto kb = std::make_pair(b.value("index", int64_t{0}), b.value("frame_index", int64_t{0}));
    return ka < kb;
  });
  if (!o.force && std::find(o.parts.begin(), o.parts.end(), o.output) == o.parts.end()) {
    std::ifstream existing(o.output, std::ios::binary | std::ios::ate);
    if (existing && existing.tellg() > 0)
      return usage_error(fmt::format("{}: exists and holds records: --force to replace it",
                                     o.output));
  }
  std::string text;
  for (const auto& r : merged) text += dump_line(r);
  if (auto ok = write_file_atomically(o.output, text); !ok) return failed(ok.error().message);
  std::cerr << fmt::format("lidarq: merge: {} records from {} parts into {} ({} duplicates "
                           "dropped)\n",
                           merged.size(), o.parts.size(), o.output, duplicates);
  return kExitOk;
}

}  // namespace

Command add_merge_command(CLI::App& parent) {
  auto o = std::make_shared<MergeOptions>();
  CLI::App* app = parent.add_subcommand(
      "merge", "Join the outputs of a scan run in parts: each frame once, in sequence order");
  app->footer(kFooter);
  app->add_flag("--force", o->force, "Replace an OUT that already holds records");
  app->add_option("OUT", o->output, "The merged JSON Lines")->required();
  app->add_option("PART", o->parts, "Outputs of `lidarq scan --shard I/N` or the fleet job")
      ->required();
  return {app, [o] { return run_merge(*o); }};
}

}  // namespace lidarq::cli
