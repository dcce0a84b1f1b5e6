// Patch sampling: region extraction with decimation, bilinear resampling, border replication,
// colour conversion and histogram bins, against hand-computed values.
#include "kernels/cpu/patch_cpu.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace wingman::kernels::cpu {
namespace {

// Frame with value 2x + 3y (exactly representable), 8-bit.
cv::Mat RampFrame(int w, int h) {
  cv::Mat f(h, w, CV_8UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) f.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(2 * x + 3 * y);
  }
  return f;
}

TEST(ExtractRegionTest, GrayConversionOfEachFrameType) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  SourceRegion r;
  ExtractRegion(bgr, {0, 0, 4, 4}, 1, false, &r);
  EXPECT_NEAR(r.gray.at<float>(1, 1), 0.114f * 10 + 0.587f * 20 + 0.299f * 30, 1e-4f);
  EXPECT_TRUE(r.color.empty());
  ExtractRegion(bgr, {0, 0, 4, 4}, 1, true, &r);
  ASSERT_FALSE(r.color.empty());
  EXPECT_EQ(r.color.at<cv::Vec3f>(2, 2), cv::Vec3f(10, 20, 30));

  cv::Mat thermal(4, 4, CV_16UC1, cv::Scalar(256 * 100));
  ExtractRegion(thermal, {0, 0, 4, 4}, 1, true, &r);
  EXPECT_FLOAT_EQ(r.gray.at<float>(0, 0), 100.f);
  EXPECT_TRUE(r.color.empty());  // no colour for single-channel frames
}

TEST(ExtractRegionTest, DecimationAveragesBlocks) {
  const cv::Mat f = RampFrame(16, 16);
  SourceRegion r;
  ExtractRegion(f, {4, 4, 8, 8}, 2, false, &r);
  ASSERT_EQ(r.gray.size(), cv::Size(4, 4));
  // Region pixel (0, 0) averages frame pixels x in {4, 5}, y in {4, 5}: 2 * 4.5 + 3 * 4.5.
  EXPECT_FLOAT_EQ(r.gray.at<float>(0, 0), 2 * 4.5f + 3 * 4.5f);
  EXPECT_FLOAT_EQ(r.gray.at<float>(3, 1), 2 * 6.5f + 3 * 10.5f);
}

TEST(ExtractRegionTest, ReplicatesBorderOutsideFrame) {
  const cv::Mat f = RampFrame(8, 8);
  SourceRegion r;
  ExtractRegion(f, {-3, -2, 6, 5}, 1, false, &r);
  EXPECT_FLOAT_EQ(r.gray.at<float>(0, 0), 0.f);               // clamped to pixel (0, 0)
  EXPECT_FLOAT_EQ(r.gray.at<float>(4, 5), 2 * 2.f + 3 * 2.f);  // frame pixel (2, 2)
}

// Bilinear sampling of a linear ramp reproduces the ramp at sub-pixel positions.
TEST(SampleBilinearTest, ExactOnLinearRamp) {
  const cv::Mat f = RampFrame(64, 64);
  SourceRegion r;
  ExtractRegion(f, {0, 0, 64, 64}, 1, false, &r);
  const Window w{{30.25f, 20.5f}, {16.f, 8.f}};
  cv::Mat out;
  SampleBilinear(r, w, {8, 4}, {8, 4}, &out);
  // Output (u, v) samples X = cx + (u + .5 - 4) * 2, Y = cy + (v + .5 - 2) * 2; pixel i's
  // center is at i + 0.5, so the ramp value there is 2 (X - .5) + 3 (Y - .5).
  for (int v = 0; v < 4; ++v) {
    for (int u = 0; u < 8; ++u) {
      const float X = 30.25f + (u + 0.5f - 4.f) * 2.f;
      const float Y = 20.5f + (v + 0.5f - 2.f) * 2.f;
      EXPECT_NEAR(out.at<float>(v, u), 2 * (X - 0.5f) + 3 * (Y - 0.5f), 1e-3f) << u << "," << v;
    }
  }
}

TEST(SampleBilinearTest, WindowPastTheBorderReplicates) {
  cv::Mat f(10, 10, CV_8UC1, cv::Scalar(0));
  f.col(0).setTo(200);
  SourceRegion r;
  const Window w{{-20.f, 5.f}, {10.f, 10.f}};  // entirely left of the frame
  ExtractRegion(f, WindowFootprint(w, 1), 1, false, &r);
  cv::Mat out;
  SampleBilinear(r, w, {5, 5}, {5, 5}, &out);
  for (int v = 0; v < 5; ++v) {
    for (int u = 0; u < 5; ++u) EXPECT_FLOAT_EQ(out.at<float>(v, u), 200.f);
  }
}

TEST(SampleBinsTest, GrayAndColourBins) {
  cv::Mat gray(8, 8, CV_8UC1, cv::Scalar(200));
  SourceRegion r;
  ExtractRegion(gray, {0, 0, 8, 8}, 1, true, &r);
  cv::Mat bins;
  int n = 0;
  SampleBins(r, {{4.f, 4.f}, {8.f, 8.f}}, {4, 4}, 32, &bins, &n);
  EXPECT_EQ(n, 32);
  EXPECT_EQ(bins.at<std::uint16_t>(1, 1), 200 * 32 / 256);

  cv::Mat bgr(8, 8, CV_8UC3, cv::Scalar(255, 0, 130));
  ExtractRegion(bgr, {0, 0, 8, 8}, 1, true, &r);
  SampleBins(r, {{4.f, 4.f}, {8.f, 8.f}}, {4, 4}, 32, &bins, &n);
  EXPECT_EQ(n, 32 * 32 * 32);
  EXPECT_EQ(bins.at<std::uint16_t>(2, 3), (31 * 32 + 0) * 32 + 130 / 8);
}

TEST(DecimationTest, IntegerFactorOfDownsampling) {
  EXPECT_EQ(DecimationFor({100.f, 100.f}, {100, 100}), 1);
  EXPECT_EQ(DecimationFor({50.f, 50.f}, {100, 100}), 1);   // upsampling never decimates
  EXPECT_EQ(DecimationFor({399.f, 600.f}, {100, 100}), 3);  // the smaller factor, floored
}

}  // namespace
}  // namespace wingman::kernels::cpu
