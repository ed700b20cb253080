// Simulator options, data-set plan and onset rules.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "core/config.h"
#include "core/errors.h"
#include "simulator/dataset.h"
#include "simulator/options.h"
#include "simulator/random.h"
#include "simulator/scenario.h"

namespace wmfc::synth {
namespace {

SynthOptions options_from(const std::string& yaml) {
  const Config config = Config::parse(yaml, "synth.yaml");
  SynthOptions o = synth_options_from(config.root());
  config.root().reject_unknown();
  return o;
}

std::string config_error(const std::string& yaml) {
  try {
    options_from(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SynthRandom, SameSeedSameStreamAndForksAreIndependent) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next();
    EXPECT_EQ(x, b.next());
    EXPECT_NE(x, c.next());
  }
  Rng d(7);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 20000; ++i) {
    const double u = d.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const double z = d.normal();
    sum += z;
    sum2 += z * z;
  }
  EXPECT_NEAR(sum / 20000, 0.0, 0.03);
  EXPECT_NEAR(sum2 / 20000, 1.0, 0.05);
  EXPECT_NE(mix_seed(1, 2), mix_seed(2, 1));
  EXPECT_EQ(mix_seed(1, 2), mix_seed(1, 2));
}

TEST(SynthPlan, PaperScaleHasThePapersSplit) {
  SynthOptions o = options_from("synth: {scale: paper}\n");
  const auto plan = plan_dataset(o, nullptr).videos;
  ASSERT_EQ(plan.size(), 257u);  // the paper lists these splits and calls them 290; they add to 257
  int counts[4][3] = {};
  std::map<Scenario, int> scenarios;
  std::set<std::string> ids;
  std::set<std::uint64_t> seeds;
  std::vector<double> severities;
  for (const auto& v : plan) {
    ++counts[static_cast<int>(v.split)][static_cast<int>(v.video_class)];
    ++scenarios[v.spec.scenario];
    EXPECT_EQ(class_of(v.spec.scenario), v.video_class);
    ids.insert(v.spec.id);
    seeds.insert(v.spec.seed);
    EXPECT_GE(v.spec.severity, 0.0);
    EXPECT_LE(v.spec.severity, 1.0);
    if (v.video_class != VideoClass::kSuccess) severities.push_back(v.spec.severity);
  }
  const int expected[4][3] = {{14, 14, 0}, {6, 6, 0}, {45, 37, 0}, {45, 37, 53}};
  for (int s = 0; s < 4; ++s) {
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(counts[s][c], expected[s][c]) << "split " << s << " class " << c;
  }
  EXPECT_EQ(ids.size(), 257u);
  EXPECT_EQ(seeds.size(), 257u);
  // 94 failure videos spread over three scenarios, 53 OOD over four.
  EXPECT_EQ(scenarios[Scenario::kOutOfView] + scenarios[Scenario::kOcclusion] +
                scenarios[Scenario::kWideAngle],
            94);
  for (Scenario s : {Scenario::kOutOfView, Scenario::kOcclusion, Scenario::kWideAngle}) {
    EXPECT_GE(scenarios[s], 31);
    EXPECT_LE(scenarios[s], 32);
  }
  for (Scenario s : {Scenario::kShadow, Scenario::kGlare, Scenario::kBlur, Scenario::kLowLight}) {
    EXPECT_GE(scenarios[s], 13);
    EXPECT_LE(scenarios[s], 14);
  }
  // Subtle cases are common: severity = u^2 has median 0.25.
  std::sort(severities.begin(), severities.end());
  EXPECT_LT(severities[severities.size() / 2], 0.35);
  EXPECT_GT(severities[severities.size() / 2], 0.15);
}

TEST(SynthPlan, QuickHasEveryClassInEverySplitAndOodOnlyInTest) {
  const auto plan = plan_dataset(options_from("synth: {scale: quick}\n"), nullptr).videos;
  EXPECT_EQ(plan.size(), 59u);
  int counts[4][3] = {};
  for (const auto& v : plan)
    ++counts[static_cast<int>(v.split)][static_cast<int>(v.video_class)];
  for (int s = 0; s < 4; ++s) {
    EXPECT_GT(counts[s][0], 0);
    EXPECT_GT(counts[s][1], 0);
    EXPECT_EQ(counts[s][2] > 0, s == static_cast<int>(Split::kTest));
  }
  std::set<Scenario> seen;
  for (const auto& v : plan)
    seen.insert(v.spec.scenario);
  EXPECT_EQ(seen.size(), 8u);  // every scenario appears
}

TEST(SynthPlan, SameSeedSamePlanOtherSeedOtherSeverities) {
  const auto a = plan_dataset(options_from("seed: 5\nsynth: {scale: quick}\n"), nullptr).videos;
  const auto b = plan_dataset(options_from("seed: 5\nsynth: {scale: quick}\n"), nullptr).videos;
  const auto c = plan_dataset(options_from("seed: 6\nsynth: {scale: quick}\n"), nullptr).videos;
  ASSERT_EQ(a.size(), b.size());
  int differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].spec.seed, b[i].spec.seed);
    EXPECT_EQ(a[i].spec.severity, b[i].spec.severity);
    EXPECT_EQ(a[i].spec.scenario, c[i].spec.scenario);  // the layout does not depend on the seed
    differ += a[i].spec.severity != c[i].spec.severity ? 1 : 0;
  }
  EXPECT_GT(differ, 10);
}

