#include "simulator/dataset.h"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <mutex>
#include <numeric>
#include <optional>
#include <set>
#include <thread>

#include "core/artifacts.h"
#include "core/errors.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/text.h"
#include "core/video.h"
#include "simulator/random.h"

namespace wmfc::synth {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTruthHeader =
    "frame,t,visible_fraction,occluded_fraction,needle_occluded_fraction,view_angle_deg,"
    "perturbation,dial_x,dial_y,dial_radius,dial_inside,at_limit,outline_x,outline_y,outline_rx,"
    "outline_ry,outline_angle_deg,needle_angle_deg,scale_sweep_deg";
constexpr std::size_t kTruthColumns = 19;

// Removes a folder when the scope is left without `keep()` (a failed or interrupted run).
class TempFolder {
 public:
  explicit TempFolder(fs::path path) : path_(std::move(path)) {}
  ~TempFolder() {
    if (path_.empty()) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  void keep() { path_.clear(); }

 private:
  fs::path path_;
};

// Removes the partial data sets `<parent>/<prefix><pid>` that synth runs killed before they
// finished left behind (their process no longer exists).
void remove_killed_partials(const fs::path& parent, const std::string& prefix) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::optional<double> pid = parse_number(name.substr(prefix.size()));
    if (!pid || *pid < 1 || *pid != std::floor(*pid)) continue;
    if (::kill(static_cast<pid_t>(*pid), 0) == 0 || errno != ESRCH) continue;
    spdlog::info("removing {}, left by a synth run that was killed", entry.path().string());
    fs::remove_all(entry.path(), ec);
  }
}

// OpenCV's own thread pool would fight the video workers for the same cores.
class OpenCvThreads {
 public:
  explicit OpenCvThreads(int n) : previous_(cv::getNumThreads()) { cv::setNumThreads(n); }
  ~OpenCvThreads() { cv::setNumThreads(previous_); }

 private:
  int previous_;
};

std::string truth_csv(const std::vector<FrameTruth>& truth) {
  std::string out = std::string(kTruthHeader) + "\n";
  char line[512];
  for (std::size_t k = 0; k < truth.size(); ++k) {
    const FrameTruth& f = truth[k];
    std::snprintf(line, sizeof(line),
                  "%zu,%.3f,%.4f,%.4f,%.4f,%.2f,%.4f,%.1f,%.1f,%.1f,%d,%d,%.2f,%.2f,%.2f,%.2f,%.3f,"
                  "%.3f,%.1f\n",
                  k, f.t, f.visible_fraction, f.occluded_fraction, f.needle_occluded_fraction,
                  f.view_angle_deg, f.perturbation, f.dial_center.x, f.dial_center.y, f.dial_radius,
                  f.dial_inside ? 1 : 0, f.at_limit ? 1 : 0, f.outline.center.x, f.outline.center.y,
                  f.outline.rx, f.outline.ry, f.outline.angle * 180.0 / M_PI, f.needle_angle_deg,
                  f.scale_sweep_deg);
    out += line;
  }
  return out;
}

// Counts one video into its scenario's readability.
void add_to(ScenarioReadability* r, const VideoReadability& v, int redraws,
            const ReadabilityOptions& options) {
  ++r->videos;
  r->readable += v.frames > 0 && v.last_correct && v.share() >= options.success_min_share ? 1 : 0;
  r->last_correct += v.last_correct ? 1 : 0;
  r->label_redraws += redraws;
  r->errors.insert(r->errors.end(), v.errors.begin(), v.errors.end());
}

}  // namespace

