// WaterVG-format samples in memory: the types shared by the synthetic generator, the
// client (eval, stream), the tools and the tests. The on-disk format is specified in
// docs/dataset.md; dataset_io.h reads and writes it, rle.h encodes masks.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "data/rle.h"

namespace potamoi::data {

// Categories in WaterScenes label order; kRubbish exists only in WaterVG.
enum class Category { kPier, kBuoy, kSailor, kShip, kBoat, kPleasureBoat, kKayak, kRubbish };
enum class SentencePattern { kStatementEgocentric, kStatementImperative, kQuestion, kExclamation };
enum class QueryType { kExactFeatures, kPartialFeatures, kNumber, kCategory };
enum class Waterway { kCanal, kRiver, kLake, kMoat };
enum class Lighting { kDay, kDusk, kNight, kFog };
enum class Split { kTrain, kVal, kTest };
enum class SizeClass { kSmall, kMedium, kLarge };
enum class Motion { kApproaching, kMovingAway, kStationary, kCrossing };
enum class ImageRegion { kLeft, kCenter, kRight };
enum class Superlative { kNone, kNearest, kFarthest, kFastest, kLeftmost, kRightmost };

inline constexpr int kNumCategories = 8;

// Lowercase snake_case names as written in annotation JSON ("pleasure_boat",
// "statement_egocentric", ...). Parse* return std::nullopt for an unknown name.
std::string_view Name(Category v);
std::string_view Name(SentencePattern v);
std::string_view Name(QueryType v);
std::string_view Name(Waterway v);
std::string_view Name(Lighting v);
std::string_view Name(Split v);
std::string_view Name(SizeClass v);
std::string_view Name(Motion v);
std::string_view Name(ImageRegion v);
std::string_view Name(Superlative v);
template <typename Enum>
std::optional<Enum> Parse(std::string_view name);

// One radar return, WaterScenes CSV columns (docs/dataset.md has units and signs).
struct RadarPoint {
  double timestamp = 0;
  float range = 0, doppler = 0, azimuth = 0, elevation = 0, power = 0;
  float x = 0, y = 0, z = 0;  // radar frame: x right, y down, z forward
  float comp_height = 0, comp_velocity = 0;
  float u = -1, v = -1;  // image pixel, -1 when outside the image
  int label = -1;        // Category index, -1 = clutter
  int instance = -1;     // object instance in the frame, -1 = clutter

  bool operator==(const RadarPoint&) const = default;
};

// WaterScenes calibration: radar->camera extrinsic and camera projection, row-major.
struct Calibration {
  std::array<double, 16> t_camera_radar{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::array<double, 12> projection{};  // [K | 0]
  // Projects a radar-frame point: uvw = P * T * [x y z 1], depth = uvw[2]. Sets *depth
  // always and *u = uvw[0] / depth, *v = uvw[1] / depth only when depth > 0 (any output may
  // be null). Returns false when the point is not in front of the camera (depth <= 0).
  // Defined in calibration.cc; calibration.h has the file format and pixel helpers.
  bool Project(double x, double y, double z, double* u, double* v, double* depth) const;

  bool operator==(const Calibration&) const = default;
};

// Box in original-image pixels, [x1, y1, x2, y2) with exclusive far edges.
using BoxXyxy = std::array<float, 4>;

struct Target {
  int instance = -1;
  Category category = Category::kBoat;
  BoxXyxy box{};
  RleMask mask;

  bool operator==(const Target&) const = default;
};

// A scene object as generated, kept in the annotation so the ground truth can be re-checked.
struct SceneObject {
  int instance = -1;
  Category category = Category::kBoat;
  std::string color;  // "red", "white", ...
  SizeClass size = SizeClass::kMedium;
  float distance_m = 0, bearing_deg = 0;
  float radial_velocity_mps = 0;  // negative = approaching
  float speed_mps = 0;
  Motion motion = Motion::kStationary;
  ImageRegion image_region = ImageRegion::kCenter;
  BoxXyxy box{};
  bool visible = true;

  bool operator==(const SceneObject&) const = default;
};

// The structured query a synthetic prompt was rendered from. Unset filters match all.
struct Query {
  std::optional<Category> category;
  std::optional<std::string> color;
  std::optional<SizeClass> size;
  std::optional<ImageRegion> image_region;
  std::optional<Motion> motion;
  std::optional<float> max_distance_m, min_distance_m, min_speed_mps;
  Superlative superlative = Superlative::kNone;
  int count = 0;  // 0 = all matching objects; k > 0 = the k best by the superlative

  bool operator==(const Query&) const = default;
};

struct Annotation {
  std::string id;     // sample id
  std::string frame;  // frame id of image/radar/calib files
  Split split = Split::kTrain;
  std::string prompt;
  SentencePattern sentence_pattern = SentencePattern::kStatementEgocentric;
  QueryType query_type = QueryType::kCategory;
  Waterway waterway = Waterway::kRiver;
  Lighting lighting = Lighting::kDay;
  int image_height = 0, image_width = 0;
  std::vector<Target> targets;
  RleMask mask;                      // union of the target masks
  std::vector<SceneObject> objects;  // empty when the source has none
  std::optional<Query> query;

  bool operator==(const Annotation&) const = default;
};

struct DatasetInfo {
  std::string format = "watervg-1";
  std::string generator;
  uint64_t seed = 0;
  int image_width = 0, image_height = 0;
  int num_samples = 0;

  bool operator==(const DatasetInfo&) const = default;
};

}  // namespace potamoi::data
