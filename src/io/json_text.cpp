#include "io/json_text.hpp"

#include <fmt/format.h>

#include "lidarq/quote_bytes.hpp"

namespace lidarq::io {

namespace {

void append_escaped(std::string& out, std::string_view s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      fmt::format_to(std::back_inserter(out), "\\u{:04x}", c);
    } else {
      out += ch;
    }
  }
}

}  // namespace

void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  if (needs_quoting(s)) append_escaped(out, quote_bytes(s));  // rare: the copy is fine
  else append_escaped(out, s);
  out += '"';
}

std::string json_string(std::string_view s) {
  std::string out;
  append_json_string(out, s);
  return out;
}

}  // namespace lidarq::io
