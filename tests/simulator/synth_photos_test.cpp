// Photo-backed scenes: the dial CSV, its validation, and dial detection.
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>

#include "core/errors.h"
#include "simulator/photos.h"
#include "reading/dial.h"
#include "tests/simulator/temp_dir.h"

namespace wmfc::synth {
namespace {
namespace fs = std::filesystem;
using testing::TempDir;

cv::Mat gauge_photo(cv::Size size, cv::Point centre, int radius) {
  cv::Mat img(size, CV_8UC3, cv::Scalar(35, 35, 40));
  cv::RNG rng(3);
  cv::Mat noise(size, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 20);
  img += noise;
  cv::circle(img, centre, radius, cv::Scalar(190, 190, 190), cv::FILLED, cv::LINE_AA);
  cv::circle(img, centre, static_cast<int>(radius * 0.88), cv::Scalar(245, 245, 245), cv::FILLED,
             cv::LINE_AA);
  cv::line(img, centre, centre + cv::Point(radius / 2, -radius / 2), cv::Scalar(20, 20, 20), 4,
           cv::LINE_AA);
  return img;
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

std::string data_error(const fs::path& folder, const fs::path& csv) {
  try {
    load_photo_library(folder, csv);
  } catch (const DataError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SynthPhotos, LoadsCircleAndEllipseFormsWithViewAngle) {
  TempDir dir;
  cv::imwrite((dir.path / "a.png").string(), gauge_photo({400, 300}, {200, 150}, 80));
  cv::imwrite((dir.path / "b.jpg").string(), gauge_photo({300, 400}, {150, 220}, 60));
  write(dir.path / "circles.csv", "# my gauges\nfile,cx,cy,r\na.png,200,150,80\n");
  write(dir.path / "ellipses.csv", "file,cx,cy,rx,ry,angle_deg\nb.jpg,150,220,60,30,90\n");
  const PhotoLibrary a = load_photo_library(dir.path, dir.path / "circles.csv");
  ASSERT_EQ(a.photos.size(), 1u);
  EXPECT_EQ(a.photos[0].size, cv::Size(400, 300));
  EXPECT_DOUBLE_EQ(a.photos[0].dial.rx, 80);
  EXPECT_DOUBLE_EQ(a.photos[0].view_angle_deg, 0);
  const PhotoLibrary b = load_photo_library(dir.path, dir.path / "ellipses.csv");
  EXPECT_NEAR(b.photos[0].dial.angle, M_PI / 2, 1e-12);
  EXPECT_NEAR(b.photos[0].view_angle_deg, 60.0, 1e-9);  // acos(30 / 60)
  EXPECT_EQ(load_photo(b.photos[0]).size(), cv::Size(300, 400));
}

TEST(SynthPhotos, BadFolderOrCsvNamesTheFileAndTheProblem) {
  TempDir dir;
  cv::imwrite((dir.path / "a.png").string(), gauge_photo({400, 300}, {200, 150}, 80));
  const std::string d = dir.path.string();
  EXPECT_EQ(data_error(dir.path / "missing", dir.path / "x.csv"),
            d + "/missing: photo folder not found (synth.photos.folder)");
  EXPECT_EQ(
      data_error(dir.path, dir.path / "dials.csv"),
      d + ": photo folder has no dial CSV: " + d + "/dials.csv not found (synth.photos.circles)");
  write(dir.path / "c.csv", "file,cx,cy,r\nnope.png,10,10,5\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"),
            d + "/c.csv:2: photo not found: " + d + "/nope.png");
  write(dir.path / "c.csv", "file,cx,cy,r\na.png,350,150,80\n");
  EXPECT_EQ(
      data_error(dir.path, dir.path / "c.csv"),
      d + "/c.csv:2: a.png: dial circle (cx 350, cy 150, r 80) is not inside the 400x300 image");
  write(dir.path / "c.csv", "file,cx,cy,rx,ry,angle_deg\na.png,200,150,80,200,0\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"),
            d + "/c.csv:2: a.png: dial circle (cx 200, cy 150, rx 80, ry 200) is not inside the "
                "400x300 image");
  write(dir.path / "c.csv", "name,x,y\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"),
            d + "/c.csv:1: header must be 'file,cx,cy,r' or 'file,cx,cy,rx,ry,angle_deg', got "
                "'name,x,y'");
  write(dir.path / "c.csv", "file,cx,cy,r\na.png,abc,150,80\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"),
            d + "/c.csv:2: cx must be a number, got 'abc'");
  write(dir.path / "c.csv", "file,cx,cy,r\na.png,200,150\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"), d + "/c.csv:2: expected 4 fields, got 3");
  write(dir.path / "c.csv", "file,cx,cy,r\na.png,200,150,-4\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"), d + "/c.csv:2: r must be > 0, got -4");
  write(dir.path / "c.csv", "file,cx,cy,r\na.png,200,150,40\na.png,200,150,40\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"), d + "/c.csv:3: a.png is listed twice");
  write(dir.path / "c.csv", "# nothing yet\nfile,cx,cy,r\n");
  EXPECT_EQ(data_error(dir.path, dir.path / "c.csv"),
            d + "/c.csv: lists no photos (synth.photos.circles)");
}

TEST(SynthPhotos, FindDialFindsADrawnGauge) {
  const cv::Mat img = gauge_photo({640, 480}, {380, 210}, 110);
  const auto dial = reading::find_dial(img);
  ASSERT_TRUE(dial.has_value());
  EXPECT_NEAR(dial->center.x, 380, 4);
  EXPECT_NEAR(dial->center.y, 210, 4);
  EXPECT_NEAR(dial->major(), 110, 6);
  EXPECT_NEAR(std::min(dial->rx, dial->ry) / dial->major(), 1.0, 0.06);
  const cv::Mat blank(240, 320, CV_8UC3, cv::Scalar(30, 30, 30));
  EXPECT_FALSE(reading::find_dial(blank).has_value());
}

TEST(SynthPhotos, ShippedPhotosAreAnnotatedAndLicensed) {
  const fs::path folder = fs::path(WMFC_SOURCE_DIR) / "experiments/assets/real-gauges";
  const PhotoLibrary lib = load_photo_library(folder, folder / "dials.csv");
  EXPECT_EQ(lib.photos.size(), 53u);  // IMG_0754's dial runs off the photo and is left out
  for (const auto& p : lib.photos) {
    EXPECT_LE(std::max(p.size.width, p.size.height), 1024) << p.file;
    EXPECT_LT(p.view_angle_deg, 40) << p.file;
    EXPECT_GT(p.dial.major(), 50) << p.file;
  }
  EXPECT_TRUE(fs::exists(folder / "LICENSE"));
  EXPECT_TRUE(fs::exists(folder / "SOURCE.md"));
  // The CSV round-trips through photo_csv.
  const std::string csv = photo_csv(lib.photos);
  EXPECT_EQ(csv.rfind("file,cx,cy,rx,ry,angle_deg\n", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 54);
}

}  // namespace
}  // namespace wmfc::synth
