// Whole-image checks before decoding (core/image.h): every cut of a JPEG (baseline and
// progressive) and of a PNG is refused with the exact reason, a flipped PNG byte fails its
// CRC-32, and frames too small to hold a dial are refused by size.
#include "core/image.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

#include "core/errors.h"
#include "tests/core/test_util.h"

using wmfc::test::error_of;
using wmfc::test::TempDir;

namespace {

// A seeded noisy 96x48 frame: its JPEG has a few kilobytes of entropy-coded data.
cv::Mat noisy_frame(int width = 96, int height = 48) {
  cv::Mat f(height, width, CV_8UC3);
  cv::RNG(7).fill(f, cv::RNG::UNIFORM, 0, 255);
  return f;
}

std::string encoded(const cv::Mat& frame, const std::string& ext,
                    const std::vector<int>& params = {}) {
  std::vector<uchar> bytes;
  EXPECT_TRUE(cv::imencode(ext, frame, bytes, params));
  return std::string(bytes.begin(), bytes.end());
}

// The byte offset just after the first SOS segment's header: where the image data begins.
std::size_t scan_data_start(const std::string& jpeg) {
  const std::size_t sos = jpeg.find("\xFF\xDA");
  const std::size_t length =
      static_cast<unsigned char>(jpeg[sos + 2]) << 8 | static_cast<unsigned char>(jpeg[sos + 3]);
  return sos + 2 + length;
}

TEST(Image, WholeJpegAndPngPassAndDecodeAsOpenCvDoes) {
  const cv::Mat frame = noisy_frame();
  for (const std::string& bytes :
       {encoded(frame, ".jpg"), encoded(frame, ".jpg", {cv::IMWRITE_JPEG_PROGRESSIVE, 1}),
        encoded(frame, ".png")}) {
    EXPECT_EQ(wmfc::image_damage(bytes), std::nullopt);
    const cv::Mat decoded = wmfc::decode_image(bytes, "frame");
    const cv::Mat reference =
        cv::imdecode(std::vector<uchar>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
    ASSERT_EQ(decoded.size(), cv::Size(96, 48));
    EXPECT_EQ(cv::norm(decoded, reference, cv::NORM_INF), 0.0);
  }
  // Bytes after the end-of-image marker (camera padding) are not part of the image.
  EXPECT_EQ(wmfc::image_damage(encoded(frame, ".jpg") + std::string(64, '\0')), std::nullopt);
}

TEST(Image, EveryCutOfAJpegIsRefused) {
  for (const std::string& jpeg : {encoded(noisy_frame(), ".jpg"),
                                  encoded(noisy_frame(), ".jpg",
                                          {cv::IMWRITE_JPEG_PROGRESSIVE, 1})}) {
    ASSERT_GT(jpeg.size(), 2000u);
    for (std::size_t cut = 2; cut < jpeg.size(); ++cut) {
      const auto damage = wmfc::image_damage(std::string_view(jpeg).substr(0, cut));
      ASSERT_TRUE(damage.has_value()) << "cut at " << cut << " of " << jpeg.size();
      EXPECT_EQ(damage->rfind("torn JPEG: the data ends ", 0), 0u) << *damage;
    }
  }
  const std::string jpeg = encoded(noisy_frame(), ".jpg");
  const std::size_t data = scan_data_start(jpeg);
  EXPECT_EQ(wmfc::image_damage(jpeg.substr(0, data - 5)),
            "torn JPEG: the data ends inside a segment, before its image data (" +
                std::to_string(data - 5) + " bytes; the file was cut off)");
  EXPECT_EQ(wmfc::image_damage(jpeg.substr(0, data + 500)),
            "torn JPEG: the data ends inside the image data, before the end-of-image marker (" +
                std::to_string(data + 500) + " bytes; the file was cut off)");
  EXPECT_EQ(error_of([&] { wmfc::decode_image(jpeg.substr(0, data + 500), "part 1"); }),
            "part 1: torn JPEG: the data ends inside the image data, before the end-of-image "
            "marker (" + std::to_string(data + 500) + " bytes; the file was cut off)");
}

TEST(Image, EveryCutOfAPngAndAFlippedByteAreRefused) {
  const std::string png = encoded(noisy_frame(), ".png");
  for (std::size_t cut = 8; cut < png.size(); ++cut) {
    const auto damage = wmfc::image_damage(std::string_view(png).substr(0, cut));
    ASSERT_TRUE(damage.has_value()) << "cut at " << cut << " of " << png.size();
    EXPECT_EQ(damage->rfind("torn PNG: the data ends ", 0), 0u) << *damage;
  }
  EXPECT_EQ(wmfc::image_damage(png.substr(0, 500)),
            "torn PNG: the data ends inside its 'IDAT' chunk, before the IEND chunk (500 bytes; "
            "the file was cut off)");
  // One bit flipped inside the image data: the cut-free file fails the IDAT chunk's CRC-32.
  std::string flipped = png;
  const std::size_t idat = png.find("IDAT");
  flipped[idat + 100] = static_cast<char>(flipped[idat + 100] ^ 0x10);
  EXPECT_EQ(wmfc::image_damage(flipped), "corrupt PNG: chunk 'IDAT' at byte " +
                                             std::to_string(idat - 4) +
                                             " fails its CRC-32 check");
}

TEST(Image, OtherBytesAreNotAnImage) {
  EXPECT_EQ(wmfc::image_damage("not a png\n"), "not a JPEG or PNG image");
  EXPECT_EQ(wmfc::image_damage(""), "empty (0 bytes), not a JPEG or PNG image");
  EXPECT_EQ(wmfc::image_damage(encoded(noisy_frame(), ".bmp")), "not a JPEG or PNG image");
  EXPECT_EQ(wmfc::image_damage("\xFF\xD8\xFF\xD9"),
            "corrupt JPEG: end-of-image marker before any image data");
}

TEST(Image, FramesTooSmallForADialAreRefused) {
  const std::string one = encoded(cv::Mat(1, 1, CV_8UC3, cv::Scalar(9, 9, 9)), ".png");
  EXPECT_EQ(error_of([&] { wmfc::decode_image(one, "a.png"); }),
            "a.png is 1x1: a frame smaller than 16x16 pixels cannot show a gauge's dial");
  EXPECT_EQ(error_of([&] { wmfc::decode_image(encoded(noisy_frame(64, 15), ".png"), "b"); }),
            "b is 64x15: a frame smaller than 16x16 pixels cannot show a gauge's dial");
  EXPECT_EQ(wmfc::decode_image(encoded(noisy_frame(16, 16), ".png"), "c").size(),
            cv::Size(16, 16));
}

TEST(Image, ReadImageNamesTheFile) {
  TempDir dir;
  const std::string jpeg = encoded(noisy_frame(), ".jpg");
  const auto whole = dir.write("whole.jpg", jpeg);
  EXPECT_EQ(wmfc::read_image(whole).size(), cv::Size(96, 48));
  const auto cut = dir.write("cut.jpg", jpeg.substr(0, jpeg.size() - 100));
  EXPECT_EQ(error_of([&] { wmfc::read_image(cut, cut.string() + ": frame 2"); }),
            cut.string() +
                ": frame 2: torn JPEG: the data ends inside the image data, before the "
                "end-of-image marker (" + std::to_string(jpeg.size() - 100) +
                " bytes; the file was cut off)");
  EXPECT_EQ(error_of([&] { wmfc::read_image(dir.path / "missing.png"); }),
            (dir.path / "missing.png").string() + ": cannot open");
}

}  // namespace
