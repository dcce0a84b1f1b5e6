// Parity of the Vulkan response reductions and scale transforms (kernels/vulkan/response_vulkan.h)
// with their CPU references: peak.comp against cpu::AnalyzeResponse (plus CpuBackend's Staple
// merge) on hand-made, random and Gaussian-peaked maps at several sizes and batches;
// scale_transform.comp against a double-precision DFT and ScaleFilterCpu::Transform;
// scale_peak.comp against a double-precision inverse DFT and cpu::AnalyzeScaleResponse; and the
// whole scale chain (transform, update, update, transform, correlate, peak in one submission)
// against ScaleFilterCpu. Runs with the validation layer and asserts that it reported no error.
// The Timings test prints device and CPU times (no assertion on them).
#include "kernels/vulkan/response_vulkan.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "kernels/backend.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/opencv_interop.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/spectral_vulkan.h"
#include "kernels/vulkan/status.h"
#include "tests/kernels/cv_kernels.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

constexpr double kShiftTolerance = 1e-4;     // cells (or scale samples), absolute
constexpr double kRatioTolerance = 1e-4;     // PSR and APCE of 2-D maps, relative
constexpr double kScalePsrTolerance = 1e-3;  // PSR of the scale chain, relative

template <typename T>
void Upload(const std::vector<T>& host, Buffer* buffer) {
  ASSERT_GE(buffer->size(), host.size() * sizeof(T));
  std::memcpy(buffer->data(), host.data(), host.size() * sizeof(T));
}

template <typename T>
std::vector<T> Download(const Buffer& buffer, std::size_t count) {
  std::vector<T> host(count);
  std::memcpy(host.data(), buffer.data(), count * sizeof(T));
  return host;
}

// |got - want| <= tol * max(|want|, 1).
void ExpectRelative(double got, double want, double tol, const char* what) {
  EXPECT_LE(std::abs(got - want), tol * std::max(std::abs(want), 1.0))
      << what << ": got " << got << ", want " << want;
}

// ------------------------------------------------------------------ 2-D reductions

// One patch of a peak dispatch: the correlation response, its reduction parameters and (when
// the weight is positive) its histogram map.
struct PeakInput {
  cv::Mat response;  // CV_32FC1
  PeakPatch params;
  cv::Mat histogram;  // CV_32FC1, same size; empty where params.histogram_weight == 0
};

// What the CPU backend reports: AnalyzeResponse on the correlation for PSR and APCE, and on
// (1 - w) cf + w hist for the peak, shift and value (CpuBackend::DetectTranslation).
PeakResult CpuPeak(const PeakInput& in) {
  const cpu::PeakStats stats = cpu::AnalyzeResponse(in.response, in.params.exclusion);
  PeakResult r;
  r.peak_x = stats.peak.x;
  r.peak_y = stats.peak.y;
  r.shift_x = stats.shift.x;
  r.shift_y = stats.shift.y;
  r.value = stats.value;
  r.psr = stats.psr;
  r.apce = stats.apce;
  if (in.params.histogram_weight > 0.f) {
    const float w = in.params.histogram_weight;
    cv::Mat merged;
    cv::addWeighted(in.response, 1.f - w, in.histogram, w, 0.0, merged);
    const cpu::PeakStats m = cpu::AnalyzeResponse(merged, in.params.exclusion);
    r.peak_x = m.peak.x;
    r.peak_y = m.peak.y;
    r.shift_x = m.shift.x;
    r.shift_y = m.shift.y;
    r.value = m.value;
  }
  return r;
}

void ExpectPeakEq(const PeakResult& got, const PeakResult& want, int patch) {
  SCOPED_TRACE(::testing::Message() << "patch " << patch);
  EXPECT_EQ(got.peak_x, want.peak_x);
  EXPECT_EQ(got.peak_y, want.peak_y);
  EXPECT_NEAR(got.shift_x, want.shift_x, kShiftTolerance);
  EXPECT_NEAR(got.shift_y, want.shift_y, kShiftTolerance);
  ExpectRelative(got.value, want.value, 1e-6, "value");
  ExpectRelative(got.psr, want.psr, kRatioTolerance, "psr");
  ExpectRelative(got.apce, want.apce, kRatioTolerance, "apce");
}

// Uniform noise in [lo, hi).
cv::Mat RandomMap(int rows, int cols, float lo, float hi, std::mt19937* rng) {
  std::uniform_real_distribution<float> dist(lo, hi);
  cv::Mat m(rows, cols, CV_32FC1);
  for (int i = 0; i < rows * cols; ++i) m.ptr<float>()[i] = dist(*rng);
  return m;
}

// A correlation-like map: a Gaussian peak of height `amplitude` at the sub-cell shift (dx, dy)
// from index (0, 0) (circular), plus Gaussian noise and an offset.
cv::Mat PeakedMap(int rows, int cols, float dx, float dy, float sigma, float amplitude,
                  float noise, float offset, std::mt19937* rng) {
  std::normal_distribution<float> gauss(0.f, noise);
  cv::Mat m(rows, cols, CV_32FC1);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      // Circular distance from the peak.
      float ex = std::fmod(static_cast<float>(x) - dx + 10.f * cols, static_cast<float>(cols));
      float ey = std::fmod(static_cast<float>(y) - dy + 10.f * rows, static_cast<float>(rows));
      ex = std::min(ex, cols - ex);
      ey = std::min(ey, rows - ey);
      m.at<float>(y, x) =
          offset + amplitude * std::exp(-0.5f * (ex * ex + ey * ey) / (sigma * sigma)) +
          gauss(*rng);
    }
  }
  return m;
}

