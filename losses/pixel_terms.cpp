#include "losses/pixel_terms.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.h"
#include "losses/shape_text.h"

namespace wmfc {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

void check_inputs(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                  const std::vector<ImageRegion>& regions, std::int64_t window) {
  if (targets.empty()) throw RuntimeError("ssim: no target image given");
  for (const torch::Tensor& y : targets) {
    if (!pred.defined() || !y.defined() || pred.dim() != 4 || pred.sizes() != y.sizes()) {
      throw RuntimeError("ssim: expected images [B,C,H,W] of the same shape, got " +
                         shape_text(pred) + " and " + shape_text(y));
    }
    if (pred.scalar_type() != y.scalar_type() ||
        (pred.scalar_type() != torch::kFloat32 && pred.scalar_type() != torch::kFloat64)) {
      throw RuntimeError(std::string("ssim: expected float or double images of one type, got ") +
                         c10::toString(pred.scalar_type()) + " and " +
                         c10::toString(y.scalar_type()));
    }
    if (pred.device() != y.device())
      throw RuntimeError("ssim: the images are on different devices");
  }
  const std::int64_t h = pred.size(2);
  const std::int64_t w = pred.size(3);
  if (regions.empty()) throw RuntimeError("ssim: no region given");
  for (const ImageRegion& r : regions) {
    if (r.top < 0 || r.left < 0 || r.height < 1 || r.width < 1 || r.top + r.height > h ||
        r.left + r.width > w) {
      throw RuntimeError("ssim: region (top " + std::to_string(r.top) + ", left " +
                         std::to_string(r.left) + ", " + std::to_string(r.width) + "x" +
                         std::to_string(r.height) + ") is not inside the " + std::to_string(w) +
                         "x" + std::to_string(h) + " image");
    }
    if (r.height < window || r.width < window) {
      throw DataError("ssim: an image region of " + std::to_string(r.width) + "x" +
                      std::to_string(r.height) + " pixels is smaller than the " +
                      std::to_string(window) + "x" + std::to_string(window) + " window");
    }
  }
}

// Regions as [top, left, height, width] quadruples, for the autograd context.
std::vector<std::int64_t> flatten(const std::vector<ImageRegion>& regions) {
  std::vector<std::int64_t> flat;
  for (const ImageRegion& r : regions)
    flat.insert(flat.end(), {r.top, r.left, r.height, r.width});
  return flat;
}

std::vector<ImageRegion> unflatten(const std::vector<std::int64_t>& flat) {
  std::vector<ImageRegion> out;
  for (std::size_t i = 0; i + 3 < flat.size(); i += 4) {
    out.push_back({flat[i], flat[i + 1], flat[i + 2], flat[i + 3]});
  }
  return out;
}

// Map position (i, j) averages image rows [i, i + window) and columns [j, j + window); it
// belongs to a region when that window lies inside the region.
struct MapWindow {
  std::int64_t row0, row1, col0, col1;  // half-open, in map coordinates
  double count() const { return static_cast<double>((row1 - row0) * (col1 - col0)); }
};

MapWindow map_window(const ImageRegion& r, std::int64_t window) {
  return {r.top, r.top + r.height - window + 1, r.left, r.left + r.width - window + 1};
}

// ---- vector loops ----------------------------------------------------------------------------
// Row-wise loops over contiguous memory with restrict-qualified arguments so that they vectorise.
// They are inlined into the per-plane kernels below, which are compiled for AVX-512, AVX2 and the
// baseline (the loader picks the best the CPU has).

#define WMFC_INLINE inline __attribute__((always_inline))
#define WMFC_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))

// Valid 1-D correlation of one row: out[j] = Σ_k taps[k]·in[j + k], j < n. With the tap count
// known at compile time (the 11-tap default) each output is summed in a register and stored once.
template <typename T, int kTaps>
WMFC_INLINE void row_filter_fixed(const T* __restrict__ in, T* __restrict__ out, std::int64_t n,
                                  const T* __restrict__ taps) {
  T w[kTaps];
  for (int k = 0; k < kTaps; ++k)
    w[k] = taps[k];
  for (std::int64_t j = 0; j < n; ++j) {
    T acc = w[0] * in[j];
    for (int k = 1; k < kTaps; ++k)
      acc += w[k] * in[j + k];
    out[j] = acc;
  }
}

template <typename T>
WMFC_INLINE void row_filter(const T* __restrict__ in, T* __restrict__ out, std::int64_t n,
                            const T* __restrict__ taps, std::int64_t n_taps) {
  if (n_taps == 11) return row_filter_fixed<T, 11>(in, out, n, taps);
  const T w0 = taps[0];
  for (std::int64_t j = 0; j < n; ++j)
    out[j] = w0 * in[j];
  for (std::int64_t k = 1; k < n_taps; ++k) {
    const T wk = taps[k];
    const T* __restrict__ src = in + k;
    for (std::int64_t j = 0; j < n; ++j)
      out[j] += wk * src[j];
  }
}

// One row of the valid correlation down the columns of a ring of n_taps rows of length n:
// out[j] = Σ_k taps[k]·ring[(first + k) mod n_taps][j].
template <typename T, int kTaps>
WMFC_INLINE void ring_column_filter_fixed(const T* ring, std::int64_t first, T* __restrict__ out,
                                          std::int64_t n, const T* __restrict__ taps) {
  const T* src[kTaps];
  T w[kTaps];
  for (int k = 0; k < kTaps; ++k) {
    src[k] = ring + ((first + k) % kTaps) * n;
    w[k] = taps[k];
  }
  for (std::int64_t j = 0; j < n; ++j) {
    T acc = w[0] * src[0][j];
    for (int k = 1; k < kTaps; ++k)
      acc += w[k] * src[k][j];
    out[j] = acc;
  }
}

template <typename T>
WMFC_INLINE void ring_column_filter(const T* ring, std::int64_t first, T* __restrict__ out,
                                    std::int64_t n, const T* __restrict__ taps,
                                    std::int64_t n_taps) {
  if (n_taps == 11) return ring_column_filter_fixed<T, 11>(ring, first, out, n, taps);
  const T* __restrict__ src0 = ring + first * n;
  const T w0 = taps[0];
  for (std::int64_t j = 0; j < n; ++j)
    out[j] = w0 * src0[j];
  for (std::int64_t k = 1; k < n_taps; ++k) {
    const T wk = taps[k];
    const T* __restrict__ src = ring + ((first + k) % n_taps) * n;
    for (std::int64_t j = 0; j < n; ++j)
      out[j] += wk * src[j];
  }
}

template <typename T>
WMFC_INLINE void add_to(T* __restrict__ acc, const T* __restrict__ v, std::int64_t n) {
  for (std::int64_t j = 0; j < n; ++j)
    acc[j] += v[j];
}

// Sources of the prediction: x′ = scale·x + offset and x′².
template <typename T>
WMFC_INLINE void prediction_sources(const T* __restrict__ x, T* __restrict__ mu, T* __restrict__ sq,
                                    std::int64_t n, T scale, T offset) {
  for (std::int64_t j = 0; j < n; ++j) {
    const T v = scale * x[j] + offset;
    mu[j] = v;
    sq[j] = v * v;
  }
}

// Sources of a target: y′, y′², x′·y′, and the squared error (x′ − y′)².
template <typename T>
WMFC_INLINE void target_sources(const T* __restrict__ y, const T* __restrict__ xm,
                                T* __restrict__ mu, T* __restrict__ sq, T* __restrict__ cross,
                                T* __restrict__ err, std::int64_t n, T scale, T offset) {
  for (std::int64_t j = 0; j < n; ++j) {
    const T v = scale * y[j] + offset;
    mu[j] = v;
    sq[j] = v * v;
    cross[j] = xm[j] * v;
    err[j] = (xm[j] - v) * (xm[j] - v);
  }
}

// Wang et al. 2004, eq. 13, with population (co)variances: S = A1·A2 / (B1·B2).
template <typename T>
WMFC_INLINE void ssim_values(const T* __restrict__ mu_x, const T* __restrict__ e_xx,
                             const T* __restrict__ mu_y, const T* __restrict__ e_yy,
                             const T* __restrict__ e_xy, T* __restrict__ s, std::int64_t n, T c1,
                             T c2) {
  for (std::int64_t j = 0; j < n; ++j) {
    const T mx = mu_x[j], my = mu_y[j];
    const T a1 = 2 * mx * my + c1;
    const T a2 = 2 * (e_xy[j] - mx * my) + c2;
    const T b1 = mx * mx + my * my + c1;
    const T b2 = (e_xx[j] - mx * mx) + (e_yy[j] - my * my) + c2;
    s[j] = (a1 * a2) / (b1 * b2);
  }
}

// S and its partial derivatives. With D = B1·B2: ∂S/∂μx = 2(μy(A2 − A1) − μx(B2 − B1)S)/D,
// ∂S/∂E[xy] = 2A1/D, ∂S/∂E[x²] = −S·B1/D (d ln S = dA1/A1 + dA2/A2 − dB1/B1 − dB2/B2).
template <typename T>
WMFC_INLINE void ssim_values_and_derivatives(const T* __restrict__ mu_x, const T* __restrict__ e_xx,
                                             const T* __restrict__ mu_y, const T* __restrict__ e_yy,
                                             const T* __restrict__ e_xy, T* __restrict__ s,
                                             T* __restrict__ d_mu, T* __restrict__ d_xy,
                                             T* __restrict__ d_xx, std::int64_t n, T c1, T c2) {
  for (std::int64_t j = 0; j < n; ++j) {
    const T mx = mu_x[j], my = mu_y[j];
    const T a1 = 2 * mx * my + c1;
    const T a2 = 2 * (e_xy[j] - mx * my) + c2;
    const T b1 = mx * mx + my * my + c1;
    const T b2 = (e_xx[j] - mx * mx) + (e_yy[j] - my * my) + c2;
    const T inv_d = T(1) / (b1 * b2);
    const T v = a1 * a2 * inv_d;
    s[j] = v;
    d_mu[j] = 2 * (my * (a2 - a1) - mx * (b2 - b1) * v) * inv_d;
    d_xy[j] = 2 * a1 * inv_d;
    d_xx[j] = -v * b1 * inv_d;
  }
}

// z_mu += g·∂S/∂μx, z_sq += g·∂S/∂E[x²], z_xy = g·∂S/∂E[xy].
template <typename T>
WMFC_INLINE void weigh_derivatives(const T* __restrict__ g, const T* __restrict__ d_mu,
                                   const T* __restrict__ d_xx, const T* __restrict__ d_xy,
                                   T* __restrict__ z_mu, T* __restrict__ z_sq, T* __restrict__ z_xy,
                                   std::int64_t n) {
  for (std::int64_t j = 0; j < n; ++j) {
    z_mu[j] += g[j] * d_mu[j];
    z_sq[j] += g[j] * d_xx[j];
    z_xy[j] = g[j] * d_xy[j];
  }
}

// out = f_mu + 2x′·f_sq.
template <typename T>
WMFC_INLINE void gradient_start(const T* __restrict__ x, const T* __restrict__ f_mu,
                                const T* __restrict__ f_sq, T* __restrict__ out, std::int64_t n,
                                T scale, T offset) {
  for (std::int64_t j = 0; j < n; ++j)
    out[j] = f_mu[j] + 2 * (scale * x[j] + offset) * f_sq[j];
}

// out += y′·f_xy.
template <typename T>
WMFC_INLINE void gradient_add_cross(const T* __restrict__ y, const T* __restrict__ f_xy,
                                    T* __restrict__ out, std::int64_t n, T scale, T offset) {
  for (std::int64_t j = 0; j < n; ++j)
    out[j] += (scale * y[j] + offset) * f_xy[j];
}

// out += m·(x − y)   (the MSE term; m carries 2·scale/N·dL/dMSE).
template <typename T>
WMFC_INLINE void gradient_add_error(const T* __restrict__ x, const T* __restrict__ y,
                                    T* __restrict__ out, std::int64_t n, T m) {
  for (std::int64_t j = 0; j < n; ++j)
    out[j] += m * (x[j] - y[j]);
}

template <typename T>
WMFC_INLINE void scale_row(T* __restrict__ out, std::int64_t n, T scale) {
  for (std::int64_t j = 0; j < n; ++j)
    out[j] *= scale;
}

// ---- the fused kernel ------------------------------------------------------------------------

template <typename T>
struct Kernel {
  std::int64_t height, width, n_taps, n_targets;
  std::vector<T> taps;
  std::vector<ImageRegion> regions;
  std::vector<MapWindow> windows;
  T scale, offset;
  double c1, c2;

