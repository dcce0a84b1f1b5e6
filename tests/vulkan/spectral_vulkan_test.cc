// Parity of the Vulkan spectral kernels (correlate.comp: SPEC eq. 7; update.comp: eqs. 4 and 6)
// with the CPU math on random inputs: against double-precision reference loops at several
// sizes and batch shapes, and against kernels/cpu's TranslationFilterCpu end to end. Runs with
// the validation layer and asserts that it reported no error.
#include "kernels/vulkan/spectral_vulkan.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iostream>
#include <memory>
#include <numeric>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "kernels/cpu/spectral_cpu.h"
#include "kernels/opencv_interop.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "tests/kernels/cv_kernels.h"
#include "tests/vulkan/vulkan_test_util.h"

namespace wingman::kernels::vulkan {
namespace {

constexpr double kTolerance = 1e-5;

std::vector<float> Random(std::size_t count, float lo, float hi, std::mt19937* rng) {
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(count);
  for (float& x : v) x = dist(*rng);
  return v;
}

template <typename T>
void Upload(const std::vector<T>& host, Buffer* buffer) {
  ASSERT_GE(buffer->size(), host.size() * sizeof(T));
  std::memcpy(buffer->data(), host.data(), host.size() * sizeof(T));
}

std::vector<float> Download(const Buffer& buffer, std::size_t floats) {
  std::vector<float> host(floats);
  std::memcpy(host.data(), buffer.data(), floats * sizeof(float));
  return host;
}

// max |got - want| / max |want|.
double RelativeError(const std::vector<float>& got, const std::vector<double>& want) {
  EXPECT_EQ(got.size(), want.size());
  double max_diff = 0.0, max_ref = 0.0;
  for (std::size_t i = 0; i < std::min(got.size(), want.size()); ++i) {
    max_diff = std::max(max_diff, std::abs(static_cast<double>(got[i]) - want[i]));
    max_ref = std::max(max_ref, std::abs(want[i]));
  }
  return max_ref > 0.0 ? max_diff / max_ref : max_diff;
}

// Reference of correlate.comp in double precision; complex arrays interleaved.
std::vector<double> ReferenceCorrelate(int n, int channels, const std::vector<float>& a,
                                       const std::vector<float>& b, const std::vector<float>& z,
                                       const std::vector<CorrelatePatch>& patches) {
  std::vector<double> g(patches.size() * n * 2);
  for (std::size_t p = 0; p < patches.size(); ++p) {
    const std::size_t m = patches[p].model;
    for (int k = 0; k < n; ++k) {
      double re = 0.0, im = 0.0;
      for (int l = 0; l < channels; ++l) {
        const std::size_t ai = ((m * channels + l) * n + k) * 2;
        const std::size_t zi = ((p * channels + l) * n + k) * 2;
        re += double{a[ai]} * z[zi] + double{a[ai + 1]} * z[zi + 1];
        im += double{a[ai]} * z[zi + 1] - double{a[ai + 1]} * z[zi];
      }
      const double d = double{b[m * n + k]} + patches[p].lambda;
      g[(p * n + k) * 2] = re / d;
      g[(p * n + k) * 2 + 1] = im / d;
    }
  }
  return g;
}

// Reference of update.comp in double precision: updates a (M x L x N) and b (M x N) in place.
void ReferenceUpdate(int n, int channels, const std::vector<float>& f, const std::vector<float>& y,
                     const std::vector<UpdateRequest>& requests, std::vector<double>* a,
                     std::vector<double>* b) {
  for (std::size_t r = 0; r < requests.size(); ++r) {
    const std::size_t m = requests[r].model;
    const double eta = requests[r].learning_rate;
    for (int k = 0; k < n; ++k) {
      const double yr = y[(requests[r].label * n + k) * 2];
      const double yi = y[(requests[r].label * n + k) * 2 + 1];
      double energy = 0.0;
      for (int l = 0; l < channels; ++l) {
        const std::size_t fi = ((r * channels + l) * n + k) * 2;
        const std::size_t ai = ((m * channels + l) * n + k) * 2;
        const double fr = f[fi], fim = f[fi + 1];
        const double nr = yr * fr + yi * fim, ni = yr * fim - yi * fr;
        (*a)[ai] = eta == 1.0 ? nr : (1.0 - eta) * (*a)[ai] + eta * nr;
        (*a)[ai + 1] = eta == 1.0 ? ni : (1.0 - eta) * (*a)[ai + 1] + eta * ni;
        energy += fr * fr + fim * fim;
      }
      double& bv = (*b)[m * n + k];
      bv = eta == 1.0 ? energy : (1.0 - eta) * bv + eta * energy;
    }
  }
}

struct Shape {
  int rows, cols, channels, patches, models;
};

void PrintTo(const Shape& s, std::ostream* os) {
  *os << s.rows << "x" << s.cols << "x" << s.channels << " P" << s.patches << " M" << s.models;
}

class SpectralParityTest : public VulkanTest, public ::testing::WithParamInterface<Shape> {
 protected:
  void SetUp() override {
    VulkanTest::SetUp();
    if (IsSkipped() || context_ == nullptr) return;
    auto kernels = SpectralKernels::Create(*context_);
    ASSERT_TRUE(kernels.ok()) << kernels.status();
    kernels_ = *std::move(kernels);
    auto recorder = Recorder::Create(*context_);
    ASSERT_TRUE(recorder.ok()) << recorder.status();
    recorder_ = *std::move(recorder);
  }

