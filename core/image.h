// Still images that become frames (frame folders, `POST /classify` parts, `wmfc read` photos):
// only whole JPEG and PNG files are decoded. cv::imdecode decodes a JPEG cut anywhere after its
// headers into a partly grey image (libjpeg's "Premature end of JPEG file" is only a warning)
// and a cut PNG into a partial one, so the bytes are checked first (docs/reliability.md §5):
// - JPEG: the marker segments from SOI are walked through every scan's entropy-coded data to
//   the EOI marker; a file without EOI, or whose markers are broken, is refused;
// - PNG: every chunk from the signature to IEND is walked and its CRC-32 checked, IHDR first.
// Not detected: altered bytes inside a JPEG's entropy-coded data (libjpeg conceals them).
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace wmfc {

// Frames smaller than this on either side cannot show a gauge's dial (the gauge reader halves
// the frame and looks for a circle of a tenth of its short side) nor fill one 16x16 patch of
// the tokenizer.
constexpr int kMinFrameSide = 16;

// What is wrong with `bytes` as one whole JPEG or PNG image, or nothing when it is whole:
// "torn JPEG: the data ends inside the image data, before the end-of-image marker (500 bytes)".
std::optional<std::string> image_damage(std::string_view bytes);

// Decodes one whole JPEG or PNG to 8-bit BGR. DataError "<what>: <problem>" for bytes that are
// not a whole JPEG or PNG (image_damage), that OpenCV cannot decode, or whose frame is smaller
// than kMinFrameSide (check_frame_size).
cv::Mat decode_image(std::string_view bytes, const std::string& what);

// decode_image of a file's bytes; `what` names it in errors (empty: the path). DataError also
// when the file cannot be read.
cv::Mat read_image(const std::filesystem::path& path, const std::string& what = "");

// DataError "<what> is WxH: a frame smaller than 16x16 pixels cannot show a gauge's dial" for a
// frame with a side below kMinFrameSide.
void check_frame_size(const cv::Mat& frame, const std::string& what);

}  // namespace wmfc