class VulkanResponseTest : public VulkanTest {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    auto kernels = ResponseKernels::Create(*context_);
    ASSERT_TRUE(kernels.ok()) << kernels.status();
    kernels_ = *std::move(kernels);
    auto spectral = SpectralKernels::Create(*context_);
    ASSERT_TRUE(spectral.ok()) << spectral.status();
    spectral_ = *std::move(spectral);
    RecorderOptions options;
    options.timestamps = true;
    auto recorder = Recorder::Create(*context_, options);
    ASSERT_TRUE(recorder.ok()) << recorder.status();
    recorder_ = *std::move(recorder);
  }

  // Runs peak.comp over `inputs` (all the same size) in one dispatch. The imaginary parts of
  // the responses are NaN and the histogram buffer holds the maps in reverse patch order after
  // a gap, NaN elsewhere, so that a wrong read shows.
  std::vector<PeakResult> RunPeak(const std::vector<PeakInput>& inputs) {
    const int rows = inputs[0].response.rows, cols = inputs[0].response.cols;
    const std::size_t n = static_cast<std::size_t>(rows) * cols, p = inputs.size();
    constexpr std::size_t kGap = 7;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> responses(p * n * 2, nan), histograms(kGap + p * n, nan);
    std::vector<PeakPatch> params(p);
    bool any_histogram = false;
    for (std::size_t i = 0; i < p; ++i) {
      EXPECT_EQ(inputs[i].response.rows, rows);
      EXPECT_EQ(inputs[i].response.cols, cols);
      const float* src = inputs[i].response.ptr<float>();
      for (std::size_t j = 0; j < n; ++j) responses[(i * n + j) * 2] = src[j];
      params[i] = inputs[i].params;
      if (inputs[i].params.histogram_weight > 0.f) {
        any_histogram = true;
        params[i].histogram_offset = static_cast<std::uint32_t>(kGap + (p - 1 - i) * n);
        std::memcpy(histograms.data() + params[i].histogram_offset,
                    inputs[i].histogram.ptr<float>(), n * sizeof(float));
      }
    }
    Buffer rb = MakeBuffer(responses.size() * 4), pb = MakeBuffer(p * sizeof(PeakPatch));
    Buffer hb = MakeBuffer(histograms.size() * 4), ob = MakeBuffer(p * sizeof(PeakResult));
    Upload(responses, &rb);
    Upload(params, &pb);
    Upload(histograms, &hb);
    PeakArgs args;
    args.rows = rows;
    args.cols = cols;
    args.patches = static_cast<std::uint32_t>(p);
    args.responses = &rb;
    args.histograms = any_histogram ? &hb : nullptr;
    args.params = &pb;
    args.results = &ob;
    const Status recorded = kernels_->RecordPeak(recorder_.get(), args);
    EXPECT_TRUE(recorded.ok()) << recorded;
    const Status submitted = recorder_->Submit();
    EXPECT_TRUE(submitted.ok()) << submitted;
    EXPECT_EQ(recorder_->last_dispatch_count(), 1);
    return Download<PeakResult>(ob, p);
  }

  std::unique_ptr<ResponseKernels> kernels_;
  std::unique_ptr<SpectralKernels> spectral_;
  std::unique_ptr<Recorder> recorder_;
};

PeakInput Plain(const cv::Mat& response, std::uint32_t exclusion) {
  PeakInput in;
  in.response = response;
  in.params.exclusion = exclusion;
  return in;
}

TEST_F(VulkanResponseTest, SingleSpike) {
  cv::Mat m = cv::Mat::zeros(36, 40, CV_32FC1);
  m.at<float>(5, 7) = 1.f;
  const PeakInput in = Plain(m, 2);
  const PeakResult got = RunPeak({in})[0];
  EXPECT_EQ(got.peak_x, 7);
  EXPECT_EQ(got.peak_y, 5);
  EXPECT_FLOAT_EQ(got.shift_x, 7.f);  // symmetric neighbours: no sub-cell offset
  EXPECT_FLOAT_EQ(got.shift_y, 5.f);
  EXPECT_FLOAT_EQ(got.value, 1.f);
  EXPECT_FLOAT_EQ(got.psr, 0.f);  // a constant sidelobe
  EXPECT_NEAR(got.apce, 36.f * 40.f, 36 * 40 * 1e-6);  // 1 / mean(v^2) = rows * cols
  ExpectPeakEq(got, CpuPeak(in), 0);
}

// Spikes at (0, 0) and at the last cell: the parabola's neighbours wrap around the map and the
// shift wraps to negative values.
TEST_F(VulkanResponseTest, CornerSpikesWrap) {
  const int rows = 36, cols = 40;
  cv::Mat first = cv::Mat::zeros(rows, cols, CV_32FC1);
  first.at<float>(0, 0) = 1.f;
  first.at<float>(0, cols - 1) = 0.6f;  // left neighbour
  first.at<float>(0, 1) = 0.2f;         // right neighbour
  first.at<float>(rows - 1, 0) = 0.1f;  // upper neighbour
  first.at<float>(1, 0) = 0.5f;         // lower neighbour
  cv::Mat last = cv::Mat::zeros(rows, cols, CV_32FC1);
  last.at<float>(rows - 1, cols - 1) = 2.f;
  last.at<float>(rows - 1, 0) = 1.5f;        // right neighbour wraps to x = 0
  last.at<float>(rows - 1, cols - 2) = 0.5f;
  last.at<float>(0, cols - 1) = 0.4f;        // lower neighbour wraps to y = 0
  last.at<float>(rows - 2, cols - 1) = 1.2f;
  const std::vector<PeakInput> inputs = {Plain(first, 1), Plain(last, 3)};
  const std::vector<PeakResult> got = RunPeak(inputs);
  // Vertex offsets 0.5 (l - r) / (l - 2c + r).
  EXPECT_NEAR(got[0].shift_x, 0.5 * (0.6 - 0.2) / (0.6 - 2.0 + 0.2), 1e-6);
  EXPECT_NEAR(got[0].shift_y, 0.5 * (0.1 - 0.5) / (0.1 - 2.0 + 0.5), 1e-6);
  EXPECT_EQ(got[1].peak_x, cols - 1);
  EXPECT_EQ(got[1].peak_y, rows - 1);
  EXPECT_NEAR(got[1].shift_x, -1.0 + 0.5 * (0.5 - 1.5) / (0.5 - 4.0 + 1.5), 1e-6);
  EXPECT_NEAR(got[1].shift_y, -1.0 + 0.5 * (1.2 - 0.4) / (1.2 - 4.0 + 0.4), 1e-6);
  for (int i = 0; i < 2; ++i) ExpectPeakEq(got[i], CpuPeak(inputs[i]), i);
}

