#include "client/output/table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace potamoi::client::output {
namespace {

bool LooksNumeric(const std::string& s) {
  if (s.empty()) return false;
  if (s == "n/a" || s == "-") return true;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  // Allow a unit suffix such as "%" or "x".
  return end != s.c_str() && (*end == '\0' || ((*end == '%' || *end == 'x') && end[1] == '\0'));
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace

void Table::AddRow(std::vector<std::string> cells) {
  cells.resize(headers_.size());
  rows_.push_back(std::move(cells));
}

std::string Table::ToMarkdown() const {
  const size_t n = headers_.size();
  std::vector<size_t> width(n, 3);
  std::vector<bool> numeric(n, true);
  for (size_t c = 0; c < n; ++c) {
    width[c] = std::max(width[c], headers_[c].size());
    bool any = false;
    for (const auto& row : rows_) {
      width[c] = std::max(width[c], row[c].size());
      if (!row[c].empty()) {
        any = true;
        numeric[c] = numeric[c] && LooksNumeric(row[c]);
      }
    }
    numeric[c] = numeric[c] && any;
  }
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out = "|";
    for (size_t c = 0; c < n; ++c) {
      const std::string pad(width[c] - cells[c].size(), ' ');
      out += " " + (numeric[c] ? pad + cells[c] : cells[c] + pad) + " |";
    }
    return out + "\n";
  };
  std::string out = line(headers_);
  out += "|";
  for (size_t c = 0; c < n; ++c) {
    out += " " + (numeric[c] ? std::string(width[c] - 1, '-') + ":" : std::string(width[c], '-')) +
           " |";
  }
  out += "\n";
  for (const auto& row : rows_) out += line(row);
  return out;
}

std::string Table::ToCsv() const {
  auto line = [](const std::vector<std::string>& cells) {
    std::string out;
    for (size_t c = 0; c < cells.size(); ++c) {
      if (c > 0) out += ",";
      out += CsvCell(cells[c]);
    }
    return out + "\n";
  };
  std::string out = line(headers_);
  for (const auto& row : rows_) out += line(row);
  return out;
}

std::string FormatFixed(double value, int decimals, bool negative_is_undefined) {
  if (std::isnan(value) || (negative_is_undefined && value < 0)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

}  // namespace potamoi::client::output
