// The correlation-filter math on the CPU (transforms: kernels/cpu/fft_cpu.h): DSST's multichannel
// translation filter (SPEC eqs. 4, 6, 7), the 1-D scale filter, and the response reductions
// (sub-cell peak, PSR, APCE). These functions are the reference the Vulkan kernels are tested
// against.
#ifndef WINGMAN_KERNELS_CPU_SPECTRAL_CPU_H_
#define WINGMAN_KERNELS_CPU_SPECTRAL_CPU_H_

#include <vector>

#include "kernels/backend.h"
#include "kernels/cpu/fhog_cpu.h"
#include "kernels/types.h"

namespace wingman::kernels::cpu {

// Hann window that stays positive at the ends: w(i) = 0.5 (1 - cos(2 pi (i + 1) / (n + 1))).
std::vector<float> HannWindow(int n);
// The scale filter's window over S samples: MATLAB's hann(S) as in DSST, zero at both ends,
// w(i) = 0.5 (1 - cos(2 pi i / (S - 1))); 1 for S = 1.
std::vector<float> ScaleHannWindow(int n);

// 2-D Gaussian label with its peak at (0, 0) and circular wrap (zero shift = index 0), sigma in
// cells; returns its DFT (the full complex spectrum).
ComplexPlane GaussianLabelSpectrum2D(const Size& size, float sigma);
// 1-D Gaussian label over n samples peaking at the middle sample (n - 1) / 2 (DSST's scale
// label: response index n then means scale offset n - (S - 1) / 2); its DFT, 1 x n.
ComplexPlane GaussianLabelSpectrum1D(int n, float sigma);

// Reductions on a real response map whose zero shift is at index (0, 0).
struct PeakStats {
  Point peak;                // integer peak, index in the map (the first maximum, row-major)
  Point2f shift;             // sub-cell displacement from zero shift, wrapped to [-n/2, n/2)
  float value = 0.f;         // response at the integer peak
  float psr = 0.f;
  float apce = 0.f;
};
// PSR = (peak - mean(sidelobe)) / std(sidelobe); the sidelobe is every value outside the
// (2r+1) x (2r+1) window around the peak (circular). APCE = |max - min|^2 / mean((F - min)^2).
// The sub-cell shift is a parabola through the peak and its two neighbours, per axis.
PeakStats AnalyzeResponse(const PlaneView& response, int exclusion_radius);

// Reductions on a 1-D scale response of n samples (index (n - 1) / 2 = current scale).
struct ScalePeakStats {
  int best = 0;             // index of the first maximum
  float peak = 0.f;         // response at best
  float peak_offset = 0.f;  // best - (n - 1) / 2 (integer division) + parabolic offset
  float psr = 0.f;          // 0 with fewer than 2 sidelobe samples
};
// The parabola through the maximum and its two neighbours (none at the ends) gives an offset
// clamped to [-0.5, 0.5] (0 where it does not open downwards); PSR is taken over the samples
// with |i - best| > exclusion_radius.
ScalePeakStats AnalyzeScaleResponse(const float* response, int n, int exclusion_radius);

// A multichannel 2-D translation filter in DSST form, spectra as full complex maps.
class TranslationFilterCpu {
 public:
  explicit TranslationFilterCpu(const TranslationSpec& spec);

  const TranslationSpec& spec() const { return spec_; }
  bool trained() const { return trained_; }

  // Windowed features -> per-channel spectra (channels in parallel when `parallel`).
  void Transform(const FeatureMap& features, std::vector<ComplexPlane>* spectra,
                 bool parallel = false) const;
  // Eq. 4 on the new sample, blended into the model with eq. 6 (rate 1 = replace).
  void Update(const std::vector<ComplexPlane>& spectra, float learning_rate);
  // Eq. 7: gamma = IDFT(sum_l conj(A^l) Z^l / (B + lambda)); real, zero shift at (0, 0).
  void Respond(const std::vector<ComplexPlane>& spectra, Plane* response) const;

  // The learned A^l and B (copies), and their replacement; SetState makes the filter trained.
  // The sizes are the caller's to check (kernels::CheckFilterState).
  TranslationFilterState State() const;
  void SetState(const TranslationFilterState& state);

 private:
  TranslationSpec spec_;
  Plane window_;                   // cos window, cells-sized
  ComplexPlane label_spectrum_;    // Y
  std::vector<ComplexPlane> num_;  // A^l
  Plane den_;                      // B (real)
  bool trained_ = false;
};

// DSST's 1-D scale filter over S samples, each sample one feature column of d values.
class ScaleFilterCpu {
 public:
  ScaleFilterCpu(const ScaleSpec& spec, int feature_dim);

  const ScaleSpec& spec() const { return spec_; }
  int feature_dim() const { return dim_; }
  bool trained() const { return trained_; }

  // `samples` is d x S (column n = scale sample n); applies the scale window and returns the
  // DFT along the scale axis per row (d x S).
  void Transform(const Plane& samples, ComplexPlane* spectrum) const;
  void Update(const ComplexPlane& spectrum, float learning_rate);
  // Response over the S scales (index (S - 1) / 2 = current scale), 1 x S.
  void Respond(const ComplexPlane& spectrum, Plane* response) const;

 private:
  ScaleSpec spec_;
  int dim_;
  std::vector<float> window_;
  ComplexPlane label_spectrum_;  // 1 x S
  ComplexPlane num_;             // d x S
  Plane den_;                    // 1 x S
  bool trained_ = false;
};

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_SPECTRAL_CPU_H_
