// A JSON value quoted in an error message, bounded in size and in the work it takes.
//
//   return absl::InvalidArgumentError(absl::StrCat("shape: expected integers, got ",
//                                                  JsonExcerpt(value)));
//
// Why not value.dump(): a weight file's or a config's header is untrusted input, and
// dump() recurses once per nesting level, so a 200 KB file holding one value nested
// 100,000 deep overflows the stack while the message is being written. JsonExcerpt
// prints scalars and flat lists or objects (truncated to `max_chars`) and describes
// anything nested ("a list of 3 entries, nested").
#pragma once

#include <cstddef>
#include <string>

#include "nlohmann/json.hpp"

namespace potamoi::engine {

std::string JsonExcerpt(const nlohmann::json& value, size_t max_chars = 80);

}  // namespace potamoi::engine
