// Draws of the perturbation models (perturbations.h) for a plan: an occluder, a cast shadow or a
// reflection placed so that once in place it covers a target share of the dial, or reaches a
// target strength on the scale of FrameTruth::perturbation (truth.h), and when it arrives within
// a video of T seconds: in place from the start, or moving in from 15-60 % of T, in place by
// 85 % of T.
#pragma once

#include <optional>

#include "simulator/perturbations.h"
#include "simulator/plan.h"
#include "simulator/random.h"
#include "simulator/scenario.h"

namespace wmfc::synth {

// An occluder that covers `target` (0..1) of the dial samples, or of the needle when `needle`;
// `harmless`: `target` of the dial while keeping off the needle. Empty when no placement
// reaches the target, or a harmless one would touch the needle.
std::optional<Occluder> make_occluder(Rng& rng, const Plan& plan, double T, double target,
                                      bool needle, bool harmless);

// A cast shadow whose mean strength over the dial reaches `target_strength` once in place; in
// place from the start with probability `static_share`. Empty when it cannot reach it.
std::optional<ShadowCaster> make_shadow(Rng& rng, const Plan& plan, double T,
                                        double target_strength, double static_share);

// A reflection on the dial glass of strength `target_strength` once ramped in; `weak`: the
// faint one of every video instead (peak 0.03-0.12, from the start; the target is ignored).
Highlight make_highlight(Rng& rng, const Plan& plan, double T, double target_strength, bool weak);

// Puts an OOD-type condition (shadow, glare, blur, low light) of `strength` (the scale of
// FrameTruth::perturbation) on the plan: an OOD video's own, or a success video's mild
// nuisance. False when it cannot reach the strength; other kinds add nothing.
bool add_condition(Rng& rng, Plan* plan, Scenario kind, double strength, double T);

}  // namespace wmfc::synth
