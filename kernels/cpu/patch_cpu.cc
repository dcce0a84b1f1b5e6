#include "kernels/cpu/patch_cpu.h"

#include <algorithm>
#include <cmath>

namespace wingman::kernels::cpu {
namespace {

inline int Clamp(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// Gray value of frame pixel (x, y), both already clamped.
inline float GrayAt(const cv::Mat& frame, int x, int y) {
  switch (frame.type()) {
    case CV_8UC1:
      return frame.ptr<std::uint8_t>(y)[x];
    case CV_8UC3: {
      const std::uint8_t* p = frame.ptr<std::uint8_t>(y) + 3 * x;
      return 0.114f * p[0] + 0.587f * p[1] + 0.299f * p[2];
    }
    default:  // CV_16UC1
      return frame.ptr<std::uint16_t>(y)[x] * (1.f / 256.f);
  }
}

}  // namespace

void ExtractRegion(const cv::Mat& frame, const cv::Rect& rect, int k, bool with_color,
                   SourceRegion* out) {
  CV_Assert(!frame.empty() && k >= 1);
  CV_Assert(frame.type() == CV_8UC1 || frame.type() == CV_8UC3 || frame.type() == CV_16UC1);
  const int rows = std::max(1, (rect.height + k - 1) / k);
  const int cols = std::max(1, (rect.width + k - 1) / k);
  out->origin = rect.tl();
  out->decimation = k;
  out->gray.create(rows, cols, CV_32FC1);
  const int max_x = frame.cols - 1;
  const int max_y = frame.rows - 1;
  // Clamped column indices of every frame column the region touches.
  std::vector<int> xs(static_cast<size_t>(cols) * k);
  for (int i = 0; i < cols * k; ++i) xs[i] = Clamp(rect.x + i, 0, max_x);
  if (with_color && frame.type() == CV_8UC3) {
    out->color.create(rows, cols, CV_32FC3);
    const float inv = 1.f / static_cast<float>(k * k);
    std::vector<float> acc(3 * static_cast<size_t>(cols));
    for (int r = 0; r < rows; ++r) {
      std::fill(acc.begin(), acc.end(), 0.f);
      for (int dy = 0; dy < k; ++dy) {
        const std::uint8_t* src = frame.ptr<std::uint8_t>(Clamp(rect.y + r * k + dy, 0, max_y));
        for (int c = 0; c < cols; ++c) {
          for (int dx = 0; dx < k; ++dx) {
            const std::uint8_t* p = src + 3 * xs[c * k + dx];
            acc[3 * c] += p[0];
            acc[3 * c + 1] += p[1];
            acc[3 * c + 2] += p[2];
          }
        }
      }
      float* dst = out->color.ptr<float>(r);
      for (int c = 0; c < 3 * cols; ++c) dst[c] = acc[c] * inv;
    }
  } else {
    out->color.release();
  }

  if (k == 1) {
    for (int r = 0; r < rows; ++r) {
      const int y = Clamp(rect.y + r, 0, max_y);
      float* dst = out->gray.ptr<float>(r);
      if (frame.type() == CV_8UC1) {
        const std::uint8_t* src = frame.ptr<std::uint8_t>(y);
        for (int c = 0; c < cols; ++c) dst[c] = src[xs[c]];
      } else if (frame.type() == CV_8UC3) {
        const std::uint8_t* src = frame.ptr<std::uint8_t>(y);
        for (int c = 0; c < cols; ++c) {
          const std::uint8_t* p = src + 3 * xs[c];
          dst[c] = 0.114f * p[0] + 0.587f * p[1] + 0.299f * p[2];
        }
      } else {
        const std::uint16_t* src = frame.ptr<std::uint16_t>(y);
        for (int c = 0; c < cols; ++c) dst[c] = src[xs[c]] * (1.f / 256.f);
      }
    }
    return;
  }

  const float inv = 1.f / static_cast<float>(k * k);
  std::vector<float> acc(cols);
  for (int r = 0; r < rows; ++r) {
    std::fill(acc.begin(), acc.end(), 0.f);
    for (int dy = 0; dy < k; ++dy) {
      const int y = Clamp(rect.y + r * k + dy, 0, max_y);
      for (int c = 0; c < cols; ++c) {
        float s = 0.f;
        for (int dx = 0; dx < k; ++dx) s += GrayAt(frame, xs[c * k + dx], y);
        acc[c] += s;
      }
    }
    float* dst = out->gray.ptr<float>(r);
    for (int c = 0; c < cols; ++c) dst[c] = acc[c] * inv;
  }
}

int DecimationFor(const cv::Size2f& window, const cv::Size& out) {
  const float fx = window.width / std::max(1, out.width);
  const float fy = window.height / std::max(1, out.height);
  return std::max(1, static_cast<int>(std::floor(std::min(fx, fy))));
}

cv::Rect WindowFootprint(const Window& window, int k) {
  const float half_w = 0.5f * window.size.width;
  const float half_h = 0.5f * window.size.height;
  const int x0 = static_cast<int>(std::floor(window.center.x - half_w)) - 2 * k;
  const int y0 = static_cast<int>(std::floor(window.center.y - half_h)) - 2 * k;
  const int x1 = static_cast<int>(std::ceil(window.center.x + half_w)) + 2 * k;
  const int y1 = static_cast<int>(std::ceil(window.center.y + half_h)) + 2 * k;
  return {x0, y0, x1 - x0, y1 - y0};
}

cv::Rect CellMarginFootprint(const Window& window, cv::Size cells, int k) {
  const Window extended{window.center,
                        {window.size.width * (cells.width + 2) / cells.width,
                         window.size.height * (cells.height + 2) / cells.height}};
  return WindowFootprint(extended, k);
}

void SampleBilinear(const SourceRegion& region, const Window& window, const cv::Size& window_px,
                    const cv::Size& out_size, cv::Mat* out) {
  out->create(out_size, CV_32FC1);
  const float step_x = window.size.width / window_px.width;
  const float step_y = window.size.height / window_px.height;
  const float k = static_cast<float>(region.decimation);
  const int max_c = region.gray.cols - 1;
  const int max_r = region.gray.rows - 1;
  // Region coordinate t of frame coordinate X: region pixel j is centered at origin + (j + .5) k.
  auto to_region_x = [&](float X) { return (X - region.origin.x) / k - 0.5f; };
  auto to_region_y = [&](float Y) { return (Y - region.origin.y) / k - 0.5f; };

  std::vector<int> cx0(out_size.width), cx1(out_size.width);
  std::vector<float> ax(out_size.width);
  for (int u = 0; u < out_size.width; ++u) {
    const float X = window.center.x + (u + 0.5f - 0.5f * out_size.width) * step_x;
    const float t = to_region_x(X);
    const float f = std::floor(t);
    const int i = static_cast<int>(f);
    ax[u] = t - f;
    cx0[u] = Clamp(i, 0, max_c);
    cx1[u] = Clamp(i + 1, 0, max_c);
  }
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = window.center.y + (v + 0.5f - 0.5f * out_size.height) * step_y;
    const float t = to_region_y(Y);
    const float f = std::floor(t);
    const int i = static_cast<int>(f);
    const float ay = t - f;
    const float* r0 = region.gray.ptr<float>(Clamp(i, 0, max_r));
    const float* r1 = region.gray.ptr<float>(Clamp(i + 1, 0, max_r));
    float* dst = out->ptr<float>(v);
    for (int u = 0; u < out_size.width; ++u) {
      const float top = r0[cx0[u]] + ax[u] * (r0[cx1[u]] - r0[cx0[u]]);
      const float bot = r1[cx0[u]] + ax[u] * (r1[cx1[u]] - r1[cx0[u]]);
      dst[u] = top + ay * (bot - top);
    }
  }
}

void SampleBins(const SourceRegion& region, const Window& window, const cv::Size& out_size,
                int bins_per_channel, cv::Mat* bins, int* num_bins) {
  CV_Assert(bins_per_channel >= 2 && bins_per_channel <= 64);
  const bool color = !region.color.empty();
  *num_bins = color ? bins_per_channel * bins_per_channel * bins_per_channel : bins_per_channel;
  bins->create(out_size, CV_16UC1);
  const float step_x = window.size.width / out_size.width;
  const float step_y = window.size.height / out_size.height;
  const float k = static_cast<float>(region.decimation);
  const cv::Mat& src = color ? region.color : region.gray;
  const int max_c = src.cols - 1;
  const int max_r = src.rows - 1;
  const float to_bin = bins_per_channel / 256.f;
  auto bin_of = [&](float v) {
    return std::min(bins_per_channel - 1, static_cast<int>(v * to_bin));
  };
  std::vector<int> cols(out_size.width);
  for (int u = 0; u < out_size.width; ++u) {
    const float X = window.center.x + (u + 0.5f - 0.5f * out_size.width) * step_x;
    cols[u] = Clamp(static_cast<int>(std::floor((X - region.origin.x) / k)), 0, max_c);
  }
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = window.center.y + (v + 0.5f - 0.5f * out_size.height) * step_y;
    const int r = Clamp(static_cast<int>(std::floor((Y - region.origin.y) / k)), 0, max_r);
    const float* row = src.ptr<float>(r);
    std::uint16_t* dst = bins->ptr<std::uint16_t>(v);
    for (int u = 0; u < out_size.width; ++u) {
      if (color) {
        const float* p = row + 3 * cols[u];
        dst[u] = static_cast<std::uint16_t>(
            (bin_of(p[0]) * bins_per_channel + bin_of(p[1])) * bins_per_channel + bin_of(p[2]));
      } else {
        dst[u] = static_cast<std::uint16_t>(bin_of(row[cols[u]]));
      }
    }
  }
}

