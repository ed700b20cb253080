#include "models/tokenizer.h"

#include <algorithm>

#include "core/errors.h"

namespace wmfc {
namespace {

std::int64_t nearest_multiple(std::int64_t v, std::int64_t multiple) {
  return std::max(multiple, (v + multiple / 2) / multiple * multiple);
}

}  // namespace

const char* to_string(InferencePrecision precision) {
  return precision == InferencePrecision::kBFloat16 ? "bfloat16" : "float32";
}

void check_tokenizer_size(std::int64_t height, std::int64_t width, const std::string& who,
                          std::int64_t multiple) {
  if (height > 0 && width > 0 && height % multiple == 0 && width % multiple == 0) return;
  const std::string m = std::to_string(multiple);
  throw DataError(who + ": image size " + std::to_string(width) + "x" + std::to_string(height) +
                  " (width x height) is not divisible by " + m +
                  "; use a resolution whose width and height are multiples of " + m + ", e.g. " +
                  std::to_string(nearest_multiple(width, multiple)) + "x" +
                  std::to_string(nearest_multiple(height, multiple)));
}

void check_tokenizer_images(const torch::Tensor& images, const std::string& who,
                            std::int64_t multiple) {
  if (images.dim() != 4 || images.size(1) != 3) {
    throw DataError(who + ": expected images [B,3,H,W], got " + c10::str(images.sizes()));
  }
  check_tokenizer_size(images.size(2), images.size(3), who, multiple);
}

void check_tokenizer_latents(const torch::Tensor& latents, std::int64_t channels,
                             const std::string& who) {
  if (latents.dim() != 4 || latents.size(1) != channels) {
    throw DataError(who + ": expected latents [B," + std::to_string(channels) + ",h,w], got " +
                    c10::str(latents.sizes()));
  }
}

}  // namespace wmfc
