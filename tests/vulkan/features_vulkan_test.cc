// Parity of the Vulkan feature kernels (sample.comp, fhog_histogram.comp, fhog_features.comp)
// with their CPU references, kernels/cpu/patch_cpu.h SampleBilinear and kernels/cpu/fhog_cpu.h
// ComputeFhog: batched sampling of random regions (border replication, up- and down-sampling,
// two regions in one dispatch), fHOG of random, hand-checkable and real (synthetic-scene)
// patches at several grid and cell sizes, window on/off, real/complex output, the whole chain
// sample -> fHOG in one submission, and the argument errors. Runs with the validation layer and
// asserts that it reported no error.
//
// Tolerances:
//  - sampling: 1e-4 gray levels against cpu::SampleBilinear. The shader evaluates the CPU's
//    sample coordinate X = center + (u + 0.5 - out / 2) * step, t = X / k - 0.5 on the frame's
//    block grid (region index floor(t) - origin / k) operation for operation (precise), so on
//    lavapipe the two are bit-identical; the bound |dt| x local slope is still computed per
//    batch (it is 0 where the device rounds like the CPU) and the measured differences are
//    printed.
//  - fHOG: 2e-4 per feature value when both sides see the same patch. The shaders mirror the
//    CPU's float operations and summation orders (precise, no fused multiply-add), so the
//    orientation choice, including exact ties on integer-valued patches, is the CPU's; no value
//    is allowed to differ by more (on lavapipe they are bit-identical).
//  - sampling + fHOG with the tracker's float geometry (TrackerGeometryEndToEnd): on lavapipe
//    both are bit-identical (0 of 41472 values differ). A device that rounds the sample
//    coordinates differently feeds fHOG patches that differ by the sampling bound above; the
//    features follow continuously (the orientation votes are interpolated, fhog_cpu.h), but a
//    nearly flat cell's block normalization magnifies them, so the test allows 1 % of the values
//    over 2e-4 and a mean |difference| of 1e-4.
#include "kernels/vulkan/features_vulkan.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "kernels/backend.h"
#include "kernels/cpu/fhog_cpu.h"
#include "kernels/cpu/patch_cpu.h"
#include "kernels/opencv_interop.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "service/sequence/synthetic.h"
#include "tests/kernels/cv_kernels.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

constexpr double kSampleTolerance = 1e-4;  // gray levels
constexpr double kFhogTolerance = 2e-4;    // per feature value

// A region of `rows` x `cols` random gray values in [0, 255] (integers: 8-bit-like, with many
// exact gradient ties; otherwise continuous).
cv::Mat RandomImage(int rows, int cols, bool integer, std::mt19937* rng) {
  cv::Mat m(rows, cols, CV_32FC1);
  std::uniform_real_distribution<float> dist(0.f, 255.f);
  for (int r = 0; r < rows; ++r) {
    float* p = m.ptr<float>(r);
    for (int c = 0; c < cols; ++c) p[c] = integer ? std::floor(dist(*rng)) : dist(*rng);
  }
  return m;
}

cpu::SourceRegion MakeRegion(cv::Mat gray, cv::Point origin, int decimation) {
  cpu::SourceRegion r;
  r.gray = PlaneOf(gray);
  r.origin = origin;
  r.decimation = decimation;
  return r;
}

// One patch to sample: a window of a region, mapped to window_px output pixels.
struct PatchSpec {
  int region = 0;  // index into the regions of the batch
  Window window;
};

// Where a batch's regions lie in the regions buffer.
std::vector<std::uint32_t> RegionOffsets(const std::vector<cpu::SourceRegion>& regions) {
  std::vector<std::uint32_t> offsets;
  std::uint32_t at = 0;
  for (const cpu::SourceRegion& r : regions) {
    offsets.push_back(at);
    at += static_cast<std::uint32_t>(r.gray.total());
  }
  return offsets;
}

SampleParams ParamsFor(const cpu::SourceRegion& region, std::uint32_t offset, const Window& w,
                       const cv::Size& window_px, const cv::Size& out_size) {
  SampleGeometry g;
  g.center_x = w.center.x;
  g.center_y = w.center.y;
  g.step_x = w.size.width / window_px.width;  // cpu::SampleBilinear's step
  g.step_y = w.size.height / window_px.height;
  g.origin_x = region.origin.x;
  g.origin_y = region.origin.y;
  g.decimation = region.decimation;
  g.out_width = static_cast<std::uint32_t>(out_size.width);
  g.out_height = static_cast<std::uint32_t>(out_size.height);
  return MakeSampleParams(g, offset, static_cast<std::uint32_t>(region.gray.cols()),
                          static_cast<std::uint32_t>(region.gray.rows()));
}

// The shader's arithmetic on the host (the CPU's, operation for operation).
cv::Mat MirrorSample(const cpu::SourceRegion& region, const SampleParams& p,
                     const cv::Size& out_size) {
  cv::Mat out(out_size, CV_32FC1);
  const int max_c = region.gray.cols() - 1, max_r = region.gray.rows() - 1;
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = p.center_y + (v + 0.5f - 0.5f * out_size.height) * p.step_y;
    const float ty = Y / p.decimation - 0.5f;
    const float fy = std::floor(ty);
    const float ay = ty - fy;
    const int k = static_cast<int>(p.decimation);
    const int iy = static_cast<int>(fy) - static_cast<int>(p.origin_y) / k;
    const float* r0 = region.gray.row(std::clamp(iy, 0, max_r));
    const float* r1 = region.gray.row(std::clamp(iy + 1, 0, max_r));
    for (int u = 0; u < out_size.width; ++u) {
      const float X = p.center_x + (u + 0.5f - 0.5f * out_size.width) * p.step_x;
      const float tx = X / p.decimation - 0.5f;
      const float fx = std::floor(tx);
      const float ax = tx - fx;
      const int ix = static_cast<int>(fx) - static_cast<int>(p.origin_x) / k;
      const int c0 = std::clamp(ix, 0, max_c);
      const int c1 = std::clamp(ix + 1, 0, max_c);
      const float top = r0[c0] + ax * (r0[c1] - r0[c0]);
      const float bot = r1[c0] + ax * (r1[c1] - r1[c0]);
      out.at<float>(v, u) = top + ay * (bot - top);
    }
  }
  return out;
}

