#include "simulator/scenario_plans.h"

#include <algorithm>
#include <cmath>

#include "simulator/perturbation_plans.h"
#include "simulator/truth.h"

namespace wmfc::synth {

bool wide_angle_orbit(Rng& rng, const VideoSpec& spec, const RenderOptions& o, const Plan& plan,
                      OperatorRequest* req, std::string* why) {
  const OnsetRules& rules = o.onset;
  const double angle = (rules.wide_angle_deg + 2 +
                        spec.severity * (o.wide_angle_max_deg - rules.wide_angle_deg - 2)) *
                       kDeg;
  double alpha = angle;
  if (plan.photo) {
    const double c = std::cos(angle) / std::cos(plan.base_angle_deg * kDeg);
    if (c >= 1) {
      *why = "photo already more oblique than asked";
      return false;
    }
    alpha = std::acos(c);
  }
  req->orbit1 = rng.sign() * alpha;
  req->orbit0 = rng.chance(0.4) ? req->orbit1 : req->orbit1 * rng.uniform(0.0, 0.9);
  return true;
}

void add_nuisances(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan) {
  const double T = o.duration_s;
  const NuisanceOptions& nu = o.nuisance;
  plan->exposure0 = rng.uniform(0.88, 1.12);
  const double drift = rng.uniform(0.2, 1.0) * nu.exposure_drift;
  for (int i = 0; i < 3; ++i) {
    plan->exposure_drift.push_back(
        {drift / 3 * rng.uniform(0.5, 1.5), rng.uniform(0.03, 0.3), rng.uniform(0, 2 * M_PI)});
  }
  plan->vignette = rng.uniform(0, nu.vignette_max);
  plan->white_balance = {rng.uniform(0.95, 1.05), 1.0, rng.uniform(0.95, 1.05)};
  plan->read_noise = rng.uniform(nu.read_noise_min, nu.read_noise_max);
  plan->shot_noise = rng.uniform(0.004, 0.015);
  const int quality = rng.integer(nu.jpeg_quality_min, nu.jpeg_quality_max);
  plan->jpeg_quality = nu.jpeg_quality_max > 0 && rng.chance(nu.jpeg_rate) ? quality : 0;
  plan->exposure_time = rng.uniform(0.3, 0.9) / o.fps;
  plan->af_gain = rng.uniform(0.2, 0.6);
  if (!plan->photo) {
    plan->flicker.push_back(
        {rng.uniform(0.0005, 0.004), rng.uniform(2, 6), rng.uniform(0, 2 * M_PI)});
    plan->flicker.push_back(
        {rng.uniform(0.0005, 0.003), rng.uniform(6, 11), rng.uniform(0, 2 * M_PI)});
    if (rng.chance(0.3))
      plan->flicker.push_back(
          {rng.uniform(0.002, 0.008), rng.uniform(0.5, 2), rng.uniform(0, 2 * M_PI)});
  }
  if (!plan->photo || rng.chance(0.5))
    plan->highlights.push_back(make_highlight(rng, *plan, T, 0, true));
  if (spec.scenario != Scenario::kOcclusion && rng.chance(nu.minor_occluder_rate)) {
    if (auto oc = make_occluder(rng, *plan, T, rng.uniform(0.005, 0.06), false, true))
      plan->occluders.push_back(*oc);
  }
  if (spec.scenario != Scenario::kShadow && rng.chance(nu.background_shadow_rate)) {
    if (auto sc = make_shadow(rng, *plan, T, rng.uniform(0.0, 0.08), 0.3))
      plan->shadows.push_back(*sc);
  }
}

namespace {

// out_of_view: a pan or tilt end stop, on the side the operator comes from, that leaves more
// than onset.hidden_fraction of the dial outside the final frame (the more severe, the more).
bool plan_out_of_view(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan,
                      std::string* why) {
  const double T = o.duration_s;
  const OnsetRules& rules = o.onset;
  const double aspect = static_cast<double>(o.frame.width) / o.frame.height;
  const CameraPose end_pose = plan->trajectory.at(T);
  Trajectory& tr = plan->trajectory;
  int axis = rng.chance(0.7) ? 0 : 1;
  if (plan->photo) {
    // The end stop sits on the axis the operator mostly moves along.
    const double vfov0 =
        hfov_for_focal(tr.at(0).focal, o.frame.width) * o.frame.height / o.frame.width;
    axis = std::abs(tr.error0.x) / (vfov0 * aspect) >= std::abs(tr.error0.y) / vfov0 ? 0 : 1;
  }
  const double e0 = axis == 0 ? tr.error0.x : tr.error0.y;
  const double side = e0 >= 0 ? 1.0 : -1.0;
  const double final_angle = axis == 0 ? plan->final_aim.x : plan->final_aim.y;
  const double want = std::min(0.85, 1.0 - rules.hidden_fraction - 0.03) - 0.6 * spec.severity;
  const double hfov1 = hfov_for_focal(end_pose.focal, o.frame.width);
  // Bisection on how far past the final aim the stop sits, for the final visible share.
  double lo = 0, hi = 1.5 * hfov1;
  for (int it = 0; it < 30; ++it) {
    const double d = 0.5 * (lo + hi);
    tr.limit_axis = axis, tr.limit_value = final_angle + side * d, tr.limit_side = side,
    tr.limit_hit = -1;
    tr.limit_bounce = 0;
    (truth_at(*plan, T, o).visible_fraction > want ? lo : hi) = d;
  }
  const double limit = final_angle + side * hi;
  tr.limit_axis = -1;
  // The approach must come from beyond the end stop.
  const double start_angle = (axis == 0 ? tr.at(0).pan : tr.at(0).tilt);
  const double hfov0 = hfov_for_focal(tr.at(0).focal, o.frame.width);
  if (plan->photo && side * (start_angle - limit) < 0.15 * hfov0) {
    *why = "the photo view does not start beyond the end stop";
    return false;
  }
  if (side * (start_angle - limit) < 0.15 * hfov0) {
    const double shift =
        side * (0.15 * hfov0 + rng.uniform(0.0, 0.3) * hfov0) - (start_angle - limit);
    cv::Point2d add = axis == 0 ? cv::Point2d(shift, 0) : cv::Point2d(0, shift);
    tr.error0 += add;
    tr.moves.front().delta -= add;
  }
  tr.limit_axis = -1;
  tr.set_limit(axis, limit, side, rng.uniform(0.002, 0.01) * hfov1);
  return true;
}

// occlusion: something that prevents a reading, over the needle (half the procedural gauges)
// or over most of the dial.
bool plan_occlusion(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan,
                    std::string* why) {
  const OnsetRules& rules = o.onset;
  const double s = spec.severity;
  const bool needle = !plan->photo && rng.chance(0.5);
  const double target = needle ? std::min(0.95, rules.needle_occluded_fraction + 0.15 + 0.35 * s)
                               : std::min(0.9, rules.occluded_fraction + 0.2 + 0.45 * s);
  auto oc = make_occluder(rng, *plan, o.duration_s, target, needle, false);
  if (!oc) {
    *why = "occluder cannot reach its coverage";
    return false;
  }
  plan->occluders.push_back(*oc);
  return true;
}

// shadow, glare, blur, low_light: the condition, beyond where an observer tells it from a
// success's mild nuisances (and where the reader stops reading; the readability check redraws
// any exception).
bool plan_ood(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan,
              std::string* why) {
  const OnsetRules& rules = o.onset;
  const double ood_target =
      rules.ood_strength + 0.1 + (0.98 - rules.ood_strength - 0.1) * spec.severity;
  if (!add_condition(rng, plan, spec.scenario, ood_target, o.duration_s)) {
    *why = "the condition cannot reach its strength";
    return false;
  }
  return true;
}

}  // namespace

bool add_scenario(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan,
                  std::string* why) {
  switch (spec.scenario) {
    case Scenario::kSuccess:
    case Scenario::kWideAngle:
      return true;
    case Scenario::kOutOfView:
      return plan_out_of_view(rng, spec, o, plan, why);
    case Scenario::kOcclusion:
      return plan_occlusion(rng, spec, o, plan, why);
    default:
      return plan_ood(rng, spec, o, plan, why);
  }
}

bool add_mild_condition(Rng& rng, const VideoSpec& spec, const RenderOptions& o, Plan* plan,
                        std::string* why) {
  if (spec.scenario == Scenario::kSuccess && rng.chance(o.nuisance.mild_condition_rate)) {
    const Scenario kinds[] = {Scenario::kShadow, Scenario::kGlare, Scenario::kBlur,
                              Scenario::kLowLight};
    const Scenario kind = kinds[rng.integer(0, 3)];
    if (!add_condition(rng, plan, kind, rng.uniform(0.05, o.nuisance.mild_condition_max),
                       o.duration_s)) {
      *why = "the mild condition cannot reach its strength";
      return false;
    }
  }
  return true;
}

}  // namespace wmfc::synth
