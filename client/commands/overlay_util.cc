#include "client/commands/overlay_util.h"

#include "client/internal/status_macros.h"
#include "client/rpc/response.h"

namespace potamoi::client {

absl::StatusOr<output::OverlayInput> MakeOverlayInput(const rpc::FrameInput& input,
                                                      const v1::GroundResponse& response) {
  output::OverlayInput in;
  for (const v1::Target& t : response.targets()) {
    output::OverlayTarget ot;
    ot.box = {t.box().x1(), t.box().y1(), t.box().x2(), t.box().y2()};
    ot.score = t.score();
    ot.radar_point_count = static_cast<int>(t.radar_point_count());
    ot.range_m = t.range_m();
    ot.radial_velocity_mps = t.radial_velocity_mps();
    ot.radar_from_box = t.radar_from_box();
    in.targets.push_back(ot);
  }
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(in.mask, rpc::MaskFromProto(response.mask()));
  in.radar = input.radar;
  in.calibration = input.has_calibration ? &input.calibration : nullptr;
  return in;
}

absl::Status WriteOverlay(const std::filesystem::path& path, const rpc::FrameInput& input,
                          const v1::GroundResponse& response) {
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(cv::Mat bgr, rpc::DecodeImage(input.image_bytes));
  POTAMOI_CLIENT_ASSIGN_OR_RETURN(output::OverlayInput in, MakeOverlayInput(input, response));
  return output::WritePng(path, output::DrawOverlay(bgr, in));
}

}  // namespace potamoi::client