// max |t_cpu - t_shader| over a patch's columns (x) and rows (y): the sample-coordinate
// difference between cpu::SampleBilinear and the shader.
cv::Point2d CoordinateDifference(const cpu::SourceRegion& region, const Window& w,
                                 const cv::Size& window_px, const cv::Size& out_size,
                                 const SampleParams& p) {
  const float step_x = w.size.width / window_px.width;
  const float step_y = w.size.height / window_px.height;
  const float k = static_cast<float>(region.decimation);
  cv::Point2d d(0.0, 0.0);
  for (int u = 0; u < out_size.width; ++u) {
    const float X = w.center.x + (u + 0.5f - 0.5f * out_size.width) * step_x;
    const float t = X / k - 0.5f;
    const float Xs = p.center_x + (u + 0.5f - 0.5f * out_size.width) * p.step_x;
    d.x = std::max(d.x, std::abs(double{t} - (Xs / p.decimation - 0.5f)));
  }
  for (int v = 0; v < out_size.height; ++v) {
    const float Y = w.center.y + (v + 0.5f - 0.5f * out_size.height) * step_y;
    const float t = Y / k - 0.5f;
    const float Ys = p.center_y + (v + 0.5f - 0.5f * out_size.height) * p.step_y;
    d.y = std::max(d.y, std::abs(double{t} - (Ys / p.decimation - 0.5f)));
  }
  return d;
}

// The largest difference between horizontally (x) and vertically (y) adjacent region pixels:
// the bilinear interpolant's slope bound along each axis.
cv::Point2d MaxSlope(const cv::Mat& gray) {
  cv::Point2d s(0.0, 0.0);
  for (int r = 0; r < gray.rows; ++r) {
    for (int c = 0; c < gray.cols; ++c) {
      if (c + 1 < gray.cols) {
        s.x = std::max(s.x, double{std::abs(gray.at<float>(r, c + 1) - gray.at<float>(r, c))});
      }
      if (r + 1 < gray.rows) {
        s.y = std::max(s.y, double{std::abs(gray.at<float>(r + 1, c) - gray.at<float>(r, c))});
      }
    }
  }
  return s;
}

double MaxAbsDiff(const cv::Mat& a, const float* b) {
  double d = 0.0;
  for (int r = 0; r < a.rows; ++r) {
    for (int c = 0; c < a.cols; ++c) {
      d = std::max(d, std::abs(double{a.at<float>(r, c)} - b[r * a.cols + c]));
    }
  }
  return d;
}

// Windows on a dyadic grid: center multiples of 1/8 px, size = window_px * a power-of-two
// fraction, integer origins and k in {1, 2, 4}. Every float operation of both the CPU's and the
// shader's sample coordinates is then exact, so they must agree to float rounding of the
// interpolation alone.
Window DyadicWindow(const cv::Size& window_px, std::mt19937* rng) {
  static constexpr float kSteps[] = {0.375f, 0.5f, 0.75f, 1.f, 1.25f, 1.5f, 2.f, 2.5f};
  std::uniform_int_distribution<int> step(0, 7), pos(-160, 480);
  Window w;
  w.center = {pos(*rng) / 8.f + 20.f, pos(*rng) / 8.f + 10.f};
  w.size = {window_px.width * kSteps[step(*rng)], window_px.height * kSteps[step(*rng)]};
  return w;
}

// FhogArgs::packed_pairs output (channels 2c, 2c + 1 as the real and imaginary parts of complex
// image c) back to P x 32 x plane values.
std::vector<float> UnpackPairs(const float* packed, std::size_t patches, std::size_t plane) {
  std::vector<float> out(patches * kFeatureChannels * plane);
  for (std::size_t p = 0; p < patches; ++p) {
    for (std::size_t c = 0; c < static_cast<std::size_t>(kFeatureChannels); ++c) {
      for (std::size_t at = 0; at < plane; ++at) {
        out[(p * kFeatureChannels + c) * plane + at] =
            packed[2 * ((p * (kFeatureChannels / 2) + c / 2) * plane + at) + c % 2];
      }
    }
  }
  return out;
}

class FeaturesVulkanTest : public VulkanTest {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    auto kernels = FeatureKernels::Create(*context_);
    ASSERT_TRUE(kernels.ok()) << kernels.status();
    kernels_ = *std::move(kernels);
    RecorderOptions options;
    options.timestamps = true;
    auto recorder = Recorder::Create(*context_, options);
    ASSERT_TRUE(recorder.ok()) << recorder.status();
    recorder_ = *std::move(recorder);
  }

  Buffer UploadFloats(const float* data, std::size_t count) {
    Buffer b = MakeBuffer(std::max<std::size_t>(count, 1) * sizeof(float));
    if (b.data() != nullptr && count > 0) std::memcpy(b.data(), data, count * sizeof(float));
    return b;
  }

  // Concatenates the regions' pixels into one buffer.
  Buffer UploadRegions(const std::vector<cpu::SourceRegion>& regions) {
    std::vector<float> all;
    for (const cpu::SourceRegion& r : regions) {
      all.insert(all.end(), r.gray.data(), r.gray.data() + r.gray.total());
    }
    return UploadFloats(all.data(), all.size());
  }

  // Samples `specs` on the device in one dispatch; returns P x out_size floats.
  std::vector<float> SampleOnDevice(const std::vector<cpu::SourceRegion>& regions,
                                    const std::vector<SampleParams>& params,
                                    const cv::Size& out_size) {
    Buffer region_buffer = UploadRegions(regions);
    Buffer param_buffer = MakeBuffer(params.size() * sizeof(SampleParams));
    std::memcpy(param_buffer.data(), params.data(), params.size() * sizeof(SampleParams));
    const std::size_t floats = params.size() * out_size.area();
    Buffer out = MakeBuffer(floats * sizeof(float));
    SampleArgs args;
    args.out_width = out_size.width;
    args.out_height = out_size.height;
    args.patches = static_cast<std::uint32_t>(params.size());
    args.regions = &region_buffer;
    args.params = &param_buffer;
    args.patches_out = &out;
    const Status recorded = kernels_->RecordSample(recorder_.get(), args);
    EXPECT_TRUE(recorded.ok()) << recorded;
    const Status submitted = recorder_->Submit();
    EXPECT_TRUE(submitted.ok()) << submitted;
    EXPECT_EQ(recorder_->last_dispatch_count(), 1);
    std::vector<float> host(floats);
    std::memcpy(host.data(), out.data(), floats * sizeof(float));
    return host;
  }

  // fHOG of `patches` on the device (one submission); returns the P x 32 x rows x cols values
  // (unpacked from the channel pairs when packed).
  std::vector<float> FhogOnDevice(const std::vector<cv::Mat>& patches, int rows, int cols, int cell,
                                  const std::vector<float>* window, bool packed,
                                  float share_band_degrees = cpu::kTranslationShareBand) {
    std::vector<float> pixels;
    for (const cv::Mat& p : patches) {
      EXPECT_EQ(p.rows, (rows + 2) * cell);
      EXPECT_EQ(p.cols, (cols + 2) * cell);
      const cv::Mat c = p.isContinuous() ? p : p.clone();
      pixels.insert(pixels.end(), c.ptr<float>(), c.ptr<float>() + c.total());
    }
    Buffer in = UploadFloats(pixels.data(), pixels.size());
    const std::size_t values = patches.size() * kFeatureChannels * rows * cols;
    Buffer out = MakeBuffer(values * sizeof(float));
    // NaN-fill: every output value must be written.
    std::vector<float> nan(values, std::nanf(""));
    std::memcpy(out.data(), nan.data(), nan.size() * sizeof(float));
    Buffer scratch = MakeBuffer(FeatureKernels::ScratchBytes(rows, cols, cell, patches.size()));
    Buffer window_buffer;
    if (window != nullptr) window_buffer = UploadFloats(window->data(), window->size());
    FhogArgs args;
    args.rows = rows;
    args.cols = cols;
    args.cell_size = cell;
    args.patches = static_cast<std::uint32_t>(patches.size());
    args.patches_in = &in;
    args.window = window != nullptr ? &window_buffer : nullptr;
    args.packed_pairs = packed;
    args.share_band_degrees = share_band_degrees;
    args.out = &out;
    args.scratch = &scratch;
    const Status recorded = kernels_->RecordFhog(recorder_.get(), args);
    EXPECT_TRUE(recorded.ok()) << recorded;
    const Status submitted = recorder_->Submit();
    EXPECT_TRUE(submitted.ok()) << submitted;
    // Gradients, histograms, features: each reads what the one before wrote.
    EXPECT_EQ(recorder_->last_dispatch_count(), 3);
    EXPECT_EQ(recorder_->last_barrier_count(), 2);
    const float* got = static_cast<const float*>(out.data());
    return packed ? UnpackPairs(got, patches.size(), static_cast<std::size_t>(rows) * cols)
                  : std::vector<float>(got, got + values);
  }

  std::unique_ptr<FeatureKernels> kernels_;
  std::unique_ptr<Recorder> recorder_;
};

