#include "client/eval/radar_accuracy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "client/output/table.h"

namespace potamoi::client::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMatchIou = 0.5;

// numpy's median: the mean of the two middle values for an even count.
double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  return (*std::max_element(v.begin(), v.begin() + mid) + upper) / 2;
}

// One found target's radar answer against its scene object.
struct RadarError {
  double range_m;       // |reported - true| range
  double distance_m;    // the true range
  double velocity_mps;  // |reported - true| radial velocity
};

// The share of `errors` for which `within` holds; NaN when there are none.
double Fraction(const std::vector<RadarError>& errors, auto within) {
  if (errors.empty()) return kNaN;
  const auto n = std::count_if(errors.begin(), errors.end(), within);
  return static_cast<double>(n) / errors.size();
}

std::vector<double> Column(const std::vector<RadarError>& errors, double RadarError::*field) {
  std::vector<double> out;
  out.reserve(errors.size());
  for (const RadarError& e : errors) out.push_back(e.*field);
  return out;
}

const PredictedTarget* BestMatch(const Prediction& p, const Box& truth, double min_score) {
  const PredictedTarget* best = nullptr;
  for (const PredictedTarget& t : p.targets) {
    if (t.detection.score < min_score || BoxIou(t.detection.box, truth) < kMatchIou) continue;
    if (best == nullptr || t.detection.score > best->detection.score) best = &t;
  }
  return best;
}

nlohmann::ordered_json Number(double v) {
  if (std::isnan(v)) return nullptr;
  return v;
}

std::string Cell(double v, int digits) {
  return std::isnan(v) ? "n/a" : output::FormatFixed(v, digits);
}

}  // namespace

RadarAccuracy ScoreRadar(const std::vector<data::Annotation>& annotations,
                         const std::vector<Prediction>& predictions, double min_score) {
  std::map<std::string, const Prediction*, std::less<>> by_id;
  for (const Prediction& p : predictions) by_id.emplace(p.id, &p);
  RadarAccuracy r;
  r.min_score = min_score;
  std::vector<RadarError> errors;
  for (const data::Annotation& a : annotations) {
    std::map<int, const data::SceneObject*> objects;
    for (const data::SceneObject& o : a.objects) objects.emplace(o.instance, &o);
    const auto it = by_id.find(a.id);
    for (const data::Target& t : a.targets) {
      const auto object = objects.find(t.instance);
      if (object == objects.end()) continue;
      ++r.targets;
      if (it == by_id.end()) continue;
      const PredictedTarget* match =
          BestMatch(*it->second, {t.box[0], t.box[1], t.box[2], t.box[3]}, min_score);
      if (match == nullptr) continue;
      ++r.found;
      if (match->radar_point_count <= 0) continue;
      ++r.with_range;
      const data::SceneObject& truth = *object->second;
      errors.push_back({std::abs(match->range_m - truth.distance_m), truth.distance_m,
                        std::abs(match->radial_velocity_mps - truth.radial_velocity_mps)});
    }
  }
  const std::vector<double> range_errors = Column(errors, &RadarError::range_m);
  r.range_median_abs_error_m = Median(range_errors);
  double sum = 0;
  for (double e : range_errors) sum += e;
  r.range_mean_abs_error_m = errors.empty() ? kNaN : sum / errors.size();
  r.range_within_2m = Fraction(errors, [](const RadarError& e) { return e.range_m <= 2; });
  r.range_within_10pct =
      Fraction(errors, [](const RadarError& e) { return e.range_m <= 0.1 * e.distance_m; });
  r.velocity_median_abs_error_mps = Median(Column(errors, &RadarError::velocity_mps));
  r.velocity_within_0_5mps =
      Fraction(errors, [](const RadarError& e) { return e.velocity_mps <= 0.5; });
  return r;
}

nlohmann::ordered_json RadarAccuracyToJson(const RadarAccuracy& r) {
  nlohmann::ordered_json j;
  j["min_score"] = r.min_score;
  j["targets"] = r.targets;
  j["found"] = r.found;
  j["with_range"] = r.with_range;
  j["range_median_abs_error_m"] = Number(r.range_median_abs_error_m);
  j["range_mean_abs_error_m"] = Number(r.range_mean_abs_error_m);
  j["range_within_2m"] = Number(r.range_within_2m);
  j["range_within_10pct"] = Number(r.range_within_10pct);
  j["velocity_median_abs_error_mps"] = Number(r.velocity_median_abs_error_mps);
  j["velocity_within_0_5mps"] = Number(r.velocity_within_0_5mps);
  return j;
}

std::string FormatRadarAccuracy(const RadarAccuracy& r) {
  output::Table t({"radar, score >= " + output::FormatFixed(r.min_score, 3), "targets", "found",
                   "with range", "range median error m", "range mean error m", "<= 2 m", "<= 10 %",
                   "velocity median error m/s", "<= 0.5 m/s"});
  const auto percent = [](double v) {
    return std::isnan(v) ? "n/a" : output::FormatFixed(100 * v, 2);
  };
  t.AddRow({"all", std::to_string(r.targets), std::to_string(r.found), std::to_string(r.with_range),
            Cell(r.range_median_abs_error_m, 2), Cell(r.range_mean_abs_error_m, 2),
            percent(r.range_within_2m), percent(r.range_within_10pct),
            Cell(r.velocity_median_abs_error_mps, 2), percent(r.velocity_within_0_5mps)});
  return t.ToMarkdown();
}

}  // namespace potamoi::client::eval
