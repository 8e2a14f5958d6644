#include "data/radar_csv.h"

#include <array>
#include <cmath>
#include <optional>

#include "data/file_io.h"
#include "data/internal/number_text.h"
#include "data/internal/status_macros.h"
#include "data/internal/text.h"

namespace potamoi::data {
namespace {

enum class Kind { kDouble, kFloat, kInt };

// One CSV column: its name(s), whether reading requires it, and where it lives.
struct Column {
  std::string_view name;
  std::string_view alias;  // accepted instead of name on read; empty when none
  bool required;
  Kind kind;
  double RadarPoint::*d = nullptr;
  float RadarPoint::*f = nullptr;
  int RadarPoint::*i = nullptr;
};

constexpr Column D(std::string_view n, bool req, double RadarPoint::*m) {
  return {n, "", req, Kind::kDouble, m, nullptr, nullptr};
}
constexpr Column F(std::string_view n, bool req, float RadarPoint::*m,
                   std::string_view alias = "") {
  return {n, alias, req, Kind::kFloat, nullptr, m, nullptr};
}
constexpr Column I(std::string_view n, bool req, int RadarPoint::*m) {
  return {n, "", req, Kind::kInt, nullptr, nullptr, m};
}

// WaterScenes column order, which is also the write order.
const std::array<Column, 15> kColumns = {
    D("timestamp", false, &RadarPoint::timestamp),
    F("range", true, &RadarPoint::range),
    F("doppler", true, &RadarPoint::doppler),
    F("azimuth", true, &RadarPoint::azimuth),
    F("elevation", true, &RadarPoint::elevation),
    F("power", true, &RadarPoint::power, "rcs"),
    F("x", true, &RadarPoint::x),
    F("y", true, &RadarPoint::y),
    F("z", true, &RadarPoint::z),
    F("comp_height", false, &RadarPoint::comp_height),
    F("comp_velocity", false, &RadarPoint::comp_velocity),
    F("u", false, &RadarPoint::u),
    F("v", false, &RadarPoint::v),
    I("label", false, &RadarPoint::label),
    I("instance", false, &RadarPoint::instance),
};

std::string FormatField(const Column& col, const RadarPoint& p) {
  switch (col.kind) {
    case Kind::kDouble:
      return internal::FormatDouble(p.*(col.d));
    case Kind::kFloat:
      return internal::FormatFloat(p.*(col.f));
    case Kind::kInt:
      return internal::Cat(p.*(col.i));
  }
  return "";
}

// Returns false when `text` is not a valid value of the column's kind.
bool ParseField(const Column& col, std::string_view text, RadarPoint* p) {
  switch (col.kind) {
    case Kind::kDouble: {
      const std::optional<double> v = internal::ParseDouble(text);
      if (!v.has_value()) return false;
      p->*(col.d) = *v;
      return true;
    }
    case Kind::kFloat: {
      const std::optional<float> v = internal::ParseFloat(text);
      if (!v.has_value()) return false;
      p->*(col.f) = *v;
      return true;
    }
    case Kind::kInt: {
      // Some exporters write labels as "3.0"; accept integer-valued numbers only.
      const std::optional<double> v = internal::ParseDouble(text);
      if (!v.has_value() || std::trunc(*v) != *v || std::fabs(*v) > 2e9) return false;
      p->*(col.i) = static_cast<int>(*v);
      return true;
    }
  }
  return false;
}

std::vector<std::string_view> SplitRow(std::string_view line) {
  std::vector<std::string_view> fields = internal::Split(line, ',');
  for (std::string_view& f : fields) f = internal::Strip(f);
  return fields;
}

}  // namespace

std::string FormatRadarCsv(const std::vector<RadarPoint>& points) {
  std::string out;
  for (size_t c = 0; c < kColumns.size(); ++c) {
    internal::Append(&out, c == 0 ? "" : ",", kColumns[c].name);
  }
  out.push_back('\n');
  for (const RadarPoint& p : points) {
    for (size_t c = 0; c < kColumns.size(); ++c) {
      internal::Append(&out, c == 0 ? "" : ",", FormatField(kColumns[c], p));
    }
    out.push_back('\n');
  }
  return out;
}

absl::StatusOr<std::vector<RadarPoint>> ParseRadarCsv(std::string_view text,
                                                      std::string_view source) {
  std::vector<RadarPoint> points;
  std::array<int, kColumns.size()> index;  // field index of each known column, -1 if absent
  index.fill(-1);
  size_t num_fields = 0;
  bool have_header = false;
  int line_no = 0;
  // Spreadsheet exports start with a UTF-8 byte-order mark; it is not part of the header.
  if (text.starts_with("\xEF\xBB\xBF")) text.remove_prefix(3);
  for (std::string_view line : internal::Split(text, '\n')) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (internal::Strip(line).empty()) continue;
    const std::vector<std::string_view> fields = SplitRow(line);
    if (!have_header) {
      have_header = true;
      num_fields = fields.size();
      for (size_t c = 0; c < kColumns.size(); ++c) {
        // The name first, the alias only without it ("power" over "rcs" when a file has
        // both, as the reference reads it).
        for (std::string_view wanted : {kColumns[c].name, kColumns[c].alias}) {
          if (wanted.empty() || index[c] >= 0) continue;
          for (size_t f = 0; f < fields.size(); ++f) {
            if (fields[f] == wanted) {
              index[c] = static_cast<int>(f);
              break;
            }
          }
        }
        if (index[c] < 0 && kColumns[c].required) {
          return absl::InvalidArgumentError(internal::Cat(
              source, ":", line_no, ": header lacks required column '", kColumns[c].name, "'",
              kColumns[c].alias.empty() ? "" : internal::Cat(" (or '", kColumns[c].alias, "')")));
        }
      }
      continue;
    }
    if (fields.size() != num_fields) {
      return absl::InvalidArgumentError(internal::Cat(source, ":", line_no, ": expected ",
                                                      num_fields, " fields (as the header), got ",
                                                      fields.size()));
    }
    RadarPoint p;
    for (size_t c = 0; c < kColumns.size(); ++c) {
      if (index[c] < 0) continue;
      const std::string_view field = fields[index[c]];
      if (!ParseField(kColumns[c], field, &p)) {
        return absl::InvalidArgumentError(internal::Cat(
            source, ":", line_no, ": column '", kColumns[c].name, "': '", field, "' is not ",
            kColumns[c].kind == Kind::kInt ? "an integer" : "a finite number"));
      }
    }
    points.push_back(p);
  }
  if (!have_header) {
    return absl::InvalidArgumentError(internal::Cat(source, ": empty file, expected a header"));
  }
  return points;
}

absl::StatusOr<std::vector<RadarPoint>> ReadRadarCsv(const std::filesystem::path& path) {
  POTAMOI_DATA_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseRadarCsv(text, path.string());
}

absl::Status WriteRadarCsv(const std::filesystem::path& path,
                           const std::vector<RadarPoint>& points) {
  return WriteFileAtomically(path, FormatRadarCsv(points));
}

}  // namespace potamoi::data