// cpu::ComputeFhog of every patch, times the window when given, concatenated like the device.
std::vector<float> FhogOnCpu(const std::vector<cv::Mat>& patches, int cell,
                             const std::vector<float>* window,
                             float share_band_degrees = cpu::kTranslationShareBand) {
  std::vector<float> all;
  cpu::FeatureMap f;
  for (const cv::Mat& p : patches) {
    cpu::ComputeFhog(p, cell, &f, share_band_degrees);
    const std::size_t plane = static_cast<std::size_t>(f.rows) * f.cols;
    for (std::size_t i = 0; i < f.data.size(); ++i) {
      all.push_back(window != nullptr ? f.data[i] * (*window)[i % plane] : f.data[i]);
    }
  }
  return all;
}

struct Comparison {
  double max_diff = 0.0;
  std::size_t over = 0;  // values differing by more than the tolerance
  std::size_t worst = 0;
  std::size_t nan = 0;
};

Comparison Compare(const std::vector<float>& got, const std::vector<float>& want,
                   double tolerance) {
  Comparison c;
  EXPECT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < std::min(got.size(), want.size()); ++i) {
    if (!std::isfinite(got[i])) {
      ++c.nan;
      continue;
    }
    const double d = std::abs(double{got[i]} - want[i]);
    if (d > c.max_diff) {
      c.max_diff = d;
      c.worst = i;
    }
    if (d > tolerance) ++c.over;
  }
  return c;
}

// Where value i of a P x 32 x rows x cols array lies.
std::string Where(std::size_t i, int rows, int cols) {
  const std::size_t plane = static_cast<std::size_t>(rows) * cols;
  return "patch " + std::to_string(i / (plane * kFeatureChannels)) + " channel " +
         std::to_string(i / plane % kFeatureChannels) + " cell (" +
         std::to_string(i % plane / cols) + ", " + std::to_string(i % cols) + ")";
}

std::vector<float> RandomWindow(int rows, int cols, std::mt19937* rng) {
  std::uniform_real_distribution<float> dist(0.f, 1.f);
  std::vector<float> w(static_cast<std::size_t>(rows) * cols);
  for (float& v : w) v = dist(*rng);
  return w;
}

// ---------------------------------------------------------------------------------------------
// Sampling.

struct SampleCase {
  int patches;
  cv::Size window_px;  // the window maps to this many output pixels
  int margin;          // output = window_px + 2 * margin per axis (the fHOG ring)
};

void PrintTo(const SampleCase& c, std::ostream* os) {
  *os << "P" << c.patches << " " << c.window_px.width << "x" << c.window_px.height << "+"
      << c.margin;
}

class SampleParityTest : public FeaturesVulkanTest,
                         public ::testing::WithParamInterface<SampleCase> {};

// Two regions of different sizes and decimations; windows up- and down-sampled (steps 0.375 to
// 2.5 region px), many reaching past the region (replicated border).
TEST_P(SampleParityTest, DyadicWindowsMatchCpu) {
  const SampleCase c = GetParam();
  const cv::Size out_size = c.window_px + cv::Size(2 * c.margin, 2 * c.margin);
  std::mt19937 rng(11 + c.patches);
  std::vector<cpu::SourceRegion> regions;
  regions.push_back(MakeRegion(RandomImage(70, 90, false, &rng), {-8, 4}, 1));
  regions.push_back(MakeRegion(RandomImage(41, 37, true, &rng), {16, -12}, 2));
  regions.push_back(MakeRegion(RandomImage(23, 29, false, &rng), {0, 0}, 4));
  const std::vector<std::uint32_t> offsets = RegionOffsets(regions);
  std::vector<PatchSpec> specs(c.patches);
  std::vector<SampleParams> params;
  for (int i = 0; i < c.patches; ++i) {
    specs[i].region = c.patches == 1 ? 1 : i % 3;
    specs[i].window = DyadicWindow(c.window_px, &rng);
    params.push_back(ParamsFor(regions[specs[i].region], offsets[specs[i].region],
                               specs[i].window, c.window_px, out_size));
  }
  const std::vector<float> got = SampleOnDevice(regions, params, out_size);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(c.patches) * out_size.area());
  double worst = 0.0;
  for (int i = 0; i < c.patches; ++i) {
    cv::Mat want;
    cpu::SampleBilinear(regions[specs[i].region], specs[i].window, c.window_px, out_size, &want);
    const double d = MaxAbsDiff(want, got.data() + static_cast<std::size_t>(i) * out_size.area());
    EXPECT_LE(d, kSampleTolerance) << "patch " << i;
    worst = std::max(worst, d);
  }
  std::cout << "dyadic sampling, max |gpu - cpu| = " << worst << " gray levels\n";
}