// Equal maxima: the first in row-major order wins, also where a later invocation of the
// workgroup holds it (index 250 vs 260 with 256 invocations) and in the merged map.
TEST_F(VulkanResponseTest, EqualMaximaTakeTheFirst) {
  std::mt19937 rng(5);
  const int rows = 36, cols = 40;
  std::vector<PeakInput> inputs;
  for (const auto& [a, b] : {std::pair{250, 260}, std::pair{3, 3 + 256 * 4}, std::pair{1000, 17}}) {
    cv::Mat m = RandomMap(rows, cols, 0.f, 0.5f, &rng);
    m.ptr<float>()[a] = 1.f;
    m.ptr<float>()[b] = 1.f;
    inputs.push_back(Plain(m, 2));
  }
  {  // merged: equal after the merge (the histogram is flat)
    cv::Mat m = RandomMap(rows, cols, 0.f, 0.5f, &rng);
    m.ptr<float>()[600] = 1.f;
    m.ptr<float>()[599] = 1.f;
    PeakInput in = Plain(m, 1);
    in.params.histogram_weight = 0.25f;
    in.histogram = cv::Mat(rows, cols, CV_32FC1, cv::Scalar(0.5f));
    inputs.push_back(in);
  }
  const std::vector<PeakResult> got = RunPeak(inputs);
  const int want[] = {250, 3, 17, 599};
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    EXPECT_EQ(got[i].peak_y * cols + got[i].peak_x, want[i]) << "patch " << i;
    ExpectPeakEq(got[i], CpuPeak(inputs[i]), static_cast<int>(i));
  }
}

TEST_F(VulkanResponseTest, FlatMapHasZeroPsrAndApce) {
  const PeakInput in = Plain(cv::Mat(64, 64, CV_32FC1, cv::Scalar(0.25f)), 2);
  const PeakResult got = RunPeak({in})[0];
  EXPECT_EQ(got.peak_x, 0);
  EXPECT_EQ(got.peak_y, 0);
  EXPECT_FLOAT_EQ(got.shift_x, 0.f);
  EXPECT_FLOAT_EQ(got.shift_y, 0.f);
  EXPECT_FLOAT_EQ(got.value, 0.25f);
  EXPECT_FLOAT_EQ(got.psr, 0.f);
  EXPECT_FLOAT_EQ(got.apce, 0.f);
  ExpectPeakEq(got, CpuPeak(in), 0);
}

// An exclusion covering the whole map leaves no sidelobe: PSR 0, APCE unaffected.
TEST_F(VulkanResponseTest, NoSidelobeHasZeroPsr) {
  std::mt19937 rng(8);
  const PeakInput in = Plain(RandomMap(5, 7, -1.f, 1.f, &rng), 100);
  const PeakResult got = RunPeak({in})[0];
  EXPECT_FLOAT_EQ(got.psr, 0.f);
  EXPECT_GT(got.apce, 0.f);
  ExpectPeakEq(got, CpuPeak(in), 0);
}

// Float sums stay close to the CPU's double ones where they are hardest: very high PSR (a
// sharp peak over faint noise), a large constant offset, tiny values.
TEST_F(VulkanResponseTest, PrecisionAtExtremes) {
  std::mt19937 rng(12);
  std::vector<PeakInput> inputs = {
      Plain(PeakedMap(128, 128, 3.3f, -7.6f, 0.5f, 1.f, 1e-4f, 0.f, &rng), 2),     // PSR ~ 1e4
      Plain(PeakedMap(64, 64, -10.f, 2.5f, 2.f, 1.f, 0.05f, 100.f, &rng), 3),      // offset 100
      Plain(PeakedMap(36, 40, 0.4f, 0.f, 1.5f, 1e-6f, 1e-8f, -1e-6f, &rng), 1)};  // tiny
  for (std::size_t i = 0; i < inputs.size(); ++i) {  // one dispatch each: sizes differ
    const PeakResult got = RunPeak({inputs[i]})[0];
    const PeakResult want = CpuPeak(inputs[i]);
    std::cout << std::setprecision(9) << "patch " << i << ": psr " << got.psr << " (cpu "
              << want.psr << "), apce " << got.apce << " (cpu " << want.apce << ")\n"
              << std::setprecision(6);
    ExpectPeakEq(got, want, static_cast<int>(i));
  }
}

// A merging patch whose histogram map is missing or outside the buffer is marked, not read.
TEST_F(VulkanResponseTest, BadHistogramIsMarked) {
  std::mt19937 rng(9);
  const int rows = 16, cols = 16, n = rows * cols;
  Buffer rb = MakeBuffer(2 * n * 8), pb = MakeBuffer(2 * sizeof(PeakPatch));
  Buffer hb = MakeBuffer(n * 4), ob = MakeBuffer(2 * sizeof(PeakResult));
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  std::vector<float> responses(2 * n * 2, 0.f), histogram(n, 0.5f);
  cv::Mat second(rows, cols, CV_32FC1);  // the real part of patch 1's response
  for (int i = 0; i < 2 * n; ++i) responses[2 * i] = unit(rng);
  for (int i = 0; i < n; ++i) second.ptr<float>()[i] = responses[2 * (n + i)];
  Upload(responses, &rb);
  Upload(histogram, &hb);
  Upload(std::vector<PeakPatch>{{2, 0.3f, 1, 0}, {2, 0.f, 0, 0}}, &pb);  // offset 1: one too far
  PeakArgs args;
  args.rows = rows;
  args.cols = cols;
  args.patches = 2;
  args.responses = &rb;
  args.params = &pb;
  args.results = &ob;
  const Buffer* const choices[] = {&hb, nullptr};
  for (const Buffer* histograms : choices) {
    std::memset(ob.data(), 0x7f, ob.size());
    args.histograms = histograms;
    ASSERT_TRUE(kernels_->RecordPeak(recorder_.get(), args).ok());
    ASSERT_TRUE(recorder_->Submit().ok());
    const std::vector<PeakResult> got = Download<PeakResult>(ob, 2);
    EXPECT_EQ(got[0].peak_x, -1);
    EXPECT_EQ(got[0].peak_y, -1);
    EXPECT_EQ(got[0].psr, 0.f);
    ExpectPeakEq(got[1], CpuPeak(Plain(second, 2)), 1);  // the other patch is unaffected
  }
}

