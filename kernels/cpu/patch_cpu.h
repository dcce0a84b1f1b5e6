// Patch sampling on the CPU: gray conversion of only the frame region that is needed, integer
// pre-decimation by area averaging where a window is strongly downsampled (anti-aliasing), and
// bilinear resampling with replicated border at sub-pixel window positions.
#ifndef WINGMAN_KERNELS_CPU_PATCH_CPU_H_
#define WINGMAN_KERNELS_CPU_PATCH_CPU_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/backend.h"
#include "kernels/types.h"

namespace wingman::kernels::cpu {

// A gray float copy of a rectangle of a frame, decimated by an integer factor.
// Continuous frame coordinates: pixel i covers [i, i+1). Region pixel (r, c) is the mean of the
// frame pixels [origin + (c, r) * decimation, + decimation), border-replicated outside the frame.
//
// RegionCache keeps regions across frames and extracts into their storage again (Array2D keeps
// its storage when reshaped): a block search's regions cover megapixels, and first-touching
// fresh pages costs more than the extraction itself on some machines (13 us a 4 KiB page on the
// 2-vCPU VM of the README: 60 ms for one 1.6 Mpx region).
struct SourceRegion {
  Plane gray;  // values in [0, 255]
  // BGR in [0, 255] for colour frames when asked (rows x 3 cols, interleaved), else empty.
  Plane color;
  // Frame pixel of the region's top-left corner (may be negative), a multiple of `decimation`
  // (the frame's grid of k x k blocks; RegionCache makes them so): the samplers rely on it.
  Point origin;
  int decimation = 1;    // frame pixels per region pixel, per axis
  std::uint64_t frame_id = 0;
  bool whole_frame = false;  // covers exactly the frame, k = 1 (RegionCache::Prepare)

  // Frame rectangle covered by the region.
  Rect frame_rect() const {
    return {origin.x, origin.y, gray.cols() * decimation, gray.rows() * decimation};
  }
  // Floats the two planes' storage holds (what a recycled region can take without growing).
  std::size_t capacity() const { return gray.capacity() + color.capacity(); }
};

// Converts frame pixels of `rect` (may reach outside the frame) to gray, decimated by `k`.
// Frame formats: 8-bit gray, 8-bit BGR (ITU-R BT.601 luma), 16-bit gray (divided by 256).
// With `with_color` and a BGR frame, also fills `color`, decimated the same way. The planes'
// storage is reused where it is large enough. `parallel`: rows are converted on the worker pool
// (the values do not depend on it). The frame must not be empty, k >= 1.
void ExtractRegion(const ImageView& frame, const Rect& rect, int k, bool with_color,
                   SourceRegion* out, bool parallel = false);

// The integer decimation for a window of `window` frame pixels resampled to `out` pixels.
int DecimationFor(const Size2f& window, const Size& out);

// The frame rectangle a window needs (with one pixel of interpolation margin and `k` rounding).
Rect WindowFootprint(const Window& window, int k);

// The footprint of a window that maps to a grid of `cells` plus one cell of normalization margin
// on every side (what fHOG of the window needs, kernels/cpu/fhog_cpu.h), at decimation k.
Rect CellMarginFootprint(const Window& window, Size cells, int k);

// Resamples `window` from the region to `out_size` pixels (bilinear; region border replicated).
// Output pixel (u, v) samples the frame at window.center + ((u, v) + 0.5 - out_size / 2) * step,
// step = window.size / window_out_size, where window_out_size is the size the window maps to
// (it may differ from out_size when the output carries a margin around the window).
void SampleBilinear(const SourceRegion& region, const Window& window, const Size& window_px,
                    const Size& out_size, Plane* out);

// Histogram bin of every pixel of `window` sampled at `out_size` (nearest neighbour): colour
// regions use bins_per_channel^3 BGR bins, gray ones bins_per_channel intensity bins.
// bins_per_channel in [2, 64].
void SampleBins(const SourceRegion& region, const Window& window, const Size& out_size,
                int bins_per_channel, Array2D<std::uint16_t>* bins, int* num_bins);

// The gray regions made for one frame, reused by later steps on the same frame (the update after
// a detection, the scale samples around the new center) where they cover the request. Both
// backends prepare their source pixels through it, so they sample identical regions.
//
// The regions' memory is recycled: a region that no caller holds any more is extracted into
// again (for a later frame, or when it falls out of the cache), so a steady stream of frames
// touches no fresh memory once the largest regions have been seen.
class RegionCache {
 public:
  // `parallel`: extraction uses the worker pool.
  explicit RegionCache(bool parallel = false) : parallel_(parallel) {}

