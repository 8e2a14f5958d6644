// `potamoi-client eval`: runs a dataset split through the server (or reads an existing
// predictions file) and reports AP50, AP50-95, AR50-95 and mIoU, overall and per sentence
// pattern and query type.
#include <atomic>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/commands/command.h"
#include "client/eval/evaluator.h"
#include "client/eval/predictions.h"
#include "client/internal/status_macros.h"
#include "client/output/progress.h"
#include "client/rpc/inputs.h"
#include "client/rpc/response.h"
#include "data/dataset_io.h"
#include "data/file_io.h"

namespace potamoi::client {
namespace {

class EvalCommand : public Command {
 public:
  CLI::App* Register(CLI::App& app) override {
    CLI::App* cmd = app.add_subcommand(
        "eval",
        "score a dataset split (AP50, AP50-95, AR50-95, mIoU, radar range and speed error)");
    cmd->add_option("--dataset", dataset_, "WaterVG-format dataset directory")->required();
    cmd->add_option("--split", split_, "split to evaluate")
        ->check(CLI::IsMember({"train", "val", "test"}))
        ->capture_default_str();
    cmd->add_option("--limit", limit_, "evaluate at most the first N samples (0 = all)")
        ->check(CLI::NonNegativeNumber);  // a size_t: -1 would wrap to "all"
    cmd->add_option("--concurrency", concurrency_, "requests in flight")
        ->check(CLI::Range(1, 64))
        ->capture_default_str();
    cmd->add_option("--predictions", predictions_out_, "write predictions as JSON lines");
    cmd->add_option("--from-predictions", predictions_in_,
                    "score this predictions file instead of asking a server");
    cmd->add_option("--json", json_out_, "write the report as JSON");
    cmd->add_option("--radar-min-score", radar_min_score_,
                    "score the radar answers of boxes with at least this score (0 = the "
                    "model's score_threshold, from the server's GetModelInfo)")
        ->check(kFiniteNumber)
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    flags_.score_threshold = 0.001f;  // mAP protocol: keep low-score boxes (as YOLO val)
    flags_.max_targets = 100;         // COCO maxDets
    AddGroundOptionFlags(cmd, &flags_);
    cmd->footer(
        "Examples:\n"
        "  potamoi-client eval --dataset data/synth --split val --predictions val.jsonl\n"
        "  potamoi-client eval --dataset data/synth --split val --from-predictions val.jsonl");
    return cmd;
  }

  absl::Status Run(const GlobalOptions& global) override {
    // Before the requests: a long eval must not end in an output it cannot write.
    for (const std::string& path : {predictions_out_, json_out_}) {
      if (path.empty()) continue;
      const std::filesystem::path dir = std::filesystem::path(path).parent_path();
      if (!dir.empty() && !std::filesystem::is_directory(dir)) {
        return UsageError(absl::StrCat(path, ": its directory ", dir.string(), " does not exist"));
      }
    }
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::DatasetReader reader,
                                    data::DatasetReader::Open(dataset_));
    const data::Split split = *data::Parse<data::Split>(split_);
    std::vector<std::string> ids = reader.ids(split);
    if (limit_ > 0 && ids.size() > limit_) ids.resize(limit_);
    if (ids.empty())
      return absl::FailedPreconditionError(absl::StrCat("split '", split_, "' is empty"));

