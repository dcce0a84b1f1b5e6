// The Vulkan compute layer: device selection, buffers, pipeline creation, the Recorder's
// barriers, batching and timestamps, and its errors (a Status, never an abort). Runs with the
// validation layer and asserts that it reported no error.
#include "kernels/vulkan/compute.h"

#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "kernels/vulkan/spectral_vulkan.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

TEST_F(VulkanTest, ReportsTheDevice) {
  EXPECT_FALSE(context_->device_name().empty());
  EXPECT_GE(context_->properties().apiVersion, VK_API_VERSION_1_1);
  EXPECT_GE(context_->device_index(), 0);
  EXPECT_NE(context_->queue(), VK_NULL_HANDLE);
  std::cout << "Vulkan device " << context_->device_index() << ": " << context_->device_name()
            << (context_->validation_enabled() ? " (validation on)" : "") << "\n";
}

TEST_F(VulkanTest, PicksTheRequestedDevice) {
  VulkanContextOptions options;
  options.device_index = context_->device_index();
  auto again = VulkanContext::Create(options);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ((*again)->device_name(), context_->device_name());
  EXPECT_EQ((*again)->validation_error_count(), 0);
}

TEST_F(VulkanTest, RejectsADeviceIndexOutOfRange) {
  VulkanContextOptions options;
  options.device_index = 1000;
  auto bad = VulkanContext::Create(options);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument) << bad.status();
}

TEST_F(VulkanTest, BuffersAreMappedAndKeepTheirContents) {
  Result<Buffer> b = context_->CreateBuffer(1000);
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->size(), 1000u);
  ASSERT_NE(b->data(), nullptr);
  Span<std::uint32_t> words = b->as<std::uint32_t>();
  EXPECT_EQ(words.size(), 250u);
  for (std::uint32_t i = 0; i < words.size(); ++i) words[i] = i * 3;
  Buffer moved = *std::move(b);
  EXPECT_EQ(moved.as<std::uint32_t>()[249], 747u);
}

TEST_F(VulkanTest, RejectsBadBufferSizes) {
  EXPECT_EQ(context_->CreateBuffer(0).status().code(), StatusCode::kInvalidArgument);
  const std::size_t too_big = std::size_t{context_->limits().maxStorageBufferRange} + 1;
  EXPECT_EQ(context_->CreateBuffer(too_big).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(VulkanTest, RejectsBadPipelines) {
  const std::vector<std::uint32_t> empty;
  EXPECT_EQ(ComputePipeline::Create(*context_, "x", empty, {Access::kRead}, 0).status().code(),
            StatusCode::kInvalidArgument);
  const std::vector<std::uint32_t> words = {0x07230203};
  EXPECT_EQ(ComputePipeline::Create(*context_, "x", words, {Access::kRead}, 6).status().code(),
            StatusCode::kInvalidArgument);  // push constants not a multiple of 4
}

// Several independent correlations share no written buffer: no barrier between them; a chain
// that reads what the previous dispatch wrote gets one.
class RecorderTest : public VulkanTest {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    auto kernels = SpectralKernels::Create(*context_);
    ASSERT_TRUE(kernels.ok()) << kernels.status();
    kernels_ = *std::move(kernels);
    a_ = MakeBuffer(kN * 8);
    b_ = MakeBuffer(kN * 4);
    z_ = MakeBuffer(kN * 8);
    y_ = MakeBuffer(kN * 8);
    patch_ = MakeBuffer(sizeof(CorrelatePatch));
    request_ = MakeBuffer(sizeof(UpdateRequest));
    for (int i = 0; i < kN; ++i) {
      a_.as<float>()[2 * i] = 1.f;
      a_.as<float>()[2 * i + 1] = 0.f;
      b_.as<float>()[i] = 1.f;
      z_.as<float>()[2 * i] = static_cast<float>(i);
      z_.as<float>()[2 * i + 1] = 1.f;
      y_.as<float>()[2 * i] = 2.f;
      y_.as<float>()[2 * i + 1] = 0.f;
    }
    patch_.as<CorrelatePatch>()[0] = {0, 0.f};
    request_.as<UpdateRequest>()[0] = {0, 0, 1.f, kOwnSample};
  }

  CorrelateArgs Correlate(const Buffer* out) {
    CorrelateArgs args;
    args.n = kN;
    args.channels = 1;
    args.patches = 1;
    args.models = 1;
    args.numerators = &a_;
    args.denominators = &b_;
    args.samples = &z_;
    args.patch_params = &patch_;
    args.responses = out;
    return args;
  }

  static constexpr int kN = 100;
  std::unique_ptr<SpectralKernels> kernels_;
  Buffer a_, b_, z_, y_, patch_, request_;
};

TEST_F(RecorderTest, IndependentDispatchesNeedNoBarrier) {
  auto recorder = Recorder::Create(*context_);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  std::vector<Buffer> outs;
  for (int i = 0; i < 3; ++i) outs.push_back(MakeBuffer(kN * 8));
  for (const Buffer& out : outs) {
    ASSERT_TRUE(kernels_->RecordCorrelate(recorder->get(), Correlate(&out)).ok());
  }
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_dispatch_count(), 3);
  EXPECT_EQ((*recorder)->last_barrier_count(), 0);
  for (const Buffer& out : outs) {
    EXPECT_FLOAT_EQ(out.as<float>()[2 * 10], 10.f);  // conj(1) * (10 + i) / (1 + 0)
    EXPECT_FLOAT_EQ(out.as<float>()[2 * 10 + 1], 1.f);
  }
  // Reusable: a second chain on the same recorder.
  ASSERT_TRUE(kernels_->RecordCorrelate(recorder->get(), Correlate(&outs[0])).ok());
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_dispatch_count(), 1);
  // An empty submission is a no-op.
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_dispatch_count(), 0);
}

