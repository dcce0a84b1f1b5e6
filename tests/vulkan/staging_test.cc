// Device-local buffers and the host transfers that reach them (VulkanContext::Upload, Download,
// Copy) with staging forced (force_staging), so that on lavapipe, whose only memory type is
// host-visible, the path of a discrete GPU runs: kDevice buffers unmapped, round trips at
// offsets, device-to-device copies, transfers ordered with dispatches, bad ranges; and the Vulkan
// backend's models (trained, read, written, copied, moved by pool growth) and responses equal bit
// for bit with and without staging. The rest of the backend's tests also run with staging forced
// (ctest's staging.* variants, WINGMAN_VK_FORCE_STAGING=1).
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "kernels/backend.h"
#include "kernels/opencv_interop.h"
#include "kernels/vulkan/backend_vulkan.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/spectral_vulkan.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

// Bytes 0, 1, ... offset by `seed`, wrapping.
std::vector<std::uint8_t> Pattern(std::size_t bytes, std::uint8_t seed) {
  std::vector<std::uint8_t> out(bytes);
  std::iota(out.begin(), out.end(), seed);
  return out;
}

// The fixture's context (default options) and a second one on the same device with staging
// forced; both must end without a validation error.
class VulkanStagingTest : public VulkanTest {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    VulkanContextOptions options;
    options.device_index = context_->device_index();
    options.force_staging = true;
    auto staged = VulkanContext::Create(options);
    ASSERT_TRUE(staged.ok()) << staged.status();
    staged_ = *std::move(staged);
  }
  void TearDown() override {
    VulkanTest::TearDown();
    if (staged_ == nullptr) return;
    std::string report;
    for (const std::string& m : staged_->validation_errors()) report += m + "\n";
    EXPECT_EQ(staged_->validation_error_count(), 0) << report;
  }

  Buffer Make(VulkanContext& context, std::size_t bytes, Residency residency) {
    Result<Buffer> b = context.CreateBuffer(bytes, residency);
    EXPECT_TRUE(b.ok()) << b.status();
    return b.ok() ? *std::move(b) : Buffer();
  }

  std::vector<std::uint8_t> Read(const Buffer& buffer, std::size_t offset, std::size_t bytes) {
    std::vector<std::uint8_t> out(bytes);
    const Status s = staged_->Download(buffer, offset, out.data(), bytes);
    EXPECT_TRUE(s.ok()) << s;
    return out;
  }

  std::unique_ptr<VulkanContext> staged_;
};

TEST_F(VulkanStagingTest, ForcedStagingLeavesDeviceBuffersUnmappedAndHostBuffersMapped) {
  Buffer device = Make(*staged_, 1000, Residency::kDevice);
  EXPECT_FALSE(device.mapped());
  EXPECT_EQ(device.data(), nullptr);
  EXPECT_TRUE(device.as<float>().empty());
  EXPECT_EQ(device.size(), 1000u);
  Buffer host = Make(*staged_, 1000, Residency::kHost);
  EXPECT_TRUE(host.mapped());
  EXPECT_EQ(host.as<float>().size(), 250u);
  // Without forcing, a CPU device's device memory is host memory: mapped, no staging.
  Buffer plain = Make(*context_, 1000, Residency::kDevice);
  if (context_->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU) {
    EXPECT_TRUE(plain.mapped());
  }
  // Upload and Download work on it either way.
  const std::vector<std::uint8_t> bytes = Pattern(300, 7);
  ASSERT_TRUE(context_->Upload(plain, 500, bytes.data(), bytes.size()).ok());
  std::vector<std::uint8_t> back(300);
  ASSERT_TRUE(context_->Download(plain, 500, back.data(), back.size()).ok());
  EXPECT_EQ(back, bytes);
}

