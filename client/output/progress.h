// A one-line progress bar on stderr, drawn only when stderr is a terminal:
//   [##########----------]  50%  c=4 window 3/10  118.2 req/s
//
// Usage:
//   ProgressBar bar;            // enabled iff isatty(stderr)
//   bar.Update(0.5, "c=4 ...");
//   bar.Finish();               // clears the line
//
// Thread-safe: Update/Finish may be called from any thread (a mutex serialises them);
// updates closer than 100 ms apart are skipped.
#pragma once

#include <chrono>
#include <mutex>
#include <string>

#include "absl/base/thread_annotations.h"

namespace potamoi::client::output {

class ProgressBar {
 public:
  ProgressBar();  // enabled when stderr is a terminal
  explicit ProgressBar(bool enabled) : enabled_(enabled) {}

  bool enabled() const { return enabled_; }
  // `fraction` is clamped to [0, 1].
  void Update(double fraction, const std::string& text);
  void Finish();

  // The line Update would draw (without the carriage return); for tests.
  static std::string Render(double fraction, const std::string& text, int width = 24);

 private:
  const bool enabled_;
  std::mutex mu_;
  std::chrono::steady_clock::time_point last_ ABSL_GUARDED_BY(mu_){};
  bool drawn_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace potamoi::client::output
