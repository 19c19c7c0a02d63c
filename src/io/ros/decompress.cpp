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

struct Lz4Free {
  void operator()(LZ4F_dctx* c) const { LZ4F_freeDecompressionContext(c); }
};
struct ZstdFree {
  void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};

Status bz2(std::string_view in, char* out, std::size_t size) {
  auto dest_len = static_cast<unsigned int>(size);
  const int rc = BZ2_bzBuffToBuffDecompress(out, &dest_len, const_cast<char*>(in.data()),
                                            static_cast<unsigned int>(in.size()), 0, 0);
  if (rc != BZ_OK) return fail(Errc::parse, fmt::format("bz2 chunk does not decompress ({})", rc));
  if (dest_len != size)
    return fail(Errc::parse, fmt::format("bz2 chunk gives {} bytes, not {}", dest_len, size));
  return {};
}

// The largest LZ4 frame block (block size id 7). LZ4F decodes a block straight into the output
// only while a whole block fits in what is left of it, else into a buffer of its own and copies
// out: rosbag's 4 MiB blocks are larger than a whole 2 MB cloud chunk.
constexpr std::size_t kLz4Slack = std::size_t{4} << 20;

/// `out` has room for size + kLz4Slack bytes; exactly `size` must come out.
Status lz4(LZ4F_dctx* ctx, std::string_view in, char* out, std::size_t size) {
  LZ4F_resetDecompressionContext(ctx);
  std::size_t done_in = 0, done_out = 0;
  while (done_in < in.size()) {
    std::size_t src = in.size() - done_in, dst = size + kLz4Slack - done_out;
    // The whole frame goes to one buffer: linked blocks find their dictionary there, not in a
    // copy of each block's tail.
    LZ4F_decompressOptions_t options{};
    options.stableDst = 1;
    const std::size_t hint =
        LZ4F_decompress(ctx, out + done_out, &dst, in.data() + done_in, &src, &options);
    if (LZ4F_isError(hint))
      return fail(Errc::parse,
                  fmt::format("lz4 chunk does not decompress ({})", LZ4F_getErrorName(hint)));
    done_in += src;
    done_out += dst;
    if (hint == 0) break;  // frame complete
    if (src == 0 && dst == 0) break;
  }
  if (done_out != size)
    return fail(Errc::parse, fmt::format("lz4 chunk gives {} bytes, not {}", done_out, size));
  return {};
}

Status zstd(ZSTD_DCtx* ctx, std::string_view in, char* out, std::size_t size) {
  const std::size_t got = ZSTD_decompressDCtx(ctx, out, size, in.data(), in.size());
  if (ZSTD_isError(got))
    return fail(Errc::parse,
                fmt::format("zstd chunk does not decompress ({})", ZSTD_getErrorName(got)));
  if (got != size)
    return fail(Errc::parse, fmt::format("zstd chunk gives {} bytes, not {}", got, size));
  return {};
}

}  // namespace

struct Decompressor::Contexts {
  std::unique_ptr<LZ4F_dctx, Lz4Free> lz4;
  std::unique_ptr<ZSTD_DCtx, ZstdFree> zstd;
};

Decompressor::Decompressor() : contexts_(std::make_unique<Contexts>()) {}
Decompressor::~Decompressor() = default;
Decompressor::Decompressor(Decompressor&&) noexcept = default;
Decompressor& Decompressor::operator=(Decompressor&&) noexcept = default;

Result<std::string_view> Decompressor::decompress(std::string_view method, std::string_view in,
                                                  uint64_t size) {
  if (size > kMaxChunkBytes)
    return fail(Errc::parse, fmt::format("chunk claims {} bytes uncompressed", size));
  if (method.empty() || method == "none") {
    if (in.size() != size)
      return fail(Errc::parse,
                  fmt::format("uncompressed chunk has {} bytes, not {}", in.size(), size));
    return in;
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
  if (method != "bz2" && method != "lz4" && method != "zstd")
    return fail(Errc::unsupported,
                fmt::format("unknown chunk compression '{}'", quote_bytes(std::string(method))));
  char* out = out_.resize(method == "lz4" ? size + kLz4Slack : size);
  Status st;
  if (method == "bz2") {
    st = bz2(in, out, size);
  } else if (method == "lz4") {
    if (!contexts_->lz4) {
      LZ4F_dctx* raw = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION)))
        return fail(Errc::out_of_memory, "cannot make an lz4 decompression context");
      contexts_->lz4.reset(raw);
    }
    st = lz4(contexts_->lz4.get(), in, out, size);
  } else {
    if (!contexts_->zstd) contexts_->zstd.reset(ZSTD_createDCtx());
    if (!contexts_->zstd) return fail(Errc::out_of_memory, "cannot make a zstd decompression context");
    st = zstd(contexts_->zstd.get(), in, out, size);
  }
  if (!st) return st.error();
  return out_.view().substr(0, size);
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
