#pragma once
// JSON text written straight into a caller's string: the per-frame record fields of the
// container sources, built without a JSON tree (which allocates for every member) so that a
// steady stream of frames allocates nothing.

#include <string>
#include <string_view>

namespace lidarq::io {

/// Appends `s` to `out` as a JSON string literal: quote_bytes'd (bytes that are not printable
/// UTF-8 become \xNN), then escaped. No allocation beyond `out`'s growth for a printable `s`.
void append_json_string(std::string& out, std::string_view s);
/// `s` as a JSON string literal (append_json_string into a new string).
std::string json_string(std::string_view s);

}  // namespace lidarq::io
