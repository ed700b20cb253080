// Latent statistics for the distance scores (DESIGN §4): mean μ, a PCA basis of k dims and a
// Ledoit–Wolf shrinkage covariance in that subspace, fitted on a model's training split; with
// keep_neighbours, also every fitted sample's projection, the bank of the kNN distance.
//
// Linear algebra runs in LibTorch float64 (LAPACK/OpenBLAS), so latents arrive as the tensors the
// tokenizer produces. Ledoit–Wolf reproduces sklearn.covariance.LedoitWolf(assume_centered=False):
//   emp = XᵀX/n (X centred), m = tr(emp)/p, Σ̂ = (1-ρ) emp + ρ m I,
//   ρ = min(β, δ)/δ with β = (Σ_k ‖x_k‖⁴/n − ‖XᵀX‖²_F/n²)/(p n),  δ = ‖emp − m I‖²_F / p
// (Ledoit & Wolf 2004, "A well-conditioned estimator for large-dimensional covariance matrices").
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace wmfc {

enum class PcaSolver {
  kAuto,        // exact when min(N, D) <= kExactPcaLimit, randomized otherwise
  kExact,       // eigen-decomposition of the smaller of XᵀX and XXᵀ (X centred)
  kRandomized,  // randomized subspace iteration (Halko, Martinsson & Tropp 2011), seeded
};

constexpr std::int64_t kExactPcaLimit = 2048;
// `full` mode keeps a D×D covariance: refused above this many dims (set pca_dims instead).
constexpr std::int64_t kMaxFullDims = 1024;

struct LatentStatsOptions {
  std::int64_t pca_dims = 64;  // k; 0 = full space (no PCA); clamped to min(D, N-1) with a warning
  PcaSolver solver = PcaSolver::kAuto;
  std::uint64_t seed = 0;  // randomized solver only
  // The kNN distance's bank: keep the projections of the fitted samples, and the number of
  // neighbours, the k of "the k-th nearest" (0 = no bank).
  std::int64_t neighbours = 0;
};

// Ledoit–Wolf shrinkage of samples [N,P] (rows = samples, centred internally): the shrunk
// covariance [P,P] (float64) and ρ in [0,1]. P = 1 gives ρ = 0, as sklearn does.
struct LedoitWolfFit {
  torch::Tensor location;    // [P] column means
  torch::Tensor covariance;  // [P,P]
  double shrinkage = 0.0;
};
LedoitWolfFit ledoit_wolf(const torch::Tensor& samples);

// The last `count` rows of samples [T,…] (all T when count is 0 or at least T): the frames of a
// statistics video that its class's statistics are fitted on (calibration.latent_stats_tail and
// calibration.frame_stats_tail).
torch::Tensor last_rows(const torch::Tensor& samples, std::int64_t count);

class LatentStatistics {
 public:
  LatentStatistics() = default;

  // samples [N,D] (any float dtype; a sample = one flattened latent z_t), N >= 2.
  // The basis is rounded to float32 right after fitting, so the statistics written to disk
  // (float32 basis, see save) are exactly the ones calibration scored with. `video_rows`: how many
  // consecutive rows of `samples` each video gave (the bank's video of each row; empty: one
  // video); with options.neighbours it must add up to N, and N >= neighbours (DataError).
  static LatentStatistics fit(const torch::Tensor& samples, const LatentStatsOptions& options,
                              const std::vector<std::int64_t>& video_rows = {});

  // z [B,D] (or [D]) → [B] float64 scores.
  torch::Tensor mahalanobis(const torch::Tensor& z) const;  // squared, in the subspace (T²)
  // SPE/Q: ‖(I − VVᵀ)(z − μ)‖², the squared part of z − μ outside the PCA subspace (V the
  // stored [D,k] basis, μ the mean). DataError in full mode, where there is no residual.
  torch::Tensor pca_residual(const torch::Tensor& z) const;
  torch::Tensor l2_to_mean(const torch::Tensor& z) const;  // ‖z − μ‖₂ in the full space
  torch::Tensor cosine_to_mean(const torch::Tensor& z) const;  // 1 − cos(z, μ), eps 1e-8
  // The kNN distance (Sun et al. 2022, class-conditional as the statistics are): the Euclidean
  // distance, in the PCA subspace, from z's projection to the k-th nearest projection of the
  // bank (k = neighbours()). `leave_out`: a video of the bank (its index in the fit's
  // video_rows) whose rows do not count, for scoring the bank's own videos; -1: none.
  // RuntimeError when the statistics have no bank; DataError when the rows left are fewer than k.
  torch::Tensor knn_distance(const torch::Tensor& z, std::int64_t leave_out = -1) const;

  std::int64_t dim() const { return mean_.defined() ? mean_.size(0) : 0; }
  std::int64_t subspace_dims() const { return location_.defined() ? location_.size(0) : 0; }
  bool full() const { return !basis_.defined(); }
  std::int64_t n_samples() const { return n_samples_; }
  std::int64_t neighbours() const { return neighbours_; }  // 0 = no bank
  std::int64_t bank_videos() const;                        // videos in the bank
  double shrinkage() const { return shrinkage_; }
  // Share of the centred data's variance the PCA basis keeps (1 in full mode).
  double explained_variance() const { return explained_variance_; }
  const torch::Tensor& mean() const { return mean_; }              // [D] float64
  const torch::Tensor& basis() const { return basis_; }            // [D,k] float64, or undefined
  const torch::Tensor& location() const { return location_; }      // [k] mean of the projections
  const torch::Tensor& covariance() const { return covariance_; }  // [k,k] Ledoit–Wolf Σ̂

  // Binary file (format in docs/calibration.md): mean f64, basis f32, location/covariance f64,
  // then the bank (version 2): neighbours, rows, projections f32, each row's video int64.
  void save(const std::filesystem::path& file) const;  // atomic
  // DataError naming the file when it is truncated, not a statistics file or from a newer wmfc.
  static LatentStatistics load(const std::filesystem::path& file);

 private:
  void factorize();  // Cholesky of covariance_; DataError when it is not positive definite
  // Keeps the bank: projections [N,k] (centred), the k of the kNN distance, each video's rows.
  void keep_bank(const torch::Tensor& projections, std::int64_t neighbours,
                 const std::vector<std::int64_t>& video_rows);
  torch::Tensor project(const torch::Tensor& z) const;  // [B,D] → centred [B,k]
  torch::Tensor as_rows(const torch::Tensor& z) const;  // [B,D] float64, checks D

  torch::Tensor mean_;
  torch::Tensor basis_;
  torch::Tensor location_;
  torch::Tensor covariance_;
  torch::Tensor cholesky_;    // lower factor of covariance_
  torch::Tensor bank_;        // [N,k] float64 (float32-rounded) projections, or undefined
  torch::Tensor bank_video_;  // [N] int64: the video of each bank row
  torch::Tensor bank_norms_;  // [1,N] float64: ‖b‖² of each bank row
  std::int64_t neighbours_ = 0;
  std::int64_t n_samples_ = 0;
  double shrinkage_ = 0.0;
  double explained_variance_ = 1.0;
};

// latent_std per frame pair (DESIGN §4): for pair t (frames t, t+1) the population standard
// deviation (divide by the window length) of each latent dim over the causal window of frames
// max(0, t+2−w) … t+1, averaged over dims. Early pairs use the frames available (at least 2).
// latents [T,...] with T >= 2 → T−1 values.
std::vector<double> latent_std_scores(const torch::Tensor& latents, std::int64_t window);

}  // namespace wmfc
