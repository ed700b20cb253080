#include "simulator/camera.h"

#include <cmath>

namespace wmfc::synth {

cv::Matx33d camera_rotation(const CameraPose& pose) {
  const double cp = std::cos(pose.pan), sp = std::sin(pose.pan);
  const double ct = std::cos(pose.tilt), st = std::sin(pose.tilt);
  const cv::Vec3d z(sp * ct, st, cp * ct);
  const cv::Vec3d x(cp, 0.0, -sp);
  const cv::Vec3d y = z.cross(x);
  const double cr = std::cos(pose.roll), sr = std::sin(pose.roll);
  const cv::Vec3d xr = cr * x + sr * y;
  const cv::Vec3d yr = -sr * x + cr * y;
  return cv::Matx33d(xr[0], xr[1], xr[2], yr[0], yr[1], yr[2], z[0], z[1], z[2]);
}

cv::Matx33d plane_to_frame(const CameraPose& pose, cv::Size frame) {
  const cv::Matx33d k(pose.focal, 0, frame.width * 0.5, 0, pose.focal, frame.height * 0.5, 0, 0, 1);
  const cv::Vec3d& c = pose.position;
  const cv::Matx33d m(1, 0, -c[0], 0, 1, -c[1], 0, 0, -c[2]);
  return k * camera_rotation(pose) * m;
}

void aim_at(const cv::Vec3d& from, const cv::Vec3d& target, double* pan, double* tilt) {
  cv::Vec3d d = target - from;
  d /= cv::norm(d);
  *tilt = std::asin(std::max(-1.0, std::min(1.0, d[1])));
  *pan = std::atan2(d[0], d[2]);
}

double hfov_for_focal(double focal, int width) {
  return 2.0 * std::atan(0.5 * width / focal);
}

cv::Point2d project(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

std::vector<cv::Point2d> project(const cv::Matx33d& h, const std::vector<cv::Point2d>& points,
                                 std::vector<bool>* in_front) {
  std::vector<cv::Point2d> out(points.size());
  if (in_front) in_front->assign(points.size(), true);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Vec3d q = h * cv::Vec3d(points[i].x, points[i].y, 1.0);
    // The third coordinate is the depth along the optical axis (K's last row is (0,0,1)).
    if (in_front && q[2] <= 1e-9) (*in_front)[i] = false;
    const double w = std::abs(q[2]) < 1e-12 ? 1e-12 : q[2];
    out[i] = {q[0] / w, q[1] / w};
  }
  return out;
}

bool frame_footprint(const CameraPose& pose, cv::Size frame, std::vector<cv::Point2d>* corners) {
  const cv::Matx33d r = camera_rotation(pose);
  const cv::Matx33d rt = r.t();
  corners->clear();
  const double xs[4] = {0.0, 1.0 * frame.width, 1.0 * frame.width, 0.0};
  const double ys[4] = {0.0, 0.0, 1.0 * frame.height, 1.0 * frame.height};
  for (int i = 0; i < 4; ++i) {
    const cv::Vec3d ray_cam((xs[i] - 0.5 * frame.width) / pose.focal,
                            (ys[i] - 0.5 * frame.height) / pose.focal, 1.0);
    const cv::Vec3d ray = rt * ray_cam;
    // Intersect C + s * ray with Z = 0; the camera is at Z < 0 so the ray must go toward +Z.
    if (ray[2] <= 1e-6) return false;
    const double s = -pose.position[2] / ray[2];
    if (s <= 0) return false;
    corners->emplace_back(pose.position[0] + s * ray[0], pose.position[1] + s * ray[1]);
  }
  return true;
}

}  // namespace wmfc::synth
