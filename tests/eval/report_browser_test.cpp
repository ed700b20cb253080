// report.html in Debian's headless Chromium (scripts/install_deps.sh installs it): the page loads
// and its script runs with no console message and no error, a screenshot is made, the numbers in
// the page equal accuracy.json, and the video table holds every test video with the mistakes
// counted as per_video.csv says, filterable from the URL's fragment.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <set>

#include "core/artifacts.h"
#include "tests/core/test_util.h"
#include "tests/eval/report_html_fixture.h"

using nlohmann::json;
using wmfc::test::TempDir;
namespace fs = std::filesystem;

namespace {

struct Browser {
  int code = -1;
  std::string dom;
  std::string log;  // Chromium's stderr: console messages are "INFO:CONSOLE…" lines
};

// chromium --headless on file://`page``fragment` with `mode` (--dump-dom, or --screenshot=FILE).
Browser chromium(const fs::path& page, const std::string& fragment, const std::string& mode,
                 const fs::path& work) {
  const fs::path out = work / "dom.html", err = work / "chromium.err";
  const std::string command =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --no-first-run "
      "--disable-extensions --enable-logging=stderr --v=0 --window-size=1280,2400 "
      "--user-data-dir=" + (work / "profile").string() + " " + mode + " 'file://" +
      page.string() + fragment + "' >" + out.string() + " 2>" + err.string();
  Browser b;
  const int status = std::system(command.c_str());
  b.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  b.dom = fs::exists(out) ? wmfc::read_text(out) : "";
  b.log = fs::exists(err) ? wmfc::read_text(err) : "";
  return b;
}

// Console lines of Chromium's log (messages, warnings, errors and uncaught exceptions alike).
std::vector<std::string> console_lines(const std::string& log) {
  std::vector<std::string> lines;
  const std::regex console(".*:CONSOLE.*");
  for (std::sregex_iterator m(log.begin(), log.end(), console), end; m != end; ++m)
    lines.push_back(m->str());
  return lines;
}

// The rows of the video table: data-outcome of each, and whether it is hidden.
std::vector<std::pair<std::string, bool>> video_rows(const std::string& dom) {
  std::vector<std::pair<std::string, bool>> rows;
  const std::regex row("<tr data-id=\"[^\"]*\"[^>]*data-outcome=\"([a-z]+)\"[^>]*?(hidden=\"\")?>");
  for (std::sregex_iterator m(dom.begin(), dom.end(), row), end; m != end; ++m)
    rows.emplace_back((*m)[1], (*m)[2].matched);
  return rows;
}

class ReportBrowser : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::system("command -v chromium >/dev/null 2>&1") != 0)
      FAIL() << "chromium is not installed (scripts/install_deps.sh installs it)";
  }
  TempDir dir;
};

TEST_F(ReportBrowser, LoadsWithoutErrorsAndShowsTheNumbersOfAccuracyJson) {
  const wmfc::testing::SmallReport small(dir.path);
  // Latent pred. error at the default level (q = 0.95, the detection-time table's) has mistakes;
  // the verdict's best metric there, the page's default, has none.
  const Browser b =
      chromium(dir.path / "report.html", "#metric=latent_pred_error", "--dump-dom", dir.path);
  ASSERT_EQ(b.code, 0) << b.log;
  EXPECT_NE(b.dom.find("data-status=\"rendered\""), std::string::npos) << b.log;
  // The page's error handler records the count and the last message as attributes of <body>
  // (the script's own text names them too, so the attribute form is what is looked for).
  EXPECT_EQ(b.dom.find("data-errors=\""), std::string::npos)
      << b.dom.substr(b.dom.find("<body"), 300);
  EXPECT_EQ(console_lines(b.log), std::vector<std::string>{}) << b.log;

  const auto expected = wmfc::testing::accuracy_json_cells(
      json::parse(wmfc::read_text(dir.path / "accuracy.json")));
  ASSERT_EQ(expected.size(), 24u);
  EXPECT_EQ(wmfc::testing::accuracy_cells(b.dom), expected);

  // Every test video once; mistakes counted from per_video.csv's decisions and listed first.
  std::set<std::string> ids;
  int mistakes = 0;
  std::size_t finite_thresholds = 0;  // models whose η at this level is finite (drawn)
  for (const auto& r : small.rows) {
    if (r.metric != "latent_pred_error" || r.quantile != 0.95) continue;
    if (ids.empty()) {
      for (const auto& [c, cr] : r.classes)
        finite_thresholds += std::isfinite(cr.eta);
    }
    ids.insert(r.id);
    mistakes += r.decision(small.report.readout) != r.video_class;
  }
  const auto rows = video_rows(b.dom);
  ASSERT_EQ(rows.size(), ids.size()) << b.dom;
  ASSERT_GT(mistakes, 0);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].first, i < static_cast<std::size_t>(mistakes) ? "mistake" : "correct") << i;
    EXPECT_FALSE(rows[i].second) << i;
  }
  EXPECT_NE(b.dom.find("<strong id=\"mistake-count\">" + std::to_string(mistakes) + "</strong>"),
            std::string::npos);
  // One trace per video (two model panels each), one histogram per model with its threshold.
  const auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = b.dom.find(what); at != std::string::npos; at = b.dom.find(what, at + 1))
      ++n;
    return n;
  };
  EXPECT_EQ(count("class=\"trace\""), ids.size());
  EXPECT_EQ(count("class=\"score\""), 2 * ids.size());
  EXPECT_EQ(count("class=\"distribution\""), 2u);
  ASSERT_EQ(finite_thresholds, 1u);  // the failure model's η at q = 0.95 is +∞ (n = 8)
  EXPECT_EQ(count("class=\"threshold\""), finite_thresholds);
  EXPECT_EQ(count("class=\"band\""), finite_thresholds * ids.size());
  EXPECT_EQ(count("class=\"onset-line\""), ids.size());
}

TEST_F(ReportBrowser, FragmentFiltersTheVideosAndAScreenshotIsMade) {
  const wmfc::testing::SmallReport small(dir.path);
  const Browser b =
      chromium(dir.path / "report.html", "#metric=latent_pred_error&quantile=0.9&outcome=mistake",
               "--dump-dom", dir.path);
  ASSERT_EQ(b.code, 0) << b.log;
  EXPECT_EQ(console_lines(b.log), std::vector<std::string>{}) << b.log;
  int mistakes = 0;
  for (const auto& r : small.rows) {
    if (r.metric == "latent_pred_error" && r.quantile == 0.9)
      mistakes += r.decision(small.report.readout) != r.video_class;
  }
  int shown = 0;
  for (const auto& [outcome, hidden] : video_rows(b.dom)) {
    EXPECT_EQ(hidden, outcome != "mistake") << outcome;
    shown += !hidden;
  }
  ASSERT_GT(mistakes, 0);
  EXPECT_EQ(shown, mistakes);
  EXPECT_NE(b.dom.find("<option value=\"latent_pred_error\" selected"), std::string::npos);
  EXPECT_NE(b.dom.find("<option value=\"0.9\" selected"), std::string::npos);

  const fs::path shot = dir.path / "report.png";
  const Browser s = chromium(dir.path / "report.html", "", "--screenshot=" + shot.string(),
                             dir.path);
  ASSERT_EQ(s.code, 0) << s.log;
  const cv::Mat image = cv::imread(shot.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << s.log;
  EXPECT_EQ(image.cols, 1280);
  EXPECT_EQ(image.rows, 2400);
  // Not a blank page: the tables and figures put dark pixels on it.
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(grey < 100), 1000);
}

}  // namespace
