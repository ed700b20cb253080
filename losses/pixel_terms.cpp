#include "losses/pixel_terms.h"

#include <torch/torch.h>

#include <cmath>
#include <string>

#include "core/errors.h"
#include "losses/pixel_terms_kernel.h"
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
    pixel_kernel::FusedOutput out =
        pixel_kernel::fused_forward(x, ys, unflatten(flat_regions), taps, map, c1, c2, true);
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
    const std::int64_t b = x.size(0);
    const auto n_k = static_cast<std::int64_t>(ys.size());
    const auto n_r = static_cast<std::int64_t>(regions.size());
    auto as_double = [&](const torch::Tensor& g) {
      return g.defined() ? g.to(torch::kFloat64).contiguous()
                         : torch::zeros({b, n_k, n_r}, torch::kFloat64);
    };
    const torch::Tensor grad_ssim = as_double(grad_outputs[0]);
    const torch::Tensor grad_mse = as_double(grad_outputs[1]);
    const torch::Tensor grad = pixel_kernel::fused_backward(
        x, ys, saved[1], saved[2], saved[3], grad_ssim, grad_mse, regions, taps, map);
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
    pixel_kernel::FusedOutput out =
        pixel_kernel::fused_forward(pred.contiguous(), ys, regions, taps, map, c1, c2, false);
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
      const pixel_kernel::MapWindow win = pixel_kernel::map_window(r, window);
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
