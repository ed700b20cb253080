#include "simulator/photos.h"

#include <spdlog/spdlog.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "reading/reader.h"

namespace wmfc::synth {
namespace fs = std::filesystem;

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, ',');)
    out.push_back(trim(field));
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

std::string format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// Half extents of the axis-aligned box around a rotated ellipse.
cv::Point2d half_extent(const Ellipse& e) {
  const double c = std::cos(e.angle), s = std::sin(e.angle);
  return {std::sqrt(e.rx * e.rx * c * c + e.ry * e.ry * s * s),
          std::sqrt(e.rx * e.rx * s * s + e.ry * e.ry * c * c)};
}

std::uint32_t read_be(const std::string& b, std::size_t at, int n) {
  std::uint32_t v = 0;
  for (int i = 0; i < n; ++i)
    v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}

// EXIF orientation (1-8) in a JPEG APP1 segment; 0 when the segment is not EXIF (e.g. XMP).
int exif_orientation(const std::string& seg) {
  if (seg.size() < 14 || seg.compare(0, 6, std::string("Exif\0\0", 6)) != 0) return 0;
  const std::size_t tiff = 6;
  const bool little = seg[tiff] == 'I';
  auto u = [&](std::size_t at, int n) -> std::uint32_t {
    if (at + static_cast<std::size_t>(n) > seg.size()) return 0;
    std::uint32_t v = 0;
    for (int i = 0; i < n; ++i) {
      const int k = little ? n - 1 - i : i;
      v = (v << 8) | static_cast<unsigned char>(seg[at + static_cast<std::size_t>(k)]);
    }
    return v;
  };
  const std::size_t ifd = tiff + u(tiff + 4, 4);
  const std::uint32_t entries = u(ifd, 2);
  for (std::uint32_t i = 0; i < entries && i < 512; ++i) {
    const std::size_t e = ifd + 2 + 12 * i;
    if (u(e, 2) == 0x0112) return static_cast<int>(u(e + 8, 2));
  }
  return 1;
}

// Size of an image as decoded (EXIF rotation applied), from its header when it is a JPEG or a
// PNG (no decoding), else by decoding it. Empty size when unreadable.
cv::Size decoded_size(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string head(1 << 16, '\0');
  in.read(&head[0], static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.size() > 24 && head.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) {
    return {static_cast<int>(read_be(head, 16, 4)), static_cast<int>(read_be(head, 20, 4))};
  }
  if (head.size() > 4 && static_cast<unsigned char>(head[0]) == 0xFF &&
      static_cast<unsigned char>(head[1]) == 0xD8) {
    int orientation = 1;
    std::size_t at = 2;
    while (at + 9 < head.size()) {
      if (static_cast<unsigned char>(head[at]) != 0xFF) break;
      const int marker = static_cast<unsigned char>(head[at + 1]);
      const std::uint32_t len = read_be(head, at + 2, 2);
      if (marker == 0xE1) {
        const int o = exif_orientation(head.substr(at + 4, len >= 2 ? len - 2 : 0));
        if (o > 0) orientation = o;
      }
      const bool sof =
          marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        const int h = static_cast<int>(read_be(head, at + 5, 2)),
                  w = static_cast<int>(read_be(head, at + 7, 2));
        return orientation >= 5 ? cv::Size(h, w) : cv::Size(w, h);
      }
      at += 2 + len;
    }
  }
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  return image.empty() ? cv::Size() : image.size();
}

}  // namespace

