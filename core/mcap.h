// ROS 2 bags in MCAP (.mcap) as video input (core/recording.h): the frames of one image topic,
// read by wmfc's own reader of the MCAP specification (https://mcap.dev/spec, magic "\x89MCAP0"):
// - records in file order: Header first, then Schema, Channel and Message records, directly or
//   inside Chunk records compressed with zstd, lz4 (the LZ4 frame format) or not at all, up to the
//   Footer and the closing magic; index, attachment, metadata and statistics records are skipped;
// - a chunk's uncompressed size and CRC-32 (when not zero) and the data section's CRC-32 (the
//   Data End record's, when not zero) are checked, so a damaged file is refused, never read as
//   another video;
// - messages of channels with message encoding "cdr" (ROS 2) and schema sensor_msgs/msg/Image or
//   sensor_msgs/msg/CompressedImage, deserialised from plain CDR, little- or big-endian;
// - frames in log-time order (the file's order among equal times), time stamps from the
//   messages' headers (their log times where a header's stamp is zero).
// The file is read into memory whole; chunks are decompressed one at a time.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "core/recording.h"

namespace wmfc {

// Whether `path` names an MCAP file (extension .mcap).
bool is_mcap(const std::filesystem::path& path);

// Every frame of `topic` in the MCAP file at `path`; an empty topic: the file's only image
// topic. DataError naming the file for a missing file, one that is not MCAP, truncated (it ends
// before its footer and closing magic) or corrupt (a record that overruns its parent, a CRC or
// size that does not match, a compression it cannot undo), a topic that is not in it (the error
// lists its image topics), an empty topic name when it has no or several image topics, a message
// type, message encoding or image encoding it cannot read, a torn compressed frame and frames of
// changing size.
RecordedFrames read_mcap(const std::filesystem::path& path, const std::string& topic = "",
                         ImageMessages images = ImageMessages::kDecode);

// read_mcap of a file's bytes; `file` names it in errors.
RecordedFrames parse_mcap(std::string_view bytes, const std::string& file,
                          const std::string& topic = "",
                          ImageMessages images = ImageMessages::kDecode);

}  // namespace wmfc