  std::int64_t map_height() const { return height - n_taps + 1; }
  std::int64_t map_width() const { return width - n_taps + 1; }
  std::int64_t n_regions() const { return static_cast<std::int64_t>(regions.size()); }

  // Filtered moments of one plane: sources μx, E[x²], then per target μy, E[y²], E[xy].
  // Adds, per target k and region r, the SSIM-map sum and the squared-error sum; where `d_mu`
  // is given, also writes ∂S/∂μx, ∂S/∂E[xy] and ∂S/∂E[x²] at each valid position.
  // Streams down the image: each row is filtered along x into a ring of the last n_taps rows,
  // from which one row of moments is filtered along y, so the working set stays in cache.
  // Region sums accumulate column-wise and are reduced once per plane.
  WMFC_INLINE void forward(const T* x, const std::vector<const T*>& ys, double* ssim_sums,
                           double* sq_sums, const std::vector<T*>& d_mu,
                           const std::vector<T*>& d_xy, const std::vector<T*>& d_xx,
                           std::vector<T>& scratch) const {
    const std::int64_t h = height, w = width, mw = map_width();
    const std::int64_t n_src = 2 + 3 * n_targets;
    const std::int64_t n_r = n_regions();
    const std::int64_t n_acc = n_targets * n_r;
    scratch.resize(static_cast<std::size_t>(n_src * (w + n_taps * mw + mw) + w + 2 * n_acc * w));
    T* rows = scratch.data();                // n_src rows of w: the sources of one image row
    T* ring = rows + n_src * w;              // n_src × n_taps rows of mw: filtered along x
    T* moment = ring + n_src * n_taps * mw;  // n_src rows of mw: one row of moments
    T* line = moment + n_src * mw;           // one row: squared errors, then SSIM values
    T* sq_acc = line + w;                    // n_acc rows of w: column sums of squared errors
    T* ssim_acc = sq_acc + n_acc * w;        // n_acc rows of w: column sums of the SSIM map
    std::fill(sq_acc, sq_acc + 2 * n_acc * w, T(0));
    const T k1 = static_cast<T>(c1), k2 = static_cast<T>(c2);
    for (std::int64_t i = 0; i < h; ++i) {
      prediction_sources(x + i * w, rows, rows + w, w, scale, offset);
      for (std::int64_t k = 0; k < n_targets; ++k) {
        T* src = rows + (2 + 3 * k) * w;
        target_sources(ys[static_cast<std::size_t>(k)] + i * w, rows, src, src + w, src + 2 * w,
                       line, w, scale, offset);
        for (std::int64_t r = 0; r < n_r; ++r) {
          const ImageRegion& reg = regions[static_cast<std::size_t>(r)];
          if (i < reg.top || i >= reg.top + reg.height) continue;
          add_to(sq_acc + (k * n_r + r) * w + reg.left, line + reg.left, reg.width);
        }
      }
      for (std::int64_t s = 0; s < n_src; ++s) {
        row_filter(rows + s * w, ring + (s * n_taps + i % n_taps) * mw, mw, taps.data(), n_taps);
      }
      if (i < n_taps - 1) continue;
      const std::int64_t o = i - (n_taps - 1);  // the map row now complete
      for (std::int64_t s = 0; s < n_src; ++s) {
        ring_column_filter(ring + s * n_taps * mw, o % n_taps, moment + s * mw, mw, taps.data(),
                           n_taps);
      }
      for (std::int64_t k = 0; k < n_targets; ++k) {
        const T* mu_y = moment + (2 + 3 * k) * mw;
        if (d_mu.empty()) {
          ssim_values(moment, moment + mw, mu_y, mu_y + mw, mu_y + 2 * mw, line, mw, k1, k2);
        } else {
          const auto kk = static_cast<std::size_t>(k);
          ssim_values_and_derivatives(moment, moment + mw, mu_y, mu_y + mw, mu_y + 2 * mw, line,
                                      d_mu[kk] + o * mw, d_xy[kk] + o * mw, d_xx[kk] + o * mw, mw,
                                      k1, k2);
        }
        for (std::int64_t r = 0; r < n_r; ++r) {
          const MapWindow& win = windows[static_cast<std::size_t>(r)];
          if (o < win.row0 || o >= win.row1) continue;
          add_to(ssim_acc + (k * n_r + r) * w + win.col0, line + win.col0, win.col1 - win.col0);
        }
      }
    }
    for (std::int64_t a = 0; a < n_acc; ++a) {
      double sq_total = 0.0, ssim_total = 0.0;
      for (std::int64_t j = 0; j < w; ++j) {
        sq_total += static_cast<double>(sq_acc[a * w + j]);
        ssim_total += static_cast<double>(ssim_acc[a * w + j]);
      }
      sq_sums[a] += sq_total;
      ssim_sums[a] += ssim_total;
    }
  }