PhotoLibrary load_photo_library(const fs::path& folder, const fs::path& circles,
                                const std::string& folder_key, const std::string& csv_key) {
  if (!fs::is_directory(folder)) {
    throw DataError(folder.string() + ": photo folder not found (" + folder_key + ")");
  }
  if (!fs::is_regular_file(circles)) {
    throw DataError(folder.string() + ": photo folder has no dial CSV: " + circles.string() +
                    " not found (" + csv_key + ")");
  }
  std::ifstream in(circles);
  if (!in) throw DataError(circles.string() + ": cannot read dial CSV (" + csv_key + ")");

  PhotoLibrary library;
  library.folder = folder;
  library.circles = circles;
  std::set<std::string> seen;
  int columns = 0;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const std::string text = trim(line);
    if (text.empty() || text[0] == '#') continue;
    const std::string where = circles.string() + ":" + std::to_string(line_no) + ": ";
    const auto fields = split_csv(text);
    if (columns == 0) {
      if (text == "file,cx,cy,r") {
        columns = 4;
      } else if (text == "file,cx,cy,rx,ry,angle_deg") {
        columns = 6;
      } else {
        throw DataError(where +
                        "header must be 'file,cx,cy,r' or 'file,cx,cy,rx,ry,angle_deg', got '" +
                        text + "'");
      }
      continue;
    }
    if (static_cast<int>(fields.size()) != columns) {
      throw DataError(where + "expected " + std::to_string(columns) + " fields, got " +
                      std::to_string(fields.size()));
    }
    static const char* kNames[] = {"file", "cx", "cy", "rx", "ry", "angle_deg"};
    auto number = [&](int i, const char* name) {
      try {
        std::size_t used = 0;
        const double v = std::stod(fields[static_cast<std::size_t>(i)], &used);
        if (used != fields[static_cast<std::size_t>(i)].size() || !std::isfinite(v)) throw 0;
        return v;
      } catch (...) {
        throw DataError(where + name + " must be a number, got '" +
                        fields[static_cast<std::size_t>(i)] + "'");
      }
    };
    PhotoDial photo;
    photo.file = fields[0];
    if (photo.file.empty()) throw DataError(where + "file is empty");
    if (!seen.insert(photo.file).second) throw DataError(where + photo.file + " is listed twice");
    photo.dial.center = {number(1, kNames[1]), number(2, kNames[2])};
    if (columns == 4) {
      photo.dial.rx = photo.dial.ry = number(3, "r");
      if (!(photo.dial.rx > 0)) throw DataError(where + "r must be > 0, got " + fields[3]);
    } else {
      photo.dial.rx = number(3, kNames[3]);
      photo.dial.ry = number(4, kNames[4]);
      photo.dial.angle = number(5, kNames[5]) * M_PI / 180.0;
      if (!(photo.dial.rx > 0)) throw DataError(where + "rx must be > 0, got " + fields[3]);
      if (!(photo.dial.ry > 0)) throw DataError(where + "ry must be > 0, got " + fields[4]);
    }
    photo.path = folder / photo.file;
    if (!fs::is_regular_file(photo.path)) {
      throw DataError(where + "photo not found: " + photo.path.string());
    }
    photo.size = decoded_size(photo.path);
    if (photo.size.area() <= 0) throw DataError(photo.path.string() + ": cannot decode photo");
    const cv::Point2d half = half_extent(photo.dial);
    const cv::Point2d& c = photo.dial.center;
    if (c.x - half.x < 0 || c.y - half.y < 0 || c.x + half.x > photo.size.width ||
        c.y + half.y > photo.size.height) {
      std::string circle = "cx " + format(c.x) + ", cy " + format(c.y);
      circle += columns == 4 ? ", r " + format(photo.dial.rx)
                             : ", rx " + format(photo.dial.rx) + ", ry " + format(photo.dial.ry);
      throw DataError(where + photo.file + ": dial circle (" + circle + ") is not inside the " +
                      std::to_string(photo.size.width) + "x" + std::to_string(photo.size.height) +
                      " image");
    }
    const double minor = std::min(photo.dial.rx, photo.dial.ry);
    photo.view_angle_deg = std::acos(minor / photo.dial.major()) * 180.0 / M_PI;
    library.photos.push_back(std::move(photo));
  }
  if (columns == 0 || library.photos.empty()) {
    throw DataError(circles.string() + ": lists no photos (" + csv_key + ")");
  }
  for (PhotoDial& p : library.photos) {
    const reading::GaugeReading r = reading::read_gauge(load_photo(p), p.dial);
    p.needle_angle_deg = r.readable ? r.angle_deg : std::nan("");
  }
  return library;
}

cv::Mat load_photo(const PhotoDial& photo) {
  cv::Mat image = cv::imread(photo.path.string(), cv::IMREAD_COLOR);
  if (image.empty()) throw DataError(photo.path.string() + ": cannot decode photo");
  if (image.size() != photo.size) {
    throw DataError(photo.path.string() + ": decodes to " + std::to_string(image.cols) + "x" +
                    std::to_string(image.rows) + ", its header says " +
                    std::to_string(photo.size.width) + "x" + std::to_string(photo.size.height));
  }
  return image;
}

