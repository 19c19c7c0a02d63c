#pragma once
// Bytes from an input (a token, a header line, a file name) shown in a message. Messages go to
// stderr and into JSON error records, whose readers expect UTF-8 on one line; the bytes of a
// binary or mutated file are neither, so every message that quotes input goes through here.

#include <cstddef>
#include <string>
#include <string_view>

namespace lidarq {

/// How much of a token or header line a message shows: enough to recognise it, and a binary
/// file's megabyte "token" still makes a one-line message.
inline constexpr std::size_t kQuotedBytes = 96;

/// `bytes` as printable UTF-8 for a message: valid printable UTF-8 is kept as it is; each
/// byte of an invalid sequence, a control character (C0, DEL, C1) or a line separator
/// (U+2028, U+2029) becomes `\xNN`. At most `max_bytes` input bytes are shown, then "...".
/// Idempotent: quoting a quoted text gives it back, so a message quoted twice reads the same.
std::string quote_bytes(std::string_view bytes, std::size_t max_bytes = std::string_view::npos);

/// Whether quote_bytes(bytes) differs from `bytes`: a reader of many files quotes a name only
/// when it must, rather than build a copy of every name for messages it may never give.
bool needs_quoting(std::string_view bytes);

}  // namespace lidarq
