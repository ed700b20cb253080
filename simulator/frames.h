// Draws the frames of a plan (plan.h) on its painted scene (scene.h).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "simulator/plan.h"
#include "simulator/renderer.h"
#include "simulator/scene.h"

namespace wmfc::synth {

// options.frames() BGR frames of options.frame size. Each is the scene through the camera,
// averaged over sub-frame samples of the exposure when the camera moves, with the needle and the
// occluders drawn on; then cast shadows, exposure and lens, reflections, dimming, blur, sensor
// noise and JPEG, in that order. Deterministic in (plan, scene, options, seed).
std::vector<cv::Mat> render_frames(const Plan& plan, const Scene& scene,
                                   const RenderOptions& options, std::uint64_t seed);

}  // namespace wmfc::synth
