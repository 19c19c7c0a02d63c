#pragma once
// Reading what a command wrote, for the CLI tests: a file's bytes, and JSON Lines records.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace lidarq::test {

/// The whole file as bytes ("" when it cannot be read).
std::string read_text(const std::string& path);

/// Every line of a JSON Lines text, in order; a line that is not a JSON object fails the
/// calling test (and is kept, discarded, so that counts still show it).
std::vector<nlohmann::json> json_lines(const std::string& text);

}  // namespace lidarq::test