// Arbitrary float geometry (random centers, sizes and decimations 1..3, windows partly outside):
// the device equals the host mirror of its arithmetic, and cpu::SampleBilinear within the bound
// that the sample-coordinate difference allows (see the file comment).
TEST_P(SampleParityTest, ArbitraryWindowsMatchCpuWithinCoordinateRounding) {
  const SampleCase c = GetParam();
  const cv::Size out_size = c.window_px + cv::Size(2 * c.margin, 2 * c.margin);
  std::mt19937 rng(71 + c.patches);
  std::vector<cpu::SourceRegion> regions;
  regions.push_back(MakeRegion(RandomImage(64, 80, false, &rng), {300, 207}, 3));  // aligned to k
  regions.push_back(MakeRegion(RandomImage(50, 60, true, &rng), {-20, 400}, 1));
  const std::vector<std::uint32_t> offsets = RegionOffsets(regions);
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  std::vector<PatchSpec> specs(c.patches);
  std::vector<SampleParams> params;
  for (int i = 0; i < c.patches; ++i) {
    PatchSpec& s = specs[i];
    s.region = i % 2;
    const cpu::SourceRegion& r = regions[s.region];
    const cv::Rect frame = r.frame_rect();
    // Centers anywhere over the region and a little beyond; 0.3x to 3x the output resolution.
    s.window.center = {frame.x + frame.width * (1.2f * unit(rng) - 0.1f),
                       frame.y + frame.height * (1.2f * unit(rng) - 0.1f)};
    const float scale = r.decimation * (0.3f + 2.7f * unit(rng));
    s.window.size = {c.window_px.width * scale * (0.9f + 0.2f * unit(rng)),
                     c.window_px.height * scale * (0.9f + 0.2f * unit(rng))};
    params.push_back(ParamsFor(r, offsets[s.region], s.window, c.window_px, out_size));
  }
  const std::vector<float> got = SampleOnDevice(regions, params, out_size);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(c.patches) * out_size.area());
  double worst_mirror = 0.0, worst_cpu = 0.0, worst_bound = 0.0;
  for (int i = 0; i < c.patches; ++i) {
    const cpu::SourceRegion& r = regions[specs[i].region];
    const float* patch = got.data() + static_cast<std::size_t>(i) * out_size.area();
    const double mirror = MaxAbsDiff(MirrorSample(r, params[i], out_size), patch);
    EXPECT_LE(mirror, kSampleTolerance) << "patch " << i << " against the shader's arithmetic";
    cv::Mat want;
    cpu::SampleBilinear(r, specs[i].window, c.window_px, out_size, &want);
    const cv::Point2d dt = CoordinateDifference(r, specs[i].window, c.window_px, out_size,
                                                params[i]);
    const cv::Point2d slope = MaxSlope(MatOf(r.gray));
    const double bound = kSampleTolerance + dt.x * slope.x + dt.y * slope.y;
    const double d = MaxAbsDiff(want, patch);
    EXPECT_LE(d, bound) << "patch " << i << ": |dt| = " << dt.x << ", " << dt.y;
    worst_mirror = std::max(worst_mirror, mirror);
    worst_cpu = std::max(worst_cpu, d);
    worst_bound = std::max(worst_bound, bound);
  }
  std::cout << "arbitrary sampling: max |gpu - mirror| = " << worst_mirror
            << ", max |gpu - cpu| = " << worst_cpu << " (largest bound " << worst_bound
            << ") gray levels on noise regions\n";
}

INSTANTIATE_TEST_SUITE_P(Batches, SampleParityTest,
                         ::testing::Values(SampleCase{1, {144, 144}, 4},   // translation window
                                           SampleCase{33, {28, 16}, 4},   // the scale samples
                                           SampleCase{25, {40, 40}, 4},   // block search
                                           SampleCase{3, {17, 9}, 0}));   // odd sizes

// A patch entirely outside its region replicates the nearest border pixel(s); a region that does
// not fit the buffer gives zeros instead of reading past it.
TEST_F(FeaturesVulkanTest, SampleReplicatesBorderAndGuardsRegions) {
  std::mt19937 rng(5);
  std::vector<cpu::SourceRegion> regions;
  regions.push_back(MakeRegion(RandomImage(10, 12, true, &rng), {0, 0}, 1));
  const cv::Size px(8, 8);
  const Window far_left_top{{-100.f, -50.f}, {8.f, 8.f}};
  const Window far_right{{300.f, 5.f}, {8.f, 8.f}};
  std::vector<SampleParams> params = {ParamsFor(regions[0], 0, far_left_top, px, px),
                                      ParamsFor(regions[0], 0, far_right, px, px),
                                      ParamsFor(regions[0], 100, far_right, px, px)};
  const std::vector<float> got = SampleOnDevice(regions, params, px);
  for (int i = 0; i < px.area(); ++i) {
    EXPECT_EQ(got[i], regions[0].gray.at(0, 0));
    // Rows: t_y = v + 1 exactly; columns clamped to the last one.
    EXPECT_EQ(got[px.area() + i], regions[0].gray.at(i / px.width + 1, 11));
    EXPECT_EQ(got[2 * px.area() + i], 0.f);  // 100 + 120 floats > the 120 in the buffer
  }
  cv::Mat want;
  cpu::SampleBilinear(regions[0], far_right, px, px, &want);
  EXPECT_LE(MaxAbsDiff(want, got.data() + px.area()), kSampleTolerance);
}

// ---------------------------------------------------------------------------------------------
// fHOG.

struct FhogCase {
  int rows, cols, cell, patches;
  bool window, complex, integer_pixels;
};

void PrintTo(const FhogCase& c, std::ostream* os) {
  *os << c.rows << "x" << c.cols << " cells of " << c.cell << " px, P" << c.patches
      << (c.window ? " window" : "") << (c.complex ? " packed" : " real")
      << (c.integer_pixels ? " integer" : " continuous");
}

class FhogParityTest : public FeaturesVulkanTest, public ::testing::WithParamInterface<FhogCase> {};

// Random patches (noise: every orientation, many truncations; integer pixels: many exact ties
// between orientation axes, e.g. gx = 0 between 80 and 100 degrees).
TEST_P(FhogParityTest, RandomPatchesMatchCpu) {
  const FhogCase c = GetParam();
  std::mt19937 rng(1000 + c.rows * 7 + c.cols + c.cell + c.patches);
  std::vector<cv::Mat> patches;
  for (int i = 0; i < c.patches; ++i) {
    patches.push_back(RandomImage((c.rows + 2) * c.cell, (c.cols + 2) * c.cell, c.integer_pixels,
                                  &rng));
  }
  const std::vector<float> window = RandomWindow(c.rows, c.cols, &rng);
  const std::vector<float>* w = c.window ? &window : nullptr;
  const std::vector<float> got = FhogOnDevice(patches, c.rows, c.cols, c.cell, w, c.complex);
  const std::vector<float> want = FhogOnCpu(patches, c.cell, w);
  const Comparison cmp = Compare(got, want, kFhogTolerance);
  EXPECT_EQ(cmp.nan, 0u);
  EXPECT_EQ(cmp.over, 0u) << "worst at " << Where(cmp.worst, c.rows, c.cols) << ": "
                          << got[cmp.worst] << " vs " << want[cmp.worst];
  EXPECT_LE(cmp.max_diff, kFhogTolerance);
  std::cout << "fhog max |gpu - cpu| = " << cmp.max_diff << " over " << got.size()
            << " values\n";
}

