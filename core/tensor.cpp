#include "core/tensor.h"

#include <torch/torch.h>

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

torch::Tensor bytes_to_unit(const torch::Tensor& bytes) {
  return bytes.to(torch::kFloat32).div(127.5).sub(1.0);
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

}  // namespace wmfc