namespace {

constexpr std::uint64_t kSiteVideoStream = 0x5173;
constexpr std::uint64_t kScheduleStream = 0x7a11;

// One split's videos of one class, in manifest order: id, scenario (cycling through the lists,
// continuing across splits), seed from `seed_base` and the index, severity u^k.
std::vector<PlannedVideo> class_group(const SynthOptions& options, std::uint64_t seed_base,
                                      int split, int cls, int count, int* index,
                                      std::size_t* failures, std::size_t* oods) {
  std::vector<PlannedVideo> group;
  for (int i = 0; i < count; ++i) {
    PlannedVideo v;
    v.split = static_cast<Split>(split);
    v.video_class = static_cast<VideoClass>(cls);
    if (cls == 0) {
      v.spec.scenario = Scenario::kSuccess;
    } else if (cls == 1) {
      v.spec.scenario = options.failure_scenarios[(*failures)++ % options.failure_scenarios.size()];
    } else {
      v.spec.scenario = options.ood_scenarios[(*oods)++ % options.ood_scenarios.size()];
    }
    v.spec.seed = mix_seed(seed_base, static_cast<std::uint64_t>(*index));
    Rng draw(mix_seed(v.spec.seed, 0x5e7e));
    const double u = draw.uniform();
    v.spec.severity = cls == 0 ? 0.0 : std::pow(u, options.severity_exponent);
    char id[32];
    std::snprintf(id, sizeof(id), "v%03d", *index);
    v.spec.id = id;
    group.push_back(v);
    ++*index;
  }
  return group;
}

// Every video a new scene: exactly `photos.fraction` of each class photo-backed (wide_angle
// never), spread over the splits by error diffusion and chosen by a seeded shuffle.
std::vector<PlannedVideo> plan_new_scenes(const SynthOptions& options) {
  const ScaleOptions& scale = options.selected_scale();
  const std::uint64_t seed = options.videos_seed();
  std::vector<PlannedVideo> out;
  int index = 0;
  std::size_t failures = 0, oods = 0;
  double photo_quota[3] = {0, 0, 0};  // running photo-backed quota per class (error diffusion)
  int photo_given[3] = {0, 0, 0};
  for (int split = 0; split < 4; ++split) {
    const SplitCounts& c = scale.splits[static_cast<std::size_t>(split)];
    const int counts[3] = {c.success, c.failure, c.ood};
    for (int cls = 0; cls < 3; ++cls) {
      std::vector<PlannedVideo> group =
          class_group(options, seed, split, cls, counts[cls], &index, &failures, &oods);
      photo_quota[cls] += options.photos.fraction * counts[cls];
      const int want = static_cast<int>(std::lround(photo_quota[cls])) - photo_given[cls];
      std::vector<std::size_t> able;
      for (std::size_t i = 0; i < group.size(); ++i) {
        if (group[i].spec.scenario != Scenario::kWideAngle) able.push_back(i);
      }
      Rng shuffle(mix_seed(seed, 0x9090 + static_cast<std::uint64_t>(split * 3 + cls)));
      for (std::size_t i = able.size(); i > 1; --i) {
        std::swap(able[i - 1],
                  able[static_cast<std::size_t>(shuffle.integer(0, static_cast<int>(i) - 1))]);
      }
      const int take = std::max(0, std::min(want, static_cast<int>(able.size())));
      for (int k = 0; k < take; ++k)
        group[able[static_cast<std::size_t>(k)]].spec.photo_backed = true;
      photo_given[cls] += take;
      out.insert(out.end(), group.begin(), group.end());
    }
  }
  char site[48];
  std::snprintf(site, sizeof(site), "new-scenes-%llu", static_cast<unsigned long long>(seed));
  for (auto& v : out) {
    v.site = site;
    v.station = v.spec.id;  // each video is its own place
  }
  return out;
}

// The site's inspection schedule. Failure videos first, split by split: each goes to the
// station with the fewest failures of its split, then of all splits, then videos, ties broken by
// a seeded order, among the stations that host its scenario (wide_angle only procedural ones),
// the videos that fewer stations host placed first. Then success and OOD videos, split by split,
// in proportion to each station's share of the failures (Sainte-Laguë: the station with the
// lowest (videos of the split and class + 1/2) / share), so that a station's share of every
// class is about the same and neither a station nor its environment tells the class; the
// training split first gives every station one video of each trained class.
std::vector<PlannedVideo> plan_site(const SynthOptions& options, const Site& site) {
  const ScaleOptions& scale = options.selected_scale();
  const std::uint64_t seed = options.videos_seed();
  const std::uint64_t seed_base = mix_seed(seed, kSiteVideoStream);
  const std::size_t n = site.stations.size();
  std::vector<std::shared_ptr<const Station>> stations;
  for (const auto& st : site.stations)
    stations.push_back(std::make_shared<const Station>(st));

  // The videos in manifest order, one group per split and class.
  std::array<std::array<std::vector<PlannedVideo>, 3>, 4> groups;
  int index = 0;
  std::size_t failures = 0, oods = 0;
  for (int split = 0; split < 4; ++split) {
    const SplitCounts& c = scale.splits[static_cast<std::size_t>(split)];
    const int counts[3] = {c.success, c.failure, c.ood};
    for (int cls = 0; cls < 3; ++cls) {
      groups[static_cast<std::size_t>(split)][static_cast<std::size_t>(cls)] =
          class_group(options, seed_base, split, cls, counts[cls], &index, &failures, &oods);
    }
  }

  std::vector<std::array<int, 3>> per_class(n, {0, 0, 0});
  std::vector<std::map<Scenario, int>> per_scenario(n);
  std::vector<int> total(n, 0);
  std::vector<std::array<int, 2>> trained(n, {0, 0});  // train success, train failure
  auto assign = [&](PlannedVideo* v, std::size_t k, int split, int cls) {
    ++per_class[k][static_cast<std::size_t>(cls)];
    ++per_scenario[k][v->spec.scenario];
    ++total[k];
    if (split == 0 && cls < 2) ++trained[k][static_cast<std::size_t>(cls)];
    v->spec.station = stations[k];
    v->spec.photo_backed = stations[k]->photo();
    v->site = site.name;
    v->station = stations[k]->id;
  };
  // A seeded permutation of 0..size-1.
  auto shuffled = [](Rng& rng, std::size_t size) {
    std::vector<std::size_t> p(size);
    for (std::size_t i = 0; i < size; ++i)
      p[i] = i;
    for (std::size_t i = size; i > 1; --i)
      std::swap(p[i - 1], p[static_cast<std::size_t>(rng.integer(0, static_cast<int>(i) - 1))]);
    return p;
  };
  // The order a group's videos are placed in (shuffled, so that a station does not always get
  // the same scenarios of the cycle) and the stations' ranks that break ties.
  struct GroupOrder {
    std::vector<std::size_t> videos, rank;
  };
  auto group_order = [&](int split, int cls, std::size_t videos) {
    Rng rng(mix_seed(seed, kScheduleStream + static_cast<std::uint64_t>(split * 3 + cls)));
    GroupOrder o;
    o.rank = shuffled(rng, n);
    o.videos = shuffled(rng, videos);
    return o;
  };
  auto hosting = [&](Scenario sc) {
    return std::count_if(stations.begin(), stations.end(),
                         [&](const auto& st) { return st->hosts_scenario(sc); });
  };

  for (int split = 0; split < 4; ++split) {
    auto& group = groups[static_cast<std::size_t>(split)][1];
    const GroupOrder order = group_order(split, 1, group.size());
    std::vector<std::size_t> videos = order.videos;
    std::stable_sort(videos.begin(), videos.end(), [&](std::size_t a, std::size_t b) {
      return hosting(group[a].spec.scenario) < hosting(group[b].spec.scenario);
    });
    std::vector<int> in_group(n, 0);
    for (std::size_t i : videos) {
      PlannedVideo& v = group[i];
      auto key = [&](std::size_t k) {
        return std::array<int, 5>{in_group[k], per_scenario[k][v.spec.scenario], per_class[k][1],
                                  total[k], static_cast<int>(order.rank[k])};
      };
      std::size_t best = n;
      for (std::size_t k = 0; k < n; ++k) {
        if (!stations[k]->hosts_scenario(v.spec.scenario)) continue;
        if (best == n || key(k) < key(best)) best = k;
      }
      if (best == n) {
        throw ConfigError(std::string("synth.scenarios: no station of the site can host ") +
                          to_string(v.spec.scenario) + " (" + v.spec.id + ")");
      }
      ++in_group[best];
      assign(&v, best, split, 1);
    }
  }

  // Each station's share of the failures (equal shares when there are none).
  const int all_failures = std::accumulate(per_class.begin(), per_class.end(), 0,
                                           [](int a, const auto& c) { return a + c[1]; });
  std::vector<double> share(n, 1.0 / static_cast<double>(n));
  if (all_failures > 0) {
    for (std::size_t k = 0; k < n; ++k)
      share[k] = static_cast<double>(per_class[k][1]) / all_failures;
  }
  for (int split = 0; split < 4; ++split) {
    for (int cls : {0, 2}) {
      auto& group = groups[static_cast<std::size_t>(split)][static_cast<std::size_t>(cls)];
      const GroupOrder order = group_order(split, cls, group.size());
      std::vector<int> in_group(n, 0);
      for (std::size_t i : order.videos) {
        PlannedVideo& v = group[i];
        // (training: a station without one yet; the Sainte-Laguë quotient; the station's videos
        // of this scenario; rank): the lower is taken.
        auto better = [&](std::size_t a, std::size_t b) {
          const bool cover_a = split == 0 && in_group[a] == 0;
          const bool cover_b = split == 0 && in_group[b] == 0;
          if (cover_a != cover_b) return cover_a;
          const double qa = share[a] > 0 ? (in_group[a] + 0.5) / share[a] : 1e300;
          const double qb = share[b] > 0 ? (in_group[b] + 0.5) / share[b] : 1e300;
          if (qa != qb) return qa < qb;
          const int sa = per_scenario[a][v.spec.scenario], sb = per_scenario[b][v.spec.scenario];
          if (sa != sb) return sa < sb;
          return order.rank[a] < order.rank[b];
        };
        std::size_t best = n;
        for (std::size_t k = 0; k < n; ++k) {
          if (!stations[k]->hosts_scenario(v.spec.scenario)) continue;
          if (best == n || better(k, best)) best = k;
        }
        if (best == n) {
          throw ConfigError(std::string("synth.scenarios: no station of the site can host ") +
                            to_string(v.spec.scenario) + " (" + v.spec.id + ")");
        }
        ++in_group[best];
        assign(&v, best, split, cls);
      }
    }
  }

  // Every station is seen in training, in both classes that are trained.
  for (std::size_t k = 0; k < n; ++k) {
    for (int cls = 0; cls < 2; ++cls) {
      if (trained[k][static_cast<std::size_t>(cls)] > 0) continue;
      const SplitCounts& train = scale.splits[0];
      throw ConfigError("synth.scales." + options.scale + ".stations: station " +
                        site.stations[k].id + " (" + to_string(site.stations[k].environment) +
                        ") gets no train " + to_string(static_cast<VideoClass>(cls)) +
                        " video: " + std::to_string(n) +
                        " stations need at least as many train success and failure videos (" +
                        std::to_string(train.success) + " and " + std::to_string(train.failure) +
                        "), and the photo stations as many failures of the scenarios they host");
    }
  }
  std::vector<PlannedVideo> out;
  for (auto& split : groups) {
    for (auto& group : split)
      out.insert(out.end(), group.begin(), group.end());
  }
  return out;
}

}  // namespace

