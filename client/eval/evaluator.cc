#include "client/eval/evaluator.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "client/internal/status_macros.h"
#include "client/output/table.h"

namespace potamoi::client::eval {
namespace {

using Json = nlohmann::ordered_json;

// One sample, ready for both metrics.
struct Scored {
  SampleBoxes boxes;
  MaskConfusion masks;
  data::SentencePattern pattern;
  data::QueryType query_type;
  data::Waterway waterway;
};

// The annotation's union mask, or an all-background mask of the image size when absent.
data::RleMask GroundTruthMask(const data::Annotation& a) {
  if (!a.mask.empty() && a.mask.height > 0) return a.mask;
  std::vector<data::RleMask> parts;
  for (const data::Target& t : a.targets) {
    if (!t.mask.empty()) parts.push_back(t.mask);
  }
  if (!parts.empty()) return data::Union(parts);
  data::RleMask bg;
  bg.height = a.image_height;
  bg.width = a.image_width;
  bg.counts = {static_cast<uint32_t>(static_cast<uint64_t>(a.image_height) * a.image_width)};
  return bg;
}

absl::StatusOr<Scored> ScoreSample(const data::Annotation& a, const Prediction* p) {
  Scored s;
  s.pattern = a.sentence_pattern;
  s.query_type = a.query_type;
  s.waterway = a.waterway;
  for (const data::Target& t : a.targets) {
    s.boxes.ground_truth.push_back({t.box[0], t.box[1], t.box[2], t.box[3]});
  }
  data::RleMask pred_mask;
  if (p != nullptr) {
    for (const PredictedTarget& t : p->targets) s.boxes.detections.push_back(t.detection);
    pred_mask = p->mask;
  }
  absl::StatusOr<MaskConfusion> c = CompareMasks(GroundTruthMask(a), pred_mask);
  if (!c.ok()) {
    return absl::Status(c.status().code(),
                        absl::StrCat("sample '", a.id, "': ", c.status().message()));
  }
  s.masks = *c;
  return s;
}

GroupMetrics Aggregate(std::string name, const std::vector<const Scored*>& members,
                       const CocoParams& params) {
  GroupMetrics g;
  g.name = std::move(name);
  g.num_samples = static_cast<int>(members.size());
  std::vector<SampleBoxes> boxes;
  boxes.reserve(members.size());
  double iou_sum = 0;
  for (const Scored* s : members) {
    boxes.push_back(s->boxes);
    g.masks.Add(s->masks);
    const double iou = s->masks.ForegroundIou();  // NaN: nothing to find, nothing found
    iou_sum += std::isnan(iou) ? 1.0 : iou;
  }
  g.mean_sample_iou = members.empty() ? std::numeric_limits<double>::quiet_NaN()
                                      : iou_sum / static_cast<double>(members.size());
  g.boxes = EvaluateBoxes(boxes, params);
  return g;
}

// Groups `scored` by key(sample), in the enum's order, keeping only values present.
template <typename Enum, typename KeyFn>
std::vector<GroupMetrics> GroupBy(const std::vector<Scored>& scored, KeyFn key,
                                  const CocoParams& params) {
  std::map<int, std::vector<const Scored*>> groups;
  for (const Scored& s : scored) groups[static_cast<int>(key(s))].push_back(&s);
  std::vector<GroupMetrics> out;
  for (const auto& [value, members] : groups) {
    out.push_back(Aggregate(std::string(data::Name(static_cast<Enum>(value))), members, params));
  }
  return out;
}

Json Number(double v, bool negative_is_undefined) {
  if (std::isnan(v) || (negative_is_undefined && v < 0)) return nullptr;
  return v;
}

Json GroupToJson(const GroupMetrics& g) {
  Json j;
  j["samples"] = g.num_samples;
  j["ground_truth"] = g.boxes.num_ground_truth;
  j["detections"] = g.boxes.num_detections;
  j["ap50"] = Number(g.boxes.ap50, true);
  j["ap50_95"] = Number(g.boxes.ap, true);
  j["ap75"] = Number(g.boxes.ap75, true);
  j["ar50_95"] = Number(g.boxes.ar, true);
  Json per_iou = Json::array(), recall = Json::array();
  for (double v : g.boxes.ap_per_iou) per_iou.push_back(Number(v, true));
  for (double v : g.boxes.recall_per_iou) recall.push_back(Number(v, true));
  j["ap_per_iou"] = std::move(per_iou);
  j["recall_per_iou"] = std::move(recall);
  j["miou"] = Number(g.miou(), false);
  j["iou_background"] = Number(g.masks.BackgroundIou(), false);
  j["iou_foreground"] = Number(g.masks.ForegroundIou(), false);
  j["mean_sample_iou"] = Number(g.mean_sample_iou, false);
  const MaskConfusion& c = g.masks;
  j["confusion"] = {{c.true_negative, c.false_positive}, {c.false_negative, c.true_positive}};
  return j;
}

std::string Percent(double v, bool negative_is_undefined) {
  if (std::isnan(v) || (negative_is_undefined && v < 0)) return "n/a";
  return output::FormatFixed(100 * v, 2);
}

std::string GroupTable(const std::string& title, const std::vector<GroupMetrics>& groups) {
  output::Table t(
      {title, "samples", "targets", "AP50", "AP50-95", "AR50-95", "mIoU", "IoU/sample"});
  for (const GroupMetrics& g : groups) {
    t.AddRow({g.name, std::to_string(g.num_samples), std::to_string(g.boxes.num_ground_truth),
              Percent(g.boxes.ap50, true), Percent(g.boxes.ap, true), Percent(g.boxes.ar, true),
              Percent(g.miou(), false), Percent(g.mean_sample_iou, false)});
  }
  return t.ToMarkdown();
}

}  // namespace

absl::StatusOr<EvalReport> Evaluate(const std::vector<data::Annotation>& annotations,
                                    const std::vector<Prediction>& predictions,
                                    const CocoParams& params, double radar_min_score) {
  std::map<std::string, const Prediction*, std::less<>> by_id;
  for (const Prediction& p : predictions) by_id.emplace(p.id, &p);
  EvalReport report;
  std::vector<Scored> scored;
  scored.reserve(annotations.size());
  std::set<std::string, std::less<>> known;
  for (const data::Annotation& a : annotations) {
    known.insert(a.id);
    auto it = by_id.find(a.id);
    const Prediction* p = it == by_id.end() ? nullptr : it->second;
    if (p == nullptr) ++report.missing_predictions;
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(Scored s, ScoreSample(a, p));
    scored.push_back(std::move(s));
  }
  for (const Prediction& p : predictions) {
    if (!known.contains(p.id)) ++report.extra_predictions;
  }
  std::vector<const Scored*> all;
  for (const Scored& s : scored) all.push_back(&s);
  report.overall = Aggregate("all", all, params);
  report.by_sentence_pattern = GroupBy<data::SentencePattern>(
      scored, [](const Scored& s) { return s.pattern; }, params);
  report.by_query_type = GroupBy<data::QueryType>(
      scored, [](const Scored& s) { return s.query_type; }, params);
  report.by_waterway = GroupBy<data::Waterway>(
      scored, [](const Scored& s) { return s.waterway; }, params);
  report.radar = ScoreRadar(annotations, predictions, radar_min_score);
  return report;
}

std::string FormatReportText(const EvalReport& report) {
  std::string out = GroupTable("set", {report.overall});
  out += "\n" + GroupTable("sentence pattern", report.by_sentence_pattern);
  out += "\n" + GroupTable("query type", report.by_query_type);
  out += "\n" + GroupTable("waterway", report.by_waterway);
  if (report.radar.targets > 0) out += "\n" + FormatRadarAccuracy(report.radar);
  if (report.missing_predictions > 0 || report.extra_predictions > 0) {
    out += absl::StrCat("\n", report.missing_predictions, " sample(s) without a prediction, ",
                        report.extra_predictions, " prediction(s) without a sample\n");
  }
  return out;
}

nlohmann::ordered_json ReportToJson(const EvalReport& report) {
  Json j;
  j["overall"] = GroupToJson(report.overall);
  Json sp = Json::object(), qt = Json::object(), ww = Json::object();
  for (const GroupMetrics& g : report.by_sentence_pattern) sp[g.name] = GroupToJson(g);
  for (const GroupMetrics& g : report.by_query_type) qt[g.name] = GroupToJson(g);
  for (const GroupMetrics& g : report.by_waterway) ww[g.name] = GroupToJson(g);
  j["sentence_pattern"] = std::move(sp);
  j["query_type"] = std::move(qt);
  j["waterway"] = std::move(ww);
  j["radar"] = RadarAccuracyToJson(report.radar);
  j["missing_predictions"] = report.missing_predictions;
  j["extra_predictions"] = report.extra_predictions;
  return j;
}

}  // namespace potamoi::client::eval
