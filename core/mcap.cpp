#include "core/mcap.h"

#include <lz4frame.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <vector>

#include "core/errors.h"

namespace fs = std::filesystem;

namespace wmfc {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);
constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;  // larger chunks are refused, not allocated
constexpr const char* kImageSchema = "sensor_msgs/msg/Image";
constexpr const char* kCompressedSchema = "sensor_msgs/msg/CompressedImage";

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kDataEnd = 0x0F,
};

// Reads the fields of one record, or of one CDR message, from its bytes: little-endian MCAP
// integers, CDR's aligned ones in either byte order. Reading past the end is a DataError naming
// `what`.
class Fields {
 public:
  Fields(std::string_view bytes, std::string what) : bytes_(bytes), what_(std::move(what)) {}

  template <typename T>
  T integer() {
    if (aligned_) pos_ = origin_ + (pos_ - origin_ + sizeof(T) - 1) / sizeof(T) * sizeof(T);
    const std::string_view b = take(sizeof(T));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      const auto byte = static_cast<std::uint8_t>(b[big_endian_ ? i : sizeof(T) - 1 - i]);
      v = (v << 8) | byte;
    }
    return static_cast<T>(v);
  }
  std::string_view take(std::uint64_t n) {
    if (n > bytes_.size() - pos_) {
      throw DataError(what_ + ": corrupt: it ends inside its fields (" +
                      std::to_string(bytes_.size()) + " bytes)");
    }
    const std::string_view out = bytes_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  // An MCAP String, or Bytes with a 32-bit length.
  std::string_view prefixed() { return take(integer<std::uint32_t>()); }
  // A CDR string: a length that counts the closing NUL.
  std::string cdr_string() {
    std::string_view s = take(integer<std::uint32_t>());
    if (!s.empty() && s.back() == '\0') s.remove_suffix(1);
    return std::string(s);
  }
  std::string_view rest() { return take(bytes_.size() - pos_); }
  std::size_t position() const { return pos_; }
  std::size_t left() const { return bytes_.size() - pos_; }

  // From here on, a CDR message: its 4-byte encapsulation header, then integers aligned to
  // their size from the end of that header.
  void begin_cdr() {
    const std::string_view header = take(4);
    const auto kind = static_cast<std::uint8_t>(header[1]);
    if (header[0] != 0 || kind > 1) {
      throw DataError(what_ + ": CDR encapsulation " + std::to_string(kind) +
                      " is not read (plain CDR, big- or little-endian)");
    }
    big_endian_ = kind == 0;
    aligned_ = true;
    origin_ = pos_;
  }

 private:
  std::string_view bytes_;
  std::string what_;
  std::size_t pos_ = 0;
  std::size_t origin_ = 0;
  bool big_endian_ = false;
  bool aligned_ = false;
};

struct Channel {
  std::string topic;
  std::string message_encoding;
  std::string schema;  // its schema's name; empty: none
};

bool is_image(const Channel& c) {
  return c.schema == kImageSchema || c.schema == kCompressedSchema;
}

struct Message {
  std::uint16_t channel;
  std::uint64_t log_time;
  std::string data;
};

std::string at_byte(std::size_t offset) {
  return "byte " + std::to_string(offset);
}

std::uint32_t crc32_of(std::string_view bytes) {
  uLong crc = ::crc32(0L, Z_NULL, 0);
  // zlib takes at most a uInt at a time.
  for (std::size_t done = 0; done < bytes.size();) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(bytes.size() - done, 1u << 30));
    crc = ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), n);
    done += n;
  }
  return static_cast<std::uint32_t>(crc);
}

std::string decompress_lz4(std::string_view in, std::uint64_t size, const std::string& what) {
  LZ4F_dctx* raw = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) {
    throw DataError(what + ": cannot create an lz4 decompression context");
  }
  const std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> context(
      raw, LZ4F_freeDecompressionContext);
  std::string out(size, '\0');
  std::size_t in_done = 0, out_done = 0;
  std::size_t hint = 1;
  while (hint != 0 && in_done < in.size()) {
    std::size_t out_n = out.size() - out_done;
    std::size_t in_n = in.size() - in_done;
    hint = LZ4F_decompress(context.get(), out.data() + out_done, &out_n, in.data() + in_done, &in_n,
                           nullptr);
    if (LZ4F_isError(hint)) {
      throw DataError(what + ": corrupt chunk: bad lz4 data (" + LZ4F_getErrorName(hint) + ")");
    }
    in_done += in_n;
    out_done += out_n;
    if (in_n == 0 && out_n == 0) break;  // no progress: the output is full
  }
  if (hint != 0 || in_done != in.size() || out_done != size) {
    throw DataError(what + ": corrupt chunk: the lz4 data does not decompress to the " +
                    std::to_string(size) + " bytes it declares");
  }
  return out;
}

std::string decompress_zstd(std::string_view in, std::uint64_t size, const std::string& what) {
  std::string out(size, '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n)) {
    throw DataError(what + ": corrupt chunk: bad zstd data (" + ZSTD_getErrorName(n) + ")");
  }
  if (n != size) {
    throw DataError(what + ": corrupt chunk: the zstd data decompresses to " + std::to_string(n) +
                    " bytes, it declares " + std::to_string(size));
  }
  return out;
}

