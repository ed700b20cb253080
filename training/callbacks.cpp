#include "training/callbacks.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <iomanip>
#include <set>
#include <sstream>

#include "core/artifacts.h"
#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

double monitored(const EpochMetrics& metrics, const std::string& key) {
  auto it = metrics.values.find(key);
  if (it == metrics.values.end()) {
    throw RuntimeError("monitored metric '" + key +
                       "' was not computed (is the validation split empty?)");
  }
  return it->second;
}

bool parse_mode(const std::string& mode) {
  if (mode != "min" && mode != "max")
    throw ConfigError("callback mode must be min or max, got '" + mode + "'");
  return mode == "min";
}

// JSON has no infinity: store it as null.
nlohmann::json score_json(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}
double score_from(const nlohmann::json& j, double fallback) {
  return j.is_null() ? fallback : j.get<double>();
}

}  // namespace

// ---- EarlyStopping
// -------------------------------------------------------------------------------

EarlyStopping::EarlyStopping(std::string monitor, std::int64_t patience, double min_delta,
                             std::string mode, std::int64_t start_from_epoch)
    : monitor_(std::move(monitor)),
      patience_(patience),
      min_delta_(min_delta),
      minimize_(parse_mode(mode)),
      start_from_epoch_(start_from_epoch),
      best_(minimize_ ? std::numeric_limits<double>::infinity()
                      : -std::numeric_limits<double>::infinity()) {}

void EarlyStopping::on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) {
  const double value = monitored(metrics, monitor_);
  if (metrics.epoch <= start_from_epoch_) return;
  const bool improved = minimize_ ? value < best_ - min_delta_ : value > best_ + min_delta_;
  if (improved) {
    best_ = value;
    wait_count_ = 0;
    return;
  }
  if (++wait_count_ >= patience_) {
    stopped_epoch_ = metrics.epoch;
    std::ostringstream reason;
    reason << "early stopping: " << monitor_ << " did not improve by more than " << min_delta_
           << " for " << patience_ << " epochs (best " << best_ << ")";
    trainer.request_stop(reason.str());
  }
}

nlohmann::json EarlyStopping::state() const {
  return {
      {"best", score_json(best_)}, {"wait_count", wait_count_}, {"stopped_epoch", stopped_epoch_}};
}

void EarlyStopping::load_state(const nlohmann::json& state) {
  best_ = score_from(state.at("best"), best_);
  wait_count_ = state.at("wait_count");
  stopped_epoch_ = state.at("stopped_epoch");
}

// ---- ModelCheckpoint
// -----------------------------------------------------------------------------

ModelCheckpoint::ModelCheckpoint(fs::path dir, std::string monitor, std::string mode)
    : dir_(std::move(dir)),
      monitor_(std::move(monitor)),
      minimize_(parse_mode(mode)),
      best_score_(minimize_ ? std::numeric_limits<double>::infinity()
                            : -std::numeric_limits<double>::infinity()) {}

void ModelCheckpoint::on_save_checkpoint(Trainer& trainer, const EpochMetrics& metrics) {
  const double value = monitored(metrics, monitor_);
  const bool improved = minimize_ ? value < best_score_ : value > best_score_;
  if (improved) {
    best_score_ = value;
    best_epoch_ = metrics.epoch;
    best_path_ = dir_ / "best.pt";
    trainer.save_checkpoint(best_path_);
    spdlog::debug("new best {} {:.6g} at epoch {} → {}", monitor_, value, metrics.epoch,
                  best_path_.string());
  }
  trainer.save_checkpoint(last_model_path());
}

void ModelCheckpoint::on_interrupt(Trainer& trainer) {
  trainer.save_checkpoint(last_model_path());
  spdlog::warn("interrupted: state saved to {}", last_model_path().string());
}

nlohmann::json ModelCheckpoint::state() const {
  return {{"best_score", score_json(best_score_)},
          {"best_path", best_path_.string()},
          {"best_epoch", best_epoch_}};
}

void ModelCheckpoint::load_state(const nlohmann::json& state) {
  best_score_ = score_from(state.at("best_score"), best_score_);
  best_path_ = state.at("best_path").get<std::string>();
  best_epoch_ = state.at("best_epoch");
}

// ---- ProgressBar
// ---------------------------------------------------------------------------------

void ProgressBar::on_batch_end(Trainer& trainer, const std::map<std::string, double>& terms) {
  if (!trainer.is_main()) return;
  if (!bar_) {
    bar_ = std::make_unique<Progress>("epoch " + std::to_string(trainer.epoch() + 1) + "/" +
                                          std::to_string(trainer.options().epochs()),
                                      trainer.batches_per_epoch(), "batches");
    bar_->advance(trainer.step_in_epoch() - 1);
  }
  char suffix[64];
  std::snprintf(suffix, sizeof(suffix), "loss %.5f", terms.at("loss"));
  bar_->set_suffix(suffix);
  bar_->advance();
}

void ProgressBar::on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) {
  bar_.reset();
  if (!trainer.is_main()) return;
  std::ostringstream line;
  line << "epoch " << metrics.epoch << "/" << trainer.options().epochs();
  for (const char* key :
       {"train_loss", "val_loss", "lr", "grad_norm", "pairs_per_s", "epoch_time_s"}) {
    auto it = metrics.values.find(key);
    if (it != metrics.values.end()) line << " " << key << " " << it->second;
  }
  spdlog::info("{}", line.str());
}

void ProgressBar::on_interrupt(Trainer& /*trainer*/) {
  bar_.reset();
}

// ---- MetricsLogger
// -------------------------------------------------------------------------------

MetricsLogger::MetricsLogger(fs::path dir) : dir_(std::move(dir)) {}

void MetricsLogger::on_epoch_end(Trainer& trainer, const EpochMetrics& metrics) {
  nlohmann::json row = metrics.values;
  row["epoch"] = metrics.epoch;
  rows_.push_back(row);
  if (!trainer.is_main()) return;  // the rows are kept for the checkpoint's state

  std::set<std::string> columns;
  for (const auto& r : rows_) {
    for (const auto& item : r.items()) {
      if (item.key() != "epoch") columns.insert(item.key());
    }
  }
  std::ostringstream csv;
  std::ostringstream jsonl;
  csv << std::setprecision(10) << "epoch";
  for (const auto& c : columns)
    csv << "," << c;
  csv << "\n";
  for (const auto& r : rows_) {
    csv << r.at("epoch").get<std::int64_t>();
    for (const auto& c : columns) {
      csv << ",";
      if (r.contains(c)) csv << r.at(c).get<double>();
    }
    csv << "\n";
    jsonl << r.dump() << "\n";
  }
  atomic_write_text(dir_ / "metrics.csv", csv.str());
  atomic_write_text(dir_ / "metrics.jsonl", jsonl.str());
}

}  // namespace wmfc
