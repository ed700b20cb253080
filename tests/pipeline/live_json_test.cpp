// The monitor's JSON lines (pipeline/live.h pair_json, final_json, gap_json; docs/runtime.md):
// every per-class key is "<field>_<class>", with the values of the decision they come from; and
// the reconnect schedule of a stream URL that dropped out (pipeline/frame_source.h).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/live.h"

namespace {

using wmfc::VideoClass;

std::set<std::string> keys_of(const nlohmann::json& j) {
  std::set<std::string> keys;
  for (const auto& item : j.items())
    keys.insert(item.key());
  return keys;
}

// Bands of n = 9: maxima step·(1..9) (two-sided: minima step·(1..9)/10), empirical rule.
wmfc::MetricBand band(double step, bool two_sided) {
  std::vector<std::pair<std::string, double>> maxima, minima;
  for (int i = 1; i <= 9; ++i) {
    maxima.emplace_back("v" + std::to_string(i), step * i);
    minima.emplace_back("v" + std::to_string(i), step * i / 10.0);
  }
  return two_sided ? wmfc::make_two_sided_band("latent_pred_error", maxima, minima,
                                               wmfc::QuantileMethod::kEmpirical)
                   : wmfc::make_band("latent_pred_error", maxima, wmfc::QuantileMethod::kEmpirical);
}

// The update after pairs with success scores {1, 9.5} and failure scores {5, 50}: at q = 0.9
// η_s = 9, η_f = 90, so the success detector fires on pair 1 and the video is a known failure.
wmfc::InspectionUpdate update(bool two_sided) {
  const wmfc::DecisionFunction f({band(1.0, two_sided), band(10.0, two_sided)}, 0.9);
  const wmfc::PairTiming timing{10.0, 1};
  wmfc::InspectionUpdate u;
  u.decision = f.decide({{1, 9.5}, {5, 50}}, timing);
  u.pair = 1;
  u.frame = timing.frame_of_pair(1);
  u.seconds = timing.seconds_of_pair(1);
  u.scores = {9.5, 50};
  u.state = wmfc::to_string(u.decision.at_end);
  u.action = wmfc::action_for(u.decision.at_end);
  return u;
}

}  // namespace

TEST(LiveJson, PairLineKeysAndValues) {
  const nlohmann::json j = wmfc::pair_json(update(false));
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"event", "pair", "frame", "time_s", "score_success",
                                               "score_failure", "max_success", "max_failure",
                                               "eta_success", "eta_failure", "fired_success",
                                               "fired_failure", "state", "action"}));
  EXPECT_EQ(j.at("score_success"), 9.5);
  EXPECT_EQ(j.at("max_failure"), 50.0);
  EXPECT_EQ(j.at("eta_success"), 9.0);
  EXPECT_EQ(j.at("eta_failure"), 90.0);
  EXPECT_EQ(j.at("fired_success"), true);
  EXPECT_EQ(j.at("fired_failure"), false);
  EXPECT_EQ(j.at("state"), "failure");
  EXPECT_EQ(j.at("action"), "revisit_later");
  // Two-sided: the running minima and lower thresholds as well.
  const nlohmann::json two = wmfc::pair_json(update(true));
  EXPECT_EQ(keys_of(two).size(), keys_of(j).size() + 4);
  EXPECT_EQ(two.at("min_success"), 1.0);
  EXPECT_EQ(two.at("min_failure"), 5.0);
  EXPECT_DOUBLE_EQ(two.at("eta_low_failure").get<double>(), 1.0);
}

TEST(LiveJson, FinalLineKeysAndValues) {
  const nlohmann::json j = wmfc::final_json(update(false), 3, cv::Mat());
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"event",
                                               "metric",
                                               "quantile",
                                               "decision",
                                               "action",
                                               "undecided",
                                               "decision_at_detection",
                                               "frames",
                                               "pairs",
                                               "max_success",
                                               "max_failure",
                                               "eta_success",
                                               "eta_failure",
                                               "p_success",
                                               "p_failure",
                                               "n_success",
                                               "n_failure",
                                               "detection",
                                               "firing_success",
                                               "firing_failure",
                                               "reading"}));
  EXPECT_EQ(j.at("decision"), "failure");
  EXPECT_EQ(j.at("max_success"), 9.5);
  EXPECT_DOUBLE_EQ(j.at("p_success").get<double>(), 0.1);  // (1 + 0) / 10
  EXPECT_DOUBLE_EQ(j.at("p_failure").get<double>(), 0.6);  // (1 + 5) / 10: 50..90 of 10..90
  EXPECT_EQ(j.at("n_failure"), 9);
  EXPECT_EQ(j.at("firing_success"), (nlohmann::json{{"pair", 1}, {"frame", 2}, {"time_s", 0.2}}));
  EXPECT_TRUE(j.at("firing_failure").is_null());
  EXPECT_EQ(j.at("detection"), j.at("firing_success"));
  EXPECT_TRUE(j.at("reading").is_null());  // not a success
}

// 1.2346 s without a connection at 20 fps: the stream sent 24 frames meanwhile (one every 50 ms
// after the last that came); the times are rounded to milliseconds.
TEST(LiveJson, GapLineKeysAndValues) {
  const nlohmann::json j = wmfc::gap_json(wmfc::StreamGap{2.0004, 1.2346, 4}, 22, 20.0);
  EXPECT_EQ(keys_of(j), (std::set<std::string>{"event", "frames", "seconds", "down_s",
                                               "frames_lost", "reconnects"}));
  EXPECT_EQ(j.at("event"), "gap");
  EXPECT_EQ(j.at("frames"), 22);
  EXPECT_DOUBLE_EQ(j.at("seconds").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j.at("down_s").get<double>(), 1.235);
  EXPECT_EQ(j.at("frames_lost"), 24);
  EXPECT_EQ(j.at("reconnects"), 4);
  EXPECT_EQ(wmfc::gap_json(wmfc::StreamGap{0.01, 0.01, 1}, 3, 20.0).at("frames_lost"), 0);
}

TEST(ReconnectDelay, NoneFirstThenDoublingFromATenthToTwoSeconds) {
  const std::vector<double> expected{0, 0.1, 0.2, 0.4, 0.8, 1.6, 2, 2};
  for (std::size_t k = 0; k < expected.size(); ++k)
    EXPECT_DOUBLE_EQ(wmfc::reconnect_delay_s(static_cast<int>(k) + 1), expected[k]) << k + 1;
  EXPECT_DOUBLE_EQ(wmfc::reconnect_delay_s(1000), 2.0);
}