// The records of one MCAP file that matter here: its channels, and the messages of its image
// topics and of the topic asked for.
class Reader {
 public:
  Reader(std::string file, std::string topic) : file_(std::move(file)), topic_(std::move(topic)) {}

  // The records are walked twice: first their lengths, the footer and the data section's CRC,
  // so that a damaged file is refused as such before any record is interpreted; then their
  // contents.
  void read(std::string_view bytes) {
    if (bytes.size() < kMagic.size() || bytes.substr(0, kMagic.size()) != kMagic) {
      throw DataError(file_ + ": not an MCAP file (it does not begin with the MCAP magic)");
    }
    if (bytes.size() < 2 * kMagic.size() + 9 ||
        bytes.substr(bytes.size() - kMagic.size()) != kMagic) {
      throw DataError(file_ + ": truncated MCAP file: it does not end with the MCAP magic " +
                      "(the recording was cut off before its footer)");
    }
    struct Record {
      std::uint8_t op;
      std::string_view body;
      std::size_t pos;
    };
    std::vector<Record> records;
    const std::size_t end = bytes.size() - kMagic.size();
    for (std::size_t pos = kMagic.size();;) {
      if (end - pos < 9) {
        throw DataError(file_ + ": corrupt MCAP file: a record at " + at_byte(pos) +
                        " runs into the closing magic");
      }
      const auto op = static_cast<std::uint8_t>(bytes[pos]);
      const auto length = Fields(bytes.substr(pos + 1, 8), file_).integer<std::uint64_t>();
      if (length > end - pos - 9) {
        throw DataError(file_ + ": corrupt MCAP file: the record at " + at_byte(pos) + " needs " +
                        std::to_string(length) + " bytes, " + std::to_string(end - pos - 9) +
                        " remain before the closing magic");
      }
      const std::string_view body = bytes.substr(pos + 9, length);
      if (records.empty() && op != kHeader) {
        throw DataError(file_ + ": corrupt MCAP file: its first record is not a Header");
      }
      if (op == kDataEnd) {
        const auto crc = Fields(body, file_ + ": the Data End record").integer<std::uint32_t>();
        if (crc != 0 && crc != crc32_of(bytes.substr(0, pos))) {
          throw DataError(file_ + ": corrupt MCAP file: the data section's CRC-32 does not match");
        }
      }
      records.push_back({op, body, pos});
      pos += 9 + length;
      if (op == kFooter) {
        if (pos != end) {
          throw DataError(file_ + ": corrupt MCAP file: " + std::to_string(end - pos) +
                          " bytes between the footer and the closing magic");
        }
        break;
      }
    }
    for (const Record& r : records) {
      if (r.op == kDataEnd) break;  // the summary section repeats what the data section holds
      const std::string what = file_ + ": the record at " + at_byte(r.pos);
      if (r.op == kChunk) {
        chunk(r.body, what);
      } else {
        record(r.op, r.body, what);
      }
    }
  }

  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  std::vector<Message>& messages() { return messages_; }

 private:
  // A Schema, Channel or Message record; others are skipped.
  void record(std::uint8_t op, std::string_view body, const std::string& what) {
    Fields f(body, what);
    if (op == kSchema) {
      const auto id = f.integer<std::uint16_t>();
      schemas_.emplace(id, std::string(f.prefixed()));
    } else if (op == kChannel) {
      const auto id = f.integer<std::uint16_t>();
      const auto schema_id = f.integer<std::uint16_t>();
      Channel c;
      c.topic = std::string(f.prefixed());
      c.message_encoding = std::string(f.prefixed());
      if (schema_id != 0) {
        const auto schema = schemas_.find(schema_id);
        if (schema == schemas_.end()) {
          throw DataError(what + ": channel " + c.topic + " names schema " +
                          std::to_string(schema_id) + ", which no earlier record defines");
        }
        c.schema = schema->second;
      }
      channels_.emplace(id, std::move(c));
    } else if (op == kMessage) {
      const auto channel_id = f.integer<std::uint16_t>();
      f.integer<std::uint32_t>();  // sequence
      const auto log_time = f.integer<std::uint64_t>();
      f.integer<std::uint64_t>();  // publish time
      const auto channel = channels_.find(channel_id);
      if (channel == channels_.end()) {
        throw DataError(what + ": a message on channel " + std::to_string(channel_id) +
                        ", which no earlier record defines");
      }
      // Every image topic's, so that an empty topic can be resolved after the last channel.
      if (channel->second.topic == topic_ || is_image(channel->second)) {
        messages_.push_back({channel_id, log_time, std::string(f.rest())});
      }
    }
  }

