#include "core/tensor.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "core/errors.h"

namespace wmfc {

torch::Tensor frame_to_tensor(const cv::Mat& frame) {
  if (frame.type() != CV_8UC3) throw DataError("frame_to_tensor: expected an 8-bit BGR frame");
  cv::Mat contiguous = frame.isContinuous() ? frame : frame.clone();
  auto hwc = torch::from_blob(contiguous.data, {frame.rows, frame.cols, 3}, torch::kUInt8);
  // BGR → RGB, HWC → CHW, [0,255] → [-1,1].
  return hwc.flip({2}).permute({2, 0, 1}).to(torch::kFloat32).div(127.5).sub(1.0).contiguous();
}

torch::Tensor frames_to_tensor(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw DataError("frames_to_tensor: no frames");
  const cv::Size size = frames.front().size();
  auto out = torch::empty({static_cast<long>(frames.size()), 3, size.height, size.width});
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].size() != size) throw DataError("frames_to_tensor: frames differ in size");
    out[static_cast<long>(i)].copy_(frame_to_tensor(frames[i]));
  }
  return out;
}

torch::Tensor frames_to_bytes(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw DataError("frames_to_bytes: no frames");
  const cv::Size size = frames.front().size();
  auto out =
      torch::empty({static_cast<long>(frames.size()), 3, size.height, size.width}, torch::kUInt8);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const cv::Mat& f = frames[i];
    if (f.size() != size || f.type() != CV_8UC3) {
      throw DataError("frames_to_bytes: frame " + std::to_string(i) + " differs in size or type");
    }
    cv::Mat contiguous = f.isContinuous() ? f : f.clone();
    auto hwc = torch::from_blob(contiguous.data, {size.height, size.width, 3}, torch::kUInt8);
    out[static_cast<long>(i)].copy_(hwc.flip({2}).permute({2, 0, 1}));
  }
  return out;
}

namespace {

// v/127.5 − 1 in float, as LibTorch's ops compute it (a test checks all 256 bytes); the loop
// vectorises.
void bytes_to_unit_values(const std::uint8_t* __restrict__ in, float* __restrict__ out,
                          std::int64_t n) {
  for (std::int64_t i = 0; i < n; ++i)
    out[i] = static_cast<float>(in[i]) / 127.5f - 1.0f;
}

// One output row of a 2x2 mean pool: the sum in avg_pool2d's order (from 0, row by row, left to
// right), so the same rounding.
void pool2_row(const float* __restrict__ top, const float* __restrict__ bottom,
               float* __restrict__ out, std::int64_t w) {
  for (std::int64_t j = 0; j < w; ++j)
    out[j] = (((0.0f + top[2 * j]) + top[2 * j + 1]) + bottom[2 * j]) + bottom[2 * j + 1];
  for (std::int64_t j = 0; j < w; ++j)
    out[j] /= 4.0f;
}

}  // namespace

torch::Tensor bytes_to_unit(const torch::Tensor& bytes) {
  if (bytes.scalar_type() != torch::kUInt8 || !bytes.device().is_cpu()) {
    return bytes.to(torch::kFloat32).div(127.5).sub(1.0);
  }
  // One pass instead of three element-wise ops (this runs on every frame that training and
  // scoring read).
  const torch::Tensor in = bytes.contiguous();
  torch::Tensor out = torch::empty(in.sizes(), torch::kFloat32);
  const std::uint8_t* src = in.data_ptr<std::uint8_t>();
  float* dst = out.data_ptr<float>();
  at::parallel_for(0, in.numel(), 1 << 16, [&](std::int64_t begin, std::int64_t end) {
    bytes_to_unit_values(src + begin, dst + begin, end - begin);
  });
  return out;
}

std::vector<cv::Mat> tensor_to_frames(const torch::Tensor& frames) {
  torch::Tensor batch = frames.dim() == 3 ? frames.unsqueeze(0) : frames;
  TORCH_CHECK(batch.dim() == 4 && batch.size(1) == 3, "tensor_to_frames: expected [T,3,H,W], got ",
              frames.sizes());
  auto bytes = batch.detach()
                   .to(torch::kCPU, torch::kFloat32)
                   .add(1.0)
                   .mul(127.5)
                   .round()
                   .clamp(0, 255)
                   .to(torch::kUInt8)
                   .flip({1})
                   .permute({0, 2, 3, 1})
                   .contiguous();
  std::vector<cv::Mat> out;
  const int h = static_cast<int>(bytes.size(1));
  const int w = static_cast<int>(bytes.size(2));
  for (long t = 0; t < bytes.size(0); ++t) {
    cv::Mat frame(h, w, CV_8UC3);
    std::memcpy(frame.data, bytes[t].data_ptr<std::uint8_t>(), static_cast<std::size_t>(h * w * 3));
    out.push_back(frame);
  }
  return out;
}

torch::Tensor box_downscale(const torch::Tensor& images, std::int64_t k) {
  if (images.dim() != 4 || images.scalar_type() != torch::kFloat32 || !images.device().is_cpu() ||
      !images.is_contiguous() || (torch::GradMode::is_enabled() && images.requires_grad()) ||
      k < 1 || images.size(2) % k != 0 || images.size(3) % k != 0) {
    return torch::avg_pool2d(images, {k, k});
  }
  const std::int64_t planes = images.size(0) * images.size(1);
  const std::int64_t height = images.size(2), width = images.size(3);
  const std::int64_t h = height / k, w = width / k;
  torch::Tensor out = torch::empty({images.size(0), images.size(1), h, w}, images.options());
  const float* in = images.data_ptr<float>();
  float* dst = out.data_ptr<float>();
  const auto divisor = static_cast<float>(k * k);
  at::parallel_for(0, planes, 1, [&](std::int64_t begin, std::int64_t end) {
    std::vector<float> sums(static_cast<std::size_t>(w));
    for (std::int64_t p = begin; p < end; ++p) {
      for (std::int64_t i = 0; i < h; ++i) {
        if (k == 2) {
          const float* top = in + (p * height + 2 * i) * width;
          pool2_row(top, top + width, dst + (p * h + i) * w, w);
          continue;
        }
        // The window's values are added row by row, left to right, from 0: avg_pool2d's order,
        // hence its rounding.
        std::fill(sums.begin(), sums.end(), 0.0f);
        for (std::int64_t r = 0; r < k; ++r) {
          const float* row = in + (p * height + i * k + r) * width;
          for (std::int64_t j = 0; j < w; ++j)
            for (std::int64_t c = 0; c < k; ++c)
              sums[static_cast<std::size_t>(j)] += row[j * k + c];
        }
        float* line = dst + (p * h + i) * w;
        for (std::int64_t j = 0; j < w; ++j)
          line[j] = sums[static_cast<std::size_t>(j)] / divisor;
      }
    }
  });
  return out;
}

}  // namespace wmfc
