// The CPU backend's own FFT (kernels/cpu/fft_cpu.h) against two references: OpenCV's cv::dft
// on random maps of every kind of size the tracker can choose (powers of two, 2,3,5-smooth,
// non-square, the scale filter's 33 = 3 x 11, a prime), and hand-computed transforms.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "kernels/cpu/fft_cpu.h"

namespace wingman::kernels::cpu {
namespace {

cv::Mat RandomMap(int rows, int cols, int seed) {
  cv::Mat m(rows, cols, CV_32FC1);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, -1.f, 1.f);
  return m;
}

// max |a - b| over the largest |b|: the relative error of a spectrum.
double RelativeError(const float* a, const float* b, std::size_t n) {
  double err = 0.0, mag = 1e-30;
  for (std::size_t i = 0; i < n; ++i) {
    err = std::max(err, static_cast<double>(std::abs(a[i] - b[i])));
    mag = std::max(mag, static_cast<double>(std::abs(b[i])));
  }
  return err / mag;
}

class Fft2dSizes : public ::testing::TestWithParam<std::pair<int, int>> {};

TEST_P(Fft2dSizes, RealPairMatchesOpenCv) {
  const auto [rows, cols] = GetParam();
  const cv::Mat a = RandomMap(rows, cols, 1), b = RandomMap(rows, cols, 2);
  cv::Mat ref_a, ref_b;
  cv::dft(a, ref_a, cv::DFT_COMPLEX_OUTPUT);
  cv::dft(b, ref_b, cv::DFT_COMPLEX_OUTPUT);
  Fft2d fft(rows, cols);
  std::vector<float> sa(2 * rows * cols), sb(sa.size()), single(sa.size());
  fft.ForwardRealPair(a.ptr<float>(), b.ptr<float>(), sa.data(), sb.data());
  EXPECT_LT(RelativeError(sa.data(), ref_a.ptr<float>(), sa.size()), 2e-6);
  EXPECT_LT(RelativeError(sb.data(), ref_b.ptr<float>(), sb.size()), 2e-6);
  fft.ForwardRealPair(a.ptr<float>(), nullptr, single.data(), nullptr);
  EXPECT_LT(RelativeError(single.data(), ref_a.ptr<float>(), single.size()), 2e-6);
}

TEST_P(Fft2dSizes, InverseMatchesOpenCvAndRoundTrips) {
  const auto [rows, cols] = GetParam();
  const cv::Mat a = RandomMap(rows, cols, 3);
  // A spectrum that is not Hermitian: the real part of its inverse is what cv::dft's
  // DFT_REAL_OUTPUT gives only for Hermitian input, so compare with the complex inverse.
  cv::Mat spectrum(rows, cols, CV_32FC2);
  cv::RNG(4).fill(spectrum, cv::RNG::UNIFORM, -1.f, 1.f);
  cv::Mat ref;
  cv::dft(spectrum, ref, cv::DFT_INVERSE | cv::DFT_COMPLEX_OUTPUT | cv::DFT_SCALE);
  std::vector<cv::Mat> ref_planes;
  cv::split(ref, ref_planes);
  Fft2d fft(rows, cols);
  cv::Mat out(rows, cols, CV_32FC1);
  fft.InverseToReal(spectrum.ptr<float>(), out.ptr<float>());
  EXPECT_LT(cv::norm(out, ref_planes[0], cv::NORM_INF), 1e-6);
  // Forward then inverse gives the map back.
  std::vector<float> s(2 * rows * cols);
  fft.ForwardRealPair(a.ptr<float>(), nullptr, s.data(), nullptr);
  fft.InverseToReal(s.data(), out.ptr<float>());
  EXPECT_LT(cv::norm(out, a, cv::NORM_INF), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(TrackerSizes, Fft2dSizes,
                         ::testing::Values(std::pair{1, 1}, std::pair{2, 2}, std::pair{4, 4},
                                           std::pair{8, 8}, std::pair{32, 32}, std::pair{64, 64},
                                           std::pair{128, 128}, std::pair{24, 40},
                                           std::pair{45, 50}, std::pair{27, 25}, std::pair{60, 75},
                                           std::pair{96, 100}, std::pair{1, 36}, std::pair{33, 7},
                                           std::pair{13, 17}));

TEST(Fft2dTest, HandComputedTransforms) {
  // An impulse at (0, 0) has a flat spectrum of ones; a constant map all its energy at DC.
  Fft2d fft(4, 6);
  std::vector<float> impulse(24, 0.f), constant(24, 2.f), s(48), si(48), sc(48);
  impulse[0] = 1.f;
  fft.ForwardRealPair(impulse.data(), constant.data(), si.data(), sc.data());
  for (int k = 0; k < 24; ++k) {
    EXPECT_NEAR(si[2 * k], 1.f, 1e-6);
    EXPECT_NEAR(si[2 * k + 1], 0.f, 1e-6);
    EXPECT_NEAR(sc[2 * k], k == 0 ? 48.f : 0.f, 1e-5);
    EXPECT_NEAR(sc[2 * k + 1], 0.f, 1e-5);
  }
  // cos(2 pi x / 6) along a row: half the energy at +1 and at -1 cycles (x = 1 and x = 5).
  std::vector<float> wave(24);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 6; ++x) wave[y * 6 + x] = static_cast<float>(std::cos(2 * M_PI * x / 6));
  }
  fft.ForwardRealPair(wave.data(), nullptr, s.data(), nullptr);
  for (int k = 0; k < 24; ++k) {
    const float expected = (k == 1 || k == 5) ? 12.f : 0.f;
    EXPECT_NEAR(s[2 * k], expected, 1e-5) << k;
    EXPECT_NEAR(s[2 * k + 1], 0.f, 1e-5) << k;
  }
}

TEST(FftRowsTest, MatchesOpenCvRows) {
  for (const auto& [count, n] : {std::pair{744, 33}, std::pair{7, 33}, std::pair{1, 33},
                                 std::pair{5, 16}, std::pair{3, 1}}) {
    const cv::Mat rows = RandomMap(count, n, count + n);
    cv::Mat ref;
    cv::dft(rows, ref, cv::DFT_ROWS | cv::DFT_COMPLEX_OUTPUT);
    FftRows fft(n);
    cv::Mat spec(count, n, CV_32FC2);
    fft.ForwardReal(rows.ptr<float>(), count, spec.ptr<float>());
    EXPECT_LT(RelativeError(spec.ptr<float>(), ref.ptr<float>(), 2 * count * n), 2e-6)
        << count << " x " << n;
    cv::Mat back(count, n, CV_32FC1), ref_back;
    fft.InverseToReal(spec.ptr<float>(), count, back.ptr<float>());
    cv::dft(ref, ref_back, cv::DFT_ROWS | cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
    EXPECT_LT(cv::norm(back, ref_back, cv::NORM_INF), 1e-5) << count << " x " << n;
    EXPECT_LT(cv::norm(back, rows, cv::NORM_INF), 1e-5) << count << " x " << n;
  }
}

// The AVX2 kernels and the baseline ones give the same floats (no fused multiply-adds), so a
// track does not depend on the machine's instruction set.
TEST(FftTest, Avx2AndBaselineAgreeBitForBit) {
  if (!FftAvx2Available()) GTEST_SKIP() << "this CPU has no AVX2: only the baseline kernels run";
  for (const auto& [rows, cols] : {std::pair{64, 64}, std::pair{45, 50}, std::pair{33, 7}}) {
    const cv::Mat a = RandomMap(rows, cols, 7), b = RandomMap(rows, cols, 8);
    std::vector<float> avx_a(2 * rows * cols), avx_b(avx_a.size()), base_a(avx_a.size()),
        base_b(avx_a.size());
    Fft2d fft(rows, cols);
    SetFftAvx2(true);
    ASSERT_TRUE(FftUsesAvx2());
    fft.ForwardRealPair(a.ptr<float>(), b.ptr<float>(), avx_a.data(), avx_b.data());
    SetFftAvx2(false);
    ASSERT_FALSE(FftUsesAvx2());
    fft.ForwardRealPair(a.ptr<float>(), b.ptr<float>(), base_a.data(), base_b.data());
    SetFftAvx2(true);
    EXPECT_EQ(0, std::memcmp(avx_a.data(), base_a.data(), avx_a.size() * sizeof(float)))
        << rows << " x " << cols;
    EXPECT_EQ(0, std::memcmp(avx_b.data(), base_b.data(), avx_b.size() * sizeof(float)))
        << rows << " x " << cols;
  }
}

TEST(FftPlanTest, FactorsIntoTheRadices) {
  EXPECT_EQ(FftPlan(128).radices(), (std::vector<int>{8, 4, 4}));
  EXPECT_EQ(FftPlan(64).radices(), (std::vector<int>{8, 8}));
  EXPECT_EQ(FftPlan(32).radices(), (std::vector<int>{8, 4}));
  EXPECT_EQ(FftPlan(16).radices(), (std::vector<int>{4, 4}));
  EXPECT_EQ(FftPlan(2).radices(), (std::vector<int>{2}));
  EXPECT_EQ(FftPlan(60).radices(), (std::vector<int>{4, 3, 5}));
  EXPECT_EQ(FftPlan(33).radices(), (std::vector<int>{3, 11}));
  EXPECT_TRUE(FftPlan(1).radices().empty());
}

TEST(ThreadFftTest, KeepsOneTransformPerSize) {
  Fft2d& a = ThreadFft2d(16, 20);
  EXPECT_EQ(&a, &ThreadFft2d(16, 20));
  EXPECT_NE(&a, &ThreadFft2d(20, 16));
  EXPECT_EQ(ThreadFft2d(20, 16).rows(), 20);
  EXPECT_EQ(&ThreadFftRows(33), &ThreadFftRows(33));
}

}  // namespace
}  // namespace wingman::kernels::cpu