  std::unique_ptr<SpectralKernels> kernels_;
  std::unique_ptr<Recorder> recorder_;
};

TEST_P(SpectralParityTest, CorrelateMatchesReference) {
  const Shape s = GetParam();
  const int n = s.rows * s.cols;
  const std::size_t l = s.channels, p = s.patches, m = s.models;
  std::mt19937 rng(1234 + n + s.channels);
  const std::vector<float> a = Random(m * l * n * 2, -1.f, 1.f, &rng);
  const std::vector<float> b = Random(m * n, 0.f, 5.f, &rng);
  const std::vector<float> z = Random(p * l * n * 2, -1.f, 1.f, &rng);
  std::vector<CorrelatePatch> patches(p);
  for (std::size_t i = 0; i < p; ++i) {
    patches[i].model = static_cast<std::uint32_t>((i * 7 + 1) % m);
    patches[i].lambda = 1e-2f * static_cast<float>(i + 1);
  }

  Buffer ab = MakeBuffer(a.size() * 4), bb = MakeBuffer(b.size() * 4),
         zb = MakeBuffer(z.size() * 4);
  Buffer pb = MakeBuffer(p * sizeof(CorrelatePatch)), gb = MakeBuffer(p * n * 8);
  Upload(a, &ab);
  Upload(b, &bb);
  Upload(z, &zb);
  Upload(patches, &pb);
  CorrelateArgs args;
  args.n = n;
  args.channels = s.channels;
  args.patches = s.patches;
  args.models = s.models;
  args.numerators = &ab;
  args.denominators = &bb;
  args.samples = &zb;
  args.patch_params = &pb;
  args.responses = &gb;
  ASSERT_TRUE(kernels_->RecordCorrelate(recorder_.get(), args).ok());
  ASSERT_TRUE(recorder_->Submit().ok());
  EXPECT_EQ(recorder_->last_dispatch_count(), 1);

  const std::vector<double> want = ReferenceCorrelate(n, s.channels, a, b, z, patches);
  const std::vector<float> got = Download(gb, p * n * 2);
  EXPECT_LT(RelativeError(got, want), kTolerance);
}

TEST_P(SpectralParityTest, UpdateMatchesReference) {
  const Shape s = GetParam();
  const int n = s.rows * s.cols;
  const std::size_t l = s.channels, m = s.models;
  std::mt19937 rng(99 + n + s.channels);
  constexpr std::size_t kLabels = 2;
  // One request per model but the last (which must stay untouched) when there are several;
  // the first request replaces its model (rate 1), the others blend.
  const std::size_t r = m > 1 ? m - 1 : 1;
  const std::vector<float> f = Random(r * l * n * 2, -1.f, 1.f, &rng);
  const std::vector<float> y = Random(kLabels * n * 2, -2.f, 2.f, &rng);
  std::vector<float> a = Random(m * l * n * 2, -1.f, 1.f, &rng);
  std::vector<float> b = Random(m * n, 0.f, 5.f, &rng);
  std::vector<UpdateRequest> requests(r);
  for (std::size_t i = 0; i < r; ++i) {
    requests[i].model = static_cast<std::uint32_t>(r - 1 - i);  // reversed: order is free
    requests[i].label = static_cast<std::uint32_t>(i % kLabels);
    requests[i].learning_rate = i == 0 ? 1.f : 0.025f * static_cast<float>(i);
  }
  // A replaced model's old contents must not matter, NaN included.
  std::fill(a.begin() + requests[0].model * l * n * 2,
            a.begin() + (requests[0].model + 1) * l * n * 2, std::nanf(""));

  Buffer fb = MakeBuffer(f.size() * 4), yb = MakeBuffer(y.size() * 4);
  Buffer rb = MakeBuffer(r * sizeof(UpdateRequest));
  Buffer ab = MakeBuffer(a.size() * 4), bb = MakeBuffer(b.size() * 4);
  Upload(f, &fb);
  Upload(y, &yb);
  Upload(requests, &rb);
  Upload(a, &ab);
  Upload(b, &bb);
  UpdateArgs args;
  args.n = n;
  args.channels = s.channels;
  args.requests = static_cast<std::uint32_t>(r);
  args.models = s.models;
  args.labels = kLabels;
  args.samples = &fb;
  args.label_spectra = &yb;
  args.request_params = &rb;
  args.numerators = &ab;
  args.denominators = &bb;
  ASSERT_TRUE(kernels_->RecordUpdate(recorder_.get(), args).ok());
  ASSERT_TRUE(recorder_->Submit().ok());

  std::vector<double> want_a(a.begin(), a.end()), want_b(b.begin(), b.end());
  ReferenceUpdate(n, s.channels, f, y, requests, &want_a, &want_b);
  const std::vector<float> got_a = Download(ab, a.size());
  const std::vector<float> got_b = Download(bb, b.size());
  EXPECT_LT(RelativeError(got_a, want_a), kTolerance);
  EXPECT_LT(RelativeError(got_b, want_b), kTolerance);
  if (m > 1) {  // the model no request named is bit-identical
    const std::size_t last = m - 1;
    EXPECT_EQ(0, std::memcmp(got_a.data() + last * l * n * 2, a.data() + last * l * n * 2,
                             l * n * 2 * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(got_b.data() + last * n, b.data() + last * n, n * sizeof(float)));
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, SpectralParityTest,
                         ::testing::Values(Shape{32, 32, 32, 3, 2},  // a 32x32 grid, 32 channels
                                           Shape{36, 40, 32, 3, 3},  // 40x36, batch of 3
                                           Shape{5, 7, 3, 1, 1},     // a partial workgroup
                                           Shape{1, 33, 744, 2, 2},  // scale-filter shape
                                           Shape{64, 64, 32, 4, 4}));

// End to end against kernels/cpu: train a TranslationFilterCpu with two samples (rate 1, then
// 0.02) and correlate a third; the Vulkan chain update, update, correlate in one submission
// (two barriers), then the inverse DFT on the host, gives the same response.
TEST_F(VulkanTest, MatchesTranslationFilterCpu) {
  TranslationSpec spec;
  spec.cells = {40, 36};
  spec.label_sigma = 1.3f;
  spec.lambda = 1e-2f;
  const int n = spec.cells.area();
  const int channels = kFeatureChannels;
  cpu::TranslationFilterCpu filter(spec);

  std::mt19937 rng(7);
  auto features = [&]() {
    cpu::FeatureMap f;
    f.rows = spec.cells.height;
    f.cols = spec.cells.width;
    f.channels = channels;
    f.data = Random(static_cast<std::size_t>(n) * channels, -0.5f, 0.5f, &rng);
    return f;
  };
  std::vector<ComplexPlane> s1, s2, zs;
  filter.Transform(features(), &s1);
  filter.Transform(features(), &s2);
  filter.Transform(features(), &zs);
  filter.Update(s1, 1.f);
  filter.Update(s2, 0.02f);
  Plane want_response;
  filter.Respond(zs, &want_response);
  const cv::Mat want = MatOf(want_response);

  auto pack = [&](const std::vector<ComplexPlane>& spectra, Buffer* buffer) {
    float* dst = static_cast<float*>(buffer->data());
    for (int c = 0; c < channels; ++c) {
      ASSERT_EQ(spectra[c].size(), spec.cells);
      std::memcpy(dst + static_cast<std::size_t>(c) * n * 2, spectra[c].data(),
                  static_cast<std::size_t>(n) * 2 * sizeof(float));
    }
  };
  const std::size_t spectrum_bytes = static_cast<std::size_t>(channels) * n * 8;
  Buffer f1 = MakeBuffer(spectrum_bytes), f2 = MakeBuffer(spectrum_bytes);
  Buffer z = MakeBuffer(spectrum_bytes), a = MakeBuffer(spectrum_bytes);
  Buffer b = MakeBuffer(n * 4), y = MakeBuffer(n * 8), g = MakeBuffer(n * 8);
  Buffer r1 = MakeBuffer(sizeof(UpdateRequest)), r2 = MakeBuffer(sizeof(UpdateRequest));
  Buffer pp = MakeBuffer(sizeof(CorrelatePatch));
  pack(s1, &f1);
  pack(s2, &f2);
  pack(zs, &z);
  const ComplexPlane label = cpu::GaussianLabelSpectrum2D(spec.cells, spec.label_sigma);
  std::memcpy(y.data(), label.data(), n * 8);
  Upload(std::vector<UpdateRequest>{{0, 0, 1.f, kOwnSample}}, &r1);
  Upload(std::vector<UpdateRequest>{{0, 0, 0.02f, kOwnSample}}, &r2);
  Upload(std::vector<CorrelatePatch>{{0, spec.lambda}}, &pp);

  auto kernels = SpectralKernels::Create(*context_);
  ASSERT_TRUE(kernels.ok()) << kernels.status();
  RecorderOptions options;
  options.timestamps = true;
  auto recorder = Recorder::Create(*context_, options);
  ASSERT_TRUE(recorder.ok()) << recorder.status();

  UpdateArgs update;
  update.n = n;
  update.channels = channels;
  update.requests = 1;
  update.models = 1;
  update.labels = 1;
  update.label_spectra = &y;
  update.numerators = &a;
  update.denominators = &b;
  update.samples = &f1;
  update.request_params = &r1;
  ASSERT_TRUE((*kernels)->RecordUpdate(recorder->get(), update).ok());
  update.samples = &f2;
  update.request_params = &r2;
  ASSERT_TRUE((*kernels)->RecordUpdate(recorder->get(), update).ok());
  CorrelateArgs correlate;
  correlate.n = n;
  correlate.channels = channels;
  correlate.patches = 1;
  correlate.models = 1;
  correlate.numerators = &a;
  correlate.denominators = &b;
  correlate.samples = &z;
  correlate.patch_params = &pp;
  correlate.responses = &g;
  ASSERT_TRUE((*kernels)->RecordCorrelate(recorder->get(), correlate).ok());
  const Status submitted = (*recorder)->Submit();
  ASSERT_TRUE(submitted.ok()) << submitted;
  EXPECT_EQ((*recorder)->last_dispatch_count(), 3);
  EXPECT_EQ((*recorder)->last_barrier_count(), 2);
  if (context_->timestamps_supported()) {
    ASSERT_EQ((*recorder)->timings().size(), 3u);
    EXPECT_EQ((*recorder)->timings()[0].label, "update");
    EXPECT_EQ((*recorder)->timings()[2].label, "correlate");
    for (const DispatchTiming& t : (*recorder)->timings()) {
      EXPECT_GE(t.milliseconds, 0.0);
      std::cout << t.label << " (" << spec.cells.width << "x" << spec.cells.height << "x"
                << channels << "): " << t.milliseconds << " ms on " << context_->device_name()
                << "\n";
    }
  }

  const cv::Mat spectrum(spec.cells, CV_32FC2, g.data());
  cv::Mat got;
  cv::dft(spectrum, got, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  double max_ref = 0.0;
  cv::minMaxLoc(cv::abs(want), nullptr, &max_ref);
  const double max_diff = cv::norm(got, want, cv::NORM_INF);
  EXPECT_LT(max_diff / max_ref, kTolerance) << "max |diff| " << max_diff << ", max " << max_ref;
}

}  // namespace
}  // namespace wingman::kernels::vulkan
