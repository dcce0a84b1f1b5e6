#include "kernels/cpu/patch_cpu.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include "kernels/cpu/parallel_cpu.h"

namespace wingman::kernels::cpu {
namespace {

inline int Clamp(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// Gray value of frame pixel (x, y), both already clamped.
inline float GrayAt(const ImageView& frame, int x, int y) {
  switch (frame.format) {
    case PixelFormat::kGray8:
      return frame.row<std::uint8_t>(y)[x];
    case PixelFormat::kBgr8: {
      const std::uint8_t* p = frame.row<std::uint8_t>(y) + 3 * x;
      return 0.114f * p[0] + 0.587f * p[1] + 0.299f * p[2];
    }
    case PixelFormat::kGray16:
      break;
  }
  return frame.row<std::uint16_t>(y)[x] * (1.f / 256.f);
}

}  // namespace

void ExtractRegion(const ImageView& frame, const Rect& rect, int k, bool with_color,
                   SourceRegion* out, bool parallel) {
  assert(!frame.empty() && k >= 1);
  const int rows = std::max(1, (rect.height + k - 1) / k);
  const int cols = std::max(1, (rect.width + k - 1) / k);
  out->origin = rect.tl();
  out->decimation = k;
  out->gray.Create(rows, cols);
  const int max_x = frame.width - 1;
  const int max_y = frame.height - 1;
  // Clamped column indices of every frame column the region touches.
  std::vector<int> xs(static_cast<size_t>(cols) * k);
  for (int i = 0; i < cols * k; ++i) xs[i] = Clamp(rect.x + i, 0, max_x);
  const bool color = with_color && frame.format == PixelFormat::kBgr8;
  if (color) {
    out->color.Create(rows, 3 * cols);
  } else {
    out->color.Create(0, 0);  // empty; the storage stays for a later colour region
  }
  const float inv = 1.f / static_cast<float>(k * k);
  // Rows [r0, r1) of both planes; every row depends on its own frame rows only.
  const auto convert = [&](int r0, int r1) {
    std::vector<float> acc(3 * static_cast<size_t>(cols));
    for (int r = r0; r < r1; ++r) {
      if (color) {
        std::fill(acc.begin(), acc.end(), 0.f);
        for (int dy = 0; dy < k; ++dy) {
          const std::uint8_t* src = frame.row<std::uint8_t>(Clamp(rect.y + r * k + dy, 0, max_y));
          for (int c = 0; c < cols; ++c) {
            for (int dx = 0; dx < k; ++dx) {
              const std::uint8_t* p = src + 3 * xs[c * k + dx];
              acc[3 * c] += p[0];
              acc[3 * c + 1] += p[1];
              acc[3 * c + 2] += p[2];
            }
          }
        }
        float* dst = out->color.row(r);
        for (int c = 0; c < 3 * cols; ++c) dst[c] = acc[c] * inv;
      }
      float* dst = out->gray.row(r);
      if (k == 1) {
        const int y = Clamp(rect.y + r, 0, max_y);
        if (frame.format == PixelFormat::kGray8) {
          const std::uint8_t* src = frame.row<std::uint8_t>(y);
          for (int c = 0; c < cols; ++c) dst[c] = src[xs[c]];
        } else if (frame.format == PixelFormat::kBgr8) {
          const std::uint8_t* src = frame.row<std::uint8_t>(y);
          for (int c = 0; c < cols; ++c) {
            const std::uint8_t* p = src + 3 * xs[c];
            dst[c] = 0.114f * p[0] + 0.587f * p[1] + 0.299f * p[2];
          }
        } else {
          const std::uint16_t* src = frame.row<std::uint16_t>(y);
          for (int c = 0; c < cols; ++c) dst[c] = src[xs[c]] * (1.f / 256.f);
        }
        continue;
      }
      std::fill(acc.begin(), acc.begin() + cols, 0.f);
      for (int dy = 0; dy < k; ++dy) {
        const int y = Clamp(rect.y + r * k + dy, 0, max_y);
        for (int c = 0; c < cols; ++c) {
          float sum = 0.f;
          for (int dx = 0; dx < k; ++dx) sum += GrayAt(frame, xs[c * k + dx], y);
          acc[c] += sum;
        }
      }
      for (int c = 0; c < cols; ++c) dst[c] = acc[c] * inv;
    }
  };
  // Bands of at least 64 rows: smaller regions are not worth waking the pool for.
  const int bands = parallel ? std::max(1, std::min(ParallelThreads(), rows / 64)) : 1;
  ParallelFor(bands, bands >= 2, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      convert(static_cast<int>(static_cast<long>(rows) * i / bands),
              static_cast<int>(static_cast<long>(rows) * (i + 1) / bands));
    }
  });
}