DatasetPlan plan_dataset(const SynthOptions& options, const PhotoLibrary* photos) {
  const ScaleOptions& scale = options.selected_scale();
  const RenderOptions render = options.render_for_scale();
  DatasetPlan plan;
  plan.regime = options.regime;
  plan.site = make_site(options.seed, scale.site_stations(), options.photos.fraction, photos,
                        render, options.all_scenarios());
  plan.videos =
      options.regime == Regime::kSite ? plan_site(options, plan.site) : plan_new_scenes(options);
  return plan;
}

cv::Mat contact_sheet(const std::vector<SheetVideo>& videos, int tile_width) {
  const int per_row = 2, label = 18, gap = 6;
  int tile_height = tile_width * 9 / 16;
  if (!videos.empty() && !videos.front().frames.empty()) {
    const cv::Mat& f = videos.front().frames.front();
    tile_height = tile_width * f.rows / std::max(1, f.cols);
  }
  const int row_width = 3 * tile_width + 2;
  const int rows = std::max(1, static_cast<int>((videos.size() + per_row - 1) / per_row));
  cv::Mat sheet(rows * (tile_height + label + gap), per_row * (row_width + gap), CV_8UC3,
                cv::Scalar(32, 32, 32));
  for (std::size_t i = 0; i < videos.size(); ++i) {
    const SheetVideo& v = videos[i];
    const int x0 = static_cast<int>(i % per_row) * (row_width + gap);
    const int y0 = static_cast<int>(i / per_row) * (tile_height + label + gap);
    char text[256];
    const std::string who = v.station.empty() ? v.id : v.id + " @" + v.station;
    std::snprintf(text, sizeof(text), "%s %s s=%.2f onset %.1fs %s", who.c_str(),
                  v.scenario.c_str(), v.severity, v.onset_s, v.scene.c_str());
    cv::putText(sheet, text, cv::Point(x0 + 3, y0 + 13), cv::FONT_HERSHEY_SIMPLEX, 0.42,
                cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
    for (std::size_t k = 0; k < v.frames.size() && k < 3; ++k) {
      cv::Mat tile;
      cv::resize(v.frames[k], tile, cv::Size(tile_width, tile_height), 0, 0, cv::INTER_AREA);
      tile.copyTo(sheet(cv::Rect(x0 + static_cast<int>(k) * (tile_width + 1), y0 + label,
                                 tile_width, tile_height)));
    }
  }
  return sheet;
}

DatasetSummary generate_dataset(const SynthOptions& options, const fs::path& out_arg, int threads,
                                const fs::path& sheet_path) {
  const auto t0 = std::chrono::steady_clock::now();
  const RenderOptions render = options.render_for_scale();
  std::optional<PhotoLibrary> photos;
  if (options.photos.fraction > 0) {
    photos = load_photo_library(options.photos.folder, options.photos.circles);
  }
  const DatasetPlan dataset_plan = plan_dataset(options, photos ? &*photos : nullptr);
  std::vector<PlannedVideo> plan = dataset_plan.videos;
  if (!options.splits.empty()) {
    plan.erase(std::remove_if(plan.begin(), plan.end(),
                              [&](const PlannedVideo& v) {
                                return std::find(options.splits.begin(), options.splits.end(),
                                                 v.split) == options.splits.end();
                              }),
               plan.end());
  }
  // An unseen-site set draws its photos from those none of the site's stations shows.
  if (photos && dataset_plan.regime == Regime::kNewScenes) {
    photos = without_photos(*photos, dataset_plan.site.photo_files());
  }

  fs::path out = fs::absolute(out_arg).lexically_normal();
  if (out.filename().empty()) out = out.parent_path();
  if (fs::exists(out)) {
    if (!fs::is_directory(out)) throw UsageError(out.string() + ": exists and is not a folder");
    if (!fs::is_empty(out) && !fs::exists(out / "manifest.yaml")) {
      throw UsageError(out.string() +
                       ": exists, is not empty and holds no manifest.yaml; refusing to replace it");
    }
  }
  const fs::path parent = out.parent_path();
  fs::create_directories(parent);
  const std::string partial = "." + out.filename().string() + ".synth-partial-";
  remove_killed_partials(parent, partial);
  const fs::path tmp = parent / (partial + std::to_string(static_cast<long>(::getpid())));
  fs::remove_all(tmp);
  fs::create_directories(tmp / "videos");
  fs::create_directories(tmp / "truth");
  TempFolder guard(tmp);

  // A few videos per scenario go on the contact sheet; a site's sheet first shows every
  // station (its first video).
  std::vector<int> sheet_slot(plan.size(), -1);
  std::map<Scenario, int> taken;
  int slots = 0;
  if (!sheet_path.empty()) {
    if (dataset_plan.regime == Regime::kSite) {
      std::set<std::string> shown;
      for (std::size_t i = 0; i < plan.size(); ++i) {
        if (shown.insert(plan[i].station).second) sheet_slot[i] = slots++;
      }
    }
    for (Scenario s :
         {Scenario::kSuccess, Scenario::kOutOfView, Scenario::kOcclusion, Scenario::kWideAngle,
          Scenario::kShadow, Scenario::kGlare, Scenario::kBlur, Scenario::kLowLight}) {
      for (std::size_t i = 0; i < plan.size(); ++i) {
        if (plan[i].spec.scenario == s && taken[s] < options.contact_sheet_videos &&
            sheet_slot[i] < 0) {
          sheet_slot[i] = slots++;
          ++taken[s];
        }
      }
    }
  }
  std::vector<SheetVideo> sheet(static_cast<std::size_t>(slots));

  Manifest manifest;
  manifest.regime = dataset_plan.regime;
  manifest.videos.resize(plan.size());
  std::vector<std::string> scene_rows(plan.size());
  std::vector<int> photo_used(plan.size(), 0);
  std::vector<VideoReadability> readabilities(plan.size());
  std::vector<int> redraws(plan.size(), 0);
  DatasetSummary summary;
  {
    OpenCvThreads single(1);
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const int workers = std::max(
        1, std::min(static_cast<int>(plan.size()), threads > 0 ? threads : static_cast<int>(hw)));
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr error;
    std::mutex mutex;
    Progress progress("synth", static_cast<std::int64_t>(plan.size()), "videos");
    auto work = [&] {
      while (!failed) {
        const std::size_t i = next++;
        if (i >= plan.size()) break;
        try {
          const PlannedVideo& p = plan[i];
          const std::string rel = "videos/" + p.spec.id + options.video_extension;
          // Each draw is stored where the data set keeps it and checked as stored.
          RenderOptions stored_render = render;
          stored_render.store = [&](const VideoSpec&, const std::vector<cv::Mat>& frames) {
            if (options.video_extension.empty()) fs::remove_all(tmp / rel);
            write_video(tmp / rel, frames, render.fps);
            return read_video(tmp / rel).frames;
          };
          RenderedVideo video = render_video(p.spec, stored_render, photos ? &*photos : nullptr);
          if (!video.stored) write_video(tmp / rel, video.frames, render.fps);
          atomic_write_text(tmp / "truth" / (p.spec.id + ".csv"), truth_csv(video.truth));
          ManifestEntry e;
          e.id = p.spec.id;
          e.relative_path = rel;
          e.path = out / rel;
          e.video_class = p.video_class;
          e.split = p.split;
          e.fps = render.fps;
          e.onset_s = video.onset_s;
          e.scenario = to_string(p.spec.scenario);
          e.severity = p.video_class == VideoClass::kSuccess
                           ? -1.0
                           : std::round(p.spec.severity * 1000) / 1000;
          e.site = p.site;
          e.station = p.station;
          manifest.videos[i] = e;
          char share[32];
          std::snprintf(share, sizeof(share), "%.2f", video.readability.share());
          scene_rows[i] = p.spec.id + "," + p.station + "," + e.scenario + "," + video.scene + "," +
                          (video.photo ? "1" : "0") + "," + std::to_string(video.attempts) + "," +
                          std::to_string(video.label_redraws) + "," + share + "\n";
          readabilities[i] = video.readability;
          redraws[i] = video.label_redraws;
          photo_used[i] = video.photo ? 1 : (p.spec.photo_backed ? -1 : 0);
          if (sheet_slot[i] >= 0) {
            SheetVideo& s = sheet[static_cast<std::size_t>(sheet_slot[i])];
            s.id = p.spec.id;
            if (p.spec.station) s.station = p.station;
            s.scenario = e.scenario;
            s.severity = p.spec.severity;
            s.onset_s = video.onset_s;
            s.scene = video.scene;
            const std::size_t n = video.frames.size();
            s.frames = {video.frames.front().clone(), video.frames[n / 2].clone(),
                        video.frames.back().clone()};
          }
          std::lock_guard<std::mutex> lock(mutex);
          summary.frames += static_cast<int>(video.truth.size());
          progress.advance();
        } catch (...) {
          std::lock_guard<std::mutex> lock(mutex);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
    };
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w)
      pool.emplace_back(work);
    for (auto& t : pool)
      t.join();
    if (error) std::rethrow_exception(error);
    progress.finish();
  }

  save_manifest(manifest, tmp / "manifest.yaml");
  std::string scenes = "id,station,scenario,scene,photo,draws,label_redraws,final_read_share\n";
  for (const auto& row : scene_rows)
    scenes += row;
  atomic_write_text(tmp / "scenes.csv", scenes);

  // Swap the finished folder in: a kill at any moment leaves the old data set or the new one.
  replace_folder(tmp, out);
  guard.keep();

  if (!sheet_path.empty()) {
    const cv::Mat image = contact_sheet(sheet);
    atomic_write_with(sheet_path, [&](const fs::path& t) {
      if (!cv::imwrite(t.string(), image))
        throw RuntimeError(sheet_path.string() + ": cannot write contact sheet");
    });
  }
  summary.regime = dataset_plan.regime;
  summary.site = dataset_plan.site.name;
  summary.stations = static_cast<int>(dataset_plan.site.stations.size());
  summary.photo_stations = static_cast<int>(dataset_plan.site.photo_files().size());
  summary.videos = static_cast<int>(plan.size());
  for (std::size_t i = 0; i < plan.size(); ++i) {
    summary.photo_backed += photo_used[i] == 1 ? 1 : 0;
    summary.photo_fallbacks += photo_used[i] == -1 ? 1 : 0;
    const std::string name = to_string(plan[i].spec.scenario);
    ++summary.per_scenario[name];
    add_to(&summary.readability[name], readabilities[i], redraws[i], render.readability);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

std::string readability_table(const std::vector<std::string>& scenarios,
                              const std::map<std::string, ScenarioReadability>& by_scenario,
                              bool with_redraws) {
  std::string out =
      "| scenario | videos | readable at the end | last frame read right | median angle error |";
  out += with_redraws ? " label redraws |\n|---|---:|---:|---:|---:|---:|\n"
                      : "\n|---|---:|---:|---:|---:|\n";
  char line[256];
  for (const auto& name : scenarios) {
    const auto it = by_scenario.find(name);
    if (it == by_scenario.end()) continue;
    const ScenarioReadability& r = it->second;
    std::vector<double> e = r.errors;
    std::string median = "-";
    if (!e.empty()) {
      std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(e.size() / 2), e.end());
      char m[32];
      std::snprintf(m, sizeof(m), "%.2f°", e[e.size() / 2]);
      median = m;
    }
    const double n = std::max(1, r.videos);
    std::snprintf(line, sizeof(line), "| %s | %d | %.0f %% | %.0f %% | %s |", name.c_str(),
                  r.videos, 100.0 * r.readable / n, 100.0 * r.last_correct / n, median.c_str());
    out += line;
    out += with_redraws ? " " + std::to_string(r.label_redraws) + " |\n" : "\n";
  }
  return out;
}

std::vector<FrameTruth> read_truth_csv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path.string() + ": cannot open ground-truth CSV");
  std::string line;
  if (!std::getline(in, line) || line != kTruthHeader) {
    throw DataError(path.string() + ":1: header must be '" + std::string(kTruthHeader) + "'");
  }
  std::vector<FrameTruth> out;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    const std::string where = path.string() + ":" + std::to_string(number) + ": ";
    std::vector<double> v;
    for (const std::string& field : split(line, ',')) {
      // "nan" is how an unknown needle angle is written.
      const auto x = parse_number(field);
      if (!x) throw DataError(where + "'" + field + "' is not a number");
      v.push_back(*x);
    }
    if (v.size() != kTruthColumns) {
      throw DataError(where + "expected " + std::to_string(kTruthColumns) + " fields, got " +
                      std::to_string(v.size()));
    }
    if (v[0] != static_cast<double>(out.size())) {
      throw DataError(where + "frame " + line.substr(0, line.find(',')) +
                      " out of order (expected " + std::to_string(out.size()) + ")");
    }
    FrameTruth f;
    f.t = v[1];
    f.visible_fraction = v[2];
    f.occluded_fraction = v[3];
    f.needle_occluded_fraction = v[4];
    f.view_angle_deg = v[5];
    f.perturbation = v[6];
    f.dial_center = {v[7], v[8]};
    f.dial_radius = v[9];
    f.dial_inside = v[10] != 0;
    f.at_limit = v[11] != 0;
    f.outline.center = {v[12], v[13]};
    f.outline.rx = v[14];
    f.outline.ry = v[15];
    f.outline.angle = v[16] * M_PI / 180.0;
    f.needle_angle_deg = v[17];
    f.scale_sweep_deg = v[18];
    if (!(f.outline.rx > 0) || !(f.outline.ry > 0) || !(f.scale_sweep_deg > 0)) {
      throw DataError(where + "outline radii and scale sweep must be > 0");
    }
    out.push_back(f);
  }
  if (out.empty()) throw DataError(path.string() + ": no frames");
  return out;
}

