// Sites: the stations a data set inspects again and again, their schedule over the splits, the
// video seed, and the unseen-site set that shares no place with the site.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <map>
#include <set>

#include "core/config.h"
#include "core/errors.h"
#include "simulator/dataset.h"
#include "simulator/options.h"
#include "simulator/photos.h"
#include "simulator/plan.h"
#include "simulator/procedural_layout.h"
#include "simulator/site.h"

namespace wmfc::synth {
namespace {
namespace fs = std::filesystem;

SynthOptions shipped_options(const std::string& scale, const std::vector<std::string>& sets = {}) {
  Config c = Config::load(fs::path(WMFC_SOURCE_DIR) / "experiments/synth.yaml");
  c.set("synth.scale=" + scale);
  for (const auto& s : sets)
    c.set(s);
  SynthOptions o = synth_options_from(c.root());
  c.root().reject_unknown();
  return o;
}

// The shipped photos, loaded once (decoding them and reading every needle takes a moment).
const PhotoLibrary& shipped_photos() {
  static const PhotoLibrary library = [] {
    const SynthOptions o = shipped_options("paper");
    return load_photo_library(o.photos.folder, o.photos.circles);
  }();
  return library;
}

// Per station: videos per split and, for the training split, per class.
struct StationCounts {
  std::array<int, 4> per_split{};
  std::array<int, 3> per_class{};
  std::array<int, 2> train{};  // success, failure
};

std::map<std::string, StationCounts> count_stations(const DatasetPlan& plan) {
  std::map<std::string, StationCounts> out;
  for (const auto& v : plan.videos) {
    StationCounts& c = out[v.station];
    ++c.per_split[static_cast<std::size_t>(v.split)];
    ++c.per_class[static_cast<std::size_t>(v.video_class)];
    if (v.split == Split::kTrain && v.video_class != VideoClass::kOod)
      ++c.train[static_cast<std::size_t>(v.video_class)];
  }
  return out;
}

TEST(SynthSite, PaperSiteSeesEveryStationInTrainingAndAgainInCalibrationAndTest) {
  const SynthOptions o = shipped_options("paper");
  ASSERT_EQ(o.regime, Regime::kSite);
  const DatasetPlan plan = plan_dataset(o, &shipped_photos());
  ASSERT_EQ(plan.videos.size(), 257u);
  EXPECT_EQ(plan.site.name, "site-20240611");
  ASSERT_EQ(plan.site.stations.size(), 14u);
  // round(0.3 x 14) = 4 photo stations on distinct photos, the other 10 procedural.
  EXPECT_EQ(plan.site.photo_files().size(), 4u);
  const auto photo_files = plan.site.photo_files();
  EXPECT_EQ(std::set<std::string>(photo_files.begin(), photo_files.end()).size(), 4u);
  for (std::size_t k = 0; k < 14; ++k) {
    char id[8];
    std::snprintf(id, sizeof(id), "st%02zu", k + 1);
    EXPECT_EQ(plan.site.stations[k].id, id);
    EXPECT_EQ(plan.site.stations[k].photo(), k >= 10);
  }
  int per_class[3] = {}, photo_class[3] = {};
  for (const auto& v : plan.videos) {
    SCOPED_TRACE(v.spec.id);
    ASSERT_TRUE(v.spec.station);
    EXPECT_EQ(v.station, v.spec.station->id);
    EXPECT_EQ(v.site, "site-20240611");
    EXPECT_EQ(v.spec.photo_backed, v.spec.station->photo());
    if (v.spec.scenario == Scenario::kWideAngle) {
      EXPECT_FALSE(v.spec.station->photo());
    }
    ++per_class[static_cast<int>(v.video_class)];
    photo_class[static_cast<int>(v.video_class)] += v.spec.station->photo() ? 1 : 0;
  }
  const auto counts = count_stations(plan);
  ASSERT_EQ(counts.size(), 14u);
  std::array<int, 3> lo{1000, 1000, 1000}, hi{0, 0, 0};
  for (const auto& [station, c] : counts) {
    SCOPED_TRACE(station);
    // Trained in both classes (14 + 14 training videos: exactly one of each per station) ...
    EXPECT_EQ(c.train[0], 1);
    EXPECT_EQ(c.train[1], 1);
    // ... and inspected again in calibration and test.
    EXPECT_GE(c.per_split[static_cast<std::size_t>(Split::kCalib)], 5);
    EXPECT_GE(c.per_split[static_cast<std::size_t>(Split::kTest)], 7);
    for (std::size_t k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], c.per_class[k]);
      hi[k] = std::max(hi[k], c.per_class[k]);
    }
    // A station's share of each class is about the same, so a station says little about the
    // class (one video is 1/110, 1/94 and 1/53 of its class) ...
    const double success = c.per_class[0] / 110.0, failure = c.per_class[1] / 94.0,
                 ood = c.per_class[2] / 53.0;
    EXPECT_NEAR(success, failure, 0.015);
    EXPECT_NEAR(ood, failure, 0.025);
  }
  // ... and the classes spread evenly over the stations ...
  for (std::size_t k = 0; k < 3; ++k)
    EXPECT_LE(hi[k] - lo[k], 3) << "class " << k;
  // ... and neither does the environment.
  for (int c = 0; c < 3; ++c) {
    const double share = static_cast<double>(photo_class[c]) / per_class[c];
    EXPECT_GT(share, 0.2) << "class " << c;
    EXPECT_LT(share, 0.36) << "class " << c;
  }
}

