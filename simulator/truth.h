// Per-frame ground truth of a plan (plan.h), computed from the scene geometry and the
// perturbation models, not from pixels; and the strength scale of the OOD-type perturbations
// that FrameTruth::perturbation reports.
#pragma once

#include <cmath>
#include <vector>

#include "simulator/plan.h"
#include "simulator/renderer.h"
#include "simulator/scenario.h"

namespace wmfc::synth {

// Strength scales of the OOD-type perturbations (FrameTruth::perturbation, docs/simulator.md):
// 1 is a condition far past what the gauge reader reads through. Light is measured in stops
// (log of the attenuation), as exposure is: strength 1 = 1/50 of the light left.
inline const double kStopsFull = std::log(50.0);
constexpr double kGlareFull = 0.9;   // mean added intensity over the dial (white = 1)
constexpr double kBlurFull = 0.025;  // effective Gaussian sigma, fraction of the frame height

// Strength of a light loss to `transmission` (of 1; floored at 1e-4) on the scale above.
double stops_strength(double transmission);

// The ground truth of the frame at time t (s).
FrameTruth truth_at(const Plan& plan, double t, const RenderOptions& options);

// One per frame, frame k at k / fps.
std::vector<FrameTruth> all_truth(const Plan& plan, const RenderOptions& options);

}  // namespace wmfc::synth