DatasetReadability measure_dataset_readability(const fs::path& manifest_path,
                                               const ReadabilityOptions& options, int threads) {
  const Manifest manifest = load_manifest(manifest_path, false);
  const fs::path folder = manifest_path.parent_path();
  DatasetReadability out;
  out.videos.resize(manifest.videos.size());
  Progress progress("readability", static_cast<std::int64_t>(manifest.videos.size()), "videos");
  parallel_for_each(
      static_cast<std::int64_t>(manifest.videos.size()), threads, 1,
      [&](std::int64_t i) {
        const ManifestEntry& e = manifest.videos[static_cast<std::size_t>(i)];
        const std::vector<FrameTruth> truth = read_truth_csv(folder / "truth" / (e.id + ".csv"));
        const VideoClip clip = read_video(e.path);
        if (clip.frames.size() != truth.size()) {
          throw DataError(e.path.string() + ": " + std::to_string(clip.frames.size()) +
                          " frames, its ground truth has " + std::to_string(truth.size()));
        }
        const int n = static_cast<int>(truth.size());
        const int onset = static_cast<int>(std::lround(e.onset_s * e.fps));
        StoredVideoReadability& v = out.videos[static_cast<std::size_t>(i)];
        v.id = e.id;
        v.scenario = e.scenario;
        v.video_class = e.video_class;
        v.readability = measure_readability(
            clip.frames, truth, readability_window_start(n, onset, e.fps, options), options);
      },
      &progress);
  progress.finish();
  for (const auto& v : out.videos) {
    if (!out.by_scenario.count(v.scenario)) out.scenarios.push_back(v.scenario);
    add_to(&out.by_scenario[v.scenario], v.readability, 0, options);
  }
  return out;
}

int videos_agreeing(const DatasetReadability& r, const ReadabilityOptions& options) {
  int agree = 0;
  for (const auto& v : r.videos)
    agree += label_agrees(v.video_class, v.readability, options) ? 1 : 0;
  return agree;
}

std::string dataset_readability_csv(const DatasetReadability& r,
                                    const ReadabilityOptions& options) {
  std::string out = "id,scenario,class,frames,correct,last_correct,agrees\n";
  for (const auto& v : r.videos) {
    out += v.id + "," + v.scenario + "," + to_string(v.video_class) + "," +
           std::to_string(v.readability.frames) + "," + std::to_string(v.readability.correct) +
           "," + (v.readability.last_correct ? "1" : "0") + "," +
           (label_agrees(v.video_class, v.readability, options) ? "1" : "0") + "\n";
  }
  return out;
}

}  // namespace wmfc::synth
