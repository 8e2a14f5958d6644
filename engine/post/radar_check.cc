#include "engine/post/radar_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "engine/post/prompt_words.h"

namespace potamoi::engine::post {
namespace {

// Metres per unit of the length word t[i] (m, metres, km, ...), else 0.
float LengthUnit(const PromptTokens& t, size_t i) {
  if (i >= t.size()) return 0;
  const std::string& w = t[i].word;
  if (w == "m" || w == "meter" || w == "meters" || w == "metre" || w == "metres") return 1;
  if (w == "km" || w == "kilometer" || w == "kilometers" || w == "kilometre" || w == "kilometres")
    return 1000;
  return 0;
}

// Metres per unit when t[i] is a distance unit, else 0 ("m per second" is a speed).
float MetresPerUnit(const PromptTokens& t, size_t i) {
  return WordIs(t, i + 1, "per") ? 0 : LengthUnit(t, i);
}

// Metres per second per unit when t[i] starts a speed unit, else 0.
float MpsPerUnit(const PromptTokens& t, size_t i) {
  if (WordIs(t, i, "m/s") || WordIs(t, i, "mps")) return 1;
  if (WordIs(t, i, "km/h") || WordIs(t, i, "kph")) return 1 / 3.6f;
  for (std::string_view knot : {"knot", "knots", "kn", "kt", "kts"}) {
    if (WordIs(t, i, knot)) return 0.5144f;
  }
  const float length = LengthUnit(t, i);
  if (length == 1 && WordsAt(t, i + 1, {"per", "second"})) return 1;
  if (length == 1000 && WordsAt(t, i + 1, {"per", "hour"})) return 1 / 3.6f;
  return 0;
}

const std::array<Words, 8> kFaster = {Words{"faster", "than"}, Words{"quicker", "than"},
                                      Words{"more", "than"},   Words{"greater", "than"},
                                      Words{"above"},          Words{"over"},
                                      Words{"at", "least"},    Words{"exceeding"}};

// "faster than 2 m/s", "at a speed above 5 knots": the lower bound of the speed.
void ParseSpeed(const PromptTokens& t, RadarConstraints* c) {
  for (size_t i = 0; i < t.size(); ++i) {
    if (!t[i].number() || !AnyBefore(t, i, kFaster)) continue;
    if (const float u = MpsPerUnit(t, i + 1); u > 0) c->min_speed_mps = t[i].value * u;
  }
}

// Checked before the plain bounds: "no less than 30 m" is a lower bound.
const std::array<Words, 4> kNegatedUpper = {
    Words{"no", "less", "than"}, Words{"not", "less", "than"}, Words{"no", "closer", "than"},
    Words{"no", "nearer", "than"}};
const std::array<Words, 11> kUpper = {Words{"within"},
                                      Words{"less", "than"},
                                      Words{"closer", "than"},
                                      Words{"nearer", "than"},
                                      Words{"no", "more", "than"},
                                      Words{"not", "more", "than"},
                                      Words{"no", "farther", "than"},
                                      Words{"no", "further", "than"},
                                      Words{"under"},
                                      Words{"at", "most"},
                                      Words{"up", "to"}};
const std::array<Words, 7> kLower = {Words{"farther", "than"}, Words{"further", "than"},
                                     Words{"more", "than"},    Words{"greater", "than"},
                                     Words{"beyond"},          Words{"over"},
                                     Words{"at", "least"}};

void ParseDistances(const PromptTokens& t, RadarConstraints* c) {
  for (size_t i = 0; i < t.size(); ++i) {
    if (!t[i].number()) continue;
    // "between 20 and 40 meters", "20 to 40 m"
    if (i + 3 < t.size() && t[i + 2].number() &&
        ((WordIs(t, i + 1, "and") && WordsBefore(t, i, {"between"})) || WordIs(t, i + 1, "to"))) {
      if (const float u = MetresPerUnit(t, i + 3); u > 0) {
        c->min_range_m = std::min(t[i].value, t[i + 2].value) * u;
        c->max_range_m = std::max(t[i].value, t[i + 2].value) * u;
        i += 3;
        continue;
      }
    }
    const float u = MetresPerUnit(t, i + 1);
    if (u == 0) continue;
    const float metres = t[i].value * u;
    if (AnyBefore(t, i, kNegatedUpper)) {
      c->min_range_m = metres;
    } else if (AnyBefore(t, i, kUpper)) {
      c->max_range_m = metres;
    } else if (AnyBefore(t, i, kLower)) {
      c->min_range_m = metres;
    }
  }
}

struct MotionPhrase {
  Words words;
  MotionConstraint motion;
};

const std::array<MotionPhrase, 35> kMotionPhrases = {{
    {{"stationary"}, MotionConstraint::kStationary},
    {{"not", "moving"}, MotionConstraint::kStationary},
    {{"standing", "still"}, MotionConstraint::kStationary},
    {{"at", "rest"}, MotionConstraint::kStationary},
    {{"static"}, MotionConstraint::kStationary},
    {{"motionless"}, MotionConstraint::kStationary},
    {{"anchored"}, MotionConstraint::kStationary},
    {{"moored"}, MotionConstraint::kStationary},
    {{"approaching"}, MotionConstraint::kApproaching},
    {{"coming", "toward", "us"}, MotionConstraint::kApproaching},
    {{"coming", "towards", "us"}, MotionConstraint::kApproaching},
    {{"heading", "toward", "us"}, MotionConstraint::kApproaching},
    {{"heading", "towards", "us"}, MotionConstraint::kApproaching},
    {{"moving", "toward", "us"}, MotionConstraint::kApproaching},
    {{"moving", "towards", "us"}, MotionConstraint::kApproaching},
    {{"moving", "closer"}, MotionConstraint::kApproaching},
    {{"coming", "closer"}, MotionConstraint::kApproaching},
    {{"heading", "our", "way"}, MotionConstraint::kApproaching},
    {{"coming", "our", "way"}, MotionConstraint::kApproaching},
    {{"coming", "at", "us"}, MotionConstraint::kApproaching},
    {{"heading", "for", "us"}, MotionConstraint::kApproaching},
    {{"closing", "in"}, MotionConstraint::kApproaching},
    {{"moving", "away"}, MotionConstraint::kMovingAway},
    {{"heading", "away"}, MotionConstraint::kMovingAway},
    {{"sailing", "away"}, MotionConstraint::kMovingAway},
    {{"going", "away"}, MotionConstraint::kMovingAway},
    {{"receding"}, MotionConstraint::kMovingAway},
    {{"crossing"}, MotionConstraint::kCrossing},
    {{"across", "our", "bow"}, MotionConstraint::kCrossing},
    {{"across", "the", "bow"}, MotionConstraint::kCrossing},
    {{"across", "our", "path"}, MotionConstraint::kCrossing},
    {{"across", "our", "course"}, MotionConstraint::kCrossing},
    {{"cross", "our", "bow"}, MotionConstraint::kCrossing},
    {{"cross", "our", "path"}, MotionConstraint::kCrossing},
    {{"crosses", "our", "path"}, MotionConstraint::kCrossing},
}};

bool Article(const PromptTokens& t, size_t i) {
  return WordIs(t, i, "the") || WordIs(t, i, "a") || WordIs(t, i, "an");
}
bool AfterArticle(const PromptTokens& t, size_t i) { return i > 0 && Article(t, i - 1); }

// One motion, or none when the prompt names none or several that disagree. A directional
// phrase right after "not" ("not moving closer") is not a motion of its own.
MotionConstraint ParseMotion(const PromptTokens& t) {
  MotionConstraint found = MotionConstraint::kNone;
  for (size_t i = 0; i < t.size(); ++i) {
    for (const MotionPhrase& p : kMotionPhrases) {
      if (!WordsAt(t, i, p.words)) continue;
      if (p.motion != MotionConstraint::kStationary && WordsBefore(t, i, {"not"})) continue;
      // "approaching the bridge" is not approaching us.
      if (p.words.size() == 1 && p.motion == MotionConstraint::kApproaching && Article(t, i + 1))
        continue;
      // "waiting at the crossing" names a place; "the crossing boat" a motion.
      if (p.words.size() == 1 && p.motion == MotionConstraint::kCrossing && AfterArticle(t, i) &&
          TargetNounNumber(i + 1 < t.size() ? t[i + 1].word : "") == 0)
        continue;
      if (found != MotionConstraint::kNone && found != p.motion) return MotionConstraint::kNone;
      found = p.motion;
    }
  }
  return found;
}

void ParseOrder(const PromptTokens& t, RadarConstraints* c) {
  for (size_t i = 0; i < t.size(); ++i) {
    RangeOrder order = RangeOrder::kNone;
    size_t first = i, last = i;  // the superlative's words
    const std::string& w = t[i].word;
    if (w == "nearest" || w == "closest") order = RangeOrder::kNearest;
    if (w == "farthest" || w == "furthest") order = RangeOrder::kFarthest;
    if (w == "fastest" || w == "quickest" || w == "speediest") order = RangeOrder::kFastest;
    if (w == "most" && WordIs(t, i + 1, "distant")) {
      order = RangeOrder::kFarthest;
      last = i + 1;
    }
    if (order == RangeOrder::kNone) continue;
    // "the boat nearest to the bridge" orders by another distance than the radar's.
    // "farthest left" is a place in the frame (position_check.h), not a range.
    if (WordIs(t, last + 1, "to") || WordIs(t, last + 1, "from") || WordIs(t, last + 1, "left") ||
        WordIs(t, last + 1, "right"))
      continue;
    c->order = order;
    const int count = first > 0 ? CountWord(t[first - 1]) : 0;
    c->order_count = count > 0 ? count : 1;
    return;
  }
}

bool Contradicts(const RadarConstraints& c, const RadarAnswer& a, const RadarCheckParams& p) {
  const float tolerance = p.velocity_tolerance_mps;
  if (a.point_count <= 0) return false;
  if (c.max_range_m >= 0 && a.range_m > c.max_range_m) return true;
  if (c.min_range_m >= 0 && a.range_m < c.min_range_m) return true;
  switch (c.motion) {
    case MotionConstraint::kApproaching:
      return a.velocity_mps > -tolerance;
    case MotionConstraint::kMovingAway:
      return a.velocity_mps < tolerance;
    case MotionConstraint::kStationary:
      return std::abs(a.velocity_mps) >= tolerance;
    case MotionConstraint::kCrossing:
      return std::abs(a.velocity_mps) > p.crossing_max_radial_mps;
    case MotionConstraint::kNone:
      break;
  }
  return false;
}

}  // namespace

RadarConstraints ParseRadarConstraints(std::string_view prompt) {
  const PromptTokens tokens = LexPrompt(prompt);
  RadarConstraints c;
  ParseDistances(tokens, &c);
  ParseSpeed(tokens, &c);
  c.motion = ParseMotion(tokens);
  ParseOrder(tokens, &c);
  return c;
}

std::vector<RadarVerdict> CheckRadarAnswers(const RadarConstraints& constraints,
                                            std::span<const RadarAnswer> targets,
                                            const RadarCheckParams& params) {
  const size_t n = targets.size();
  std::vector<RadarVerdict> v(n);
  const bool wants_speed =
      constraints.min_speed_mps >= 0 || constraints.order == RangeOrder::kFastest;
  for (size_t i = 0; i < n; ++i) {
    const RadarAnswer& a = targets[i];
    if (Contradicts(constraints, a, params)) {
      v[i].mismatch = true;
      v[i].factor = params.mismatch_factor;
    } else if (wants_speed && a.point_count > 0 &&
               std::abs(a.velocity_mps) < params.velocity_tolerance_mps) {
      v[i].mismatch = true;
      v[i].factor = params.slow_factor;
    }
  }
  if (constraints.order == RangeOrder::kNone) return v;
  const RangeOrder order = constraints.order;
  LowerOutsideOrder(
      constraints.order_count, params.order_factor, params.order_candidate_ratio,
      [&](size_t i) { return targets[i].score; },
      [&](size_t i) { return targets[i].point_count > 0; },
      [&](size_t a, size_t b) {
        const RadarAnswer &x = targets[a], &y = targets[b];
        if (order == RangeOrder::kNearest) return x.range_m < y.range_m;
        if (order == RangeOrder::kFarthest) return x.range_m > y.range_m;
        return std::abs(x.velocity_mps) > std::abs(y.velocity_mps);
      },
      std::span<RadarVerdict>(v));
  return v;
}

}  // namespace potamoi::engine::post
