#include "services/inventory_mapping/detection/builtin/builtin_model.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include "absl/strings/str_cat.h"

namespace rackscan::detection::builtin {
namespace {

constexpr char kMagic[4] = {'R', 'S', 'B', 'D'};
constexpr uint32_t kFormatVersion = 1;
constexpr uint32_t kMaxNameLength = 256;
constexpr uint32_t kMaxRank = 8;
// Logit of the heatmap prior (CenterNet): sigmoid(-2.19) = 0.1.
constexpr double kHeatmapPriorLogit = -2.19;
// ImageNet-style per-channel normalisation of the RGB input.
constexpr float kInputMean[3] = {0.45f, 0.45f, 0.45f};
constexpr float kInputStd[3] = {0.25f, 0.25f, 0.25f};

// Appends conv 3x3 (no bias) + batch norm + ReLU to `seq`.
void AddConvBnRelu(torch::nn::Sequential& seq, int in_channels, int out_channels, int stride) {
  seq->push_back(
      torch::nn::Conv2d(torch::nn::Conv2dOptions(in_channels, out_channels, 3).stride(stride).padding(1).bias(false)));
  seq->push_back(torch::nn::BatchNorm2d(out_channels));
  seq->push_back(torch::nn::ReLU(torch::nn::ReLUOptions().inplace(true)));
}

// A chain of conv blocks: (channels[i] -> channels[i + 1], strides[i]).
torch::nn::Sequential ConvChain(const std::vector<int>& channels, const std::vector<int>& strides) {
  torch::nn::Sequential seq;
  for (size_t i = 0; i < strides.size(); ++i) AddConvBnRelu(seq, channels[i], channels[i + 1], strides[i]);
  return seq;
}

// Every named tensor (parameters and buffers) of the net, in a stable order.
std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(BoxNet& net) {
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
  for (const auto& item : net->named_parameters(/*recurse=*/true)) tensors.emplace_back(item.key(), item.value());
  for (const auto& item : net->named_buffers(/*recurse=*/true)) tensors.emplace_back(item.key(), item.value());
  return tensors;
}

}  // namespace

BoxNetImpl::BoxNetImpl() {
  stem_ = register_module("stem", ConvChain({3, 16, 20, 20}, {2, 2, 1}));
  stage8_ = register_module("stage8", ConvChain({20, 40, 40}, {2, 1}));
  stage16_ = register_module("stage16", ConvChain({40, 56, 56}, {2, 1}));
  stage32_ = register_module("stage32", ConvChain({56, 72, 72}, {2, 1}));
  lateral32_ = register_module("lateral32", torch::nn::Conv2d(torch::nn::Conv2dOptions(72, 56, 1)));
  merge16_ = register_module("merge16", ConvChain({56, 56}, {1}));
  lateral16_ = register_module("lateral16", torch::nn::Conv2d(torch::nn::Conv2dOptions(56, 40, 1)));
  merge8_ = register_module("merge8", ConvChain({40, 40}, {1}));
  lateral8_ = register_module("lateral8", torch::nn::Conv2d(torch::nn::Conv2dOptions(40, 20, 1)));
  merge4_ = register_module("merge4", ConvChain({20, 32}, {1}));
  head_ = register_module("head", torch::nn::Conv2d(torch::nn::Conv2dOptions(32, kNetOutputChannels, 1)));
  torch::NoGradGuard no_grad;
  head_->bias.zero_();
  head_->bias[kHeatmapChannel].fill_(kHeatmapPriorLogit);
}

torch::Tensor BoxNetImpl::forward(torch::Tensor x) {
  const torch::Tensor mean = torch::tensor({kInputMean[0], kInputMean[1], kInputMean[2]}).view({1, 3, 1, 1});
  const torch::Tensor stddev = torch::tensor({kInputStd[0], kInputStd[1], kInputStd[2]}).view({1, 3, 1, 1});
  x = (x - mean) / stddev;
  const torch::Tensor c4 = stem_->forward(x);
  const torch::Tensor c8 = stage8_->forward(c4);
  const torch::Tensor c16 = stage16_->forward(c8);
  const torch::Tensor c32 = stage32_->forward(c16);
  namespace F = torch::nn::functional;
  const auto upsample_to = [](const torch::Tensor& t, const torch::Tensor& like) {
    return F::interpolate(t, F::InterpolateFuncOptions()
                                 .size(std::vector<int64_t>{like.size(2), like.size(3)})
                                 .mode(torch::kNearest));
  };
  torch::Tensor p16 = merge16_->forward(c16 + upsample_to(lateral32_->forward(c32), c16));
  torch::Tensor p8 = merge8_->forward(c8 + upsample_to(lateral16_->forward(p16), c8));
  torch::Tensor p4 = merge4_->forward(c4 + upsample_to(lateral8_->forward(p8), c4));
  return head_->forward(p4);
}

absl::Status SaveBoxNetWeights(BoxNet& net, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat("cannot write weights file '", path, "'"));
  const auto tensors = NamedTensors(net);
  const auto write_u32 = [&out](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), sizeof(v)); };
  out.write(kMagic, sizeof(kMagic));
  write_u32(kFormatVersion);
  write_u32(static_cast<uint32_t>(tensors.size()));
  for (const auto& [name, tensor] : tensors) {
    write_u32(static_cast<uint32_t>(name.size()));
    out.write(name.data(), static_cast<std::streamsize>(name.size()));
    write_u32(static_cast<uint32_t>(tensor.dim()));
    for (int64_t d = 0; d < tensor.dim(); ++d) {
      const int64_t size = tensor.size(d);
      out.write(reinterpret_cast<const char*>(&size), sizeof(size));
    }
    const torch::Tensor data = tensor.detach().to(torch::kFloat32).contiguous();
    out.write(reinterpret_cast<const char*>(data.data_ptr<float>()),
              static_cast<std::streamsize>(data.numel() * sizeof(float)));
  }
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("failed writing weights file '", path, "'"));
  return absl::OkStatus();
}

