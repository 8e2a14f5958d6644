#include "engine/post/position_check.h"

#include <array>
#include <string>

#include "engine/post/prompt_words.h"

namespace potamoi::engine::post {
namespace {

// The side a word names: port and starboard are the vessel's left and right, the
// camera's too when it looks ahead, as a USV's bow camera does.
ImageSide SideWord(const PromptToken& t, bool* lateral) {
  const std::string& w = t.word;
  *lateral = true;
  if (w == "left" || w == "port") return ImageSide::kLeft;
  if (w == "right" || w == "starboard") return ImageSide::kRight;
  *lateral = false;
  if (w == "middle" || w == "center" || w == "centre") return ImageSide::kCenter;
  return ImageSide::kNone;
}

const std::array<Words, 7> kLateral = {Words{"on", "the"}, Words{"on", "our"}, Words{"to", "the"},
                                       Words{"to", "our"}, Words{"in", "the"}, Words{"off", "the"},
                                       Words{"off", "our"}};

// The words before a side word that make it a place: "on the left", "to our right",
// "on the far left", "in the middle". Port and starboard, also nouns of harbours, need
// "our" ("off our port bow"), a following side / bow / beam ("on the starboard side") or
// "to" alone ("the ship to port"). Returns where the phrase starts, or npos.
size_t PhraseStart(const PromptTokens& t, size_t side_at, bool lateral) {
  constexpr size_t kNone = std::string::npos;
  if (!lateral) return WordsBefore(t, side_at, {"in", "the"}) ? side_at - 2 : kNone;
  const bool nautical = WordIs(t, side_at, "port") || WordIs(t, side_at, "starboard");
  size_t end = side_at;
  if (!nautical && end > 0 && WordIs(t, end - 1, "far")) --end;  // "on the far left"
  if (nautical && WordsBefore(t, end, {"to"})) return end - 1;   // "to port"
  for (Words w : kLateral) {
    if (!WordsBefore(t, end, w)) continue;
    const bool ours = *(w.begin() + 1) == "our";
    const bool part_of_us = WordIs(t, side_at + 1, "side") || WordIs(t, side_at + 1, "bow") ||
                            WordIs(t, side_at + 1, "beam");
    if (nautical && (*w.begin() == "in" || !(ours || part_of_us))) return kNone;
    return end - w.size();
  }
  return kNone;
}

// t[i...] after "of" names the view or ourselves ("of the view", "of us", "of our bow"):
// the frame's side, not another object's.
bool OursOrTheView(const PromptTokens& t, size_t i) {
  if (WordIs(t, i, "us") || WordIs(t, i, "me") || WordIs(t, i, "our")) return true;
  if (!WordIs(t, i, "the")) return false;
  for (std::string_view w : {"view", "image", "frame", "picture", "screen", "camera", "scene"})
    if (WordIs(t, i + 1, w)) return true;
  return false;
}

// The phrase ending before t[end] is about the frame, not relative to something named
// after "of" ("to the left of the bridge"); "side", "part", "half", "bow", "beam" may
// come between ("the left side of the view", "off the port bow").
bool AboutTheFrame(const PromptTokens& t, size_t end) {
  size_t i = end;
  if (WordIs(t, i, "hand")) ++i;  // "left-hand side"
  for (std::string_view w : {"side", "part", "half", "bow", "beam"}) {
    if (WordIs(t, i, w)) {
      ++i;
      break;
    }
  }
  return !WordIs(t, i, "of") || OursOrTheView(t, i + 1);
}

ImageSide ParseSide(const PromptTokens& t) {
  ImageSide found = ImageSide::kNone;
  const auto add = [&found](ImageSide side) {
    if (found != ImageSide::kNone && found != side) return false;  // they disagree
    found = side;
    return true;
  };
  for (size_t i = 0; i < t.size(); ++i) {
    if (WordIs(t, i, "ahead") && i > 0 &&
        (WordIs(t, i - 1, "straight") || WordIs(t, i - 1, "dead") ||
         WordIs(t, i - 1, "directly"))) {
      if (!WordsBefore(t, i - 1, {"not"}) && AboutTheFrame(t, i + 1) && !add(ImageSide::kCenter))
        return ImageSide::kNone;
      continue;
    }
    bool lateral = false;
    const ImageSide side = SideWord(t[i], &lateral);
    if (side == ImageSide::kNone) continue;
    const size_t start = PhraseStart(t, i, lateral);
    if (start == std::string::npos || WordsBefore(t, start, {"not"})) continue;
    // "farthest to the left" is an order (ParseOrder), not the left third.
    if (WordsBefore(t, start, {"farthest"}) || WordsBefore(t, start, {"furthest"})) continue;
    if (AboutTheFrame(t, i + 1) && !add(side)) return ImageSide::kNone;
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
    if (w == "farthest" || w == "furthest") {  // "the furthest left", "farthest to the right"
      const size_t side = WordsAt(t, i + 1, {"to", "the"}) ? i + 3 : i + 1;
      if (WordIs(t, side, "left")) order = SideOrder::kLeftmost;
      if (WordIs(t, side, "right")) order = SideOrder::kRightmost;
    }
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
  for (size_t i = 0; i < n; ++i) {
    v[i].mismatch = Contradicts(constraints.side, targets[i], frame_width);
    if (v[i].mismatch) v[i].factor = params.mismatch_factor;
  }
  if (constraints.order == SideOrder::kNone) return v;
  const bool leftmost = constraints.order == SideOrder::kLeftmost;
  LowerOutsideOrder(
      constraints.order_count, params.order_factor, params.order_candidate_ratio,
      [&](size_t i) { return targets[i].score; }, [](size_t) { return true; },
      [&](size_t a, size_t b) {
        const float ca = targets[a].x1 + targets[a].x2, cb = targets[b].x1 + targets[b].x2;
        return leftmost ? ca < cb : ca > cb;
      },
      std::span<PositionVerdict>(v));
  return v;
}

}  // namespace potamoi::engine::post
