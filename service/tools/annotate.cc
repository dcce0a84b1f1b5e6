#include "service/tools/annotate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace wingman::tools {
namespace {

// Value of the p-th percentile of a 16-bit image, from a subsample of every 4th pixel per axis.
std::uint16_t Percentile16(const cv::Mat& image, double p) {
  std::vector<std::uint16_t> samples;
  samples.reserve(static_cast<size_t>(image.rows / 4 + 1) * (image.cols / 4 + 1));
  for (int y = 0; y < image.rows; y += 4) {
    const auto* row = image.ptr<std::uint16_t>(y);
    for (int x = 0; x < image.cols; x += 4) samples.push_back(row[x]);
  }
  const size_t k = std::min(samples.size() - 1, static_cast<size_t>(p / 100.0 * samples.size()));
  std::nth_element(samples.begin(), samples.begin() + k, samples.end());
  return samples[k];
}

cv::Rect ToPixels(const cv::Rect2f& box) {
  return cv::Rect(static_cast<int>(std::lround(box.x)), static_cast<int>(std::lround(box.y)),
                  std::max(1, static_cast<int>(std::lround(box.width))),
                  std::max(1, static_cast<int>(std::lround(box.height))));
}

bool Finite(const cv::Rect2f& box) {
  return std::isfinite(box.x) && std::isfinite(box.y) && std::isfinite(box.width) &&
         std::isfinite(box.height);
}

}  // namespace

const char* FrameStateName(FrameState state) {
  switch (state) {
    case FrameState::kBeforeInit:
      return "skip";
    case FrameState::kInit:
      return "init";
    case FrameState::kTracking:
      return "tracking";
    case FrameState::kUncertain:
      return "uncertain";
    case FrameState::kLost:
      return "lost";
    case FrameState::kSearching:
      return "searching";
  }
  return "?";
}

cv::Scalar StateColor(FrameState state) {
  switch (state) {
    case FrameState::kInit:
      return cv::Scalar(255, 160, 0);
    case FrameState::kTracking:
      return cv::Scalar(0, 220, 0);
    case FrameState::kUncertain:
      return cv::Scalar(0, 190, 255);
    case FrameState::kLost:
      return cv::Scalar(0, 0, 255);
    case FrameState::kBeforeInit:
    case FrameState::kSearching:
      break;
  }
  return cv::Scalar(200, 200, 200);
}

cv::Mat ToDisplayBgr(const cv::Mat& frame) {
  cv::Mat bgr;
  if (frame.empty()) return bgr;
  if (frame.type() == CV_8UC3) return frame.clone();
  if (frame.type() == CV_8UC1) {
    cv::cvtColor(frame, bgr, cv::COLOR_GRAY2BGR);
    return bgr;
  }
  cv::Mat gray;
  if (frame.type() == CV_16UC1) {
    const double lo = Percentile16(frame, 1.0);
    const double hi = std::max(lo + 1.0, static_cast<double>(Percentile16(frame, 99.5)));
    frame.convertTo(gray, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));  // saturates
  } else {
    cv::Mat one = frame;
    if (frame.channels() > 1) cv::extractChannel(frame, one, 0);
    cv::normalize(one, gray, 0, 255, cv::NORM_MINMAX, CV_8U);
  }
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

void AnnotateFrame(cv::Mat& image, const std::optional<cv::Rect2f>& tracker_box, FrameState state,
                   const std::optional<cv::Rect2f>& ground_truth, const std::string& text) {
  if (ground_truth.has_value() && Finite(*ground_truth)) {
    cv::rectangle(image, ToPixels(*ground_truth), kGroundTruthColor, 1, cv::LINE_8);
  }
  if (tracker_box.has_value() && Finite(*tracker_box)) {
    const int thickness = state == FrameState::kLost ? 1 : 2;
    cv::rectangle(image, ToPixels(*tracker_box), StateColor(state), thickness, cv::LINE_8);
  }
  if (text.empty()) return;
  // Text scaled with the frame width (0.5 at 640 px), on a dark band for legibility.
  const double font_scale = std::max(0.35, image.cols / 1280.0);
  const int thickness = font_scale >= 0.8 ? 2 : 1;
  int baseline = 0;
  const cv::Size size =
      cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font_scale, thickness, &baseline);
  const int pad = 4;
  cv::rectangle(image, cv::Rect(0, 0, std::min(image.cols, size.width + 2 * pad),
                                std::min(image.rows, size.height + baseline + 2 * pad)),
                cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, text, cv::Point(pad, pad + size.height), cv::FONT_HERSHEY_SIMPLEX,
              font_scale, StateColor(state), thickness, cv::LINE_AA);
}

std::vector<int> EvenlySpaced(int num_frames, int count) {
  std::vector<int> indices;
  if (num_frames <= 0 || count <= 0) return indices;
  if (count == 1 || num_frames == 1) return {0};
  for (int k = 0; k < count; ++k) {
    const int i = static_cast<int>(std::lround(k * (num_frames - 1.0) / (count - 1)));
    if (indices.empty() || indices.back() != i) indices.push_back(i);
  }
  return indices;
}

cv::Mat ContactSheet(const std::vector<cv::Mat>& tiles, int columns, int tile_width) {
  if (tiles.empty() || columns < 1 || tile_width < 1) return cv::Mat();
  const int gap = 4;
  const int tile_height = std::max(
      1, static_cast<int>(std::lround(tile_width * tiles[0].rows / double(tiles[0].cols))));
  const int cols = std::min<int>(columns, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + cols - 1) / cols;
  cv::Mat sheet(gap + rows * (tile_height + gap), gap + cols * (tile_width + gap), CV_8UC3,
                cv::Scalar(40, 40, 40));
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int r = static_cast<int>(i) / cols;
    const int c = static_cast<int>(i) % cols;
    cv::Mat roi = sheet(cv::Rect(gap + c * (tile_width + gap), gap + r * (tile_height + gap),
                                 tile_width, tile_height));
    cv::resize(tiles[i], roi, roi.size(), 0, 0, cv::INTER_AREA);
  }
  return sheet;
}

}  // namespace wingman::tools
