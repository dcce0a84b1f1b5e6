// The CPU kernels on cv::Mat, for the tests that build their inputs and check their outputs with
// OpenCV: each overload converts (kernels/opencv_interop.h) and calls the kernel itself.
#ifndef WINGMAN_TESTS_KERNELS_CV_KERNELS_H_
#define WINGMAN_TESTS_KERNELS_CV_KERNELS_H_

#include <cstdint>
#include <opencv2/core.hpp>

#include "kernels/cpu/fhog_cpu.h"
#include "kernels/cpu/patch_cpu.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/opencv_interop.h"

namespace wingman::kernels::cpu {

inline void ExtractRegion(const cv::Mat& frame, const Rect& rect, int k, bool with_color,
                          SourceRegion* out, bool parallel = false) {
  const ImageView view = ImageViewOf(frame);
  CV_Assert(!view.empty());
  ExtractRegion(view, rect, k, with_color, out, parallel);
}

inline void SampleBilinear(const SourceRegion& region, const Window& window, const Size& window_px,
                           const Size& out_size, cv::Mat* out) {
  Plane patch;
  SampleBilinear(region, window, window_px, out_size, &patch);
  *out = MatOf(patch).clone();
}

inline void SampleBins(const SourceRegion& region, const Window& window, const Size& out_size,
                       int bins_per_channel, cv::Mat* bins, int* num_bins) {
  Array2D<std::uint16_t> b;
  SampleBins(region, window, out_size, bins_per_channel, &b, num_bins);
  *bins = cv::Mat(b.rows(), b.cols(), CV_16UC1, b.data()).clone();
}

inline void ComputeFhog(const cv::Mat& patch, int cell_size, FeatureMap* out,
                        float share_band_degrees = kTranslationShareBand) {
  ComputeFhog(PlaneViewOf(patch), cell_size, out, share_band_degrees);
}

inline void ComputeFhogBands(const cv::Mat& patch, int cell_size, int bands, FeatureMap* out,
                             int min_rows_per_band = 8) {
  ComputeFhogBands(PlaneViewOf(patch), cell_size, bands, out, min_rows_per_band);
}

inline PeakStats AnalyzeResponse(const cv::Mat& response, int exclusion_radius) {
  return AnalyzeResponse(PlaneViewOf(response), exclusion_radius);
}

// A region's planes as matrices (headers on its storage): gray CV_32FC1, colour CV_32FC3.
inline cv::Mat GrayOf(const SourceRegion& r) { return MatOf(r.gray); }
inline cv::Mat ColorOf(const SourceRegion& r) {
  if (r.color.empty()) return {};
  return cv::Mat(r.color.rows(), r.color.cols() / 3, CV_32FC3, const_cast<float*>(r.color.data()));
}

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_TESTS_KERNELS_CV_KERNELS_H_
