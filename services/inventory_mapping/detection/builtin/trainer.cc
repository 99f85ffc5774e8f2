#include "services/inventory_mapping/detection/builtin/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <torch/torch.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "services/inventory_mapping/detection/box_matching.h"
#include "services/inventory_mapping/detection/builtin/box_decoding.h"
#include "services/inventory_mapping/detection/builtin/builtin_model.h"
#include "services/inventory_mapping/detection/builtin/sim_frames.h"

namespace rackscan::detection::builtin {
namespace {

constexpr uint64_t kFirstTrainingSeed = 1000;  // seeds 1..999 are for scoring only
constexpr double kMinLearningRateFraction = 0.05;
constexpr double kFocalAlpha = 2.0;
constexpr double kFocalBeta = 4.0;
constexpr double kSizeLossWeight = 1.0;
constexpr double kOffsetLossWeight = 1.0;
constexpr double kProbabilityClamp = 1e-4;
// Gaussian spread of a centre peak: this fraction of the box width / height, at least kMinSigmaCells.
constexpr double kSigmaFraction = 0.15;
constexpr double kMinSigmaCells = 0.5;
constexpr float kPositiveMaskThreshold = 0.05f;  // heat above this stays in the loss even inside ignore boxes
constexpr double kBrightnessJitter = 0.25;       // gain in [1 - j, 1 + j]
constexpr double kOffsetJitter = 0.08;           // added in [-j, j] (intensity units of [0, 1])
constexpr double kValidationConfidence = 0.35;
constexpr double kValidationIou = 0.5;
constexpr double kValidationNmsIou = 0.5;
constexpr int kValidationMaxDetections = 100;
// Training runs on random crops of the net input (the net is fully convolutional): crop size in net-input
// pixels (multiples of 32, the coarsest stride), large enough to hold the nearest boxes whole. A box cut by the crop stays a positive when at least
// kMinCroppedAreaFraction of its area is inside, else it becomes an ignore region.
constexpr int kCropWidthPx = 256;
constexpr int kCropHeightPx = 192;
constexpr double kMinCroppedAreaFraction = 0.6;

// One frame as stored for training: the net input image and boxes in net-input pixels.
struct Sample {
  torch::Tensor rgb;  // 3 x H x W uint8
  std::vector<Detection> truth;
  std::vector<Detection> ignore;
};

sim::WarehousePreset PresetForSeed(uint64_t seed) {
  switch (seed % 3) {
    case 0:
      return sim::WarehousePreset::kSmall;
    case 1:
      return sim::WarehousePreset::kMedium;
    default:
      return sim::WarehousePreset::kLarge;
  }
}

Sample ToSample(const LabelledFrame& frame) {
  cv::Mat resized;
  cv::resize(frame.bgr, resized, cv::Size(kNetInputWidthPx, kNetInputHeightPx), 0, 0, cv::INTER_AREA);
  cv::cvtColor(resized, resized, cv::COLOR_BGR2RGB);
  Sample sample;
  sample.rgb = torch::from_blob(resized.data, {resized.rows, resized.cols, 3}, torch::kUInt8).permute({2, 0, 1}).clone();
  const float sx = static_cast<float>(kNetInputWidthPx) / static_cast<float>(frame.bgr.cols);
  const float sy = static_cast<float>(kNetInputHeightPx) / static_cast<float>(frame.bgr.rows);
  const auto scale = [sx, sy](Detection d) {
    d.x_min *= sx;
    d.x_max *= sx;
    d.y_min *= sy;
    d.y_max *= sy;
    return d;
  };
  for (const Detection& d : frame.truth) sample.truth.push_back(scale(d));
  for (const Detection& d : frame.ignore) sample.ignore.push_back(scale(d));
  return sample;
}

// Renders the frames of seeds [first, last] with `threads` workers; frames[i] of seed first + i.
absl::StatusOr<std::vector<std::vector<Sample>>> RenderSeeds(uint64_t first, uint64_t last, int frames_per_seed,
                                                              int threads) {
  const size_t count = static_cast<size_t>(last - first + 1);
  std::vector<std::vector<Sample>> out(count);
  std::vector<absl::Status> statuses(count);
  std::mutex mutex;
  size_t next = 0;
  size_t done = 0;
  const auto worker = [&]() {
    while (true) {
      size_t i = 0;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (next >= count) return;
        i = next++;
      }
      SimFrameOptions options;
      options.seed = first + i;
      options.warehouse = PresetForSeed(options.seed);
      absl::StatusOr<std::vector<LabelledFrame>> frames = RenderLabelledFrames(options, frames_per_seed);
      if (!frames.ok()) {
        statuses[i] = frames.status();
        continue;
      }
      for (const LabelledFrame& frame : *frames) out[i].push_back(ToSample(frame));
      std::lock_guard<std::mutex> lock(mutex);
      ++done;
      std::cerr << "rendered seed " << options.seed << " (" << done << "/" << count << ")\n";
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  for (const absl::Status& status : statuses) {
    if (!status.ok()) return status;
  }
  return out;
}

// Boxes of `boxes` moved into the crop at (x0, y0) of kCropWidthPx x kCropHeightPx, clipped; boxes mostly
// outside go to `ignore` (when given) or are dropped.
void CropBoxes(const std::vector<Detection>& boxes, int x0, int y0, std::vector<Detection>* kept,
               std::vector<Detection>* ignore) {
  for (Detection d : boxes) {
    const float area = d.Width() * d.Height();
    d.x_min = std::clamp(d.x_min - x0, 0.0f, static_cast<float>(kCropWidthPx));
    d.x_max = std::clamp(d.x_max - x0, 0.0f, static_cast<float>(kCropWidthPx));
    d.y_min = std::clamp(d.y_min - y0, 0.0f, static_cast<float>(kCropHeightPx));
    d.y_max = std::clamp(d.y_max - y0, 0.0f, static_cast<float>(kCropHeightPx));
    if (d.Width() <= 0.0f || d.Height() <= 0.0f) continue;
    if (ignore == nullptr || d.Width() * d.Height() >= kMinCroppedAreaFraction * area) {
      kept->push_back(d);
    } else {
      ignore->push_back(d);
    }
  }
}

// Writes the CenterNet targets of one crop (boxes in crop pixels, already flipped) into batch row b.
void EncodeTargets(const std::vector<Detection>& truth, const std::vector<Detection>& ignore, int64_t b,
                   torch::Tensor& heat, torch::Tensor& heat_mask, torch::Tensor& size, torch::Tensor& offset,
                   torch::Tensor& reg_mask) {
  const int out_w = static_cast<int>(heat.size(3));
  const int out_h = static_cast<int>(heat.size(2));
  auto h = heat.accessor<float, 4>();
  auto hm = heat_mask.accessor<float, 4>();
  auto sz = size.accessor<float, 4>();
  auto off = offset.accessor<float, 4>();
  auto rm = reg_mask.accessor<float, 4>();
  const float stride = static_cast<float>(kNetStridePx);
  for (const Detection& d : ignore) {
    const int c0 = std::clamp(static_cast<int>(std::floor(d.x_min / stride)), 0, out_w - 1);
    const int c1 = std::clamp(static_cast<int>(std::ceil(d.x_max / stride)) - 1, 0, out_w - 1);
    const int r0 = std::clamp(static_cast<int>(std::floor(d.y_min / stride)), 0, out_h - 1);
    const int r1 = std::clamp(static_cast<int>(std::ceil(d.y_max / stride)) - 1, 0, out_h - 1);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) hm[b][0][r][c] = 0.0f;
    }
  }
  for (const Detection& d : truth) {
    const double w = d.Width() / stride;
    const double hh = d.Height() / stride;
    if (w <= 0.0 || hh <= 0.0) continue;
    const double cx = 0.5 * (d.x_min + d.x_max) / stride;
    const double cy = 0.5 * (d.y_min + d.y_max) / stride;
    const int ci = std::clamp(static_cast<int>(std::floor(cx)), 0, out_w - 1);
    const int cj = std::clamp(static_cast<int>(std::floor(cy)), 0, out_h - 1);
    const double sigma_x = std::max(kMinSigmaCells, kSigmaFraction * w);
    const double sigma_y = std::max(kMinSigmaCells, kSigmaFraction * hh);
    const int rx = static_cast<int>(std::ceil(3.0 * sigma_x));
    const int ry = static_cast<int>(std::ceil(3.0 * sigma_y));
    for (int r = std::max(0, cj - ry); r <= std::min(out_h - 1, cj + ry); ++r) {
      for (int c = std::max(0, ci - rx); c <= std::min(out_w - 1, ci + rx); ++c) {
        const double dx = c - ci;
        const double dy = r - cj;
        const float g =
            static_cast<float>(std::exp(-(dx * dx) / (2 * sigma_x * sigma_x) - (dy * dy) / (2 * sigma_y * sigma_y)));
        h[b][0][r][c] = std::max(h[b][0][r][c], g);
      }
    }
    h[b][0][cj][ci] = 1.0f;
    sz[b][0][cj][ci] = static_cast<float>(std::log(w));
    sz[b][1][cj][ci] = static_cast<float>(std::log(hh));
    off[b][0][cj][ci] = static_cast<float>(cx - ci);
    off[b][1][cj][ci] = static_cast<float>(cy - cj);
    rm[b][0][cj][ci] = 1.0f;
  }
  for (int r = 0; r < out_h; ++r) {
    for (int c = 0; c < out_w; ++c) {
      if (h[b][0][r][c] > kPositiveMaskThreshold) hm[b][0][r][c] = 1.0f;
    }
  }
}

struct Losses {
  torch::Tensor total, focal, size, offset;
};

Losses ComputeLoss(const torch::Tensor& output, const torch::Tensor& heat, const torch::Tensor& heat_mask,
                   const torch::Tensor& size, const torch::Tensor& offset, const torch::Tensor& reg_mask) {
  const torch::Tensor logit = output.narrow(1, kHeatmapChannel, 1);
  const torch::Tensor p = torch::sigmoid(logit).clamp(kProbabilityClamp, 1.0 - kProbabilityClamp);
  const torch::Tensor pos = (heat == 1.0f).to(torch::kFloat32);
  const torch::Tensor neg = (1.0 - pos) * heat_mask;
  const torch::Tensor pos_loss = torch::log(p) * torch::pow(1.0 - p, kFocalAlpha) * pos;
  const torch::Tensor neg_loss = torch::log(1.0 - p) * torch::pow(p, kFocalAlpha) * torch::pow(1.0 - heat, kFocalBeta) * neg;
  const torch::Tensor num_pos = pos.sum().clamp_min(1.0);
  Losses losses;
  losses.focal = -(pos_loss.sum() + neg_loss.sum()) / num_pos;
  const torch::Tensor num_reg = reg_mask.sum().clamp_min(1.0);
  losses.size = (torch::abs(output.narrow(1, kSizeChannel, 2) - size) * reg_mask).sum() / num_reg;
  losses.offset = (torch::abs(torch::sigmoid(output.narrow(1, kOffsetChannel, 2)) - offset) * reg_mask).sum() / num_reg;
  losses.total = losses.focal + kSizeLossWeight * losses.size + kOffsetLossWeight * losses.offset;
  return losses;
}

// Precision / recall of the net on held-out samples (eval mode; restores train mode).
MatchResult Validate(BoxNet& net, const std::vector<Sample>& samples) {
  net->eval();
  torch::NoGradGuard no_grad;
  MatchResult total;
  DecodeOptions decode;
  decode.confidence_threshold = static_cast<float>(kValidationConfidence);
  decode.nms_iou_threshold = static_cast<float>(kValidationNmsIou);
  decode.max_detections = kValidationMaxDetections;
  decode.image_width_px = kNetInputWidthPx;
  decode.image_height_px = kNetInputHeightPx;
  for (const Sample& s : samples) {
    const torch::Tensor input = s.rgb.unsqueeze(0).to(torch::kFloat32).div(255.0);
    const std::vector<Detection> detections = DecodeBoxes(net->forward(input), decode);
    const MatchResult m = MatchDetections(detections, s.truth, s.ignore, kValidationIou);
    total.true_positives += m.true_positives;
    total.false_positives += m.false_positives;
    total.false_negatives += m.false_negatives;
    total.ignored += m.ignored;
  }
  net->train();
  return total;
}

}  // namespace

