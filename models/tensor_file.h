// Named tensors in the safetensors layout (https://huggingface.co/docs/safetensors): an 8-byte
// little-endian header length N, N bytes of JSON {"name": {"dtype": "F32", "shape": [..],
// "data_offsets": [begin, end]}, ..., "__metadata__": {"key": "text", ...}}, then the raw
// little-endian data. Any PyTorch (or none: json + struct) writes it, so it carries weights from
// a newer PyTorch to LibTorch 1.13 (scripts/convert_cosmos.py, docs/models.md).
#pragma once

#include <torch/types.h>

#include <filesystem>
#include <map>
#include <string>

namespace wmfc {

struct TensorFile {
  std::map<std::string, torch::Tensor> tensors;  // CPU, contiguous, in the stored dtype
  std::map<std::string, std::string> metadata;   // "__metadata__"
};

// Reads every tensor of dtype F64, F32, F16 or BF16. DataError "<file>: not a readable tensor
// file: <problem>" when it is missing, truncated, its header is not such JSON, a dtype is
// another, or a tensor's bytes lie outside the data or do not match its shape.
TensorFile read_tensor_file(const std::filesystem::path& file);

// Writes `content` atomically (parent folders created); tensors in their own dtype (one of the
// four), names in sorted order, data in that order.
void write_tensor_file(const std::filesystem::path& file, const TensorFile& content);

}  // namespace wmfc
