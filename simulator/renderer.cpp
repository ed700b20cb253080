#include "simulator/renderer.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/errors.h"
#include "simulator/frames.h"
#include "simulator/plan.h"
#include "simulator/scene.h"
#include "simulator/site.h"
#include "simulator/truth.h"

namespace wmfc::synth {

int RenderOptions::frames() const {
  return std::max(1, static_cast<int>(std::lround(duration_s * fps)));
}

namespace {

constexpr int kPhotoAttempts = 20;
constexpr int kMaxAttempts = 60;

}  // namespace

RenderedVideo render_video(const VideoSpec& spec, const RenderOptions& options,
                           const PhotoLibrary* photos, bool pixels) {
  const bool photos_available = photos != nullptr && !photos->photos.empty();
  std::string last_reason = "no feasible draw";
  int label_redraws = 0;
  for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
    // An oblique view of a flat photo would skew the photo's own 3-D content: wide_angle is
    // always procedural.
    const bool use_photo = spec.station
                               ? spec.station->photo()
                               : spec.photo_backed && spec.scenario != Scenario::kWideAngle &&
                                     photos_available && attempt < kPhotoAttempts;
    if (spec.station && spec.station->photo() && !photos_available) {
      throw RuntimeError(spec.id + ": station " + spec.station->id + " is photo-backed (" +
                         spec.station->photo_file + ") and no photo library was given");
    }
    if (!spec.station && spec.photo_backed && spec.scenario != Scenario::kWideAngle &&
        photos_available && attempt == kPhotoAttempts) {
      spdlog::debug("{}: no photo fits {} after {} draws; using a procedural scene", spec.id,
                    to_string(spec.scenario), kPhotoAttempts);
    }
    Rng rng(mix_seed(spec.seed, static_cast<std::uint64_t>(attempt)));
    std::optional<Plan> plan = make_plan(spec, options, photos, rng, use_photo, &last_reason);
    if (!plan) {
      spdlog::debug("{} draw {}: {}", spec.id, attempt, last_reason);
      continue;
    }
    RenderedVideo video;
    video.truth = all_truth(*plan, options);
    std::string why;
    if (!scenario_holds(video.truth, spec.scenario, options.onset, options.frame, &why)) {
      last_reason = why;
      spdlog::debug("{} draw {} ({}): {}", spec.id, attempt, plan->photo ? "photo" : "procedural",
                    why);
      continue;
    }
    video.onset_frame = onset_frame(video.truth, spec.scenario, options.onset, options.frame);
    video.onset_s = video.onset_frame / options.fps;
    video.photo = plan->photo;
    video.attempts = attempt + 1;
    video.scene = plan->photo ? photos->photos[static_cast<std::size_t>(plan->photo_index)].file
                              : "procedural:" + plan->procedural.wall_name;
    if (pixels) {
      Scene scene;
      if (plan->photo) {
        const PhotoDial& p = photos->photos[static_cast<std::size_t>(plan->photo_index)];
        scene = photo_scene(p, load_photo(p));
      } else {
        const double fine_ppu = fine_resolution(options, plan->dial.major());
        // A station's wall is painted the same in every video (its textures are world-anchored).
        const std::uint64_t paint_seed =
            spec.station ? spec.station->paint_seed
                         : mix_seed(spec.seed, 1000 + static_cast<std::uint64_t>(attempt));
        scene = paint_procedural_scene(plan->procedural, plan->view_bounds, fine_ppu,
                                       plan->coarse_factor, paint_seed);
      }
      video.frames = render_frames(*plan, scene, options,
                                   mix_seed(spec.seed, 2000 + static_cast<std::uint64_t>(attempt)));
      const ReadabilityOptions& ro = options.readability;
      const int first = readability_window_start(static_cast<int>(video.frames.size()),
                                                 video.onset_frame, options.fps, ro);
      video.readability = measure_readability(video.frames, video.truth, first, ro);
      if (ro.enforce && !label_agrees(class_of(spec.scenario), video.readability, ro)) {
        ++label_redraws;
        last_reason = "reads " + std::to_string(video.readability.correct) + " of " +
                      std::to_string(video.readability.frames) + " final frames right";
        spdlog::debug("{} draw {} ({}): {}", spec.id, attempt, video.scene, last_reason);
        continue;
      }
      if (options.store) {
        const std::vector<cv::Mat> stored = options.store(spec, video.frames);
        video.stored = true;
        const VideoReadability after = measure_readability(stored, video.truth, first, ro);
        if (ro.enforce && !label_agrees(class_of(spec.scenario), after, ro)) {
          ++label_redraws;
          last_reason = "reads " + std::to_string(after.correct) + " of " +
                        std::to_string(after.frames) + " final frames right once stored";
          spdlog::debug("{} draw {} ({}): {}", spec.id, attempt, video.scene, last_reason);
          continue;
        }
      }
      video.label_redraws = label_redraws;
    }
    return video;
  }
  const std::string where = spec.station ? " at station " + spec.station->id : "";
  throw RuntimeError(spec.id + ": could not draw a " + to_string(spec.scenario) + where +
                     " video of severity " + std::to_string(spec.severity) + " in " +
                     std::to_string(kMaxAttempts) + " tries (last: " + last_reason + ")");
}

}  // namespace wmfc::synth