// The scale filter's band (votes shared within 0.5 deg of a bin boundary) matches the CPU's too.
TEST_P(FhogParityTest, ScaleShareBandMatchesCpu) {
  const FhogCase c = GetParam();
  std::mt19937 rng(2000 + c.rows * 7 + c.cols + c.cell + c.patches);
  std::vector<cv::Mat> patches;
  for (int i = 0; i < c.patches; ++i) {
    patches.push_back(
        RandomImage((c.rows + 2) * c.cell, (c.cols + 2) * c.cell, c.integer_pixels, &rng));
  }
  const std::vector<float> got =
      FhogOnDevice(patches, c.rows, c.cols, c.cell, nullptr, c.complex, cpu::kScaleShareBand);
  const std::vector<float> want = FhogOnCpu(patches, c.cell, nullptr, cpu::kScaleShareBand);
  const Comparison cmp = Compare(got, want, kFhogTolerance);
  EXPECT_EQ(cmp.nan, 0u);
  EXPECT_EQ(cmp.over, 0u) << "worst at " << Where(cmp.worst, c.rows, c.cols);
}

// Smooth images: a plane I = 128 + a x + b y (angles 0, 40, 90, 130 and 17 degrees: on a bin's
// axis, on the boundary between two, and between) gives every pixel the same two votes, and the
// features equal the CPU's.
TEST_P(FhogParityTest, SmoothGradientsMatchCpu) {
  const FhogCase c = GetParam();
  std::vector<cv::Mat> patches;
  const float angles[] = {0.f, 40.f, 90.f, 130.f, 17.f};
  for (int i = 0; i < c.patches; ++i) {
    const float a = angles[i % 5] * static_cast<float>(M_PI) / 180.f;
    const float slope = 0.3f + 0.1f * (i % 7);
    cv::Mat p((c.rows + 2) * c.cell, (c.cols + 2) * c.cell, CV_32FC1);
    for (int y = 0; y < p.rows; ++y) {
      for (int x = 0; x < p.cols; ++x) {
        p.at<float>(y, x) = 128.f + slope * (std::cos(a) * (x - p.cols / 2) +
                                             std::sin(a) * (y - p.rows / 2));
      }
    }
    patches.push_back(p);
  }
  const std::vector<float> got = FhogOnDevice(patches, c.rows, c.cols, c.cell, nullptr, c.complex);
  const std::vector<float> want = FhogOnCpu(patches, c.cell, nullptr);
  const Comparison cmp = Compare(got, want, kFhogTolerance);
  EXPECT_EQ(cmp.nan, 0u);
  EXPECT_EQ(cmp.over, 0u) << "worst at " << Where(cmp.worst, c.rows, c.cols);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, FhogParityTest,
    ::testing::Values(FhogCase{36, 36, 4, 1, false, false, false},  // tracker window
                      FhogCase{30, 40, 4, 25, true, true, true},    // 25 blocks, FFT-ready
                      FhogCase{5, 7, 4, 33, true, false, true},     // 33 scale samples
                      FhogCase{40, 30, 4, 2, true, true, false},
                      FhogCase{8, 11, 1, 3, false, true, true},     // cell 1
                      FhogCase{12, 10, 2, 4, true, false, false},   // cell 2
                      FhogCase{7, 9, 6, 3, false, false, true},     // cell 6 (1/6 inexact)
                      FhogCase{1, 1, 3, 2, true, true, false}));    // the smallest grid

// Hand check, as in tests/kernels/fhog_test.cc: a horizontal ramp I = 100 + x has gradient
// (2, 0) everywhere: every vote goes to signed bin 0, each inner cell's h[0] = 2 * cell^2 and
// every block normalization gives h * n >= 0.5, truncated to 0.2. So channel 0 and 18 are
// 0.5 * 4 * 0.2 = 0.4, the texture channels 27..30 are 0.2357 * 0.2, every other fHOG channel is
// 0, and the intensity is the cell's mean / 255 - 0.5. Also with the window and complex output.
TEST_F(FeaturesVulkanTest, HorizontalRampHandChecked) {
  for (const int cell : {4, 2}) {
    const int rows = 6, cols = 9;
    cv::Mat p((rows + 2) * cell, (cols + 2) * cell, CV_32FC1);
    for (int y = 0; y < p.rows; ++y) {
      for (int x = 0; x < p.cols; ++x) p.at<float>(y, x) = 100.f + x;
    }
    std::mt19937 rng(3);
    const std::vector<float> window = RandomWindow(rows, cols, &rng);
    const std::vector<float> got = FhogOnDevice({p}, rows, cols, cell, &window, true);
    const int plane = rows * cols;
    for (int i = 0; i < plane; ++i) {
      const float w = window[i];
      const int x = i % cols;
      // Cell x covers pixels (x + 1) * cell .. (x + 2) * cell - 1.
      const float mean = 100.f + (x + 1) * cell + 0.5f * (cell - 1);
      for (int ch = 0; ch < kFeatureChannels; ++ch) {
        float want = 0.f;
        if (ch == 0 || ch == 18) want = 0.4f;
        if (ch >= 27 && ch <= 30) want = 0.2357f * 0.2f;
        if (ch == 31) want = mean / 255.f - 0.5f;
        EXPECT_NEAR(got[ch * plane + i], want * w, 1e-5) << "cell " << cell << " channel " << ch
                                                         << " at " << i;
      }
    }
  }
}

// A uniform patch: no gradient, every fHOG channel exactly 0, intensity v / 255 - 0.5.
TEST_F(FeaturesVulkanTest, UniformPatchHasOnlyIntensity) {
  const int rows = 4, cols = 5, cell = 4;
  const cv::Mat p((rows + 2) * cell, (cols + 2) * cell, CV_32FC1, cv::Scalar(51));
  const std::vector<float> got = FhogOnDevice({p}, rows, cols, cell, nullptr, false);
  for (int ch = 0; ch < kFhogChannels; ++ch) {
    for (int i = 0; i < rows * cols; ++i) ASSERT_EQ(got[ch * rows * cols + i], 0.f);
  }
  for (int i = 0; i < rows * cols; ++i) {
    EXPECT_NEAR(got[kFhogChannels * rows * cols + i], 51.f / 255.f - 0.5f, 1e-6);
  }
}

// ---------------------------------------------------------------------------------------------
// A real image: the synthetic day scene, sampled like the CPU backend's TranslationSpectra and
// ScaleSpectrum.

class RealImageTest : public FeaturesVulkanTest {
 protected:
  void SetUp() override {
    FeaturesVulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    sequence::SyntheticOptions options;
    options.num_frames = 10;
    auto seq = sequence::SyntheticSequence::Create(options);
    ASSERT_TRUE(seq.ok()) << seq.status();
    auto frame = (*seq)->Frame(3);
    ASSERT_TRUE(frame.ok()) << frame.status();
    frame_ = *frame;
    const sequence::SyntheticFrameInfo& info = (*seq)->info(3);
    target_ = {info.center, {options.target_size.width * info.scale,
                             options.target_size.height * info.scale}};
  }

