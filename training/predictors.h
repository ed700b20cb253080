// What a world model has learnt, against two predictors that need no learning (issue 16). On a
// set of pairs, three predictions of z_{t+1}, each decoded by the frozen tokenizer and scored by
// the composite loss exactly as training scores the model:
//   floor        ẑ = z_{t+1}             the tokenizer's own reconstruction: about the lowest loss
//                                        any prediction reaches (its latent error is 0)
//   persistence  ẑ = z_t                 "nothing changes"
//   model        ẑ = W(z_{t-k+1}, …, z_t)
// A model that knows its class is well below persistence on its own class's pairs and nearer to
// it on the other class's. `wmfc train` writes the report of the validation pairs of both classes
// into the run folder (predictors.json) and prints it; `wmfc predictors` makes it for a finished
// run on the train, val or calib split.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "losses/composite.h"
#include "models/tokenizer.h"
#include "models/world_model.h"
#include "training/pair_dataset.h"

namespace wmfc {

enum class Predictor { kFloor, kPersistence, kModel };
inline constexpr std::array<Predictor, 3> kPredictors{Predictor::kFloor, Predictor::kPersistence,
                                                      Predictor::kModel};
const char* to_string(Predictor predictor);  // "floor" | "persistence" | "model"

// Means over the pairs. loss and rec are NaN (null in JSON) in a latent-only report.
struct PredictorErrors {
  double loss = 0;    // the composite loss (the training objective's formula, loss section)
  double rec = 0;     // L_rec
  double latent = 0;  // mean((ẑ_{t+1} − z_{t+1})²)
};

// The three predictors on the pairs of one class.
struct PredictorRow {
  std::string data;  // class of the pairs: "success" | "failure"
  std::int64_t videos = 0;
  std::int64_t pairs = 0;
  std::array<PredictorErrors, 3> errors;  // indexed by Predictor
  const PredictorErrors& of(Predictor p) const { return errors[static_cast<std::size_t>(p)]; }
  // Latent error of the model over that of persistence (< 1: the model beats persistence).
  double latent_ratio() const;
};

// Scores the three predictors on every pair of `pairs`, `batch_size` pairs at a time, without
// gradients, in eval mode. With `with_loss` the pairs must hold frames and every prediction is
// decoded; without, only the latent errors are computed (no decoding: seconds instead of
// minutes on 2 cores). DataError when `pairs` is empty.
PredictorRow evaluate_predictors(WorldModel& model, Tokenizer& tokenizer, CompositeLoss& loss,
                                 const PairDataset& pairs, const std::string& data,
                                 std::int64_t batch_size, bool with_loss = true);

constexpr int kPredictorReportVersion = 1;

struct PredictorReport {
  std::string model;       // class the world model was trained on
  std::string split;       // split of the pairs: "train" | "val" | "calib"
  std::string checkpoint;  // the weights scored
  std::string architecture;
  std::string loss;  // CompositeLoss::description()
  std::vector<PredictorRow> rows;

  // {"kind": "wmfc-predictors", "format_version": 1, model, split, checkpoint, architecture, loss,
  //  rows: [{data, videos, pairs, latent_ratio, floor: {loss, rec, latent}, persistence, model}]}
  nlohmann::json to_json() const;
  // A Markdown table: one line per class and predictor, with the model/persistence ratio.
  std::string markdown() const;
};

// Written atomically.
void write_predictor_report(const std::filesystem::path& file, const PredictorReport& report);

}  // namespace wmfc
