// Error messages are one line of printable UTF-8 whatever bytes the input holds: every reader
// over seeds made by the project's writers (and real frames' heads), mutated byte by byte, some
// under file names that are not UTF-8; quote_bytes, which they all go through; and what
// `lidarq` prints and records for a binary file named .csv, a directory and a missing path.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "lidarq/io.hpp"
#include "lidarq/labels.hpp"
#include "lidarq/pcd.hpp"
#include "lidarq/ply.hpp"
#include "lidarq/quote_bytes.hpp"
#include "lidarq/sensors.hpp"
#include "support/test_env.hpp"

namespace lidarq {
namespace {

namespace fs = std::filesystem;
using test::fixture;

// Why `s` is not one line of printable UTF-8 (empty when it is). Written from RFC 3629 and
// independently of quote_bytes, so that a bug there cannot hide here.
std::string not_clean(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto b = static_cast<unsigned char>(s[i]);
    std::size_t n = b < 0x80 ? 1 : b >= 0xC2 && b <= 0xDF ? 2 : b >= 0xE0 && b <= 0xEF ? 3
                             : b >= 0xF0 && b <= 0xF4 ? 4 : 0;
    if (n == 0) return "byte " + std::to_string(i) + " cannot start a UTF-8 sequence";
    if (i + n > s.size()) return "truncated UTF-8 sequence at byte " + std::to_string(i);
    uint32_t cp = n == 1 ? b : b & (0x7F >> n);
    for (std::size_t k = 1; k < n; ++k) {
      const auto c = static_cast<unsigned char>(s[i + k]);
      if ((c & 0xC0) != 0x80) return "bad continuation byte at " + std::to_string(i + k);
      cp = cp << 6 | (c & 0x3F);
    }
    const uint32_t min = n == 1 ? 0 : n == 2 ? 0x80 : n == 3 ? 0x800 : 0x10000;
    if (cp < min) return "overlong sequence at byte " + std::to_string(i);
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
      return "not a scalar value at byte " + std::to_string(i);
    if (cp < 0x20 || (cp >= 0x7F && cp <= 0x9F) || cp == 0x2028 || cp == 0x2029)
      return "control character at byte " + std::to_string(i);
    i += n;
  }
  return {};
}

// ---- quote_bytes ------------------------------------------------------------------------------

TEST(QuoteBytes, KeepsPrintableUtf8AndEscapesTheRest) {
  EXPECT_EQ(quote_bytes("frame_000.pcd"), "frame_000.pcd");
  EXPECT_EQ(quote_bytes("caf\xc3\xa9 \xe6\x97\xa5 \xf0\x9f\x9a\x97"),
            "caf\xc3\xa9 \xe6\x97\xa5 \xf0\x9f\x9a\x97");  // 2-, 3- and 4-byte sequences
  EXPECT_EQ(quote_bytes("a\\b"), "a\\b");                  // a backslash is printable
  EXPECT_EQ(quote_bytes("\xff"), "\\xff");
  EXPECT_EQ(quote_bytes("a\x01" "b\tc\n"), "a\\x01b\\x09c\\x0a");
  EXPECT_EQ(quote_bytes(std::string_view("\0x", 2)), "\\x00x");
  EXPECT_EQ(quote_bytes("\x7f"), "\\x7f");                          // DEL
  EXPECT_EQ(quote_bytes("\xc2\x85"), "\\xc2\\x85");                 // C1 control (NEL)
  EXPECT_EQ(quote_bytes("\xe2\x80\xa8"), "\\xe2\\x80\\xa8");        // line separator
  EXPECT_EQ(quote_bytes("\x1b[31m"), "\\x1b[31m");                  // a terminal escape
  EXPECT_EQ(quote_bytes("\xc0\xaf"), "\\xc0\\xaf");                 // overlong '/'
  EXPECT_EQ(quote_bytes("\xed\xa0\x80"), "\\xed\\xa0\\x80");        // a surrogate
  EXPECT_EQ(quote_bytes("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");  // beyond U+10FFFF
  EXPECT_EQ(quote_bytes("\xe6\x97"), "\\xe6\\x97");                 // truncated
  EXPECT_EQ(quote_bytes("\xe6\x97x"), "\\xe6\\x97x");
}

TEST(QuoteBytes, CutsLongTextAtMaxBytes) {
  EXPECT_EQ(quote_bytes("abcdef", 3), "abc...");
  EXPECT_EQ(quote_bytes("abc", 3), "abc");
  EXPECT_EQ(quote_bytes("\xc3\xa9\xc3\xa9", 3), "\xc3\xa9\\xc3...");  // a sequence the cut split
  EXPECT_EQ(quote_bytes(std::string(100000, 'x'), kQuotedBytes).size(), kQuotedBytes + 3);
}

TEST(QuoteBytes, RandomBytesComeOutCleanAndQuotingTwiceChangesNothing) {
  std::mt19937 rng(10);
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bytes(rng() % 40, '\0');
    for (char& c : bytes) c = static_cast<char>(rng() & 0xFF);
    // Some valid multi-byte text among the noise.
    if (trial % 3 == 0) bytes.insert(rng() % (bytes.size() + 1), "\xc3\xa9\xe6\x97\xa5");
    const std::string once = quote_bytes(bytes);
    ASSERT_EQ(not_clean(once), "") << testing::PrintToString(bytes) << " -> " << once;
    ASSERT_EQ(quote_bytes(once), once) << testing::PrintToString(bytes);
  }
}

TEST(QuoteBytes, ErrorContextIsEscaped) {
  const Error e = fail(Errc::io, "cannot open").with_context("dir/\xff\x01.bin");
  EXPECT_EQ(e.message, "dir/\\xff\\x01.bin: cannot open");
}

// ---- every reader over mutated files ----------------------------------------------------------

struct Reader {
  std::string ext;
  // The error message, or nullopt when the file was read.
  std::function<std::optional<std::string>(const std::string&)> read;
};

template <class T>
std::optional<std::string> message_of(const Result<T>& r) {
  if (r) return std::nullopt;
  return r.error().message;
}

std::vector<Reader> readers() {
  auto frame = [](const std::string& p) { return message_of(read_frame(p)); };
  return {
      {".pcd", frame},
      {".ply", frame},
      {".csv", frame},
      {".bin", frame},
      {".npy", frame},
      {".label", [](const std::string& p) { return message_of(read_labels(p)); }},
      {".txt", [](const std::string& p) { return message_of(read_elevation_table(p)); }},
  };
}

std::string slurp(const std::string& path, std::size_t max = std::string::npos) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  std::string bytes = s.str();
  if (bytes.size() > max) bytes.resize(max);
  return bytes;
}

