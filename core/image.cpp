#include "core/image.h"

#include <zlib.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fmt/format.h>

#include <fstream>
#include <iterator>

#include "core/errors.h"

namespace wmfc {
namespace {

std::uint32_t big_endian32(std::string_view b, std::size_t at) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) << 24 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 16 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 8 |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3]));
}

unsigned char byte_at(std::string_view b, std::size_t at) {
  return static_cast<unsigned char>(b[at]);
}

std::string torn(const char* format, std::string_view bytes, const char* where) {
  return fmt::format("torn {}: the data ends {} ({} bytes; the file was cut off)", format, where,
                     bytes.size());
}

// ITU-T T.81 B.1: markers 0xFF xx; standalone (no length) are SOI, EOI, RST0-7 and TEM; in
// entropy-coded data 0xFF is followed by 0x00 (a stuffed byte) or RSTn, anything else ends it.
std::optional<std::string> jpeg_damage(std::string_view b) {
  std::size_t at = 2;  // after SOI
  bool scan_seen = false;
  for (;;) {
    if (at >= b.size()) return torn("JPEG", b, "between segments, before the end-of-image marker");
    if (byte_at(b, at) != 0xFF) {
      return fmt::format("corrupt JPEG: expected a marker at byte {}, found 0x{:02X}", at,
                         byte_at(b, at));
    }
    while (at < b.size() && byte_at(b, at) == 0xFF)
      ++at;  // fill bytes
    if (at >= b.size()) return torn("JPEG", b, "inside a marker, before the end-of-image marker");
    const unsigned char marker = byte_at(b, at++);
    if (marker == 0xD9) {
      if (!scan_seen) return std::string("corrupt JPEG: end-of-image marker before any image data");
      return std::nullopt;  // bytes after EOI (camera padding) are not read by any decoder
    }
    if (marker == 0x00 || marker == 0xD8) {
      return fmt::format("corrupt JPEG: marker 0xFF{:02X} at byte {} is not valid here", marker,
                         at - 2);
    }
    if ((marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) continue;
    if (at + 2 > b.size()) return torn("JPEG", b, "inside a segment header");
    const std::size_t length = static_cast<std::size_t>(byte_at(b, at)) << 8 | byte_at(b, at + 1);
    if (length < 2) {
      return fmt::format("corrupt JPEG: segment 0xFF{:02X} at byte {} has length {}", marker,
                         at - 2, length);
    }
    if (at + length > b.size()) return torn("JPEG", b, "inside a segment, before its image data");
    at += length;
    if (marker != 0xDA) continue;
    // Start of scan: entropy-coded data up to the next marker.
    scan_seen = true;
    for (;;) {
      if (at + 1 >= b.size()) {
        return torn("JPEG", b, "inside the image data, before the end-of-image marker");
      }
      if (byte_at(b, at) != 0xFF) {
        ++at;
        continue;
      }
      const unsigned char next = byte_at(b, at + 1);
      if (next == 0x00 || (next >= 0xD0 && next <= 0xD7)) {
        at += 2;
        continue;
      }
      if (next == 0xFF) {
        ++at;
        continue;
      }
      break;  // a marker: the segment loop reads it
    }
  }
}

// PNG specification (ISO/IEC 15948) 5.3: length, type, data, CRC-32 of type and data.
std::optional<std::string> png_damage(std::string_view b) {
  std::size_t at = 8;  // after the signature
  bool first = true;
  for (;;) {
    if (at + 8 > b.size()) return torn("PNG", b, "between chunks, before the IEND chunk");
    const std::uint32_t length = big_endian32(b, at);
    const std::string_view type = b.substr(at + 4, 4);
    if (length > 0x7FFFFFFFu) {
      return fmt::format("corrupt PNG: chunk at byte {} has length {}", at, length);
    }
    if (at + 12 + length > b.size()) {
      return torn("PNG", b,
                  fmt::format("inside its '{}' chunk, before the IEND chunk", type).c_str());
    }
    if (first && type != "IHDR") {
      return fmt::format("corrupt PNG: the first chunk is '{}', not IHDR", type);
    }
    first = false;
    const uLong crc = crc32(crc32(0L, Z_NULL, 0),
                            reinterpret_cast<const Bytef*>(b.data() + at + 4), length + 4);
    if (crc != big_endian32(b, at + 8 + length)) {
      return fmt::format("corrupt PNG: chunk '{}' at byte {} fails its CRC-32 check", type, at);
    }
    at += 12 + length;
    if (type == "IEND") return std::nullopt;
  }
}

}  // namespace

std::optional<std::string> image_damage(std::string_view bytes) {
  constexpr std::string_view kPngSignature("\x89PNG\r\n\x1a\n", 8);
  if (bytes.size() >= 2 && byte_at(bytes, 0) == 0xFF && byte_at(bytes, 1) == 0xD8) {
    return jpeg_damage(bytes);
  }
  if (bytes.substr(0, 8) == kPngSignature) return png_damage(bytes);
  if (bytes.empty()) return std::string("empty (0 bytes), not a JPEG or PNG image");
  return std::string("not a JPEG or PNG image");
}

void check_frame_size(const cv::Mat& frame, const std::string& what) {
  if (frame.cols >= kMinFrameSide && frame.rows >= kMinFrameSide) return;
  throw DataError(fmt::format(
      "{} is {}x{}: a frame smaller than {}x{} pixels cannot show a gauge's dial", what,
      frame.cols, frame.rows, kMinFrameSide, kMinFrameSide));
}

cv::Mat decode_image(std::string_view bytes, const std::string& what) {
  if (const auto damage = image_damage(bytes)) throw DataError(what + ": " + *damage);
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                       const_cast<char*>(bytes.data()));
  cv::Mat frame;
  try {
    frame = cv::imdecode(buffer, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw DataError(what + ": cannot be decoded: " + e.what());
  }
  if (frame.empty()) throw DataError(what + ": cannot be decoded");
  check_frame_size(frame, what);
  return frame;
}

cv::Mat read_image(const std::filesystem::path& path, const std::string& what) {
  const std::string name = what.empty() ? path.string() : what;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(name + ": cannot open");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw DataError(name + ": cannot read");
  return decode_image(bytes, name);
}

}  // namespace wmfc
