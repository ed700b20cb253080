// report.html beside report.md (docs/calibration.md, "report.html"): one self-contained page, no
// network (CSS, JavaScript and SVG inline), to look at an evaluation in a browser: the verdict,
// the four tables (as report.md has them), the trajectory-score distributions of each model with
// its threshold, and every test video's score traces against both bands with the onset k_human,
// the detection time k̂ and the decision, in a table sortable and filterable by class, scenario
// and outcome, mistakes first. A metric and a quantile are chosen in the page (default: the
// verdict's best metric at the detection-time quantile); the URL's fragment sets the choices and
// filters (#metric=…&quantile=…&class=…&scenario=…&outcome=mistake|correct).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "eval/report.h"

namespace wmfc {

// The page. `rows` and `frames` are what per_video.csv and frame_scores.csv hold (`report` is
// built from `rows`); `folder` is where the other report files are (named by the verdict).
std::string report_html(const EvalReport& report, const std::vector<PerVideoRow>& rows,
                        const std::vector<FrameScoreRow>& frames,
                        const std::filesystem::path& folder);

// Writes report_html into folder/report.html, atomically; returns the file.
std::filesystem::path write_report_html(const EvalReport& report,
                                        const std::vector<PerVideoRow>& rows,
                                        const std::vector<FrameScoreRow>& frames,
                                        const std::filesystem::path& folder);

}  // namespace wmfc