absl::Status LoadBoxNetWeights(const std::string& path, BoxNet& net) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) {
    return absl::NotFoundError(absl::StrCat("builtin detector weights file '", path, "' does not exist"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open builtin detector weights file '", path, "'"));
  const auto bad = [&path](const std::string& why) {
    return absl::InvalidArgumentError(
        absl::StrCat("'", path, "' is not a valid builtin detector weights file: ", why,
                     " (write one with rackscan-train-detector)"));
  };
  const auto read_u32 = [&in](uint32_t* v) { return static_cast<bool>(in.read(reinterpret_cast<char*>(v), sizeof(*v))); };
  char magic[4] = {};
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return bad("it does not start with the RSBD magic");
  }
  uint32_t version = 0;
  uint32_t count = 0;
  if (!read_u32(&version) || !read_u32(&count)) return bad("truncated header");
  if (version != kFormatVersion) return bad(absl::StrCat("format version ", version, ", expected ", kFormatVersion));

  std::map<std::string, torch::Tensor> expected;
  for (auto& [name, tensor] : NamedTensors(net)) expected.emplace(name, tensor);
  if (count != expected.size()) {
    return bad(absl::StrCat("it holds ", count, " tensors, the net has ", expected.size()));
  }
  std::map<std::string, torch::Tensor> loaded;
  for (uint32_t i = 0; i < count; ++i) {
    uint32_t name_length = 0;
    if (!read_u32(&name_length) || name_length == 0 || name_length > kMaxNameLength) {
      return bad(absl::StrCat("bad name of tensor ", i));
    }
    std::string name(name_length, '\0');
    uint32_t rank = 0;
    if (!in.read(name.data(), name_length) || !read_u32(&rank) || rank > kMaxRank) {
      return bad(absl::StrCat("truncated or bad header of tensor ", i));
    }
    auto it = expected.find(name);
    if (it == expected.end()) return bad(absl::StrCat("unexpected tensor '", name, "'"));
    if (loaded.count(name) != 0) return bad(absl::StrCat("tensor '", name, "' appears twice"));
    std::vector<int64_t> dims(rank);
    for (uint32_t d = 0; d < rank; ++d) {
      if (!in.read(reinterpret_cast<char*>(&dims[d]), sizeof(int64_t))) return bad("truncated tensor shape");
    }
    if (dims != it->second.sizes().vec()) return bad(absl::StrCat("tensor '", name, "' has the wrong shape"));
    torch::Tensor data = torch::empty(dims, torch::kFloat32);
    if (!in.read(reinterpret_cast<char*>(data.data_ptr<float>()),
                 static_cast<std::streamsize>(data.numel() * sizeof(float)))) {
      return bad(absl::StrCat("tensor '", name, "' is truncated"));
    }
    if (!torch::isfinite(data).all().item<bool>()) return bad(absl::StrCat("tensor '", name, "' is not finite"));
    loaded.emplace(name, std::move(data));
  }
  if (in.peek() != std::char_traits<char>::eof()) return bad("trailing bytes after the last tensor");
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : expected) tensor.copy_(loaded.at(name).to(tensor.dtype()));
  return absl::OkStatus();
}

}  // namespace rackscan::detection::builtin
