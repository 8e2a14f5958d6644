#include "tools/synth/stats.h"

#include <algorithm>
#include <set>
#include <sstream>

#include "absl/strings/str_format.h"
#include "data/dataset_io.h"
#include "tools/synth/prompt_grammar.h"
#include "tools/synth/query_eval.h"

namespace potamoi::synth {
namespace {

std::string LengthBucket(int words) {
  static const int kEdges[] = {5, 10, 15, 20, 25, 30, 40};
  int lo = 1;
  for (int e : kEdges) {
    if (words <= e) return absl::StrFormat("%02d-%02d", lo, e);
    lo = e + 1;
  }
  return "41+";
}

void Table(std::ostringstream& os, const std::string& title, const std::map<std::string, int>& m,
           int total) {
  os << title << "\n";
  for (const auto& [k, v] : m)
    os << absl::StrFormat("  %-22s %6d  %5.1f%%\n", k, v, total ? 100.0 * v / total : 0.0);
}

}  // namespace

absl::StatusOr<DatasetStats> ComputeStats(const std::filesystem::path& root, bool read_radar) {
  absl::StatusOr<data::DatasetReader> reader = data::DatasetReader::Open(root);
  if (!reader.ok()) return reader.status();
  DatasetStats st;
  long words_total = 0, points = 0, labelled = 0;
  std::set<std::string> frames;
  for (data::Split split : {data::Split::kTrain, data::Split::kVal, data::Split::kTest}) {
    for (const std::string& id : reader->ids(split)) {
      absl::StatusOr<data::Annotation> a = reader->ReadAnnotation(id);
      if (!a.ok()) return a.status();
      ++st.num_samples;
      st.splits[std::string(data::Name(split))]++;
      const int n = static_cast<int>(a->targets.size());
      st.num_targets += n;
      st.targets_per_prompt[n]++;
      for (const data::Target& t : a->targets) st.categories[std::string(data::Name(t.category))]++;
      st.sentence_patterns[std::string(data::Name(a->sentence_pattern))]++;
      st.query_types[std::string(data::Name(a->query_type))]++;
      const int words = CountWords(a->prompt);
      words_total += words;
      st.min_words = st.num_samples == 1 ? words : std::min(st.min_words, words);
      st.max_words = std::max(st.max_words, words);
      st.prompt_lengths[LengthBucket(words)]++;
      st.waterways[std::string(data::Name(a->waterway))]++;
      st.lighting[std::string(data::Name(a->lighting))]++;
      if (a->query) {
        st.uses_radar += UsesRadarAttributes(*a->query);
        st.radar_only += IsRadarOnly(*a->query, a->objects);
      }
      if (read_radar && frames.insert(a->frame).second) {
        absl::StatusOr<std::vector<data::RadarPoint>> r = reader->ReadRadar(a->frame);
        if (!r.ok()) return r.status();
        points += static_cast<long>(r->size());
        for (const data::RadarPoint& p : *r) labelled += p.label >= 0;
      }
    }
  }
  if (st.num_samples) st.mean_words = static_cast<double>(words_total) / st.num_samples;
  if (!frames.empty()) st.mean_radar_points = static_cast<double>(points) / frames.size();
  if (points) st.labelled_point_fraction = static_cast<double>(labelled) / points;
  return st;
}

std::string FormatStatsText(const DatasetStats& st) {
  std::ostringstream os;
  const int n = st.num_samples;
  os << absl::StrFormat("samples %d, referred targets %d (%.2f per prompt)\n", n, st.num_targets,
                        n ? static_cast<double>(st.num_targets) / n : 0.0);
  std::map<std::string, int> tpp;
  for (const auto& [k, v] : st.targets_per_prompt) tpp[absl::StrFormat("%2d", k)] = v;
  Table(os, "targets per prompt", tpp, n);
  Table(os, "referred categories (targets)", st.categories, st.num_targets);
  Table(os, "sentence patterns", st.sentence_patterns, n);
  Table(os, "query types", st.query_types, n);
  Table(os,
        absl::StrFormat("prompt length in words (min %d, max %d, mean %.1f)", st.min_words,
                        st.max_words, st.mean_words),
        st.prompt_lengths, n);
  Table(os, "waterways", st.waterways, n);
  Table(os, "lighting", st.lighting, n);
  Table(os, "splits", st.splits, n);
  os << absl::StrFormat("queries using radar attributes  %6d  %5.1f%%\n", st.uses_radar,
                        n ? 100.0 * st.uses_radar / n : 0.0);
  os << absl::StrFormat("radar-only queries              %6d  %5.1f%%\n", st.radar_only,
                        n ? 100.0 * st.radar_only / n : 0.0);
  os << absl::StrFormat("radar points per frame %.1f, labelled %.1f%%\n", st.mean_radar_points,
                        100.0 * st.labelled_point_fraction);
  return os.str();
}

nlohmann::ordered_json StatsToJson(const DatasetStats& st) {
  nlohmann::ordered_json j;
  j["num_samples"] = st.num_samples;
  j["num_targets"] = st.num_targets;
  nlohmann::ordered_json tpp = nlohmann::ordered_json::object();
  for (const auto& [k, v] : st.targets_per_prompt) tpp[std::to_string(k)] = v;
  j["targets_per_prompt"] = tpp;
  j["categories"] = st.categories;
  j["sentence_patterns"] = st.sentence_patterns;
  j["query_types"] = st.query_types;
  j["prompt_lengths"] = st.prompt_lengths;
  j["prompt_words"] = {{"min", st.min_words}, {"max", st.max_words}, {"mean", st.mean_words}};
  j["waterways"] = st.waterways;
  j["lighting"] = st.lighting;
  j["splits"] = st.splits;
  j["uses_radar"] = st.uses_radar;
  j["radar_only"] = st.radar_only;
  j["radar_only_fraction"] =
      st.num_samples ? static_cast<double>(st.radar_only) / st.num_samples : 0.0;
  j["mean_radar_points"] = st.mean_radar_points;
  j["labelled_point_fraction"] = st.labelled_point_fraction;
  return j;
}

}  // namespace potamoi::synth
