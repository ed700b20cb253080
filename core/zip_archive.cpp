#include "core/zip_archive.h"

#include <algorithm>
#include <cstring>

#include <zlib.h>

namespace wmfc {

namespace {

// Record layouts: PKWARE's APPNOTE.TXT, sections 4.3.7 (local header), 4.3.12 (central
// directory header), 4.3.14-4.3.16 (zip64 end of central directory, its locator, end of central
// directory) and 4.5.3 (the zip64 extended information extra field). All little-endian.
constexpr std::uint32_t kLocalHeader = 0x04034b50;
constexpr std::uint32_t kCentralHeader = 0x02014b50;
constexpr std::uint32_t kEndOfDirectory = 0x06054b50;
constexpr std::uint32_t kZip64EndOfDirectory = 0x06064b50;
constexpr std::uint32_t kZip64Locator = 0x07064b50;
constexpr std::size_t kLocalHeaderSize = 30;
constexpr std::size_t kCentralHeaderSize = 46;
constexpr std::size_t kEndOfDirectorySize = 22;
constexpr std::size_t kZip64EndOfDirectorySize = 56;
constexpr std::size_t kZip64LocatorSize = 20;
constexpr std::uint16_t kZip64ExtraId = 0x0001;

// Little-endian reads at an offset the caller has checked to be inside `bytes`.
std::uint64_t read_le(std::string_view bytes, std::size_t at, int width) {
  std::uint64_t value = 0;
  for (int i = width - 1; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}
std::uint16_t u16(std::string_view b, std::size_t at) {
  return static_cast<std::uint16_t>(read_le(b, at, 2));
}
std::uint32_t u32(std::string_view b, std::size_t at) {
  return static_cast<std::uint32_t>(read_le(b, at, 4));
}
std::uint64_t u64(std::string_view b, std::size_t at) {
  return read_le(b, at, 8);
}

// True when [at, at + size) lies inside `total` bytes, without overflow.
bool inside(std::uint64_t at, std::uint64_t size, std::uint64_t total) {
  return at <= total && size <= total - at;
}

struct Directory {
  std::uint64_t entries = 0;
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

// The end-of-central-directory record: the last signature within the final 64 KiB + 22 bytes
// (its comment is at most 65535 bytes), then the zip64 record when the locator precedes it.
std::optional<std::string> find_directory(std::string_view a, Directory& dir) {
  if (a.size() < kEndOfDirectorySize) return "not a zip archive (too short, or cut off)";
  const std::size_t last = a.size() - kEndOfDirectorySize;
  const std::size_t first = last > 0xffff ? last - 0xffff : 0;
  std::size_t end = std::string_view::npos;
  for (std::size_t at = last + 1; at-- > first;) {
    if (u32(a, at) == kEndOfDirectory) {
      end = at;
      break;
    }
  }
  if (end == std::string_view::npos) {
    return "not a zip archive (no end-of-central-directory record: not a checkpoint, or cut off)";
  }
  dir.entries = u16(a, end + 10);
  dir.size = u32(a, end + 12);
  dir.offset = u32(a, end + 16);
  if (end >= kZip64LocatorSize && u32(a, end - kZip64LocatorSize) == kZip64Locator) {
    const std::uint64_t at = u64(a, end - kZip64LocatorSize + 8);
    if (!inside(at, kZip64EndOfDirectorySize, a.size()) || u32(a, at) != kZip64EndOfDirectory) {
      return std::string("zip64 end-of-central-directory record missing or damaged");
    }
    dir.entries = u64(a, at + 32);
    dir.size = u64(a, at + 40);
    dir.offset = u64(a, at + 48);
  }
  if (!inside(dir.offset, dir.size, a.size())) {
    return std::string("central directory lies outside the file (cut off or damaged)");
  }
  if (dir.entries == 0) return std::string("zip archive without records");
  return std::nullopt;
}

// The zip64 extra field replaces each 32-bit field that reads 0xffffffff, in the order
// uncompressed size, compressed size, local header offset.
std::optional<std::string> apply_zip64(std::string_view extra, std::uint64_t& uncompressed,
                                       std::uint64_t& compressed, std::uint64_t& offset) {
  std::uint64_t* wanted[3] = {&uncompressed, &compressed, &offset};
  std::size_t at = 0;
  while (at + 4 <= extra.size()) {
    const std::uint16_t id = u16(extra, at);
    const std::uint16_t length = u16(extra, at + 2);
    if (!inside(at + 4, length, extra.size())) break;
    if (id == kZip64ExtraId) {
      std::size_t field = at + 4;
      for (std::uint64_t* value : wanted) {
        if (*value != 0xffffffffu) continue;
        if (field + 8 > at + 4 + length) return std::string("zip64 extra field too short");
        *value = u64(extra, field);
        field += 8;
      }
      return std::nullopt;
    }
    at += 4 + std::size_t{length};
  }
  for (const std::uint64_t* value : wanted) {
    if (*value == 0xffffffffu) return std::string("zip64 sizes without their extra field");
  }
  return std::nullopt;
}

std::string quoted(std::string_view name) {
  return "'" + std::string(name) + "'";
}

// The CRC-32 of a raw deflate stream's output, streamed through a small buffer so that a damaged
// size cannot make it allocate; nullopt when the stream is broken or its output is not
// `expected_size` bytes long.
std::optional<std::uint32_t> inflated_crc32(std::string_view deflated,
                                            std::uint64_t expected_size) {
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) return std::nullopt;
  unsigned char out[1 << 16];
  uLong crc = crc32(0L, Z_NULL, 0);
  std::uint64_t produced = 0;
  std::size_t fed = 0;
  int status = Z_OK;
  while (status == Z_OK) {
    if (z.avail_in == 0 && fed < deflated.size()) {
      const std::size_t n = std::min<std::size_t>(deflated.size() - fed, 1u << 30);
      z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(deflated.data() + fed));
      z.avail_in = static_cast<uInt>(n);
      fed += n;
    }
    z.next_out = out;
    z.avail_out = sizeof out;
    status = inflate(&z, Z_NO_FLUSH);
    const std::size_t n = sizeof out - z.avail_out;
    produced += n;
    if (produced > expected_size) break;
    crc = crc32(crc, out, static_cast<uInt>(n));
    if (status == Z_BUF_ERROR && z.avail_in == 0 && fed == deflated.size()) break;  // cut short
  }
  inflateEnd(&z);
  if (status != Z_STREAM_END || produced != expected_size) return std::nullopt;
  return static_cast<std::uint32_t>(crc);
}

}  // namespace

std::uint32_t crc32_of(std::string_view bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes a uInt length: feed large buffers in pieces.
  constexpr std::size_t kPiece = std::size_t{1} << 30;
  for (std::size_t at = 0; at < bytes.size(); at += kPiece) {
    const std::size_t n = std::min(kPiece, bytes.size() - at);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + at), static_cast<uInt>(n));
  }
  return static_cast<std::uint32_t>(crc);
}