std::shared_ptr<const SourceRegion> RegionCache::Get(const Frame& frame, const cv::Rect& need,
                                                     int k, bool with_color) {
  if (frame.id == 0 || frame.id != cached_frame_) {
    regions_.clear();
    cached_frame_ = frame.id;
  }
  if (frame.id != 0) {
    for (const auto& r : regions_) {
      if (r->decimation == k && (r->frame_rect() & need) == need &&
          (!with_color || !r->color.empty())) {
        return r;
      }
    }
  }
  // Pad so that the next step on this frame (the update after a detection, the scale samples
  // around the new center) usually finds its pixels here already.
  const int pad = std::max(4 * k, static_cast<int>(0.15f * std::max(need.width, need.height)));
  cv::Rect rect(need.x - pad, need.y - pad, need.width + 2 * pad, need.height + 2 * pad);
  // Keep the region's pixel grid aligned to k so that regions at the same k agree.
  rect.x = static_cast<int>(std::floor(static_cast<float>(rect.x) / k)) * k;
  rect.y = static_cast<int>(std::floor(static_cast<float>(rect.y) / k)) * k;
  if (regions_.size() >= kMaxRegions) regions_.erase(regions_.begin());
  auto region = std::make_shared<SourceRegion>();
  ExtractRegion(frame.image, rect, k, with_color && frame.image.type() == CV_8UC3, region.get());
  region->frame_id = frame.id;
  regions_.push_back(region);
  return region;
}

}  // namespace wingman::kernels::cpu