struct MapShape {
  int rows, cols, batch;
};

void PrintTo(const MapShape& s, std::ostream* os) {
  *os << s.rows << "x" << s.cols << " batch " << s.batch;
}

class VulkanResponsePeakTest : public VulkanResponseTest,
                               public ::testing::WithParamInterface<MapShape> {};

// Random maps and Gaussian-peaked maps with noise, exclusion radii 0..5, histogram weights 0
// and 0.1..0.7 (realistic histogram maps: a broad bump elsewhere), all against the CPU.
TEST_P(VulkanResponsePeakTest, MatchesCpu) {
  const MapShape s = GetParam();
  std::mt19937 rng(31 * s.rows + s.cols + s.batch);
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  auto make = [&](int i) {
    PeakInput in;
    const bool peaked = i % 2 == 1;
    if (peaked) {
      const float dx = (unit(rng) - 0.5f) * s.cols, dy = (unit(rng) - 0.5f) * s.rows;
      in.response = PeakedMap(s.rows, s.cols, dx, dy, 1.f + 2.f * unit(rng), 0.5f + unit(rng),
                              0.01f + 0.05f * unit(rng), 0.1f * unit(rng) - 0.05f, &rng);
    } else {
      in.response = RandomMap(s.rows, s.cols, -1.f, 1.f, &rng);
    }
    in.params.exclusion = static_cast<std::uint32_t>(i % 6);
    if (i % 3 != 0) {
      in.params.histogram_weight = 0.2f * static_cast<float>(i % 4) + 0.1f;
      in.histogram = PeakedMap(s.rows, s.cols, (unit(rng) - 0.5f) * s.cols,
                               (unit(rng) - 0.5f) * s.rows, 0.2f * s.cols, 0.8f, 0.02f, 0.1f,
                               &rng);
    }
    return in;
  };
  // A batch of one runs each kind of patch by itself.
  const int runs = s.batch == 1 ? 6 : 1;
  for (int run = 0; run < runs; ++run) {
    std::vector<PeakInput> inputs;
    for (int i = 0; i < s.batch; ++i) inputs.push_back(make(run + i));
    const std::vector<PeakResult> got = RunPeak(inputs);
    ASSERT_EQ(got.size(), inputs.size());
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      SCOPED_TRACE(::testing::Message() << "run " << run << " w "
                                        << inputs[i].params.histogram_weight << " r "
                                        << inputs[i].params.exclusion);
      ExpectPeakEq(got[i], CpuPeak(inputs[i]), static_cast<int>(i));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, VulkanResponsePeakTest,
                         ::testing::Values(MapShape{36, 40, 1}, MapShape{36, 40, 25},
                                           MapShape{64, 64, 1}, MapShape{64, 64, 25},
                                           MapShape{128, 128, 1}, MapShape{128, 128, 25},
                                           MapShape{1, 2, 3}));  // degenerate: no parabola

// ------------------------------------------------------------------ scale transforms

// MATLAB's hann(S), as ScaleFilterCpu builds it.
std::vector<float> ScaleWindow(int s) {
  std::vector<float> w(s, 1.f);
  for (int i = 0; s > 1 && i < s; ++i) {
    w[i] = static_cast<float>(0.5 * (1.0 - std::cos(2.0 * M_PI * i / (s - 1))));
  }
  return w;
}

std::vector<float> RandomVector(std::size_t count, float lo, float hi, std::mt19937* rng) {
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(count);
  for (float& x : v) x = dist(*rng);
  return v;
}

// max |got - want| / max |want|.
double RelativeError(const std::vector<float>& got, const std::vector<double>& want) {
  double max_diff = 0.0, max_ref = 0.0;
  for (std::size_t i = 0; i < std::min(got.size(), want.size()); ++i) {
    max_diff = std::max(max_diff, std::abs(static_cast<double>(got[i]) - want[i]));
    max_ref = std::max(max_ref, std::abs(want[i]));
  }
  return max_ref > 0.0 ? max_diff / max_ref : max_diff;
}

struct ScaleShape {
  int scales, dim, requests;
};

void PrintTo(const ScaleShape& s, std::ostream* os) {
  *os << "S" << s.scales << " d" << s.dim << " R" << s.requests;
}

class VulkanResponseScaleTransformTest : public VulkanResponseTest,
                                         public ::testing::WithParamInterface<ScaleShape> {};

TEST_P(VulkanResponseScaleTransformTest, MatchesDoubleDft) {
  const ScaleShape sh = GetParam();
  const std::size_t s = sh.scales, d = sh.dim, r = sh.requests;
  std::mt19937 rng(17 * s + d + r);
  const std::vector<float> samples = RandomVector(r * s * d, -1.f, 1.f, &rng);
  const std::vector<float> window = ScaleWindow(sh.scales);
  Buffer xb = MakeBuffer(samples.size() * 4), wb = MakeBuffer(s * 4);
  Buffer fb = MakeBuffer(r * d * s * 8);
  Upload(samples, &xb);
  Upload(window, &wb);
  ScaleTransformArgs args;
  args.num_scales = sh.scales;
  args.dim = sh.dim;
  args.requests = sh.requests;
  args.samples = &xb;
  args.window = &wb;
  args.spectra = &fb;
  ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), args).ok());
  ASSERT_TRUE(recorder_->Submit().ok());

  std::vector<double> want(r * d * s * 2);
  for (std::size_t q = 0; q < r; ++q) {
    for (std::size_t c = 0; c < d; ++c) {
      for (std::size_t k = 0; k < s; ++k) {
        double re = 0.0, im = 0.0;
        for (std::size_t n = 0; n < s; ++n) {
          const double v = double{window[n]} * samples[(q * s + n) * d + c];
          const double angle = -2.0 * M_PI * static_cast<double>((k * n) % s) / s;
          re += v * std::cos(angle);
          im += v * std::sin(angle);
        }
        want[((q * d + c) * s + k) * 2] = re;
        want[((q * d + c) * s + k) * 2 + 1] = im;
      }
    }
  }
  EXPECT_LT(RelativeError(Download<float>(fb, want.size()), want), 2e-6);
}