absl::Status TrainBoxDetector(const TrainOptions& options) {
  if (options.out_path.empty()) return absl::InvalidArgumentError("--out is required");
  if (options.first_seed < kFirstTrainingSeed || options.last_seed < options.first_seed) {
    return absl::InvalidArgumentError(
        absl::StrCat("training seeds must be a range A-B with 1000 <= A <= B (seeds 1..999 are for scoring), got ",
                     options.first_seed, "-", options.last_seed));
  }
  const int num_seeds = static_cast<int>(options.last_seed - options.first_seed + 1);
  if (options.validation_seeds < 1 || options.validation_seeds >= num_seeds) {
    return absl::InvalidArgumentError("need at least validation_seeds + 1 training seeds");
  }
  if (options.frames < num_seeds) return absl::InvalidArgumentError("--frames must be at least the number of seeds");
  if (options.epochs < 1 || options.batch_size < 1 || options.threads < 1 || !(options.learning_rate > 0)) {
    return absl::InvalidArgumentError("epochs, batch size, threads and learning rate must be positive");
  }
  std::string log_path = options.log_path;
  if (log_path.empty()) log_path = std::filesystem::path(options.out_path).replace_extension(".csv").string();

  torch::set_num_threads(options.threads);
  torch::manual_seed(options.seed);
  const int frames_per_seed = (options.frames + num_seeds - 1) / num_seeds;
  const auto render_start = std::chrono::steady_clock::now();
  absl::StatusOr<std::vector<std::vector<Sample>>> rendered =
      RenderSeeds(options.first_seed, options.last_seed, frames_per_seed, options.threads);
  if (!rendered.ok()) return rendered.status();
  const double render_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
  std::vector<Sample> train;
  std::vector<Sample> validation;
  size_t train_boxes = 0;
  for (int i = 0; i < num_seeds; ++i) {
    for (Sample& s : (*rendered)[static_cast<size_t>(i)]) {
      if (i >= num_seeds - options.validation_seeds) {
        validation.push_back(std::move(s));
      } else {
        train_boxes += s.truth.size();
        train.push_back(std::move(s));
      }
    }
  }
  std::cerr << absl::StrFormat("rendered %d training frames (%d positive boxes) and %d validation frames in %.1f s\n",
                               train.size(), train_boxes, validation.size(), render_s);

  BoxNet net;
  if (!options.init_weights_path.empty()) {
    if (absl::Status status = LoadBoxNetWeights(options.init_weights_path, net); !status.ok()) return status;
    std::cerr << "starting from weights " << options.init_weights_path << "\n";
  }
  net->train();
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(options.learning_rate));
  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int64_t steps_per_epoch = static_cast<int64_t>(train.size()) / options.batch_size;
  const int64_t total_steps = steps_per_epoch * options.epochs;
  std::ofstream log(log_path, std::ios::trunc);
  if (!log) return absl::InternalError(absl::StrCat("cannot write log '", log_path, "'"));
  log << "epoch,step,train_seconds,learning_rate,loss,focal,size,offset,val_precision,val_recall,val_f1,saved\n";
  double best_f1 = -1.0;
  int64_t step = 0;
  const auto train_start = std::chrono::steady_clock::now();
  const std::string tmp_path = options.out_path + ".tmp";
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    std::vector<size_t> order(train.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), random);
    double sum_loss = 0, sum_focal = 0, sum_size = 0, sum_offset = 0;
    double lr = options.learning_rate;
    bool out_of_time = false;
    for (int64_t k = 0; k < steps_per_epoch; ++k, ++step) {
      const double progress = static_cast<double>(step) / static_cast<double>(std::max<int64_t>(1, total_steps));
      lr = options.learning_rate *
           (kMinLearningRateFraction + (1.0 - kMinLearningRateFraction) * 0.5 * (1.0 + std::cos(M_PI * progress)));
      for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
      const int64_t b_size = options.batch_size;
      constexpr int kCropOutW = kCropWidthPx / kNetStridePx;
      constexpr int kCropOutH = kCropHeightPx / kNetStridePx;
      torch::Tensor input = torch::empty({b_size, 3, kCropHeightPx, kCropWidthPx});
      torch::Tensor heat = torch::zeros({b_size, 1, kCropOutH, kCropOutW});
      torch::Tensor heat_mask = torch::ones({b_size, 1, kCropOutH, kCropOutW});
      torch::Tensor size = torch::zeros({b_size, 2, kCropOutH, kCropOutW});
      torch::Tensor offset = torch::zeros({b_size, 2, kCropOutH, kCropOutW});
      torch::Tensor reg_mask = torch::zeros({b_size, 1, kCropOutH, kCropOutW});
      for (int64_t b = 0; b < b_size; ++b) {
        const Sample& s = train[order[static_cast<size_t>(k * b_size + b)]];
        const bool flip = unit(random) < 0.5;
        const double gain = 1.0 + kBrightnessJitter * (2.0 * unit(random) - 1.0);
        const double shift = kOffsetJitter * (2.0 * unit(random) - 1.0);
        const int x0 = static_cast<int>(unit(random) * (kNetInputWidthPx - kCropWidthPx + 1)) & ~(kNetStridePx - 1);
        const int y0 = static_cast<int>(unit(random) * (kNetInputHeightPx - kCropHeightPx + 1)) & ~(kNetStridePx - 1);
        torch::Tensor image = s.rgb.narrow(1, y0, kCropHeightPx).narrow(2, x0, kCropWidthPx).to(torch::kFloat32).div(255.0);
        std::vector<Detection> truth;
        std::vector<Detection> ignore;
        CropBoxes(s.truth, x0, y0, &truth, &ignore);
        CropBoxes(s.ignore, x0, y0, &ignore, nullptr);
        if (flip) {
          image = image.flip({2});
          for (std::vector<Detection>* boxes : {&truth, &ignore}) {
            for (Detection& d : *boxes) {
              const float x_min = static_cast<float>(kCropWidthPx) - d.x_max;
              d.x_max = static_cast<float>(kCropWidthPx) - d.x_min;
              d.x_min = x_min;
            }
          }
        }
        input[b] = (image * gain + shift).clamp(0.0, 1.0);
        EncodeTargets(truth, ignore, b, heat, heat_mask, size, offset, reg_mask);
      }
      const torch::Tensor output = net->forward(input);
      const Losses losses = ComputeLoss(output, heat, heat_mask, size, offset, reg_mask);
      optimizer.zero_grad();
      losses.total.backward();
      optimizer.step();
      sum_loss += losses.total.item<double>();
      sum_focal += losses.focal.item<double>();
      sum_size += losses.size.item<double>();
      sum_offset += losses.offset.item<double>();
      const double elapsed_min =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - train_start).count() / 60.0;
      if ((step + 1) % 20 == 0) {
        std::cerr << absl::StrFormat("epoch %d step %d/%d loss %.4f (%.1f min)\n", epoch, step + 1, total_steps,
                                     losses.total.item<double>(), elapsed_min);
      }
      if (options.max_train_minutes > 0 && elapsed_min > options.max_train_minutes) {
        out_of_time = true;
        ++step;
        break;
      }
    }
    const MatchResult val = Validate(net, validation);
    const double p = val.Precision();
    const double r = val.Recall();
    const double f1 = p + r > 0 ? 2 * p * r / (p + r) : 0.0;
    bool saved = false;
    if (f1 > best_f1) {
      best_f1 = f1;
      if (absl::Status status = SaveBoxNetWeights(net, tmp_path); !status.ok()) return status;
      std::filesystem::rename(tmp_path, options.out_path);
      saved = true;
    }
    const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - train_start).count();
    const double n = static_cast<double>(std::max<int64_t>(1, steps_per_epoch));
    log << absl::StrFormat("%d,%d,%.1f,%.6f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%d\n", epoch, step, train_s, lr,
                           sum_loss / n, sum_focal / n, sum_size / n, sum_offset / n, p, r, f1, saved ? 1 : 0);
    log.flush();
    std::cerr << absl::StrFormat("epoch %d done: loss %.4f, validation P %.3f R %.3f F1 %.3f%s (%.1f min)\n", epoch,
                                 sum_loss / n, p, r, f1, saved ? " (saved)" : "", train_s / 60.0);
    if (out_of_time) {
      std::cerr << "stopping: --max-train-minutes reached\n";
      break;
    }
  }
  return absl::OkStatus();
}

}  // namespace rackscan::detection::builtin