std::optional<std::string> zip_archive_damage(std::string_view a) {
  Directory dir;
  if (auto problem = find_directory(a, dir)) return problem;

  std::size_t at = static_cast<std::size_t>(dir.offset);
  const std::size_t directory_end = static_cast<std::size_t>(dir.offset + dir.size);
  for (std::uint64_t i = 0; i < dir.entries; ++i) {
    const std::string entry = "directory entry " + std::to_string(i);
    if (!inside(at, kCentralHeaderSize, directory_end) || u32(a, at) != kCentralHeader) {
      return entry + " is missing or damaged (the directory lists " + std::to_string(dir.entries) +
             " records)";
    }
    const std::uint16_t method = u16(a, at + 10);
    const std::uint32_t crc = u32(a, at + 16);
    std::uint64_t compressed = u32(a, at + 20);
    std::uint64_t uncompressed = u32(a, at + 24);
    const std::size_t name_length = u16(a, at + 28);
    const std::size_t extra_length = u16(a, at + 30);
    const std::size_t comment_length = u16(a, at + 32);
    std::uint64_t offset = u32(a, at + 42);
    const std::size_t variable = name_length + extra_length + comment_length;
    if (!inside(at + kCentralHeaderSize, variable, directory_end)) {
      return entry + " runs past the end of the directory";
    }
    const std::string_view name = a.substr(at + kCentralHeaderSize, name_length);
    const std::string_view extra = a.substr(at + kCentralHeaderSize + name_length, extra_length);
    if (auto problem = apply_zip64(extra, uncompressed, compressed, offset)) {
      return "record " + quoted(name) + ": " + *problem;
    }
    if (method != 0 && method != 8) {
      return "record " + quoted(name) + " uses compression method " + std::to_string(method) +
             " (checkpoints store or deflate their records)";
    }
    if (method == 0 && compressed != uncompressed) {
      return "record " + quoted(name) + ": stored size " + std::to_string(compressed) +
             " differs from its size " + std::to_string(uncompressed);
    }
    // The MS-DOS folder attribute: a zip reader takes such a record for a folder, with no bytes.
    if ((u32(a, at + 38) & 0x10u) != 0 || (!name.empty() && name.back() == '/')) {
      return "record " + quoted(name) + " is marked as a folder";
    }

    if (!inside(offset, kLocalHeaderSize, a.size()) || u32(a, offset) != kLocalHeader) {
      return "record " + quoted(name) + ": no local header at the offset the directory gives";
    }
    const std::size_t local = static_cast<std::size_t>(offset);
    const std::size_t local_name_length = u16(a, local + 26);
    const std::size_t local_extra_length = u16(a, local + 28);
    const std::uint64_t data = local + kLocalHeaderSize + local_name_length + local_extra_length;
    if (!inside(local + kLocalHeaderSize, local_name_length, a.size()) ||
        a.substr(local + kLocalHeaderSize, local_name_length) != name) {
      return "record " + quoted(name) + ": its local header names another record";
    }
    if (!inside(data, compressed, a.size())) {
      return "record " + quoted(name) + " runs past the end of the file (cut off)";
    }
    const std::string_view bytes =
        a.substr(static_cast<std::size_t>(data), static_cast<std::size_t>(compressed));
    if (method == 8) {
      const auto inflated = inflated_crc32(bytes, uncompressed);
      if (!inflated) {
        return "record " + quoted(name) + ": its compressed bytes are damaged";
      }
      if (*inflated != crc) {
        return "record " + quoted(name) + " fails its CRC-32 check (the file was altered)";
      }
    } else if (crc32_of(bytes) != crc) {
      return "record " + quoted(name) + " fails its CRC-32 check (the file was altered)";
    }
    at += kCentralHeaderSize + variable;
  }
  return std::nullopt;
}

}  // namespace wmfc