INSTANTIATE_TEST_SUITE_P(Sizes, VulkanResponseScaleTransformTest,
                         ::testing::Values(ScaleShape{33, 960, 1}, ScaleShape{33, 70, 3},
                                           ScaleShape{17, 64, 2}, ScaleShape{64, 31, 1},
                                           ScaleShape{97, 5, 2}, ScaleShape{1, 3, 1},
                                           ScaleShape{2, 65, 1}));

// The window and DFT match ScaleFilterCpu::Transform (d x S samples, d x S spectrum).
TEST_F(VulkanResponseTest, ScaleTransformMatchesScaleFilterCpu) {
  ScaleSpec spec;
  const int s = spec.num_scales, d = 744;
  cpu::ScaleFilterCpu filter(spec, d);
  std::mt19937 rng(3);
  const std::vector<float> samples = RandomVector(static_cast<std::size_t>(s) * d, 0.f, 1.f, &rng);
  cv::Mat columns(d, s, CV_32FC1);  // the CPU's layout: column n = scale sample n
  for (int n = 0; n < s; ++n) {
    for (int c = 0; c < d; ++c) columns.at<float>(c, n) = samples[n * d + c];
  }
  ComplexPlane want_spectrum;
  filter.Transform(PlaneOf(columns), &want_spectrum);
  const cv::Mat want = MatOf(want_spectrum);
  Buffer xb = MakeBuffer(samples.size() * 4), wb = MakeBuffer(s * 4), fb = MakeBuffer(d * s * 8);
  Upload(samples, &xb);
  Upload(ScaleWindow(s), &wb);
  ScaleTransformArgs args;
  args.num_scales = s;
  args.dim = d;
  args.requests = 1;
  args.samples = &xb;
  args.window = &wb;
  args.spectra = &fb;
  ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), args).ok());
  ASSERT_TRUE(recorder_->Submit().ok());
  const std::vector<float> got = Download<float>(fb, static_cast<std::size_t>(d) * s * 2);
  std::vector<double> want_v(got.size());
  for (int c = 0; c < d; ++c) {
    for (int k = 0; k < 2 * s; ++k) want_v[c * 2 * s + k] = want.ptr<float>(c)[k];
  }
  EXPECT_LT(RelativeError(got, want_v), 2e-6);
}

// The inverse DFT of spectra of known real signals and the 1-D reductions on it: the response
// against a double-precision inverse DFT, the reductions against cpu::AnalyzeScaleResponse on
// the very response the device wrote.
TEST_F(VulkanResponseTest, ScalePeakMatchesCpu) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> unit(0.f, 1.f);
  for (const int s : {33, 17, 64, 100, 5}) {
    const std::size_t r = 4;
    // Signals: a noisy bump at a random place (also at the ends), then a random spectrum.
    std::vector<float> spectra(r * s * 2);
    std::vector<double> want(r * s);
    for (std::size_t q = 0; q < r; ++q) {
      std::vector<double> signal(s);
      const double center = q == 1 ? 0.0 : q == 2 ? s - 1.0 : (s - 1) * unit(rng);
      for (int n = 0; n < s; ++n) {
        signal[n] = std::exp(-0.5 * (n - center) * (n - center) / 4.0) + 0.05 * unit(rng);
      }
      for (int k = 0; k < s; ++k) {
        double re = 0.0, im = 0.0;
        for (int n = 0; n < s; ++n) {
          re += signal[n] * std::cos(2.0 * M_PI * ((k * n) % s) / s);
          im -= signal[n] * std::sin(2.0 * M_PI * ((k * n) % s) / s);
        }
        if (q == 3) re = unit(rng) - 0.5, im = unit(rng) - 0.5;  // not conjugate-symmetric
        spectra[(q * s + k) * 2] = static_cast<float>(re);
        spectra[(q * s + k) * 2 + 1] = static_cast<float>(im);
      }
      for (int n = 0; n < s; ++n) {
        double acc = 0.0;
        for (int k = 0; k < s; ++k) {
          const double angle = 2.0 * M_PI * ((k * n) % s) / s;
          acc += spectra[(q * s + k) * 2] * std::cos(angle) -
                 double{spectra[(q * s + k) * 2 + 1]} * std::sin(angle);
        }
        want[q * s + n] = acc / s;
      }
    }
    Buffer gb = MakeBuffer(spectra.size() * 4), vb = MakeBuffer(r * s * 4);
    Buffer ob = MakeBuffer(r * sizeof(ScalePeakResult));
    Upload(spectra, &gb);
    ScalePeakArgs args;
    args.num_scales = s;
    args.requests = r;
    args.exclusion = s == 5 ? 4 : 3;  // S = 5: no sidelobe at all
    args.spectra = &gb;
    args.responses = &vb;
    args.results = &ob;
    ASSERT_TRUE(kernels_->RecordScalePeak(recorder_.get(), args).ok());
    ASSERT_TRUE(recorder_->Submit().ok());
    const std::vector<float> got = Download<float>(vb, r * s);
    EXPECT_LT(RelativeError(got, want), 2e-6) << "S " << s;
    const std::vector<ScalePeakResult> results = Download<ScalePeakResult>(ob, r);
    for (std::size_t q = 0; q < r; ++q) {
      SCOPED_TRACE(::testing::Message() << "S " << s << " request " << q);
      const cpu::ScalePeakStats cpu =
          cpu::AnalyzeScaleResponse(got.data() + q * s, s, static_cast<int>(args.exclusion));
      EXPECT_EQ(results[q].best, cpu.best);
      EXPECT_NEAR(results[q].peak_offset, cpu.peak_offset, 1e-5);
      EXPECT_EQ(results[q].peak, cpu.peak);
      ExpectRelative(results[q].psr, cpu.psr, 1e-5, "psr");
      if (q == 1) {
        EXPECT_EQ(results[q].best, 0);
      }
      if (q == 2) {
        EXPECT_EQ(results[q].best, s - 1);
      }
      if (s == 5) {
        EXPECT_EQ(results[q].psr, 0.f);
      }
    }
  }
}

