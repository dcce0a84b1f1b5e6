// Staple's histogram model: likelihoods from hand-made bin maps and the box-sum response.
#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/cpu/histogram_cpu.h"
#include "kernels/opencv_interop.h"

namespace wingman::kernels::cpu {
namespace {

// A bin map's bins as a CV_16UC1 header (writes go to the map).
cv::Mat Bins(BinMap& m) { return cv::Mat(m.bins.rows(), m.bins.cols(), CV_16UC1, m.bins.data()); }

// A 16x16-cell window sampled at 2 px per cell (32x32 bins) with bin 1 in a box of
// `target` cells centred at `center_px` and bin 0 elsewhere.
BinMap BoxSample(cv::Point center_px, int target_px) {
  BinMap m;
  m.num_bins = 4;
  m.bins.Assign(32, 32, 0);
  Bins(m)(cv::Rect(center_px.x - target_px / 2, center_px.y - target_px / 2, target_px, target_px) &
          cv::Rect(0, 0, 32, 32))
      .setTo(1);
  return m;
}

TEST(HistogramModelTest, LikelihoodSeparatesTargetFromBackground) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.04f);
  model.Update(BoxSample({16, 16}, 8));
  ASSERT_TRUE(model.trained());
  // Foreground = the 80% inner box: all bin 1; background ring: all bin 0.
  EXPECT_FLOAT_EQ(model.foreground()[1], 1.f);
  EXPECT_FLOAT_EQ(model.background()[0], 1.f);
  Plane lik;
  model.Likelihood(BoxSample({16, 16}, 8), &lik);
  EXPECT_FLOAT_EQ(lik.at(16, 16), 1.f);
  EXPECT_FLOAT_EQ(lik.at(2, 2), 0.f);
}

TEST(HistogramModelTest, ResponsePeaksWhereTheTargetMoved) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.04f);
  model.Update(BoxSample({16, 16}, 8));
  // The target moved 3 cells right and 2 up (6 and -4 sample px).
  Plane response;
  model.Respond(BoxSample({22, 12}, 8), &response);
  ASSERT_EQ(response.size(), Size(16, 16));
  cv::Point at;
  double max_v;
  cv::minMaxLoc(MatOf(response), nullptr, &max_v, nullptr, &at);
  EXPECT_EQ(at, cv::Point(3, 16 - 2));  // zero shift at (0, 0), wrapped
  EXPECT_NEAR(max_v, 1.0, 1e-6);
}

TEST(HistogramModelTest, LearningRateBlends) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.5f);
  model.Update(BoxSample({16, 16}, 8));
  BinMap other = BoxSample({16, 16}, 8);
  Bins(other).setTo(2);
  Bins(other)(cv::Rect(12, 12, 8, 8)).setTo(3);
  model.Update(other);
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.5f);
  EXPECT_FLOAT_EQ(model.foreground()[3], 0.5f);
}

TEST(HistogramModelTest, RateScaleScalesTheLearningRate) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.5f);
  model.Update(BoxSample({16, 16}, 8));
  BinMap other = BoxSample({16, 16}, 8);
  Bins(other).setTo(2);
  Bins(other)(cv::Rect(12, 12, 8, 8)).setTo(3);
  model.Update(other, 0.2f);  // rate 0.5 x 0.2 = 0.1
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.9f);
  EXPECT_FLOAT_EQ(model.foreground()[3], 0.1f);
  model.Update(other, 0.f);  // a zero scale learns nothing
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.9f);
}

// The box sums against OpenCV's summed-area table (cv::integral) on a random likelihood: the
// response of every shift is the mean over its box, computed from the table.
TEST(HistogramModelTest, BoxSumsMatchOpenCvIntegral) {
  HistogramModelCpu model({12, 10}, 4, {3.5f, 2.5f}, 0.04f);
  BinMap sample;
  sample.num_bins = 64;
  sample.bins.Create(20, 24);  // 2 samples per cell
  cv::RNG rng(5);
  for (std::size_t i = 0; i < sample.bins.total(); ++i) {
    sample.bins.data()[i] = static_cast<std::uint16_t>(rng.uniform(0, 64));
  }
  model.Update(sample);
  BinMap shifted = sample;
  Bins(shifted)(cv::Rect(0, 0, 24, 6)).setTo(7);
  Plane response, lik;
  model.Respond(shifted, &response);
  model.Likelihood(shifted, &lik);
  cv::Mat integral;
  cv::integral(MatOf(lik), integral, CV_64F);
  const int tw = 7, th = 5;  // the target box in samples: 3.5 x 2.5 cells, 2 per cell
  for (int j = 0; j < 10; ++j) {
    for (int i = 0; i < 12; ++i) {
      const int sx = i <= 6 ? i : i - 12, sy = j <= 5 ? j : j - 10;
      const int x0 = std::clamp(static_cast<int>(std::lround(12 + 2 * sx - 0.5f * tw)), 0, 24);
      const int y0 = std::clamp(static_cast<int>(std::lround(10 + 2 * sy - 0.5f * th)), 0, 20);
      const int x1 = std::clamp(static_cast<int>(std::lround(12 + 2 * sx - 0.5f * tw)) + tw, 0, 24);
      const int y1 = std::clamp(static_cast<int>(std::lround(10 + 2 * sy - 0.5f * th)) + th, 0, 20);
      const double sum = integral.at<double>(y1, x1) - integral.at<double>(y0, x1) -
                         integral.at<double>(y1, x0) + integral.at<double>(y0, x0);
      EXPECT_EQ(response.at(j, i), static_cast<float>(sum / (tw * th))) << i << "," << j;
    }
  }
}

}  // namespace
}  // namespace wingman::kernels::cpu
