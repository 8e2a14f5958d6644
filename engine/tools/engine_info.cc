// potamoi-engine-info: describes a Potamoi model file as JSON (name, version, config,
// parameters and MACs per module as counted by tools/reference's flops counter), and
// optionally times the network on random inputs.
//
//   potamoi-engine-info MODEL [--time N] [--threads T] [--batch B] [--tokens L]
//
// With --time, runs N forward passes (after 2 warm-up passes) and adds "timing": mean /
// min / max milliseconds of the whole Forward and the mean per module. Exit status 1 with
// the error on stderr when the model does not load.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "engine/model/model.h"
#include "nlohmann/json.hpp"

namespace potamoi::engine {
namespace {

double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

struct Options {
  std::string path;
  int time = 0, threads = 1, batch = 1, tokens = 0;
};

bool ParseArgs(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](int* out) {
      if (i + 1 >= argc) return false;
      *out = std::atoi(argv[++i]);
      return true;
    };
    if (a == "--time") {
      if (!value(&o->time)) return false;
    } else if (a == "--threads") {
      if (!value(&o->threads)) return false;
    } else if (a == "--batch") {
      if (!value(&o->batch)) return false;
    } else if (a == "--tokens") {
      if (!value(&o->tokens)) return false;
    } else if (a == "-h" || a == "--help" || (!a.empty() && a[0] == '-')) {
      return false;
    } else {
      o->path = a;
    }
  }
  return !o->path.empty() && o->threads >= 1 && o->batch >= 1 && o->time >= 0;
}

nlohmann::json Describe(const Model& m) {
  nlohmann::json j;
  j["name"] = m.name();
  j["version"] = m.version();
  j["input_size"] = {m.input_height(), m.input_width()};
  j["max_tokens"] = m.max_tokens();
  j["vision_only"] = m.vision_only();
  j["tokenizer_model_bytes"] = m.tokenizer_model().size();
  j["config"] = m.config();
  nlohmann::json mods = nlohmann::json::array();
  for (const ModuleStats& s : m.module_stats())
    mods.push_back({{"name", s.name}, {"parameters", s.parameters}, {"macs", s.macs}});
  j["modules"] = mods;
  j["parameters"] = m.total_parameters();
  j["macs"] = m.total_macs();
  j["gmacs"] = m.total_macs() / 1e9;
  return j;
}

nlohmann::json Time(const Model& m, const Options& o) {
  const int b = o.batch, h = m.input_height(), w = m.input_width();
  const int l = o.tokens > 0 ? std::min(o.tokens, m.max_tokens()) : std::min(20, m.max_tokens());
  std::vector<float> image(static_cast<size_t>(b) * 3 * h * w), rvp(image.size(), 0.0f);
  for (size_t i = 0; i < image.size(); ++i) image[i] = std::sin(0.001f * static_cast<float>(i));
  for (size_t i = 0; i < rvp.size(); i += 23) rvp[i] = 10.0f;
  ThreadPool pool(o.threads);
  Session s(m, b, &pool);
  std::vector<int32_t> ids(l, 5);
  ids.front() = 2;
  ids.back() = 3;
  std::vector<float> text(static_cast<size_t>(b) * l * m.hidden_size());
  std::vector<uint8_t> mask(static_cast<size_t>(b) * l, 1);
  nlohmann::json t;
  auto t0 = std::chrono::steady_clock::now();
  if (absl::Status st = s.EncodeText(ids.data(), l, text.data()); !st.ok())
    return {{"error", st.ToString()}};
  t["encode_text_ms"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  for (int i = 1; i < b; ++i)
    std::copy_n(text.begin(), l * m.hidden_size(), text.begin() + i * l * m.hidden_size());
  std::vector<double> totals, cpu;
  std::map<std::string, double> per_module;
  std::vector<std::string> order;
  for (int it = 0; it < o.time + 2; ++it) {
    Session::Outputs out;
    t0 = std::chrono::steady_clock::now();
    const double c0 = ProcessCpuMs();
    const absl::Status st = s.Forward(b, image.data(), m.vision_only() ? nullptr : rvp.data(),
                                      text.data(), mask.data(), l, &out);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!st.ok()) return {{"error", st.ToString()}};
    const double cpu_ms = ProcessCpuMs() - c0;
    if (it < 2) continue;  // warm-up
    totals.push_back(ms);
    cpu.push_back(cpu_ms);
    for (const ModuleTiming& mt : s.timings()) {
      if (!per_module.count(mt.name)) order.push_back(mt.name);
      per_module[mt.name] += mt.ms / o.time;
    }
  }
  double sum = 0;
  for (double v : totals) sum += v;
  t["threads"] = o.threads;
  t["batch"] = b;
  t["tokens"] = l;
  t["runs"] = o.time;
  t["forward_ms_mean"] = sum / totals.size();
  t["forward_ms_min"] = *std::min_element(totals.begin(), totals.end());
  t["forward_ms_max"] = *std::max_element(totals.begin(), totals.end());
  // Process CPU time (all threads; pool workers sleep when idle): robust to other load on
  // the machine for single-threaded runs.
  t["cpu_ms_min"] = *std::min_element(cpu.begin(), cpu.end());
  t["gmacs_per_s"] = m.total_macs() * b / (t["forward_ms_min"].get<double>() * 1e6);
  nlohmann::json mods = nlohmann::json::array();
  for (const auto& n : order) mods.push_back({{"name", n}, {"ms", per_module[n]}});
  t["modules"] = mods;
  t["scratch_bytes"] = s.scratch_bytes();
  return t;
}

}  // namespace
}  // namespace potamoi::engine

int main(int argc, char** argv) {
  using namespace potamoi::engine;
  Options o;
  if (!ParseArgs(argc, argv, &o)) {
    std::fprintf(stderr, "usage: %s MODEL [--time N] [--threads T] [--batch B] [--tokens L]\n",
                 argv[0]);
    return 2;
  }
  auto model = Model::Load(o.path);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  nlohmann::json j = Describe(**model);
  if (o.time > 0) j["timing"] = Time(**model, o);
  std::printf("%s\n", j.dump(1).c_str());
  return 0;
}