// Scale samples as DSST sees them: feature columns that vary smoothly with the scale index;
// the detection sample is the training appearance shifted by `shift` scale steps.
std::vector<float> ScaleSamples(int s, int d, double shift, const std::vector<float>& freq,
                                const std::vector<float>& phase, std::mt19937* rng) {
  std::normal_distribution<float> noise(0.f, 0.02f);
  std::vector<float> x(static_cast<std::size_t>(s) * d);
  for (int n = 0; n < s; ++n) {
    for (int c = 0; c < d; ++c) {
      x[static_cast<std::size_t>(n) * d + c] = static_cast<float>(
          0.3 + 0.5 * std::sin(freq[c] * (n - shift) + phase[c]) + noise(*rng));
    }
  }
  return x;
}

// The whole scale filter on the device in one submission (transform, update at rate 1,
// transform, update at 0.025, transform, correlate, scale peak) for two models, against
// ScaleFilterCpu plus cpu::AnalyzeScaleResponse.
TEST_F(VulkanResponseTest, ScaleChainMatchesScaleFilterCpu) {
  ScaleSpec spec;
  const int s = spec.num_scales, d = 32 * 6 * 5;
  const std::size_t r = 2;
  const double shifts[r] = {2.3, -1.6};
  std::mt19937 rng(77);
  // Per request: train, second update, detection samples (each S x d).
  std::vector<float> train, again, detect;
  std::vector<cv::Mat> cpu_responses;
  std::vector<cpu::ScalePeakStats> cpu_stats;
  for (std::size_t q = 0; q < r; ++q) {
    const std::vector<float> freq = RandomVector(d, 0.05f, 0.5f, &rng);
    const std::vector<float> phase = RandomVector(d, 0.f, 6.28f, &rng);
    const std::vector<float> t = ScaleSamples(s, d, 0.0, freq, phase, &rng);
    const std::vector<float> a = ScaleSamples(s, d, 0.2, freq, phase, &rng);
    const std::vector<float> z = ScaleSamples(s, d, shifts[q], freq, phase, &rng);
    train.insert(train.end(), t.begin(), t.end());
    again.insert(again.end(), a.begin(), a.end());
    detect.insert(detect.end(), z.begin(), z.end());
    auto columns = [&](const std::vector<float>& x) {
      cv::Mat m(d, s, CV_32FC1);
      for (int n = 0; n < s; ++n) {
        for (int c = 0; c < d; ++c) m.at<float>(c, n) = x[static_cast<std::size_t>(n) * d + c];
      }
      return m;
    };
    cpu::ScaleFilterCpu filter(spec, d);
    ComplexPlane spectrum;
    Plane response;
    filter.Transform(PlaneOf(columns(t)), &spectrum);
    filter.Update(spectrum, 1.f);
    filter.Transform(PlaneOf(columns(a)), &spectrum);
    filter.Update(spectrum, 0.025f);
    filter.Transform(PlaneOf(columns(z)), &spectrum);
    filter.Respond(spectrum, &response);
    cpu_responses.push_back(MatOf(response).clone());
    cpu_stats.push_back(cpu::AnalyzeScaleResponse(response.data(), s, spec.psr_exclusion));
  }

  const std::size_t sample_bytes = r * s * d * 4, spectrum_bytes = r * d * s * 8;
  Buffer xb = MakeBuffer(sample_bytes), x2b = MakeBuffer(sample_bytes);
  Buffer zb = MakeBuffer(sample_bytes);
  Buffer wb = MakeBuffer(s * 4), fb = MakeBuffer(spectrum_bytes), zfb = MakeBuffer(spectrum_bytes);
  Buffer ab = MakeBuffer(spectrum_bytes), bb = MakeBuffer(r * s * 4), yb = MakeBuffer(s * 8);
  Buffer u1 = MakeBuffer(r * sizeof(UpdateRequest)), u2 = MakeBuffer(r * sizeof(UpdateRequest));
  Buffer cp = MakeBuffer(r * sizeof(CorrelatePatch)), gb = MakeBuffer(r * s * 8);
  Buffer vb = MakeBuffer(r * s * 4), ob = MakeBuffer(r * sizeof(ScalePeakResult));
  Upload(train, &xb);
  Upload(again, &x2b);
  Upload(detect, &zb);
  Upload(ScaleWindow(s), &wb);
  const ComplexPlane label = cpu::GaussianLabelSpectrum1D(s, spec.label_sigma);
  std::memcpy(yb.data(), label.data(), s * 8);
  // Requests in reverse model order: request q updates model r - 1 - q, patch q reads it.
  Upload(std::vector<UpdateRequest>{{1, 0, 1.f, kOwnSample}, {0, 0, 1.f, kOwnSample}}, &u1);
  Upload(std::vector<UpdateRequest>{{1, 0, 0.025f, kOwnSample}, {0, 0, 0.025f, kOwnSample}}, &u2);
  Upload(std::vector<CorrelatePatch>{{1, spec.lambda}, {0, spec.lambda}}, &cp);

  ScaleTransformArgs transform;
  transform.num_scales = s;
  transform.dim = d;
  transform.requests = r;
  transform.window = &wb;
  transform.samples = &xb;
  transform.spectra = &fb;
  UpdateArgs update;
  update.n = s;
  update.channels = d;
  update.requests = r;
  update.models = r;
  update.labels = 1;
  update.samples = &fb;
  update.label_spectra = &yb;
  update.request_params = &u1;
  update.numerators = &ab;
  update.denominators = &bb;
  ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
  ASSERT_TRUE(spectral_->RecordUpdate(recorder_.get(), update).ok());
  transform.samples = &x2b;  // the same spectrum buffer: a write after the update's read
  ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
  update.request_params = &u2;
  ASSERT_TRUE(spectral_->RecordUpdate(recorder_.get(), update).ok());
  transform.samples = &zb;
  transform.spectra = &zfb;
  ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
  CorrelateArgs correlate;
  correlate.n = s;
  correlate.channels = d;
  correlate.patches = r;
  correlate.models = r;
  correlate.numerators = &ab;
  correlate.denominators = &bb;
  correlate.samples = &zfb;
  correlate.patch_params = &cp;
  correlate.responses = &gb;
  ASSERT_TRUE(spectral_->RecordCorrelate(recorder_.get(), correlate).ok());
  ScalePeakArgs peak;
  peak.num_scales = s;
  peak.requests = r;
  peak.exclusion = spec.psr_exclusion;
  peak.spectra = &gb;
  peak.responses = &vb;
  peak.results = &ob;
  ASSERT_TRUE(kernels_->RecordScalePeak(recorder_.get(), peak).ok());
  const Status submitted = recorder_->Submit();
  ASSERT_TRUE(submitted.ok()) << submitted;
  EXPECT_EQ(recorder_->last_dispatch_count(), 7);

  const std::vector<float> responses = Download<float>(vb, r * s);
  const std::vector<ScalePeakResult> results = Download<ScalePeakResult>(ob, r);
  for (std::size_t q = 0; q < r; ++q) {
    SCOPED_TRACE(::testing::Message() << "request " << q);
    const cpu::ScalePeakStats& want = cpu_stats[q];
    double max_diff = 0.0;
    for (int n = 0; n < s; ++n) {
      max_diff = std::max(max_diff, std::abs(double{responses[q * s + n]} -
                                             cpu_responses[q].at<float>(0, n)));
    }
    EXPECT_LT(max_diff, 1e-5 * std::abs(want.peak)) << "peak " << want.peak;
    EXPECT_EQ(results[q].best, want.best);
    EXPECT_NEAR(results[q].peak_offset, want.peak_offset, kShiftTolerance);
    ExpectRelative(results[q].peak, want.peak, 1e-5, "peak");
    ExpectRelative(results[q].psr, want.psr, kScalePsrTolerance, "psr");
    // The detection was shifted by shifts[q] scale steps: the peak moves that way (less far:
    // the window weighs the middle samples most), and the response is confident.
    EXPECT_GT(results[q].peak_offset * shifts[q], 0.5 * std::abs(shifts[q]));
    EXPECT_GT(results[q].psr, 5.f);
    std::cout << "scale chain request " << q << ": best " << results[q].best << " offset "
              << results[q].peak_offset << " (cpu " << want.peak_offset << ") psr "
              << results[q].psr << " (cpu " << want.psr << "), max |response diff| " << max_diff
              << " of peak " << want.peak << "\n";
  }
}

