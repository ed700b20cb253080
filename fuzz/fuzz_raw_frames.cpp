// The raw-frame stream `wmfc monitor --source - --raw-size WxH --raw-format F` reads on stdin
// (pipeline/frame_source.h): the --raw-size text, the pixel format and the frame bytes.
//
// Input: "<raw-size> <raw-format>\n" then the bytes of the stream, which the target puts on
// file descriptor 0 (a memfd) before reading it frame by frame to the end.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "pipeline/frame_source.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_raw_frames) {
  using namespace wmfc;
  fuzz::silence_logs();
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t eol = input.find('\n');
  if (eol == std::string_view::npos) return 0;
  const std::string_view head = input.substr(0, eol);
  const std::string_view stream = input.substr(eol + 1);
  const std::size_t space = head.find(' ');
  const std::string raw_size(head.substr(0, space));
  const std::string raw_format(space == std::string_view::npos ? "bgr24" : head.substr(space + 1));

  const int fd = ::memfd_create("wmfc-fuzz-stdin", 0);
  fuzz::require(fd >= 0, "memfd_create");
  fuzz::require(::write(fd, stream.data(), stream.size()) == static_cast<ssize_t>(stream.size()),
                "write to the memfd");
  ::lseek(fd, 0, SEEK_SET);
  ::dup2(fd, STDIN_FILENO);
  ::close(fd);

  WMFC_FUZZ_EXPECTED_ERRORS({
    wmfc::RawFrameFormat raw = wmfc::parse_raw_size(raw_size, "--raw-size");
    raw.pixel_format = raw_format;
    const auto source = wmfc::open_frame_source("-", raw);
    std::size_t frames = 0;
    while (const auto frame = source->next()) {
      fuzz::require(frame->cols == raw.width && frame->rows == raw.height,
                    "a frame of another size");
      fuzz::require(frame->type() == CV_8UC3, "a frame that is not 8-bit BGR");
      ++frames;
    }
    fuzz::require(
        frames * static_cast<std::size_t>(raw.width) * static_cast<std::size_t>(raw.height) <=
            stream.size(),
        "more frames than bytes");
  });
  return 0;
}
