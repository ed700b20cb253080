#include "simulator/options.h"

#include <algorithm>
#include <cstdio>

#include "core/errors.h"

namespace wmfc::synth {

namespace {

constexpr const char* kSplitKeys[] = {"train", "val", "calib", "test"};

int count(const Section& s, const std::string& key, int fallback) {
  const std::int64_t v = s.integer(key, fallback);
  if (v < 0) s.fail(key, "must be >= 0, got " + std::to_string(v));
  if (v > 100000) s.fail(key, "must be <= 100000, got " + std::to_string(v));
  return static_cast<int>(v);
}

cv::Size resolution(const Section& s, const std::string& key, cv::Size fallback) {
  const auto v = s.integers(key, {fallback.width, fallback.height});
  if (v.size() != 2)
    s.fail(key, "must be [width, height], got " + std::to_string(v.size()) + " numbers");
  if (v[0] < 64 || v[1] < 36 || v[0] > 4096 || v[1] > 4096) {
    s.fail(key, "width and height must be in [64, 4096] x [36, 4096], got [" +
                    std::to_string(v[0]) + ", " + std::to_string(v[1]) + "]");
  }
  if (v[0] % 2 || v[1] % 2)
    s.fail(key, "width and height must be even (video codecs), got [" + std::to_string(v[0]) +
                    ", " + std::to_string(v[1]) + "]");
  return {static_cast<int>(v[0]), static_cast<int>(v[1])};
}

std::vector<Scenario> scenarios(const Section& s, const std::string& key,
                                const std::vector<std::string>& fallback, VideoClass want) {
  const auto names = s.texts(key, fallback);
  if (names.empty()) s.fail(key, "must name at least one scenario");
  const auto& allowed =
      want == VideoClass::kFailure ? failure_scenario_names() : ood_scenario_names();
  std::string list;
  for (const auto& a : allowed)
    list += (list.empty() ? "" : "|") + a;
  std::vector<Scenario> out;
  for (const auto& n : names) {
    const auto sc = parse_scenario(n);
    if (!sc || class_of(*sc) != want) s.fail(key, "unknown scenario '" + n + "' (" + list + ")");
    out.push_back(*sc);
  }
  return out;
}

}  // namespace

int ScaleOptions::site_stations() const {
  if (stations > 0) return stations;
  return std::max(1, std::min(splits[0].success, splits[0].failure));
}

std::vector<Scenario> SynthOptions::all_scenarios() const {
  std::vector<Scenario> out = {Scenario::kSuccess};
  out.insert(out.end(), failure_scenarios.begin(), failure_scenarios.end());
  out.insert(out.end(), ood_scenarios.begin(), ood_scenarios.end());
  return out;
}

int ScaleOptions::total() const {
  int n = 0;
  for (const auto& s : splits)
    n += s.success + s.failure + s.ood;
  return n;
}

std::map<std::string, ScaleOptions> default_scales() {
  std::map<std::string, ScaleOptions> out;
  ScaleOptions paper;
  paper.splits = {SplitCounts{14, 14, 0}, SplitCounts{6, 6, 0}, SplitCounts{45, 37, 0},
                  SplitCounts{45, 37, 53}};
  paper.stations = 14;
  out["paper"] = paper;
  ScaleOptions quick;
  quick.splits = {SplitCounts{2, 3, 0}, SplitCounts{1, 1, 0}, SplitCounts{19, 19, 0},
                  SplitCounts{5, 4, 5}};
  quick.stations = 2;
  out["quick"] = quick;
  ScaleOptions micro;
  micro.splits = {SplitCounts{1, 1, 0}, SplitCounts{1, 1, 0}, SplitCounts{1, 1, 0},
                  SplitCounts{1, 1, 1}};
  micro.stations = 1;
  micro.duration_s = 2.0;
  micro.frame = {320, 180};
  out["micro"] = micro;
  return out;
}

std::string scale_names(const std::map<std::string, ScaleOptions>& scales) {
  std::string names;
  for (const auto& [n, _] : scales)
    names += (names.empty() ? "" : "|") + n;
  return names;
}

const ScaleOptions& SynthOptions::selected_scale() const {
  const auto it = scales.find(scale);
  if (it == scales.end()) {
    throw UsageError("unknown scale '" + scale + "' (" + scale_names(scales) + ")");
  }
  return it->second;
}

RenderOptions SynthOptions::render_for_scale() const {
  RenderOptions r = render;
  const ScaleOptions& s = selected_scale();
  if (s.duration_s > 0) r.duration_s = s.duration_s;
  if (s.frame.width > 0) r.frame = s.frame;
  return r;
}

SynthOptions synth_options_from(const Section& root) {
  SynthOptions o;
  const std::int64_t seed = root.integer("seed", static_cast<std::int64_t>(o.seed));
  if (seed < 0) root.fail("seed", "must be >= 0, got " + std::to_string(seed));
  o.seed = static_cast<std::uint64_t>(seed);
  const Section s = root.child("synth");
  o.scale = s.text("scale", o.scale);
  o.regime = *parse_regime(s.choice("regime", "site", {"site", "new_scenes"}));
  o.video_seed = s.integer("video_seed", o.video_seed);
  if (o.video_seed < -1)
    s.fail("video_seed", "must be >= 0 (or -1: the seed), got " + std::to_string(o.video_seed));
  RenderOptions& r = o.render;
  r.frame = resolution(s, "resolution", r.frame);
  r.fps = s.in_range("fps", r.fps, 1, 120);
  r.duration_s = s.in_range("duration_s", r.duration_s, 1, 600);
  const std::string format = s.choice("video_format", "mp4", {"mp4", "avi", "png"});
  o.video_extension = format == "png" ? "" : "." + format;
  o.severity_exponent = s.in_range("severity_exponent", o.severity_exponent, 0.1, 10);
  const Section sc = s.child("scenarios");
  o.failure_scenarios = scenarios(sc, "failure", failure_scenario_names(), VideoClass::kFailure);
  o.ood_scenarios = scenarios(sc, "ood", ood_scenario_names(), VideoClass::kOod);

  const Section ph = s.child("photos");
  o.photos.folder = ph.path("folder", "");
  o.photos.circles = ph.path("circles", "");
  o.photos.fraction = ph.in_range("fraction", o.photos.fraction, 0, 1);
  if (o.photos.fraction > 0 && o.photos.folder.empty())
    ph.fail("folder", "is needed when fraction > 0");
  if (!o.photos.folder.empty() && o.photos.circles.empty()) {
    o.photos.circles = o.photos.folder / "dials.csv";
  }

  OnsetRules& on = r.onset;
  const Section os = s.child("onset");
  on.central_fraction = os.in_range("central_fraction", on.central_fraction, 0.01, 0.5);
  on.readable_size = os.in_range("readable_size", on.readable_size, 0.01, 0.5);
  on.edge_margin = os.in_range("edge_margin", on.edge_margin, 0, 0.2);
  on.success_max_angle_deg = os.in_range("success_max_angle_deg", on.success_max_angle_deg, 0, 80);
  on.hidden_fraction = os.in_range("hidden_fraction", on.hidden_fraction, 0.01, 0.9);
  on.occluded_fraction = os.in_range("occluded_fraction", on.occluded_fraction, 0.01, 0.9);
  on.needle_occluded_fraction =
      os.in_range("needle_occluded_fraction", on.needle_occluded_fraction, 0.05, 0.95);
  on.wide_angle_deg = os.in_range("wide_angle_deg", on.wide_angle_deg, 5, 80);
  on.ood_strength = os.in_range("ood_strength", on.ood_strength, 0.01, 0.9);
  on.judge_visible = os.in_range("judge_visible", on.judge_visible, 0.05, 1);
  if (on.wide_angle_deg <= on.success_max_angle_deg) {
    char limit[32];
    std::snprintf(limit, sizeof(limit), "%g", on.success_max_angle_deg);
    os.fail("wide_angle_deg", std::string("must be above success_max_angle_deg (") + limit + ")");
  }
  r.wide_angle_max_deg =
      s.in_range("wide_angle_max_deg", r.wide_angle_max_deg, on.wide_angle_deg + 2, 85);

  NuisanceOptions& nu = r.nuisance;
  const Section ns = s.child("nuisance");
  nu.read_noise_min = ns.in_range("read_noise_min", nu.read_noise_min, 0, 50);
  nu.read_noise_max = ns.in_range("read_noise_max", nu.read_noise_max, nu.read_noise_min, 50);
  nu.jpeg_quality_min =
      static_cast<int>(ns.int_in_range("jpeg_quality_min", nu.jpeg_quality_min, 0, 100));
  nu.jpeg_quality_max = static_cast<int>(
      ns.int_in_range("jpeg_quality_max", nu.jpeg_quality_max, nu.jpeg_quality_min, 100));
  nu.jpeg_rate = ns.in_range("jpeg_rate", nu.jpeg_rate, 0, 1);
  nu.exposure_drift = ns.in_range("exposure_drift", nu.exposure_drift, 0, 0.5);
  nu.vignette_max = ns.in_range("vignette_max", nu.vignette_max, 0, 0.9);
  nu.minor_occluder_rate = ns.in_range("minor_occluder_rate", nu.minor_occluder_rate, 0, 1);
  nu.background_shadow_rate =
      ns.in_range("background_shadow_rate", nu.background_shadow_rate, 0, 1);
  nu.motion_blur = ns.boolean("motion_blur", nu.motion_blur);
  nu.mild_condition_rate = ns.in_range("mild_condition_rate", nu.mild_condition_rate, 0, 1);
  nu.mild_condition_max = ns.in_range("mild_condition_max", nu.mild_condition_max, 0.05, 0.95);
  if (nu.mild_condition_max >= on.ood_strength) {
    char limit[32];
    std::snprintf(limit, sizeof(limit), "%g", on.ood_strength);
    ns.fail("mild_condition_max", std::string("must be below onset.ood_strength (") + limit + ")");
  }

  ReadabilityOptions& ro = r.readability;
  const Section rs = s.child("readability");
  ro.tolerance = rs.in_range("tolerance", ro.tolerance, 0.001, 0.5);
  ro.window_s = rs.in_range("window_s", ro.window_s, 0.1, 60);
  ro.success_min_share = rs.in_range("success_min_share", ro.success_min_share, 0, 1);
  ro.failure_max_share = rs.in_range("failure_max_share", ro.failure_max_share, 0, 1);
  ro.enforce = rs.boolean("enforce", ro.enforce);
  reading::ReaderOptions& rd = ro.reader;
  const Section rr = rs.child("reader");
  rd.max_view_angle_deg = rr.in_range("max_view_angle_deg", rd.max_view_angle_deg, 1, 89);
  rd.min_radius_px = rr.in_range("min_radius_px", rd.min_radius_px, 1, 10000);
  rd.edge_margin_px = rr.in_range("edge_margin_px", rd.edge_margin_px, 0, 1000);
  rd.min_contrast = rr.in_range("min_contrast", rd.min_contrast, 0, 255);
  rd.min_snr = rr.in_range("min_snr", rd.min_snr, 0, 1000);
  rd.min_confidence = rr.in_range("min_confidence", rd.min_confidence, 0, 1);

  o.contact_sheet_videos =
      static_cast<int>(s.int_in_range("contact_sheet_videos", o.contact_sheet_videos, 1, 50));

  o.scales = default_scales();
  const Section scales = s.child("scales");
  for (const auto& name : scales.keys()) {
    const Section one = scales.child(name);
    ScaleOptions so = o.scales.count(name) ? o.scales[name] : ScaleOptions{};
    for (int i = 0; i < 4; ++i) {
      const Section sp = one.child(kSplitKeys[i]);
      SplitCounts& c = so.splits[static_cast<std::size_t>(i)];
      c.success = count(sp, "success", c.success);
      c.failure = count(sp, "failure", c.failure);
      c.ood = count(sp, "ood", c.ood);
    }
    so.duration_s =
        one.in_range("duration_s", so.duration_s > 0 ? so.duration_s : r.duration_s, 1, 600);
    so.frame = resolution(one, "resolution", so.frame.width > 0 ? so.frame : r.frame);
    if (so.total() == 0) one.fail("train", "the scale lists no videos");
    so.stations = count(one, "stations", so.stations);
    const SplitCounts& train = so.splits[0];
    if (so.stations > 0 && (so.stations > train.success || so.stations > train.failure)) {
      one.fail("stations", "must be at most the training split's success and failure videos (" +
                               std::to_string(train.success) + " and " +
                               std::to_string(train.failure) +
                               "): every station is seen in training in both classes; got " +
                               std::to_string(so.stations));
    }
    o.scales[name] = so;
  }
  if (!o.scales.count(o.scale)) {
    s.fail("scale", "unknown scale '" + o.scale + "' (" + scale_names(o.scales) + ")");
  }
  return o;
}

}  // namespace wmfc::synth