// ------------------------------------------------------------------ argument checks

TEST_F(VulkanResponseTest, RejectsBadArguments) {
  Buffer small = MakeBuffer(16), big = MakeBuffer(1 << 20);
  PeakArgs peak;
  peak.rows = 8;
  peak.cols = 8;
  peak.patches = 2;
  peak.responses = &big;
  peak.params = &big;
  peak.results = &big;
  EXPECT_TRUE(kernels_->RecordPeak(recorder_.get(), peak).ok());
  ASSERT_TRUE(recorder_->Submit().ok());  // garbage in, but nothing to crash on
  auto expect_invalid = [&](const Status& status) {
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << status;
  };
  {
    PeakArgs a = peak;
    a.rows = 0;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.cols = 0;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.responses = nullptr;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.params = nullptr;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.results = nullptr;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.responses = &small;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.params = &small;  // 2 patches need 32 bytes
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.results = &small;
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
    a = peak;
    a.histograms = &small;  // given, but smaller than one map
    expect_invalid(kernels_->RecordPeak(recorder_.get(), a));
  }
  ScaleTransformArgs transform;
  transform.num_scales = 33;
  transform.dim = 10;
  transform.requests = 2;
  transform.samples = &big;
  transform.window = &big;
  transform.spectra = &big;
  EXPECT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
  {
    ScaleTransformArgs a = transform;
    a.num_scales = 0;
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
    a = transform;
    a.num_scales = ResponseKernels::kMaxScales + 1;
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
    a = transform;
    a.dim = 0;
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
    a = transform;
    a.samples = nullptr;
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
    a = transform;
    a.window = &small;  // 33 floats needed
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
    a = transform;
    a.spectra = &small;
    expect_invalid(kernels_->RecordScaleTransform(recorder_.get(), a));
  }
  ScalePeakArgs scale;
  scale.num_scales = 33;
  scale.requests = 2;
  scale.spectra = &big;
  scale.responses = &big;
  scale.results = &big;
  EXPECT_TRUE(kernels_->RecordScalePeak(recorder_.get(), scale).ok());
  {
    ScalePeakArgs a = scale;
    a.num_scales = 0;
    expect_invalid(kernels_->RecordScalePeak(recorder_.get(), a));
    a = scale;
    a.num_scales = ResponseKernels::kMaxScales + 1;
    expect_invalid(kernels_->RecordScalePeak(recorder_.get(), a));
    a = scale;
    a.spectra = &small;
    expect_invalid(kernels_->RecordScalePeak(recorder_.get(), a));
    a = scale;
    a.responses = nullptr;
    expect_invalid(kernels_->RecordScalePeak(recorder_.get(), a));
    a = scale;
    a.results = &small;  // 2 requests need 32 bytes
    expect_invalid(kernels_->RecordScalePeak(recorder_.get(), a));
  }
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 2);  // only the valid calls recorded

  // Empty batches record nothing.
  peak.patches = 0;
  transform.requests = 0;
  scale.requests = 0;
  EXPECT_TRUE(kernels_->RecordPeak(recorder_.get(), peak).ok());
  EXPECT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
  EXPECT_TRUE(kernels_->RecordScalePeak(recorder_.get(), scale).ok());
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 0);
}