  // A region of `frame` covering `need` at decimation k (with colour if asked and the frame is
  // BGR), padded, within the frame, so that the next step on this frame usually finds its pixels
  // here. The region's pixels at a given frame position do not depend on its extent (its grid
  // is aligned to k). Frames with id 0 are never reused. The region stays valid as long as the
  // caller holds it.
  std::shared_ptr<const SourceRegion> Get(const Frame& frame, const Rect& need, int k,
                                          bool with_color);

  // One Get a batch is about to make.
  struct Need {
    Rect rect;
    int k = 1;
    bool with_color = false;
  };
  // Before the Gets of a batch: where its needs at full resolution (k = 1; the others are
  // ignored) spread over more than kWholeFrameShare of the frame (their bounding box) and are as
  // large together (their sum: a block search), the whole frame is extracted once and every
  // such Get on this frame takes it.
  void Prepare(const Frame& frame, const std::vector<Need>& needs);

  // The rectangle Get extracts for `need` in a frame of `frame_size` (tests).
  static Rect PaddedRect(const Rect& need, int k, Size frame_size);

  static constexpr double kWholeFrameShare = 0.5;

 private:
  static constexpr std::size_t kMaxRegions = 4;
  static constexpr std::size_t kMaxSpare = 16;
  static bool Covers(const SourceRegion& r, const Rect& need, int k, bool color);
  // A new frame (or frame size): the cached regions become spares; the first frame of a size
  // reserves (and touches) one whole-frame region's storage.
  void StartFrame(const Frame& frame);
  std::shared_ptr<const SourceRegion> Extract(const Frame& frame, const Rect& rect, int k,
                                              bool color, bool whole_frame);
  // Keeps `r` as a spare (at most kMaxSpare, the smallest dropped).
  void Retire(std::shared_ptr<SourceRegion> r);
  // A region for a new extraction of `gray` (and `color`) floats: the spare that nobody holds
  // whose storage fits with the least to spare, else the largest spare, else a new one.
  std::shared_ptr<SourceRegion> Recycled(std::size_t gray, std::size_t color);

  bool parallel_ = false;
  std::uint64_t cached_frame_ = 0;
  Size reserved_for_;  // the frame size the whole-frame storage was reserved for
  std::vector<std::shared_ptr<SourceRegion>> regions_;
  std::vector<std::shared_ptr<SourceRegion>> spare_;
};

// The region caches of a backend that sees frames of several streams (the cameras and sessions
// of a shared backend, kernels/batching.h): one RegionCache per frame in flight, so that the
// steps of one frame find its regions whatever other frames come between them, and sample them
// exactly as they would alone. One stream of frames whose caller reports each frame done
// (Backend::FrameDone) keeps using one cache.
class RegionCaches {
 public:
  explicit RegionCaches(bool parallel = false) : parallel_(parallel) {}

  // The cache of `frame`: the one that served it last; else the least recently used one whose
  // frame is done; else a new one (at most kMaxCaches); else the least recently used.
  RegionCache& For(const Frame& frame);
  // No more calls on this frame: its cache may serve another.
  void Done(std::uint64_t frame_id);

  std::size_t size() const { return caches_.size(); }
  static constexpr std::size_t kMaxCaches = 8;

 private:
  struct Slot {
    std::uint64_t frame_id = 0;
    std::uint64_t last_use = 0;
    bool done = true;
    std::unique_ptr<RegionCache> cache;
  };
  bool parallel_ = false;
  std::uint64_t clock_ = 0;
  std::vector<Slot> caches_;
};

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_PATCH_CPU_H_
