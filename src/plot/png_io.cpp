// PNG files through libpng's simplified API (png_image_*), which reports errors as messages
// instead of longjmp, so the RAII around it stays simple.

#include <png.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "lidarq/plot.hpp"

namespace lidarq::plot {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

}  // namespace

Status write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    return fail(Errc::invalid_argument, path + ": cannot write an empty or malformed image");
  // Open ourselves, so a bad path is reported with the system's reason.
  File file(std::fopen(path.c_str(), "wb"));
  if (!file) return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  const bool ok = png_image_write_to_stdio(&png, file.get(), 0, image.rgb.data(), 0, nullptr);
  const std::string why = png.message;
  png_image_free(&png);
  if (!ok) return fail(Errc::io, "cannot write " + path + ": " + why);
  if (std::fflush(file.get()) != 0 || std::ferror(file.get()))
    return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  if (std::fclose(file.release()) != 0)
    return fail(Errc::io, "cannot write " + path + ": " + std::strerror(errno));
  return {};
}

Result<Image> read_png(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) return fail(Errc::io, "cannot read " + path + ": " + std::strerror(errno));
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_stdio(&png, file.get())) {
    const std::string why = png.message;
    png_image_free(&png);
    return fail(Errc::parse, path + ": not a PNG file (" + why + ")");
  }
  png.format = PNG_FORMAT_RGB;
  Image image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.rgb.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.rgb.data(), 0, nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    return fail(Errc::parse, path + ": corrupt PNG (" + why + ")");
  }
  return image;
}

}  // namespace lidarq::plot
