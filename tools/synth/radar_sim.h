// 4D radar simulation (spec §9.1, §9.3, §9.5): returns from object surfaces (count by
// category, falling with distance, random dropouts; occluded surfaces return nothing),
// range / azimuth / elevation noise at the EAGLE's resolutions, ego-motion-compensated
// radial velocity and raw doppler, SNR by category, multipath ghosts below the water
// surface, wakes, bank / building clutter with ~0 velocity and a few water-clutter points.
// Every point is projected through the calibration into (u, v); object returns carry the
// category label and instance id, everything else -1.
//
// Pure function of its inputs and the Rng; thread-safe.
#pragma once

#include <vector>

#include "data/sample.h"
#include "opencv2/core/mat.hpp"
#include "tools/synth/camera_model.h"
#include "tools/synth/object_model.h"
#include "tools/synth/rng.h"
#include "tools/synth/scene_render.h"

namespace potamoi::synth {

// `visible[i]` says whether objects[i] is visible in the image; `instance_map` is the
// renderer's CV_16U map, used to drop returns from surfaces hidden behind other objects.
std::vector<data::RadarPoint> SimulateRadar(const std::vector<ObjectSpec>& objects,
                                            const std::vector<bool>& visible,
                                            const cv::Mat& instance_map, const Scenery& scenery,
                                            const CameraModel& cam, double timestamp, Rng& rng);

}  // namespace potamoi::synth
