// Felzenszwalb HOG (fHOG) features on the CPU: P. Felzenszwalb, R. Girshick, D. McAllester,
// D. Ramanan, "Object Detection with Discriminatively Trained Part Based Models", PAMI 2010,
// section 6 and the reference implementation of voc-release5 (features.cc). SPEC section 2.
//
// Per cell: 18 contrast-sensitive orientation bins, 9 contrast-insensitive bins and 4 texture
// (gradient energy) features = 31 channels, each normalized by the four 2x2-cell blocks that
// contain the cell and truncated at 0.2. We add a 32nd channel: the cell's mean intensity.
#ifndef WINGMAN_KERNELS_CPU_FHOG_CPU_H_
#define WINGMAN_KERNELS_CPU_FHOG_CPU_H_

#include <cmath>
#include <vector>

#include "kernels/types.h"

namespace wingman::kernels::cpu {

// Features of a gray patch, channel-major: data[c * rows * cols + y * cols + x].
struct FeatureMap {
  int rows = 0;
  int cols = 0;
  int channels = 0;
  std::vector<float> data;
  float* channel(int c) { return data.data() + static_cast<size_t>(c) * rows * cols; }
  const float* channel(int c) const { return data.data() + static_cast<size_t>(c) * rows * cols; }
};

// A pixel's orientation votes. voc-release5 snaps each pixel to its nearest of the 18 signed
// orientations; we also give part of the magnitude to the next nearest one, as Dalal and Triggs'
// HOG (and gradientHist of Dollar's toolbox with softBin >= 0) interpolate between orientation
// bins. With delta the angle from the nearest bin's axis to the gradient (|delta| <= 10 deg), the
// next bin gets w = 0.5 sin|delta| / sin(10 deg) of the magnitude (within 0.001 of the linear
// weight |delta| / 20 deg) and the nearest 1 - w, so the votes are continuous in the gradient:
// a gradient on the boundary between two bins gives each half, from either side. Without it a
// change of 1e-6 in a pixel can move its whole magnitude to another bin, and a tracker built on
// the features amplifies that: two runs from starting boxes 1e-5 px apart were 0.5 px apart
// three frames later (otb_jogging1), and the CPU and Vulkan backends, whose FFTs round
// differently, tracked apart. With the votes shared in every feature they stayed within 1e-4 px
// over 40 frames (the scale filter now shares less, below).
//
// How near a bin boundary the vote is shared: within `band_degrees` (in (0, 10]) of the boundary
// between the nearest and the next nearest orientation, the next one gets
//   w = 0.5 (sin|delta| - sin(10 deg - band)) / (sin 10 deg - sin(10 deg - band))
// of the magnitude (0 farther from the boundary), the nearest 1 - w: still continuous, but the
// features of a gradient near a bin's axis are voc-release5's. The translation filter shares
// everywhere (band 10: w = 0.5 sin|delta| / sin 10 deg, within 0.001 of linear in the angle);
// the scale filter within 0.5 deg of a boundary: with votes shared everywhere its estimate
// drifted small (boxes 2-8 % below the target's size on four of sixteen simulated flights; the
// demo's median range error 11 % against 4.8 %, 15.5 % within 5 deg, 4.7 % within 0.5 deg), with
// none it parted from itself after 8 frames from a start moved by 0.001 px (dtb70_mountainbike6;
// 51 within 0.5 deg).
inline constexpr float kTranslationShareBand = 10.f;
inline constexpr float kScaleShareBand = 0.5f;

// The constants of a band, in float: w = max(0, (|cross| / m - lo) * k).
struct VoteShare {
  float lo = 0.f;
  float k = 0.f;
};
inline VoteShare VoteShareFor(float band_degrees) {
  const double lo = std::sin((10.0 - band_degrees) * M_PI / 180.0);
  return {static_cast<float>(lo), static_cast<float>(0.5 / (std::sin(M_PI / 18.0) - lo))};
}

// u, v: the unit axis of unsigned bin o (cos, sin of o * 20 deg) that has the largest
// |u gx + v gy|; negative: that dot product is negative (signed bin o + 9); m > 0: the gradient's
// magnitude; share: VoteShareFor(band). The device's fhog_gradient.comp does the same float
// operations in the same order.
struct OrientationVotes {
  int first = 0;   // signed bin, 0-17
  int second = 0;  // the neighbouring signed bin on the gradient's side
  float first_magnitude = 0.f;
  float second_magnitude = 0.f;
};
inline OrientationVotes VoteOrientations(float u, float v, const VoteShare& share, float gx,
                                         float gy, float m, int o, bool negative) {
  // Written with arithmetic selects (exact: a product with +-1, (x + |x|) / 2 for max(x, 0),
  // integer blends), so that a loop of these vectorizes (a float select would keep it scalar).
  const int neg = negative ? 1 : 0;
  OrientationVotes votes;
  votes.first = o + 9 * neg;
  // m sin(delta): the cross product of the bin's (signed) axis with the gradient.
  const float cross = (1.f - 2.f * static_cast<float>(neg)) * (u * gy - v * gx);
  // At most 0.5, to rounding: the nearest axis is within 10 deg of the gradient.
  const float ramp = (std::abs(cross) / m - share.lo) * share.k;
  const float w = 0.5f * (ramp + std::abs(ramp));  // max(ramp, 0), exactly
  const int up = votes.first + 1 - 18 * static_cast<int>(votes.first == 17);
  const int down = votes.first - 1 + 18 * static_cast<int>(votes.first == 0);
  votes.second = down + static_cast<int>(cross > 0.f) * (up - down);
  votes.second_magnitude = w * m;
  votes.first_magnitude = (1.f - w) * m;
  return votes;
}

// Computes fHOG + intensity of `patch` (gray values in [0, 255]).
// The patch must be (rows + 2) * cell_size by (cols + 2) * cell_size pixels: the outer ring of
// cells provides the normalization neighbourhood and is dropped, as in voc-release5, so the
// output grid is rows x cols cells, aligned with the patch's inner (rows*cell) x (cols*cell) px.
// Channels 0-17: signed orientations (bin o is centred on angle o * 20 deg; votes interpolated
// between neighbouring bins, VoteOrientations), 18-26: unsigned, 27-30: texture, 31: mean
// intensity / 255 - 0.5.
// share_band_degrees: see VoteShare (in (0, 10]).
void ComputeFhog(const PlaneView& patch, int cell_size, FeatureMap* out,
                 float share_band_degrees = kTranslationShareBand);

// The same features, computed in horizontal bands on the worker pool. Each band works on a
// sub-patch with enough cells of margin above and below that its cells see exactly the pixels
// they see in the whole patch, so the result equals ComputeFhog's bit for bit. Small patches
// (fewer than `min_rows_per_band` output rows per band) run ComputeFhog directly.
void ComputeFhogBands(const PlaneView& patch, int cell_size, int bands, FeatureMap* out,
                      int min_rows_per_band = 8);

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_FHOG_CPU_H_
