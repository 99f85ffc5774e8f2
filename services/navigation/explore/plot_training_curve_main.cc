// rackscan-plot-training-curve --csv curve.csv --out curve.png
// Draws the training curve of rackscan-train-policy (coverage and mean episode reward against environment
// steps) into a PNG with OpenCV.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace {

constexpr int kWidthPx = 900;
constexpr int kPanelHeightPx = 300;
constexpr int kMarginPx = 60;

struct Row {
  double steps = 0;
  double reward = 0;
  double coverage = 0;
  double collisions = 0;
};

void DrawPanel(cv::Mat& image, int top, const std::vector<Row>& rows, double (*value)(const Row&),
               const std::string& title, const cv::Scalar& color) {
  const cv::Rect frame(kMarginPx, top + 30, kWidthPx - 2 * kMarginPx, kPanelHeightPx - 60);
  cv::rectangle(image, frame, cv::Scalar(0, 0, 0), 1);
  double lo = 1e300;
  double hi = -1e300;
  for (const Row& r : rows) {
    if (std::isfinite(value(r))) {
      lo = std::min(lo, value(r));
      hi = std::max(hi, value(r));
    }
  }
  if (!(hi > lo)) hi = lo + 1.0;
  const double max_steps = std::max(1.0, rows.back().steps);
  std::vector<cv::Point> points;
  for (const Row& r : rows) {
    if (!std::isfinite(value(r))) continue;
    points.emplace_back(frame.x + static_cast<int>(frame.width * r.steps / max_steps),
                        frame.y + frame.height - static_cast<int>(frame.height * (value(r) - lo) / (hi - lo)));
  }
  cv::polylines(image, points, false, color, 2, cv::LINE_AA);
  cv::putText(image, title, cv::Point(kMarginPx, top + 20), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  char label[64];
  std::snprintf(label, sizeof(label), "%.3g", hi);
  cv::putText(image, label, cv::Point(5, frame.y + 10), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
  std::snprintf(label, sizeof(label), "%.3g", lo);
  cv::putText(image, label, cv::Point(5, frame.y + frame.height), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
  std::snprintf(label, sizeof(label), "env steps: 0 .. %.0f", max_steps);
  cv::putText(image, label, cv::Point(frame.x + frame.width - 220, frame.y + frame.height + 18),
              cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv_path;
  std::string out_path;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--csv") csv_path = argv[i + 1];
    else if (flag == "--out") out_path = argv[i + 1];
  }
  if (csv_path.empty() || out_path.empty()) {
    std::cerr << "usage: rackscan-plot-training-curve --csv curve.csv --out curve.png\n";
    return 2;
  }
  std::ifstream csv(csv_path);
  if (!csv) {
    std::cerr << "error: cannot read " << csv_path << "\n";
    return 1;
  }
  std::string line;
  std::getline(csv, line);  // header
  std::vector<Row> rows;
  while (std::getline(csv, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) v.push_back(std::strtod(cell.c_str(), nullptr));
    if (v.size() < 5) {
      std::cerr << "error: malformed row '" << line << "' in " << csv_path << "\n";
      return 1;
    }
    rows.push_back({v[1], v[2], v[3], v[4]});
  }
  if (rows.empty()) {
    std::cerr << "error: " << csv_path << " has no rows\n";
    return 1;
  }
  cv::Mat image(3 * kPanelHeightPx, kWidthPx, CV_8UC3, cv::Scalar(255, 255, 255));
  DrawPanel(image, 0, rows, [](const Row& r) { return r.coverage; },
            "coverage: final fraction of rack faces seen (last 20 episodes)", cv::Scalar(40, 140, 40));
  DrawPanel(image, kPanelHeightPx, rows, [](const Row& r) { return r.reward; },
            "mean episode reward (last 20 episodes)", cv::Scalar(180, 60, 20));
  DrawPanel(image, 2 * kPanelHeightPx, rows, [](const Row& r) { return r.collisions; },
            "collision rate (last 20 episodes)", cv::Scalar(30, 30, 200));
  if (!cv::imwrite(out_path, image)) {
    std::cerr << "error: cannot write " << out_path << "\n";
    return 1;
  }
  std::cerr << "wrote " << out_path << " (" << rows.size() << " iterations)\n";
  return 0;
}