    std::vector<data::Annotation> annotations;
    for (const std::string& id : ids) {
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::Annotation a, reader.ReadAnnotation(id));
      annotations.push_back(std::move(a));
    }
    std::vector<eval::Prediction> predictions;
    absl::Status request_errors;
    absl::Status write_error;
    std::unique_ptr<rpc::Connection> conn;
    if (predictions_in_.empty() || radar_min_score_ == 0) {
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(conn, Connect(global, 0));
    }
    if (radar_min_score_ == 0) {
      v1::ModelInfo info;
      POTAMOI_CLIENT_RETURN_IF_ERROR(FromGrpc(
          conn->GetModelInfo(&info), "GetModelInfo (for --radar-min-score 0, the model's cut)"));
      radar_min_score_ = info.score_threshold();
    }
    if (!predictions_in_.empty()) {
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(predictions, eval::ReadPredictions(predictions_in_));
    } else {
      request_errors = Predict(*conn, reader, ids, &predictions);
      // A write that fails anyway (a full disk) still leaves the report below.
      if (!predictions_out_.empty()) {
        write_error = eval::WritePredictions(predictions_out_, predictions);
      }
    }
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(
        eval::EvalReport report,
        eval::Evaluate(annotations, predictions, eval::DefaultCocoParams(), radar_min_score_));
    std::cout << "eval: " << dataset_ << " split " << split_ << ", " << annotations.size()
              << " samples\n\n"
              << eval::FormatReportText(report);
    if (!json_out_.empty()) {
      nlohmann::ordered_json j;
      j["dataset"] = dataset_;
      j["split"] = split_;
      j["source"] = predictions_in_.empty() ? "server" : predictions_in_;
      j["report"] = eval::ReportToJson(report);
      POTAMOI_CLIENT_RETURN_IF_ERROR(data::WriteFileAtomically(
          json_out_, j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"));
    }
    return write_error.ok() ? request_errors : write_error;
  }

 private:
  // Asks the server about every sample with `concurrency_` threads; predictions come back in
  // `ids` order, failed samples left out. Returns the first error with a count, or OK.
  absl::Status Predict(rpc::Connection& conn, const data::DatasetReader& reader,
                       const std::vector<std::string>& ids, std::vector<eval::Prediction>* out) {
    const v1::GroundOptions options = ToGroundOptions(flags_);
    std::vector<std::optional<eval::Prediction>> results(ids.size());
    std::atomic<size_t> next{0}, done{0};
    std::mutex mu;
    absl::Status first_error;
    int failures = 0;
    output::ProgressBar bar;
    auto worker = [&] {
      for (size_t i; (i = next.fetch_add(1)) < ids.size();) {
        absl::StatusOr<eval::Prediction> p = PredictOne(conn, reader, ids[i], options);
        if (p.ok()) {
          results[i] = *std::move(p);
        } else {
          std::lock_guard<std::mutex> lock(mu);
          if (failures++ == 0) first_error = p.status();
        }
        const size_t n = ++done;
        bar.Update(static_cast<double>(n) / ids.size(),
                   absl::StrCat(n, "/", ids.size(), " samples"));
      }
    };
    std::vector<std::thread> threads;
    for (int t = 0; t < concurrency_; ++t) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
    bar.Finish();
    for (auto& r : results) {
      if (r.has_value()) out->push_back(*std::move(r));
    }
    if (failures == 0) return absl::OkStatus();
    return absl::Status(
        first_error.code(),
        absl::StrCat(failures, " of ", ids.size(),
                     " requests failed (scored as unanswered); first: ", first_error.message()));
  }

  static absl::StatusOr<eval::Prediction> PredictOne(rpc::Connection& conn,
                                                     const data::DatasetReader& reader,
                                                     const std::string& id,
                                                     const v1::GroundOptions& options) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in, rpc::LoadDatasetInput(reader, id));
    v1::GroundResponse response;
    grpc::Status s = conn.Ground(rpc::BuildGroundRequest(in, options), &response);
    if (!s.ok()) return FromGrpc(s, absl::StrCat("sample '", id, "'"));
    return rpc::ToPrediction(id, response);
  }

  std::string dataset_, split_ = "val", predictions_out_, predictions_in_, json_out_;
  size_t limit_ = 0;
  int concurrency_ = 2;
  double radar_min_score_ = eval::kDefaultRadarMinScore;
  GroundOptionFlags flags_;
};

}  // namespace

std::unique_ptr<Command> MakeEvalCommand() { return std::make_unique<EvalCommand>(); }

}  // namespace potamoi::client
