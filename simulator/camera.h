// Pinhole PTZ camera looking at a planar scene (the wall, or a photograph treated as one).
//
// World coordinates: the scene plane is Z = 0, x to the right, y down, the target dial centred
// at the origin; the camera sits on the -Z side. Units are the scene's (mm for procedural
// scenes, photo pixels for photo-backed ones). A plane point (X, Y) maps to the frame by the
// homography H = K R [e1 | e2 | -C] (Hartley & Zisserman, "Multiple View Geometry", eq. 13.1
// with the plane Z = 0).
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "reading/dial.h"

namespace wmfc::synth {

struct CameraPose {
  cv::Vec3d position{0, 0, -1};  // world
  double pan = 0.0;              // rad, about world y; > 0 looks toward +x
  double tilt = 0.0;             // rad; > 0 looks down (toward +y)
  double roll = 0.0;             // rad, about the optical axis
  double focal = 1.0;            // frame pixels
};

// World → camera rotation of a pose (rows: camera x, y, z axes in world coordinates).
cv::Matx33d camera_rotation(const CameraPose& pose);

// Homography from plane coordinates (X, Y, 1) to homogeneous frame pixels.
cv::Matx33d plane_to_frame(const CameraPose& pose, cv::Size frame);

// Pan and tilt that put `target` on the optical axis when looking from `from`.
void aim_at(const cv::Vec3d& from, const cv::Vec3d& target, double* pan, double* tilt);

// The horizontal field of view (rad) of a focal length (pixels) and a frame width.
double hfov_for_focal(double focal, int width);

// Projects plane points; `in_front` (optional) is false for points behind the camera.
std::vector<cv::Point2d> project(const cv::Matx33d& h, const std::vector<cv::Point2d>& points,
                                 std::vector<bool>* in_front = nullptr);
cv::Point2d project(const cv::Matx33d& h, const cv::Point2d& point);

// The plane points seen at the four frame corners; false when a corner ray misses the plane
// (looks at or above the horizon of the wall).
bool frame_footprint(const CameraPose& pose, cv::Size frame, std::vector<cv::Point2d>* corners);

// The dial outline on the plane (the reader's ellipse type).
using Ellipse = reading::Ellipse;

}  // namespace wmfc::synth
