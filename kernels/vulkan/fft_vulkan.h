// Batched complex FFTs on a Vulkan device (shaders/fft.comp): mixed-radix (2, 3, 4, 5, and 8
// for powers of two) Stockham transforms of whole lines in workgroup shared memory, one
// workgroup per line (or per up to 64 short lines). A 2-D transform is a pass along rows
// followed by a pass along columns, both in place, in one recording.
//
// Conventions match cv::dft on full complex spectra: forward uses exp(-2 pi i k n / N) and no
// scaling; inverse uses exp(+2 pi i k n / N) and scales by 1 / (total points), like
// DFT_INVERSE | DFT_SCALE. Complex values are interleaved (re, im) floats.
#ifndef WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

class FftKernels {
 public:
  static Result<std::unique_ptr<FftKernels>> Create(const VulkanContext& context);

  // The longest line a workgroup can hold on this device: the shader's fixed shared array of
  // 2 x 1024 points (16 KiB, the Vulkan minimum of maxComputeSharedMemorySize), so 1024.
  std::uint32_t max_length() const { return max_length_; }
  // True if n >= 1 is 2,3,5-smooth and at most max_length().
  bool Supports(std::uint32_t n) const;

  // In place: `batch` images of rows x cols complex values, stored contiguously from element
  // `offset` (in complex values) of `data`, row-major. INVALID_ARGUMENT for unsupported sizes
  // (zero included) or a buffer too small; nothing is recorded then.
  Status Record2D(Recorder* recorder, const Buffer& data, std::uint32_t rows, std::uint32_t cols,
                  std::uint32_t batch, bool inverse, std::uint64_t offset = 0) const;
  // In place along contiguous lines only: `lines` lines of n complex values from `offset`.
  // Inverse scales by 1 / n. Errors as for Record2D.
  Status Record1D(Recorder* recorder, const Buffer& data, std::uint32_t n, std::uint32_t lines,
                  bool inverse, std::uint64_t offset = 0) const;
  // Two real images transformed as one: `pairs` rows x cols spectra in `packed`, each the 2-D
  // DFT of a + i b for real images a and b, become the spectra of a and b, images 2p and 2p + 1
  // of `spectra` (shaders/unpack_pairs.comp). Record2D of the packed images, then this, gives
  // the spectra of 2 x pairs real images for half the transforms. INVALID_ARGUMENT for an empty
  // size, a buffer too small, or `spectra` the same buffer as `packed`.
  Status RecordUnpackPairs(Recorder* recorder, const Buffer& packed, const Buffer& spectra,
                           std::uint32_t rows, std::uint32_t cols, std::uint32_t pairs) const;

 private:
  struct Pass;  // one dispatch of fft.comp (fft_vulkan.cc)
  // Checks a pass against the device's dispatch limits (before anything is recorded).
  Status CheckPass(const Pass& pass) const;
  Status RecordPass(Recorder* recorder, const Buffer& data, const Pass& pass, bool inverse) const;

  FftKernels() = default;
  std::unique_ptr<ComputePipeline> fft_;
  std::unique_ptr<ComputePipeline> unpack_;
  std::uint32_t max_length_ = 0;
  std::uint32_t max_groups_x_ = 0, max_groups_y_ = 0, max_groups_z_ = 0;
  // exp(-2 pi i m / n) for m in [0, n), for every supported n, from entry twiddle_base_[n].
  Buffer twiddles_;
  std::vector<std::uint32_t> twiddle_base_;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_FFT_VULKAN_H_
