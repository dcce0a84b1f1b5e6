// fHOG + intensity features: hand-computed cases, the orientation votes, and the optimized
// implementation against a direct transcription of voc-release5 (with the same vote sharing).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/backend.h"
#include "kernels/cpu/fhog_cpu.h"
#include "tests/kernels/cv_kernels.h"
#include "tests/kernels/fhog_reference.h"

namespace wingman::kernels::cpu {
namespace {

constexpr int kCell = 4;

cv::Mat Ramp(int cells_x, int cells_y, float slope_x) {
  cv::Mat patch((cells_y + 2) * kCell, (cells_x + 2) * kCell, CV_32FC1);
  for (int y = 0; y < patch.rows; ++y) {
    for (int x = 0; x < patch.cols; ++x) patch.at<float>(y, x) = 128.f + slope_x * x;
  }
  return patch;
}

float At(const FeatureMap& f, int c, int y, int x) { return f.channel(c)[y * f.cols + x]; }

TEST(FhogTest, OutputGeometry) {
  FeatureMap f;
  ComputeFhog(cv::Mat(7 * kCell, 5 * kCell, CV_32FC1, cv::Scalar(10)), kCell, &f);
  EXPECT_EQ(f.rows, 5);
  EXPECT_EQ(f.cols, 3);
  EXPECT_EQ(f.channels, kFeatureChannels);
  EXPECT_EQ(f.data.size(), 5u * 3u * kFeatureChannels);
}

// A uniform patch has no gradient: every fHOG channel is 0, intensity = v / 255 - 0.5.
TEST(FhogTest, UniformPatch) {
  FeatureMap f;
  ComputeFhog(cv::Mat(6 * kCell, 6 * kCell, CV_32FC1, cv::Scalar(51)), kCell, &f);
  for (int c = 0; c < kFhogChannels; ++c) {
    for (int i = 0; i < f.rows * f.cols; ++i) ASSERT_EQ(f.channel(c)[i], 0.f) << "channel " << c;
  }
  for (int i = 0; i < f.rows * f.cols; ++i) {
    EXPECT_NEAR(f.channel(kFhogChannels)[i], 51.f / 255.f - 0.5f, 1e-6f);
  }
}

// Hand computation for a horizontal ramp I = 128 + x: every pixel's gradient is (2, 0), angle 0,
// so it votes into signed bin 0 with magnitude 2. An interior cell collects 16 pixel-weights:
// h[0] = 32, energy = 32^2, each 2x2-block norm = 1 / sqrt(4 * 32^2) = 1/64, h * n = 0.5 which
// truncates to 0.2. Channel 0 = 0.5 * 4 * 0.2 = 0.4, unsigned channel 18 likewise, texture
// channels 27..30 = 0.2357 * 0.2, all others 0.
TEST(FhogTest, HorizontalRampHandComputed) {
  FeatureMap f;
  ComputeFhog(Ramp(6, 6, 1.f), kCell, &f);
  for (int y = 1; y < f.rows - 1; ++y) {
    for (int x = 1; x < f.cols - 1; ++x) {
      for (int c = 0; c < kFhogChannels; ++c) {
        float expected = 0.f;
        if (c == 0 || c == 18) expected = 0.4f;
        if (c >= 27) expected = 0.2357f * 0.2f;
        EXPECT_NEAR(At(f, c, y, x), expected, 1e-5f) << "channel " << c << " cell " << x << "," << y;
      }
    }
  }
}

// The opposite gradient direction (angle 180 degrees) lands in signed bin 9 and the same
// unsigned bin 18: fHOG's contrast-sensitive channels tell a dark-to-bright edge from a
// bright-to-dark one, the insensitive ones do not.
TEST(FhogTest, SignedOrientation) {
  FeatureMap f;
  ComputeFhog(Ramp(6, 6, -1.f), kCell, &f);
  EXPECT_NEAR(At(f, 9, 2, 2), 0.4f, 1e-5f);
  EXPECT_NEAR(At(f, 0, 2, 2), 0.f, 1e-6f);
  EXPECT_NEAR(At(f, 18, 2, 2), 0.4f, 1e-5f);
}

// VoteOrientations, hand-computed: a gradient of magnitude 2 at angle a (degrees) votes into the
// nearest signed bin round(a / 20) and the next one on its side, which gets
// 0.5 sin|delta| / sin(10 deg) of the magnitude.
TEST(FhogTest, VotesShareTheMagnitudeWithTheNextBin) {
  struct Case {
    double degrees;
    int first, second;
  };
  const Case cases[] = {{5.0, 0, 1},  {-5.0, 0, 17},   {185.0, 9, 10}, {175.0, 9, 8},
                        {62.0, 3, 4}, {338.0, 17, 16}, {0.0, 0, 17},   {100.0, 5, 4}};
  for (const Case& c : cases) {
    const double a = c.degrees * M_PI / 180.0;
    const float gx = static_cast<float>(2.0 * std::cos(a));
    const float gy = static_cast<float>(2.0 * std::sin(a));
    const float m = std::sqrt(gx * gx + gy * gy);
    // The nearest unsigned axis and the sign, as ComputeFhog finds them.
    int o = 0;
    float best = -1.f;
    bool negative = false;
    for (int k = 0; k < 9; ++k) {
      const float dot = static_cast<float>(std::cos(k * M_PI / 9)) * gx +
                        static_cast<float>(std::sin(k * M_PI / 9)) * gy;
      if (std::abs(dot) > best) {
        best = std::abs(dot);
        o = k;
        negative = dot < 0.f;
      }
    }
    const OrientationVotes v = VoteOrientations(
        static_cast<float>(std::cos(o * M_PI / 9)), static_cast<float>(std::sin(o * M_PI / 9)),
        VoteShareFor(kTranslationShareBand), gx, gy, m, o, negative);
    const double delta = std::remainder(c.degrees, 20.0) * M_PI / 180.0;
    const double w = 0.5 * std::sin(std::abs(delta)) / std::sin(M_PI / 18);
    EXPECT_EQ(v.first, c.first) << c.degrees << " deg";
    if (delta != 0.0) {
      EXPECT_EQ(v.second, c.second) << c.degrees << " deg";
    }
    EXPECT_NEAR(v.second_magnitude, 2.0 * w, 1e-5) << c.degrees << " deg";
    EXPECT_NEAR(v.first_magnitude, 2.0 * (1.0 - w), 1e-5) << c.degrees << " deg";
  }
  // 5 degrees: 0.5 sin 5 / sin 10 = 0.250955, within 0.001 of the linear 0.25.
  const float gx = static_cast<float>(std::cos(5.0 * M_PI / 180.0));
  const float gy = static_cast<float>(std::sin(5.0 * M_PI / 180.0));
  const OrientationVotes v = VoteOrientations(1.f, 0.f, VoteShareFor(kTranslationShareBand), gx, gy,
                                              std::sqrt(gx * gx + gy * gy), 0, false);
  EXPECT_NEAR(v.second_magnitude, 0.250955f, 1e-6f);
}

// On either side of the boundary between two bins (10 deg) the nearest bin changes, but the
// votes do not jump: each bin gets half the magnitude, to within the angle moved.
TEST(FhogTest, VotesAreContinuousAcrossABinBoundary) {
  for (const double boundary : {10.0, 170.0, 190.0, 350.0}) {
    for (const double eps : {1e-4, -1e-4}) {
      const double a = (boundary + eps) * M_PI / 180.0;
      const float gx = static_cast<float>(std::cos(a));
      const float gy = static_cast<float>(std::sin(a));
      const int side = eps > 0 ? 1 : 0;
      // The bin on each side of the boundary.
      const int lower = static_cast<int>(std::floor(boundary / 20.0)) % 18;
      const int upper = (lower + 1) % 18;
      const int o = (side ? upper : lower) % 9;
      const bool negative = (side ? upper : lower) >= 9;
      const OrientationVotes v = VoteOrientations(
          static_cast<float>(std::cos(o * M_PI / 9)), static_cast<float>(std::sin(o * M_PI / 9)),
          VoteShareFor(kTranslationShareBand), gx, gy, 1.f, o, negative);
      EXPECT_EQ(v.first, side ? upper : lower) << boundary << " + " << eps;
      EXPECT_EQ(v.second, side ? lower : upper) << boundary << " + " << eps;
      EXPECT_NEAR(v.first_magnitude, 0.5f, 1e-5f) << boundary << " + " << eps;
      EXPECT_NEAR(v.second_magnitude, 0.5f, 1e-5f) << boundary << " + " << eps;
    }
  }
}

// The largest change of any feature when every pixel of a smooth random patch moves by up to
// 1e-3 gray levels, with the votes shared within `band` degrees of a bin boundary.
float LargestChangeUnderNoise(float band) {
  cv::RNG rng(11);
  cv::Mat patch(34 * kCell, 34 * kCell, CV_32FC1);
  rng.fill(patch, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(patch, patch, {0, 0}, 1.5);
  cv::Mat noise(patch.size(), CV_32FC1);
  rng.fill(noise, cv::RNG::UNIFORM, -1e-3, 1e-3);
  FeatureMap a, b;
  ComputeFhog(patch, kCell, &a, band);
  ComputeFhog(patch + noise, kCell, &b, band);
  float worst = 0.f;
  for (size_t i = 0; i < a.data.size(); ++i) {
    worst = std::max(worst, std::abs(a.data[i] - b.data[i]));
  }
  return worst;
}

// Features continuous in the pixels: a change of at most 1e-3 grey levels per pixel changes no
// feature by more than 1e-3 (1.4e-4 measured). Snapping each pixel to one orientation, as
// voc-release5 does, a pixel near a bin boundary moves its whole vote: the same change then
// moved a feature by 0.05.
TEST(FhogTest, FeaturesAreContinuousInThePixels) {
  EXPECT_LT(LargestChangeUnderNoise(kTranslationShareBand), 1e-3f);
}

// The optimized implementation equals the transcription of voc-release5 on random patches of
// several shapes (including the thin ones of the scale samples).
TEST(FhogTest, MatchesReferenceOnRandomPatches) {
  cv::RNG rng(7);
  const cv::Size cells[] = {{1, 1}, {3, 5}, {8, 8}, {40, 30}, {7, 2}};
  for (const cv::Size& c : cells) {
    cv::Mat patch((c.height + 2) * kCell, (c.width + 2) * kCell, CV_32FC1);
    rng.fill(patch, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(patch, patch, {0, 0}, 1.0);
    FeatureMap fast, ref;
    ComputeFhog(patch, kCell, &fast);
    testing::ReferenceFhog(patch, kCell, &ref);
    ASSERT_EQ(fast.data.size(), ref.data.size());
    float worst = 0.f;
    for (size_t i = 0; i < ref.data.size(); ++i) {
      worst = std::max(worst, std::abs(fast.data[i] - ref.data[i]));
    }
    EXPECT_LT(worst, 1e-5f) << c.width << "x" << c.height << " cells";
  }
}

// The scale filter's band (votes shared within 0.5 deg of a bin boundary) against the reference
// computing the same weight from the gradient's angle; it differs from full sharing, and it is
// still continuous in the pixels.
TEST(FhogTest, NarrowShareBandMatchesReference) {
  cv::RNG rng(13);
  for (const cv::Size& c : {cv::Size(1, 1), cv::Size(7, 4), cv::Size(40, 30)}) {
    cv::Mat patch((c.height + 2) * kCell, (c.width + 2) * kCell, CV_32FC1);
    rng.fill(patch, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(patch, patch, {0, 0}, 1.0);
    FeatureMap fast, ref, full;
    ComputeFhog(patch, kCell, &fast, kScaleShareBand);
    testing::ReferenceFhog(patch, kCell, &ref, kScaleShareBand);
    ComputeFhog(patch, kCell, &full);
    ASSERT_EQ(fast.data.size(), ref.data.size());
    float worst = 0.f, apart = 0.f;
    for (size_t i = 0; i < ref.data.size(); ++i) {
      worst = std::max(worst, std::abs(fast.data[i] - ref.data[i]));
      apart = std::max(apart, std::abs(fast.data[i] - full.data[i]));
    }
    EXPECT_LT(worst, 1e-5f) << c.width << "x" << c.height << " cells";
    EXPECT_GT(apart, 1e-2f) << "the two bands should differ";
  }
  // Still continuous, but steeper: 1.4e-3 measured, 10x the full band's.
  EXPECT_LT(LargestChangeUnderNoise(kScaleShareBand), 4e-3f);
}

// Computing in bands equals computing the whole patch, bit for bit, for every band count.
TEST(FhogTest, BandsEqualWholePatch) {
  cv::RNG rng(9);
  for (const cv::Size c : {cv::Size(40, 40), cv::Size(33, 17), cv::Size(12, 50)}) {
    cv::Mat patch((c.height + 2) * kCell, (c.width + 2) * kCell, CV_32FC1);
    rng.fill(patch, cv::RNG::UNIFORM, 0.0, 255.0);
    FeatureMap whole;
    ComputeFhog(patch, kCell, &whole);
    for (int bands : {2, 3, 4, 7}) {
      FeatureMap banded;
      ComputeFhogBands(patch, kCell, bands, &banded, 1);
      ASSERT_EQ(banded.rows, whole.rows);
      ASSERT_EQ(banded.cols, whole.cols);
      ASSERT_EQ(banded.data, whole.data) << c << " in " << bands << " bands";
    }
  }
}

// Features of a shifted image are the shifted features (cell-aligned shift).
TEST(FhogTest, ShiftEquivariance) {
  cv::RNG rng(3);
  cv::Mat big(20 * kCell, 20 * kCell, CV_32FC1);
  rng.fill(big, cv::RNG::UNIFORM, 0.0, 255.0);
  FeatureMap a, b;
  ComputeFhog(big(cv::Rect(0, 0, 12 * kCell, 12 * kCell)).clone(), kCell, &a);
  ComputeFhog(big(cv::Rect(2 * kCell, kCell, 12 * kCell, 12 * kCell)).clone(), kCell, &b);
  for (int c = 0; c < kFeatureChannels; ++c) {
    // Cells whose normalization blocks reach the patch's outer ring differ (the ring sees the
    // patch border); compare the cells whose neighbourhoods lie inside both patches.
    for (int y = 1; y + 2 < b.rows; ++y) {
      for (int x = 1; x + 3 < b.cols; ++x) {
        ASSERT_NEAR(At(b, c, y, x), At(a, c, y + 1, x + 2), 1e-5f)
            << "channel " << c << " cell " << x << "," << y;
      }
    }
  }
}

}  // namespace
}  // namespace wingman::kernels::cpu
