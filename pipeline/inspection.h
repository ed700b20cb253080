// The detector a robot links (`find_package(wmfc)`, `wmfc::pipeline`; docs/embedding.md): load it
// once from a bands file, then classify each gauge inspection frame by frame.
//
//   const wmfc::Detector detector = wmfc::Detector::load("runs/paper/256x144/bands.json");
//   wmfc::Inspection inspection = detector.inspect(/*fps=*/10);
//   while (camera >> frame)
//     if (auto pair = inspection.push(frame); pair && pair->action) act(*pair->action);
//   const wmfc::InspectionResult result = inspection.finish();
//
// The decisions are those of `wmfc monitor` and `wmfc eval` for the same frames (docs/runtime.md).
//
// Thread-safety: a Detector is immutable once loaded; any number of threads may share it, each
// with Inspections of its own. An Inspection is used by one thread at a time.
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace wmfc {

class InspectionEngine;
struct DetectorParts;

// The state after one frame pair.
struct PairResult {
  std::int64_t pair = 0;                            // pair index t (kept frames t and t+1)
  std::int64_t frame = 0;                           // source frame that completed the pair
  double seconds = 0.0;                             // its time in the stream, frame / fps
  // This pair's scores of both world models; a combination's evidence so far, −ln p_c.
  double score_success = 0.0, score_failure = 0.0;
  // "pending" while no detector is outside its band, then "success" | "failure" | "ood".
  std::string state;
  // Once the state is not pending: "proceed" | "revisit_later" | "zoom_and_retry".
  std::optional<std::string> action;
  double latency_ms = 0.0;  // time push() took for this frame: resize, encode, score, decide
  nlohmann::json json;      // the line `wmfc monitor` prints for this pair
};

// The decision over the whole inspection.
struct InspectionResult {
  std::string decision;     // "success" | "failure" | "ood"
  std::string action;       // "proceed" | "revisit_later" | "zoom_and_retry"
  bool undecided = false;   // neither detector fired: the (0,0) rule decided
  std::int64_t frames = 0;  // source frames pushed
  std::int64_t pairs = 0;   // frame pairs scored
  nlohmann::json json;      // the final line of `wmfc monitor` (with the gauge reading)
};

struct DetectorOptions {
  // What decides: a metric the bands hold ("latent_pred_error") or a combination of such metrics
  // ("bonferroni(reader+latent_pred_error)", eval/combination.h). Empty: the detector the bands'
  // experiment names (its eval.detector), the one `wmfc eval` writes verdict.json for.
  std::string detector;
  double quantile = 0.9;  // level q = 1 − α of the thresholds
};

class Inspection;

class Detector {
 public:
  // Loads `bands_file` (written by `wmfc calibrate`), the tokenizer and both world models it
  // records (paths relative to the bands file's folder, so a run folder can be copied to the
  // robot), and checks that they are the models the bands were calibrated with. DataError naming
  // the file otherwise, and when the bands lack a metric of the detector; ConfigError for a
  // malformed combination; UsageError for a quantile outside (0, 1].
  static Detector load(const std::filesystem::path& bands_file,
                       const DetectorOptions& options = {});

  // A new inspection whose camera runs at `fps` frames per second (> 0; UsageError otherwise).
  Inspection inspect(double fps) const;

  int width() const;  // model resolution; frames of any size are resized to it
  int height() const;
  std::int64_t skip() const;  // every skip-th frame is kept (data.skip)

  Detector(const Detector&);
  Detector& operator=(const Detector&);
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  ~Detector();

 private:
  explicit Detector(std::shared_ptr<const DetectorParts> live);
  std::shared_ptr<const DetectorParts> live_;
};

class Inspection {
 public:
  // One camera frame, 8-bit BGR of any size (DataError otherwise; every frame of an inspection
  // must have the size of the first). Frames that data.skip drops and the first kept frame
  // return nothing; every other kept frame completes a pair and returns its state.
  std::optional<PairResult> push(const cv::Mat& bgr);
  // The same from raw bytes: `height` rows of `width` BGR pixels (3 bytes each), `stride` bytes
  // apart (0 = width · 3). The bytes are copied.
  std::optional<PairResult> push_bgr(const std::uint8_t* bytes, int width, int height,
                                     std::size_t stride = 0);
  // The decision over every frame pushed. DataError when fewer than two frames were kept.
  InspectionResult finish() const;

  Inspection(Inspection&&) noexcept;
  Inspection& operator=(Inspection&&) noexcept;
  ~Inspection();

 private:
  friend class Detector;
  Inspection(std::shared_ptr<const DetectorParts> live, std::unique_ptr<InspectionEngine> engine);
  std::shared_ptr<const DetectorParts> live_;
  std::unique_ptr<InspectionEngine> engine_;
  std::int64_t frames_ = 0;
  cv::Mat last_frame_;
};

}  // namespace wmfc
