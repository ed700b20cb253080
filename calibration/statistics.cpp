#include "calibration/statistics.h"

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "core/artifacts.h"
#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

constexpr char kStatsMagic[8] = {'W', 'M', 'F', 'C', 'S', 'T', 'A', 'T'};
constexpr std::uint32_t kStatsFormatVersion = 2;  // 2: the kNN bank
constexpr std::uint32_t kByteOrderMark = 0x01020304;
constexpr int kPowerIterations = 4;
constexpr std::int64_t kOversampling = 10;

torch::TensorOptions f64() {
  return torch::TensorOptions().dtype(torch::kFloat64);
}

torch::Tensor check_samples(const torch::Tensor& samples, const char* what) {
  if (!samples.defined() || samples.dim() != 2) {
    throw DataError(std::string(what) + ": expected samples [N,D], got " +
                    (samples.defined() ? std::to_string(samples.dim()) + "-d tensor" : "none"));
  }
  if (samples.size(0) < 2) {
    throw DataError(std::string(what) + ": needs at least 2 samples, got " +
                    std::to_string(samples.size(0)));
  }
  torch::Tensor x = samples.to(torch::kCPU, torch::kFloat64).contiguous();
  if (!torch::isfinite(x).all().item<bool>()) {
    throw DataError(std::string(what) + ": samples contain NaN or Inf");
  }
  return x;
}

// Makes each column's largest-magnitude entry positive, so the basis does not depend on the
// sign conventions of the SVD routine (sklearn's svd_flip does the same on the rows of Vᵀ).
torch::Tensor fix_signs(const torch::Tensor& basis) {
  const torch::Tensor idx = basis.abs().argmax(0);
  const torch::Tensor pivots = basis.gather(0, idx.unsqueeze(0));
  return basis * torch::where(pivots < 0, -1.0, 1.0);
}

// Top-k principal directions of the centred data [N,D] → [D,k], and k (lowered when the data
// has fewer non-zero components).
torch::Tensor top_components(const torch::Tensor& centred, std::int64_t k, PcaSolver solver,
                             std::uint64_t seed) {
  const std::int64_t n = centred.size(0), d = centred.size(1);
  const bool exact = solver == PcaSolver::kExact ||
                     (solver == PcaSolver::kAuto && std::min(n, d) <= kExactPcaLimit);
  torch::Tensor basis;
  if (exact) {
    // Eigen-decomposition of the smaller of XᵀX [D,D] and XXᵀ [N,N]: the same directions as the
    // SVD of X, several times faster than LAPACK's gesdd on the wide matrices latents give.
    if (d <= n) {
      const auto [values, vectors] = torch::linalg::eigh(centred.t().matmul(centred), "L");
      basis = vectors.flip({1}).slice(1, 0, k);
    } else {
      const auto [values, vectors] = torch::linalg::eigh(centred.matmul(centred.t()), "L");
      const torch::Tensor top = values.flip({0}).slice(0, 0, k);
      const double floor = 1e-12 * std::max(1.0, top[0].item<double>());
      const std::int64_t usable = (top > floor).sum().item<std::int64_t>();
      if (usable < k) {
        spdlog::warn("latent statistics: only {} of {} principal components are non-zero", usable,
                     k);
      }
      // v_i = Xᵀ u_i / σ_i with σ_i² the eigenvalue of XXᵀ.
      basis = centred.t().matmul(vectors.flip({1}).slice(1, 0, usable)) /
              top.slice(0, 0, usable).sqrt();
    }
  } else {
    // Randomized range finder with power iterations (Halko et al. 2011, Alg. 4.4).
    const std::int64_t p = std::min(k + kOversampling, std::min(n, d));
    auto generator = at::detail::createCPUGenerator(seed);
    torch::Tensor q = torch::randn({d, p}, generator, f64());
    q = std::get<0>(torch::linalg::qr(centred.matmul(q), "reduced"));
    for (int i = 0; i < kPowerIterations; ++i) {
      q = std::get<0>(torch::linalg::qr(centred.t().matmul(q), "reduced"));
      q = std::get<0>(torch::linalg::qr(centred.matmul(q), "reduced"));
    }
    const torch::Tensor b = q.t().matmul(centred);  // [p,D]
    const torch::Tensor vh =
        std::get<2>(torch::linalg::svd(b, /*full_matrices=*/false, c10::nullopt));
    basis = vh.slice(0, 0, k).t();
  }
  return fix_signs(basis.contiguous());
}