void put(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

PointCloud small_cloud(bool rings) {
  PointCloud c;
  for (int i = 0; i < 12; ++i) {
    c.push_back(1.0f + i, -0.5f * i, 0.25f * (i % 3), 0.1f * i);
    if (rings) c.ring.push_back(static_cast<uint16_t>(i % 4));
  }
  return c;
}

// Seeds by extension: what the project's writers make (the fuzzers' seeds, fuzz/make_seeds).
std::vector<std::pair<std::string, std::string>> generated_seeds() {
  std::vector<std::pair<std::string, std::string>> seeds;
  auto add = [&](const std::string& name, const Status& written) {
    EXPECT_TRUE(written.ok()) << written.error().message;
    seeds.emplace_back(fs::path(name).extension().string(), slurp(fixture(name)));
  };
  for (bool rings : {false, true}) {
    const PointCloud c = small_cloud(rings);
    const std::string tag = rings ? "_ring" : "";
    for (auto e : {PcdEncoding::ascii, PcdEncoding::binary, PcdEncoding::binary_compressed})
      add("seed_" + std::string(to_string(e)) + tag + ".pcd",
          write_pcd(fixture("seed_" + std::string(to_string(e)) + tag + ".pcd"), c, e));
    for (auto e : {PlyEncoding::ascii, PlyEncoding::binary_little_endian,
                   PlyEncoding::binary_big_endian})
      add("seed_" + std::string(to_string(e)) + tag + ".ply",
          write_ply(fixture("seed_" + std::string(to_string(e)) + tag + ".ply"), c, e));
    add("seed" + tag + ".csv", write_csv(fixture("seed" + tag + ".csv"), c));
    add("seed" + tag + ".bin", write_bin(fixture("seed" + tag + ".bin"), c,
                                         rings ? BinFields::xyzir : BinFields::xyzi));
  }
  ImageGeometry g;
  g.rows = 4;
  g.cols = 8;
  add("seed.npy", write_npy(fixture("seed.npy"), RangeImage::empty(g)));
  seeds.emplace_back(".label", std::string(48, '\x01'));
  seeds.emplace_back(".txt", "# beams\n2.0\n0.5\n-1.0\n-24.9\n");
  return seeds;
}

// Heads of real frames: a real header and the first lines of data, cut short.
std::vector<std::pair<std::string, std::string>> real_seeds() {
  std::vector<std::pair<std::string, std::string>> seeds;
  seeds.emplace_back(".csv", slurp(test::data_path("radiate_fog_hdl32/velo_lidar/000033.csv"), 2048));
  seeds.emplace_back(".txt", slurp(test::data_path("wads_snow_sample/elevations_deg.txt")));
  seeds.emplace_back(".bin", slurp(test::data_path("kitti_hdl64/000000.bin"), 1603));
  seeds.emplace_back(".label", slurp(test::data_path("wads_snow_sample/sample.label"), 1027));
  for (const auto& [ext, bytes] : seeds) EXPECT_FALSE(bytes.empty()) << ext;
  return seeds;
}

// One mutant: bytes set to what breaks text most often (high bytes, controls, a line
// separator, a lone UTF-8 lead), mostly in the first 256 bytes where the headers are.
std::string mutate(std::string bytes, std::mt19937& rng) {
  static const std::vector<std::string> kJunk = {
      "\xff", "\x80", "\xc3", "\xe2\x80\xa8", "\x1b[2J", std::string(1, '\0'), "\x01", "\x7f",
      "\xc2\x9b", "\xed\xa0\x80", "\xf8\x88\x80\x80\x80", "\n", "\r", "\t"};
  if (bytes.empty()) bytes = "x";
  const int edits = 1 + static_cast<int>(rng() % 6);
  for (int k = 0; k < edits; ++k) {
    const std::size_t span = rng() % 4 == 0 ? bytes.size() : std::min<std::size_t>(bytes.size(), 256);
    const std::size_t at = rng() % span;
    switch (rng() % 4) {
      case 0: bytes[at] = static_cast<char>(rng() & 0xFF); break;
      case 1: bytes[at] = static_cast<char>(0x80 | (rng() & 0x7F)); break;
      case 2: bytes.insert(at, kJunk[rng() % kJunk.size()]); break;
      case 3: bytes.replace(at, 1, kJunk[rng() % kJunk.size()]); break;
    }
  }
  if (rng() % 8 == 0) bytes.resize(rng() % bytes.size());
  return bytes;
}

struct Tally {
  int files = 0, errors = 0, escaped_content = 0;
};

// Writes mutants of `seeds`, half of them under a name that is not UTF-8 and holds a terminal
// escape, and reads each with its extension's reader: every error is one clean line naming
// the file.
Tally read_mutants(const std::vector<std::pair<std::string, std::string>>& seeds, int per_seed,
                   unsigned seed) {
  const fs::path dir = fs::path(test::temp_dir()) / ("mutants" + std::to_string(seed));
  fs::create_directories(dir);
  std::mt19937 rng(seed);
  Tally t;
  const std::vector<Reader> all = readers();
  for (const auto& [ext, bytes] : seeds) {
    const auto reader =
        std::find_if(all.begin(), all.end(), [&](const Reader& r) { return r.ext == ext; });
    for (int m = 0; m < per_seed; ++m) {
      const bool hostile = m % 2 == 1;
      const std::string stem = (hostile ? "m\xff\x1b[31m\xc3" : "m") + std::to_string(m);
      const std::string path = (dir / (stem + ext)).string();
      put(path, mutate(bytes, rng));
      auto message = reader->read(path);
      ++t.files;
      if (!message) continue;
      ++t.errors;
      SCOPED_TRACE(path);
      EXPECT_EQ(not_clean(*message), "") << testing::PrintToString(*message);
      // Names the file, escaped as the message shows it.
      const std::string shown = (dir / ((hostile ? "m\\xff\\x1b[31m\\xc3" : "m") +
                                        std::to_string(m) + ext)).string();
      EXPECT_NE(message->find(shown), std::string::npos) << *message;
      // Escapes beyond the file name: bytes of the content quoted in the message.
      std::string rest = *message;
      if (auto at = rest.find(shown); at != std::string::npos) rest.erase(at, shown.size());
      if (rest.find("\\x") != std::string::npos) ++t.escaped_content;
    }
  }
  return t;
}

TEST(ErrorText, MutatedSeedsOfEveryReaderGiveCleanLines) {
  const auto seeds = generated_seeds();
  ASSERT_EQ(seeds.size(), 19u);  // 6 PCD, 6 PLY, 2 CSV, 2 bin, npy, label, elevations
  const Tally t = read_mutants(seeds, 40, 10);
  // Not vacuous: most mutants are refused, and some refusals quote escaped content.
  EXPECT_GT(t.errors, t.files / 3) << t.errors << " errors in " << t.files << " files";
  EXPECT_GT(t.escaped_content, 10) << t.escaped_content << " of " << t.errors;
}

TEST(ErrorText, MutatedHeadsOfRealFramesGiveCleanLines) {
  LIDARQ_REQUIRE_DATA();
  const Tally t = read_mutants(real_seeds(), 60, 11);
  EXPECT_GT(t.errors, t.files / 3) << t.errors << " errors in " << t.files << " files";
  EXPECT_GT(t.escaped_content, 0) << t.escaped_content << " of " << t.errors;
}

// A .npy v1.0 file whose header is `header`.
std::string npy(const std::string& header) {
  return std::string("\x93NUMPY\x01\x00", 8) + static_cast<char>(header.size()) + '\0' + header;
}

TEST(ErrorText, QuotedTokensAreEscapedAndCut) {
  // One case per reader's quoting: the bytes come back as \xNN, a long token is cut.
  const std::string junk = "\xff\x01\xe2\x80\xa8";
  const std::string esc = "\\xff\\x01\\xe2\\x80\\xa8";
  struct Case {
    std::string name, bytes, expect;
  };
  const std::vector<Case> cases = {
      {"k.pcd", "VERSION 0.7\n" + junk + " 1\nDATA ascii\n", "unknown keyword '" + esc + "'"},
      {"f.pcd", "FIELDS x" + junk + " y z\nSIZE 4 4 4\nTYPE Q F F\nWIDTH 1\nDATA ascii\n",
       "field 'x" + esc + "' has TYPE Q"},
      {"d.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 " + junk + "\n",
       "'" + esc + "' (field 'z' of point 0)"},
      {"p.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty " + junk + " x\nend_header\n",
       "unknown property type '" + esc + "'"},
      {"c.csv", "1,2,3,4\n5,6," + junk + ",8\n", "field 3 '" + esc + "' is not a number"},
      {"long.csv", "1,2,3,4\n5,6," + std::string(5000, 'z') + ",8\n",
       "'" + std::string(kQuotedBytes, 'z') + "...'"},
      {"e.txt", "1.0\n" + junk + "\n", "'" + esc + "' is not a finite number"},
      {"n.npy", npy("{'\xff\xe2\x80\xa8': 1}"), "unexpected key '\\xff\\xe2\\x80\\xa8'"},
  };
  for (const auto& c : cases) {
    const std::string path = fixture(c.name);
    put(path, c.bytes);
    auto message = fs::path(path).extension() == ".txt" ? message_of(read_elevation_table(path))
                                                       : message_of(read_frame(path));
    ASSERT_TRUE(message) << c.name;
    EXPECT_EQ(not_clean(*message), "") << *message;
    EXPECT_NE(message->find(c.expect), std::string::npos) << *message;
  }
}

// ---- what `lidarq` prints -------------------------------------------------------------------

std::string sh_quoted(const std::string& s) { return "'" + s + "'"; }

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

TEST(ErrorText, CliSaysWhatIsWrongWithTheFileOnOneCleanLine) {
  const fs::path dir = fs::path(test::temp_dir()) / "cli";
  fs::create_directories(dir / "adir");
  fs::create_directories(dir / "frames.csv");
  // A binary file named .csv: its second line is bytes no text has (the first, all
  // non-numbers, would pass as a header line).
  const std::string blob = (dir / "blob\xff.csv").string();
  // Its NUL bytes count: the length is the literal's, not strlen's.
  static constexpr char kPngHead[] =
      "\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR,\xff\xfe\x1b[2J\x9b,\x01\x02\n";
  put(blob, std::string(kPngHead, sizeof kPngHead - 1) + "\xc3\x28\x01,\xff,\x80\x81\n");
  struct Case {
    std::string path, shown, problem;
  };
  const std::vector<Case> cases = {
      {blob, (dir / "blob\\xff.csv").string(), "is not a number"},
      {(dir / "adir").string(), (dir / "adir").string(), "Is a directory"},
      {(dir / "frames.csv").string(), (dir / "frames.csv").string(), "Is a directory"},
      {(dir / "missing").string(), (dir / "missing").string(), "No such file or directory"},
      {(dir / "missing.pcd").string(), (dir / "missing.pcd").string(),
       "No such file or directory"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.path);
    auto r = test::run_cli("score --backend reference " + sh_quoted(c.path));
    EXPECT_NE(r.exit_code, 0);
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_EQ(not_clean(r.err.substr(0, r.err.find('\n'))), "") << testing::PrintToString(r.err);
    EXPECT_EQ(r.err.rfind("lidarq: " + c.shown + ":", 0), 0u) << r.err;  // "path: " or "path:2: "
    EXPECT_NE(r.err.find(c.problem), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("unsupported file type"), std::string::npos) << r.err;
    // The record on stdout parses as JSON (which needs UTF-8) and carries the same message.
    auto record = nlohmann::json::parse(r.out, nullptr, false);
    ASSERT_FALSE(record.is_discarded()) << r.out;
    EXPECT_EQ(record["status"], "error");
    EXPECT_EQ("lidarq: " + record["error"].get<std::string>() + "\n", r.err);
  }
}

TEST(ErrorText, ScanErrorRecordsAreUtf8) {
  const fs::path dir = fs::path(test::temp_dir()) / "scan";
  fs::create_directories(dir);
  const std::string blob = (dir / "blob\xfe.csv").string();
  put(blob, "x,y\n\xff\xfe\x01,\x1b[2J,\xc3\n");
  const std::string good = (dir / "good.csv").string();
  ASSERT_TRUE(write_csv(good, small_cloud(false)).ok());
  const std::string out = (dir / "out.jsonl").string();
  auto r = test::run_cli("scan --backend cpu --output " + sh_quoted(out) + " " + sh_quoted(blob) +
                         " " + sh_quoted(good));
  EXPECT_NE(r.exit_code, 0) << r.err;
  const std::string text = slurp(out);
  std::istringstream in(text);
  std::string line;
  int errors = 0, records = 0;
  while (std::getline(in, line)) {
    ++records;
    EXPECT_EQ(not_clean(line), "") << testing::PrintToString(line);
    auto rec = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(rec.is_discarded()) << line;
    if (rec["status"] == "error") {
      ++errors;
      const std::string e = rec["error"];
      EXPECT_NE(e.find((dir / "blob\\xfe.csv").string()), std::string::npos) << e;
      EXPECT_NE(e.find("'\\xff\\xfe\\x01'"), std::string::npos) << e;
    }
  }
  EXPECT_EQ(records, 2) << text;
  EXPECT_EQ(errors, 1) << text;
  // Every stderr line is clean too (the progress line, the error, the summary).
  std::istringstream err(r.err);
  while (std::getline(err, line)) EXPECT_EQ(not_clean(line), "") << testing::PrintToString(line);
}

}  // namespace
}  // namespace lidarq
