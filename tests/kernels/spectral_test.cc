// The correlation-filter math: the DSST identities (a filter trained on a patch peaks at the
// shift of a circularly shifted copy), sub-cell refinement, PSR/APCE on hand-made response maps,
// Gaussian labels and the scale filter.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "kernels/backend.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/opencv_interop.h"
#include "tests/kernels/cv_kernels.h"

namespace wingman::kernels::cpu {
namespace {

FeatureMap RandomFeatures(int rows, int cols, int channels, std::uint64_t seed) {
  FeatureMap f;
  f.rows = rows;
  f.cols = cols;
  f.channels = channels;
  f.data.resize(static_cast<size_t>(rows) * cols * channels);
  cv::RNG rng(seed);
  for (float& v : f.data) v = rng.uniform(-1.f, 1.f);
  return f;
}

// Circular shift by (dx, dy): out(y, x) = in(y - dy, x - dx).
FeatureMap Shift(const FeatureMap& in, int dx, int dy) {
  FeatureMap out = in;
  for (int c = 0; c < in.channels; ++c) {
    for (int y = 0; y < in.rows; ++y) {
      for (int x = 0; x < in.cols; ++x) {
        const int sy = ((y - dy) % in.rows + in.rows) % in.rows;
        const int sx = ((x - dx) % in.cols + in.cols) % in.cols;
        out.channel(c)[y * in.cols + x] = in.channel(c)[sy * in.cols + sx];
      }
    }
  }
  return out;
}

TranslationSpec Spec(int w, int h) {
  TranslationSpec spec;
  spec.cells = {w, h};
  spec.label_sigma = 1.0f;
  spec.lambda = 1e-4f;
  return spec;
}

TEST(GaussianLabelTest, PeakAtZeroShiftAndUnitHeight) {
  const cv::Mat spectrum = MatOf(GaussianLabelSpectrum2D({16, 12}, 1.5f)).clone();
  cv::Mat label;
  cv::dft(spectrum, label, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  double max_v;
  cv::Point at;
  cv::minMaxLoc(label, nullptr, &max_v, nullptr, &at);
  EXPECT_EQ(at, cv::Point(0, 0));
  EXPECT_NEAR(max_v, 1.0, 1e-5);
  // Circular symmetry: one cell left equals one cell right.
  EXPECT_NEAR(label.at<float>(0, 1), label.at<float>(0, 15), 1e-6);
  EXPECT_NEAR(label.at<float>(0, 1), std::exp(-0.5f / (1.5f * 1.5f)), 1e-5);
}

TEST(GaussianLabelTest, ScaleLabelPeaksAtMiddleSample) {
  const cv::Mat spectrum = MatOf(GaussianLabelSpectrum1D(33, 1.4f)).clone();
  cv::Mat label;
  cv::dft(spectrum, label, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE | cv::DFT_ROWS);
  double max_v;
  cv::Point at;
  cv::minMaxLoc(label, nullptr, &max_v, nullptr, &at);
  EXPECT_EQ(at.x, 16);
  EXPECT_NEAR(max_v, 1.0, 1e-5);
}

TEST(HannWindowTest, SymmetricPositivePeaked) {
  const std::vector<float> w = HannWindow(9);
  for (int i = 0; i < 9; ++i) {
    EXPECT_GT(w[i], 0.f);
    EXPECT_NEAR(w[i], w[8 - i], 1e-6f);
  }
  EXPECT_NEAR(w[4], 1.f, 1e-6f);
}

// The DSST identity: trained on F with label y, the response to a circular shift of F by d is y
// shifted by d, so the peak sits at d exactly (with a small lambda) at height ~1.
TEST(TranslationFilterTest, PeaksAtCircularShift) {
  const TranslationSpec spec = Spec(20, 16);
  // Without the cosine window the identity is exact, so the spectra are made here directly
  // (Transform would window them).
  TranslationFilterCpu filter(spec);
  const FeatureMap base = RandomFeatures(16, 20, 5, 11);
  std::vector<ComplexPlane> train, test;
  auto spectra_of = [&](const FeatureMap& f, std::vector<ComplexPlane>* out) {
    out->resize(f.channels);
    for (int c = 0; c < f.channels; ++c) {
      cv::Mat plane(16, 20, CV_32FC1, const_cast<float*>(f.channel(c)));
      cv::Mat spectrum;
      cv::dft(plane, spectrum, cv::DFT_COMPLEX_OUTPUT);
      (*out)[c] = ComplexPlaneOf(spectrum);
    }
  };
  spectra_of(base, &train);
  filter.Update(train, 1.f);
  for (const cv::Point d : {cv::Point(3, -2), cv::Point(-7, 5), cv::Point(0, 0), cv::Point(9, 7)}) {
    spectra_of(Shift(base, d.x, d.y), &test);
    Plane response;
    filter.Respond(test, &response);
    const PeakStats s = AnalyzeResponse(response, 2);
    EXPECT_NEAR(s.shift.x, d.x, 1e-3) << d;
    EXPECT_NEAR(s.shift.y, d.y, 1e-3) << d;
    EXPECT_NEAR(s.value, 1.f, 0.02f);
    EXPECT_GT(s.psr, 20.f);
  }
}

// Through Transform (cosine window included) a filter still finds a shifted copy.
TEST(TranslationFilterTest, WindowedShiftStillFound) {
  const TranslationSpec spec = Spec(32, 32);
  TranslationFilterCpu filter(spec);
  // A smooth random field so that windowing does not destroy the structure.
  cv::Mat field(64, 64, CV_32FC1);
  cv::RNG rng(5);
  rng.fill(field, cv::RNG::NORMAL, 0.0, 1.0);
  cv::GaussianBlur(field, field, {0, 0}, 2.0);
  FeatureMap a, b;
  a.rows = b.rows = 32;
  a.cols = b.cols = 32;
  a.channels = b.channels = 1;
  a.data.resize(32 * 32);
  b.data.resize(32 * 32);
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      a.data[y * 32 + x] = field.at<float>(y + 16, x + 16);
      b.data[y * 32 + x] = field.at<float>(y + 16 - 3, x + 16 - 4);  // content moved (+4, +3)
    }
  }
  std::vector<ComplexPlane> sa, sb;
  filter.Transform(a, &sa);
  filter.Update(sa, 1.f);
  filter.Transform(b, &sb);
  Plane response;
  filter.Respond(sb, &response);
  const PeakStats s = AnalyzeResponse(response, 2);
  EXPECT_NEAR(s.shift.x, 4.f, 0.5f);
  EXPECT_NEAR(s.shift.y, 3.f, 0.5f);
}

// Learning rate 1 replaces the model; a small rate keeps most of the old one (eq. 6).
TEST(TranslationFilterTest, UpdateBlendsWithLearningRate) {
  const TranslationSpec spec = Spec(16, 16);
  TranslationFilterCpu filter(spec);
  const FeatureMap a = RandomFeatures(16, 16, 3, 1);
  const FeatureMap b = RandomFeatures(16, 16, 3, 2);
  std::vector<ComplexPlane> sa, sb;
  filter.Transform(a, &sa);
  filter.Transform(b, &sb);
  filter.Update(sa, 1.f);
  Plane r_before;
  filter.Respond(sa, &r_before);
  filter.Update(sb, 0.01f);
  Plane r_after;
  filter.Respond(sa, &r_after);
  // Still recognizes a at zero shift, a little weaker.
  EXPECT_EQ(AnalyzeResponse(r_after, 2).peak, Point(0, 0));
  EXPECT_LT(r_after.at(0, 0), r_before.at(0, 0));
  EXPECT_GT(r_after.at(0, 0), 0.8f * r_before.at(0, 0));
  filter.Update(sb, 1.f);
  Plane r_replaced;
  filter.Respond(sb, &r_replaced);
  EXPECT_NEAR(r_replaced.at(0, 0), 1.f, 0.05f);
}

// PSR and APCE on a hand-made map: peak 10 at (2, 3); sidelobe (outside the 5x5 exclusion)
// alternating 1 and 3 -> mean 2, std 1 -> PSR 8. APCE = (10 - 1)^2 / mean((F - 1)^2).
TEST(AnalyzeResponseTest, PsrAndApceHandComputed) {
  cv::Mat r(12, 12, CV_32FC1);
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 12; ++x) r.at<float>(y, x) = ((x + y) % 2 == 0) ? 1.f : 3.f;
  }
  // Inside the exclusion window put values that must not count in the sidelobe.
  for (int y = 1; y <= 5; ++y) {
    for (int x = 0; x <= 4; ++x) r.at<float>(y, x) = 5.f;
  }
  r.at<float>(3, 2) = 10.f;
  // Count the sidelobe exactly as defined: 144 - 25 cells, of which half are 1 and half 3 only
  // if the excluded block is balanced; compute the expected values directly.
  double sum = 0, sq = 0;
  int n = 0;
  double energy = 0;
  for (int y = 0; y < 12; ++y) {
    for (int x = 0; x < 12; ++x) {
      const double v = r.at<float>(y, x);
      energy += (v - 1.0) * (v - 1.0);
      if (std::abs(y - 3) <= 2 && std::abs(x - 2) <= 2) continue;
      sum += v;
      sq += v * v;
      ++n;
    }
  }
  ASSERT_EQ(n, 144 - 25);
  const double mean = sum / n;
  const double sd = std::sqrt(sq / n - mean * mean);
  const PeakStats s = AnalyzeResponse(r, 2);
  EXPECT_EQ(s.peak, cv::Point(2, 3));
  EXPECT_FLOAT_EQ(s.value, 10.f);
  EXPECT_NEAR(s.psr, (10.0 - mean) / sd, 1e-4);
  EXPECT_NEAR(s.apce, 81.0 / (energy / 144.0), 1e-3);
  // mean ~2 and sd ~1 by construction, so PSR ~8.
  EXPECT_NEAR(s.psr, 8.0, 0.2);
}

