// Felzenszwalb HOG (fHOG) features on the CPU: P. Felzenszwalb, R. Girshick, D. McAllester,
// D. Ramanan, "Object Detection with Discriminatively Trained Part Based Models", PAMI 2010,
// section 6 and the reference implementation of voc-release5 (features.cc). SPEC section 2.
//
// Per cell: 18 contrast-sensitive orientation bins, 9 contrast-insensitive bins and 4 texture
// (gradient energy) features = 31 channels, each normalized by the four 2x2-cell blocks that
// contain the cell and truncated at 0.2. We add a 32nd channel: the cell's mean intensity.
#ifndef WINGMAN_KERNELS_CPU_FHOG_CPU_H_
#define WINGMAN_KERNELS_CPU_FHOG_CPU_H_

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

// Computes fHOG + intensity of `patch` (gray values in [0, 255]).
// The patch must be (rows + 2) * cell_size by (cols + 2) * cell_size pixels: the outer ring of
// cells provides the normalization neighbourhood and is dropped, as in voc-release5, so the
// output grid is rows x cols cells, aligned with the patch's inner (rows*cell) x (cols*cell) px.
// Channels 0-17: signed orientations (bin o covers angle o * 20 deg), 18-26: unsigned, 27-30:
// texture, 31: mean intensity / 255 - 0.5.
void ComputeFhog(const PlaneView& patch, int cell_size, FeatureMap* out);

// The same features, computed in horizontal bands on the worker pool. Each band works on a
// sub-patch with enough cells of margin above and below that its cells see exactly the pixels
// they see in the whole patch, so the result equals ComputeFhog's bit for bit. Small patches
// (fewer than `min_rows_per_band` output rows per band) run ComputeFhog directly.
void ComputeFhogBands(const PlaneView& patch, int cell_size, int bands, FeatureMap* out,
                      int min_rows_per_band = 8);

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_FHOG_CPU_H_
