// ROS 2 bags in MCAP (core/mcap.h) as `wmfc read`, `monitor` and a manifest entry read them:
// the records, the zstd and lz4 chunks, the CDR image messages and the frames decoded from them.
//
// Input: "<topic>\n" then the bytes of the file (an empty topic: the file's only image topic).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/image.h"
#include "core/mcap.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_mcap) {
  using namespace wmfc;
  fuzz::silence_logs();
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t eol = input.find('\n');
  if (eol == std::string_view::npos || eol > 256) return 0;
  const std::string topic(input.substr(0, eol));
  WMFC_FUZZ_EXPECTED_ERRORS({
    const RecordedFrames read = parse_mcap(input.substr(eol + 1), "fuzz.mcap", topic);
    fuzz::require(!read.frames.empty(), "a topic read without a frame");
    fuzz::require(read.frames.size() == read.stamps_ns.size(), "a frame without its stamp");
    for (const cv::Mat& frame : read.frames) {
      fuzz::require(frame.type() == CV_8UC3, "a frame that is not 8-bit BGR");
      fuzz::require(frame.size() == read.frames.front().size(), "frames of changing size");
      fuzz::require(frame.cols >= kMinFrameSide && frame.rows >= kMinFrameSide,
                    "a frame too small to show a dial");
    }
  });
  return 0;
}
