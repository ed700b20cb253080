// `wmfc synth`: the gauge-inspection simulator (simulator/), plus two helpers for
// photo-backed scenes: `synth dials` finds the dial in each photo of a folder and writes the
// CSV, `synth check-dials` draws a CSV's outlines on a contact sheet for checking by eye.
#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/artifacts.h"
#include "core/config.h"
#include "core/errors.h"
#include "core/runtime.h"
#include "reading/dial.h"
#include "simulator/dataset.h"
#include "simulator/options.h"
#include "simulator/photos.h"

namespace wmfc::cli {
namespace fs = std::filesystem;

namespace {

struct SynthArgs {
  std::string config = "experiments/synth.yaml";
  std::string out;
  std::int64_t seed = -1;
  std::int64_t video_seed = -1;
  std::string regime;
  std::string scale;
  std::string contact_sheet;
  std::vector<std::string> splits;
  std::vector<std::string> set;
};

struct DialArgs {
  std::string photos;
  std::string out;
  std::string circles;
  std::string sheet;
};

void write_png(const fs::path& path, const cv::Mat& image) {
  atomic_write_with(path, [&](const fs::path& tmp) {
    if (!cv::imwrite(tmp.string(), image))
      throw RuntimeError(path.string() + ": cannot write image");
  });
}

void run_synth(const SynthArgs& a, const CLI::App& app) {
  if (a.out.empty()) throw UsageError("synth: --out DIR is required");
  if (app.count("--config") == 0 && !fs::exists(a.config)) {
    throw UsageError("synth: no --config given and " + a.config +
                     " is not here; run from the wmfc source folder or pass --config");
  }
  Config config = Config::load(a.config, a.set);
  synth::SynthOptions options = synth::synth_options_from(config.root());
  config.root().reject_unknown();
  if (a.seed >= 0) options.seed = static_cast<std::uint64_t>(a.seed);
  if (a.video_seed >= 0) options.video_seed = a.video_seed;
  if (!a.regime.empty()) {
    const auto regime = parse_regime(a.regime);
    if (!regime) throw UsageError("--regime: unknown regime '" + a.regime + "' (site|new_scenes)");
    options.regime = *regime;
  }
  if (!a.scale.empty()) {
    if (!options.scales.count(a.scale)) {
      throw UsageError("--scale: unknown scale '" + a.scale + "' (" +
                       synth::scale_names(options.scales) + ")");
    }
    options.scale = a.scale;
  }
  for (const std::string& name : a.splits) {
    const std::optional<Split> split = parse_split(name);
    if (!split) throw UsageError("--splits: unknown split '" + name + "' (train|val|calib|test)");
    options.splits.push_back(*split);
  }
  if (!options.splits.empty() && options.regime == Regime::kSite &&
      std::find(options.splits.begin(), options.splits.end(), Split::kTrain) ==
          options.splits.end()) {
    throw UsageError(
        "--splits: a site's data set needs its train split (every station of the other splits "
        "is trained on); the unseen-site set (--regime new_scenes) may hold the test split alone");
  }
  const synth::RenderOptions render = options.render_for_scale();
  spdlog::info(
      "synth: scale {} ({} videos, {}x{} at {} fps, {} s), regime {}, site seed {}, video seed "
      "{}, photo share {}",
      options.scale, options.selected_scale().total(), render.frame.width, render.frame.height,
      render.fps, render.duration_s, to_string(options.regime), options.seed, options.videos_seed(),
      options.photos.fraction);
  const synth::DatasetSummary s =
      synth::generate_dataset(options, a.out, threads_in_use(), a.contact_sheet);
  const Manifest m = load_manifest(fs::path(a.out) / "manifest.yaml");
  std::printf(
      "wrote %d videos (%d frames) to %s in %.1f s; %d photo-backed, %d photo draws fell back to "
      "procedural scenes\n",
      s.videos, s.frames, a.out.c_str(), s.seconds, s.photo_backed, s.photo_fallbacks);
  if (s.regime == Regime::kSite) {
    std::printf("regime site: %s, %d stations (%d photo-backed), video seed %llu\n", s.site.c_str(),
                s.stations, s.photo_stations,
                static_cast<unsigned long long>(options.videos_seed()));
  } else {
    std::printf("regime new_scenes: every video a new scene, none of %s's %d stations\n",
                s.site.c_str(), s.stations);
  }
  std::printf("%s", m.counts_table().c_str());
  std::vector<std::string> order = {"success"};
  for (const auto& list : {options.failure_scenarios, options.ood_scenarios}) {
    for (const auto sc : list)
      order.emplace_back(synth::to_string(sc));
  }
  std::printf("\nthe gauge reader on each video's final second (docs/simulator.md):\n%s",
              synth::readability_table(order, s.readability).c_str());
  if (!a.contact_sheet.empty()) std::printf("contact sheet: %s\n", a.contact_sheet.c_str());
}

void run_dials(const DialArgs& a) {
  const synth::PhotoAnnotation annotation = synth::annotate_photos(a.photos);
  atomic_write_text(a.out, synth::photo_csv(annotation.found) + annotation.missing);
  std::printf("%s: dial outlines of %zu of %zu photos\n", a.out.c_str(), annotation.found.size(),
              annotation.photos);
  if (!a.sheet.empty()) {
    write_png(a.sheet, synth::photo_sheet(annotation.found));
    std::printf("sheet: %s\n", a.sheet.c_str());
  }
}

void run_check_dials(const DialArgs& a) {
  const fs::path folder(a.photos);
  const fs::path circles = a.circles.empty() ? folder / "dials.csv" : fs::path(a.circles);
  const synth::PhotoLibrary library =
      synth::load_photo_library(folder, circles, "photos", "--circles");
  const auto read =
      std::count_if(library.photos.begin(), library.photos.end(),
                    [](const synth::PhotoDial& p) { return !std::isnan(p.needle_angle_deg); });
  std::printf("%s: %zu photos, every outline inside its image; the reader reads %zd of them\n",
              circles.string().c_str(), library.photos.size(), static_cast<std::ptrdiff_t>(read));
  for (const auto& p : library.photos) {
    if (std::isnan(p.needle_angle_deg)) {
      std::printf("  not read: %s\n", p.file.c_str());
    } else {
      std::printf("  %s: needle at %.1f deg\n", p.file.c_str(), p.needle_angle_deg);
    }
  }
  if (!a.sheet.empty()) {
    write_png(a.sheet, synth::photo_sheet(library.photos));
    std::printf("sheet: %s\n", a.sheet.c_str());
  }
}

struct ReadabilityArgs {
  std::string data;
  std::string config = "experiments/synth.yaml";
  std::string csv;
  std::vector<std::string> set;
};

void run_readability(const ReadabilityArgs& a) {
  Config config = Config::load(a.config, a.set);
  const synth::SynthOptions options = synth::synth_options_from(config.root());
  config.root().reject_unknown();
  const synth::ReadabilityOptions& ro = options.render.readability;
  const fs::path manifest = fs::path(a.data) / "manifest.yaml";
  const synth::DatasetReadability r =
      synth::measure_dataset_readability(manifest, ro, threads_in_use());
  std::printf(
      "the gauge reader on the stored videos of %s (final %.1f s, tolerance %.0f %% of the "
      "sweep):\n%s",
      a.data.c_str(), ro.window_s, 100 * ro.tolerance,
      synth::readability_table(r.scenarios, r.by_scenario, false).c_str());
  std::printf("%d of %zu videos read as their class says\n", synth::videos_agreeing(r, ro),
              r.videos.size());
  if (!a.csv.empty()) {
    atomic_write_text(a.csv, synth::dataset_readability_csv(r, ro));
    std::printf("per video: %s\n", a.csv.c_str());
  }
}

}  // namespace

void add_synth_command(CLI::App& app, Registry& registry) {
  static SynthArgs args;
  static DialArgs dials;
  static DialArgs check;
  static CLI::App* synth = nullptr;
  synth = registry.add(
      app, "synth",
      "generate the simulated gauge-inspection data set (videos, manifest, ground truth)",
      [] { run_synth(args, *synth); });
  synth->add_option("--config", args.config, "simulator config (section `synth`)");
  synth->add_option("--out", args.out, "output folder (replaced only when complete)");
  synth->add_option("--seed", args.seed,
                    "the site's seed, and the videos' unless --video-seed (-1 = the config's "
                    "`seed`)");
  synth->add_option("--video-seed", args.video_seed,
                    "the videos' seed: the same site, other inspections (-1 = synth.video_seed)");
  synth->add_option("--regime", args.regime,
                    "site (videos inspect the site's stations) | new_scenes (a new scene per "
                    "video, none of the site's: the unseen-site set) (empty = synth.regime)");
  synth->add_option("--scale", args.scale,
                    "data-set size: micro|quick|paper (empty = synth.scale)");
  synth
      ->add_option("--splits", args.splits,
                   "render only these splits' videos (train,val,calib,test; default all), each "
                   "the same as in the whole data set")
      ->delimiter(',');
  synth->add_option("--contact-sheet", args.contact_sheet,
                    "also write a PNG of first/middle/last frames of a few videos per scenario");
  synth->add_option("--set", args.set, "override a config key, e.g. synth.photos.fraction=0")
      ->take_all();

  CLI::App* d =
      registry.add(*synth, "dials", "find the dial in each photo of a folder and write the CSV",
                   [] { run_dials(dials); });
  d->add_option("photos", dials.photos, "folder of .jpg/.png photos")->required();
  d->add_option("--out", dials.out, "CSV to write (file,cx,cy,rx,ry,angle_deg)")->required();
  d->add_option("--sheet", dials.sheet, "also write a PNG with the found outlines drawn");

  static ReadabilityArgs readability;
  CLI::App* r = registry.add(
      *synth, "readability",
      "run the gauge reader on the stored videos of a data set and compare with the ground truth",
      [] { run_readability(readability); });
  r->add_option("data", readability.data, "data-set folder (manifest.yaml, videos/, truth/)")
      ->required();
  r->add_option("--config", readability.config, "simulator config (synth.readability)")
      ->capture_default_str();
  r->add_option("--csv", readability.csv, "also write one row per video to this CSV");
  r->add_option("--set", readability.set, "override a config key")->take_all();

  CLI::App* c =
      registry.add(*synth, "check-dials", "validate a photo folder's dial CSV and draw it",
                   [] { run_check_dials(check); });
  c->add_option("photos", check.photos, "folder of photos")->required();
  c->add_option("--circles", check.circles, "dial CSV (empty = PHOTOS/dials.csv)");
  c->add_option("--sheet", check.sheet, "PNG with the outlines drawn");
}

}  // namespace wmfc::cli
