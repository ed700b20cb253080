// Scenes the camera looks at: a procedural industrial wall with pipes, panels, valves, cable
// trays, signs and the target gauge, or a real photograph with an annotated dial.
//
// A scene is a stack of raster layers on the plane Z = 0 (camera.h): layer 0 is opaque and
// covers everything any frame can see; an optional finer layer around the gauge has a feathered
// alpha border. Each layer carries a mipmap (2x2 box filter per level) so each frame is warped
// from the level that matches its zoom. The finer layer is pasted, box-filtered, into layer 0,
// so switching between them as the camera zooms does not pop.
#pragma once

#include <opencv2/core.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "simulator/camera.h"
#include "simulator/gauge.h"
#include "simulator/photos.h"
#include "simulator/random.h"

namespace wmfc::synth {

struct SceneLayer {
  std::vector<cv::Mat> levels;  // level 0 full resolution; CV_8UC3, or CV_8UC4 with alpha
  cv::Point2d origin;           // world point at the top-left corner of level-0 pixel (0,0)
  double px_per_unit = 1.0;     // level-0 pixels per world unit

  // World plane point → pixel-centre coordinates of a level (what cv::warpPerspective uses).
  cv::Matx33d world_to_level(int level) const;
  cv::Rect2d world_rect() const;
};

struct Scene {
  std::vector<SceneLayer> layers;  // [0] opaque and complete; [1] optional, finer, with alpha
  Ellipse dial;                    // the target dial's outline on the plane
  bool photo = false;
  std::string source;               // "procedural:<wall kind>" or the photo's file name
  double base_view_angle_deg = 0;   // photo: the dial's own angle in the photo
  std::optional<GaugeStyle> gauge;  // procedural: drives the per-frame needle
  double reading = 0.5;             // needle position, fraction of the scale
};

// The layout of a procedural scene (no pixels yet), world units mm, target dial at the origin
// (procedural_layout.h).
struct ProceduralLayout;
struct ProceduralScene {
  GaugeStyle gauge;
  std::shared_ptr<const ProceduralLayout> layout;
  std::string wall_name;
};

ProceduralScene random_procedural_scene(Rng& rng, double dial_radius_mm);

// Paints a procedural scene: layer 0 covers `view_bounds` (world) at fine/coarse_factor
// resolution, layer 1 the neighbourhood of the gauge at `fine_px_per_unit`.
Scene paint_procedural_scene(const ProceduralScene& scene, const cv::Rect2d& view_bounds,
                             double fine_px_per_unit, int coarse_factor, std::uint64_t seed);

// A photo as a one-layer scene; world units are photo pixels with the dial centre at the origin.
Scene photo_scene(const PhotoDial& photo, const cv::Mat& image);

// Builds the mipmap of a layer from its level 0.
void build_levels(SceneLayer* layer, int min_size = 48);

// The scene as seen through plane-to-frame homography `h`: BGR, `frame` size. Each layer is
// warped from the mipmap level that matches the zoom; the fine layer is used where it is finer
// than the base, and the base is skipped when the fine layer's core fills the frame.
cv::Mat compose_frame(const Scene& scene, const cv::Matx33d& h, cv::Size frame);

}  // namespace wmfc::synth
