#include "tools/synth/radar_sim.h"

#include <algorithm>
#include <cmath>

#include "data/calibration.h"

namespace potamoi::synth {
namespace {

constexpr double kDeg = M_PI / 180.0;

class PointMaker {
 public:
  PointMaker(const CameraModel& cam, const Scenery& s, double timestamp, Rng& rng)
      : cam_(cam), s_(s), calib_(cam.ToCalibration()), timestamp_(timestamp), rng_(rng) {}

  // Adds a return from world point `p` moving at `velocity` (world, m/s). Returns false when
  // it falls outside the radar's field of view or range.
  bool Add(const cv::Point3d& p, const cv::Point3d& velocity, double power_db, int label,
           int instance, std::vector<data::RadarPoint>* out) {
    const cv::Point3d pr = cam_.WorldToRadar(p);
    double r = std::sqrt(pr.dot(pr));
    double az = std::atan2(pr.x, pr.z);
    double el = std::atan2(-pr.y, std::hypot(pr.x, pr.z));
    if (r < 0.5 || r > kRadarMaxRangeM || std::abs(az) > kRadarHfovDeg / 2 * kDeg ||
        std::abs(el) > kRadarVfovDeg / 2 * kDeg) {
      return false;
    }
    // Uniform quantisation error within a cell has sigma = res / sqrt(12).
    r += rng_.Normal(0, kRadarRangeResM / std::sqrt(12.0));
    az += rng_.Normal(0, kRadarAngleNoiseDeg * kDeg);
    el += rng_.Normal(0, kRadarAngleNoiseDeg * kDeg);
    const cv::Point3d q(r * std::cos(el) * std::sin(az), -r * std::sin(el),
                        r * std::cos(el) * std::cos(az));
    const cv::Point3d world = cam_.RadarToWorld(q);
    const cv::Point3d los = world - cam_.radar_origin();
    const cv::Point3d dir = los * (1.0 / std::sqrt(los.dot(los)));
    const double comp = velocity.dot(dir) + rng_.Normal(0, kRadarVelocityResMps / std::sqrt(12.0));
    data::RadarPoint pt;
    pt.timestamp = timestamp_;
    pt.range = static_cast<float>(r);
    pt.azimuth = static_cast<float>(az / kDeg);
    pt.elevation = static_cast<float>(el / kDeg);
    pt.x = static_cast<float>(q.x);
    pt.y = static_cast<float>(q.y);
    pt.z = static_cast<float>(q.z);
    pt.comp_height = static_cast<float>(kCameraHeightM - world.y);
    pt.comp_velocity = static_cast<float>(comp);
    // Raw doppler: relative radial velocity, the ego motion (+z) projected out.
    pt.doppler = static_cast<float>(comp - s_.ego_speed_mps * dir.z);
    pt.power = static_cast<float>(std::clamp(power_db, 0.5, 50.0));
    int u, v;
    if (data::ProjectToPixel(calib_, pt.x, pt.y, pt.z, cam_.width(), cam_.height(), &u, &v)) {
      pt.u = static_cast<float>(u);
      pt.v = static_cast<float>(v);
    }
    pt.label = label;
    pt.instance = instance;
    out->push_back(pt);
    return true;
  }