// The smaller scales: as many stations as the training split gives both classes to.
TEST(SynthSite, QuickHasTwoStationsOneInEachEnvironmentAndMicroOne) {
  const DatasetPlan quick = plan_dataset(shipped_options("quick"), &shipped_photos());
  ASSERT_EQ(quick.site.stations.size(), 2u);
  EXPECT_FALSE(quick.site.stations[0].photo());
  EXPECT_TRUE(quick.site.stations[1].photo());
  const auto counts = count_stations(quick);
  ASSERT_EQ(counts.size(), 2u);
  for (const auto& [station, c] : counts) {
    SCOPED_TRACE(station);
    EXPECT_GE(c.train[0], 1);
    EXPECT_GE(c.train[1], 1);
    EXPECT_GE(c.per_split[static_cast<std::size_t>(Split::kCalib)], 12);
    EXPECT_GE(c.per_split[static_cast<std::size_t>(Split::kTest)], 5);
  }
  const DatasetPlan micro = plan_dataset(shipped_options("micro"), &shipped_photos());
  ASSERT_EQ(micro.site.stations.size(), 1u);
  EXPECT_FALSE(micro.site.stations[0].photo());  // round(0.3 x 1) = 0 photo stations
  for (const auto& v : micro.videos)
    EXPECT_EQ(v.station, "st01");
}

