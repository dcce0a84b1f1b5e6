// The colour/intensity histogram model of Staple (L. Bertinetto et al., "Staple: Complementary
// Learners for Real-Time Tracking", CVPR 2016) on the CPU: a foreground and a background
// histogram learned from the target box and its surroundings, a per-pixel foreground likelihood,
// and its average over target-sized boxes as a second translation response that is merged with
// the correlation filter's (SPEC section 2, features beyond fHOG). Correlation filters are
// sensitive to deformation and shape; histograms are insensitive to both but sensitive to colour
// and brightness, so the merged response is robust where either alone fails.
//
// Day frames use 32 x 32 x 32 BGR bins; gray and 16-bit thermal frames use 32 (or `bins`)
// intensity bins, so a hot target on a cooler background is modelled by its brightness.
#ifndef WINGMAN_KERNELS_CPU_HISTOGRAM_CPU_H_
#define WINGMAN_KERNELS_CPU_HISTOGRAM_CPU_H_

#include <cstdint>
#include <vector>

#include "kernels/types.h"

namespace wingman::kernels::cpu {

// Bin index of every pixel of a window sample, and the number of bins it uses.
struct BinMap {
  Array2D<std::uint16_t> bins;  // one bin index per sampled pixel
  int num_bins = 0;
};

// Foreground/background histograms over one search window. The window is a grid of
// cells.width x cells.height cells of cell_size pixels each; the target occupies the central
// target_cells (fractional) of it.
class HistogramModelCpu {
 public:
  // `target_cells`: target size in cells; `learning_rate`: Staple's rate for both histograms.
  HistogramModelCpu(const Size& cells, int cell_size, const Size2f& target_cells,
                    float learning_rate);

  bool trained() const { return trained_; }
  // Number of bins learned (0 before the first Update).
  int num_bins() const { return static_cast<int>(fg_.size()); }

  // Learns from a window sample centred on the target at the model's rate x `rate_scale` (rate
  // 1 on the first call): foreground = the target box shrunk by 20% per side pair, background =
  // the box of (w + h) / 2 padding around the target minus the target box itself.
  void Update(const BinMap& sample, float rate_scale = 1.f);

  // Per-pixel likelihood P = h_fg / (h_fg + h_bg) averaged over every target-sized box of the
  // window, one value per cell shift, with zero shift at index (0, 0) and circular wrap (the
  // layout of the correlation response). Boxes are clipped to the window.
  void Respond(const BinMap& sample, Plane* response) const;

  // The per-pixel likelihood map of a sample (for visualisation and tests).
  void Likelihood(const BinMap& sample, Plane* likelihood) const;

  const std::vector<float>& foreground() const { return fg_; }
  const std::vector<float>& background() const { return bg_; }

 private:
  Size cells_;
  int cell_size_;
  Size2f target_cells_;
  float learning_rate_;
  std::vector<float> fg_;
  std::vector<float> bg_;
  bool trained_ = false;
};

// Staple's merge of the correlation response with the histogram response, in place:
// response = (1 - w) response + w histogram, each value computed in double and rounded once
// (cv::addWeighted's arithmetic, which both backends used before: the same floats).
void MergeResponses(float w, const Plane& histogram, Plane* response);

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_HISTOGRAM_CPU_H_