// A flat sidelobe (std 0) gives PSR 0 rather than a division by zero.
TEST(AnalyzeResponseTest, FlatSidelobeIsZeroPsr) {
  cv::Mat r(8, 8, CV_32FC1, cv::Scalar(0.f));
  r.at<float>(0, 0) = 1.f;
  const PeakStats s = AnalyzeResponse(r, 1);
  EXPECT_EQ(s.psr, 0.f);
  EXPECT_TRUE(std::isfinite(s.apce));
}

// Sub-cell refinement: samples of a parabola with its vertex at (+0.3, -0.2) cells from the
// integer peak recover the vertex exactly; the shift wraps (index 9 of 10 = -1).
TEST(AnalyzeResponseTest, SubCellParabolaVertex) {
  cv::Mat r(10, 10, CV_32FC1, cv::Scalar(-100.f));
  const float vx = 9.f + 0.3f - 10.f;  // vertex near index 9 => shift -0.7
  const float vy = 2.f - 0.2f;
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 10; ++x) {
      int dx = x <= 5 ? x : x - 10;
      r.at<float>(y, x) = 5.f - (dx - vx) * (dx - vx) - (y - vy) * (y - vy);
    }
  }
  const PeakStats s = AnalyzeResponse(r, 1);
  EXPECT_NEAR(s.shift.x, vx, 1e-4);
  EXPECT_NEAR(s.shift.y, vy, 1e-4);
}

