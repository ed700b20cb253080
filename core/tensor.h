// Conversions between OpenCV frames and LibTorch tensors.
#pragma once

#include <torch/types.h>

#include <opencv2/core.hpp>

#include <vector>

namespace wmfc {

// BGR CV_8UC3 frames (all the same size) → float [T,3,H,W] in [-1,1], RGB channel order.
torch::Tensor frames_to_tensor(const std::vector<cv::Mat>& frames);
// One frame → [3,H,W].
torch::Tensor frame_to_tensor(const cv::Mat& frame);
// [3,H,W] or [T,3,H,W] in [-1,1] (RGB) → BGR CV_8UC3 frames (values clamped).
std::vector<cv::Mat> tensor_to_frames(const torch::Tensor& frames);

// Compact storage for frames held in memory (datasets): BGR frames → [T,3,H,W] uint8, RGB.
torch::Tensor frames_to_bytes(const std::vector<cv::Mat>& frames);
// uint8 [...,3,H,W] (RGB) → float in [-1,1], the tokenizer's input range.
torch::Tensor bytes_to_unit(const torch::Tensor& bytes);

// k×k mean pooling of [B,C,H,W] (H and W divisible by k): torch::avg_pool2d(images, k), equal to
// the bit. Contiguous float32 CPU tensors that need no gradient take a single pass; everything
// else goes to torch::avg_pool2d.
torch::Tensor box_downscale(const torch::Tensor& images, std::int64_t k);

}  // namespace wmfc
