// Staple's histogram model: likelihoods from hand-made bin maps and the box-sum response.
#include "kernels/cpu/histogram_cpu.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace wingman::kernels::cpu {
namespace {

// A 16x16-cell window sampled at 2 px per cell (32x32 bins) with bin 1 in a box of
// `target` cells centred at `center_px` and bin 0 elsewhere.
BinMap BoxSample(cv::Point center_px, int target_px) {
  BinMap m;
  m.num_bins = 4;
  m.bins = cv::Mat(32, 32, CV_16UC1, cv::Scalar(0));
  cv::Rect box(center_px.x - target_px / 2, center_px.y - target_px / 2, target_px, target_px);
  m.bins(box & cv::Rect(0, 0, 32, 32)).setTo(1);
  return m;
}

TEST(HistogramModelTest, LikelihoodSeparatesTargetFromBackground) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.04f);
  model.Update(BoxSample({16, 16}, 8));
  ASSERT_TRUE(model.trained());
  // Foreground = the 80% inner box: all bin 1; background ring: all bin 0.
  EXPECT_FLOAT_EQ(model.foreground()[1], 1.f);
  EXPECT_FLOAT_EQ(model.background()[0], 1.f);
  cv::Mat lik;
  model.Likelihood(BoxSample({16, 16}, 8), &lik);
  EXPECT_FLOAT_EQ(lik.at<float>(16, 16), 1.f);
  EXPECT_FLOAT_EQ(lik.at<float>(2, 2), 0.f);
}

TEST(HistogramModelTest, ResponsePeaksWhereTheTargetMoved) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.04f);
  model.Update(BoxSample({16, 16}, 8));
  // The target moved 3 cells right and 2 up (6 and -4 sample px).
  cv::Mat response;
  model.Respond(BoxSample({22, 12}, 8), &response);
  ASSERT_EQ(response.size(), cv::Size(16, 16));
  cv::Point at;
  double max_v;
  cv::minMaxLoc(response, nullptr, &max_v, nullptr, &at);
  EXPECT_EQ(at, cv::Point(3, 16 - 2));  // zero shift at (0, 0), wrapped
  EXPECT_NEAR(max_v, 1.0, 1e-6);
}

TEST(HistogramModelTest, LearningRateBlends) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.5f);
  model.Update(BoxSample({16, 16}, 8));
  BinMap other = BoxSample({16, 16}, 8);
  other.bins.setTo(2);
  other.bins(cv::Rect(12, 12, 8, 8)).setTo(3);
  model.Update(other);
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.5f);
  EXPECT_FLOAT_EQ(model.foreground()[3], 0.5f);
}

TEST(HistogramModelTest, RateScaleScalesTheLearningRate) {
  HistogramModelCpu model({16, 16}, 4, {4.f, 4.f}, 0.5f);
  model.Update(BoxSample({16, 16}, 8));
  BinMap other = BoxSample({16, 16}, 8);
  other.bins.setTo(2);
  other.bins(cv::Rect(12, 12, 8, 8)).setTo(3);
  model.Update(other, 0.2f);  // rate 0.5 x 0.2 = 0.1
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.9f);
  EXPECT_FLOAT_EQ(model.foreground()[3], 0.1f);
  model.Update(other, 0.f);  // a zero scale learns nothing
  EXPECT_FLOAT_EQ(model.foreground()[1], 0.9f);
}

}  // namespace
}  // namespace wingman::kernels::cpu
