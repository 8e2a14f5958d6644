#include "tools/synth/prompt_grammar.h"

#include <cctype>
#include <cmath>
#include <sstream>
#include <vector>

namespace potamoi::synth {
namespace {

using data::Category;
using data::ImageRegion;
using data::Motion;
using data::SentencePattern;
using data::SizeClass;
using data::Superlative;

struct Noun {
  const char* singular;
  const char* plural;
};

const std::vector<Noun>& NounsFor(Category c) {
  static const std::vector<Noun> kNouns[data::kNumCategories] = {
      {{"pier", "piers"},
       {"bridge pier", "bridge piers"},
       {"pillar", "pillars"},
       {"column", "columns"}},
      {{"buoy", "buoys"}, {"navigation buoy", "navigation buoys"}, {"marker buoy", "marker buoys"}},
      {{"sailor", "sailors"},
       {"person", "people"},
       {"crew member", "crew members"},
       {"boater", "boaters"}},
      {{"ship", "ships"},
       {"cargo ship", "cargo ships"},
       {"barge", "barges"},
       {"freighter", "freighters"}},
      {{"boat", "boats"}, {"motorboat", "motorboats"}, {"dinghy", "dinghies"}},
      {{"pleasure boat", "pleasure boats"},
       {"tour boat", "tour boats"},
       {"cruise boat", "cruise boats"},
       {"passenger boat", "passenger boats"},
       {"sightseeing boat", "sightseeing boats"}},
      {{"kayak", "kayaks"}, {"canoe", "canoes"}},
      {{"piece of rubbish", "pieces of rubbish"},
       {"piece of floating waste", "pieces of floating waste"},
       {"bit of trash", "bits of trash"},
       {"floating bottle", "floating bottles"}},
  };
  return kNouns[static_cast<int>(c)];
}

std::string NumberWord(int k) {
  static const char* kWords[] = {"zero",   "one",      "two",      "three",  "four", "five",
                                 "six",    "seven",    "eight",    "nine",   "ten",  "eleven",
                                 "twelve", "thirteen", "fourteen", "fifteen"};
  return k >= 0 && k <= 15 ? kWords[k] : std::to_string(k);
}

std::string Num(float v) {
  std::ostringstream os;
  if (std::abs(v - std::round(v)) < 1e-4) {
    os << static_cast<long>(std::lround(v));
  } else {
    os << v;
  }
  return os.str();
}

// A post-modifier; `needs_be` marks adjective predicates ("stationary") that need "that is"
// after a noun.
struct Phrase {
  std::string text;
  bool needs_be = false;
};

std::string Pick(Rng& rng, std::initializer_list<const char*> options) {
  std::vector<const char*> v(options);
  return rng.Pick(v);
}

std::string SizeWord(SizeClass s, Category c, Rng& rng) {
  switch (s) {
    case SizeClass::kSmall:
      return c == Category::kRubbish ? Pick(rng, {"small", "tiny", "little"})
                                     : Pick(rng, {"small", "little", "small-sized"});
    case SizeClass::kMedium:
      return Pick(rng, {"medium-sized", "mid-sized", "medium"});
    case SizeClass::kLarge:
      return c == Category::kShip ? Pick(rng, {"large", "big", "huge"})
                                  : Pick(rng, {"large", "big"});
  }
  return "";
}

Phrase RegionPhrase(ImageRegion r, Rng& rng) {
  switch (r) {
    case ImageRegion::kLeft:
      return {Pick(rng, {"on the left", "on the left side", "on our left", "to the left",
                         "in the left part of the view"})};
    case ImageRegion::kCenter:
      return {Pick(rng, {"in the middle", "in the center", "in the center of the view",
                         "straight ahead", "dead ahead"})};
    case ImageRegion::kRight:
      return {Pick(rng, {"on the right", "on the right side", "on our right", "to the right",
                         "in the right part of the view"})};
  }
  return {};
}

Phrase MotionPhrase(Motion m, Rng& rng) {
  switch (m) {
    case Motion::kApproaching:
      return {Pick(rng, {"approaching us", "coming toward us", "heading toward us",
                         "moving closer to us", "heading our way"})};
    case Motion::kMovingAway:
      return {Pick(rng, {"moving away from us", "heading away from us", "sailing away from us",
                         "going away from us"})};
    case Motion::kCrossing:
      return {Pick(rng, {"crossing in front of us", "crossing our path", "moving across our bow",
                         "passing across our course"})};
    case Motion::kStationary:
      return {Pick(rng, {"stationary", "not moving", "standing still", "at rest", "static"}), true};
  }
  return {};
}

Phrase SpeedPhrase(float v, Rng& rng) {
  const std::string n = Num(v);
  const int k = rng.UniformInt(0, 3);
  if (k == 0) return {"faster than " + n + " m/s"};
  if (k == 1) return {"moving faster than " + n + " meters per second"};
  if (k == 2) return {"at a speed above " + n + " m/s"};
  return {"going more than " + n + " m/s"};
}

Phrase DistancePhrase(const data::Query& q, Rng& rng) {
  if (q.max_distance_m && q.min_distance_m) {
    const std::string a = Num(*q.min_distance_m), b = Num(*q.max_distance_m);
    return {rng.Bernoulli(0.5) ? "between " + a + " and " + b + " meters away"
                               : a + " to " + b + " m away from us"};
  }
  if (q.max_distance_m) {
    const std::string n = Num(*q.max_distance_m);
    const int k = rng.UniformInt(0, 4);
    if (k == 0) return {"within " + n + " meters"};
    if (k == 1) return {"within " + n + " m"};
    if (k == 2) return {"less than " + n + " meters away"};
    if (k == 3) return {"closer than " + n + " m"};
    return {"no more than " + n + " meters from us"};
  }
  const std::string n = Num(*q.min_distance_m);
  const int k = rng.UniformInt(0, 3);
  if (k == 0) return {"farther than " + n + " m"};
  if (k == 1) return {"more than " + n + " meters away"};
  if (k == 2) return {"beyond " + n + " meters"};
  return {"over " + n + " m from us"};
}

std::string SuperlativeWord(Superlative s, Rng& rng) {
  switch (s) {
    case Superlative::kNearest:
      return Pick(rng, {"nearest", "closest"});
    case Superlative::kFarthest:
      return Pick(rng, {"farthest", "most distant"});
    case Superlative::kFastest:
      return Pick(rng, {"fastest", "quickest"});
    case Superlative::kLeftmost:
      return "leftmost";
    case Superlative::kRightmost:
      return "rightmost";
    case Superlative::kNone:
      return "";
  }
  return "";
}

struct NounPhrase {
  std::string determiner;  // "the", "the two nearest", "all the", ...
  std::string core;        // adjectives + noun
  std::vector<Phrase> post;
  bool plural = false;
  bool allow_which = false;  // "which <core> is/are <post>?" reads right
};

NounPhrase BuildNounPhrase(const data::Query& q, int num_targets, Rng& rng) {
  NounPhrase np;
  const int k = q.count > 0 ? q.count : (q.superlative != Superlative::kNone ? 1 : num_targets);
  np.plural = k > 1;
  std::vector<std::string> adjectives;
  if (q.size) adjectives.push_back(SizeWord(*q.size, *q.category, rng));
  if (q.color) adjectives.push_back(*q.color);
  const Noun& noun = rng.Pick(NounsFor(*q.category));
  for (const std::string& a : adjectives) np.core += a + " ";
  np.core += np.plural ? noun.plural : noun.singular;
  const std::string sup = SuperlativeWord(q.superlative, rng);
  if (q.count > 1) {
    np.determiner = sup.empty() ? Pick(rng, {"the", "", "those"}) : "the";
    if (!np.determiner.empty()) np.determiner += " ";
    np.determiner += NumberWord(q.count);
    if (!sup.empty()) np.determiner += " " + sup;
  } else if (!sup.empty()) {
    np.determiner = "the " + sup;
  } else if (np.plural) {
    np.determiner = Pick(rng, {"the", "all the", "all", "all of the", "every one of the"});
  } else {
    np.determiner = "the";
  }
  np.allow_which = q.count == 0 && q.superlative == Superlative::kNone;
  if (q.image_region) np.post.push_back(RegionPhrase(*q.image_region, rng));
  std::vector<Phrase> radar;
  if (q.motion) radar.push_back(MotionPhrase(*q.motion, rng));
  if (q.min_speed_mps) radar.push_back(SpeedPhrase(*q.min_speed_mps, rng));
  if (q.max_distance_m || q.min_distance_m) radar.push_back(DistancePhrase(q, rng));
  if (radar.size() > 1 && rng.Bernoulli(0.5)) std::swap(radar.front(), radar.back());
  for (Phrase& p : radar) np.post.push_back(p);
  if (np.post.size() > 1 && rng.Bernoulli(0.25)) std::swap(np.post[0], np.post[1]);
  return np;
}

std::string JoinPost(const NounPhrase& np, bool as_predicate, Rng& rng) {
  std::string out;
  const std::string be = np.plural ? "are" : "is";
  for (size_t i = 0; i < np.post.size(); ++i) {
    const Phrase& p = np.post[i];
    std::string text = p.text;
    if (p.needs_be && !as_predicate) text = Pick(rng, {"that ", "which "}) + be + " " + text;
    if (i > 0) out += (i + 1 == np.post.size() && rng.Bernoulli(0.3)) ? " and " : " ";
    out += text;
  }
  return out;
}

std::string Render(const NounPhrase& np, SentencePattern pattern, Rng& rng) {
  const std::string be = np.plural ? "are" : "is";
  std::string full = np.determiner.empty() ? np.core : np.determiner + " " + np.core;
  const std::string post = JoinPost(np, false, rng);
  if (!post.empty()) full += " " + post;
  switch (pattern) {
    case SentencePattern::kStatementEgocentric: {
      const int k = rng.Weighted({0.4, 0.15, 0.1, 0.15, 0.1, 0.1});
      if (k == 0) return full;
      if (k == 1) return full + " ahead of us";
      if (k == 2) return full + " in front of our vessel";
      if (k == 3) return std::string(np.plural ? "our targets are " : "our target is ") + full;
      if (k == 4) return "we are looking for " + full;
      return full + " we can see";
    }
    case SentencePattern::kStatementImperative:
      return Pick(rng, {"find", "locate", "detect", "point out", "show me", "mark",
                        "please identify", "track", "highlight", "please find"}) +
             std::string(" ") + full + (rng.Bernoulli(0.2) ? "." : "");
    case SentencePattern::kQuestion: {
      if (np.allow_which && !np.post.empty() && rng.Bernoulli(0.6)) {
        return "which " + np.core + " " + be + " " + JoinPost(np, true, rng) + "?";
      }
      const int k = rng.UniformInt(0, 3);
      if (k == 0) return "where " + be + " " + full + "?";
      if (k == 1) return "can you find " + full + "?";
      if (k == 2) return "could you locate " + full + "?";
      return "do you see " + full + "?";
    }
    case SentencePattern::kExclamation: {
      const int k = rng.UniformInt(0, 4);
      if (k == 0) return "look at " + full + "!";
      if (k == 1) return "watch out for " + full + "!";
      if (k == 2) return "there " + be + " " + full + "!";
      if (k == 3) return "careful, " + full + "!";
      return "wow, look at " + full + "!";
    }
  }
  return full;
}

}  // namespace

int CountWords(const std::string& text) {
  std::istringstream is(text);
  std::string w;
  int n = 0;
  while (is >> w) ++n;
  return n;
}

std::string RenderPrompt(const data::Query& query, SentencePattern pattern, int num_targets,
                         Rng& rng) {
  std::string best;
  for (int attempt = 0; attempt < 8; ++attempt) {
    NounPhrase np = BuildNounPhrase(query, num_targets, rng);
    std::string text = Render(np, pattern, rng);
    const int words = CountWords(text);
    if (words >= 2 && words <= 40) {
      best = text;
      break;
    }
    if (best.empty() || words <= 40) best = text;
  }
  if (!best.empty() && rng.Bernoulli(0.3)) best[0] = static_cast<char>(std::toupper(best[0]));
  return best;
}

}  // namespace potamoi::synth
