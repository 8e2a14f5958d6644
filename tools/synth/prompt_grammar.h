// Prompt grammar: renders a structured data::Query as an English prompt in one of WaterVG's
// four sentence patterns, with varied phrasing (synonyms, clause order, prefixes).
//
//   statement_egocentric  "the red boat approaching us within 30 meters"
//   statement_imperative  "find the two nearest buoys"
//   question              "which kayaks are moving away from us?"
//   exclamation           "look at the large ship on the left!"
//
// The prompt states exactly the query's filters; `num_targets` (the evaluated result size)
// picks singular or plural. Prompts are 2-40 words. Pure and thread-safe.
#pragma once

#include <string>

#include "data/sample.h"
#include "tools/synth/rng.h"

namespace potamoi::synth {

std::string RenderPrompt(const data::Query& query, data::SentencePattern pattern, int num_targets,
                         Rng& rng);

// Number of whitespace-separated words.
int CountWords(const std::string& text);

}  // namespace potamoi::synth
