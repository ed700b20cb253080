// The gauge reader on drawn gauges whose needle angle is known, on the refusals, and on the
// shipped real photographs.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "reading/dial.h"
#include "reading/reader.h"

namespace wmfc::reading {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct DrawnGauge {
  cv::Size size{320, 240};
  cv::Point2d centre{160, 120};
  double radius = 90;      // outer bezel
  double needle_deg = 30;  // image convention
  cv::Scalar face{245, 245, 245};
  cv::Scalar needle{20, 20, 22};
  double needle_width = 4;  // pixels
  double tail = 0.2;        // tail length, fraction of the needle
  double drag_deg = -1;     // a thin red drag pointer at this angle (< 0: none)
  double noise = 2.0;       // sensor noise, grey levels
};

cv::Point to_px(const cv::Point2d& p) {
  return {cvRound(p.x * 16), cvRound(p.y * 16)};
}

// A gauge like the simulator's: bezel, face, 270° of ticks and numerals, a tapered needle.
cv::Mat draw(const DrawnGauge& g, std::uint32_t seed = 1) {
  cv::Mat img(g.size, CV_8UC3, cv::Scalar(70, 80, 90));
  const cv::Point2d c = g.centre;
  const double r = g.radius, rf = 0.9 * r;
  auto dir = [](double deg) { return cv::Point2d(std::cos(deg * kDeg), std::sin(deg * kDeg)); };
  cv::circle(img, to_px(c), cvRound(r * 16), cv::Scalar(190, 190, 190), cv::FILLED, cv::LINE_AA, 4);
  cv::circle(img, to_px(c), cvRound(rf * 16), g.face, cv::FILLED, cv::LINE_AA, 4);
  for (int i = 0; i <= 50; ++i) {
    const double a = 135 + 270.0 * i / 50;
    const double len = i % 5 == 0 ? 0.15 : 0.07;
    cv::line(img, to_px(c + 0.9 * rf * dir(a)), to_px(c + (0.9 - len) * rf * dir(a)),
             cv::Scalar(25, 25, 25), i % 5 == 0 ? 2 : 1, cv::LINE_AA, 4);
    if (i % 10 == 0) {
      const cv::Point2d at = c + 0.62 * rf * dir(a) - cv::Point2d(6, -4);
      cv::putText(img, std::to_string(i / 5), cv::Point(cvRound(at.x), cvRound(at.y)),
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(25, 25, 25), 1, cv::LINE_AA);
    }
  }
  cv::putText(img, "bar", cv::Point(cvRound(c.x - 10), cvRound(c.y + 0.35 * rf)),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(25, 25, 25), 1, cv::LINE_AA);
  if (g.drag_deg >= 0) {
    cv::line(img, to_px(c), to_px(c + 0.8 * rf * dir(g.drag_deg)), cv::Scalar(40, 40, 200), 1,
             cv::LINE_AA, 4);
  }
  const double len = 0.85 * rf;
  const cv::Point2d d = dir(g.needle_deg), n(-d.y, d.x);
  const double w = 0.5 * g.needle_width;
  std::vector<cv::Point> poly = {
      to_px(c - g.tail * len * d + w * n), to_px(c + len * d + 0.15 * w * n),
      to_px(c + len * d - 0.15 * w * n), to_px(c - g.tail * len * d - w * n)};
  cv::fillConvexPoly(img, poly, g.needle, cv::LINE_AA, 4);
  cv::circle(img, to_px(c), cvRound(0.06 * rf * 16), g.needle, cv::FILLED, cv::LINE_AA, 4);
  if (g.noise > 0) {
    cv::Mat noise(img.size(), CV_16SC3);
    cv::theRNG().state = seed;
    cv::randn(noise, 0, g.noise);
    cv::Mat wide;
    img.convertTo(wide, CV_16SC3);
    wide += noise;
    wide.convertTo(img, CV_8UC3);
  }
  return img;
}

Ellipse circle_of(const DrawnGauge& g) {
  Ellipse e;
  e.center = g.centre;
  e.rx = e.ry = g.radius;
  return e;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

TEST(Reader, ReadsDrawnNeedlesAllRoundTheDial) {
  std::vector<double> errors;
  for (int k = 0; k < 72; ++k) {
    DrawnGauge g;
    g.needle_deg = 5.0 * k + 1.3;
    const GaugeReading r = read_gauge(draw(g, static_cast<std::uint32_t>(k + 1)), circle_of(g));
    ASSERT_TRUE(r.readable) << g.needle_deg << ": " << to_string(r.refusal);
    EXPECT_EQ(r.refusal, Refusal::kNone);
    EXPECT_GT(r.confidence, 0.5) << g.needle_deg;
    errors.push_back(angle_difference_deg(r.angle_deg, std::fmod(g.needle_deg, 360.0)));
  }
  EXPECT_LT(*std::max_element(errors.begin(), errors.end()), 1.0);
  EXPECT_LT(median(errors), 0.4);
}

TEST(Reader, ReadsBrightNeedlesOnDarkFacesAndRedNeedles) {
  DrawnGauge g;
  g.face = cv::Scalar(28, 28, 30);
  g.needle = cv::Scalar(235, 235, 235);
  g.needle_deg = 200;
  GaugeReading r = read_gauge(draw(g), circle_of(g));
  ASSERT_TRUE(r.readable);
  EXPECT_LT(angle_difference_deg(r.angle_deg, 200), 1.0);
  g = DrawnGauge{};
  g.needle = cv::Scalar(40, 40, 200);
  g.needle_deg = 77;
  r = read_gauge(draw(g), circle_of(g));
  ASSERT_TRUE(r.readable);
  EXPECT_LT(angle_difference_deg(r.angle_deg, 77), 1.0);
}

TEST(Reader, IgnoresAThinDragPointer) {
  DrawnGauge g;
  g.needle_deg = 250;
  g.drag_deg = 330;
  const GaugeReading r = read_gauge(draw(g), circle_of(g));
  ASSERT_TRUE(r.readable);
  EXPECT_LT(angle_difference_deg(r.angle_deg, 250), 1.0);
}

TEST(Reader, TakesTheLongerEndOfADoubleEndedNeedle) {
  // A heavy tail 55 % as long as the pointer, wider than it: the pointer is the end that
  // reaches the scale.
  for (double deg : {10.0, 100.0, 190.0, 300.0}) {
    DrawnGauge g;
    g.needle_deg = deg;
    g.tail = 0.55;
    g.needle_width = 7;
    const GaugeReading r = read_gauge(draw(g), circle_of(g));
    ASSERT_TRUE(r.readable) << deg;
    EXPECT_LT(angle_difference_deg(r.angle_deg, deg), 1.5) << deg;
  }
}

TEST(Reader, MeasuresAnglesInTheRectifiedDialOfAnObliqueView) {
  // The drawn gauge squashed to cos 30° along an axis at 20°: the reader, given the squashed
  // outline, reports the direction of the squashed needle in the outline's rectified frame.
  DrawnGauge g;
  g.size = {360, 300};
  g.centre = {180, 150};
  g.needle_deg = 65;
  const cv::Mat flat = draw(g);
  Ellipse e;
  e.center = g.centre;
  e.rx = g.radius * std::cos(30 * kDeg);
  e.ry = g.radius;
  e.angle = 20 * kDeg;
  const cv::Matx22d a = e.circle_to_outline() * (1.0 / g.radius);
  const cv::Matx23d warp(a(0, 0), a(0, 1), g.centre.x - a(0, 0) * g.centre.x - a(0, 1) * g.centre.y,
                         a(1, 0), a(1, 1),
                         g.centre.y - a(1, 0) * g.centre.x - a(1, 1) * g.centre.y);
  cv::Mat oblique;
  cv::warpAffine(flat, oblique, cv::Mat(warp), flat.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const cv::Point2d tip = g.centre + 50.0 * cv::Point2d(std::cos(65 * kDeg), std::sin(65 * kDeg));
  const cv::Vec2d t = a * cv::Vec2d(tip.x - g.centre.x, tip.y - g.centre.y);
  const double truth = rectified_angle_deg(e, g.centre, g.centre + cv::Point2d(t[0], t[1]));
  EXPECT_NEAR(truth, 65, 1e-9);  // the symmetric rectification undoes the squash exactly
  const GaugeReading r = read_gauge(oblique, e);
  ASSERT_TRUE(r.readable) << to_string(r.refusal);
  EXPECT_NEAR(r.view_angle_deg, 30, 1e-6);
  EXPECT_LT(angle_difference_deg(r.angle_deg, truth), 1.5);
}

TEST(Reader, RefusesWhatCannotBeRead) {
  DrawnGauge g;
  // No needle: a face with ticks only.
  DrawnGauge blank = g;
  blank.needle = blank.face;
  GaugeReading r = read_gauge(draw(blank), circle_of(blank));
  EXPECT_FALSE(r.readable);
  EXPECT_EQ(r.refusal, Refusal::kNoNeedle);
  EXPECT_STREQ(to_string(r.refusal), "no needle found");
  // The dial runs off the frame: both ends of the scale must be visible.
  DrawnGauge cut = g;
  cut.centre = {60, 120};
  r = read_gauge(draw(cut), circle_of(cut));
  EXPECT_EQ(r.refusal, Refusal::kDialCut);
  EXPECT_FALSE(r.readable);
  // Too small, too oblique.
  DrawnGauge tiny = g;
  tiny.radius = 12;
  r = read_gauge(draw(tiny), circle_of(tiny));
  EXPECT_EQ(r.refusal, Refusal::kDialTooSmall);
  Ellipse oblique = circle_of(g);
  oblique.rx = g.radius * std::cos(50 * kDeg);
  r = read_gauge(draw(g), oblique);
  EXPECT_EQ(r.refusal, Refusal::kTooOblique);
  EXPECT_NEAR(r.view_angle_deg, 50, 1e-6);
  ReaderOptions lenient;
  lenient.max_view_angle_deg = 60;
  EXPECT_NE(read_gauge(draw(g), oblique, lenient).refusal, Refusal::kTooOblique);
  // No dial at all, none given.
  const cv::Mat wall(240, 320, CV_8UC3, cv::Scalar(60, 70, 80));
  r = read_gauge(wall, std::nullopt);
  EXPECT_EQ(r.refusal, Refusal::kNoDial);
  // A needle hardly darker than the face (5 grey levels, under min_contrast): refused, not read.
  DrawnGauge faint = g;
  faint.needle = cv::Scalar(240, 240, 240);
  faint.noise = 1;
  r = read_gauge(draw(faint), circle_of(faint));
  EXPECT_EQ(r.refusal, Refusal::kNoNeedle);
  EXPECT_FALSE(r.readable);
}

TEST(Reader, ValueFollowsTheScaleAndRefusesTheDeadZone) {
  const GaugeScale scale{135, 270, 0, 10};
  DrawnGauge g;
  g.needle_deg = 135 + 270 * 0.37;
  GaugeReading r = read_gauge(draw(g), circle_of(g), {}, scale);
  ASSERT_TRUE(r.readable);
  ASSERT_TRUE(r.value.has_value());
  EXPECT_NEAR(*r.value, 3.7, 0.05);
  g.needle_deg = 90;  // straight down: in the dead zone of a 270° scale starting at 135°
  r = read_gauge(draw(g), circle_of(g), {}, scale);
  EXPECT_FALSE(r.readable);
  EXPECT_EQ(r.refusal, Refusal::kOffScale);
  EXPECT_FALSE(r.value.has_value());
  r = read_gauge(draw(g), circle_of(g));  // no scale: the angle alone
  EXPECT_TRUE(r.readable);
  EXPECT_FALSE(r.value.has_value());
}

// Without an outline the reader finds the dial, and how much of its rim shows: the share of the
// outline where the bezel's edge shows, all round on a clean dial; a sector in the background's
// grey over the dial's top right quarter hides about a quarter of it. A reading with a given
// outline does not measure it.
TEST(Reader, FindsTheDialItselfWhenNoOutlineIsGivenAndHowMuchOfItsRimShows) {
  DrawnGauge g;
  g.size = {640, 480};
  g.centre = {380, 210};
  g.radius = 110;
  g.needle_deg = 150;
  const cv::Mat img = draw(g);
  const auto dial = find_dial(img);
  ASSERT_TRUE(dial.has_value());
  EXPECT_NEAR(dial->center.x, 380, 4);
  EXPECT_NEAR(dial->center.y, 210, 4);
  EXPECT_NEAR(dial->major(), 110, 6);
  const GaugeReading r = read_gauge(img, std::nullopt);
  ASSERT_TRUE(r.readable) << to_string(r.refusal);
  EXPECT_LT(angle_difference_deg(r.angle_deg, 150), 1.5);

  const auto found = locate_dial(img);
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->outline.center, dial->center);
  EXPECT_EQ(found->outline.rx, dial->rx);
  EXPECT_GE(found->rim_support, 0.95);
  ASSERT_TRUE(r.rim_support.has_value());
  EXPECT_DOUBLE_EQ(*r.rim_support, found->rim_support);

  // The rim from −90° to 0° (image convention), under a sector from inside the face to beyond
  // the bezel.
  cv::Mat covered = img.clone();
  std::vector<cv::Point> sector = {cv::Point(380, 210)};
  for (double a = -90; a <= 0; a += 2) {
    sector.emplace_back(cvRound(380 + 200 * std::cos(a * kDeg)),
                        cvRound(210 + 200 * std::sin(a * kDeg)));
  }
  cv::fillPoly(covered, std::vector<std::vector<cv::Point>>{sector}, cv::Scalar(70, 80, 90));
  const auto occluded = locate_dial(covered);
  ASSERT_TRUE(occluded.has_value());
  EXPECT_NEAR(occluded->rim_support, found->rim_support - 0.25, 0.06);
  EXPECT_FALSE(read_gauge(covered, circle_of(g)).rim_support.has_value());
}

// find_dial's outline of a shipped photo, to the 0.1 px and 0.1° `wmfc read` prints (golden
// values of the detector before the rim support was measured beside it: the outline, and so
// every reading without one, must not move).
TEST(Reader, FindsTheSameOutlineOfAShippedPhoto) {
  const cv::Mat photo =
      cv::imread(std::string(WMFC_SOURCE_DIR) + "/experiments/assets/real-gauges/IMG_0745.jpg",
                 cv::IMREAD_COLOR);
  ASSERT_FALSE(photo.empty());
  const auto found = locate_dial(photo);
  ASSERT_TRUE(found.has_value());
  EXPECT_NEAR(found->outline.center.x, 579.3, 0.05);
  EXPECT_NEAR(found->outline.center.y, 396.0, 0.05);
  EXPECT_NEAR(found->outline.rx, 163.4, 0.05);
  EXPECT_NEAR(found->outline.ry, 172.8, 0.05);
  EXPECT_NEAR(found->outline.angle / kDeg, 78.1, 0.05);
  EXPECT_DOUBLE_EQ(found->rim_support, 1.0);  // nothing covers this dial's bezel
}

TEST(Reader, AngleHelpers) {
  EXPECT_DOUBLE_EQ(angle_difference_deg(350, 10), 20);
  EXPECT_DOUBLE_EQ(angle_difference_deg(10, 350), 20);
  EXPECT_DOUBLE_EQ(angle_difference_deg(0, 180), 180);
  Ellipse e;
  e.rx = e.ry = 10;
  EXPECT_NEAR(rectified_angle_deg(e, {0, 0}, {0, 5}), 90, 1e-12);
  EXPECT_NEAR(rectified_angle_deg(e, {0, 0}, {-5, -5}), 225, 1e-12);
}

// Every shipped photo (experiments/assets/real-gauges, MIT-0) shows its needle; needles.csv
// gives the pointer's angle in each photo's rectified dial, checked by eye on the sheet of
// `wmfc synth check-dials --sheet`, to a few degrees.
TEST(Reader, ReadsEveryShippedPhoto) {
  namespace fs = std::filesystem;
  const fs::path folder = fs::path(WMFC_SOURCE_DIR) / "experiments/assets/real-gauges";
  std::map<std::string, Ellipse> dials;
  std::ifstream csv(folder / "dials.csv");
  for (std::string line; std::getline(csv, line);) {
    if (line.empty() || line[0] == '#' || line.rfind("file", 0) == 0) continue;
    std::stringstream in(line);
    std::string file, field;
    std::getline(in, file, ',');
    std::vector<double> v;
    while (std::getline(in, field, ','))
      v.push_back(std::stod(field));
    Ellipse e;
    e.center = {v[0], v[1]};
    e.rx = v[2];
    e.ry = v.size() == 5 ? v[3] : v[2];
    e.angle = v.size() == 5 ? v[4] * kDeg : 0;
    dials[file] = e;
  }
  std::ifstream needles(folder / "needles.csv");
  ASSERT_TRUE(needles) << "needles.csv";
  int checked = 0;
  for (std::string line; std::getline(needles, line);) {
    if (line.empty() || line[0] == '#' || line.rfind("file", 0) == 0) continue;
    const std::string file = line.substr(0, line.find(','));
    const double expected = std::stod(line.substr(line.find(',') + 1));
    ASSERT_TRUE(dials.count(file)) << file;
    const cv::Mat photo = cv::imread((folder / file).string(), cv::IMREAD_COLOR);
    const GaugeReading r = read_gauge(photo, dials[file]);
    EXPECT_TRUE(r.readable) << file << ": " << to_string(r.refusal);
    EXPECT_LT(angle_difference_deg(r.angle_deg, expected), 5.0) << file << " read " << r.angle_deg;
    ++checked;
  }
  EXPECT_EQ(checked, static_cast<int>(dials.size()));
}

}  // namespace
}  // namespace wmfc::reading