// 1-D scale reductions on hand-made responses: a parabola's vertex, no refinement at the ends,
// the first of equal maxima, and PSR = (peak - mean) / sd of the samples beyond +-r.
TEST(AnalyzeScaleResponseTest, HandComputed) {
  // Vertex of -(n - 3.25)^2 + 4 sampled at n = 0..6 (middle index 3): offset 0.25.
  std::vector<float> v(7);
  for (int n = 0; n < 7; ++n) v[n] = 4.f - (n - 3.25f) * (n - 3.25f);
  ScalePeakStats s = AnalyzeScaleResponse(v.data(), 7, 1);
  EXPECT_EQ(s.best, 3);
  EXPECT_FLOAT_EQ(s.peak, v[3]);
  EXPECT_NEAR(s.peak_offset, 0.25f, 1e-6);
  // Sidelobe n = 0, 1, 5, 6.
  double mean = 0.0, sq = 0.0;
  for (int n : {0, 1, 5, 6}) mean += v[n] / 4.0;
  for (int n : {0, 1, 5, 6}) sq += (v[n] - mean) * (v[n] - mean) / 4.0;
  EXPECT_NEAR(s.psr, (v[3] - mean) / std::sqrt(sq), 1e-5);

  const float edge[] = {3.f, 2.f, 1.f, 0.f, 0.f, 1.f};  // maximum at an end: no parabola
  s = AnalyzeScaleResponse(edge, 6, 1);
  EXPECT_EQ(s.best, 0);
  EXPECT_FLOAT_EQ(s.peak_offset, 0.f - 2.f);  // (6 - 1) / 2 = 2 in integers

  const float ties[] = {0.f, 2.f, 1.f, 2.f, 0.f};
  s = AnalyzeScaleResponse(ties, 5, 4);  // no sidelobe left
  EXPECT_EQ(s.best, 1);
  EXPECT_FLOAT_EQ(s.psr, 0.f);
}

