// Photo-backed scenes: real photographs of gauges with a CSV giving each photo's dial outline.
//
// CSV form (one row per photo, `#` starts a comment line), pixel units of the photo as decoded
// (EXIF orientation applied), angle in degrees:
//   file,cx,cy,rx,ry,angle_deg        an ellipse (a dial seen at an angle)
//   file,cx,cy,r                      a circle
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "simulator/camera.h"

namespace wmfc::synth {

struct PhotoDial {
  std::string file;            // as written in the CSV
  std::filesystem::path path;  // folder / file
  cv::Size size;               // decoded image size
  Ellipse dial;                // photo pixels
  // View angle of the dial in the photo, from the outline's axis ratio: acos(minor / major)
  // (orthographic approximation), degrees.
  double view_angle_deg = 0.0;
  // The needle as the gauge reader reads it on the clean photo (rectified image angle, degrees):
  // the reference a rendered frame's reading is checked against. NaN when the reader refuses
  // the photo (no needle it can find); such photos back only failure and OOD videos.
  double needle_angle_deg = std::nan("");
};

struct PhotoLibrary {
  std::filesystem::path folder;
  std::filesystem::path circles;
  std::vector<PhotoDial> photos;
};

// Loads and validates a photo folder and its CSV: every photo must exist and decode, and every
// outline must lie inside its image. Reads each photo's needle with the gauge reader
// (needle_angle_deg), decoding each photo once. Throws DataError naming the folder, the CSV (with
// line) or the photo. `folder_key` / `csv_key` name the config keys in messages.
PhotoLibrary load_photo_library(const std::filesystem::path& folder,
                                const std::filesystem::path& circles,
                                const std::string& folder_key = "synth.photos.folder",
                                const std::string& csv_key = "synth.photos.circles");

// Decodes a photo of the library (BGR, EXIF orientation applied).
cv::Mat load_photo(const PhotoDial& photo);

// The dial outlines the gauge reader finds in every .jpg/.png of `folder` (sorted by name): the
// photos found, and one "# <file>: no dial found, annotate by hand" line per photo without one
// (a warning is logged for each). DataError naming the folder when it is missing or holds no
// photo, and naming the photo when one does not decode. For `wmfc synth dials`.
struct PhotoAnnotation {
  std::vector<PhotoDial> found;
  std::string missing;  // CSV comment lines
  std::size_t photos = 0;
};
PhotoAnnotation annotate_photos(const std::filesystem::path& folder);

// CSV text (ellipse form) for a list of photos.
std::string photo_csv(const std::vector<PhotoDial>& photos);

// A contact sheet of photos with their outline (and the reader's needle, where known) drawn, for
// checking annotations by eye.
cv::Mat photo_sheet(const std::vector<PhotoDial>& photos, int columns = 6, int tile_width = 320);

}  // namespace wmfc::synth
