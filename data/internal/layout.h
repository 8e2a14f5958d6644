// File names inside a dataset root (docs/dataset.md "Layout"), in one place.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <string_view>

namespace potamoi::data::internal {

inline constexpr std::string_view kInfoFile = "dataset.json";
inline constexpr std::array<std::string_view, 5> kSubdirs = {"image", "radar", "calib",
                                                             "annotations", "splits"};

inline std::filesystem::path ImageFile(const std::filesystem::path& root, std::string_view id) {
  return root / "image" / (std::string(id) + ".jpg");
}
inline std::filesystem::path RadarFile(const std::filesystem::path& root, std::string_view id) {
  return root / "radar" / (std::string(id) + ".csv");
}
inline std::filesystem::path CalibFile(const std::filesystem::path& root, std::string_view id) {
  return root / "calib" / (std::string(id) + ".txt");
}
inline std::filesystem::path AnnotationFile(const std::filesystem::path& root,
                                            std::string_view id) {
  return root / "annotations" / (std::string(id) + ".json");
}
// split_name: "train", "val" or "test".
inline std::filesystem::path SplitFile(const std::filesystem::path& root,
                                       std::string_view split_name) {
  return root / "splits" / (std::string(split_name) + ".txt");
}

}  // namespace potamoi::data::internal