// The scale filter trained on columns that vary smoothly with scale finds a sample offset.
TEST(ScaleFilterTest, RecoversShiftAlongScales) {
  ScaleSpec spec;
  spec.num_scales = 17;
  spec.label_sigma = 1.0f;
  spec.lambda = 1e-4f;
  spec.patch_px = {8, 8};
  const int d = 40;
  ScaleFilterCpu filter(spec, d);
  // Column n holds a feature vector that is a smooth function of (n + offset).
  auto samples_at = [&](float offset) {
    Plane m(d, spec.num_scales);
    for (int r = 0; r < d; ++r) {
      for (int n = 0; n < spec.num_scales; ++n) {
        const float t = static_cast<float>(n) + offset;
        m.at(r, n) = std::sin(0.35f * t * (1 + r % 5) + r);
      }
    }
    return m;
  };
  ComplexPlane s0, s1;
  Plane response;
  filter.Transform(samples_at(0.f), &s0);
  filter.Update(s0, 1.f);
  filter.Transform(samples_at(2.f), &s1);  // the target's features appear 2 samples earlier
  filter.Respond(s1, &response);
  cv::Point at;
  cv::minMaxLoc(MatOf(response), nullptr, nullptr, nullptr, &at);
  EXPECT_EQ(at.x - (spec.num_scales - 1) / 2, -2);
}

TEST(FftSizeTest, FriendlySizes) {
  EXPECT_TRUE(IsFftFriendly(1));
  EXPECT_TRUE(IsFftFriendly(30));
  EXPECT_TRUE(IsFftFriendly(64));
  EXPECT_FALSE(IsFftFriendly(7));
  EXPECT_FALSE(IsFftFriendly(34));
  EXPECT_EQ(NextFftFriendly(7), 8);
  EXPECT_EQ(NextFftFriendly(31), 32);
  EXPECT_EQ(NextFftFriendly(37), 40);
  EXPECT_EQ(NextFftFriendly(49), 50);
  for (int n = 1; n < 500; ++n) {
    const int m = NextFftFriendly(n);
    ASSERT_GE(m, n);
    ASSERT_TRUE(IsFftFriendly(m));
    for (int k = n; k < m; ++k) ASSERT_FALSE(IsFftFriendly(k)) << k;
  }
}

}  // namespace
}  // namespace wingman::kernels::cpu