// --video-seed: the same site (stations, scenes, photos), other inspections; --seed: another
// site.
TEST(SynthSite, AnotherVideoSeedIsTheSameSiteInspectedAgain) {
  const SynthOptions a = shipped_options("paper");
  SynthOptions b = a;
  b.video_seed = 7;
  SynthOptions other_site = a;
  other_site.seed = 8;
  const DatasetPlan pa = plan_dataset(a, &shipped_photos());
  const DatasetPlan pb = plan_dataset(b, &shipped_photos());
  const DatasetPlan pc = plan_dataset(other_site, &shipped_photos());
  EXPECT_EQ(pb.site.name, pa.site.name);
  ASSERT_EQ(pb.site.stations.size(), pa.site.stations.size());
  int other_scenes = 0;
  for (std::size_t k = 0; k < pa.site.stations.size(); ++k) {
    const Station &x = pa.site.stations[k], &y = pb.site.stations[k], &z = pc.site.stations[k];
    EXPECT_EQ(x.seed, y.seed);
    EXPECT_EQ(x.scene_name(), y.scene_name());
    EXPECT_EQ(x.photo_file, y.photo_file);
    EXPECT_EQ(x.paint_seed, y.paint_seed);
    EXPECT_DOUBLE_EQ(x.dial_radius_mm, y.dial_radius_mm);
    EXPECT_DOUBLE_EQ(x.standoff_mm, y.standoff_mm);
    if (x.photo()) {
      other_scenes += x.photo_file != z.photo_file ? 1 : 0;
    } else {
      EXPECT_EQ(x.scene.layout->noise_seed, y.scene.layout->noise_seed);
      other_scenes += x.scene.layout->noise_seed != z.scene.layout->noise_seed ? 1 : 0;
    }
  }
  EXPECT_GE(other_scenes, 12);
  EXPECT_EQ(pc.site.name, "site-8");
  // Other videos: every video's seed differs, and so does what the first one films.
  ASSERT_EQ(pb.videos.size(), pa.videos.size());
  std::set<std::string> stations_b;
  for (std::size_t i = 0; i < pa.videos.size(); ++i) {
    EXPECT_NE(pa.videos[i].spec.seed, pb.videos[i].spec.seed);
    EXPECT_EQ(pa.videos[i].spec.scenario, pb.videos[i].spec.scenario);
    stations_b.insert(pb.videos[i].station);
  }
  EXPECT_EQ(stations_b.size(), 14u);
  const RenderOptions r = a.render_for_scale();
  const RenderedVideo va = render_video(pa.videos[0].spec, r, &shipped_photos(), false);
  const RenderedVideo vb = render_video(pb.videos[0].spec, r, &shipped_photos(), false);
  EXPECT_NE(va.truth.front().dial_center, vb.truth.front().dial_center);
}

// A station's scene is the same in each of its videos and each redraw of one; the inspection's
// own draws (reading, light, trajectory) are not.
TEST(SynthSite, AStationKeepsItsSceneAcrossVideosAndRedraws) {
  const SynthOptions o = shipped_options("quick");
  const DatasetPlan plan = plan_dataset(o, &shipped_photos());
  const RenderOptions r = o.render_for_scale();
  for (const std::string station : {"st01", "st02"}) {
    SCOPED_TRACE(station);
    std::vector<Plan> plans;
    for (const auto& v : plan.videos) {
      if (v.station != station || v.video_class != VideoClass::kSuccess) continue;
      for (std::uint64_t attempt = 0; attempt < 4 && plans.size() < 6; ++attempt) {
        Rng rng(mix_seed(v.spec.seed, attempt));
        std::string why;
        auto p = make_plan(v.spec, r, &shipped_photos(), rng, v.spec.station->photo(), &why);
        if (p) plans.push_back(*p);
      }
    }
    ASSERT_GE(plans.size(), 4u);
    std::set<double> start_pans, readings, light_levels;
    for (const Plan& p : plans) {
      EXPECT_EQ(p.photo, plans[0].photo);
      EXPECT_EQ(p.photo_index, plans[0].photo_index);
      EXPECT_DOUBLE_EQ(p.dial.rx, plans[0].dial.rx);
      start_pans.insert(p.trajectory.at(0).pan);
      if (!p.photo) {
        EXPECT_EQ(p.procedural.wall_name, plans[0].procedural.wall_name);
        EXPECT_EQ(p.procedural.layout->noise_seed, plans[0].procedural.layout->noise_seed);
        EXPECT_EQ(p.procedural.layout->pipes.size(), plans[0].procedural.layout->pipes.size());
        EXPECT_DOUBLE_EQ(p.procedural.gauge.sweep, plans[0].procedural.gauge.sweep);
        readings.insert(p.reading);
        light_levels.insert(p.procedural.layout->brightness);
      }
    }
    EXPECT_EQ(start_pans.size(), plans.size());  // each draw starts from its own aim
    if (!plans[0].photo) {
      EXPECT_EQ(readings.size(), plans.size());      // the needle shows this inspection's value
      EXPECT_EQ(light_levels.size(), plans.size());  // under this inspection's light
    }
  }
}