// A descriptor set is made once per pipeline and buffer combination and reused by every later
// submission (the steady frames of a tracker allocate none); a new buffer, even one that gets a
// destroyed buffer's handle, gets a set of its own; beyond max_cached_sets the least recently
// used sets are freed and results stay right.
TEST_F(RecorderTest, DescriptorSetsAreMadeOncePerPipelineAndBuffers) {
  RecorderOptions options;
  options.max_cached_sets = 8;
  auto recorder = Recorder::Create(*context_, options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  Recorder& r = **recorder;
  Buffer out = MakeBuffer(kN * 8);
  for (int frame = 0; frame < 5; ++frame) {
    ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&out)).ok());
    ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&out)).ok());  // same set, twice
    ASSERT_TRUE(r.Submit().ok());
    EXPECT_EQ(r.sets_allocated(), 1u) << "frame " << frame;
  }
  EXPECT_FLOAT_EQ(out.as<float>()[2 * 10], 10.f);
  // Other buffers: another set. A buffer made after one was destroyed is new, whatever its handle.
  std::uint64_t first_id = 0;
  {
    Buffer other = MakeBuffer(kN * 8);
    first_id = other.id();
    ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&other)).ok());
    ASSERT_TRUE(r.Submit().ok());
    EXPECT_EQ(r.sets_allocated(), 2u);
    EXPECT_FLOAT_EQ(other.as<float>()[2 * 10], 10.f);
  }
  Buffer again = MakeBuffer(kN * 8);
  EXPECT_NE(again.id(), first_id);
  EXPECT_NE(again.id(), 0u);
  ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&again)).ok());
  ASSERT_TRUE(r.Submit().ok());
  EXPECT_EQ(r.sets_allocated(), 3u);
  EXPECT_FLOAT_EQ(again.as<float>()[2 * 33], 33.f);
  // Twenty outputs in one submission: more than the cache holds. Those of the recording under
  // way are never freed (all 20 are bound in it); the next submission evicts old ones.
  std::vector<Buffer> outs;
  for (int i = 0; i < 20; ++i) outs.push_back(MakeBuffer(kN * 8));
  for (const Buffer& o : outs) ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&o)).ok());
  ASSERT_TRUE(r.Submit().ok());
  EXPECT_EQ(r.sets_allocated(), 23u);
  for (const Buffer& o : outs) EXPECT_FLOAT_EQ(o.as<float>()[2 * 42], 42.f);
  ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&out)).ok());
  ASSERT_TRUE(r.Submit().ok());
  EXPECT_LE(r.sets_cached(), 23u);
  for (const Buffer& o : outs) o.as<float>()[2 * 42] = -1.f;
  for (const Buffer& o : outs) ASSERT_TRUE(kernels_->RecordCorrelate(&r, Correlate(&o)).ok());
  ASSERT_TRUE(r.Submit().ok());
  for (const Buffer& o : outs) EXPECT_FLOAT_EQ(o.as<float>()[2 * 42], 42.f);
  EXPECT_LE(r.sets_cached(), 21u + 6u);  // bounded: evicted down to 6 before growing again
  EXPECT_EQ(context_->validation_error_count(), 0);
}

