// The photo-outline CSV of photo-backed scenes (simulator/photos.h): one ellipse or
// circle per photo, checked against the decoded photo. The scratch folder holds two small real
// photos of a drawn dial, gauge.png (160x120) and tall.jpg (90x140).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstddef>
#include <cstdint>
#include <tuple>

#include "simulator/photos.h"
#include "fuzz/fuzz_util.h"

WMFC_FUZZ_TARGET(fuzz_photo_csv) {
  using namespace wmfc;
  fuzz::silence_logs();
  const auto dir = fuzz::scratch_dir();
  static const bool photos = [&] {
    std::filesystem::create_directories(dir / "photos");
    const std::tuple<const char*, int, int> files[] = {{"gauge.png", 160, 120},
                                                       {"tall.jpg", 90, 140}};
    for (const auto& [name, w, h] : files) {
      cv::Mat img(h, w, CV_8UC3, cv::Scalar(200, 200, 200));
      const cv::Point c(w / 2, h / 2);
      const int r = std::min(w, h) / 3;
      cv::circle(img, c, r, cv::Scalar(30, 30, 30), 2);
      cv::line(img, c, c + cv::Point(r * 3 / 4, -r / 2), cv::Scalar(0, 0, 200), 2);
      cv::imwrite((dir / "photos" / name).string(), img);
    }
    return true;
  }();
  (void)photos;
  const auto csv = fuzz::write_file(dir / "circles.csv",
                                    std::string_view(reinterpret_cast<const char*>(data), size));
  WMFC_FUZZ_EXPECTED_ERRORS({
    const synth::PhotoLibrary library = synth::load_photo_library(dir / "photos", csv);
    for (const auto& p : library.photos) {
      fuzz::require(p.size.width > 0 && p.size.height > 0, "a photo without a size");
    }
    (void)synth::photo_csv(library.photos);
  });
  return 0;
}