// The unseen-site set (regime new_scenes) films no place of the site made from the same seed:
// no station, none of its photos, none of its procedural scenes.
TEST(SynthSite, UnseenSiteSetSharesNoPlaceWithTheSite) {
  SynthOptions o = shipped_options("quick");
  const DatasetPlan site = plan_dataset(o, &shipped_photos());
  o.regime = Regime::kNewScenes;
  const DatasetPlan unseen = plan_dataset(o, &shipped_photos());
  EXPECT_EQ(unseen.site.name, site.site.name);  // the site it avoids
  const std::vector<std::string> site_photos = site.site.photo_files();
  ASSERT_EQ(site_photos.size(), 1u);
  std::set<std::uint64_t> site_scenes;
  for (const auto& st : site.site.stations) {
    if (!st.photo()) site_scenes.insert(st.scene.layout->noise_seed);
  }
  const PhotoLibrary library = without_photos(shipped_photos(), site_photos);
  EXPECT_EQ(library.photos.size(), shipped_photos().photos.size() - 1);
  const RenderOptions r = o.render_for_scale();
  std::set<std::string> stations;
  int photo = 0;
  for (const auto& v : unseen.videos) {
    SCOPED_TRACE(v.spec.id);
    EXPECT_FALSE(v.spec.station);
    EXPECT_EQ(v.site, "new-scenes-20240611");
    EXPECT_EQ(v.station, v.spec.id);
    stations.insert(v.station);
    const RenderedVideo rv = render_video(v.spec, r, &library, false);
    EXPECT_EQ(std::count(site_photos.begin(), site_photos.end(), rv.scene), 0);
    photo += rv.photo ? 1 : 0;
    if (!rv.photo) {
      // The procedural scene of the draw that was kept.
      Rng rng(mix_seed(v.spec.seed, static_cast<std::uint64_t>(rv.attempts - 1)));
      std::string why;
      const auto p = make_plan(v.spec, r, &library, rng, false, &why);
      ASSERT_TRUE(p);
      EXPECT_EQ(site_scenes.count(p->procedural.layout->noise_seed), 0u);
    }
  }
  EXPECT_EQ(stations.size(), unseen.videos.size());
  EXPECT_GT(photo, 10);
  for (const auto& v : site.videos)
    EXPECT_EQ(stations.count(v.station), 0u) << v.station;
}

TEST(SynthSite, StationCountsTheTrainingSplitCannotCoverAreConfigErrors) {
  try {
    shipped_options("quick", {"synth.scales.quick.stations=3"});
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "synth.scales.quick.stations: must be at most the training split's success and "
                  "failure videos (2 and 3): every station is seen in training in both classes; "
                  "got 3"),
              std::string::npos)
        << e.what();
  }
  // With both training failures wide_angle, the quick site's photo station (which cannot host
  // it) gets no training failure.
  const SynthOptions o = shipped_options("quick");
  SynthOptions wide = o;
  wide.failure_scenarios = {Scenario::kWideAngle, Scenario::kWideAngle, Scenario::kOcclusion};
  wide.scales["quick"].splits[0].failure = 2;
  try {
    plan_dataset(wide, &shipped_photos());
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "synth.scales.quick.stations: station st02 (photo) gets no train failure video: 2 "
              "stations need at least as many train success and failure videos (2 and 2), and "
              "the photo stations as many failures of the scenarios they host");
  }
  // A site of photo stations only cannot host wide_angle: one station stays procedural.
  const Site s = make_site(3, 2, 1.0, &shipped_photos(), o.render_for_scale(), o.all_scenarios());
  EXPECT_FALSE(s.stations[0].photo());
  EXPECT_TRUE(s.stations[1].photo());
  EXPECT_TRUE(s.stations[0].hosts_scenario(Scenario::kWideAngle));
  EXPECT_FALSE(s.stations[1].hosts_scenario(Scenario::kWideAngle));
  EXPECT_TRUE(s.stations[1].hosts_scenario(Scenario::kSuccess));
  try {
    make_site(3, 40, 1.0, &shipped_photos(), o.render_for_scale(), o.all_scenarios());
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("photos can host a station (success, every OOD "
                                         "scenario and a failure scenario in trial "
                                         "inspections); the site needs 39"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace wmfc::synth