int DecimationFor(const Size2f& window, const Size& out) {
  const float fx = window.width / std::max(1, out.width);
  const float fy = window.height / std::max(1, out.height);
  return std::max(1, static_cast<int>(std::floor(std::min(fx, fy))));
}

Rect WindowFootprint(const Window& window, int k) {
  const float half_w = 0.5f * window.size.width;
  const float half_h = 0.5f * window.size.height;
  const int x0 = static_cast<int>(std::floor(window.center.x - half_w)) - 2 * k;
  const int y0 = static_cast<int>(std::floor(window.center.y - half_h)) - 2 * k;
  const int x1 = static_cast<int>(std::ceil(window.center.x + half_w)) + 2 * k;
  const int y1 = static_cast<int>(std::ceil(window.center.y + half_h)) + 2 * k;
  return {x0, y0, x1 - x0, y1 - y0};
}

Rect CellMarginFootprint(const Window& window, Size cells, int k) {
  const Window extended{window.center,
                        {window.size.width * (cells.width + 2) / cells.width,
                         window.size.height * (cells.height + 2) / cells.height}};
  return WindowFootprint(extended, k);
}

void SampleBilinear(const SourceRegion& region, const Window& window, const Size& window_px,
                    const Size& out_size, Plane* out) {
  out->Create(out_size);
  const float step_x = window.size.width / window_px.width;
  const float step_y = window.size.height / window_px.height;
  const float k = static_cast<float>(region.decimation);
  const int max_c = region.gray.cols() - 1;
  const int max_r = region.gray.rows() - 1;
  // The sample's place on the frame's grid of k x k blocks, t = X / k - 0.5 (block j is centred
  // at (j + 0.5) k); the region's pixel grid is aligned to it (RegionCache::PaddedRect), so the
  // region's own index is floor(t) less its origin in blocks, an exact integer. Nothing that is
  // rounded depends on which region serves the window: any two regions covering it, of any
  // extent, give the same samples (and so do both backends, shaders/sample.comp).
  assert(region.origin.x % region.decimation == 0 && region.origin.y % region.decimation == 0);
  const int origin_x = region.origin.x / region.decimation;
  const int origin_y = region.origin.y / region.decimation;

  std::vector<int> cx0(out_size.width), cx1(out_size.width);
  std::vector<float> ax(out_size.width);
  for (int u = 0; u < out_size.width; ++u) {
    const float X = window.center.x + (u + 0.5f - 0.5f * out_size.width) * step_x;
    const float t = X / k - 0.5f;
    const float f = std::floor(t);
    const int i = static_cast<int>(f) - origin_x;
    ax[u] = t - f;
    cx0[u] = Clamp(i, 0, max_c);
    cx1[u] = Clamp(i + 1, 0, max_c);
  }
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = window.center.y + (v + 0.5f - 0.5f * out_size.height) * step_y;
    const float t = Y / k - 0.5f;
    const float f = std::floor(t);
    const int i = static_cast<int>(f) - origin_y;
    const float ay = t - f;
    const float* r0 = region.gray.row(Clamp(i, 0, max_r));
    const float* r1 = region.gray.row(Clamp(i + 1, 0, max_r));
    float* dst = out->row(v);
    for (int u = 0; u < out_size.width; ++u) {
      const float top = r0[cx0[u]] + ax[u] * (r0[cx1[u]] - r0[cx0[u]]);
      const float bot = r1[cx0[u]] + ax[u] * (r1[cx1[u]] - r1[cx0[u]]);
      dst[u] = top + ay * (bot - top);
    }
  }
}

