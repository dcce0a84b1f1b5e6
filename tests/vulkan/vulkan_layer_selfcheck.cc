// Proof that the Vulkan compute layer stands on the Vulkan loader alone: linked to
// wingman_kernels_vulkan and nothing else (no gtest, OpenCV or abseil; ctest's
// vulkan_layer_links_only_vulkan reads its ldd), it creates a context on whatever device exists,
// transforms a hand-made 12 x 20 complex grid forward (checking the DC term against the host's
// sum, so that a transform doing nothing cannot pass) and back, and compares the result with the
// input. Prints one line. Exit status: 0 passed, 1 failed, 77 no Vulkan device (ctest: skipped).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <vector>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/fft_vulkan.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {
namespace {

constexpr int kSkipped = 77;         // ctest's SKIP_RETURN_CODE
constexpr std::uint32_t kRows = 12;  // radices 4 x 3: two stages per column
constexpr std::uint32_t kCols = 20;  // radices 4 x 5
constexpr double kTolerance = 1e-4;

int Fail(const char* what, const Status& status) {
  std::printf("vulkan_layer_selfcheck: FAILED: %s: %s\n", what, status.ToString().c_str());
  return 1;
}

int Run() {
  Result<std::unique_ptr<VulkanContext>> context = VulkanContext::Create();
  if (context.status().code() == StatusCode::kUnavailable) {
    std::printf("vulkan_layer_selfcheck: skipped, no Vulkan device: %s\n",
                context.status().message().c_str());
    return kSkipped;
  }
  if (!context.ok()) return Fail("context", context.status());
  const VulkanContext& device = **context;
  Result<std::unique_ptr<FftKernels>> fft = FftKernels::Create(device);
  if (!fft.ok()) return Fail("FFT kernels", fft.status());
  Result<std::unique_ptr<Recorder>> recorder = Recorder::Create(device);
  if (!recorder.ok()) return Fail("recorder", recorder.status());
  Result<Buffer> buffer = device.CreateBuffer(kRows * kCols * 2 * sizeof(float));
  if (!buffer.ok()) return Fail("buffer", buffer.status());

  // Interleaved (re, im): a sawtooth in the real parts, a sine in the imaginary ones (no symmetry
  // that would hide a wrong index).
  std::vector<float> input(2 * kRows * kCols);
  double sum_re = 0.0, sum_im = 0.0;
  for (std::uint32_t i = 0; i < kRows * kCols; ++i) {
    input[2 * i] = 0.25f + 0.01f * static_cast<float>(i % 37);
    input[2 * i + 1] = static_cast<float>(std::sin(0.7 * i));
    sum_re += input[2 * i];
    sum_im += input[2 * i + 1];
  }
  Span<float> data = buffer->as<float>();
  std::copy(input.begin(), input.end(), data.begin());

  Status status = (*fft)->Record2D(recorder->get(), *buffer, kRows, kCols, 1, /*inverse=*/false);
  if (status.ok()) status = (*recorder)->Submit();
  if (!status.ok()) return Fail("forward FFT", status);
  const double dc_error = std::hypot(data[0] - sum_re, data[1] - sum_im);
  if (!(dc_error <= kTolerance * std::hypot(sum_re, sum_im))) {
    std::printf("vulkan_layer_selfcheck: FAILED: forward FFT DC term (%g, %g), expected (%g, %g)\n",
                data[0], data[1], sum_re, sum_im);
    return 1;
  }

  status = (*fft)->Record2D(recorder->get(), *buffer, kRows, kCols, 1, /*inverse=*/true);
  if (status.ok()) status = (*recorder)->Submit();
  if (!status.ok()) return Fail("inverse FFT", status);
  double max_error = 0.0;
  for (std::size_t i = 0; i < input.size(); ++i) {
    max_error = std::max(max_error, static_cast<double>(std::abs(data[i] - input[i])));
  }
  if (!(max_error <= kTolerance)) {
    std::printf("vulkan_layer_selfcheck: FAILED: round trip error %g > %g\n", max_error,
                kTolerance);
    return 1;
  }
  if (device.validation_error_count() > 0) {
    std::printf("vulkan_layer_selfcheck: FAILED: %d validation errors, the first: %s\n",
                device.validation_error_count(), device.validation_errors().front().c_str());
    return 1;
  }
  std::printf("vulkan_layer_selfcheck: %ux%u FFT round trip on '%s'%s: max error %.1e (limit %g)\n",
              kRows, kCols, device.device_name().c_str(),
              device.validation_enabled() ? " (validation on)" : "", max_error, kTolerance);
  return 0;
}

}  // namespace
}  // namespace wingman::kernels::vulkan

int main() { return wingman::kernels::vulkan::Run(); }
