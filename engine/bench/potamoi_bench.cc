// potamoi-bench: latency and throughput of the engine on synthetic inputs.
//
//   potamoi-bench --model models/potamoi-nano.safetensors --batch 1 --threads 2
//   potamoi-bench --config sa24 --random --resolution 640 --iters 5 --warmup 1 --json
//
// With --config NAME --random, the model is exported with random weights by
// tools/reference/export.py (the config's input_size replaced by --resolution when given)
// into a temporary file. Inputs: a synthetic 1920x1080 RGB frame, 400 radar points and a
// fixed prompt per sample, prepared once; the timed loop is Engine::Run (text from the
// prompt cache after the first call, forward pass, post-processing). Reports latency
// mean / p50 / p99 / min, samples/s, GFLOP/s (2 x the model's MACs per sample, without
// the text encoder, whose output comes from the prompt cache in the timed loop), and
// the mean time per stage (Engine::last_run_times), as text or --json.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "engine/api/engine.h"
#include "nlohmann/json.hpp"

namespace {

using potamoi::engine::Engine;
using Clock = std::chrono::steady_clock;

struct Flags {
  std::string model, config, out_json, source_dir = ".";
  bool random = false, json = false, keep_model = false;
  int resolution = 0, batch = 1, threads = 1, iters = 10, warmup = 2, seed = 0;
};

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Exports a random-weight model of config `name` (input resolution r if > 0) to `out`.
bool ExportRandom(const Flags& f, const std::string& out) {
  std::string config_arg = f.config;
  if (f.resolution > 0) {
    const std::string src = f.source_dir + "/tools/reference/configs/" + f.config + ".json";
    std::ifstream in(src);
    if (!in) {
      std::cerr << "potamoi-bench: cannot read " << src << "\n";
      return false;
    }
    nlohmann::json cfg = nlohmann::json::parse(in);
    cfg["input_size"] = {f.resolution, f.resolution};
    config_arg = out + ".config.json";
    std::ofstream(config_arg) << cfg.dump(1);
  }
  const std::string cmd = "/usr/bin/python3 " +
                          ShellQuote(f.source_dir + "/tools/reference/export.py") + " --config " +
                          ShellQuote(config_arg) + " --random-init --seed " +
                          std::to_string(f.seed) + " --out " + ShellQuote(out) + " > /dev/null";
  return std::system(cmd.c_str()) == 0;
}

std::vector<uint8_t> SyntheticFrame(int w, int h, std::mt19937* rng) {
  std::vector<uint8_t> rgb(size_t(w) * h * 3);
  std::uniform_int_distribution<int> noise(0, 31);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &rgb[(size_t(y) * w + x) * 3];
      p[0] = static_cast<uint8_t>((x * 255 / w + noise(*rng)) & 255);
      p[1] = static_cast<uint8_t>((y * 255 / h + noise(*rng)) & 255);
      p[2] = static_cast<uint8_t>(((x + y) / 4) & 255);
    }
  }
  return rgb;
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - lo);
}