void SampleBins(const SourceRegion& region, const Window& window, const Size& out_size,
                int bins_per_channel, Array2D<std::uint16_t>* bins, int* num_bins) {
  assert(bins_per_channel >= 2 && bins_per_channel <= 64);
  const bool color = !region.color.empty();
  *num_bins = color ? bins_per_channel * bins_per_channel * bins_per_channel : bins_per_channel;
  bins->Create(out_size);
  const float step_x = window.size.width / out_size.width;
  const float step_y = window.size.height / out_size.height;
  const float k = static_cast<float>(region.decimation);
  const Plane& src = color ? region.color : region.gray;
  const int max_c = region.gray.cols() - 1;
  const int max_r = region.gray.rows() - 1;
  const float to_bin = bins_per_channel / 256.f;
  auto bin_of = [&](float v) {
    return std::min(bins_per_channel - 1, static_cast<int>(v * to_bin));
  };
  std::vector<int> cols(out_size.width);
  for (int u = 0; u < out_size.width; ++u) {
    const float X = window.center.x + (u + 0.5f - 0.5f * out_size.width) * step_x;
    // As in SampleBilinear: on the frame's block grid, then the region's (aligned) origin.
    cols[u] = Clamp(static_cast<int>(std::floor(X / k)) - region.origin.x / region.decimation, 0,
                    max_c);
  }
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = window.center.y + (v + 0.5f - 0.5f * out_size.height) * step_y;
    const int r =
        Clamp(static_cast<int>(std::floor(Y / k)) - region.origin.y / region.decimation, 0, max_r);
    const float* row = src.row(r);
    std::uint16_t* dst = bins->row(v);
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

Rect RegionCache::PaddedRect(const Rect& need, int k, Size frame_size) {
  // Pad so that the next step on this frame (the update after a detection, the scale samples
  // around the new center) usually finds its pixels here, but not beyond the frame: outside it
  // the region would only repeat the border.
  const int pad = std::max(4 * k, static_cast<int>(0.15f * std::max(need.width, need.height)));
  const int x0 = std::min(need.x, std::max(need.x - pad, 0));
  const int y0 = std::min(need.y, std::max(need.y - pad, 0));
  const int x1 = std::max(need.x + need.width, std::min(need.x + need.width + pad, frame_size.width));
  const int y1 =
      std::max(need.y + need.height, std::min(need.y + need.height + pad, frame_size.height));
  // Keep the region's pixel grid aligned to k so that regions at the same k agree.
  const int ax = static_cast<int>(std::floor(static_cast<float>(x0) / k)) * k;
  const int ay = static_cast<int>(std::floor(static_cast<float>(y0) / k)) * k;
  return {ax, ay, x1 - ax, y1 - ay};
}

bool RegionCache::Covers(const SourceRegion& r, const Rect& need, int k, bool color) {
  if (r.decimation != k || (color && r.color.empty())) return false;
  // A whole frame at full resolution covers every need: beyond the frame the samplers repeat
  // its border, which is what a region reaching out there would hold.
  return r.whole_frame || (r.frame_rect() & need) == need;
}

void RegionCache::Retire(std::shared_ptr<SourceRegion> r) {
  spare_.push_back(std::move(r));
  if (spare_.size() > kMaxSpare) {
    auto smallest = std::min_element(
        spare_.begin(), spare_.end(),
        [](const auto& a, const auto& b) { return a->capacity() < b->capacity(); });
    spare_.erase(smallest);
  }
}

std::shared_ptr<SourceRegion> RegionCache::Recycled(size_t gray, size_t color) {
  // The spare that fits with the least storage; where none fits, the largest (it grows).
  const auto fits = [&](const SourceRegion& r) {
    return r.gray.capacity() >= gray && r.color.capacity() >= color;
  };
  const auto size = [](const SourceRegion& r) { return r.capacity(); };
  auto best = spare_.end();
  for (auto it = spare_.begin(); it != spare_.end(); ++it) {
    if (it->use_count() != 1) continue;
    if (best == spare_.end()) {
      best = it;
    } else if (fits(**it) != fits(**best)) {
      if (fits(**it)) best = it;
    } else if (fits(**it) ? size(**it) < size(**best) : size(**it) > size(**best)) {
      best = it;
    }
  }
  if (best == spare_.end()) return std::make_shared<SourceRegion>();
  std::shared_ptr<SourceRegion> region = std::move(*best);
  spare_.erase(best);
  return region;
}

void RegionCache::StartFrame(const Frame& frame) {
  if (frame.image.size() != reserved_for_) {
    // The storage of one whole-frame region, touched now (the first step on a frame of this
    // size, a tracker's initialization) rather than during the first block search.
    reserved_for_ = frame.image.size();
    auto r = std::make_shared<SourceRegion>();
    r->gray.Assign(reserved_for_.height, reserved_for_.width, 0.f);
    if (frame.image.format == PixelFormat::kBgr8) {
      r->color.Assign(reserved_for_.height, 3 * reserved_for_.width, 0.f);
    }
    Retire(std::move(r));
  }
  if (frame.id == 0 || frame.id != cached_frame_) {
    for (auto& r : regions_) Retire(std::move(r));
    regions_.clear();
    cached_frame_ = frame.id;
  }
}

std::shared_ptr<const SourceRegion> RegionCache::Extract(const Frame& frame, const Rect& rect,
                                                         int k, bool color, bool whole_frame) {
  if (regions_.size() >= kMaxRegions) {
    Retire(std::move(regions_.front()));
    regions_.erase(regions_.begin());
  }
  const size_t plane = static_cast<size_t>((rect.width + k - 1) / k) * ((rect.height + k - 1) / k);
  std::shared_ptr<SourceRegion> region = Recycled(plane, color ? 3 * plane : 0);
  ExtractRegion(frame.image, rect, k, color, region.get(), parallel_);
  region->frame_id = frame.id;
  region->whole_frame = whole_frame;
  regions_.push_back(region);
  return region;
}

std::shared_ptr<const SourceRegion> RegionCache::Get(const Frame& frame, const Rect& need, int k,
                                                     bool with_color) {
  StartFrame(frame);
  const bool color = with_color && frame.image.format == PixelFormat::kBgr8;
  if (frame.id != 0) {
    for (const auto& r : regions_) {
      if (Covers(*r, need, k, color)) return r;
    }
  }
  return Extract(frame, PaddedRect(need, k, frame.image.size()), k, color, false);
}

void RegionCache::Prepare(const Frame& frame, const std::vector<Need>& needs) {
  StartFrame(frame);
  if (frame.id == 0) return;
  const Rect whole(0, 0, frame.image.width, frame.image.height);
  // Worth it where the needs are both spread (their bounding box) and large together (their
  // sum): not for a few overlapping windows around one place.
  double area = 0.0;
  Rect box;
  bool color = false;
  for (const Need& need : needs) {
    if (need.k != 1) continue;
    bool covered = false;
    for (const auto& r : regions_) covered = covered || Covers(*r, need.rect, 1, need.with_color);
    if (covered) continue;
    const Rect inside = need.rect & whole;
    area += static_cast<double>(inside.area());
    box = box.empty() ? inside : (box | inside);
    color = color || (need.with_color && frame.image.format == PixelFormat::kBgr8);
  }
  const double threshold = kWholeFrameShare * whole.area();
  if (area > threshold && box.area() > threshold) Extract(frame, whole, 1, color, true);
}

RegionCache& RegionCaches::For(const Frame& frame) {
  ++clock_;
  Slot* pick = nullptr;
  for (Slot& c : caches_) {
    if (frame.id != 0 && c.frame_id == frame.id) {
      pick = &c;
      break;
    }
  }
  if (pick == nullptr) {
    for (Slot& c : caches_) {
      if (c.done && (pick == nullptr || c.last_use < pick->last_use)) pick = &c;
    }
  }
  if (pick == nullptr && caches_.size() < kMaxCaches) {
    caches_.push_back(Slot{0, 0, true, std::make_unique<RegionCache>(parallel_)});
    pick = &caches_.back();
  }
  if (pick == nullptr) {
    pick = &*std::min_element(caches_.begin(), caches_.end(), [](const Slot& a, const Slot& b) {
      return a.last_use < b.last_use;
    });
  }
  pick->frame_id = frame.id;
  pick->last_use = clock_;
  pick->done = false;
  return *pick->cache;
}

void RegionCaches::Done(std::uint64_t frame_id) {
  for (Slot& c : caches_) {
    if (c.frame_id == frame_id) c.done = true;
  }
}

}  // namespace wingman::kernels::cpu
