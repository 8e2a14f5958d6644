// Locale-independent number <-> text used by every dataset file writer and reader.
// Formatting gives the shortest decimal that parses back to the identical value
// (std::to_chars), so files round-trip exactly and are byte-deterministic.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace potamoi::data::internal {

std::string FormatDouble(double v);
std::string FormatFloat(float v);
// The double whose shortest text equals FormatFloat(v): lets a float go through JSON (which
// stores doubles) as "0.1" rather than "0.10000000149011612", and back to the same float.
double FloatAsShortDouble(float v);

// Whole-string parse of a finite number; std::nullopt on any junk, overflow, inf or nan.
// A leading '+' is accepted.
std::optional<double> ParseDouble(std::string_view s);
std::optional<float> ParseFloat(std::string_view s);

}  // namespace potamoi::data::internal
