// A site: the fixed facility a data set inspects again and again, as in the paper (one
// facility's gauges filmed in training, calibration and test; docs/simulator.md, "Sites").
//
// A site is a list of gauge stations in two environments: procedural stations (a wall, a mount
// and a gauge with its own face, range and surroundings, drawn from the station's seed) and
// photo-backed stations (one real photograph each). A station's scene is the same in every one
// of its videos; each video (renderer.h, VideoSpec::station) draws its own trajectory, PTZ
// start, needle reading, lighting, nuisances and class event from the video's seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "simulator/photos.h"
#include "simulator/random.h"
#include "simulator/renderer.h"
#include "simulator/scene.h"

namespace wmfc::synth {

enum class Environment { kProcedural, kPhoto };
const char* to_string(Environment e);  // "procedural" | "photo"

struct Station {
  std::string id;  // "st01", ... (unique within its site)
  Environment environment = Environment::kProcedural;
  std::uint64_t seed = 0;  // the station's own stream (its scene), from the site's seed
  // Photo stations: the photo (index into the library the site was made with, and its file).
  int photo_index = -1;
  std::string photo_file;
  // Procedural stations: the scene (gauge style and layout), the dial's radius (mm), the seed of
  // its paint (world-anchored textures), where the robot stands to inspect it (mm in front of
  // the wall) and the direction of the robot's path past it (orbit axis angle, rad).
  ProceduralScene scene;
  double dial_radius_mm = 0;
  std::uint64_t paint_seed = 0;
  double standoff_mm = 0;
  double path_angle = 0;
  // The scenarios its inspections can show: procedural stations every one; photo stations
  // those of their photo's trial inspections (photo_station_scenarios), never wide_angle.
  std::vector<Scenario> hosts;
  bool photo() const { return environment == Environment::kPhoto; }
  bool hosts_scenario(Scenario s) const;
  // "procedural:<wall>" or the photo's file: what scenes.csv and the contact sheet name.
  std::string scene_name() const;
};

struct Site {
  std::string name;  // "site-<seed>"
  std::uint64_t seed = 0;
  std::vector<Station> stations;  // procedural stations first, then photo stations
  // The photo files of the photo stations (what an unseen-site set of this site must not use).
  std::vector<std::string> photo_files() const;
};

// The scenarios of `scenarios` that photo `index` can host at a station, from trial
// inspections: kPhotoTrials videos per scenario (severities 0 to 1), drawn on the ground truth
// only from seeds of the photo's file name, each of which must show its scenario within
// kPhotoTrialDraws draws (a new scene's draw may move to another photo, a station's may not).
// wide_angle is never hosted (an oblique view of a flat photo). Empty when the photo cannot
// host success, every OOD scenario of the list and at least one failure scenario: it backs no
// station. Deterministic in the photo and the options, whatever the site.
constexpr int kPhotoTrials = 6;
constexpr int kPhotoTrialDraws = 15;
std::vector<Scenario> photo_station_scenarios(const PhotoLibrary& photos, int index,
                                              const RenderOptions& options,
                                              const std::vector<Scenario>& scenarios);

// Draws a site of `stations` stations from `seed`: round(photo_fraction x stations) photo
// stations (at most stations - 1 when `scenarios` has wide_angle, which needs a procedural
// station), each on a distinct photo that can host a station (photo_station_scenarios), taken
// in an order shuffled by the seed; the rest procedural. DataError naming the photo folder
// when too few photos can. Deterministic in its arguments.
Site make_site(std::uint64_t seed, int stations, double photo_fraction, const PhotoLibrary* photos,
               const RenderOptions& options, const std::vector<Scenario>& scenarios);

// The library without the photos named in `files`: what an unseen-site set draws from, so that
// none of its videos shows a place of the site.
PhotoLibrary without_photos(const PhotoLibrary& photos, const std::vector<std::string>& files);

// A copy of a station's layout under another inspection's light: overall level, gradient,
// colour temperature and each lamp's strength redrawn (as random_procedural_scene draws them),
// the lamps, fixtures and drop shadows where they are.
ProceduralScene relit(const ProceduralScene& scene, Rng& rng);

}  // namespace wmfc::synth