  // dL/dx′ = Fᵀ(Σ_k g_k·∂S_k/∂μx) + Σ_k y′_k·Fᵀ(g_k·∂S_k/∂E[xy]) + 2x′·Fᵀ(Σ_k g_k·∂S_k/∂E[x²])
  //        + Σ_k 2(x′ − y′_k)·m_k, with x′ = scale·x + offset, g_k = dL/dS_k per map position and
  // m_k = dL/dMSE_k per pixel; dL/dx = scale·dL/dx′.
  // Fᵀ, the transposed (full) filter, is the same symmetric filter over the maps framed by
  // n_taps − 1 zeros. It streams like the forward pass: framed map rows are filtered along x
  // into a ring, and each image row of the gradient is filtered along y from it.
  WMFC_INLINE void backward(const T* x, const std::vector<const T*>& ys, const double* grad_ssim,
                            const double* grad_mse, const std::vector<const T*>& d_mu,
                            const std::vector<const T*>& d_xy, const std::vector<const T*>& d_xx,
                            T* grad, double channels, std::vector<T>& scratch) const {
    const std::int64_t h = height, w = width, mh = map_height(), mw = map_width();
    const std::int64_t pad = n_taps - 1;
    const std::int64_t n_r = n_regions();
    const std::int64_t n_maps = 2 + n_targets;  // Σ g·∂μ, Σ g·∂E[x²], then g_k·∂E[xy]
    scratch.resize(static_cast<std::size_t>(n_maps * (mw + 2 * pad + n_taps * w + w) + mw));
    T* framed = scratch.data();                  // n_maps rows of mw + 2·pad, zero-framed
    T* ring = framed + n_maps * (mw + 2 * pad);  // n_maps × n_taps rows of w
    T* f = ring + n_maps * n_taps * w;           // n_maps rows of w: Fᵀ of one image row
    T* weight = f + n_maps * w;                  // g_k along one map row
    std::fill(framed, framed + n_maps * (mw + 2 * pad), T(0));
    std::fill(ring, ring + n_maps * n_taps * w, T(0));
    for (std::int64_t i = 0; i < h; ++i) {
      // Framed row t = i + pad holds map row i (zeros past the map's last row).
      const std::int64_t slot = (i + pad) % n_taps;
      for (std::int64_t o = 0; o < n_maps; ++o) {
        T* z = framed + o * (mw + 2 * pad) + pad;
        if (o < 2) std::fill(z, z + mw, T(0));
      }
      if (i < mh) {
        for (std::int64_t k = 0; k < n_targets; ++k) {
          std::fill(weight, weight + mw, T(0));
          for (std::int64_t r = 0; r < n_r; ++r) {
            const MapWindow& win = windows[static_cast<std::size_t>(r)];
            if (i < win.row0 || i >= win.row1) continue;
            const T g = static_cast<T>(grad_ssim[k * n_r + r] / (channels * win.count()));
            for (std::int64_t j = win.col0; j < win.col1; ++j)
              weight[j] += g;
          }
          const auto kk = static_cast<std::size_t>(k);
          weigh_derivatives(weight, d_mu[kk] + i * mw, d_xx[kk] + i * mw, d_xy[kk] + i * mw,
                            framed + pad, framed + (mw + 2 * pad) + pad,
                            framed + (2 + k) * (mw + 2 * pad) + pad, mw);
        }
        for (std::int64_t o = 0; o < n_maps; ++o) {
          row_filter(framed + o * (mw + 2 * pad), ring + (o * n_taps + slot) * w, w, taps.data(),
                     n_taps);
        }
      } else {
        for (std::int64_t o = 0; o < n_maps; ++o) {
          T* row = ring + (o * n_taps + slot) * w;
          std::fill(row, row + w, T(0));
        }
      }
      for (std::int64_t o = 0; o < n_maps; ++o) {
        ring_column_filter(ring + o * n_taps * w, i % n_taps, f + o * w, w, taps.data(), n_taps);
      }
      T* out = grad + i * w;
      const T* xr = x + i * w;
      gradient_start(xr, f, f + w, out, w, scale, offset);
      for (std::int64_t k = 0; k < n_targets; ++k) {
        const T* yr = ys[static_cast<std::size_t>(k)] + i * w;
        gradient_add_cross(yr, f + (2 + k) * w, out, w, scale, offset);
        for (std::int64_t r = 0; r < n_r; ++r) {
          const ImageRegion& reg = regions[static_cast<std::size_t>(r)];
          if (i < reg.top || i >= reg.top + reg.height) continue;
          const T m = static_cast<T>(2 * static_cast<double>(scale) * grad_mse[k * n_r + r] /
                                     (channels * static_cast<double>(reg.height * reg.width)));
          gradient_add_error(xr + reg.left, yr + reg.left, out + reg.left, reg.width, m);
        }
      }
      scale_row(out, w, scale);
    }
  }
};

// The per-plane entry points, one clone per instruction set.
WMFC_SIMD_CLONES void forward_plane(const Kernel<float>& k, const float* x,
                                    const std::vector<const float*>& ys, double* ssim_sums,
                                    double* sq_sums, const std::vector<float*>& d_mu,
                                    const std::vector<float*>& d_xy,
                                    const std::vector<float*>& d_xx, std::vector<float>& scratch) {
  k.forward(x, ys, ssim_sums, sq_sums, d_mu, d_xy, d_xx, scratch);
}
WMFC_SIMD_CLONES void forward_plane(const Kernel<double>& k, const double* x,
                                    const std::vector<const double*>& ys, double* ssim_sums,
                                    double* sq_sums, const std::vector<double*>& d_mu,
                                    const std::vector<double*>& d_xy,
                                    const std::vector<double*>& d_xx,
                                    std::vector<double>& scratch) {
  k.forward(x, ys, ssim_sums, sq_sums, d_mu, d_xy, d_xx, scratch);
}
WMFC_SIMD_CLONES void backward_plane(const Kernel<float>& k, const float* x,
                                     const std::vector<const float*>& ys, const double* grad_ssim,
                                     const double* grad_mse, const std::vector<const float*>& d_mu,
                                     const std::vector<const float*>& d_xy,
                                     const std::vector<const float*>& d_xx, float* grad,
                                     double channels, std::vector<float>& scratch) {
  k.backward(x, ys, grad_ssim, grad_mse, d_mu, d_xy, d_xx, grad, channels, scratch);
}
WMFC_SIMD_CLONES void backward_plane(const Kernel<double>& k, const double* x,
                                     const std::vector<const double*>& ys, const double* grad_ssim,
                                     const double* grad_mse, const std::vector<const double*>& d_mu,
                                     const std::vector<const double*>& d_xy,
                                     const std::vector<const double*>& d_xx, double* grad,
                                     double channels, std::vector<double>& scratch) {
  k.backward(x, ys, grad_ssim, grad_mse, d_mu, d_xy, d_xx, grad, channels, scratch);
}

template <typename T>
Kernel<T> make_kernel(const torch::Tensor& pred, std::int64_t n_targets,
                      const std::vector<ImageRegion>& regions, const std::vector<double>& taps,
                      ValueMap map, double c1, double c2) {
  Kernel<T> k;
  k.height = pred.size(2);
  k.width = pred.size(3);
  k.n_taps = static_cast<std::int64_t>(taps.size());
  k.n_targets = n_targets;
  k.taps.assign(taps.begin(), taps.end());
  k.regions = regions;
  for (const ImageRegion& r : regions)
    k.windows.push_back(map_window(r, k.n_taps));
  k.scale = static_cast<T>(map.scale);
  k.offset = static_cast<T>(map.offset);
  k.c1 = c1;
  k.c2 = c2;
  return k;
}

struct KernelOutput {
  torch::Tensor ssim, mse;         // [B,K,R]
  torch::Tensor d_mu, d_xy, d_xx;  // [B,C,K,mh,mw] or undefined
};

KernelOutput run_forward(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                         const std::vector<ImageRegion>& regions, const std::vector<double>& taps,
                         ValueMap map, double c1, double c2, bool with_grad) {
  const std::int64_t b = pred.size(0), c = pred.size(1), h = pred.size(2), w = pred.size(3);
  const auto n_k = static_cast<std::int64_t>(targets.size());
  const auto n_r = static_cast<std::int64_t>(regions.size());
  const auto n_taps = static_cast<std::int64_t>(taps.size());
  const std::int64_t mh = h - n_taps + 1, mw = w - n_taps + 1;
  KernelOutput out;
  if (with_grad) {
    const auto opts = pred.options().requires_grad(false);
    out.d_mu = torch::empty({b, c, n_k, mh, mw}, opts);
    out.d_xy = torch::empty({b, c, n_k, mh, mw}, opts);
    out.d_xx = torch::empty({b, c, n_k, mh, mw}, opts);
  }
  std::vector<double> ssim_sums(static_cast<std::size_t>(b * c * n_k * n_r), 0.0);
  std::vector<double> sq_sums(ssim_sums.size(), 0.0);
  AT_DISPATCH_FLOATING_TYPES(pred.scalar_type(), "pixel_terms_forward", [&] {
    const Kernel<scalar_t> kernel = make_kernel<scalar_t>(pred, n_k, regions, taps, map, c1, c2);
    at::parallel_for(0, b * c, 1, [&](std::int64_t begin, std::int64_t end) {
      std::vector<scalar_t> scratch;
      for (std::int64_t p = begin; p < end; ++p) {
        std::vector<const scalar_t*> ys;
        for (const torch::Tensor& y : targets)
          ys.push_back(y.data_ptr<scalar_t>() + p * h * w);
        std::vector<scalar_t*> d_mu, d_xy, d_xx;
        if (with_grad) {
          for (std::int64_t k = 0; k < n_k; ++k) {
            const std::int64_t at = (p * n_k + k) * mh * mw;
            d_mu.push_back(out.d_mu.data_ptr<scalar_t>() + at);
            d_xy.push_back(out.d_xy.data_ptr<scalar_t>() + at);
            d_xx.push_back(out.d_xx.data_ptr<scalar_t>() + at);
          }
        }
        forward_plane(kernel, pred.data_ptr<scalar_t>() + p * h * w, ys,
                      ssim_sums.data() + p * n_k * n_r, sq_sums.data() + p * n_k * n_r, d_mu, d_xy,
                      d_xx, scratch);
      }
    });
  });
  // Means over channels and positions (SSIM) or pixels (MSE), accumulated in double.
  torch::Tensor ssim = torch::zeros({b, n_k, n_r}, torch::kFloat64);
  torch::Tensor mse = torch::zeros({b, n_k, n_r}, torch::kFloat64);
  auto s = ssim.accessor<double, 3>();
  auto m = mse.accessor<double, 3>();
  for (std::int64_t i = 0; i < b; ++i) {
    for (std::int64_t k = 0; k < n_k; ++k) {
      for (std::int64_t r = 0; r < n_r; ++r) {
        double ssim_total = 0.0, sq_total = 0.0;
        for (std::int64_t ch = 0; ch < c; ++ch) {
          const auto at = static_cast<std::size_t>(((i * c + ch) * n_k + k) * n_r + r);
          ssim_total += ssim_sums[at];
          sq_total += sq_sums[at];
        }
        const ImageRegion& reg = regions[static_cast<std::size_t>(r)];
        s[i][k][r] = ssim_total / (static_cast<double>(c) * map_window(reg, n_taps).count());
        m[i][k][r] = sq_total / (static_cast<double>(c * reg.height * reg.width));
      }
    }
  }
  out.ssim = ssim.to(pred.scalar_type());
  out.mse = mse.to(pred.scalar_type());
  return out;
}

// Autograd node of the fused kernel. Only the prediction receives a gradient: the targets are
// passed as a non-differentiable argument (pixel_terms routes targets that need one elsewhere).
class PixelTermsFunction : public torch::autograd::Function<PixelTermsFunction> {
 public:
  static variable_list forward(AutogradContext* ctx, const torch::Tensor& pred,
                               const std::vector<torch::Tensor>& targets,
                               std::vector<std::int64_t> flat_regions, std::vector<double> taps,
                               double scale, double offset, double c1, double c2) {
    const torch::Tensor x = pred.contiguous();
    std::vector<torch::Tensor> ys;
    for (const torch::Tensor& y : targets)
      ys.push_back(y.contiguous());
    const ValueMap map{scale, offset};
    KernelOutput out = run_forward(x, ys, unflatten(flat_regions), taps, map, c1, c2, true);
    std::vector<torch::Tensor> saved{x, out.d_mu, out.d_xy, out.d_xx};
    saved.insert(saved.end(), ys.begin(), ys.end());
    ctx->save_for_backward(saved);
    ctx->saved_data["regions"] = flat_regions;
    ctx->saved_data["taps"] = taps;
    ctx->saved_data["scale"] = scale;
    ctx->saved_data["offset"] = offset;
    return {out.ssim, out.mse};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    const variable_list saved = ctx->get_saved_variables();
    const torch::Tensor& x = saved[0];
    const std::vector<torch::Tensor> ys(saved.begin() + 4, saved.end());
    const std::vector<ImageRegion> regions = unflatten(ctx->saved_data["regions"].toIntVector());
    const std::vector<double> taps = ctx->saved_data["taps"].toDoubleVector();
    const ValueMap map{ctx->saved_data["scale"].toDouble(), ctx->saved_data["offset"].toDouble()};
    const std::int64_t b = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3);
    const auto n_k = static_cast<std::int64_t>(ys.size());
    const auto n_r = static_cast<std::int64_t>(regions.size());
    const std::int64_t mh = h - static_cast<std::int64_t>(taps.size()) + 1;
    const std::int64_t mw = w - static_cast<std::int64_t>(taps.size()) + 1;
    auto as_double = [&](const torch::Tensor& g) {
      return g.defined() ? g.to(torch::kFloat64).contiguous()
                         : torch::zeros({b, n_k, n_r}, torch::kFloat64);
    };
    const torch::Tensor grad_ssim = as_double(grad_outputs[0]);
    const torch::Tensor grad_mse = as_double(grad_outputs[1]);
    torch::Tensor grad = torch::empty_like(x);
    AT_DISPATCH_FLOATING_TYPES(x.scalar_type(), "pixel_terms_backward", [&] {
      const Kernel<scalar_t> kernel = make_kernel<scalar_t>(x, n_k, regions, taps, map, 0.0, 0.0);
      at::parallel_for(0, b * c, 1, [&](std::int64_t begin, std::int64_t end) {
        std::vector<scalar_t> scratch;
        for (std::int64_t p = begin; p < end; ++p) {
          std::vector<const scalar_t*> y_planes, d_mu, d_xy, d_xx;
          for (const torch::Tensor& y : ys)
            y_planes.push_back(y.data_ptr<scalar_t>() + p * h * w);
          for (std::int64_t k = 0; k < n_k; ++k) {
            const std::int64_t at = (p * n_k + k) * mh * mw;
            d_mu.push_back(saved[1].data_ptr<scalar_t>() + at);
            d_xy.push_back(saved[2].data_ptr<scalar_t>() + at);
            d_xx.push_back(saved[3].data_ptr<scalar_t>() + at);
          }
          const std::int64_t sample = p / c;
          backward_plane(kernel, x.data_ptr<scalar_t>() + p * h * w, y_planes,
                         grad_ssim.data_ptr<double>() + sample * n_k * n_r,
                         grad_mse.data_ptr<double>() + sample * n_k * n_r, d_mu, d_xy, d_xx,
                         grad.data_ptr<scalar_t>() + p * h * w, static_cast<double>(c), scratch);
        }
      });
    });
    return {grad,
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor(),
            torch::Tensor()};
  }
};

