// ModelConfig: the model configuration stored as JSON in a model file's metadata
// (key "config"), parsed and validated. The schema mirrors
// tools/reference/potamoi_ref/config.py (SCHEMA and _check_consistency): every key is
// required, unknown keys are InvalidArgument naming the key, and values are type-checked.
// One ModelConfig describes every configuration (tiny, nano, t8, sa12, sa24, mhca,
// vision_only); the network is built from it with no per-configuration code.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "engine/post/box_decode.h"
#include "engine/post/color_check.h"
#include "engine/post/count_check.h"
#include "engine/post/position_check.h"
#include "engine/post/radar_check.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine {

struct ImageEncoderConfig {
  std::vector<int> layers;  // blocks per stage (4)
  std::vector<int> dims;    // channels per stage (4)
  float mlp_ratio = 4;
  std::vector<char> mixers;  // 'R' (RepMixer) or 'A' (attention) per stage
  std::vector<bool> repcpe;  // RepCPE before the stage's blocks
  int down_patch_size = 7, down_stride = 2, repmixer_kernel = 3, cpe_kernel = 7;
  int attn_head_dim = 32;
  float layer_scale_init = 1e-5f;
};

struct RadarEncoderConfig {
  std::vector<int> stem_dims;  // 2
  std::vector<int> dims;       // 4 (= image dims)
  std::vector<int> strides;    // [1, 2, 2, 2]
  // ARW's channel weights: "softmax" (the paper's, each ~1/C) or "scaled_softmax" (C x
  // softmax, mean 1: the paper's form shrinks the radar features ~1e-4, docs/model-format.md).
  std::string arw_channel_weights = "softmax";
};

struct TextEncoderConfig {
  int vocab_size = 0, embedding_size = 0, hidden_size = 0, num_attention_heads = 0;
  int intermediate_size = 0, num_hidden_layers = 0, max_position_embeddings = 0;
  int type_vocab_size = 0;
  float layer_norm_eps = 1e-12f;
  std::string hidden_act;  // "gelu_new"
  bool pooler = false;
};

struct MhscaConfig {
  std::string mode;        // "mhsca" or "mhca"
  std::vector<int> heads;  // per fused stage (image stages 2, 3, 4)
  int agent_size = 7;
};

struct PanConfig {
  std::string option;  // "A"
  int r4 = 0, n3 = 0, r3 = 0, p2 = 0, down2 = 0, p3 = 0, down3 = 0, p4 = 0, down4 = 0, p5 = 0;
  int repblock_n = 1;
};

struct RecHeadConfig {
  int reg_max = 16, nc = 1, c2 = 0, c3 = 0;
  float box_bias_init = 1;
  // NMS drops a box whose IoU with a better-scored one exceeds this; requests that name no
  // threshold get it. YOLOv8's 0.7 unless the model carries one calibrated on its validation
  // split (tools/reference/calibrate_nms.py).
  float nms_iou_threshold = 0.7f;
  // Requests that name no score threshold keep the boxes scoring above it: YOLOv8's
  // deployment 0.25 unless the model carries the one that maximises F1 at IoU 0.5 on its
  // validation split (tools/reference/calibrate_score.py).
  float score_threshold = 0.25f;
  // The nested-box suppression after NMS (engine/post/box_decode.h): on unless the model
  // carries rec_head.nested_factor 1; values chosen for the shipped model on val-b
  // (docs/engine.md), overridden by rec_head.nested_factor / nested_cover /
  // nested_area_ratio / nested_score_ratio.
  post::NestedSuppression nested{.factor = 0.6f};
  // The radar check's values (engine/post/radar_check.h): the defaults, chosen for the
  // shipped model, unless the model carries its own (rec_head.radar_mismatch_factor,
  // radar_velocity_tolerance_mps, radar_order_factor, radar_order_candidate_ratio; chosen
  // with tools/reference/radar_check.py --sweep).
  post::RadarCheckParams radar_check;
  // The position check's (engine/post/position_check.h), likewise (rec_head.
  // position_mismatch_factor, position_order_factor, position_order_candidate_ratio;
  // chosen with tools/reference/position_check.py --sweep).
  post::PositionCheckParams position_check;
  // The colour check's (engine/post/color_check.h), likewise (rec_head.color_mismatch_factor,
  // color_share_ratio, color_min_share, color_candidate_ratio; chosen with
  // tools/reference/color_check.py --sweep).
  post::ColorCheckParams color_check;
  // The count check's (engine/post/count_check.h), likewise (rec_head.count_beyond_factor;
  // chosen with tools/reference/count_check.py --sweep).
  post::CountCheckParams count_check;
};

struct ResHeadConfig {
  int cm_out_ch = 0;
  std::vector<int> cm_bins, arm_out_chs, seg_head_inter_chs;
  int num_classes = 2;
  // A pixel is foreground when its foreground softmax probability exceeds this (two
  // classes only). 0.5 is the argmax; a model whose probabilities are skewed carries the
  // threshold calibrated on its validation split (tools/reference/calibrate_mask.py).
  float mask_threshold = 0.5f;
};

struct ModelConfig {
  std::string name;
  int input_h = 0, input_w = 0;
  std::string resize;
  std::array<float, 3> image_mean{}, image_std{};
  std::string rvp_norm_mode;
  std::array<float, 3> rvp_mean{}, rvp_std{};
  int max_tokens = 0;
  bool vision_only = false;
  ImageEncoderConfig image;
  RadarEncoderConfig radar;
  TextEncoderConfig text;
  MhscaConfig mhsca;
  PanConfig pan;
  RecHeadConfig rec;
  ResHeadConfig res;
};

// InvalidArgument naming the key for unknown / missing / ill-typed keys and for
// inconsistent values.
absl::StatusOr<ModelConfig> ParseModelConfig(const nlohmann::json& j);
absl::StatusOr<ModelConfig> ParseModelConfig(const std::string& json_text);

}  // namespace potamoi::engine
