#include "client/commands/input_source.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/commands/command.h"
#include "client/commands/synthetic_source.h"
#include "client/internal/status_macros.h"
#include "data/calibration.h"
#include "data/dataset_io.h"
#include "data/radar_csv.h"

namespace potamoi::client {
namespace {

namespace fs = std::filesystem;

absl::StatusOr<std::vector<rpc::FrameInput>> FromDataset(const InputFlags& f, bool per_frame,
                                                         std::string* used_split) {
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::DatasetReader reader, data::DatasetReader::Open(f.dataset));
  std::vector<std::string> ids;
  *used_split = f.split;
  if (f.split == "all") {
    for (data::Split s : {data::Split::kTrain, data::Split::kVal, data::Split::kTest}) {
      ids.insert(ids.end(), reader.ids(s).begin(), reader.ids(s).end());
    }
    std::sort(ids.begin(), ids.end());
  } else {
    std::optional<data::Split> split = data::Parse<data::Split>(f.split);
    if (!split) return absl::InvalidArgumentError(absl::StrCat("unknown split '", f.split, "'"));
    ids = reader.ids(*split);
    for (data::Split s : {data::Split::kTest, data::Split::kTrain, data::Split::kVal}) {
      if (!ids.empty()) break;
      ids = reader.ids(s);
      *used_split = std::string(data::Name(s));
    }
  }
  std::vector<rpc::FrameInput> out;
  if (!per_frame) {
    for (const std::string& id : ids) {
      if (f.limit > 0 && static_cast<int>(out.size()) >= f.limit) break;
      POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in, rpc::LoadDatasetInput(reader, id));
      out.push_back(std::move(in));
    }
    return out;
  }
  // One input per distinct frame, in frame order; the first sample of a frame gives its prompt.
  std::map<std::string, std::string> frame_to_sample;
  for (const std::string& id : ids) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(data::Annotation a, reader.ReadAnnotation(id));
    frame_to_sample.emplace(a.frame, id);
  }
  for (const auto& [frame, id] : frame_to_sample) {
    if (f.limit > 0 && static_cast<int>(out.size()) >= f.limit) break;
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in, rpc::LoadDatasetInput(reader, id));
    in.id = frame;
    out.push_back(std::move(in));
  }
  return out;
}

bool IsImage(const fs::path& p) {
  const std::string ext = absl::AsciiStrToLower(p.extension().string());
  return ext == ".jpg" || ext == ".jpeg" || ext == ".png";
}

absl::StatusOr<std::vector<rpc::FrameInput>> FromDirectory(const InputFlags& f) {
  std::error_code ec;
  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(f.frames_dir, ec)) {
    if (e.is_regular_file() && IsImage(e.path())) images.push_back(e.path());
  }
  if (ec) return absl::NotFoundError(absl::StrCat(f.frames_dir, ": ", ec.message()));
  std::sort(images.begin(), images.end());
  std::vector<rpc::FrameInput> out;
  for (const fs::path& img : images) {
    if (f.limit > 0 && static_cast<int>(out.size()) >= f.limit) break;
    fs::path radar = img, calib = img;
    radar.replace_extension(".csv");
    calib.replace_extension(".txt");
    if (!fs::exists(radar)) radar.clear();
    if (!fs::exists(calib)) calib = f.calib;
    if (!radar.empty() && calib.empty()) {
      return UsageError(absl::StrCat(radar.string(),
                                     ": radar without a calibration (give --calib or ",
                                     img.stem().string(), ".txt)"));
    }
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in,
                                    rpc::LoadFileInput(img, radar, calib, f.prompt));
    out.push_back(std::move(in));
  }
  return out;
}

}  // namespace

