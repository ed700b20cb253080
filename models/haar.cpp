#include "models/haar.h"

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

}  // namespace

torch::Tensor haar_forward(const torch::Tensor& images, std::int64_t levels) {
  const std::int64_t factor = std::int64_t{1} << levels;
  if (images.dim() != 4 || images.size(2) % factor != 0 || images.size(3) % factor != 0) {
    throw DataError("haar_forward: expected [B,C,H,W] with H and W divisible by " +
                    std::to_string(factor) + ", got " + c10::str(images.sizes()));
  }
  torch::Tensor x = images;
  for (std::int64_t i = 0; i < levels; ++i)
    x = forward_level(x);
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
    x = inverse_level(x);
  return x;
}

}  // namespace wmfc
