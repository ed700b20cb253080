// "[2,3,144,256]" for error messages ("(missing)" for an undefined tensor).
#pragma once

#include <torch/torch.h>

#include <string>

namespace wmfc {

inline std::string shape_text(const torch::Tensor& t) {
  if (!t.defined()) return "(missing)";
  std::string out = "[";
  for (std::int64_t i = 0; i < t.dim(); ++i)
    out += (i ? "," : "") + std::to_string(t.size(i));
  return out + "]";
}

}  // namespace wmfc