  // The region a set of windows needs, as the CPU backend extracts it (with its padding).
  cpu::SourceRegion RegionFor(const Window& outer, int k) {
    const cv::Rect need = cpu::WindowFootprint(outer, k);
    const int pad = std::max(4 * k, static_cast<int>(0.15f * std::max(need.width, need.height)));
    cv::Rect rect(need.x - pad, need.y - pad, need.width + 2 * pad, need.height + 2 * pad);
    rect.x = static_cast<int>(std::floor(static_cast<float>(rect.x) / k)) * k;
    rect.y = static_cast<int>(std::floor(static_cast<float>(rect.y) / k)) * k;
    cpu::SourceRegion r;
    cpu::ExtractRegion(frame_, rect, k, false, &r);
    return r;
  }

  cv::Mat frame_;
  Window target_;
};

// fHOG of the CPU-sampled translation window (36x36 cells of 4 px) and of the 33 scale samples
// equals the CPU's, value for value.
TEST_F(RealImageTest, FhogOfSampledPatchesMatchesCpu) {
  const int cell = 4;
  const cv::Size cells(36, 36);
  const cv::Size window_px = cells * cell;
  const cv::Size patch_px = window_px + cv::Size(2 * cell, 2 * cell);
  const float pad = 1.f * 0.5f * (target_.size.width + target_.size.height);
  const Window window{target_.center, {target_.size.width + pad, target_.size.height + pad}};
  const int k = cpu::DecimationFor(window.size, window_px);
  const Window extended{window.center,
                        {window.size.width * patch_px.width / window_px.width,
                         window.size.height * patch_px.height / window_px.height}};
  const cpu::SourceRegion region = RegionFor(extended, k);
  cv::Mat patch;
  cpu::SampleBilinear(region, window, window_px, patch_px, &patch);
  std::mt19937 rng(8);
  const std::vector<float> hann = RandomWindow(cells.height, cells.width, &rng);
  {
    const std::vector<float> got = FhogOnDevice({patch}, cells.height, cells.width, cell, &hann,
                                                true);
    const std::vector<float> want = FhogOnCpu({patch}, cell, &hann);
    const Comparison cmp = Compare(got, want, kFhogTolerance);
    EXPECT_EQ(cmp.over + cmp.nan, 0u) << Where(cmp.worst, cells.height, cells.width);
    std::cout << "real translation window: fhog max |gpu - cpu| = " << cmp.max_diff << "\n";
  }

  // Scale samples: 33 windows of base * 1.02^n, 7x4 cells (a 28x16-px model, area <= 512).
  const cv::Size scale_px(28, 16);
  const cv::Size scale_patch = scale_px + cv::Size(2 * cell, 2 * cell);
  std::vector<cv::Mat> samples;
  const int k_scale = cpu::DecimationFor(target_.size * std::pow(1.02f, -16.f), scale_px);
  const Window outer{target_.center, target_.size * std::pow(1.02f, 16.f) * 1.5f};
  const cpu::SourceRegion scale_region = RegionFor(outer, k_scale);
  for (int n = 0; n < 33; ++n) {
    const Window w{target_.center, target_.size * std::pow(1.02f, static_cast<float>(n - 16))};
    cv::Mat s;
    cpu::SampleBilinear(scale_region, w, scale_px, scale_patch, &s);
    samples.push_back(s);
  }
  const std::vector<float> got = FhogOnDevice(samples, 4, 7, cell, nullptr, false);
  const std::vector<float> want = FhogOnCpu(samples, cell, nullptr);
  const Comparison cmp = Compare(got, want, kFhogTolerance);
  EXPECT_EQ(cmp.over + cmp.nan, 0u) << Where(cmp.worst, 4, 7);
  std::cout << "real scale samples: fhog max |gpu - cpu| = " << cmp.max_diff << "\n";
}

// The tracker's own float geometry (translation window and 33 scale samples): device sampling
// differs from the CPU's by the sample-coordinate rounding only (bounded as in
// ArbitraryWindowsMatchCpuWithinCoordinateRounding), and the fHOG of the device's samples stays
// close to the CPU's features: a sampling difference of a few 1e-3 gray levels moves the
// features continuously, but a nearly flat cell's normalization can magnify it past the fHOG
// tolerance; the share of such values is measured and bounded.
TEST_F(RealImageTest, TrackerGeometryEndToEnd) {
  const int cell = 4;
  struct Batch {
    cv::Size cells;
    std::vector<Window> windows;
    int k = 1;
    cpu::SourceRegion region;
  };
  std::vector<Batch> batches(2);
  {
    Batch& b = batches[0];
    b.cells = {36, 36};
    const float pad = 0.5f * (target_.size.width + target_.size.height);
    b.windows.push_back({target_.center + cv::Point2f(0.37f, -0.61f),
                         {target_.size.width + pad, target_.size.height + pad}});
    const cv::Size window_px = b.cells * cell;
    b.k = cpu::DecimationFor(b.windows[0].size, window_px);
    b.region = RegionFor({b.windows[0].center, b.windows[0].size * 1.1f}, b.k);
  }
  {
    Batch& b = batches[1];
    b.cells = {7, 4};
    const cv::Size window_px = b.cells * cell;
    for (int n = 0; n < 33; ++n) {
      b.windows.push_back(
          {target_.center, target_.size * std::pow(1.02f, static_cast<float>(n - 16))});
    }
    b.k = cpu::DecimationFor(target_.size * std::pow(1.02f, -16.f), window_px);
    b.region = RegionFor({target_.center, target_.size * std::pow(1.02f, 16.f) * 1.5f}, b.k);
  }
  for (const Batch& b : batches) {
    const cv::Size window_px = b.cells * cell;
    const cv::Size patch_px = window_px + cv::Size(2 * cell, 2 * cell);
    std::vector<SampleParams> params;
    std::vector<cv::Mat> cpu_patches;
    for (const Window& w : b.windows) {
      params.push_back(ParamsFor(b.region, 0, w, window_px, patch_px));
      cv::Mat p;
      cpu::SampleBilinear(b.region, w, window_px, patch_px, &p);
      cpu_patches.push_back(p);
    }
    const std::vector<float> sampled = SampleOnDevice({b.region}, params, patch_px);
    std::vector<cv::Mat> gpu_patches;
    double worst_sample = 0.0;
    const cv::Point2d slope = MaxSlope(MatOf(b.region.gray));
    for (std::size_t i = 0; i < b.windows.size(); ++i) {
      cv::Mat p(patch_px, CV_32FC1);
      std::memcpy(p.ptr<float>(), sampled.data() + i * patch_px.area(),
                  patch_px.area() * sizeof(float));
      const double d = MaxAbsDiff(cpu_patches[i], p.ptr<float>());
      const cv::Point2d dt = CoordinateDifference(b.region, b.windows[i], window_px, patch_px,
                                                  params[i]);
      EXPECT_LE(d, kSampleTolerance + dt.x * slope.x + dt.y * slope.y) << "patch " << i;
      worst_sample = std::max(worst_sample, d);
      gpu_patches.push_back(p);
    }
    const std::vector<float> got =
        FhogOnDevice(gpu_patches, b.cells.height, b.cells.width, cell, nullptr, false);
    const std::vector<float> want = FhogOnCpu(cpu_patches, cell, nullptr);
    const Comparison cmp = Compare(got, want, kFhogTolerance);
    double sum = 0.0;
    for (std::size_t i = 0; i < got.size(); ++i) sum += std::abs(double{got[i]} - want[i]);
    EXPECT_EQ(cmp.nan, 0u);
    EXPECT_LE(static_cast<double>(cmp.over), 0.01 * got.size());  // at most 1% of the values
    EXPECT_LT(sum / got.size(), 1e-4);                              // mean |difference|
    std::cout << b.windows.size() << " window(s) of " << b.cells.width << "x" << b.cells.height
              << " cells, k = " << b.k << ": sampling max |gpu - cpu| = " << worst_sample
              << " gray levels (slope bound " << slope.x << ", " << slope.y
              << "); fhog: " << cmp.over << " of " << got.size() << " values over "
              << kFhogTolerance << ", max " << cmp.max_diff << ", mean " << sum / got.size()
              << "\n";
  }
}

