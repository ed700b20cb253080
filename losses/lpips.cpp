#include "losses/lpips.h"

#include <torch/serialize.h>

#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "core/artifacts.h"
#include "core/errors.h"
#include "losses/shape_text.h"

namespace wmfc {

namespace {

namespace nn = torch::nn;

constexpr const char* kLpipsKind = "wmfc-lpips-weights";

nn::Conv2d conv(std::int64_t in, std::int64_t out, std::int64_t kernel, std::int64_t stride,
                std::int64_t padding) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding));
}

nn::MaxPool2d max_pool(std::int64_t kernel, std::int64_t stride) {
  return nn::MaxPool2d(nn::MaxPool2dOptions(kernel).stride(stride));
}

}  // namespace

torch::Tensor normalize_channels(const torch::Tensor& features) {
  // LPIPS divides by (‖x‖ + 1e-10); clamping the norm instead keeps the gradient finite where a
  // whole feature vector is zero (common after a ReLU) and differs by < 1e-10 elsewhere.
  return torch::nn::functional::normalize(
      features, torch::nn::functional::NormalizeFuncOptions().p(2).dim(1).eps(1e-10));
}

torch::Tensor lpips_distance(const std::vector<torch::Tensor>& a,
                             const std::vector<torch::Tensor>& b,
                             const std::vector<torch::Tensor>& weights) {
  if (a.size() != b.size() || a.empty() || (!weights.empty() && weights.size() != a.size())) {
    throw RuntimeError(
        "lpips distance: expected the same number of feature maps for both images "
        "(and of weights), got " +
        std::to_string(a.size()) + ", " + std::to_string(b.size()) + " and " +
        std::to_string(weights.size()));
  }
  torch::Tensor total;
  for (std::size_t l = 0; l < a.size(); ++l) {
    if (a[l].dim() != 4 || a[l].sizes() != b[l].sizes()) {
      throw RuntimeError("lpips distance: feature maps " + std::to_string(l) +
                         " differ in shape or are not [B,C,H,W]");
    }
    torch::Tensor diff = (normalize_channels(a[l]) - normalize_channels(b[l])).square();
    if (!weights.empty()) diff = diff * weights[l].view({1, -1, 1, 1});
    const torch::Tensor layer = diff.sum(1).mean(std::vector<std::int64_t>{1, 2});
    total = total.defined() ? total + layer : layer;
  }
  return total;
}

LpipsImpl::LpipsImpl(LpipsOptions options) : options_(std::move(options)) {
  features = nn::Sequential();
  if (options_.net() == "alex") {
    // torchvision.models.alexnet().features; LPIPS taps relu1..relu5.
    features->push_back(conv(3, 64, 11, 4, 2));
    features->push_back(nn::ReLU());
    features->push_back(max_pool(3, 2));
    features->push_back(conv(64, 192, 5, 1, 2));
    features->push_back(nn::ReLU());
    features->push_back(max_pool(3, 2));
    features->push_back(conv(192, 384, 3, 1, 1));
    features->push_back(nn::ReLU());
    features->push_back(conv(384, 256, 3, 1, 1));
    features->push_back(nn::ReLU());
    features->push_back(conv(256, 256, 3, 1, 1));
    features->push_back(nn::ReLU());
    tap_after_ = {1, 4, 7, 9, 11};
    tap_channels_ = {64, 192, 384, 256, 256};
  } else if (options_.net() == "vgg") {
    // torchvision.models.vgg16().features up to relu5_3; LPIPS taps relu1_2 … relu5_3.
    const std::vector<std::vector<std::int64_t>> blocks{
        {64, 64}, {128, 128}, {256, 256, 256}, {512, 512, 512}, {512, 512, 512}};
    std::int64_t in = 3;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      if (b > 0) features->push_back(max_pool(2, 2));
      for (std::int64_t out : blocks[b]) {
        features->push_back(conv(in, out, 3, 1, 1));
        features->push_back(nn::ReLU());
        in = out;
      }
      tap_after_.push_back(static_cast<std::int64_t>(features->size()) - 1);
      tap_channels_.push_back(in);
    }
  } else {
    throw RuntimeError("lpips: unknown net '" + options_.net() + "', expected alex or vgg");
  }
  features = register_module("features", features);
  lin = nn::ModuleList();
  for (std::int64_t channels : tap_channels_) {
    lin->push_back(nn::Conv2d(nn::Conv2dOptions(channels, 1, 1).bias(false)));
  }
  lin = register_module("lin", lin);
}