std::string photo_csv(const std::vector<PhotoDial>& photos) {
  std::string out = "file,cx,cy,rx,ry,angle_deg\n";
  char line[256];
  for (const auto& p : photos) {
    std::snprintf(line, sizeof(line), "%s,%.1f,%.1f,%.1f,%.1f,%.1f\n", p.file.c_str(),
                  p.dial.center.x, p.dial.center.y, p.dial.rx, p.dial.ry,
                  p.dial.angle * 180.0 / M_PI);
    out += line;
  }
  return out;
}

cv::Mat photo_sheet(const std::vector<PhotoDial>& photos, int columns, int tile_width) {
  const int tile_height = tile_width;  // square tiles hold portrait and landscape photos
  const int n = static_cast<int>(photos.size());
  const int rows = std::max(1, (n + columns - 1) / columns);
  cv::Mat sheet(rows * tile_height, columns * tile_width, CV_8UC3, cv::Scalar(40, 40, 40));
  for (int i = 0; i < n; ++i) {
    const PhotoDial& p = photos[static_cast<std::size_t>(i)];
    cv::Mat image = cv::imread(p.path.string(), cv::IMREAD_COLOR);
    if (image.empty()) continue;
    const int thickness = std::max(2, image.cols / 250);
    std::vector<cv::Point> outline;
    for (const auto& q : p.dial.outline(90))
      outline.emplace_back(cvRound(q.x), cvRound(q.y));
    cv::polylines(image, outline, true, cv::Scalar(0, 255, 0), thickness, cv::LINE_AA);
    const cv::Point c(cvRound(p.dial.center.x), cvRound(p.dial.center.y));
    cv::drawMarker(image, c, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 6 * thickness, thickness);
    if (!std::isnan(p.needle_angle_deg)) {
      // The reader's needle, from the hub to 70 % of the dial, in the dial's rectified frame.
      const double a = p.needle_angle_deg * M_PI / 180.0;
      const cv::Vec2d tip =
          p.dial.circle_to_outline() * cv::Vec2d(0.7 * std::cos(a), 0.7 * std::sin(a));
      cv::line(image, c, cv::Point(cvRound(c.x + tip[0]), cvRound(c.y + tip[1])),
               cv::Scalar(255, 0, 255), thickness, cv::LINE_AA);
    }
    const double s = std::min(1.0 * tile_width / image.cols, 1.0 * tile_height / image.rows);
    cv::Mat tile;
    cv::resize(image, tile, cv::Size(), s, s, cv::INTER_AREA);
    cv::Mat cell = sheet(
        cv::Rect((i % columns) * tile_width, (i / columns) * tile_height, tile_width, tile_height));
    tile.copyTo(cell(cv::Rect((tile_width - tile.cols) / 2, (tile_height - tile.rows) / 2,
                              tile.cols, tile.rows)));
    char label[128];
    if (std::isnan(p.needle_angle_deg)) {
      std::snprintf(label, sizeof(label), "%s %.0fdeg, not read", p.file.c_str(), p.view_angle_deg);
    } else {
      std::snprintf(label, sizeof(label), "%s %.0fdeg, needle %.0f", p.file.c_str(),
                    p.view_angle_deg, p.needle_angle_deg);
    }
    cv::putText(cell, label, cv::Point(4, 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
  }
  return sheet;
}

PhotoAnnotation annotate_photos(const fs::path& folder) {
  if (!fs::is_directory(folder)) {
    throw DataError(folder.string() + ": photo folder not found");
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(folder)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png"))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw DataError(folder.string() + ": no .jpg/.png photos");
  PhotoAnnotation out;
  out.photos = files.size();
  for (const auto& f : files) {
    const cv::Mat image = cv::imread(f.string(), cv::IMREAD_COLOR);
    if (image.empty()) throw DataError(f.string() + ": cannot decode photo");
    const auto dial = reading::find_dial(image);
    if (!dial) {
      out.missing += "# " + f.filename().string() + ": no dial found, annotate by hand\n";
      spdlog::warn("{}: no dial found", f.string());
      continue;
    }
    PhotoDial p;
    p.file = f.filename().string();
    p.path = f;
    p.size = image.size();
    p.dial = *dial;
    out.found.push_back(p);
  }
  return out;
}

}  // namespace wmfc::synth