int Run(const Flags& f) {
  std::string model_path = f.model;
  std::filesystem::path temp;
  if (model_path.empty()) {
    temp = std::filesystem::temp_directory_path() /
           ("potamoi-bench-" + f.config + "-" + std::to_string(f.resolution) + "-" +
            std::to_string(::getpid()) + ".safetensors");
    model_path = temp.string();
    if (!ExportRandom(f, model_path)) {
      std::cerr << "potamoi-bench: export.py failed\n";
      return 1;
    }
  }
  auto model = potamoi::engine::LoadModel(model_path, {});
  if (!temp.empty() && !f.keep_model) {
    std::filesystem::remove(temp);
    std::filesystem::remove(temp.string() + ".config.json");
  }
  if (!model.ok()) {
    std::cerr << "potamoi-bench: " << model.status() << "\n";
    return 1;
  }
  const auto& info = potamoi::engine::GetModelInfo(**model);
  if (f.resolution > 0 && (info.input_width != f.resolution || info.input_height != f.resolution)) {
    std::cerr << "potamoi-bench: the model's input is " << info.input_width << "x"
              << info.input_height << ", not --resolution " << f.resolution << "\n";
    return 1;
  }
  Engine engine(*model, {.n_threads = f.threads, .max_batch_size = f.batch});

  std::mt19937 rng(f.seed);
  const int w0 = 1920, h0 = 1080;
  const std::vector<uint8_t> frame = SyntheticFrame(w0, h0, &rng);
  std::vector<potamoi::engine::RadarPoint> points;
  std::uniform_real_distribution<float> ux(-30, 30), uz(2, 120), uv(-5, 5), up(0, 30);
  for (int i = 0; i < 400; ++i)
    points.push_back({ux(rng), ux(rng) / 10, uz(rng), uv(rng), up(rng), -1});
  auto calib = potamoi::engine::MakeCalibration(
      std::vector<double>{1000, 0, 960, 0, 1000, 540, 0, 0, 1},
      std::vector<double>{1, 0, 0, 0, 0, 1, 0, 0.5, 0, 0, 1, 0, 0, 0, 0, 1});
  std::vector<potamoi::engine::PreparedSample> samples;
  std::vector<double> prepare_ms;
  for (int b = 0; b < f.batch; ++b) {
    potamoi::engine::GroundInput in;
    in.image = {potamoi::engine::PixelFormat::kRgb8, frame, w0, h0};
    in.points = points;
    in.calibration = *calib;
    in.prompt = "the red boat moving towards us on the left, about 25 m away";
    auto s = engine.Prepare(in);
    if (!s.ok()) {
      std::cerr << "potamoi-bench: prepare: " << s.status() << "\n";
      return 1;
    }
    prepare_ms.push_back(s->preprocess_ms);
    samples.push_back(std::move(*s));
  }
  potamoi::engine::RunOptions options;
  std::vector<double> latency_ms;
  std::map<std::string, double> stage_ms;
  std::vector<std::string> stage_order;
  for (int i = 0; i < f.warmup + f.iters; ++i) {
    const auto t0 = Clock::now();
    auto out = engine.Run(samples, options);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!out.ok()) {
      std::cerr << "potamoi-bench: run: " << out.status() << "\n";
      return 1;
    }
    if (i < f.warmup) continue;
    latency_ms.push_back(ms);
    for (const auto& t : engine.last_run_times()) {
      if (!stage_ms.count(t.name)) stage_order.push_back(t.name);
      stage_ms[t.name] += t.ms / f.iters;
    }
  }
  double mean = 0;
  for (double v : latency_ms) mean += v / latency_ms.size();
  const double p50 = Percentile(latency_ms, 0.5), p99 = Percentile(latency_ms, 0.99);
  const double min = *std::min_element(latency_ms.begin(), latency_ms.end());
  const double samples_per_s = f.batch * 1000.0 / mean;
  // The timed Run takes the text from the prompt cache, so the text encoder's MACs are
  // not part of the work measured.
  uint64_t forward_macs = 0;
  for (const auto& m : info.modules) {
    if (m.name != "txt" && m.name.rfind("text", 0) != 0) forward_macs += m.macs;
  }
  if (forward_macs == 0) forward_macs = info.macs_per_sample;
  const double gflops = 2.0 * forward_macs * f.batch / (mean * 1e6);
  double prep = 0;
  for (double v : prepare_ms) prep += v / prepare_ms.size();

  nlohmann::json j = {{"model", info.name},
                      {"version", info.version},
                      {"input", {info.input_height, info.input_width}},
                      {"batch", f.batch},
                      {"threads", f.threads},
                      {"iters", f.iters},
                      {"warmup", f.warmup},
                      {"macs_per_sample", info.macs_per_sample},
                      {"forward_macs_per_sample", forward_macs},
                      {"parameters", info.parameters},
                      {"latency_ms", {{"mean", mean}, {"p50", p50}, {"p99", p99}, {"min", min}}},
                      {"samples_per_s", samples_per_s},
                      {"gflops", gflops},
                      {"prepare_ms_per_sample", prep}};
  for (const auto& name : stage_order)
    j["stages_ms"].push_back({{"name", name}, {"ms", stage_ms[name]}});
  j["samples_ms"] = latency_ms;
  if (f.json) {
    std::cout << j.dump(1) << "\n";
  } else {
    std::printf("model %s (%s), input %dx%d, batch %d, threads %d, %d iters after %d warm-up\n",
                info.name.c_str(), info.version.c_str(), info.input_width, info.input_height,
                f.batch, f.threads, f.iters, f.warmup);
    std::printf("  parameters %.2fM, %.3f GMAC/sample (%.3f without the text encoder)\n",
                info.parameters / 1e6, info.macs_per_sample / 1e9, forward_macs / 1e9);
    std::printf("  latency ms: mean %.2f  p50 %.2f  p99 %.2f  min %.2f\n", mean, p50, p99, min);
    std::printf("  %.2f samples/s, %.2f GFLOP/s; Prepare %.2f ms/sample (1920x1080 + 400 points)\n",
                samples_per_s, gflops, prep);
    std::printf("  per stage (mean ms):\n");
    for (const auto& name : stage_order)
      std::printf("    %-24s %9.3f\n", name.c_str(), stage_ms[name]);
  }
  if (!f.out_json.empty()) std::ofstream(f.out_json) << j.dump(1) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"potamoi-bench: engine latency and throughput on synthetic inputs"};
  Flags f;
  if (const char* s = std::getenv("POTAMOI_SOURCE_DIR")) f.source_dir = s;
  auto* model = app.add_option("--model", f.model, "model file (.safetensors from export.py)");
  auto* config =
      app.add_option("--config", f.config, "config name for --random (tools/reference/configs)");
  app.add_flag("--random", f.random, "export a random-weight model of --config with export.py");
  app.add_option("--resolution", f.resolution, "square input size for --random (multiple of 64)");
  app.add_option("--batch", f.batch, "samples per Run")->check(CLI::Range(1, 64));
  app.add_option("--threads", f.threads, "intra-op threads")->check(CLI::Range(1, 256));
  app.add_option("--iters", f.iters, "timed iterations")->check(CLI::Range(1, 100000));
  app.add_option("--warmup", f.warmup, "untimed iterations first")->check(CLI::Range(0, 100000));
  app.add_option("--seed", f.seed, "seed of the random weights and inputs");
  app.add_option("--source-dir", f.source_dir, "repository root (for tools/reference)");
  app.add_flag("--json", f.json, "print JSON instead of text");
  app.add_option("--out-json", f.out_json, "also write the JSON report to this file");
  app.add_flag("--keep-model", f.keep_model, "keep the exported temporary model");
  model->excludes(config);
  CLI11_PARSE(app, argc, argv);
  if (f.model.empty() && !(f.random && !f.config.empty())) {
    std::cerr << "potamoi-bench: give --model FILE or --config NAME --random\n";
    return 2;
  }
  return Run(f);
}
