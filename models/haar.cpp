#include "models/haar.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include "core/errors.h"

namespace wmfc {
namespace {

// The four coefficients of a 2x2 block (a b / c d) are H·(a,b,c,d)/2 with H the 4x4 Hadamard
// matrix; H/2 is its own inverse, so the same butterfly serves both directions.
void butterfly(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& c,
               const torch::Tensor& d, torch::Tensor out[4]) {
  const torch::Tensor s0 = a + b, s1 = a - b, s2 = c + d, s3 = c - d;
  out[0] = (s0 + s2) * 0.5;  // LL
  out[1] = (s1 + s3) * 0.5;  // LH: horizontal detail
  out[2] = (s0 - s2) * 0.5;  // HL: vertical detail
  out[3] = (s1 - s3) * 0.5;  // HH: diagonal detail
}

torch::Tensor forward_level(const torch::Tensor& x) {
  const std::int64_t b = x.size(0), c = x.size(1), h = x.size(2) / 2, w = x.size(3) / 2;
  // [B,C,h,2,w,2] → the four pixels of each block as separate [B,C,h,w] views.
  const torch::Tensor v = x.reshape({b, c, h, 2, w, 2});
  torch::Tensor out[4];
  butterfly(v.select(5, 0).select(3, 0), v.select(5, 1).select(3, 0), v.select(5, 0).select(3, 1),
            v.select(5, 1).select(3, 1), out);
  return torch::stack({out[0], out[1], out[2], out[3]}, 2).reshape({b, 4 * c, h, w});
}

torch::Tensor inverse_level(const torch::Tensor& y) {
  const std::int64_t b = y.size(0), c = y.size(1) / 4, h = y.size(2), w = y.size(3);
  const torch::Tensor v = y.reshape({b, c, 4, h, w});
  torch::Tensor px[4];  // pixels a, b, c, d of each block
  butterfly(v.select(2, 0), v.select(2, 1), v.select(2, 2), v.select(2, 3), px);
  // [B,C,2(row),2(col),h,w] → [B,C,h,2,w,2] → [B,C,2h,2w]
  return torch::stack({px[0], px[1], px[2], px[3]}, 2)
      .reshape({b, c, 2, 2, h, w})
      .permute({0, 1, 4, 2, 5, 3})
      .reshape({b, c, 2 * h, 2 * w});
}

// The same two levels without autograd, on contiguous CPU float memory: one pass per level that
// writes the output layout directly, where the ops above stack, permute and copy. Same operations
// in the same order, so the values are identical.
template <typename T>
void butterfly_values(T a, T b, T c, T d, T out[4]) {
  const T s0 = a + b, s1 = a - b, s2 = c + d, s3 = c - d;
  const T half = T(0.5);
  out[0] = (s0 + s2) * half;
  out[1] = (s1 + s3) * half;
  out[2] = (s0 - s2) * half;
  out[3] = (s1 - s3) * half;
}

// One row of 2x2 blocks: the two pixel rows → the row of each of the four coefficient planes.
template <typename T>
void forward_row(const T* __restrict__ top, const T* __restrict__ bottom, T* __restrict__ ll,
                 T* __restrict__ lh, T* __restrict__ hl, T* __restrict__ hh, std::int64_t w) {
  for (std::int64_t j = 0; j < w; ++j) {
    T k[4];
    butterfly_values(top[2 * j], top[2 * j + 1], bottom[2 * j], bottom[2 * j + 1], k);
    ll[j] = k[0];
    lh[j] = k[1];
    hl[j] = k[2];
    hh[j] = k[3];
  }
}

// The inverse of forward_row.
template <typename T>
void inverse_row(const T* __restrict__ ll, const T* __restrict__ lh, const T* __restrict__ hl,
                 const T* __restrict__ hh, T* __restrict__ top, T* __restrict__ bottom,
                 std::int64_t w) {
  for (std::int64_t j = 0; j < w; ++j) {
    T px[4];
    butterfly_values(ll[j], lh[j], hl[j], hh[j], px);
    top[2 * j] = px[0];
    top[2 * j + 1] = px[1];
    bottom[2 * j] = px[2];
    bottom[2 * j + 1] = px[3];
  }
}

// x [B,C,2h,2w] → [B,4C,h,w], or the inverse; planes (b, c) in parallel.
template <typename T>
torch::Tensor level_fused(const torch::Tensor& in, bool inverse) {
  const std::int64_t b = in.size(0);
  const std::int64_t c = inverse ? in.size(1) / 4 : in.size(1);
  const std::int64_t h = inverse ? in.size(2) : in.size(2) / 2;
  const std::int64_t w = inverse ? in.size(3) : in.size(3) / 2;
  torch::Tensor out = inverse ? torch::empty({b, c, 2 * h, 2 * w}, in.options())
                              : torch::empty({b, 4 * c, h, w}, in.options());
  const T* src = in.data_ptr<T>();
  T* dst = out.data_ptr<T>();
  const std::int64_t plane = h * w;  // one coefficient plane; a pixel plane is 4x that
  at::parallel_for(0, b * c, 1, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t p = begin; p < end; ++p) {
      const T* from = src + p * 4 * plane;
      T* to = dst + p * 4 * plane;
      for (std::int64_t i = 0; i < h; ++i) {
        if (inverse) {
          const T* row = from + i * w;
          T* top = to + 2 * i * 2 * w;
          inverse_row(row, row + plane, row + 2 * plane, row + 3 * plane, top, top + 2 * w, w);
        } else {
          const T* top = from + 2 * i * 2 * w;
          T* row = to + i * w;
          forward_row(top, top + 2 * w, row, row + plane, row + 2 * plane, row + 3 * plane, w);
        }
      }
    }
  });
  return out;
}

