// write_plot: the format from the file's extension. The file is written in full or reported.

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "lidarq/plot.hpp"

namespace lidarq::plot {

namespace {

bool ends_with(std::string s, const std::string& suffix) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Status write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  out << text;
  out.close();
  if (!out) return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  return {};
}

}  // namespace

Status write_plot(const std::string& path, const LinePlot& plot) {
  if (ends_with(path, ".png")) return write_png(path, render_plot(plot));
  if (ends_with(path, ".svg")) return write_text(path, render_svg(plot));
  return fail(Errc::invalid_argument, path + ": unknown picture format (use .png or .svg)");
}

}  // namespace lidarq::plot
