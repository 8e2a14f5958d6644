// The simulated sensor head: a level pinhole camera ~1.2 m above the water and a 4D radar
// mounted just below it with a small, known extrinsic offset (spec §9.1-9.2).
//
// Frames. World = camera frame: x right, y down, z forward, origin at the camera's optical
// centre, water surface the plane y = camera_height_m. Radar frame: same axis convention,
// origin at the radar. t_camera_radar maps radar-frame points into the camera frame.
//
//   CameraModel cam = CameraModel::ForImage(640, 360);
//   cv::Point2d px;
//   if (cam.ProjectWorld({1.0, 1.2, 20.0}, &px)) { ... }
//
// Immutable after construction; thread-safe.
#pragma once

#include <array>

#include "data/sample.h"
#include "opencv2/core/types.hpp"

namespace potamoi::synth {

inline constexpr double kCameraHfovDeg = 100.0;
inline constexpr double kCameraHeightM = 1.2;
// Radar (Oculii EAGLE, spec §9.1): FoV 110° x 45°, 200 m, resolutions below.
inline constexpr double kRadarHfovDeg = 110.0;
inline constexpr double kRadarVfovDeg = 45.0;
inline constexpr double kRadarMaxRangeM = 200.0;
inline constexpr double kRadarRangeResM = 0.43;
inline constexpr double kRadarVelocityResMps = 0.27;
inline constexpr double kRadarAngleNoiseDeg = 0.2;  // 1-sigma, well inside the < 1° cell

class CameraModel {
 public:
  // Default head for a width x height image: fx = fy = (width / 2) / tan(50°) (806 px at
  // 1920 wide), principal point at the image centre.
  static CameraModel ForImage(int width, int height);

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  double camera_height_m() const { return kCameraHeightM; }
  // Height of the radar origin above the water.
  double radar_height_m() const { return kCameraHeightM - t_[1]; }

  // Projects a world (= camera) point; false when it is less than 0.05 m in front.
  bool ProjectWorld(const cv::Point3d& p, cv::Point2d* px) const;
  cv::Point3d RadarToWorld(const cv::Point3d& p) const;
  cv::Point3d WorldToRadar(const cv::Point3d& p) const;
  // Direction vectors (no translation).
  cv::Point3d RadarDirToWorld(const cv::Point3d& d) const;
  // Radar origin in world coordinates.
  cv::Point3d radar_origin() const { return {t_[0], t_[1], t_[2]}; }

  data::Calibration ToCalibration() const;

 private:
  int width_ = 0, height_ = 0;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  std::array<double, 9> r_{};  // radar -> camera rotation, row-major
  std::array<double, 3> t_{};  // radar origin in the camera frame, m
};

}  // namespace potamoi::synth
