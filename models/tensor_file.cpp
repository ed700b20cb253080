#include "models/tensor_file.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <fstream>

#include "core/artifacts.h"
#include "core/errors.h"

namespace wmfc {
namespace fs = std::filesystem;

namespace {

// Beyond this the "header" is surely not one (the safetensors format caps it at 100 MB).
constexpr std::uint64_t kMaxTensorFileHeaderBytes = 100'000'000;

const std::map<std::string, torch::ScalarType>& dtypes() {
  static const std::map<std::string, torch::ScalarType> table{{"F64", torch::kFloat64},
                                                              {"F32", torch::kFloat32},
                                                              {"F16", torch::kFloat16},
                                                              {"BF16", torch::kBFloat16}};
  return table;
}

std::string dtype_name(torch::ScalarType type) {
  for (const auto& [name, t] : dtypes()) {
    if (t == type) return name;
  }
  throw RuntimeError(std::string("write_tensor_file: unsupported dtype ") + c10::toString(type));
}

}  // namespace

TensorFile read_tensor_file(const fs::path& file) {
  auto fail = [&](const std::string& problem) -> DataError {
    return DataError(file.string() + ": not a readable tensor file: " + problem);
  };
  std::ifstream in(file, std::ios::binary);
  if (!in) throw fail("cannot open it");
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  unsigned char size_bytes[8] = {};
  if (file_size < 8 || !in.read(reinterpret_cast<char*>(size_bytes), 8)) {
    throw fail("shorter than its 8-byte header length");
  }
  std::uint64_t header_size = 0;
  for (int i = 7; i >= 0; --i)
    header_size = (header_size << 8) | size_bytes[i];
  if (header_size > kMaxTensorFileHeaderBytes || header_size > file_size - 8) {
    throw fail("header length " + std::to_string(header_size) + " exceeds the file (" +
               std::to_string(file_size) + " bytes)");
  }
  std::string header(header_size, '\0');
  in.read(header.data(), static_cast<std::streamsize>(header_size));
  const std::uint64_t data_start = 8 + header_size, data_size = file_size - data_start;

  TensorFile out;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(header);
  } catch (const nlohmann::json::exception& e) {
    throw fail(std::string("header is not JSON: ") + e.what());
  }
  if (!j.is_object()) throw fail("header is not a JSON object");
  for (const auto& [name, entry] : j.items()) {
    if (name == "__metadata__") {
      if (!entry.is_object()) throw fail("__metadata__ is not an object");
      for (const auto& [key, value] : entry.items()) {
        if (!value.is_string()) throw fail("metadata '" + key + "' is not text");
        out.metadata[key] = value.get<std::string>();
      }
      continue;
    }
    std::string dtype;
    std::vector<std::int64_t> shape;
    std::vector<std::uint64_t> offsets;
    try {
      dtype = entry.at("dtype").get<std::string>();
      shape = entry.at("shape").get<std::vector<std::int64_t>>();
      offsets = entry.at("data_offsets").get<std::vector<std::uint64_t>>();
    } catch (const nlohmann::json::exception& e) {
      throw fail("tensor '" + name + "': " + e.what());
    }
    const auto type = dtypes().find(dtype);
    if (type == dtypes().end()) {
      throw fail("tensor '" + name + "' has dtype " + dtype + " (expected F64, F32, F16 or BF16)");
    }
    std::uint64_t numel = 1;
    for (auto s : shape) {
      if (s < 0) throw fail("tensor '" + name + "' has a negative size");
      numel *= static_cast<std::uint64_t>(s);
    }
    const std::uint64_t bytes = numel * c10::elementSize(type->second);
    if (offsets.size() != 2 || offsets[0] > offsets[1] || offsets[1] > data_size ||
        offsets[1] - offsets[0] != bytes) {
      throw fail("tensor '" + name + "': data_offsets " + entry.at("data_offsets").dump() +
                 " do not hold " + std::to_string(bytes) + " bytes within the " +
                 std::to_string(data_size) + " data bytes");
    }
    torch::Tensor t = torch::empty(shape, torch::TensorOptions().dtype(type->second));
    in.seekg(static_cast<std::streamoff>(data_start + offsets[0]));
    if (!in.read(static_cast<char*>(t.data_ptr()), static_cast<std::streamsize>(bytes))) {
      throw fail("cannot read the data of tensor '" + name + "'");
    }
    out.tensors.emplace(name, std::move(t));
  }
  return out;
}

void write_tensor_file(const fs::path& file, const TensorFile& content) {
  nlohmann::json header = nlohmann::json::object();
  std::vector<torch::Tensor> data;
  std::uint64_t offset = 0;
  for (const auto& [name, tensor] : content.tensors) {
    const torch::Tensor t = tensor.detach().to(torch::kCPU).contiguous();
    const std::uint64_t bytes = static_cast<std::uint64_t>(t.numel()) * t.element_size();
    header[name] = {{"dtype", dtype_name(t.scalar_type())},
                    {"shape", t.sizes().vec()},
                    {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
    data.push_back(t);
  }
  if (!content.metadata.empty()) header["__metadata__"] = content.metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // data 8-byte aligned, as the format advises
  atomic_write_with(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    unsigned char size_bytes[8];
    for (int i = 0; i < 8; ++i)
      size_bytes[i] =
          static_cast<unsigned char>(static_cast<std::uint64_t>(text.size()) >> (8 * i));
    out.write(reinterpret_cast<const char*>(size_bytes), 8);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& t : data)
      out.write(static_cast<const char*>(t.data_ptr()),
                static_cast<std::streamsize>(t.numel() * t.element_size()));
    out.flush();
    if (!out) throw RuntimeError(tmp.string() + ": cannot write the tensor file");
  });
}

}  // namespace wmfc