template <typename T>
void write_pod(std::ofstream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
void write_tensor(std::ofstream& out, const torch::Tensor& t) {
  const torch::Tensor c = t.to(c10::CppTypeToScalarType<T>::value).contiguous();
  out.write(reinterpret_cast<const char*>(c.data_ptr<T>()),
            static_cast<std::streamsize>(c.numel() * sizeof(T)));
}

class StatsReader {
 public:
  explicit StatsReader(const fs::path& file) : file_(file), in_(file, std::ios::binary) {
    if (!in_) throw DataError(file.string() + ": cannot open statistics file");
  }
  template <typename T>
  T pod() {
    T value{};
    in_.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (!in_) truncated();
    return value;
  }
  template <typename T>
  torch::Tensor tensor(std::vector<std::int64_t> shape) {
    torch::Tensor t =
        torch::empty(shape, torch::TensorOptions().dtype(c10::CppTypeToScalarType<T>::value));
    in_.read(reinterpret_cast<char*>(t.data_ptr<T>()),
             static_cast<std::streamsize>(t.numel() * sizeof(T)));
    if (!in_) truncated();
    return t.to(torch::kFloat64);
  }
  void expect_end() {
    if (in_.peek() != std::char_traits<char>::eof()) {
      throw DataError(file_.string() + ": trailing bytes after the statistics");
    }
  }

 private:
  [[noreturn]] void truncated() {
    throw DataError(file_.string() + ": statistics file is truncated");
  }
  fs::path file_;
  std::ifstream in_;
};

}  // namespace

LedoitWolfFit ledoit_wolf(const torch::Tensor& samples) {
  const torch::Tensor x = check_samples(samples, "ledoit_wolf");
  const std::int64_t n = x.size(0), p = x.size(1);
  const double nd = static_cast<double>(n), pd = static_cast<double>(p);
  LedoitWolfFit fit;
  fit.location = x.mean(0);
  const torch::Tensor xc = x - fit.location;
  const torch::Tensor emp = xc.t().matmul(xc) / nd;
  if (p == 1) {  // sklearn: one feature, the result is the same whatever the shrinkage
    fit.covariance = emp;
    fit.shrinkage = 0.0;
    return fit;
  }
  // sklearn.covariance.ledoit_wolf_shrinkage, without its blocking (the sums are the same).
  const torch::Tensor x2 = xc.square();
  const double trace = (x2.sum() / nd).item<double>();
  const double mu = trace / pd;
  const double beta_sum = x2.sum(1).square().sum().item<double>();  // Σ_ij (X2ᵀX2)_ij
  const double delta_sum = emp.square().sum().item<double>();       // Σ_ij (XᵀX)²_ij / n²
  double beta = 1.0 / (pd * nd) * (beta_sum / nd - delta_sum);
  const double delta = (delta_sum - 2.0 * mu * trace + pd * mu * mu) / pd;
  beta = std::min(beta, delta);
  fit.shrinkage = beta == 0.0 ? 0.0 : beta / delta;
  fit.covariance = (1.0 - fit.shrinkage) * emp + fit.shrinkage * mu * torch::eye(p, f64());
  return fit;
}

LatentStatistics LatentStatistics::fit(const torch::Tensor& samples,
                                       const LatentStatsOptions& options,
                                       const std::vector<std::int64_t>& video_rows) {
  const torch::Tensor x = check_samples(samples, "latent statistics");
  const std::int64_t n = x.size(0), d = x.size(1);
  LatentStatistics stats;
  stats.n_samples_ = n;
  stats.mean_ = x.mean(0);
  const torch::Tensor centred = x - stats.mean_;
  torch::Tensor projected = centred;
  std::int64_t k = options.pca_dims;
  if (k < 0) throw ConfigError("pca_dims must be >= 0 (0 = full), got " + std::to_string(k));
  if (k == 0 || k >= d) {
    if (d > kMaxFullDims) {
      throw ConfigError("pca_dims: full space keeps a D x D covariance; D = " + std::to_string(d) +
                        " exceeds " + std::to_string(kMaxFullDims) + ", set pca_dims to at most " +
                        std::to_string(std::min(d, n - 1)));
    }
  } else {
    if (k > n - 1) {
      spdlog::warn(
          "latent statistics: pca_dims {} exceeds the rank of {} centred samples; using {}", k, n,
          n - 1);
      k = n - 1;
    }
    // Round to float32 now: the file stores the basis in float32 (size), and eval must score
    // with exactly the statistics calibration used.
    stats.basis_ = top_components(centred, k, options.solver, options.seed)
                       .to(torch::kFloat32)
                       .to(torch::kFloat64);
    projected = centred.matmul(stats.basis_);
    const double total = centred.square().sum().item<double>();
    stats.explained_variance_ = total > 0 ? projected.square().sum().item<double>() / total : 1.0;
  }
  const LedoitWolfFit lw = ledoit_wolf(projected);
  stats.location_ = lw.location;
  stats.covariance_ = lw.covariance;
  stats.shrinkage_ = lw.shrinkage;
  stats.factorize();
  if (options.neighbours > 0)
    stats.keep_bank(projected - lw.location, options.neighbours, video_rows);
  return stats;
}

