#include "engine/post/position_check.h"

#include <array>

#include "engine/post/prompt_words.h"

namespace potamoi::engine::post {
namespace {

struct SidePhrase {
  Words words;
  ImageSide side;
};

const std::array<SidePhrase, 16> kSidePhrases = {{
    {{"on", "the", "left"}, ImageSide::kLeft},
    {{"on", "our", "left"}, ImageSide::kLeft},
    {{"to", "the", "left"}, ImageSide::kLeft},
    {{"to", "our", "left"}, ImageSide::kLeft},
    {{"in", "the", "left"}, ImageSide::kLeft},
    {{"on", "the", "right"}, ImageSide::kRight},
    {{"on", "our", "right"}, ImageSide::kRight},
    {{"to", "the", "right"}, ImageSide::kRight},
    {{"to", "our", "right"}, ImageSide::kRight},
    {{"in", "the", "right"}, ImageSide::kRight},
    {{"in", "the", "middle"}, ImageSide::kCenter},
    {{"in", "the", "center"}, ImageSide::kCenter},
    {{"in", "the", "centre"}, ImageSide::kCenter},
    {{"straight", "ahead"}, ImageSide::kCenter},
    {{"dead", "ahead"}, ImageSide::kCenter},
    {{"directly", "ahead"}, ImageSide::kCenter},
}};

bool NamesTheView(const PromptTokens& t, size_t i) {
  if (!WordIs(t, i, "the") && !WordIs(t, i, "our")) return false;
  for (std::string_view w : {"view", "image", "frame", "picture", "screen", "camera", "scene"})
    if (WordIs(t, i + 1, w)) return true;
  return false;
}

// The phrase at t[i, end) is about the frame, not relative to something named after "of"
// ("to the left of the bridge"); "left side", "left part", "left half" may come between.
bool AboutTheFrame(const PromptTokens& t, size_t end) {
  size_t i = end;
  if (WordIs(t, i, "hand")) ++i;  // "left-hand side"
  if (WordIs(t, i, "side") || WordIs(t, i, "part") || WordIs(t, i, "half")) ++i;
  return !WordIs(t, i, "of") || NamesTheView(t, i + 1);
}

ImageSide ParseSide(const PromptTokens& t) {
  ImageSide found = ImageSide::kNone;
  for (size_t i = 0; i < t.size(); ++i) {
    for (const SidePhrase& p : kSidePhrases) {
      if (!WordsAt(t, i, p.words) || WordsBefore(t, i, {"not"})) continue;
      if (!AboutTheFrame(t, i + p.words.size())) continue;
      if (found != ImageSide::kNone && found != p.side) return ImageSide::kNone;
      found = p.side;
    }
  }
  return found;
}

void ParseOrder(const PromptTokens& t, PositionConstraints* c) {
  for (size_t i = 0; i < t.size(); ++i) {
    SideOrder order = SideOrder::kNone;
    const std::string& w = t[i].word;
    if (w == "leftmost" || (w == "left" && WordIs(t, i + 1, "most"))) order = SideOrder::kLeftmost;
    if (w == "rightmost" || (w == "right" && WordIs(t, i + 1, "most")))
      order = SideOrder::kRightmost;
    if (order == SideOrder::kNone) continue;
    c->order = order;
    const int count = i > 0 ? CountWord(t[i - 1]) : 0;
    c->order_count = count > 0 ? count : 1;
    return;
  }
}

bool Contradicts(ImageSide wanted, const PositionAnswer& a, float frame_width) {
  return wanted != ImageSide::kNone && SideOf(0.5f * (a.x1 + a.x2), frame_width) != wanted;
}

}  // namespace

PositionConstraints ParsePositionConstraints(std::string_view prompt) {
  const PromptTokens tokens = LexPrompt(prompt);
  PositionConstraints c;
  c.side = ParseSide(tokens);
  ParseOrder(tokens, &c);
  return c;
}

ImageSide SideOf(float center_x, float frame_width) {
  if (center_x < frame_width / 3) return ImageSide::kLeft;
  if (center_x >= 2 * frame_width / 3) return ImageSide::kRight;
  return ImageSide::kCenter;
}

std::vector<PositionVerdict> CheckPositions(const PositionConstraints& constraints,
                                            std::span<const PositionAnswer> targets,
                                            float frame_width, const PositionCheckParams& params) {
  const size_t n = targets.size();
  std::vector<PositionVerdict> v(n);
  std::vector<float> scores(n);
  for (size_t i = 0; i < n; ++i) {
    scores[i] = targets[i].score;
    v[i].mismatch = Contradicts(constraints.side, targets[i], frame_width);
    if (v[i].mismatch) v[i].factor = params.mismatch_factor;
  }
  if (constraints.order == SideOrder::kNone) return v;
  const bool leftmost = constraints.order == SideOrder::kLeftmost;
  LowerOutsideOrder(
      scores, constraints.order_count, params.order_factor, params.order_candidate_ratio,
      [](size_t) { return true; },
      [&](size_t a, size_t b) {
        const float ca = targets[a].x1 + targets[a].x2, cb = targets[b].x1 + targets[b].x2;
        return leftmost ? ca < cb : ca > cb;
      },
      std::span<PositionVerdict>(v));
  return v;
}

}  // namespace potamoi::engine::post