TEST_F(RecorderTest, DependentDispatchesGetABarrier) {
  auto recorder = Recorder::Create(*context_);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  Buffer out = MakeBuffer(kN * 8);
  // Update (rate 1, label 2, sample z): A = 2 z, B = |z|^2; then correlate z with it (RAW).
  UpdateArgs update;
  update.n = kN;
  update.channels = 1;
  update.requests = 1;
  update.models = 1;
  update.labels = 1;
  update.samples = &z_;
  update.label_spectra = &y_;
  update.request_params = &request_;
  update.numerators = &a_;
  update.denominators = &b_;
  ASSERT_TRUE(kernels_->RecordUpdate(recorder->get(), update).ok());
  ASSERT_TRUE(kernels_->RecordCorrelate(recorder->get(), Correlate(&out)).ok());
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_barrier_count(), 1);
  // G = conj(2 z) z / |z|^2 = 2 (lambda = 0).
  for (int i : {0, 1, 50, 99}) {
    EXPECT_FLOAT_EQ(out.as<float>()[2 * i], 2.f) << i;
    EXPECT_NEAR(out.as<float>()[2 * i + 1], 0.f, 1e-6f) << i;
  }
}

TEST_F(RecorderTest, RejectsBadDispatches) {
  auto recorder = Recorder::Create(*context_);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  Buffer small = MakeBuffer(8);
  EXPECT_EQ(kernels_->RecordCorrelate(recorder->get(), Correlate(&small)).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(kernels_->RecordCorrelate(recorder->get(), Correlate(nullptr)).code(),
            StatusCode::kInvalidArgument);
  CorrelateArgs no_channels = Correlate(&small);
  no_channels.channels = 0;
  EXPECT_EQ(kernels_->RecordCorrelate(recorder->get(), no_channels).code(),
            StatusCode::kInvalidArgument);
  // Nothing was recorded.
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_dispatch_count(), 0);
}

TEST_F(RecorderTest, ManyDispatchesInOneSubmission) {
  // More dispatches than one descriptor pool holds, each timed.
  RecorderOptions options;
  options.timestamps = true;
  auto recorder = Recorder::Create(*context_, options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  Buffer out = MakeBuffer(kN * 8);
  for (int i = 0; i < 150; ++i) {
    ASSERT_TRUE(kernels_->RecordCorrelate(recorder->get(), Correlate(&out)).ok());
  }
  ASSERT_TRUE((*recorder)->Submit().ok());
  EXPECT_EQ((*recorder)->last_dispatch_count(), 150);
  EXPECT_EQ((*recorder)->last_barrier_count(), 149);  // each rewrites `out`: WAW
  if (context_->timestamps_supported()) {
    EXPECT_EQ((*recorder)->timings().size(), 150u);
  } else {
    EXPECT_TRUE((*recorder)->timings().empty());
  }
  EXPECT_FLOAT_EQ(out.as<float>()[2 * 7], 7.f);
}

// The messenger counts what the validation layer reports (so the zero asserted by every
// test's TearDown means something). Uses its own context: the error is deliberate.
TEST(VulkanValidationTest, CountsValidationErrors) {
  VulkanContextOptions options;
  options.validation = true;
  auto context = VulkanContext::Create(options);
  if (context.status().code() == StatusCode::kUnavailable) {
    GTEST_SKIP() << "no Vulkan device: " << context.status().message();
  }
  ASSERT_TRUE(context.ok()) << context.status();
  if (!(*context)->validation_enabled()) GTEST_SKIP() << "validation layer not installed";
  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = 256;
  info.usage = 0;  // invalid: VUID-VkBufferCreateInfo-usage-requiredbitmask
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer buffer = VK_NULL_HANDLE;
  const VkResult result = vkCreateBuffer((*context)->device(), &info, nullptr, &buffer);
  if (result == VK_SUCCESS) vkDestroyBuffer((*context)->device(), buffer, nullptr);
  EXPECT_GE((*context)->validation_error_count(), 1);
  ASSERT_FALSE((*context)->validation_errors().empty());
}

}  // namespace
}  // namespace wingman::kernels::vulkan