// Depthwise valid filtering of [B,C,H,W] with the separable window, via conv2d.
torch::Tensor filter_reference(const torch::Tensor& t, const torch::Tensor& taps) {
  const auto sizes = t.sizes();
  torch::Tensor planes = t.reshape({sizes[0] * sizes[1], 1, sizes[2], sizes[3]});
  const std::int64_t n = taps.size(0);
  planes = torch::conv2d(planes, taps.view({1, 1, 1, n}));
  planes = torch::conv2d(planes, taps.view({1, 1, n, 1}));
  return planes.view({sizes[0], sizes[1], planes.size(2), planes.size(3)});
}

}  // namespace

PixelTerms pixel_terms(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                       const std::vector<ImageRegion>& regions, ValueMap map,
                       const SsimOptions& options) {
  check_inputs(pred, targets, regions, ssim_window_size(options));
  bool target_grad = false;
  for (const torch::Tensor& y : targets)
    target_grad |= y.requires_grad();
  const bool grad_mode = torch::GradMode::is_enabled();
  if (!pred.device().is_cpu() || (grad_mode && target_grad)) {
    return pixel_terms_reference(pred, targets, regions, map, options);
  }
  const double c1 = std::pow(options.k1() * options.data_range(), 2);
  const double c2 = std::pow(options.k2() * options.data_range(), 2);
  const std::vector<double> taps = ssim_window_taps(options);
  if (!(grad_mode && pred.requires_grad())) {
    std::vector<torch::Tensor> ys;
    for (const torch::Tensor& y : targets)
      ys.push_back(y.contiguous());
    KernelOutput out = run_forward(pred.contiguous(), ys, regions, taps, map, c1, c2, false);
    return {out.ssim, out.mse};
  }
  const variable_list out = PixelTermsFunction::apply(pred, targets, flatten(regions), taps,
                                                      map.scale, map.offset, c1, c2);
  return {out[0], out[1]};
}

