#include "tools/synth/camera_model.h"

#include <cmath>

#include "data/calibration.h"

namespace potamoi::synth {

CameraModel CameraModel::ForImage(int width, int height) {
  CameraModel m;
  m.width_ = width;
  m.height_ = height;
  const double half = kCameraHfovDeg * 0.5 * M_PI / 180.0;
  m.fx_ = m.fy_ = (width * 0.5) / std::tan(half);
  m.cx_ = width * 0.5;
  m.cy_ = height * 0.5;
  // Radar box 12 cm below, 3 cm right of and 5 cm behind the camera, yawed 0.4° and pitched
  // 0.3°: small enough to be "the same viewpoint", large enough that a reader which ignores
  // the extrinsic gets visibly wrong pixels.
  const double yaw = 0.4 * M_PI / 180.0, pitch = 0.3 * M_PI / 180.0;
  const double cyw = std::cos(yaw), syw = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  // R = Ry(yaw) * Rx(pitch)
  m.r_ = {cyw,  syw * sp, syw * cp,  //
          0,    cp,       -sp,       //
          -syw, cyw * sp, cyw * cp};
  m.t_ = {0.03, 0.12, -0.05};
  return m;
}

bool CameraModel::ProjectWorld(const cv::Point3d& p, cv::Point2d* px) const {
  if (p.z < 0.05) return false;
  px->x = fx_ * p.x / p.z + cx_;
  px->y = fy_ * p.y / p.z + cy_;
  return true;
}

cv::Point3d CameraModel::RadarDirToWorld(const cv::Point3d& d) const {
  return {r_[0] * d.x + r_[1] * d.y + r_[2] * d.z, r_[3] * d.x + r_[4] * d.y + r_[5] * d.z,
          r_[6] * d.x + r_[7] * d.y + r_[8] * d.z};
}

cv::Point3d CameraModel::RadarToWorld(const cv::Point3d& p) const {
  const cv::Point3d d = RadarDirToWorld(p);
  return {d.x + t_[0], d.y + t_[1], d.z + t_[2]};
}

cv::Point3d CameraModel::WorldToRadar(const cv::Point3d& p) const {
  const cv::Point3d q{p.x - t_[0], p.y - t_[1], p.z - t_[2]};
  // R^T q
  return {r_[0] * q.x + r_[3] * q.y + r_[6] * q.z, r_[1] * q.x + r_[4] * q.y + r_[7] * q.z,
          r_[2] * q.x + r_[5] * q.y + r_[8] * q.z};
}

data::Calibration CameraModel::ToCalibration() const {
  const std::array<double, 16> t = {r_[0], r_[1], r_[2], t_[0], r_[3], r_[4], r_[5], t_[1],
                                    r_[6], r_[7], r_[8], t_[2], 0,     0,     0,     1};
  return data::MakeCalibration(fx_, fy_, cx_, cy_, t);
}

}  // namespace potamoi::synth