void LatentStatistics::keep_bank(const torch::Tensor& projections, std::int64_t neighbours,
                                 const std::vector<std::int64_t>& video_rows) {
  const std::int64_t n = projections.size(0);
  std::vector<std::int64_t> rows = video_rows.empty() ? std::vector<std::int64_t>{n} : video_rows;
  std::int64_t total = 0;
  std::vector<std::int64_t> video_of_row;
  video_of_row.reserve(static_cast<std::size_t>(n));
  for (std::size_t v = 0; v < rows.size(); ++v) {
    if (rows[v] < 0) throw RuntimeError("latent statistics: a video of negative row count");
    total += rows[v];
    video_of_row.insert(video_of_row.end(), static_cast<std::size_t>(rows[v]),
                        static_cast<std::int64_t>(v));
  }
  if (total != n) {
    throw RuntimeError(fmt::format(
        "latent statistics: the videos' rows add up to {}, not the {} samples", total, n));
  }
  if (neighbours > n) {
    throw DataError(fmt::format(
        "kNN distance: {} neighbours asked, but the statistics split gives {} latents; set "
        "calibration.knn_neighbours to at most {}",
        neighbours, n, n));
  }
  neighbours_ = neighbours;
  // Rounded to float32 as the file stores it, so eval scores with the bank calibration used.
  bank_ = projections.to(torch::kFloat32).to(torch::kFloat64).contiguous();
  bank_video_ = torch::tensor(video_of_row, torch::TensorOptions().dtype(torch::kInt64));
  bank_norms_ = bank_.square().sum(1).unsqueeze(0);
}

std::int64_t LatentStatistics::bank_videos() const {
  return bank_video_.defined() && bank_video_.numel() > 0
             ? bank_video_.max().item<std::int64_t>() + 1
             : 0;
}

void LatentStatistics::factorize() {
  auto [factor, info] = torch::linalg_cholesky_ex(covariance_, /*upper=*/false,
                                                  /*check_errors=*/false);
  if (info.item<int>() != 0) {
    throw DataError(fmt::format(
        "latent statistics: the shrunk covariance ({} dims, {} samples, shrinkage {}) is not "
        "positive definite: are the samples all identical?",
        covariance_.size(0), n_samples_, shrinkage_));
  }
  cholesky_ = factor;
}

torch::Tensor LatentStatistics::as_rows(const torch::Tensor& z) const {
  if (!mean_.defined()) throw RuntimeError("latent statistics used before fit/load");
  torch::Tensor rows = z.dim() == 1 ? z.unsqueeze(0) : z.reshape({z.size(0), -1});
  if (rows.size(1) != dim()) {
    throw DataError("latent statistics: expected latents of " + std::to_string(dim()) +
                    " dims, got " + std::to_string(rows.size(1)));
  }
  return rows.to(torch::kCPU, torch::kFloat64);
}

torch::Tensor LatentStatistics::project(const torch::Tensor& z) const {
  torch::Tensor y = as_rows(z) - mean_;
  if (basis_.defined()) y = y.matmul(basis_);
  return y - location_;
}

torch::Tensor LatentStatistics::mahalanobis(const torch::Tensor& z) const {
  const torch::Tensor y = project(z);  // [B,k]
  // (y)ᵀ Σ̂⁻¹ y = ‖L⁻¹ y‖² with Σ̂ = L Lᵀ: one triangular solve, no inverse.
  const torch::Tensor w = torch::linalg::solve_triangular(cholesky_, y.t(), /*upper=*/false,
                                                          /*left=*/true, /*unitriangular=*/false);
  return w.square().sum(0);
}

