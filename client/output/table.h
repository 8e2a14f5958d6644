// Tables for the client's reports, printed the way llama-bench prints its results:
// a markdown table for people (columns padded, numbers right-aligned) or CSV for tools.
//
// Usage:
//   Table t({"level", "rps", "p50 ms"});
//   t.AddRow({"c=1", "12.3", "80.1"});
//   std::cout << t.ToMarkdown();
//
// A value type; not synchronised.
#pragma once

#include <string>
#include <vector>

namespace potamoi::client::output {

class Table {
 public:
  explicit Table(std::vector<std::string> headers) : headers_(std::move(headers)) {}

  // Rows shorter than the header are padded with empty cells, longer ones cut.
  void AddRow(std::vector<std::string> cells);

  const std::vector<std::string>& headers() const { return headers_; }
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }

  // "| a | b |" rows under a "| --- | ---: |" rule; columns whose every non-empty cell
  // looks like a number are right-aligned.
  std::string ToMarkdown() const;
  // RFC 4180: cells with a comma, quote or newline are quoted, quotes doubled.
  std::string ToCsv() const;

 private:
  std::vector<std::string> headers_;
  std::vector<std::vector<std::string>> rows_;
};

// Fixed-point text for table cells: "12.35"; "n/a" for NaN or a negative value when
// `negative_is_undefined` (pycocotools' -1).
std::string FormatFixed(double value, int decimals, bool negative_is_undefined = false);

}  // namespace potamoi::client::output