TEST_F(VulkanStagingTest, UploadDownloadAndCopyRoundTripAtOffsets) {
  constexpr std::size_t kBytes = 70000;  // larger than the first staged transfer: staging grows
  Buffer a = Make(*staged_, kBytes, Residency::kDevice);
  Buffer b = Make(*staged_, kBytes, Residency::kDevice);
  Buffer host = Make(*staged_, kBytes, Residency::kHost);
  ASSERT_FALSE(a.mapped());
  ASSERT_FALSE(b.mapped());

  // A small transfer at an odd offset, then the whole buffer, then a range over part of it.
  const std::vector<std::uint8_t> small = Pattern(13, 200);
  ASSERT_TRUE(staged_->Upload(a, 4097, small.data(), small.size()).ok());
  EXPECT_EQ(Read(a, 4097, small.size()), small);
  std::vector<std::uint8_t> expected = Pattern(kBytes, 1);
  ASSERT_TRUE(staged_->Upload(a, 0, expected.data(), expected.size()).ok());
  const std::vector<std::uint8_t> part = Pattern(999, 99);
  ASSERT_TRUE(staged_->Upload(a, 1001, part.data(), part.size()).ok());
  std::copy(part.begin(), part.end(), expected.begin() + 1001);
  EXPECT_EQ(Read(a, 0, kBytes), expected);
  EXPECT_EQ(Read(a, 1500, 3),
            std::vector<std::uint8_t>(expected.begin() + 1500, expected.begin() + 1503));

  // Device to device, between buffers and within one (ranges apart); device to a mapped buffer.
  ASSERT_TRUE(staged_->Copy(a, 100, b, 2000, 1500).ok());
  EXPECT_EQ(Read(b, 2000, 1500),
            std::vector<std::uint8_t>(expected.begin() + 100, expected.begin() + 1600));
  ASSERT_TRUE(staged_->Copy(a, 0, a, 60000, 5000).ok());
  std::copy(expected.begin(), expected.begin() + 5000, expected.begin() + 60000);
  EXPECT_EQ(Read(a, 0, kBytes), expected);
  ASSERT_TRUE(staged_->Copy(a, 10, host, 20, 4000).ok());
  const std::uint8_t* mapped = static_cast<const std::uint8_t*>(host.data());
  EXPECT_EQ(std::vector<std::uint8_t>(mapped + 20, mapped + 4020),
            std::vector<std::uint8_t>(expected.begin() + 10, expected.begin() + 4010));
  // A mapped buffer also reads and writes through the same calls (a memcpy).
  ASSERT_TRUE(staged_->Upload(host, 5, small.data(), small.size()).ok());
  EXPECT_EQ(Read(host, 5, small.size()), small);
}