void AddInputFlags(CLI::App* app, InputFlags* f) {
  app->add_option("--dataset", f->dataset, "WaterVG-format dataset directory");
  app->add_option("--split", f->split, "dataset split, or all (an empty one falls back to another)")
      ->check(CLI::IsMember({"train", "val", "test", "all"}))
      ->capture_default_str();
  app->add_option(
      "--frames-dir", f->frames_dir,
      "directory of images, each with an optional same-stem .csv radar file and .txt calib");
  app->add_option("--image", f->image, "one camera frame");
  app->add_option("--radar", f->radar, "radar CSV for --image");
  app->add_option("--calib", f->calib, "calibration for --image (or every --frames-dir frame)");
  app->add_option("--prompt", f->prompt, "prompt (overrides the dataset's)")->check(kUtf8Text);
  app->add_option("--synthetic", f->synthetic, "generate this many scenes with tools/synth")
      ->check(CLI::Range(0, 10000));
  app->add_option("--synth-width", f->synth_width, "synthetic frame width")->capture_default_str();
  app->add_option("--synth-height", f->synth_height, "synthetic frame height")
      ->capture_default_str();
  app->add_option("--synth-seed", f->synth_seed, "synthetic generator seed")->capture_default_str();
  app->add_option("--limit", f->limit, "load at most this many inputs (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

absl::Status CheckOneCalibration(const std::vector<rpc::FrameInput>& inputs) {
  if (inputs.empty()) return absl::OkStatus();
  const rpc::FrameInput& first = inputs.front();
  for (const rpc::FrameInput& in : inputs) {
    if (!first.has_calibration && !in.radar.empty()) {
      return UsageError(absl::StrCat("stream: frame '", in.id,
                                     "' has radar points, but the first frame (whose calibration "
                                     "the stream carries) has no calibration"));
    }
    if (first.has_calibration && in.has_calibration &&
        (in.calibration.t_camera_radar != first.calibration.t_camera_radar ||
         in.calibration.projection != first.calibration.projection)) {
      return UsageError(absl::StrCat("stream: frame '", in.id, "' has another calibration than '",
                                     first.id,
                                     "'; a stream carries one (its config's): stream the frames "
                                     "of each camera and radar separately"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<LoadedInputs> LoadInputs(const InputFlags& f, bool per_frame) {
  const int sources =
      !f.dataset.empty() + !f.frames_dir.empty() + !f.image.empty() + (f.synthetic > 0);
  if (sources != 1) {
    return UsageError(
        "give exactly one input source: --dataset, --frames-dir, --image or --synthetic N");
  }
  std::vector<rpc::FrameInput> out;
  std::string split;
  if (!f.dataset.empty()) {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(out, FromDataset(f, per_frame, &split));
  } else if (!f.frames_dir.empty()) {
    if (f.prompt.empty()) return UsageError("--frames-dir needs --prompt");
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(out, FromDirectory(f));
  } else if (!f.image.empty()) {
    if (f.prompt.empty()) return UsageError("--image needs --prompt");
    if (!f.radar.empty() && f.calib.empty()) return UsageError("--radar needs --calib");
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(rpc::FrameInput in,
                                    rpc::LoadFileInput(f.image, f.radar, f.calib, f.prompt));
    out.push_back(std::move(in));
  } else {
    POTAMOI_CLIENT_ASSIGN_OR_RETURN(out, internal::GenerateSynthetic(f));
  }
  if (out.empty()) return absl::InvalidArgumentError("the input source has no frames");
  if (!f.prompt.empty()) {
    for (rpc::FrameInput& in : out) in.prompt = f.prompt;
  }
  LoadedInputs loaded;
  const size_t n = out.size();
  loaded.frames = std::move(out);
  if (!f.dataset.empty()) {
    loaded.description = absl::StrCat("dataset ", f.dataset, " (", split, ", ", n,
                                      per_frame ? " frames)" : " samples)");
  } else if (!f.frames_dir.empty()) {
    loaded.description = absl::StrCat("frames ", f.frames_dir, " (", n, " images)");
  } else if (!f.image.empty()) {
    loaded.description = absl::StrCat("image ", f.image);
  } else {
    loaded.description = absl::StrCat("synthetic (", n, " scenes ", f.synth_width, "x",
                                      f.synth_height, ", seed ", f.synth_seed, ")");
  }
  return loaded;
}

bool HaveSynthetic() { return internal::kHaveSynthetic; }

}  // namespace potamoi::client