torch::Tensor LatentStatistics::pca_residual(const torch::Tensor& z) const {
  if (!mean_.defined()) throw RuntimeError("latent statistics used before fit/load");
  if (full()) {
    throw DataError(
        "latent statistics: pca_residual needs a PCA subspace, but these statistics "
        "span all " +
        std::to_string(dim()) + " dims; set calibration.pca_dims below " + std::to_string(dim()));
  }
  // The residual itself, not ‖c‖² − ‖Vᵀc‖²: the float32-rounded basis is orthonormal only to
  // ~1e-7, and the difference of two large norms would lose the small residuals.
  const torch::Tensor centred = as_rows(z) - mean_;
  const torch::Tensor residual = centred - centred.matmul(basis_).matmul(basis_.t());
  return residual.square().sum(1);
}

torch::Tensor LatentStatistics::l2_to_mean(const torch::Tensor& z) const {
  return (as_rows(z) - mean_).norm(2, at::IntArrayRef{1});
}

torch::Tensor LatentStatistics::cosine_to_mean(const torch::Tensor& z) const {
  const torch::Tensor rows = as_rows(z);
  const torch::Tensor dot = rows.matmul(mean_);
  const torch::Tensor norms = rows.norm(2, at::IntArrayRef{1}) * mean_.norm();
  return 1.0 - dot / torch::clamp_min(norms, 1e-8);
}

torch::Tensor LatentStatistics::knn_distance(const torch::Tensor& z, std::int64_t leave_out) const {
  if (!bank_.defined()) {
    throw RuntimeError("latent statistics: the kNN distance needs statistics fitted with a bank");
  }
  const torch::Tensor y = project(z);  // [B,k]
  // ‖y − b‖² = ‖y‖² − 2 y·b + ‖b‖², in float64: for the distances between distinct frames the
  // cancellation costs far less than the float32 rounding of the bank.
  torch::Tensor d2 = (y.square().sum(1, /*keepdim=*/true) - 2.0 * y.matmul(bank_.t()) + bank_norms_)
                         .clamp_min(0.0);
  if (leave_out >= 0) {
    const torch::Tensor own = bank_video_ == leave_out;
    const std::int64_t left = bank_.size(0) - own.sum().item<std::int64_t>();
    if (left < neighbours_) {
      throw DataError(fmt::format(
          "kNN distance: video {} of the statistics split, scored with its own latents left out "
          "of the bank, leaves {} latents of other videos, fewer than the {} neighbours asked; "
          "set calibration.knn_neighbours to at most {} or give the statistics split more videos",
          leave_out, left, neighbours_, left));
    }
    d2 = d2.masked_fill(own.unsqueeze(0), std::numeric_limits<double>::infinity());
  }
  const torch::Tensor nearest =
      std::get<0>(torch::topk(d2, neighbours_, /*dim=*/1, /*largest=*/false, /*sorted=*/true));
  return nearest.select(1, neighbours_ - 1).sqrt();
}

void LatentStatistics::save(const fs::path& file) const {
  if (!mean_.defined()) throw RuntimeError("latent statistics: nothing to save");
  atomic_write_with(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(kStatsMagic, sizeof(kStatsMagic));
    write_pod(out, kStatsFormatVersion);
    write_pod(out, kByteOrderMark);
    write_pod(out, static_cast<std::uint32_t>(full() ? 1 : 0));
    write_pod(out, static_cast<std::int64_t>(dim()));
    write_pod(out, static_cast<std::int64_t>(subspace_dims()));
    write_pod(out, n_samples_);
    write_pod(out, shrinkage_);
    write_pod(out, explained_variance_);
    write_tensor<double>(out, mean_);
    if (!full()) write_tensor<float>(out, basis_);
    write_tensor<double>(out, location_);
    write_tensor<double>(out, covariance_);
    write_pod(out, neighbours_);
    write_pod(out, static_cast<std::int64_t>(bank_.defined() ? bank_.size(0) : 0));
    if (bank_.defined()) {
      write_tensor<float>(out, bank_);
      write_tensor<std::int64_t>(out, bank_video_);
    }
    out.flush();
    if (!out) throw RuntimeError(file.string() + ": cannot write: " + std::strerror(errno));
  });
}