 private:
  const CameraModel& cam_;
  const Scenery& s_;
  const data::Calibration calib_;
  const double timestamp_;
  Rng& rng_;
};

// Random point inside a convex part: a Dirichlet-like mix of three of its vertices.
cv::Point3d PointOnPart(const Part& part, Rng& rng) {
  const int n = static_cast<int>(part.vertices.size());
  double w[3], total = 0;
  cv::Point3d p(0, 0, 0);
  int idx[3];
  for (int k = 0; k < 3; ++k) {
    idx[k] = rng.UniformInt(0, n - 1);
    w[k] = -std::log(std::max(1e-12, rng.Uniform()));
    total += w[k];
  }
  for (int k = 0; k < 3; ++k) p += part.vertices[idx[k]] * (w[k] / total);
  return p;
}

void ObjectReturns(const std::vector<ObjectSpec>& objects, const std::vector<bool>& visible,
                   const cv::Mat& instance_map, const CameraModel& cam, PointMaker& maker, Rng& rng,
                   std::vector<data::RadarPoint>* out) {
  const double h = kCameraHeightM;
  for (size_t i = 0; i < objects.size(); ++i) {
    if (!visible[i]) continue;
    const ObjectSpec& o = objects[i];
    const CategoryInfo& info = InfoFor(o.category);
    const double d = std::max(1.0, o.distance_m());
    const double factor = std::clamp(std::pow(10.0 / d, 0.7), 0.05, 2.5);
    const int n = rng.Poisson(info.radar_points_at_10m * factor);
    std::vector<Part> parts =
        BuildParts(o, o.carrier >= 0 ? &objects[static_cast<size_t>(o.carrier)] : nullptr);
    std::vector<const Part*> reflective;
    for (const Part& p : parts)
      if (p.radar_reflective) reflective.push_back(&p);
    if (reflective.empty()) continue;
    const cv::Point3d velocity = o.velocity();
    const int label = static_cast<int>(o.category);
    int made = 0;
    for (int attempt = 0; attempt < 3 * n + 3 && made < n; ++attempt) {
      const cv::Point3d p = PointOnPart(*rng.Pick(reflective), rng);
      cv::Point2d px;
      if (!cam.ProjectWorld(p, &px)) continue;
      const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
      if (u >= 0 && v >= 0 && u < cam.width() && v < cam.height() &&
          instance_map.at<uint16_t>(v, u) != o.instance) {
        continue;  // hidden behind another object: no line of sight
      }
      ++made;
      if (rng.Bernoulli(0.15)) continue;  // dropout
      const double power = info.power_db_at_10m - 15 * std::log10(d / 10) + rng.Normal(0, 3);
      maker.Add(p, velocity, power, label, o.instance, out);
      // Multipath: the water mirrors the point below the surface; the mixed path lands
      // between the two at about the water level.
      if (h - p.y > 0.2 && rng.Bernoulli(0.2)) {
        cv::Point3d ghost(p.x, 2 * h - p.y, p.z);
        if (rng.Bernoulli(0.4)) ghost = (p + ghost) * 0.5 + cv::Point3d(0, 0.02, 0);
        maker.Add(ghost, velocity, power - rng.Uniform(6, 12), -1, -1, out);
      }
    }
    // Wake and white water behind fast craft.
    if (o.carrier < 0 && o.speed_mps > 1.2 && o.category != data::Category::kKayak) {
      const cv::Point3d fwd(std::sin(o.heading_rad), 0, std::cos(o.heading_rad));
      const cv::Point3d right(std::cos(o.heading_rad), 0, -std::sin(o.heading_rad));
      const int nw = rng.Poisson(3 + o.speed_mps);
      for (int k = 0; k < nw; ++k) {
        const cv::Point3d p = o.position -
                              fwd * (o.length_m / 2 + rng.Uniform(0, 1.5 * o.length_m)) +
                              right * rng.Normal(0, o.width_m / 3) + cv::Point3d(0, -0.05, 0);
        maker.Add(p, velocity * rng.Uniform(0.2, 0.7), rng.Uniform(3, 10), -1, -1, out);
      }
    }
  }
}

void ClutterReturns(const Scenery& s, PointMaker& maker, Rng& rng,
                    std::vector<data::RadarPoint>* out) {
  const double h = kCameraHeightM;
  const cv::Point3d still(0, 0, 0);
  const double z_max = std::min(kRadarMaxRangeM, s.far_shore_z);
  if (s.side_banks) {
    for (int side : {-1, 1}) {
      const double bank_x = side < 0 ? s.left_bank_x : s.right_bank_x;
      const int n = std::abs(bank_x) < kRadarMaxRangeM ? rng.Poisson(260) : 0;
      for (int k = 0; k < n; ++k) {
        // Log-uniform in z: denser near the USV.
        const double z = 5 * std::exp(rng.Uniform() * std::log(z_max / 5));
        const double x = bank_x + side * rng.Uniform(-0.2, 6);
        const double y = h - rng.Uniform(0, s.bank_height_m + rng.Uniform(0, 8));
        maker.Add({x, y, z}, still, rng.Uniform(5, 22), -1, -1, out);
      }
    }
  }
  for (const Block& b : s.blocks) {
    if (b.lo.z > 180) continue;
    const int n = rng.Poisson(b.kind == Block::kBuilding ? 3 : 1.5);
    for (int k = 0; k < n; ++k) {
      const cv::Point3d p(rng.Uniform(b.lo.x, b.hi.x), rng.Uniform(b.lo.y, b.hi.y), b.lo.z);
      maker.Add(p, still, rng.Uniform(8, 25), -1, -1, out);
    }
  }
  if (s.far_shore_z < kRadarMaxRangeM) {
    const int n = rng.Poisson(150);
    for (int k = 0; k < n; ++k) {
      const double z = s.far_shore_z + rng.Uniform(-1, 3);
      const double x = z * std::tan(rng.Uniform(-55, 55) * kDeg);
      maker.Add({x, h - rng.Uniform(0, s.bank_height_m + 6), z}, still, rng.Uniform(5, 20), -1, -1,
                out);
    }
  }
  // Ripples and spray: weak, near, roughly static.
  const int nw = rng.Poisson(6);
  for (int k = 0; k < nw; ++k) {
    const double d = rng.Uniform(3, 60), b = rng.Uniform(-55, 55) * kDeg;
    const cv::Point3d p(d * std::sin(b), h - rng.Uniform(0, 0.1), d * std::cos(b));
    const cv::Point3d v(rng.Normal(0, 0.15), 0, rng.Normal(0, 0.15));
    if (InWater(s, p.x, p.z, 0.5)) maker.Add(p, v, rng.Uniform(1, 6), -1, -1, out);
  }
}

}  // namespace

std::vector<data::RadarPoint> SimulateRadar(const std::vector<ObjectSpec>& objects,
                                            const std::vector<bool>& visible,
                                            const cv::Mat& instance_map, const Scenery& scenery,
                                            const CameraModel& cam, double timestamp, Rng& rng) {
  std::vector<data::RadarPoint> out;
  out.reserve(600);
  PointMaker maker(cam, scenery, timestamp, rng);
  ObjectReturns(objects, visible, instance_map, cam, maker, rng, &out);
  ClutterReturns(scenery, maker, rng, &out);
  return out;
}

}  // namespace potamoi::synth
