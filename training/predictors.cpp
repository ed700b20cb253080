#include "training/predictors.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <numeric>

#include "core/artifacts.h"
#include "core/errors.h"
#include "training/world_model_task.h"

namespace wmfc {

namespace {

// JSON has no NaN: a term that was not computed is null.
nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

std::string cell(double v) {
  return std::isfinite(v) ? fmt::format("{:.4f}", v) : std::string("–");
}

}  // namespace

const char* to_string(Predictor predictor) {
  switch (predictor) {
    case Predictor::kFloor:
      return "floor";
    case Predictor::kPersistence:
      return "persistence";
    case Predictor::kModel:
      return "model";
  }
  return "?";
}

double PredictorRow::latent_ratio() const {
  const double persistence = of(Predictor::kPersistence).latent;
  return persistence > 0 ? of(Predictor::kModel).latent / persistence : 0.0;
}

PredictorRow evaluate_predictors(WorldModel& model, Tokenizer& tokenizer, CompositeLoss& loss,
                                 const PairDataset& pairs, const std::string& data,
                                 std::int64_t batch_size, bool with_loss) {
  if (pairs.size() == 0) throw DataError("predictor report: no " + data + " pairs");
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  PredictorRow row;
  row.data = data;
  row.videos = pairs.videos();
  row.pairs = pairs.size();
  const torch::Device device = tokenizer.device();
  for (std::int64_t start = 0; start < pairs.size(); start += batch_size) {
    std::vector<std::int64_t> indices(
        static_cast<std::size_t>(std::min(batch_size, pairs.size() - start)));
    std::iota(indices.begin(), indices.end(), start);
    Batch batch = pairs.collate(indices, with_loss);
    for (auto& [name, t] : batch.tensors)
      t = t.to(device);
    const torch::Tensor history = batch.at("z_t");
    for (Predictor p : kPredictors) {
      const torch::Tensor predicted = p == Predictor::kFloor ? batch.at("z_next")
                                      : p == Predictor::kPersistence
                                          ? newest_latent(history)
                                          : model->forward(history).next_latent;
      PredictorErrors& e = row.errors[static_cast<std::size_t>(p)];
      if (with_loss) {
        const LossTerms terms =
            predicted_latent_loss(predicted, tokenizer, loss, batch, Reduction::kNone);
        e.loss += terms.total.sum().item<double>();
        e.rec += terms.rec.sum().item<double>();
      }
      e.latent += loss->latent->forward(predicted, batch.at("z_next")).sum().item<double>();
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto& e : row.errors) {
    e.loss = with_loss ? e.loss / static_cast<double>(row.pairs) : nan;
    e.rec = with_loss ? e.rec / static_cast<double>(row.pairs) : nan;
    e.latent /= static_cast<double>(row.pairs);
  }
  if (was_training) model->train();
  return row;
}

nlohmann::json PredictorReport::to_json() const {
  nlohmann::json j;
  j["kind"] = "wmfc-predictors";
  j["format_version"] = kPredictorReportVersion;
  j["model"] = model;
  j["split"] = split;
  j["checkpoint"] = checkpoint;
  j["architecture"] = architecture;
  j["loss"] = loss;
  j["rows"] = nlohmann::json::array();
  for (const PredictorRow& r : rows) {
    nlohmann::json row{{"data", r.data},
                       {"videos", r.videos},
                       {"pairs", r.pairs},
                       {"latent_ratio", r.latent_ratio()}};
    for (Predictor p : kPredictors) {
      const PredictorErrors& e = r.of(p);
      row[to_string(p)] = {{"loss", number(e.loss)}, {"rec", number(e.rec)}, {"latent", e.latent}};
    }
    j["rows"].push_back(row);
  }
  return j;
}

std::string PredictorReport::markdown() const {
  std::string s = fmt::format(
      "{} world model, {} pairs ({})\n\n"
      "| pairs | predictor | loss | rec | latent error | latent / persistence |\n"
      "|---|---|---:|---:|---:|---:|\n",
      model, split, checkpoint);
  for (const PredictorRow& r : rows) {
    for (Predictor p : kPredictors) {
      const PredictorErrors& e = r.of(p);
      const double persistence = r.of(Predictor::kPersistence).latent;
      s += fmt::format("| {} ({} videos, {} pairs) | {} | {} | {} | {:.6f} | {:.3f} |\n", r.data,
                       r.videos, r.pairs, to_string(p), cell(e.loss), cell(e.rec), e.latent,
                       persistence > 0 ? e.latent / persistence : 0.0);
    }
  }
  return s;
}

void write_predictor_report(const std::filesystem::path& file, const PredictorReport& report) {
  atomic_write_text(file, report.to_json().dump(2) + "\n");
}

}  // namespace wmfc
