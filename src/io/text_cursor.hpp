#pragma once
// Text headers and ascii bodies (PCD, PLY, elevation tables): lines or whitespace-separated
// tokens from a file already in memory, counting lines so errors can say where.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace lidarq::io {

/// A whole token as a number ("nan" and "inf" included, a leading '+' allowed); nullopt when
/// it is not one.
std::optional<double> parse_number(std::string_view token);
/// A whole token as the nearest float (parsed directly: no double rounding via double).
std::optional<float> parse_float(std::string_view token);
/// A whole token as a non-negative decimal integer; nullopt otherwise (or beyond 2^64).
std::optional<uint64_t> parse_count(std::string_view token);
/// The whitespace-separated words of one line.
std::vector<std::string_view> split_words(std::string_view line);
/// split_words into `out` (cleared first, its storage reused).
void split_words_into(std::string_view line, std::vector<std::string_view>& out);

class TextCursor {
 public:
  /// Reads `text` from byte `pos`, which starts line `line`.
  explicit TextCursor(std::string_view text, std::size_t pos = 0, std::size_t line = 1)
      : text_(text), pos_(pos), line_(line) {}

  /// The next line without its "\n" or "\r\n"; false at the end of the text.
  bool next_line(std::string_view& line);
  /// The next token, across line ends; empty at the end of the text.
  std::string_view next_token();
  /// Whether only whitespace is left.
  bool at_end();

  /// The line of the last line or token read (1-based; at the end, of the last token).
  std::size_t line() const { return last_line_; }
  /// The byte after what has been read.
  std::size_t pos() const { return pos_; }
  /// The line that starts at pos() (valid right after next_line).
  std::size_t next_line_number() const { return line_; }
  std::size_t remaining() const { return text_.size() - pos_; }

 private:
  void skip_space();

  std::string_view text_;
  std::size_t pos_;
  std::size_t line_;  // the line pos_ is on
  std::size_t last_line_ = 0;
};

}  // namespace lidarq::io