LatentStatistics LatentStatistics::load(const fs::path& file) {
  StatsReader in(file);
  char magic[sizeof(kStatsMagic)];
  for (char& c : magic)
    c = in.pod<char>();
  if (std::memcmp(magic, kStatsMagic, sizeof(kStatsMagic)) != 0) {
    throw DataError(file.string() + ": not a wmfc statistics file");
  }
  const auto version = in.pod<std::uint32_t>();
  check_format_version(file, "statistics", static_cast<int>(version),
                       static_cast<int>(kStatsFormatVersion));
  if (in.pod<std::uint32_t>() != kByteOrderMark) {
    throw DataError(file.string() + ": statistics written on a machine of other byte order");
  }
  const bool full = in.pod<std::uint32_t>() == 1;
  const auto d = in.pod<std::int64_t>();
  const auto k = in.pod<std::int64_t>();
  if (d < 1 || k < 1 || k > d || (full && k != d) || d > (std::int64_t{1} << 24)) {
    throw DataError(file.string() + ": invalid statistics dims D=" + std::to_string(d) +
                    ", k=" + std::to_string(k));
  }
  LatentStatistics stats;
  stats.n_samples_ = in.pod<std::int64_t>();
  stats.shrinkage_ = in.pod<double>();
  stats.explained_variance_ = in.pod<double>();
  stats.mean_ = in.tensor<double>({d});
  if (!full) stats.basis_ = in.tensor<float>({d, k});
  stats.location_ = in.tensor<double>({k});
  stats.covariance_ = in.tensor<double>({k, k});
  if (version >= 2) {  // version 1 files have no bank
    stats.neighbours_ = in.pod<std::int64_t>();
    const auto rows = in.pod<std::int64_t>();
    if (rows < 0 || rows > (std::int64_t{1} << 28) || stats.neighbours_ < 0 ||
        stats.neighbours_ > rows || (rows > 0) != (stats.neighbours_ > 0)) {
      throw DataError(fmt::format("{}: invalid kNN bank: {} neighbours of {} rows", file.string(),
                                  stats.neighbours_, rows));
    }
    if (rows > 0) {
      stats.bank_ = in.tensor<float>({rows, k});
      stats.bank_video_ = in.tensor<std::int64_t>({rows}).to(torch::kInt64);
      stats.bank_norms_ = stats.bank_.square().sum(1).unsqueeze(0);
      if (stats.bank_video_.min().item<std::int64_t>() < 0) {
        throw DataError(file.string() + ": invalid kNN bank: a negative video index");
      }
    }
  }
  in.expect_end();
  stats.factorize();
  return stats;
}

std::vector<double> latent_std_scores(const torch::Tensor& latents, std::int64_t window) {
  if (window < 2) {
    throw ConfigError("latent_std window must be >= 2 frames, got " + std::to_string(window));
  }
  if (!latents.defined() || latents.dim() < 1 || latents.size(0) < 2) {
    throw DataError("latent_std: needs latents [T,...] with T >= 2");
  }
  const torch::Tensor z =
      latents.reshape({latents.size(0), -1}).to(torch::kCPU, torch::kFloat64).contiguous();
  const std::int64_t pairs = z.size(0) - 1;
  const std::int64_t dims = z.size(1);
  const double* values = z.data_ptr<double>();
  // A direct loop (two passes over at most `window` values per dim): one small LibTorch
  // reduction per pair cost more than the scoring of the pair itself.
  std::vector<double> out(static_cast<std::size_t>(pairs));
  for (std::int64_t t = 0; t < pairs; ++t) {
    const std::int64_t last = t + 1;
    const std::int64_t first = std::max<std::int64_t>(0, last + 1 - window);
    const auto n = static_cast<double>(last - first + 1);
    double total = 0.0;
    for (std::int64_t d = 0; d < dims; ++d) {
      double mean = 0.0;
      for (std::int64_t f = first; f <= last; ++f)
        mean += values[f * dims + d];
      mean /= n;
      double squares = 0.0;
      for (std::int64_t f = first; f <= last; ++f) {
        const double e = values[f * dims + d] - mean;
        squares += e * e;
      }
      total += std::sqrt(squares / n);
    }
    out[static_cast<std::size_t>(t)] = total / static_cast<double>(dims);
  }
  return out;
}

torch::Tensor last_rows(const torch::Tensor& samples, std::int64_t count) {
  const std::int64_t rows = samples.size(0);
  if (count <= 0 || count >= rows) return samples;
  return samples.slice(0, rows - count);
}

}  // namespace wmfc
