// The JSON case tables the prompt checks' tests share with their Python mirrors'
// (tests/engine/*_check_phrases.json, *_check_soup.json), found through the environment
// variable ctest sets for each.
#pragma once

#include <cstdlib>
#include <fstream>

#include "gtest/gtest.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine::testing {

// The "cases" array of the table named by environment variable `env`; a test failure and
// an empty array when it cannot be read.
inline nlohmann::json CheckTable(const char* env) {
  const char* path = std::getenv(env);
  std::ifstream in(path != nullptr ? path : "");
  EXPECT_TRUE(in.good()) << env << ": cannot read the table";
  return in.good() ? nlohmann::json::parse(in)["cases"] : nlohmann::json::array();
}

}  // namespace potamoi::engine::testing
