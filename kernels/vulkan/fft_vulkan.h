// Batched complex FFTs on a Vulkan device (shaders/fft.comp): mixed-radix (2, 3, 4, 5) Stockham
// transforms of whole lines in workgroup shared memory, one workgroup per line. A 2-D transform
// is a pass along rows followed by a pass along columns, both in place, in one recording.
//
// Conventions match cv::dft on full complex spectra: forward uses exp(-2 pi i k n / N) and no
// scaling; inverse uses exp(+2 pi i k n / N) and scales by 1 / (total points), like
// DFT_INVERSE | DFT_SCALE. Complex values are interleaved (re, im) floats.
#ifndef WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_

#include <cstdint>
#include <memory>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

class FftKernels {
 public:
  static absl::StatusOr<std::unique_ptr<FftKernels>> Create(const VulkanContext& context);

  // The longest line a workgroup can hold on this device (from its shared-memory limit).
  std::uint32_t max_length() const { return max_length_; }
  // True if n >= 1 is 2,3,5-smooth and at most max_length().
  bool Supports(std::uint32_t n) const;

  // In place: `batch` images of rows x cols complex values, stored contiguously from element
  // `offset` (in complex values) of `data`, row-major. INVALID_ARGUMENT for unsupported sizes or
  // a buffer too small.
  absl::Status Record2D(Recorder* recorder, const Buffer& data, std::uint32_t rows,
                        std::uint32_t cols, std::uint32_t batch, bool inverse,
                        std::uint64_t offset = 0) const;
  // In place along contiguous lines only: `lines` lines of n complex values from `offset`.
  // Inverse scales by 1 / n.
  absl::Status Record1D(Recorder* recorder, const Buffer& data, std::uint32_t n,
                        std::uint32_t lines, bool inverse, std::uint64_t offset = 0) const;

 private:
  FftKernels() = default;
  std::unique_ptr<ComputePipeline> fft_;
  std::uint32_t max_length_ = 0;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_
