// Network: the modules of one Potamoi model, built from a ModelConfig and a WeightFile
// (internal to engine/model; Model owns one, Sessions run it). Immutable after Build.
#pragma once

#include <array>
#include <memory>
#include <optional>

#include "absl/status/statusor.h"
#include "engine/model/albert.h"
#include "engine/model/arw.h"
#include "engine/model/config.h"
#include "engine/model/fastvit.h"
#include "engine/model/fusion.h"
#include "engine/model/pan.h"
#include "engine/model/radar_encoder.h"
#include "engine/model/rec_head.h"
#include "engine/model/res_head.h"

namespace potamoi::engine {

// 0-based image stages fused with radar and text (paper stages 2-4).
inline constexpr std::array<int, 3> kFusedStages = {1, 2, 3};

struct Network {
  static absl::StatusOr<std::unique_ptr<Network>> Build(const ModelConfig& cfg,
                                                        const WeightFile& w);

  ModelConfig cfg;
  FastVit image;
  std::optional<RadarEncoder> radar;  // absent when vision_only
  std::array<Arw, 3> arw;             // valid with radar
  Albert text;
  std::array<std::unique_ptr<TextFusion>, 3> fusion;
  Pan pan;
  std::array<RecHead, 4> rec;
  ResHead res;
};

}  // namespace potamoi::engine
