// The hand-made per_video.csv that the table and report tests read.
#pragma once

#include <filesystem>

namespace wmfc::testing {

inline const std::filesystem::path kPerVideoSmallCsv =
    std::filesystem::path(WMFC_SOURCE_DIR) / "tests/eval/data/per_video_small.csv";

}  // namespace wmfc::testing
