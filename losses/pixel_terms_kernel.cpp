#include "losses/pixel_terms_kernel.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>

#include "core/simd.h"
#include "losses/pixel_terms_row_loops.h"

namespace wmfc::pixel_kernel {

namespace {

// The streaming passes over one image plane, with what every plane of a batch shares.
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

// The per-plane entry points, one clone per instruction set for each element type. One macro
// writes both types: clang (the fuzz build) rejects target_clones on function templates.
#define WMFC_PLANE_ENTRY_POINTS(T)                                                              \
  WMFC_SIMD_CLONES void forward_plane(                                                          \
      const Kernel<T>& k, const T* x, const std::vector<const T*>& ys, double* ssim_sums,       \
      double* sq_sums, const std::vector<T*>& d_mu, const std::vector<T*>& d_xy,                \
      const std::vector<T*>& d_xx, std::vector<T>& scratch) {                                   \
    k.forward(x, ys, ssim_sums, sq_sums, d_mu, d_xy, d_xx, scratch);                            \
  }                                                                                             \
  WMFC_SIMD_CLONES void backward_plane(                                                         \
      const Kernel<T>& k, const T* x, const std::vector<const T*>& ys, const double* grad_ssim, \
      const double* grad_mse, const std::vector<const T*>& d_mu,                                \
      const std::vector<const T*>& d_xy, const std::vector<const T*>& d_xx, T* grad,            \
      double channels, std::vector<T>& scratch) {                                               \
    k.backward(x, ys, grad_ssim, grad_mse, d_mu, d_xy, d_xx, grad, channels, scratch);          \
  }
WMFC_PLANE_ENTRY_POINTS(float)
WMFC_PLANE_ENTRY_POINTS(double)
#undef WMFC_PLANE_ENTRY_POINTS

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

}  // namespace

MapWindow map_window(const ImageRegion& r, std::int64_t window) {
  return {r.top, r.top + r.height - window + 1, r.left, r.left + r.width - window + 1};
}

FusedOutput fused_forward(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                          const std::vector<ImageRegion>& regions, const std::vector<double>& taps,
                          ValueMap map, double c1, double c2, bool with_grad) {
  const std::int64_t b = pred.size(0), c = pred.size(1), h = pred.size(2), w = pred.size(3);
  const auto n_k = static_cast<std::int64_t>(targets.size());
  const auto n_r = static_cast<std::int64_t>(regions.size());
  const auto n_taps = static_cast<std::int64_t>(taps.size());
  const std::int64_t mh = h - n_taps + 1, mw = w - n_taps + 1;
  FusedOutput out;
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

torch::Tensor fused_backward(const torch::Tensor& pred, const std::vector<torch::Tensor>& targets,
                             const torch::Tensor& d_mu_maps, const torch::Tensor& d_xy_maps,
                             const torch::Tensor& d_xx_maps, const torch::Tensor& grad_ssim,
                             const torch::Tensor& grad_mse, const std::vector<ImageRegion>& regions,
                             const std::vector<double>& taps, ValueMap map) {
  const std::int64_t b = pred.size(0), c = pred.size(1), h = pred.size(2), w = pred.size(3);
  const auto n_k = static_cast<std::int64_t>(targets.size());
  const auto n_r = static_cast<std::int64_t>(regions.size());
  const std::int64_t mh = h - static_cast<std::int64_t>(taps.size()) + 1;
  const std::int64_t mw = w - static_cast<std::int64_t>(taps.size()) + 1;
  torch::Tensor grad = torch::empty_like(pred);
  AT_DISPATCH_FLOATING_TYPES(pred.scalar_type(), "pixel_terms_backward", [&] {
    const Kernel<scalar_t> kernel = make_kernel<scalar_t>(pred, n_k, regions, taps, map, 0.0, 0.0);
    at::parallel_for(0, b * c, 1, [&](std::int64_t begin, std::int64_t end) {
      std::vector<scalar_t> scratch;
      for (std::int64_t p = begin; p < end; ++p) {
        std::vector<const scalar_t*> y_planes, d_mu, d_xy, d_xx;
        for (const torch::Tensor& y : targets)
          y_planes.push_back(y.data_ptr<scalar_t>() + p * h * w);
        for (std::int64_t k = 0; k < n_k; ++k) {
          const std::int64_t at = (p * n_k + k) * mh * mw;
          d_mu.push_back(d_mu_maps.data_ptr<scalar_t>() + at);
          d_xy.push_back(d_xy_maps.data_ptr<scalar_t>() + at);
          d_xx.push_back(d_xx_maps.data_ptr<scalar_t>() + at);
        }
        const std::int64_t sample = p / c;
        backward_plane(kernel, pred.data_ptr<scalar_t>() + p * h * w, y_planes,
                       grad_ssim.data_ptr<double>() + sample * n_k * n_r,
                       grad_mse.data_ptr<double>() + sample * n_k * n_r, d_mu, d_xy, d_xx,
                       grad.data_ptr<scalar_t>() + p * h * w, static_cast<double>(c), scratch);
      }
    });
  });
  return grad;
}

}  // namespace wmfc::pixel_kernel
