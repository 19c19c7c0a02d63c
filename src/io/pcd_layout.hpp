#pragma once
// A PCD file's layout as its header gives it, and the memory a stream of PCD files is read
// with: the parsed header and the scratch its parser and the LZF decoder need, all reused, so
// that a steady stream of PCD frames reads with no allocation.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/point_fields.hpp"
#include "io/scalar.hpp"
#include "lidarq/pcd.hpp"

namespace lidarq::io {

/// One FIELDS entry, with where it lies in a point record.
struct PcdField {
  std::string name;
  Scalar type = Scalar::f32;
  std::size_t count = 1;
  Channel channel = Channel::none;
  std::size_t offset = 0;  // in a point record
  std::size_t bytes() const { return size_of(type) * count; }
};

/// The header, checked as a whole.
struct PcdHeader {
  std::vector<PcdField> fields;
  uint64_t points = 0;
  std::size_t point_bytes = 0;
  std::size_t values_per_point = 0;  // sum of COUNTs
  PcdEncoding encoding = PcdEncoding::ascii;
  std::size_t data_start = 0;  // byte offset of the data
  std::size_t data_line = 0;   // line number of the first data line (ascii)
};

/// What reading one PCD file needs besides its bytes and the cloud; cleared, not freed,
/// between files.
struct PcdScratch {
  PcdHeader header;
  std::vector<std::string_view> words, names, sizes, types, counts, seen;
  std::vector<Channel> channels;
  std::vector<std::string> field_names;
  std::vector<char> unpacked;  // binary_compressed data, decompressed
  std::string quoted_path;     // the file's name as messages show it, when quoting changes it
};

}  // namespace lidarq::io
