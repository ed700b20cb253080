// The steps of make_plan (plan.h) that make a video show its scenario, one function per
// scenario, and the nuisances every video carries whatever its class. Each step draws from the
// Rng it is given in a fixed order: the order is part of what a seed means.
#pragma once

#include <string>

#include "simulator/plan.h"
#include "simulator/random.h"
#include "simulator/renderer.h"
#include "simulator/trajectory.h"

namespace wmfc::synth {

// wide_angle, planned on the robot base before the operator's approach: orbit angles (rad, in
// `req`) that end on a view past onset.wide_angle_deg, the further the more severe, up to
// options.wide_angle_max_deg. False (with `why`) when a photo is already more oblique.
bool wide_angle_orbit(Rng& rng, const VideoSpec& spec, const RenderOptions& options,
                      const Plan& plan, OperatorRequest* req, std::string* why);

// Nuisances every video has: exposure drift, vignetting, white balance, sensor noise, JPEG,
// focus breathing, needle flicker (procedural gauges), a weak reflection, and now and then a
// minor occluder or a shadow that keeps off the dial.
void add_nuisances(Rng& rng, const VideoSpec& spec, const RenderOptions& options, Plan* plan);

// The scenario's own perturbation, once the trajectory and the nuisances are drawn: an end stop
// (out_of_view), an occluder (occlusion) or an OOD condition of onset.ood_strength or more,
// growing with the severity; success and wide_angle add nothing here. False (with `why`) when
// the draw cannot reach it.
bool add_scenario(Rng& rng, const VideoSpec& spec, const RenderOptions& options, Plan* plan,
                  std::string* why);

// Success videos, at nuisance.mild_condition_rate: one mild shadow, glare, blur or dimming of
// strength up to nuisance.mild_condition_max, which leaves the gauge readable (the class is "an
// accurate reading is possible", whatever the picture carries). False (with `why`) when it
// cannot reach its strength.
bool add_mild_condition(Rng& rng, const VideoSpec& spec, const RenderOptions& options, Plan* plan,
                        std::string* why);

}  // namespace wmfc::synth
