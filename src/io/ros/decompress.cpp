// Chunk decompression and CRC-32 on the system libraries.

#include "io/ros/decompress.hpp"

#include <bzlib.h>
#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <memory>

#include <fmt/format.h>

namespace lidarq::ros {

namespace {

Status bz2(std::string_view in, std::string& out) {
  auto dest_len = static_cast<unsigned int>(out.size());
  const int rc = BZ2_bzBuffToBuffDecompress(out.data(), &dest_len, const_cast<char*>(in.data()),
                                            static_cast<unsigned int>(in.size()), 0, 0);
  if (rc != BZ_OK) return fail(Errc::parse, fmt::format("bz2 chunk does not decompress ({})", rc));
  if (dest_len != out.size())
    return fail(Errc::parse, fmt::format("bz2 chunk gives {} bytes, not {}", dest_len, out.size()));
  return {};
}

Status lz4(std::string_view in, std::string& out) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
    return fail(Errc::out_of_memory, "cannot make an lz4 decompression context");
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(
      raw, &LZ4F_freeDecompressionContext);
  std::size_t done_in = 0, done_out = 0;
  while (done_in < in.size()) {
    std::size_t src = in.size() - done_in, dst = out.size() - done_out;
    const std::size_t hint = LZ4F_decompress(ctx.get(), out.data() + done_out, &dst,
                                             in.data() + done_in, &src, nullptr);
    if (LZ4F_isError(hint))
      return fail(Errc::parse,
                  fmt::format("lz4 chunk does not decompress ({})", LZ4F_getErrorName(hint)));
    done_in += src;
    done_out += dst;
    if (hint == 0) break;  // frame complete
    if (src == 0 && dst == 0) break;
  }
  if (done_out != out.size())
    return fail(Errc::parse, fmt::format("lz4 chunk gives {} bytes, not {}", done_out, out.size()));
  return {};
}

Status zstd(std::string_view in, std::string& out) {
  const std::size_t got = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(got))
    return fail(Errc::parse,
                fmt::format("zstd chunk does not decompress ({})", ZSTD_getErrorName(got)));
  if (got != out.size())
    return fail(Errc::parse, fmt::format("zstd chunk gives {} bytes, not {}", got, out.size()));
  return {};
}

}  // namespace

Status decompress(std::string_view method, std::string_view in, uint64_t size, std::string& out) {
  if (size > kMaxChunkBytes)
    return fail(Errc::parse, fmt::format("chunk claims {} bytes uncompressed", size));
  if (method.empty() || method == "none") {
    if (in.size() != size)
      return fail(Errc::parse,
                  fmt::format("uncompressed chunk has {} bytes, not {}", in.size(), size));
    out.assign(in);
    return {};
  }
  // lz4 makes at most 255 bytes per byte in, and a zstd frame says its size: a size beyond
  // those is corrupt, and refusing it keeps a forged header from allocating a gigabyte.
  if (method == "lz4" && size > in.size() * uint64_t{256} + 64)
    return fail(Errc::parse, fmt::format("lz4 chunk of {} bytes claims {} bytes uncompressed",
                                         in.size(), size));
  if (method == "zstd") {
    const unsigned long long framed = ZSTD_getFrameContentSize(in.data(), in.size());
    if (framed == ZSTD_CONTENTSIZE_ERROR)
      return fail(Errc::parse, "zstd chunk does not start with a zstd frame");
    if (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed != size)
      return fail(Errc::parse, fmt::format("zstd chunk holds {} bytes, not {}", framed, size));
  }
  out.resize(size);
  if (method == "bz2") return bz2(in, out);
  if (method == "lz4") return lz4(in, out);
  if (method == "zstd") return zstd(in, out);
  return fail(Errc::unsupported, fmt::format("unknown chunk compression '{}'", quote_bytes(
                                                                                 std::string(method))));
}

uint32_t crc32(std::string_view bytes, uint32_t crc) {
  // zlib takes uInt lengths: feed it in pieces.
  uLong c = crc;
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), 1u << 30);
    c = ::crc32(c, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n));
    bytes.remove_prefix(n);
  }
  return static_cast<uint32_t>(c);
}

}  // namespace lidarq::ros
