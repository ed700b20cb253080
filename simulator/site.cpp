#include "simulator/site.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "core/errors.h"
#include "simulator/plan.h"
#include "simulator/procedural_layout.h"

namespace wmfc::synth {

namespace {

constexpr std::uint64_t kStationStream = 0x5174;
constexpr std::uint64_t kPhotoChoiceStream = 0x9401;
constexpr std::uint64_t kTrialStream = 0x7e57;

bool has(const std::vector<Scenario>& list, Scenario s) {
  return std::find(list.begin(), list.end(), s) != list.end();
}

// A procedural station from its seed: the dial's radius (40-80 mm), the wall, mount, gauge and
// surroundings (random_procedural_scene), where the robot stands (1.2-4 m in front) and the
// direction of its path, then the paint's seed: the ranges a new scene is drawn from (plan.cpp).
void draw_procedural_station(Station* st) {
  Rng rng(st->seed);
  st->dial_radius_mm = rng.uniform(40, 80);
  Rng scene_rng = rng.fork(2);
  st->scene = random_procedural_scene(scene_rng, st->dial_radius_mm);
  st->standoff_mm = rng.uniform(1200, 4000);
  st->path_angle = rng.normal(0, 0.35);
  st->paint_seed = rng.next();
}

}  // namespace

const char* to_string(Environment e) {
  return e == Environment::kPhoto ? "photo" : "procedural";
}

std::string Station::scene_name() const {
  return photo() ? photo_file : "procedural:" + scene.wall_name;
}

std::vector<std::string> Site::photo_files() const {
  std::vector<std::string> out;
  for (const auto& s : stations) {
    if (s.photo()) out.push_back(s.photo_file);
  }
  return out;
}

bool Station::hosts_scenario(Scenario s) const {
  return has(hosts, s);
}

std::vector<Scenario> photo_station_scenarios(const PhotoLibrary& photos, int index,
                                              const RenderOptions& options,
                                              const std::vector<Scenario>& scenarios) {
  const PhotoDial& photo = photos.photos[static_cast<std::size_t>(index)];
  Station trial;
  trial.id = "trial";
  trial.environment = Environment::kPhoto;
  trial.photo_index = index;
  trial.photo_file = photo.file;
  const auto station = std::make_shared<const Station>(trial);
  std::uint64_t name_seed = kTrialStream;
  for (const unsigned char c : photo.file)
    name_seed = mix_seed(name_seed, c);
  std::vector<Scenario> hosted;
  bool failure = false, required = true;
  std::vector<Scenario> list = {Scenario::kSuccess};
  for (Scenario s : scenarios) {
    if (!has(list, s)) list.push_back(s);
  }
  for (Scenario s : list) {
    const bool is_failure = class_of(s) == VideoClass::kFailure;
    bool ok = s != Scenario::kWideAngle && photo_suits(photo, s, options);
    for (int k = 0; ok && k < kPhotoTrials; ++k) {
      VideoSpec v;
      v.id = photo.file;
      v.scenario = s;
      v.severity = k / static_cast<double>(kPhotoTrials - 1);
      v.seed = mix_seed(name_seed, static_cast<std::uint64_t>(static_cast<int>(s) * 64 + k));
      v.station = station;
      try {
        ok = render_video(v, options, &photos, false).attempts <= kPhotoTrialDraws;
      } catch (const RuntimeError&) {
        ok = false;  // no draw in render_video's budget
      }
    }
    if (ok) {
      hosted.push_back(s);
      failure = failure || is_failure;
    } else if (!is_failure) {
      required = false;
      break;
    }
  }
  if (!required || !failure) return {};
  return hosted;
}

Site make_site(std::uint64_t seed, int stations, double photo_fraction, const PhotoLibrary* photos,
               const RenderOptions& options, const std::vector<Scenario>& scenarios) {
  if (stations < 1) {
    throw ConfigError("a site needs at least one station, got " + std::to_string(stations));
  }
  int photo_stations = 0;
  if (photo_fraction > 0) {
    photo_stations = static_cast<int>(std::lround(photo_fraction * stations));
    // wide_angle is never photo-backed: it needs a procedural station to happen at.
    if (has(scenarios, Scenario::kWideAngle))
      photo_stations = std::min(photo_stations, stations - 1);
  }
  std::vector<int> chosen;
  std::vector<std::vector<Scenario>> hosts;
  if (photo_stations > 0) {
    if (photos == nullptr) {
      throw RuntimeError("a site with " + std::to_string(photo_stations) +
                         " photo stations needs the photo library");
    }
    std::vector<int> order(photos->photos.size());
    for (std::size_t i = 0; i < order.size(); ++i)
      order[i] = static_cast<int>(i);
    Rng shuffle(mix_seed(seed, kPhotoChoiceStream));
    for (std::size_t i = order.size(); i > 1; --i) {
      std::swap(order[i - 1],
                order[static_cast<std::size_t>(shuffle.integer(0, static_cast<int>(i) - 1))]);
    }
    for (int index : order) {
      if (static_cast<int>(chosen.size()) == photo_stations) break;
      std::vector<Scenario> h = photo_station_scenarios(*photos, index, options, scenarios);
      if (h.empty()) continue;
      chosen.push_back(index);
      hosts.push_back(std::move(h));
    }
    if (static_cast<int>(chosen.size()) < photo_stations) {
      throw DataError(photos->folder.string() + ": " + std::to_string(chosen.size()) + " of " +
                      std::to_string(photos->photos.size()) +
                      " photos can host a station (success, every OOD scenario and a failure "
                      "scenario in trial inspections); the site needs " +
                      std::to_string(photo_stations) +
                      " (synth.photos.fraction x stations): add photos or lower the fraction");
    }
  }
  Site site;
  site.seed = seed;
  site.name = "site-" + std::to_string(seed);
  const int procedural = stations - photo_stations;
  for (int k = 0; k < stations; ++k) {
    Station st;
    char id[16];
    std::snprintf(id, sizeof(id), "st%02d", k + 1);
    st.id = id;
    st.seed = mix_seed(mix_seed(seed, kStationStream), static_cast<std::uint64_t>(k));
    if (k < procedural) {
      st.environment = Environment::kProcedural;
      draw_procedural_station(&st);
      st.hosts = scenarios;
    } else {
      st.environment = Environment::kPhoto;
      st.photo_index = chosen[static_cast<std::size_t>(k - procedural)];
      st.photo_file = photos->photos[static_cast<std::size_t>(st.photo_index)].file;
      st.hosts = hosts[static_cast<std::size_t>(k - procedural)];
    }
    site.stations.push_back(std::move(st));
  }
  return site;
}

PhotoLibrary without_photos(const PhotoLibrary& photos, const std::vector<std::string>& files) {
  PhotoLibrary out = photos;
  out.photos.clear();
  for (const auto& p : photos.photos) {
    if (std::find(files.begin(), files.end(), p.file) == files.end()) out.photos.push_back(p);
  }
  return out;
}

ProceduralScene relit(const ProceduralScene& scene, Rng& rng) {
  ProceduralScene out = scene;
  auto layout = std::make_shared<ProceduralLayout>(*scene.layout);
  redraw_light_levels(rng, layout.get());
  out.layout = layout;
  return out;
}

}  // namespace wmfc::synth
