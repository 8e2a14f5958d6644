// `potamoi-client bench`: a load test. Closed-loop concurrency sweeps or open-loop fixed
// rates, unary or stream; warm-up, measurement windows until stable, bounded by time and
// request count; a table on stdout and optional CSV / JSON / PNG plot files.
#include <algorithm>
#include <cmath>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "client/bench/load_generator.h"
#include "client/bench/report.h"
#include "client/commands/command.h"
#include "client/commands/input_source.h"
#include "client/internal/status_macros.h"
#include "client/output/overlay.h"
#include "client/output/progress.h"
#include "client/rpc/inputs.h"
#include "data/file_io.h"

namespace potamoi::client {
namespace {

class BenchCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* cmd = app.add_subcommand("bench", "load test: throughput, latency, goodput, energy");
    cmd->add_option("--concurrency,-c", concurrency_,
                    "closed-loop levels: start:end:step (1:16:2) or a list (1,2,4,8)")
        ->capture_default_str();
    cmd->add_option("--rate,-r", rate_,
                    "open-loop levels in requests/s (a value, list or start:end:step); "
                    "replaces --concurrency");
    cmd->add_option("--arrivals", arrivals_, "open-loop arrival process")
        ->check(CLI::IsMember({"constant", "poisson"}))
        ->capture_default_str();
    cmd->add_option("--mode", mode_, "unary Ground or GroundStream")
        ->check(CLI::IsMember({"unary", "stream"}))
        ->capture_default_str();
    cmd->add_option("--streams", streams_, "open-loop stream mode: streams sharing the rate")
        ->check(CLI::Range(1, 256))
        ->capture_default_str();
    cmd->add_option("--drop-policy", drop_policy_, "stream mode drop policy")
        ->check(CLI::IsMember({"latest", "queue"}))
        ->capture_default_str();
    cmd->add_option("--max-queued", max_queued_, "stream queue bound (0 = server default)");
    // Bounded as --max-duration-s, which ends a level anyway: far larger values would
    // overflow the clock's nanoseconds and end the warm-up or window at once.
    cmd->add_option("--warmup-s", load_.warmup_s, "warm-up per level")
        ->check(kFiniteNumber)
        ->check(CLI::Range(0.0, 3600.0))
        ->capture_default_str();
    cmd->add_option("--window-s", load_.window_s, "measurement window")
        ->check(kFiniteNumber)
        ->check(CLI::PositiveNumber)
        ->check(CLI::Range(0.0, 3600.0))
        ->capture_default_str();
    cmd->add_option("--stability-pct", load_.stability_pct,
                    "windows agree when throughput and p50 are within this percent")
        ->check(kFiniteNumber)
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    cmd->add_option("--stable-windows", load_.stable_windows, "windows that must agree")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    cmd->add_option("--max-windows", load_.max_windows, "measurement windows per level at most")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    cmd->add_option("--max-duration-s", load_.max_duration_s, "per level, warm-up included")
        ->check(kFiniteNumber)
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    cmd->add_option("--max-requests", load_.max_requests,
                    "per level, warm-up included (0 = no bound)")
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--max-inflight", load_.max_inflight, "open loop: outstanding requests at most")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    cmd->add_option("--seed", load_.seed, "Poisson arrivals seed")->capture_default_str();
    cmd->add_option("--slo-ms", load_.slo_ms, "goodput counts answers within this latency")
        ->check(kFiniteNumber)
        ->check(CLI::NonNegativeNumber);
    cmd->add_option("--csv", csv_, "write every figure per level as CSV");
    cmd->add_option("--json", json_, "write the results as JSON");
    cmd->add_option("--plot", plot_, "write a latency-throughput plot (PNG)");
    cmd->add_flag("--no-progress", no_progress_, "no progress bar even on a terminal");
    AddInputFlags(cmd, &inputs_);
    AddGroundOptionFlags(cmd, &flags_);
    cmd->footer(
        "Examples:\n"
        "  potamoi-client bench --dataset data/synth -c 1:16:2 --slo-ms 200 --plot bench.png\n"
        "  potamoi-client bench --synthetic 8 --rate 5,10,20 --arrivals poisson --csv b.csv\n"
        "  potamoi-client bench --dataset data/synth --mode stream -c 1,4 --drop-policy queue");
    return cmd;
  }

