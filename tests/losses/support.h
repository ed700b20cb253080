// Helpers of the loss tests: a finite-difference gradient check (LibTorch's C++ API has no
// gradcheck), and error_of from the shared test helpers.
#pragma once

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>

#include "core/errors.h"
#include "tests/core/test_util.h"

namespace wmfc::testing {

using wmfc::test::error_of;

// Compares autograd's gradient of a scalar function with central differences, in double.

struct GradcheckResult {
  double max_error = 0;     // max |autograd − numeric|
  double max_gradient = 0;  // max |numeric|, for scale
  bool all_finite = true;
};

// Checks `coordinates` evenly spaced entries of x (all when 0 or ≥ numel).
inline GradcheckResult gradcheck(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                 const torch::Tensor& at, std::int64_t coordinates = 0,
                                 double eps = 1e-6) {
  torch::Tensor x = at.detach().clone().to(torch::kFloat64).requires_grad_(true);
  const torch::Tensor analytic = torch::autograd::grad({f(x)}, {x})[0].contiguous().view(-1);
  GradcheckResult result;
  result.all_finite = torch::isfinite(analytic).all().item<bool>();
  const std::int64_t n = x.numel();
  const std::int64_t count = coordinates <= 0 || coordinates >= n ? n : coordinates;
  torch::NoGradGuard no_grad;
  for (std::int64_t k = 0; k < count; ++k) {
    const std::int64_t i = count == n ? k : k * n / count;
    torch::Tensor plus = x.detach().clone();
    torch::Tensor minus = x.detach().clone();
    plus.view(-1)[i] += eps;
    minus.view(-1)[i] -= eps;
    const double numeric = (f(plus).item<double>() - f(minus).item<double>()) / (2 * eps);
    result.max_error = std::max(result.max_error, std::abs(numeric - analytic[i].item<double>()));
    result.max_gradient = std::max(result.max_gradient, std::abs(numeric));
  }
  return result;
}

}  // namespace wmfc::testing