// ------------------------------------------------------------------ timings (printed only)

double MedianMs(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

TEST_F(VulkanResponseTest, Timings) {
  constexpr int kReps = 9;
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  std::mt19937 rng(1);
  for (const int size : {64, 128}) {
    for (const int batch : {1, 25}) {
      std::vector<float> responses(static_cast<std::size_t>(batch) * size * size * 2);
      std::vector<cv::Mat> maps;
      for (int p = 0; p < batch; ++p) {
        maps.push_back(RandomMap(size, size, -1.f, 1.f, &rng));
        for (int i = 0; i < size * size; ++i) {
          responses[(static_cast<std::size_t>(p) * size * size + i) * 2] = maps[p].ptr<float>()[i];
        }
      }
      Buffer rb = MakeBuffer(responses.size() * 4), pb = MakeBuffer(batch * sizeof(PeakPatch));
      Buffer ob = MakeBuffer(batch * sizeof(PeakResult));
      Upload(responses, &rb);
      Upload(std::vector<PeakPatch>(batch), &pb);
      PeakArgs args;
      args.rows = size;
      args.cols = size;
      args.patches = batch;
      args.responses = &rb;
      args.params = &pb;
      args.results = &ob;
      std::vector<double> device, wall, cpu;
      for (int rep = 0; rep < kReps; ++rep) {
        const auto t0 = Clock::now();
        ASSERT_TRUE(kernels_->RecordPeak(recorder_.get(), args).ok());
        ASSERT_TRUE(recorder_->Submit().ok());
        wall.push_back(ms_since(t0));
        if (!recorder_->timings().empty()) device.push_back(recorder_->timings()[0].milliseconds);
        const auto t1 = Clock::now();
        for (const cv::Mat& m : maps) cpu::AnalyzeResponse(m, 2);
        cpu.push_back(ms_since(t1));
      }
      std::cout << "peak " << size << "x" << size << " batch " << batch << ": device "
                << MedianMs(device) << " ms, record+submit " << MedianMs(wall) << " ms, cpu "
                << MedianMs(cpu) << " ms (" << context_->device_name() << ")\n";
    }
  }

  // Scale detection: transform, correlate, scale peak (S = 33, d = 960) vs ScaleFilterCpu.
  ScaleSpec spec;
  const int s = spec.num_scales, d = 32 * 6 * 5;
  const std::vector<float> samples = RandomVector(static_cast<std::size_t>(s) * d, 0.f, 1.f, &rng);
  Buffer xb = MakeBuffer(samples.size() * 4), wb = MakeBuffer(s * 4), fb = MakeBuffer(d * s * 8);
  Buffer ab = MakeBuffer(d * s * 8), bb = MakeBuffer(s * 4);
  Buffer cp = MakeBuffer(sizeof(CorrelatePatch));
  Buffer gb = MakeBuffer(s * 8), vb = MakeBuffer(s * 4), ob = MakeBuffer(sizeof(ScalePeakResult));
  Upload(samples, &xb);
  Upload(ScaleWindow(s), &wb);
  Upload(RandomVector(static_cast<std::size_t>(d) * s * 2, -1.f, 1.f, &rng), &ab);
  Upload(RandomVector(s, 1.f, 2.f, &rng), &bb);
  Upload(std::vector<CorrelatePatch>{{0, spec.lambda}}, &cp);
  ScaleTransformArgs transform{static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(d), 1,
                               &xb, &wb, &fb};
  CorrelateArgs correlate;
  correlate.n = s;
  correlate.channels = d;
  correlate.patches = 1;
  correlate.models = 1;
  correlate.numerators = &ab;
  correlate.denominators = &bb;
  correlate.samples = &fb;
  correlate.patch_params = &cp;
  correlate.responses = &gb;
  ScalePeakArgs peak;
  peak.num_scales = s;
  peak.requests = 1;
  peak.spectra = &gb;
  peak.responses = &vb;
  peak.results = &ob;
  cpu::ScaleFilterCpu filter(spec, d);
  cv::Mat columns(d, s, CV_32FC1);
  for (int n = 0; n < s; ++n) {
    for (int c = 0; c < d; ++c) columns.at<float>(c, n) = samples[n * d + c];
  }
  const Plane column_plane = PlaneOf(columns);
  ComplexPlane spectrum;
  Plane response;
  filter.Transform(column_plane, &spectrum);
  filter.Update(spectrum, 1.f);
  std::vector<double> device, wall, cpu, per_dispatch[3];
  for (int rep = 0; rep < kReps; ++rep) {
    const auto t0 = Clock::now();
    ASSERT_TRUE(kernels_->RecordScaleTransform(recorder_.get(), transform).ok());
    ASSERT_TRUE(spectral_->RecordCorrelate(recorder_.get(), correlate).ok());
    ASSERT_TRUE(kernels_->RecordScalePeak(recorder_.get(), peak).ok());
    ASSERT_TRUE(recorder_->Submit().ok());
    wall.push_back(ms_since(t0));
    double total = 0.0;
    for (std::size_t i = 0; i < recorder_->timings().size() && i < 3; ++i) {
      total += recorder_->timings()[i].milliseconds;
      per_dispatch[i].push_back(recorder_->timings()[i].milliseconds);
    }
    device.push_back(total);
    const auto t1 = Clock::now();
    filter.Transform(column_plane, &spectrum);
    filter.Respond(spectrum, &response);
    cpu::AnalyzeScaleResponse(response.data(), s, spec.psr_exclusion);
    cpu.push_back(ms_since(t1));
  }
  std::cout << "scale detection S" << s << " d" << d << ": device " << MedianMs(device)
            << " ms (scale_transform " << MedianMs(per_dispatch[0]) << ", correlate "
            << MedianMs(per_dispatch[1]) << ", scale_peak " << MedianMs(per_dispatch[2])
            << "), record+submit " << MedianMs(wall) << " ms, cpu " << MedianMs(cpu) << " ms\n";
}

}  // namespace
}  // namespace wingman::kernels::vulkan
