// Orthonormal 2-D Haar wavelet patching (the Cosmos tokenizers' "patcher"): each level maps every
// 2x2 pixel block of every channel to its four Haar coefficients (LL, LH, HL, HH), so one level is
// [B,C,H,W] → [B,4C,H/2,W/2] and two levels give [B,3,H,W] → [B,48,H/4,W/4]. The 4x4 transform is
// the normalised Hadamard matrix (orthogonal and symmetric), so the inverse is exact up to float
// rounding and the transform preserves the sum of squares (Parseval).
#pragma once

#include <torch/types.h>

#include <cstdint>

namespace wmfc {

// images [B,C,H,W], H and W divisible by 2^levels → [B,C·4^levels,H/2^levels,W/2^levels].
// Channel c·4^levels + k holds coefficient k of input channel c. Differentiable; without autograd,
// float32 and float64 CPU tensors take one pass per level (the same values as the ops).
torch::Tensor haar_forward(const torch::Tensor& images, std::int64_t levels);
// The exact inverse of haar_forward: [B,C·4^levels,h,w] → [B,C,h·2^levels,w·2^levels].
torch::Tensor haar_inverse(const torch::Tensor& coefficients, std::int64_t levels);
// haar_inverse(coefficients.to(float32)), the same values, contiguous. Without autograd, on the
// CPU, for float32 or bfloat16 coefficients in any memory order (a decoder's channels-last
// output) and 2 levels: one pass that converts, reorders and inverts both levels at once.
torch::Tensor haar_inverse_to_float(const torch::Tensor& coefficients, std::int64_t levels);

}  // namespace wmfc
