#include "client/output/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace potamoi::client::output {

ProgressBar::ProgressBar() : enabled_(isatty(STDERR_FILENO) == 1) {}

std::string ProgressBar::Render(double fraction, const std::string& text, int width) {
  fraction = std::clamp(std::isnan(fraction) ? 0.0 : fraction, 0.0, 1.0);
  const int filled = static_cast<int>(std::lround(fraction * width));
  char pct[16];
  std::snprintf(pct, sizeof(pct), "%4d%%", static_cast<int>(std::lround(fraction * 100)));
  return "[" + std::string(filled, '#') + std::string(width - filled, '-') + "] " + pct + "  " +
         text;
}

void ProgressBar::Update(double fraction, const std::string& text) {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  if (drawn_ && now - last_ < std::chrono::milliseconds(100) && fraction < 1) return;
  last_ = now;
  drawn_ = true;
  std::fprintf(stderr, "\r\033[K%s", Render(fraction, text).c_str());
  std::fflush(stderr);
}

void ProgressBar::Finish() {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mu_);
  if (drawn_) std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
  drawn_ = false;
}

}  // namespace potamoi::client::output