  absl::Status Run(const GlobalOptions& global) override {
    load_.streaming = mode_ == "stream";
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::vector<bench::LevelSpec> levels, Levels());
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(LoadedInputs loaded, LoadInputs(inputs_, load_.streaming));
    const std::vector<rpc::FrameInput>& inputs = loaded.frames;
    inputs_description_ = loaded.description;
    if (load_.streaming) POTAMOI_CLIENT_RETURN_IF_ERROR(CheckOneCalibration(inputs));
    const bench::Workload workload = BuildWorkload(inputs);
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(std::unique_ptr<rpc::Connection> conn,
                                    Connect(global, global.connection.connect_timeout_ms));
    POTAMOI_CLIENT_RETURN_IF_ERROR(PrintHeader(*conn));

    output::ProgressBar bar(!no_progress_ && output::ProgressBar().enabled());
    std::vector<bench::LevelResult> results;
    for (size_t i = 0; i < levels.size(); ++i) {
      auto progress = [&](double f, const std::string& text) {
        bar.Update((i + f) / levels.size(),
                   absl::StrCat("level ", i + 1, "/", levels.size(), "  ", text));
      };
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(bench::LevelResult r,
                                      bench::RunLevel(*conn, workload, levels[i], load_, progress));
      results.push_back(std::move(r));
    }
    bar.Finish();
    std::cout << bench::SummaryTable(results, load_.slo_ms).ToMarkdown();
    return WriteFiles(results);
  }

 private:
  absl::StatusOr<std::vector<bench::LevelSpec>> Levels() const {
    std::vector<bench::LevelSpec> levels;
    if (!rate_.empty()) {
      absl::StatusOr<std::vector<double>> rates = bench::ParseSweep(rate_, 1e-6);
      if (!rates.ok()) return UsageError(absl::StrCat("--rate: ", rates.status().message()));
      for (double r : *rates) levels.push_back(bench::LevelSpec::Open(r, arrivals_, streams_));
    } else {
      absl::StatusOr<std::vector<double>> cs = bench::ParseSweep(concurrency_, 1);
      if (!cs.ok()) return UsageError(absl::StrCat("--concurrency: ", cs.status().message()));
      for (double c : *cs) {
        if (c > 1024 || c != std::floor(c)) {  // range first: the cast of 1e10 is undefined
          return UsageError(absl::StrCat("--concurrency must be integers in [1, 1024], got ", c));
        }
        levels.push_back(bench::LevelSpec::Closed(static_cast<int>(c)));
      }
    }
    if (levels.size() > 64) return UsageError("more than 64 levels");
    // The level checks RunLevel makes, before any input is loaded or a call made.
    for (const bench::LevelSpec& level : levels) {
      if (absl::Status s = bench::CheckLevel(level, load_); !s.ok()) {
        return UsageError(std::string(s.message()));
      }
    }
    return levels;
  }

  bench::Workload BuildWorkload(const std::vector<rpc::FrameInput>& inputs) const {
    bench::Workload w;
    const v1::GroundOptions options = ToGroundOptions(flags_);
    // Each stream starts at its own frame, so "send the prompt when it changes" has no
    // single order: frames carry their prompt unless every input shares the config's.
    const bool one_prompt =
        std::all_of(inputs.begin(), inputs.end(),
                    [&](const rpc::FrameInput& in) { return in.prompt == inputs.front().prompt; });
    for (const rpc::FrameInput& in : inputs) {
      if (load_.streaming) {
        w.frames.push_back(rpc::BuildFrame(in, 0, 0, /*with_prompt=*/!one_prompt));
      } else {
        w.requests.push_back(rpc::BuildGroundRequest(in, options));
      }
    }
    if (load_.streaming) {
      v1::StreamConfig& c = w.stream_config;
      c.set_prompt(inputs.front().prompt);
      if (inputs.front().has_calibration) {
        rpc::FillCalibration(inputs.front().calibration, c.mutable_calibration());
      }
      *c.mutable_options() = options;
      c.set_drop_policy(drop_policy_ == "queue" ? v1::DROP_POLICY_QUEUE
                                                : v1::DROP_POLICY_LATEST_ONLY);
      c.set_max_queued_frames(max_queued_);
      c.set_stream_id("potamoi-client-bench");
    }
    return w;
  }

  // A server that refuses our credentials would fail every request of every level: stop
  // before the sweep. Other failures (not serving yet, overloaded) are what bench measures.
  absl::Status PrintHeader(rpc::Connection& conn) {
    v1::ModelInfo info;
    grpc::ClientContext ctx;
    conn.ConfigureContext(&ctx, std::chrono::system_clock::now() + std::chrono::seconds(5));
    const grpc::Status info_status =
        conn.stub(0)->GetModelInfo(&ctx, v1::GetModelInfoRequest(), &info);
    if (info_status.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
        info_status.error_code() == grpc::StatusCode::PERMISSION_DENIED) {
      return FromGrpc(info_status, "GetModelInfo");
    }
    const bool have_info = info_status.ok();
    model_ = have_info ? absl::StrCat(info.name(), " ", info.version()) : "unknown";
    std::cout << "bench: " << absl::StrJoin(conn.options().targets, ", ") << "  model " << model_;
    if (have_info)
      std::cout << " (" << info.input_width() << "x" << info.input_height() << ", max batch "
                << info.max_batch_size() << ")";
    std::cout << "\n  inputs: " << inputs_description_ << "\n  mode: " << mode_
              << (rate_.empty() ? "  closed loop"
                                : absl::StrCat("  open loop, ", arrivals_, " arrivals"))
              << "  warm-up " << load_.warmup_s << " s, windows " << load_.window_s << " s until "
              << load_.stable_windows << " within " << load_.stability_pct << "% (max "
              << load_.max_windows << "), level bound " << load_.max_duration_s << " s";
    if (load_.max_requests > 0) std::cout << " / " << load_.max_requests << " requests";
    std::cout << "\n\n";
    return absl::OkStatus();
  }

  // Every file is attempted: one that cannot be written does not cost the others (the
  // sweep behind them is minutes); the first failure is returned.
  absl::Status WriteFiles(const std::vector<bench::LevelResult>& results) const {
    absl::Status first;
    const auto note = [&first](absl::Status s) {
      if (s.ok()) return;
      if (first.ok()) {
        first = std::move(s);  // printed by main
      } else {
        std::cerr << "bench: " << s.message() << "\n";
      }
    };
    if (!csv_.empty()) note(data::WriteFileAtomically(csv_, bench::FullTable(results).ToCsv()));
    if (!json_.empty()) {
      nlohmann::ordered_json config = {{"model", model_},
                                       {"mode", mode_},
                                       {"inputs", inputs_description_},
                                       {"warmup_s", load_.warmup_s},
                                       {"window_s", load_.window_s},
                                       {"stability_pct", load_.stability_pct},
                                       {"stable_windows", load_.stable_windows},
                                       {"max_windows", load_.max_windows},
                                       {"max_duration_s", load_.max_duration_s},
                                       {"max_requests", load_.max_requests},
                                       {"slo_ms", load_.slo_ms}};
      note(data::WriteFileAtomically(
          json_, bench::ResultsToJson(results, config)
                         .dump(2, ' ', false, nlohmann::json::error_handler_t::replace) +
                     "\n"));
    }
    if (!plot_.empty()) {
      note(output::WritePng(plot_,
                            bench::LatencyThroughputPlot(
                                results, absl::StrCat("potamoi bench: ", model_, ", ", mode_))));
    }
    return first;
  }

  std::string concurrency_ = "1", rate_, mode_ = "unary", drop_policy_ = "latest";
  std::string csv_, json_, plot_, model_, inputs_description_;
  std::string arrivals_ = "constant";
  int streams_ = 1;
  unsigned max_queued_ = 0;
  bool no_progress_ = false;
  bench::LoadOptions load_;
  InputFlags inputs_;
  GroundOptionFlags flags_;
};

}  // namespace

std::unique_ptr<Command> MakeBenchCommand() { return std::make_unique<BenchCommand>(); }

}  // namespace potamoi::client
