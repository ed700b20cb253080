// The row loops of the fused pixel-terms kernel (losses/pixel_terms_kernel.cpp): contiguous
// memory, restrict-qualified arguments so that they vectorise. They are always inlined into the
// kernel's per-plane entry points, which are compiled for AVX-512, AVX2 and the baseline (the
// loader picks the best the CPU has), so their bodies must be visible there: hence a header.
// Internal to wmfc_losses; n is the row length, every pointer covers n values (in: n + taps − 1).
#pragma once

#include <cstdint>

#define WMFC_INLINE inline __attribute__((always_inline))

namespace wmfc::pixel_kernel {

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

// Wang et al. 2004, eq. 13, with population (co)variances: S = A1·A2 / (B1·B2), at one position.
template <typename T>
struct SsimFactors {
  T a1, a2, b1, b2;
};

template <typename T>
WMFC_INLINE SsimFactors<T> ssim_factors(T mx, T my, T e_xx, T e_yy, T e_xy, T c1, T c2) {
  return {2 * mx * my + c1, 2 * (e_xy - mx * my) + c2, mx * mx + my * my + c1,
          (e_xx - mx * mx) + (e_yy - my * my) + c2};
}

template <typename T>
WMFC_INLINE void ssim_values(const T* __restrict__ mu_x, const T* __restrict__ e_xx,
                             const T* __restrict__ mu_y, const T* __restrict__ e_yy,
                             const T* __restrict__ e_xy, T* __restrict__ s, std::int64_t n, T c1,
                             T c2) {
  for (std::int64_t j = 0; j < n; ++j) {
    const SsimFactors<T> f = ssim_factors(mu_x[j], mu_y[j], e_xx[j], e_yy[j], e_xy[j], c1, c2);
    s[j] = (f.a1 * f.a2) / (f.b1 * f.b2);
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
    const SsimFactors<T> f = ssim_factors(mx, my, e_xx[j], e_yy[j], e_xy[j], c1, c2);
    const T inv_d = T(1) / (f.b1 * f.b2);
    const T v = f.a1 * f.a2 * inv_d;
    s[j] = v;
    d_mu[j] = 2 * (my * (f.a2 - f.a1) - mx * (f.b2 - f.b1) * v) * inv_d;
    d_xy[j] = 2 * f.a1 * inv_d;
    d_xx[j] = -v * f.b1 * inv_d;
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

}  // namespace wmfc::pixel_kernel