// The whole chain on the device in one submission (sample -> histogram -> features, two
// barriers): 33 scale samples and 25 block-search windows from two regions in one batch, against
// CPU sampling + CPU fHOG. Dyadic geometry keeps the samples equal, so the features agree to the
// fHOG tolerance.
TEST_F(RealImageTest, SampleThenFhogInOneSubmission) {
  const int cell = 4;
  const cv::Size cells(10, 8);
  const cv::Size window_px = cells * cell;
  const cv::Size patch_px = window_px + cv::Size(2 * cell, 2 * cell);
  const cv::Point2f center(std::round(target_.center.x * 8.f) / 8.f,
                           std::round(target_.center.y * 8.f) / 8.f);
  std::vector<cpu::SourceRegion> regions;
  regions.push_back(RegionFor(Window{center, {160.f, 128.f}}, 1));
  regions.push_back(RegionFor(Window{center, {360.f, 300.f}}, 2));
  const std::vector<std::uint32_t> offsets = RegionOffsets(regions);
  std::vector<PatchSpec> specs;
  for (int n = 0; n < 33; ++n) {  // scale-like: steps 0.75 .. 1.25 in 1/64 increments
    const float step = 0.75f + n / 64.f;
    specs.push_back({0, {center, {window_px.width * step, window_px.height * step}}});
  }
  for (int by = -2; by <= 2; ++by) {  // 5x5 blocks, 24 px apart, at 2 px per output pixel
    for (int bx = -2; bx <= 2; ++bx) {
      specs.push_back({1, {center + cv::Point2f(24.f * bx, 24.f * by),
                           {window_px.width * 2.f, window_px.height * 2.f}}});
    }
  }
  std::vector<SampleParams> params;
  std::vector<cv::Mat> cpu_patches;
  for (const PatchSpec& s : specs) {
    params.push_back(ParamsFor(regions[s.region], offsets[s.region], s.window, window_px,
                               patch_px));
    cv::Mat p;
    cpu::SampleBilinear(regions[s.region], s.window, window_px, patch_px, &p);
    cpu_patches.push_back(p);
  }
  const std::uint32_t count = static_cast<std::uint32_t>(specs.size());
  Buffer region_buffer = UploadRegions(regions);
  Buffer param_buffer = MakeBuffer(count * sizeof(SampleParams));
  std::memcpy(param_buffer.data(), params.data(), count * sizeof(SampleParams));
  Buffer patch_buffer = MakeBuffer(std::size_t{count} * patch_px.area() * sizeof(float));
  const std::size_t values = std::size_t{count} * kFeatureChannels * cells.area();
  Buffer out = MakeBuffer(values * 2 * sizeof(float));
  Buffer scratch = MakeBuffer(FeatureKernels::ScratchBytes(cells.height, cells.width, cell, count));
  SampleArgs sample;
  sample.out_width = patch_px.width;
  sample.out_height = patch_px.height;
  sample.patches = count;
  sample.regions = &region_buffer;
  sample.params = &param_buffer;
  sample.patches_out = &patch_buffer;
  ASSERT_TRUE(kernels_->RecordSample(recorder_.get(), sample).ok());
  FhogArgs fhog;
  fhog.rows = cells.height;
  fhog.cols = cells.width;
  fhog.cell_size = cell;
  fhog.patches = count;
  fhog.patches_in = &patch_buffer;
  fhog.packed_pairs = true;
  fhog.out = &out;
  fhog.scratch = &scratch;
  ASSERT_TRUE(kernels_->RecordFhog(recorder_.get(), fhog).ok());
  const Status submitted = recorder_->Submit();
  ASSERT_TRUE(submitted.ok()) << submitted;
  EXPECT_EQ(recorder_->last_dispatch_count(), 4);  // sample, gradients, histograms, features
  EXPECT_EQ(recorder_->last_barrier_count(), 3);

  const float* patches = static_cast<const float*>(patch_buffer.data());
  for (std::uint32_t i = 0; i < count; ++i) {
    EXPECT_LE(MaxAbsDiff(cpu_patches[i], patches + std::size_t{i} * patch_px.area()),
              kSampleTolerance)
        << "patch " << i;
  }
  const std::vector<float> want = FhogOnCpu(cpu_patches, cell, nullptr);
  const std::vector<float> got = UnpackPairs(static_cast<const float*>(out.data()), count,
                                             static_cast<std::size_t>(cells.area()));
  const Comparison cmp = Compare(got, want, kFhogTolerance);
  EXPECT_EQ(cmp.over + cmp.nan, 0u) << Where(cmp.worst, cells.height, cells.width);
}

// ---------------------------------------------------------------------------------------------
// Errors.

TEST_F(FeaturesVulkanTest, RejectsBadSampleArguments) {
  Buffer regions = MakeBuffer(1024), params = MakeBuffer(2 * sizeof(SampleParams));
  Buffer out = MakeBuffer(2 * 8 * 8 * sizeof(float));
  SampleArgs a;
  a.out_width = 8;
  a.out_height = 8;
  a.patches = 2;
  a.regions = &regions;
  a.params = &params;
  a.patches_out = &out;
  auto expect_invalid = [&](SampleArgs bad, const std::string& fragment) {
    const Status s = kernels_->RecordSample(recorder_.get(), bad);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
    EXPECT_NE(std::string(s.message()).find(fragment), std::string::npos) << s;
  };
  SampleArgs bad = a;
  bad.out_width = 0;
  expect_invalid(bad, "output size 0x8");
  bad = a;
  bad.regions = nullptr;
  expect_invalid(bad, "no region buffer");
  bad = a;
  bad.patches = 3;
  expect_invalid(bad, "parameter buffer has 96 bytes, needs 144");
  bad = a;
  bad.out_height = 9;
  expect_invalid(bad, "patch buffer has 512 bytes, needs 576");
  bad = a;
  bad.patches_out = &regions;
  expect_invalid(bad, "patch buffer is also the region buffer");
  // Nothing was recorded; an empty batch records nothing either.
  bad = a;
  bad.patches = 0;
  EXPECT_TRUE(kernels_->RecordSample(recorder_.get(), bad).ok());
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 0);
}