std::vector<torch::Tensor> LpipsImpl::taps(const torch::Tensor& images) {
  // LPIPS's ScalingLayer: the ImageNet normalisation expressed for inputs in [-1,1].
  const auto opts = images.options();
  const torch::Tensor shift = torch::tensor({-0.030, -0.088, -0.188}, opts).view({1, 3, 1, 1});
  const torch::Tensor scale = torch::tensor({0.458, 0.448, 0.450}, opts).view({1, 3, 1, 1});
  torch::Tensor h = (images - shift) / scale;
  std::vector<torch::Tensor> out;
  std::int64_t index = 0;
  for (auto& layer : *features) {
    h = layer.forward(h);
    if (index == tap_after_[out.size()]) {
      out.push_back(h);
      if (out.size() == tap_after_.size()) break;
    }
    ++index;
  }
  return out;
}

std::vector<torch::Tensor> LpipsImpl::channel_weights() const {
  std::vector<torch::Tensor> out;
  for (const auto& layer : lin->children()) {
    out.push_back(layer->as<nn::Conv2dImpl>()->weight.flatten());
  }
  return out;
}

torch::Tensor LpipsImpl::forward(const torch::Tensor& a, const torch::Tensor& b) {
  return lpips_distance(taps(a), taps(b), channel_weights());
}

void save_lpips_weights(const Lpips& model, const std::filesystem::path& file) {
  c10::impl::GenericDict dict(c10::StringType::get(), c10::AnyType::get());
  dict.insert(std::string("kind"), std::string(kLpipsKind));
  dict.insert(std::string("format_version"), static_cast<std::int64_t>(kLpipsWeightsVersion));
  dict.insert(std::string("net"), model->options().net());
  for (const auto& p : model->named_parameters()) {
    dict.insert(p.key(), p.value().detach().to(torch::kCPU, torch::kFloat32).contiguous());
  }
  const std::vector<char> bytes = torch::pickle_save(c10::IValue(dict));
  atomic_write_with(file, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw RuntimeError("lpips: cannot write " + tmp.string());
  });
}

void load_lpips_weights(Lpips& model, const std::filesystem::path& file) {
  const std::string where = "LPIPS weights " + file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(where + ": cannot open the file");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  c10::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const std::exception& e) {
    throw DataError(where + ": not a torch.save'd file (" + std::string(e.what()).substr(0, 200) +
                    ")");
  }
  if (!value.isGenericDict()) throw DataError(where + ": expected a dict of named tensors");
  std::map<std::string, c10::IValue> entries;
  for (const auto& item : value.toGenericDict()) {
    if (!item.key().isString()) throw DataError(where + ": expected string keys");
    entries[item.key().toStringRef()] = item.value();
  }
  auto text_entry = [&](const std::string& key) {
    auto it = entries.find(key);
    if (it == entries.end() || !it->second.isString()) {
      throw DataError(where + ": missing \"" + key +
                      "\" (not a file written by "
                      "scripts/convert_lpips_weights.py?)");
    }
    return it->second.toStringRef();
  };
  if (text_entry("kind") != kLpipsKind) {
    throw DataError(where + ": kind is '" + text_entry("kind") + "', expected '" + kLpipsKind +
                    "'");
  }
  auto version = entries.find("format_version");
  if (version == entries.end() || !version->second.isInt()) {
    throw DataError(where + ": missing integer \"format_version\"");
  }
  check_format_version(file, "LPIPS weights", static_cast<int>(version->second.toInt()),
                       kLpipsWeightsVersion);
  if (text_entry("net") != model->options().net()) {
    throw DataError(where + ": holds weights for net '" + text_entry("net") + "', expected '" +
                    model->options().net() + "' (loss.perceptual.lpips_net)");
  }
  std::set<std::string> seen{"kind", "format_version", "net"};
  torch::NoGradGuard no_grad;
  for (auto& p : model->named_parameters()) {
    auto it = entries.find(p.key());
    if (it == entries.end() || !it->second.isTensor()) {
      throw DataError(where + ": missing tensor \"" + p.key() + "\"");
    }
    const torch::Tensor t = it->second.toTensor();
    if (t.sizes() != p.value().sizes()) {
      throw DataError(where + ": \"" + p.key() + "\" has shape " + shape_text(t) + ", expected " +
                      shape_text(p.value()));
    }
    p.value().copy_(t.to(p.value().options()));
    seen.insert(p.key());
  }
  for (const auto& [key, unused] : entries) {
    if (!seen.count(key)) throw DataError(where + ": unexpected entry \"" + key + "\"");
  }
  model->eval();
  for (auto& p : model->parameters())
    p.set_requires_grad(false);
}

}  // namespace wmfc
