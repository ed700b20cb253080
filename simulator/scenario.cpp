#include "simulator/scenario.h"

#include <cmath>

namespace wmfc::synth {

namespace {
const char* const kNames[] = {"success", "out_of_view", "occlusion", "wide_angle",
                              "shadow",  "glare",       "blur",      "low_light"};

bool covered(const FrameTruth& f, const OnsetRules& r) {
  return f.occluded_fraction >= r.occluded_fraction ||
         f.needle_occluded_fraction >= r.needle_occluded_fraction;
}
}  // namespace

const char* to_string(Scenario s) {
  return kNames[static_cast<int>(s)];
}

std::optional<Scenario> parse_scenario(const std::string& text) {
  for (int i = 0; i < 8; ++i) {
    if (text == kNames[i]) return static_cast<Scenario>(i);
  }
  return std::nullopt;
}

VideoClass class_of(Scenario s) {
  switch (s) {
    case Scenario::kSuccess:
      return VideoClass::kSuccess;
    case Scenario::kOutOfView:
    case Scenario::kOcclusion:
    case Scenario::kWideAngle:
      return VideoClass::kFailure;
    default:
      return VideoClass::kOod;
  }
}

const std::vector<std::string>& failure_scenario_names() {
  static const std::vector<std::string> names = {"out_of_view", "occlusion", "wide_angle"};
  return names;
}

const std::vector<std::string>& ood_scenario_names() {
  static const std::vector<std::string> names = {"shadow", "glare", "blur", "low_light"};
  return names;
}

bool success_view(const FrameTruth& f, const OnsetRules& r, cv::Size frame) {
  const double h = frame.height;
  const cv::Point2d c(0.5 * frame.width, 0.5 * h);
  return f.dial_inside &&
         std::hypot(f.dial_center.x - c.x, f.dial_center.y - c.y) <= r.central_fraction * h &&
         f.dial_radius >= r.readable_size * h && f.view_angle_deg <= r.success_max_angle_deg &&
         !covered(f, r) && !f.at_limit;
}

int onset_frame(const std::vector<FrameTruth>& truth, Scenario s, const OnsetRules& r,
                cv::Size frame) {
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const FrameTruth& f = truth[k];
    const bool judged = f.visible_fraction >= r.judge_visible;
    bool hit = false;
    switch (s) {
      case Scenario::kSuccess:
        hit = success_view(f, r, frame);
        break;
      case Scenario::kOutOfView:
        hit = f.at_limit && 1.0 - f.visible_fraction > r.hidden_fraction;
        break;
      case Scenario::kOcclusion:
        hit = judged && covered(f, r);
        break;
      case Scenario::kWideAngle:
        hit = judged && f.view_angle_deg >= r.wide_angle_deg;
        break;
      case Scenario::kShadow:
      case Scenario::kGlare:
        hit = judged && f.perturbation >= r.ood_strength;
        break;
      case Scenario::kBlur:
      case Scenario::kLowLight:
        hit = f.perturbation >= r.ood_strength;
        break;
    }
    if (hit) return static_cast<int>(k);
  }
  return -1;
}

bool scenario_holds(const std::vector<FrameTruth>& truth, Scenario s, const OnsetRules& r,
                    cv::Size frame, std::string* why) {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (truth.empty()) return fail("no frames");
  const FrameTruth& last = truth.back();
  double max_angle = 0, max_perturbation = 0, max_occluded = 0, max_needle = 0;
  bool limit = false;
  for (const auto& f : truth) {
    max_angle = std::max(max_angle, f.view_angle_deg);
    max_perturbation = std::max(max_perturbation, f.perturbation);
    max_occluded = std::max(max_occluded, f.occluded_fraction);
    max_needle = std::max(max_needle, f.needle_occluded_fraction);
    limit = limit || f.at_limit;
  }
  const bool ood = class_of(s) == VideoClass::kOod;
  // Every scenario has exactly one problem: the others must stay below their thresholds.
  if (s != Scenario::kWideAngle && max_angle > r.success_max_angle_deg)
    return fail("view angle too wide");
  if (s != Scenario::kOcclusion &&
      (max_occluded >= r.occluded_fraction || max_needle >= r.needle_occluded_fraction)) {
    return fail("occluded");
  }
  if (!ood && max_perturbation >= r.ood_strength) return fail("perturbed");
  if (s != Scenario::kOutOfView && limit) return fail("at a PTZ limit");
  switch (s) {
    case Scenario::kSuccess:
      if (!success_view(last, r, frame)) return fail("does not end centred and readable");
      break;
    case Scenario::kOutOfView:
      if (!last.at_limit || 1.0 - last.visible_fraction <= r.hidden_fraction) {
        return fail("dial not cut off at the end");
      }
      break;
    case Scenario::kOcclusion:
      if (!covered(last, r) || last.visible_fraction < r.judge_visible)
        return fail("not occluded at the end");
      break;
    case Scenario::kWideAngle:
      if (last.view_angle_deg < r.wide_angle_deg || last.visible_fraction < r.judge_visible) {
        return fail("not oblique at the end");
      }
      break;
    default:
      if (!success_view(last, r, frame)) return fail("trajectory does not end as a success");
      if (last.perturbation < r.ood_strength) return fail("perturbation not present at the end");
  }
  if (onset_frame(truth, s, r, frame) < 0) return fail("no onset");
  return true;
}

}  // namespace wmfc::synth