TEST_F(FeaturesVulkanTest, RejectsBadFhogArguments) {
  const std::uint32_t rows = 3, cols = 4, cell = 4, p = 2;
  Buffer in = MakeBuffer(std::size_t{p} * (rows + 2) * cell * (cols + 2) * cell * 4);
  Buffer out = MakeBuffer(std::size_t{p} * 32 * rows * cols * 4);
  Buffer scratch = MakeBuffer(FeatureKernels::ScratchBytes(rows, cols, cell, p));
  Buffer window = MakeBuffer(rows * cols * 4);
  // 19 floats a cell (18 bins, the energy), 3 a pixel (its two votes and their bins).
  EXPECT_EQ(FeatureKernels::ScratchBytes(rows, cols, cell, p),
            std::size_t{p} * 5 * 6 * (19 + 3 * 16) * 4);
  FhogArgs a;
  a.rows = rows;
  a.cols = cols;
  a.cell_size = cell;
  a.patches = p;
  a.patches_in = &in;
  a.out = &out;
  a.scratch = &scratch;
  a.window = &window;
  auto expect_invalid = [&](FhogArgs bad, const std::string& fragment) {
    const Status s = kernels_->RecordFhog(recorder_.get(), bad);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
    EXPECT_NE(std::string(s.message()).find(fragment), std::string::npos) << s;
  };
  FhogArgs bad = a;
  bad.rows = 0;
  expect_invalid(bad, "must be positive");
  bad = a;
  bad.cell_size = 0;
  expect_invalid(bad, "cell_size 0");
  bad = a;
  bad.cell_size = 1000;
  expect_invalid(bad, "exceed");
  bad = a;
  bad.scratch = nullptr;
  expect_invalid(bad, "no scratch buffer");
  for (const float band : {0.f, -1.f, 10.5f, std::nanf("")}) {
    bad = a;
    bad.share_band_degrees = band;
    expect_invalid(bad, "share_band_degrees");
  }
  bad = a;
  bad.patches_in = nullptr;
  expect_invalid(bad, "no patch buffer");
  bad = a;
  bad.patches = 3;
  expect_invalid(bad, "patch buffer");
  bad = a;
  bad.rows = 4;
  expect_invalid(bad, "patch buffer");
  bad = a;
  bad.out = &in;
  expect_invalid(bad, "output buffer is also the patch buffer");
  bad = a;
  bad.scratch = &window;
  expect_invalid(bad, "scratch buffer has 48 bytes");
  EXPECT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 0);  // no half-recorded chain
}

// ---------------------------------------------------------------------------------------------
// Timings (WINGMAN_VK_TIMINGS=1 only; printed, never asserted): sampling + fHOG of batches of
// 1, 25 and 33 patches at 36x36 and 64x64 cells of 4 px, device (GPU timestamps and wall clock
// of the submission) against the CPU functions on one thread.
TEST_F(FeaturesVulkanTest, PrintTimings) {
  const char* env = std::getenv("WINGMAN_VK_TIMINGS");
  if (env == nullptr || std::string(env) != "1") GTEST_SKIP() << "set WINGMAN_VK_TIMINGS=1";
  using Clock = std::chrono::steady_clock;
  const int cell = 4;
  std::mt19937 rng(1);
  for (const int side : {36, 64}) {
    const cv::Size window_px(side * cell, side * cell);
    const cv::Size patch_px = window_px + cv::Size(2 * cell, 2 * cell);
    std::vector<cpu::SourceRegion> regions;
    regions.push_back(MakeRegion(RandomImage(side * cell * 2, side * cell * 2, true, &rng),
                                 {0, 0}, 1));
    for (const std::uint32_t count : {1u, 25u, 33u}) {
      std::vector<SampleParams> params;
      std::vector<Window> windows;
      for (std::uint32_t i = 0; i < count; ++i) {
        const float f = std::pow(1.02f, static_cast<float>(i) - count / 2);
        windows.push_back({{side * cell * 1.f + i, side * cell * 1.f - i},
                           {window_px.width * f, window_px.height * f}});
        params.push_back(ParamsFor(regions[0], 0, windows.back(), window_px, patch_px));
      }
      Buffer region_buffer = UploadRegions(regions);
      Buffer param_buffer = MakeBuffer(count * sizeof(SampleParams));
      std::memcpy(param_buffer.data(), params.data(), count * sizeof(SampleParams));
      Buffer patch_buffer = MakeBuffer(std::size_t{count} * patch_px.area() * 4);
      Buffer out = MakeBuffer(std::size_t{count} * 32 * side * side * 8);
      Buffer scratch = MakeBuffer(FeatureKernels::ScratchBytes(side, side, cell, count));
      Buffer window = MakeBuffer(side * side * 4);
      SampleArgs sample{static_cast<std::uint32_t>(patch_px.width),
                        static_cast<std::uint32_t>(patch_px.height), count, &region_buffer,
                        &param_buffer, &patch_buffer};
      FhogArgs fhog;
      fhog.rows = fhog.cols = side;
      fhog.cell_size = cell;
      fhog.patches = count;
      fhog.patches_in = &patch_buffer;
      fhog.window = &window;
      fhog.packed_pairs = true;
      fhog.out = &out;
      fhog.scratch = &scratch;
      double best_wall = 1e9, gpu[3] = {0, 0, 0};
      for (int rep = 0; rep < 5; ++rep) {
        const auto t0 = Clock::now();
        ASSERT_TRUE(kernels_->RecordSample(recorder_.get(), sample).ok());
        ASSERT_TRUE(kernels_->RecordFhog(recorder_.get(), fhog).ok());
        ASSERT_TRUE(recorder_->Submit().ok());
        const double wall = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        if (wall < best_wall) {
          best_wall = wall;
          for (std::size_t i = 0; i < 3 && i < recorder_->timings().size(); ++i) {
            gpu[i] = recorder_->timings()[i].milliseconds;
          }
        }
      }
      double best_cpu = 1e9;
      for (int rep = 0; rep < 5; ++rep) {
        const auto t0 = Clock::now();
        cv::Mat p;
        cpu::FeatureMap f;
        for (const Window& w : windows) {
          cpu::SampleBilinear(regions[0], w, window_px, patch_px, &p);
          cpu::ComputeFhog(p, cell, &f);
        }
        best_cpu = std::min(
            best_cpu, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      std::cout << side << "x" << side << " cells, P" << count << ": device "
                << context_->device_name() << " wall " << best_wall << " ms (sample " << gpu[0]
                << ", histogram " << gpu[1] << ", features " << gpu[2] << "); CPU " << best_cpu
                << " ms\n";
    }
  }
}

}  // namespace
}  // namespace wingman::kernels::vulkan
