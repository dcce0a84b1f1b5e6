// The long-term measures (bench/eval/longterm_metrics.h) on hand-made runs: VOT-style precision,
// recall and F with the maximum over confidence thresholds, and re-detection delays.
#include "bench/eval/longterm_metrics.h"

#include <gtest/gtest.h>

#include <optional>
#include <vector>

namespace wingman::eval {
namespace {

const cv::Rect2f kGt(10, 10, 20, 20);
const cv::Rect2f kHalf(20, 10, 20, 20);  // IoU with kGt: 200 / 600 = 1/3
const cv::Rect2f kFar(100, 100, 20, 20);

TEST(LongTermScoreTest, PerfectTrackerThatSaysWhenTheTargetIsAbsent) {
  // Frame 0 = init. Frames 1-2 present, 3-4 absent, 5 present.
  const std::vector<OptionalBox> gt = {kGt, kGt, kGt, std::nullopt, std::nullopt, kGt};
  const std::vector<OptionalBox> res = {kGt, kGt, kGt, std::nullopt, std::nullopt, kGt};
  const std::vector<float> conf = {1, 20, 20, 0, 0, 15};
  auto s = ScoreLongTerm(res, conf, gt, 0);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_DOUBLE_EQ(s->precision, 1.0);
  EXPECT_DOUBLE_EQ(s->recall, 1.0);
  EXPECT_DOUBLE_EQ(s->f, 1.0);
  ASSERT_EQ(s->reappearances, std::vector<int>{5});
  EXPECT_EQ(s->redetection_delays, std::vector<int>{0});
}

TEST(LongTermScoreTest, BoxesOnTheBackgroundCostPrecisionAndTheBestThresholdDropsThem) {
  // Frames 1-2 present and hit (confidence 10), frames 3-4 absent with boxes (confidence 2).
  const std::vector<OptionalBox> gt = {kGt, kGt, kGt, std::nullopt, std::nullopt};
  const std::vector<OptionalBox> res = {kGt, kGt, kGt, kFar, kFar};
  // Threshold 2: P = 2/4, R = 2/2, F = 2/3. Threshold 10: P = 1, R = 1, F = 1.
  auto s = ScoreLongTerm(res, {1, 10, 10, 2, 2}, gt, 0);
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(s->f, 1.0);
  EXPECT_FLOAT_EQ(s->threshold, 10.f);
  // The same with one constant confidence (an OpenCV tracker): only threshold 1, F = 2/3.
  auto c = ScoreLongTerm(res, {1, 1, 1, 1, 1}, gt, 0);
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(c->precision, 0.5);
  EXPECT_DOUBLE_EQ(c->recall, 1.0);
  EXPECT_NEAR(c->f, 2.0 / 3.0, 1e-12);
  EXPECT_TRUE(c->reappearances.empty());
}

TEST(LongTermScoreTest, OverlapWeightsPrecisionAndRecall) {
  // Frames 1-3 present: a box with IoU 1/3, no box, a box with IoU 1.
  const std::vector<OptionalBox> gt = {kGt, kGt, kGt, kGt};
  const std::vector<OptionalBox> res = {kGt, kHalf, std::nullopt, kGt};
  auto s = ScoreLongTerm(res, {1, 5, 0, 5}, gt, 0);
  ASSERT_TRUE(s.ok());
  const double p = (1.0 / 3.0 + 1.0) / 2.0;
  const double r = (1.0 / 3.0 + 1.0) / 3.0;
  EXPECT_NEAR(s->precision, p, 1e-6);
  EXPECT_NEAR(s->recall, r, 1e-6);
  EXPECT_NEAR(s->f, 2 * p * r / (p + r), 1e-6);
}

TEST(LongTermScoreTest, RedetectionDelays) {
  // Absent 2-3, back at 4: re-acquired at 6 (delay 2). Absent 7, back at 8: never (a far box,
  // then the end). Frames up to the init frame are not scored.
  const std::vector<OptionalBox> gt = {kGt, kGt, std::nullopt, std::nullopt, kGt, kGt, kGt,
                                       std::nullopt, kGt, kGt};
  const std::vector<OptionalBox> res = {kGt, kGt, std::nullopt, std::nullopt, std::nullopt,
                                        kHalf, kGt, std::nullopt, kFar, kFar};
  const std::vector<float> conf(gt.size(), 1.f);
  auto s = ScoreLongTerm(res, conf, gt, 0);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->reappearances, (std::vector<int>{4, 8}));
  EXPECT_EQ(s->redetection_delays, (std::vector<int>{2, -1}));
  // Initialized after the first absence: only the second reappearance counts.
  auto later = ScoreLongTerm(res, conf, gt, 5);
  ASSERT_TRUE(later.ok());
  EXPECT_EQ(later->reappearances, std::vector<int>{8});
}

TEST(LongTermScoreTest, NothingReportedAndLengthErrors) {
  const std::vector<OptionalBox> gt = {kGt, kGt};
  auto s = ScoreLongTerm({kGt, std::nullopt}, {1, 0}, gt, 0);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->f, 0.0);
  EXPECT_FALSE(ScoreLongTerm({kGt}, {1, 0}, gt, 0).ok());
  EXPECT_FALSE(ScoreLongTerm({kGt, kGt}, {1}, gt, 0).ok());
}

}  // namespace
}  // namespace wingman::eval