  void chunk(std::string_view body, const std::string& what) {
    Fields f(body, what + " (a chunk)");
    f.integer<std::uint64_t>();  // message start time
    f.integer<std::uint64_t>();  // message end time
    const auto size = f.integer<std::uint64_t>();
    const auto crc = f.integer<std::uint32_t>();
    const std::string compression(f.prefixed());
    const std::string_view records = f.take(f.integer<std::uint64_t>());
    if (size > kMaxChunkBytes) {
      throw DataError(what + ": a chunk of " + std::to_string(size) + " bytes uncompressed, " +
                      "more than the " + std::to_string(kMaxChunkBytes) + " read");
    }
    std::string inflated;
    if (compression == "zstd") {
      inflated = decompress_zstd(records, size, what);
    } else if (compression == "lz4") {
      inflated = decompress_lz4(records, size, what);
    } else if (compression.empty()) {
      if (records.size() != size) {
        throw DataError(what + ": corrupt chunk: " + std::to_string(records.size()) +
                        " uncompressed bytes, it declares " + std::to_string(size));
      }
      inflated = std::string(records);
    } else {
      throw DataError(what + ": a chunk compressed with '" + compression +
                      "', which is not read (zstd, lz4, none)");
    }
    if (crc != 0 && crc != crc32_of(inflated)) {
      throw DataError(what + ": corrupt chunk: its CRC-32 does not match");
    }
    std::size_t pos = 0;
    while (pos < inflated.size()) {
      const std::string where = what + ", chunk offset " + std::to_string(pos);
      Fields head(std::string_view(inflated).substr(pos), where);
      const auto op = head.integer<std::uint8_t>();
      const std::string_view inner = head.take(head.integer<std::uint64_t>());
      record(op, inner, where);
      pos += head.position();
    }
  }

  std::string file_;
  std::string topic_;
  std::map<std::uint16_t, std::string> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::vector<Message> messages_;
};

// A sensor_msgs/msg/Image or CompressedImage message as 8-bit BGR (an empty Mat with
// kStampsOnly), and its header's stamp (the log time when that is zero).
cv::Mat decode_message(const Channel& channel, const Message& m, const std::string& what,
                       ImageMessages images, std::int64_t& stamp) {
  if (!is_image(channel)) {
    throw DataError(what + ": message type " +
                    (channel.schema.empty() ? std::string("(no schema)") : channel.schema) +
                    " is not an image (" + kImageSchema + ", " + kCompressedSchema + ")");
  }
  if (channel.message_encoding != "cdr") {
    throw DataError(what + ": message encoding '" + channel.message_encoding +
                    "' is not read (cdr, as ROS 2 records)");
  }
  Fields f(m.data, what);
  f.begin_cdr();
  const auto sec = f.integer<std::int32_t>();
  const auto nanosec = f.integer<std::uint32_t>();
  f.cdr_string();  // frame_id
  stamp = sec == 0 && nanosec == 0 ? static_cast<std::int64_t>(m.log_time)
                                   : std::int64_t{sec} * 1'000'000'000 + nanosec;
  if (images == ImageMessages::kStampsOnly) return {};
  if (channel.schema == kCompressedSchema) {
    const std::string format = f.cdr_string();
    return compressed_image_to_bgr(f.prefixed(), format, what);
  }
  RawImageMessage image;
  image.height = f.integer<std::uint32_t>();
  image.width = f.integer<std::uint32_t>();
  image.encoding = f.cdr_string();
  f.integer<std::uint8_t>();  // is_bigendian: no 8-bit encoding depends on it
  image.step = f.integer<std::uint32_t>();
  const std::string_view data = f.prefixed();
  image.data = reinterpret_cast<const std::uint8_t*>(data.data());
  image.size = data.size();
  return raw_image_to_bgr(image, what);
}

}  // namespace

bool is_mcap(const fs::path& path) {
  return path.extension() == ".mcap";
}

RecordedFrames parse_mcap(std::string_view bytes, const std::string& file, const std::string& topic,
                          ImageMessages images) {
  Reader reader(file, topic);
  reader.read(bytes);
  std::vector<std::string> image_topics;
  for (const auto& [id, c] : reader.channels()) {
    if (is_image(c) &&
        std::find(image_topics.begin(), image_topics.end(), c.topic) == image_topics.end()) {
      image_topics.push_back(c.topic);
    }
  }
  RecordedFrames out;
  out.topic = choose_image_topic(image_topics, topic, file);
  std::vector<Message> messages;
  for (Message& m : reader.messages()) {
    if (reader.channels().at(m.channel).topic == out.topic) messages.push_back(std::move(m));
  }
  if (messages.empty()) throw_no_messages(image_topics, out.topic, file);
  std::stable_sort(messages.begin(), messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
  for (const Message& m : messages) {
    const std::string what = message_name(file, out.topic, out.stamps_ns.size());
    std::int64_t stamp = 0;
    cv::Mat frame = decode_message(reader.channels().at(m.channel), m, what, images, stamp);
    add_frame(out, std::move(frame), stamp, what);
  }
  return out;
}

RecordedFrames read_mcap(const fs::path& path, const std::string& topic, ImageMessages images) {
  if (!fs::exists(path)) throw DataError(path.string() + ": MCAP file not found");
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) throw DataError(path.string() + ": cannot read the MCAP file");
  return parse_mcap(bytes, path.string(), topic, images);
}

}  // namespace wmfc