bool fused(const torch::Tensor& t) {
  return t.device().is_cpu() && !(torch::GradMode::is_enabled() && t.requires_grad()) &&
         (t.scalar_type() == torch::kFloat32 || t.scalar_type() == torch::kFloat64);
}

torch::Tensor run_level(const torch::Tensor& x, bool inverse) {
  if (!fused(x)) return inverse ? inverse_level(x) : forward_level(x);
  const torch::Tensor c = x.contiguous();
  return c.scalar_type() == torch::kFloat64 ? level_fused<double>(c, inverse)
                                            : level_fused<float>(c, inverse);
}

float to_float(float v) {
  return v;
}
float to_float(at::BFloat16 v) {
  return static_cast<float>(v);
}

// Both inverse levels of level_fused in one pass: each coefficient position (b, i, j) holds, per
// colour, the 16 values of a 4x4 pixel block. Reads through the strides, so any memory order.
template <typename T>
torch::Tensor inverse_two_levels(const torch::Tensor& y) {
  const std::int64_t b = y.size(0), colours = y.size(1) / 16, h = y.size(2), w = y.size(3);
  torch::Tensor x = torch::empty({b, colours, 4 * h, 4 * w}, y.options().dtype(torch::kFloat32));
  const T* in = y.data_ptr<T>();
  float* out = x.data_ptr<float>();
  const std::int64_t sb = y.stride(0), sc = y.stride(1), sh = y.stride(2), sw = y.stride(3);
  const std::int64_t width = 4 * w;
  at::parallel_for(0, b * h, 1, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t row = begin; row < end; ++row) {
      const std::int64_t n = row / h, i = row % h;
      for (std::int64_t j = 0; j < w; ++j) {
        const T* coefficient = in + n * sb + i * sh + j * sw;
        for (std::int64_t c = 0; c < colours; ++c) {
          // Level 1: the four 12-channel planes 4c..4c+3 at the 2x2 block (2i.., 2j..).
          float mid[4][4];  // [plane k][pixel 2r+s]
          for (int k = 0; k < 4; ++k) {
            const std::int64_t ch = 16 * c + 4 * k;
            butterfly_values(to_float(coefficient[ch * sc]), to_float(coefficient[(ch + 1) * sc]),
                             to_float(coefficient[(ch + 2) * sc]),
                             to_float(coefficient[(ch + 3) * sc]), mid[k]);
          }
          // Level 2: each of those pixels expands to a 2x2 block of the output.
          float* block = out + ((n * colours + c) * 4 * h + 4 * i) * width + 4 * j;
          for (int r = 0; r < 2; ++r) {
            for (int s = 0; s < 2; ++s) {
              float px[4];
              const int q = 2 * r + s;
              butterfly_values(mid[0][q], mid[1][q], mid[2][q], mid[3][q], px);
              float* top = block + (2 * r) * width + 2 * s;
              top[0] = px[0];
              top[1] = px[1];
              top[width] = px[2];
              top[width + 1] = px[3];
            }
          }
        }
      }
    }
  });
  return x;
}

}  // namespace

torch::Tensor haar_forward(const torch::Tensor& images, std::int64_t levels) {
  const std::int64_t factor = std::int64_t{1} << levels;
  if (images.dim() != 4 || images.size(2) % factor != 0 || images.size(3) % factor != 0) {
    throw DataError("haar_forward: expected [B,C,H,W] with H and W divisible by " +
                    std::to_string(factor) + ", got " + c10::str(images.sizes()));
  }
  torch::Tensor x = images;
  for (std::int64_t i = 0; i < levels; ++i)
    x = run_level(x, /*inverse=*/false);
  return x;
}

torch::Tensor haar_inverse(const torch::Tensor& coefficients, std::int64_t levels) {
  const std::int64_t groups = std::int64_t{1} << (2 * levels);
  if (coefficients.dim() != 4 || coefficients.size(1) % groups != 0) {
    throw DataError("haar_inverse: expected [B,C,h,w] with C divisible by " +
                    std::to_string(groups) + ", got " + c10::str(coefficients.sizes()));
  }
  torch::Tensor x = coefficients;
  for (std::int64_t i = 0; i < levels; ++i)
    x = run_level(x, /*inverse=*/true);
  return x;
}

torch::Tensor haar_inverse_to_float(const torch::Tensor& coefficients, std::int64_t levels) {
  const bool fast = levels == 2 && coefficients.dim() == 4 && coefficients.size(1) % 16 == 0 &&
                    coefficients.device().is_cpu() &&
                    !(torch::GradMode::is_enabled() && coefficients.requires_grad()) &&
                    (coefficients.scalar_type() == torch::kFloat32 ||
                     coefficients.scalar_type() == torch::kBFloat16);
  if (!fast) return haar_inverse(coefficients.to(torch::kFloat32).contiguous(), levels);
  return coefficients.scalar_type() == torch::kBFloat16
             ? inverse_two_levels<at::BFloat16>(coefficients)
             : inverse_two_levels<float>(coefficients);
}

}  // namespace wmfc