TEST(SynthOptions, DefaultsAndOverrides) {
  const SynthOptions o = options_from(
      "seed: 9\nsynth:\n  resolution: [1200, 700]\n  scales:\n    tiny:\n      duration_s: 3\n"
      "      test: {success: 2, ood: 1}\n  scale: tiny\n");
  EXPECT_EQ(o.seed, 9u);
  EXPECT_EQ(o.scale, "tiny");
  EXPECT_EQ(o.selected_scale().total(), 3);
  const RenderOptions r = o.render_for_scale();
  EXPECT_EQ(r.frame, cv::Size(1200, 700));
  EXPECT_DOUBLE_EQ(r.duration_s, 3.0);
  EXPECT_EQ(r.frames(), 30);
  EXPECT_EQ(o.scales.at("paper").total(), 257);
  EXPECT_EQ(o.scales.at("micro").frame, cv::Size(320, 180));
}

TEST(SynthOptions, BadValuesNameTheKey) {
  EXPECT_EQ(config_error("synth:\n  scenarios:\n    failure: [out_of_view, smoke]\n"),
            "synth.yaml:3: synth.scenarios.failure: unknown scenario 'smoke' "
            "(out_of_view|occlusion|wide_angle)");
  EXPECT_EQ(config_error("synth:\n  scenarios:\n    ood: [glare, occlusion]\n"),
            "synth.yaml:3: synth.scenarios.ood: unknown scenario 'occlusion' "
            "(shadow|glare|blur|low_light)");
  EXPECT_EQ(config_error("synth:\n  scales:\n    paper:\n      val: {success: -3}\n"),
            "synth.yaml:4: synth.scales.paper.val.success: must be >= 0, got -3");
  EXPECT_EQ(config_error("synth:\n  scale: huge\n"),
            "synth.yaml:2: synth.scale: unknown scale 'huge' (micro|paper|quick)");
  EXPECT_EQ(config_error("synth:\n  resolution: [641, 360]\n"),
            "synth.yaml:2: synth.resolution: width and height must be even (video codecs), got "
            "[641, 360]");
  EXPECT_EQ(config_error("synth:\n  photos: {fraction: 1.5}\n"),
            "synth.yaml:2: synth.photos.fraction: must be in [0, 1], got 1.5");
  EXPECT_EQ(config_error("synth:\n  onset: {wide_angle_deg: 30}\n"),
            "synth.yaml:2: synth.onset.wide_angle_deg: must be above success_max_angle_deg (35)");
  EXPECT_EQ(config_error("synth:\n  bogus: 1\n"), "synth.yaml:2: synth.bogus: unknown key");
}

FrameTruth frame(double visible, bool inside, double radius, double angle = 10) {
  FrameTruth f;
  f.visible_fraction = visible;
  f.dial_inside = inside;
  f.dial_center = {160, 90};
  f.dial_radius = radius;
  f.view_angle_deg = angle;
  return f;
}

TEST(SynthOnset, RulesPickTheFirstFrameThatShowsTheClass) {
  const OnsetRules rules;
  const cv::Size size(320, 180);
  std::vector<FrameTruth> truth = {frame(0.0, false, 10), frame(0.6, false, 20),
                                   frame(1.0, true, 20), frame(1.0, true, 40),
                                   frame(1.0, true, 60)};
  // Readable needs radius >= 0.15 * 180 = 27 px.
  EXPECT_EQ(onset_frame(truth, Scenario::kSuccess, rules, size), 3);
  truth[3].dial_center = {160 + 0.2 * 180, 90};  // not central
  EXPECT_EQ(onset_frame(truth, Scenario::kSuccess, rules, size), 4);
  EXPECT_EQ(onset_frame(truth, Scenario::kOutOfView, rules, size), -1);
  truth[1].at_limit = truth[2].at_limit = true;
  EXPECT_EQ(onset_frame(truth, Scenario::kOutOfView, rules, size), 1);  // 40 % outside at the stop
  truth[2].occluded_fraction = 0.19;
  truth[3].needle_occluded_fraction = 0.5;
  EXPECT_EQ(onset_frame(truth, Scenario::kOcclusion, rules, size), 3);
  truth[0].view_angle_deg = 60;  // too little of the dial in view to judge
  truth[2].view_angle_deg = 45;
  EXPECT_EQ(onset_frame(truth, Scenario::kWideAngle, rules, size), 2);
  truth[0].perturbation = 0.65;  // blur is seen anywhere; glare needs the dial in view
  truth[4].perturbation = 0.6;
  EXPECT_EQ(onset_frame(truth, Scenario::kBlur, rules, size), 0);
  EXPECT_EQ(onset_frame(truth, Scenario::kGlare, rules, size), 4);
}

TEST(SynthOnset, ScenarioHoldsOnlyWithExactlyItsProblem) {
  const OnsetRules rules;
  const cv::Size size(320, 180);
  std::vector<FrameTruth> ok = {frame(0.3, false, 10), frame(1.0, true, 50)};
  std::string why;
  EXPECT_TRUE(scenario_holds(ok, Scenario::kSuccess, rules, size, &why)) << why;
  auto glare = ok;
  glare[1].perturbation = 0.65;
  EXPECT_FALSE(scenario_holds(glare, Scenario::kSuccess, rules, size, &why));
  EXPECT_EQ(why, "perturbed");
  EXPECT_TRUE(scenario_holds(glare, Scenario::kGlare, rules, size, &why)) << why;
  auto oblique = ok;
  oblique[1].view_angle_deg = 50;
  EXPECT_FALSE(scenario_holds(oblique, Scenario::kGlare, rules, size, &why));
  EXPECT_EQ(why, "view angle too wide");
  EXPECT_TRUE(scenario_holds(oblique, Scenario::kWideAngle, rules, size, &why)) << why;
}

}  // namespace
}  // namespace wmfc::synth