TEST_F(VulkanStagingTest, BadRangesAreInvalidArguments) {
  Buffer a = Make(*staged_, 256, Residency::kDevice);
  std::vector<std::uint8_t> bytes(512);
  EXPECT_EQ(staged_->Upload(a, 0, bytes.data(), 257).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(staged_->Upload(a, 300, bytes.data(), 0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(staged_->Download(a, 200, bytes.data(), 57).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(staged_->Copy(a, 0, a, 100, 101).code(), StatusCode::kInvalidArgument);  // overlap
  EXPECT_EQ(staged_->Copy(a, 0, Buffer(), 0, 4).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(staged_->Upload(a, 256, bytes.data(), 0).ok());  // empty, at the end
  EXPECT_TRUE(staged_->Copy(a, 0, a, 128, 128).ok());          // adjacent, not overlapping
}

// Upload, dispatches and Download in sequence see each other's writes: the transfers' barriers
// order them against the Recorder's submissions on the same queue.
TEST_F(VulkanStagingTest, TransfersAreOrderedWithDispatches) {
  constexpr std::uint32_t kN = 100;
  auto kernels = SpectralKernels::Create(*staged_);
  ASSERT_TRUE(kernels.ok()) << kernels.status();
  auto recorder = Recorder::Create(*staged_);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  Buffer num = Make(*staged_, kN * 8, Residency::kDevice);
  Buffer den = Make(*staged_, kN * 4, Residency::kDevice);
  Buffer sample = Make(*staged_, kN * 8, Residency::kDevice);
  Buffer label = Make(*staged_, kN * 8, Residency::kDevice);
  Buffer out = Make(*staged_, kN * 8, Residency::kDevice);
  Buffer patch = Make(*staged_, sizeof(CorrelatePatch), Residency::kHost);
  Buffer request = Make(*staged_, sizeof(UpdateRequest), Residency::kHost);
  std::vector<float> z(2 * kN), y(2 * kN);
  for (std::uint32_t i = 0; i < kN; ++i) {
    z[2 * i] = static_cast<float>(i);
    z[2 * i + 1] = 1.f;
    y[2 * i] = 2.f;
    y[2 * i + 1] = 0.f;
  }
  ASSERT_TRUE(staged_->Upload(sample, 0, z.data(), sizeof(float) * z.size()).ok());
  ASSERT_TRUE(staged_->Upload(label, 0, y.data(), sizeof(float) * y.size()).ok());
  patch.as<CorrelatePatch>()[0] = {0, 0.f};
  request.as<UpdateRequest>()[0] = {0, 0, 1.f, kOwnSample};
  // Learn (rate 1, label 2): A = 2 z, B = |z|^2; then correlate z with it: G = 2.
  UpdateArgs update;
  update.n = kN;
  update.channels = 1;
  update.requests = 1;
  update.models = 1;
  update.labels = 1;
  update.samples = &sample;
  update.label_spectra = &label;
  update.request_params = &request;
  update.numerators = &num;
  update.denominators = &den;
  ASSERT_TRUE((*kernels)->RecordUpdate(recorder->get(), update).ok());
  CorrelateArgs correlate;
  correlate.n = kN;
  correlate.channels = 1;
  correlate.patches = 1;
  correlate.models = 1;
  correlate.numerators = &num;
  correlate.denominators = &den;
  correlate.samples = &sample;
  correlate.patch_params = &patch;
  correlate.responses = &out;
  ASSERT_TRUE((*kernels)->RecordCorrelate(recorder->get(), correlate).ok());
  ASSERT_TRUE((*recorder)->Submit().ok());
  std::vector<float> g(2 * kN), a(2 * kN), b(kN);
  ASSERT_TRUE(staged_->Download(out, 0, g.data(), sizeof(float) * g.size()).ok());
  ASSERT_TRUE(staged_->Download(num, 0, a.data(), sizeof(float) * a.size()).ok());
  ASSERT_TRUE(staged_->Download(den, 0, b.data(), sizeof(float) * b.size()).ok());
  for (std::uint32_t i : {0u, 1u, 50u, 99u}) {
    EXPECT_FLOAT_EQ(g[2 * i], 2.f) << i;
    EXPECT_NEAR(g[2 * i + 1], 0.f, 1e-6f) << i;
    EXPECT_FLOAT_EQ(a[2 * i], 2.f * static_cast<float>(i)) << i;
    EXPECT_FLOAT_EQ(b[i], static_cast<float>(i * i + 1)) << i;
  }
  // A new sample uploaded over the old one is what the next submission reads.
  for (float& v : z) v *= 3.f;
  ASSERT_TRUE(staged_->Upload(sample, 0, z.data(), sizeof(float) * z.size()).ok());
  ASSERT_TRUE((*kernels)->RecordCorrelate(recorder->get(), correlate).ok());
  ASSERT_TRUE((*recorder)->Submit().ok());
  ASSERT_TRUE(staged_->Download(out, 0, g.data(), sizeof(float) * g.size()).ok());
  EXPECT_FLOAT_EQ(g[2 * 50], 6.f);  // conj(2 z) (3 z) / |z|^2
}

}  // namespace
}  // namespace wingman::kernels::vulkan

namespace wingman::kernels {
namespace {

// The same work on a Vulkan backend with and without forced staging gives the same models and
// responses, bit for bit: the staging path moves bytes, it computes nothing.
TEST(VulkanStagingBackendTest, ModelsAreEqualWithAndWithoutStaging) {
  std::unique_ptr<Backend> backends[2];
  for (int staged = 0; staged < 2; ++staged) {
    VulkanBackendOptions options;
    options.validation = true;
    options.force_staging = staged == 1;
    auto b = CreateVulkanBackend(options);
    if (b.status().code() == StatusCode::kUnavailable)
      GTEST_SKIP() << "no Vulkan device: " << b.status();
    ASSERT_TRUE(b.ok()) << b.status();
    backends[staged] = *std::move(b);
  }
  cv::Mat image(240, 320, CV_8UC1);
  cv::randu(image, 0, 255);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 2.0);
  cv::rectangle(image, cv::Rect(150, 100, 30, 24), cv::Scalar(250), -1);
  cv::Mat shifted;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 3.5, 0, 1, -2.25);
  cv::warpAffine(image, shifted, m, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const Frame f0 = FrameOf(image, 1), f1 = FrameOf(shifted, 2);
  const Window w{{165.f, 112.f}, {100.f, 90.f}};
  TranslationSpec spec;
  spec.cells = {24, 20};
  spec.cell_size = 4;
  spec.label_sigma = 1.2f;
  spec.lambda = 1e-2f;
  ScaleSpec scale_spec;
  scale_spec.num_scales = 17;
  scale_spec.scale_step = 1.03f;
  scale_spec.patch_px = {24, 20};
  scale_spec.cell_size = 4;

  struct Outcome {
    TranslationFilterState trained, after_growth, copied, written;
    std::vector<TranslationDetectResult> detected;
    std::vector<ScaleDetectResult> scaled;
  } outcome[2];
  for (int staged = 0; staged < 2; ++staged) {
    Backend& b = *backends[staged];
    Outcome& o = outcome[staged];
    std::vector<ModelId> ids;
    for (int i = 0; i < 4; ++i) ids.push_back(b.CreateTranslationModel(spec).value());
    ASSERT_TRUE(b.UpdateTranslation(f0, {{ids[0], w, 1.f}}).ok());
    ASSERT_TRUE(b.UpdateTranslation(f1, {{ids[0], w, 0.2f}}).ok());
    ASSERT_TRUE(b.ReadTranslationFilter(ids[0], &o.trained).ok());
    // A fifth model outgrows the first pool (4 slots): the models move to new buffers.
    ids.push_back(b.CreateTranslationModel(spec).value());
    ASSERT_TRUE(b.ReadTranslationFilter(ids[0], &o.after_growth).ok());
    ASSERT_TRUE(b.CopyModel(ids[0], ids[4]).ok());
    ASSERT_TRUE(b.ReadTranslationFilter(ids[4], &o.copied).ok());
    ASSERT_TRUE(b.WriteTranslationFilter(ids[2], o.trained).ok());
    ASSERT_TRUE(b.ReadTranslationFilter(ids[2], &o.written).ok());
    const std::vector<TranslationDetectRequest> requests = {
        {ids[0], w, true}, {ids[2], w, true}, {ids[4], w, false}};
    ASSERT_TRUE(b.DetectTranslation(f1, requests, &o.detected).ok());
    const ModelId scale = b.CreateScaleModel(scale_spec).value();
    ASSERT_TRUE(b.UpdateScale(f0, {{scale, w.center, {30.f, 24.f}, 1.f}}).ok());
    const ScaleDetectRequest sr{scale, w.center, {31.f, 25.f}};
    ASSERT_TRUE(b.DetectScale(f1, {&sr, 1}, &o.scaled).ok());
    EXPECT_EQ(AsVulkanBackend(&b)->validation_error_count(), 0) << "staged " << staged;
  }

  const auto expect_equal = [](const TranslationFilterState& x, const TranslationFilterState& y,
                               const std::string& what) {
    ASSERT_EQ(x.numerators.size(), y.numerators.size()) << what;
    for (size_t c = 0; c < x.numerators.size(); ++c) {
      EXPECT_EQ(
          cv::norm(kernels::MatOf(x.numerators[c]), kernels::MatOf(y.numerators[c]), cv::NORM_INF),
          0.0)
          << what << " " << c;
    }
    EXPECT_EQ(cv::norm(kernels::MatOf(x.denominator), kernels::MatOf(y.denominator), cv::NORM_INF),
              0.0)
        << what;
  };
  const TranslationFilterState& reference = outcome[0].trained;
  EXPECT_GT(cv::norm(kernels::MatOf(reference.denominator), cv::NORM_INF),
            0.0);  // a trained model, not zeros
  for (int staged = 0; staged < 2; ++staged) {
    const Outcome& o = outcome[staged];
    const std::string what = staged ? "staged" : "mapped";
    expect_equal(reference, o.trained, what + " trained");
    expect_equal(reference, o.after_growth, what + " after pool growth");
    expect_equal(reference, o.copied, what + " copied");
    expect_equal(reference, o.written, what + " written");
  }
  for (size_t i = 0; i < outcome[0].detected.size(); ++i) {
    const TranslationDetectResult& x = outcome[0].detected[i];
    const TranslationDetectResult& y = outcome[1].detected[i];
    EXPECT_EQ(x.shift_cells, y.shift_cells) << i;
    EXPECT_EQ(x.psr, y.psr) << i;
    EXPECT_EQ(x.apce, y.apce) << i;
    ASSERT_EQ(x.response.empty(), y.response.empty()) << i;
    if (!x.response.empty()) {
      EXPECT_EQ(cv::norm(kernels::MatOf(x.response), kernels::MatOf(y.response), cv::NORM_INF), 0.0)
          << i;
    }
  }
  EXPECT_FALSE(outcome[1].detected[0].response.empty());
  EXPECT_EQ(outcome[0].scaled[0].response, outcome[1].scaled[0].response);
  EXPECT_EQ(outcome[0].scaled[0].peak_offset, outcome[1].scaled[0].peak_offset);
}

}  // namespace
}  // namespace wingman::kernels