PixelTerms pixel_terms_reference(const torch::Tensor& pred,
                                 const std::vector<torch::Tensor>& targets,
                                 const std::vector<ImageRegion>& regions, ValueMap map,
                                 const SsimOptions& options) {
  const std::int64_t window = ssim_window_size(options);
  check_inputs(pred, targets, regions, window);
  const torch::Tensor taps =
      torch::tensor(ssim_window_taps(options), torch::dtype(torch::kFloat64)).to(pred.options());
  const double c1 = std::pow(options.k1() * options.data_range(), 2);
  const double c2 = std::pow(options.k2() * options.data_range(), 2);
  const torch::Tensor x = pred * map.scale + map.offset;
  const torch::Tensor mu_x = filter_reference(x, taps);
  const torch::Tensor var_x = filter_reference(x * x, taps) - mu_x * mu_x;
  std::vector<torch::Tensor> ssim, mse;
  for (const torch::Tensor& target : targets) {
    const torch::Tensor y = target * map.scale + map.offset;
    const torch::Tensor mu_y = filter_reference(y, taps);
    const torch::Tensor var_y = filter_reference(y * y, taps) - mu_y * mu_y;
    const torch::Tensor cov = filter_reference(x * y, taps) - mu_x * mu_y;
    const torch::Tensor s = ((2 * mu_x * mu_y + c1) * (2 * cov + c2)) /
                            ((mu_x * mu_x + mu_y * mu_y + c1) * (var_x + var_y + c2));
    const torch::Tensor sq = (x - y).square();
    std::vector<torch::Tensor> ssim_r, mse_r;
    for (const ImageRegion& r : regions) {
      const MapWindow win = map_window(r, window);
      const std::vector<std::int64_t> dims{1, 2, 3};
      ssim_r.push_back(s.slice(2, win.row0, win.row1).slice(3, win.col0, win.col1).mean(dims));
      mse_r.push_back(
          sq.slice(2, r.top, r.top + r.height).slice(3, r.left, r.left + r.width).mean(dims));
    }
    ssim.push_back(torch::stack(ssim_r, 1));
    mse.push_back(torch::stack(mse_r, 1));
  }
  return {torch::stack(ssim, 1), torch::stack(mse, 1)};
}

}  // namespace wmfc
