// Name / Parse for the enums in sample.h. The names are the JSON spellings in
// docs/dataset.md; each table is indexed by the enum's underlying value.
#include <array>
#include <optional>
#include <string_view>

#include "data/sample.h"

namespace potamoi::data {
namespace {

constexpr std::array<std::string_view, 8> kCategoryNames = {
    "pier", "buoy", "sailor", "ship", "boat", "pleasure_boat", "kayak", "rubbish"};
constexpr std::array<std::string_view, 4> kSentencePatternNames = {
    "statement_egocentric", "statement_imperative", "question", "exclamation"};
constexpr std::array<std::string_view, 4> kQueryTypeNames = {"exact_features", "partial_features",
                                                             "number", "category"};
constexpr std::array<std::string_view, 4> kWaterwayNames = {"canal", "river", "lake", "moat"};
constexpr std::array<std::string_view, 4> kLightingNames = {"day", "dusk", "night", "fog"};
constexpr std::array<std::string_view, 3> kSplitNames = {"train", "val", "test"};
constexpr std::array<std::string_view, 3> kSizeClassNames = {"small", "medium", "large"};
constexpr std::array<std::string_view, 4> kMotionNames = {"approaching", "moving_away",
                                                          "stationary", "crossing"};
constexpr std::array<std::string_view, 3> kImageRegionNames = {"left", "center", "right"};
constexpr std::array<std::string_view, 6> kSuperlativeNames = {"none",    "nearest",  "farthest",
                                                               "fastest", "leftmost", "rightmost"};
static_assert(kCategoryNames.size() == kNumCategories);

template <typename Enum>
struct Names;
template <>
struct Names<Category> {
  static constexpr const auto& kTable = kCategoryNames;
};
template <>
struct Names<SentencePattern> {
  static constexpr const auto& kTable = kSentencePatternNames;
};
template <>
struct Names<QueryType> {
  static constexpr const auto& kTable = kQueryTypeNames;
};
template <>
struct Names<Waterway> {
  static constexpr const auto& kTable = kWaterwayNames;
};
template <>
struct Names<Lighting> {
  static constexpr const auto& kTable = kLightingNames;
};
template <>
struct Names<Split> {
  static constexpr const auto& kTable = kSplitNames;
};
template <>
struct Names<SizeClass> {
  static constexpr const auto& kTable = kSizeClassNames;
};
template <>
struct Names<Motion> {
  static constexpr const auto& kTable = kMotionNames;
};
template <>
struct Names<ImageRegion> {
  static constexpr const auto& kTable = kImageRegionNames;
};
template <>
struct Names<Superlative> {
  static constexpr const auto& kTable = kSuperlativeNames;
};

template <typename Enum>
std::string_view NameOf(Enum v) {
  const auto i = static_cast<size_t>(v);
  const auto& table = Names<Enum>::kTable;
  return i < table.size() ? table[i] : std::string_view("unknown");
}

}  // namespace

std::string_view Name(Category v) { return NameOf(v); }
std::string_view Name(SentencePattern v) { return NameOf(v); }
std::string_view Name(QueryType v) { return NameOf(v); }
std::string_view Name(Waterway v) { return NameOf(v); }
std::string_view Name(Lighting v) { return NameOf(v); }
std::string_view Name(Split v) { return NameOf(v); }
std::string_view Name(SizeClass v) { return NameOf(v); }
std::string_view Name(Motion v) { return NameOf(v); }
std::string_view Name(ImageRegion v) { return NameOf(v); }
std::string_view Name(Superlative v) { return NameOf(v); }

template <typename Enum>
std::optional<Enum> Parse(std::string_view name) {
  const auto& table = Names<Enum>::kTable;
  for (size_t i = 0; i < table.size(); ++i) {
    if (table[i] == name) return static_cast<Enum>(i);
  }
  return std::nullopt;
}

// The only instantiations; sample.h declares the template without a definition.
template std::optional<Category> Parse<Category>(std::string_view);
template std::optional<SentencePattern> Parse<SentencePattern>(std::string_view);
template std::optional<QueryType> Parse<QueryType>(std::string_view);
template std::optional<Waterway> Parse<Waterway>(std::string_view);
template std::optional<Lighting> Parse<Lighting>(std::string_view);
template std::optional<Split> Parse<Split>(std::string_view);
template std::optional<SizeClass> Parse<SizeClass>(std::string_view);
template std::optional<Motion> Parse<Motion>(std::string_view);
template std::optional<ImageRegion> Parse<ImageRegion>(std::string_view);
template std::optional<Superlative> Parse<Superlative>(std::string_view);

}  // namespace potamoi::data
