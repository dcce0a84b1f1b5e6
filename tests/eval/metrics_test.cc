#include "service/sequence/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace wingman::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(IoUTest, HalfShiftedSquaresOverlapOneSeventh) {
  // 10x10 squares offset by (5, 5): intersection 25, union 175.
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {5, 5, 10, 10}), 25.0 / 175.0);
}

TEST(IoUTest, SideBySideHalfOverlap) {
  // Overlap 5x10 = 50, union 150.
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {5, 0, 10, 10}), 1.0 / 3.0);
}

TEST(IoUTest, IdenticalBoxesGiveOne) {
  EXPECT_DOUBLE_EQ(IoU({12.5f, 7.25f, 31.f, 17.f}, {12.5f, 7.25f, 31.f, 17.f}), 1.0);
}

TEST(IoUTest, DisjointAndTouchingBoxesGiveZero) {
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {10, 0, 10, 10}), 0.0);  // shares an edge only
}

TEST(IoUTest, ContainedBoxGivesAreaRatio) {
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {2, 3, 5, 5}), 25.0 / 100.0);
  EXPECT_DOUBLE_EQ(IoU({2, 3, 5, 5}, {0, 0, 10, 10}), 25.0 / 100.0);
}

TEST(IoUTest, DegenerateOrNonFiniteBoxesGiveZero) {
  EXPECT_DOUBLE_EQ(IoU({0, 0, 0, 10}, {0, 0, 10, 10}), 0.0);
  EXPECT_DOUBLE_EQ(IoU({0, 0, 10, 10}, {0, 0, 10, -1}), 0.0);
  EXPECT_DOUBLE_EQ(IoU({std::nanf(""), 0, 10, 10}, {0, 0, 10, 10}), 0.0);
}

TEST(CenterErrorTest, DistanceOfCenters) {
  EXPECT_DOUBLE_EQ(CenterError({0, 0, 10, 10}, {3, 4, 10, 10}), 5.0);
  // Same center, different sizes.
  EXPECT_DOUBLE_EQ(CenterError({0, 0, 10, 10}, {-5, -5, 20, 20}), 0.0);
}

TEST(SuccessCurveTest, ThresholdsAreTwentyOneStepsFromZeroToOne) {
  const std::vector<double> t = OverlapThresholds();
  ASSERT_EQ(t.size(), 21u);
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_EQ(t[10], 0.5);
  EXPECT_EQ(t.back(), 1.0);
}

TEST(SuccessCurveTest, PerfectOverlapFailsOnlyAtThresholdOne) {
  // IoU 1 > t for the 20 thresholds below 1, not for t = 1 (strictly greater).
  const std::vector<double> curve = SuccessCurve({1.0, 1.0});
  ASSERT_EQ(curve.size(), 21u);
  EXPECT_EQ(curve.front(), 1.0);
  EXPECT_EQ(curve.back(), 0.0);
  EXPECT_DOUBLE_EQ(Auc(curve), 20.0 / 21.0);
}

TEST(SuccessCurveTest, ZeroOverlapNeverSucceedsEvenAtThresholdZero) {
  const std::vector<double> curve = SuccessCurve({0.0, 0.0, 0.0});
  EXPECT_EQ(curve.front(), 0.0);
  EXPECT_DOUBLE_EQ(Auc(curve), 0.0);
}

TEST(SuccessCurveTest, OverlapExactlyAtThresholdDoesNotCount) {
  // IoU 0.5 exceeds 0, 0.05, ..., 0.45 (10 thresholds) but not 0.5.
  const std::vector<double> curve = SuccessCurve({0.5});
  EXPECT_EQ(curve[9], 1.0);
  EXPECT_EQ(curve[10], 0.0);
  EXPECT_DOUBLE_EQ(Auc(curve), 10.0 / 21.0);
}

TEST(SuccessCurveTest, MixedListAveragesShares) {
  // {1, 0.5, 0, 0.26}: 20 + 10 + 0 + 6 (0..0.25) threshold hits over 4 frames and 21 thresholds.
  const std::vector<double> curve = SuccessCurve({1.0, 0.5, 0.0, 0.26});
  EXPECT_DOUBLE_EQ(curve[0], 0.75);
  EXPECT_DOUBLE_EQ(curve[6], 0.5);
  EXPECT_DOUBLE_EQ(Auc(curve), (20.0 + 10.0 + 0.0 + 6.0) / (4.0 * 21.0));
}

TEST(SuccessCurveTest, EmptyListGivesZeros) {
  const std::vector<double> curve = SuccessCurve({});
  ASSERT_EQ(curve.size(), 21u);
  EXPECT_DOUBLE_EQ(Auc(curve), 0.0);
}

TEST(PrecisionTest, ExactlyTwentyPixelsCounts) {
  EXPECT_DOUBLE_EQ(PrecisionAt({20.0}, kPrecisionThresholdPx), 1.0);
  EXPECT_DOUBLE_EQ(PrecisionAt({20.001}, kPrecisionThresholdPx), 0.0);
  EXPECT_DOUBLE_EQ(PrecisionAt({0.0, 20.0, 21.0, kInf}, kPrecisionThresholdPx), 0.5);
}

TEST(PrecisionTest, CurveRunsFromZeroToFiftyPixels) {
  const std::vector<double> curve = PrecisionCurve({0.0, 10.5, 60.0, kInf});
  ASSERT_EQ(curve.size(), 51u);
  EXPECT_DOUBLE_EQ(curve[0], 0.25);
  EXPECT_DOUBLE_EQ(curve[10], 0.25);
  EXPECT_DOUBLE_EQ(curve[11], 0.5);
  EXPECT_DOUBLE_EQ(curve[50], 0.5);  // 60 px and lost never count
}

TEST(ScoreSequenceTest, AbsentGroundTruthFramesAreDropped) {
  const cv::Rect2f box(10, 10, 20, 20);
  // Frame 1 has no ground truth: its (bad) result must not count.
  const std::vector<OptionalBox> gt = {box, std::nullopt, box};
  const std::vector<OptionalBox> results = {box, cv::Rect2f(100, 100, 5, 5), box};
  absl::StatusOr<SequenceScore> score = ScoreSequence(results, gt);
  ASSERT_TRUE(score.ok()) << score.status();
  EXPECT_EQ(score->frames, 3);
  EXPECT_EQ(score->present_frames, 2);
  EXPECT_EQ(score->ious.size(), 2u);
  EXPECT_DOUBLE_EQ(score->success_auc, 20.0 / 21.0);
  EXPECT_DOUBLE_EQ(score->precision20, 1.0);
  // OTB variant: the absent frame stays in the denominator as a failure.
  EXPECT_DOUBLE_EQ(score->success_auc_all_frames, 20.0 / 21.0 * 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(score->precision20_all_frames, 2.0 / 3.0);
}

TEST(ScoreSequenceTest, LostFramesCountAsZeroOverlapAndInfiniteError) {
  const cv::Rect2f box(10, 10, 20, 20);
  const std::vector<OptionalBox> gt = {box, box, box, box};
  const std::vector<OptionalBox> results = {box, std::nullopt, box, std::nullopt};
  absl::StatusOr<SequenceScore> score = ScoreSequence(results, gt);
  ASSERT_TRUE(score.ok()) << score.status();
  EXPECT_EQ(score->present_frames, 4);
  EXPECT_EQ(score->ious[1], 0.0);
  EXPECT_TRUE(std::isinf(score->center_errors[1]));
  EXPECT_DOUBLE_EQ(score->success_curve[0], 0.5);
  EXPECT_DOUBLE_EQ(score->success_auc, 0.5 * 20.0 / 21.0);
  EXPECT_DOUBLE_EQ(score->precision20, 0.5);
  EXPECT_DOUBLE_EQ(score->precision_curve[50], 0.5);
}

TEST(ScoreSequenceTest, LengthMismatchIsAnError) {
  const std::vector<OptionalBox> gt = {cv::Rect2f(0, 0, 5, 5)};
  EXPECT_EQ(ScoreSequence({}, gt).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MeanCurveTest, AveragesElementwise) {
  const std::vector<std::vector<double>> curves = {{1.0, 0.5}, {0.0, 0.5}};
  absl::StatusOr<std::vector<double>> mean = MeanCurve(curves);
  ASSERT_TRUE(mean.ok());
  EXPECT_EQ(*mean, (std::vector<double>{0.5, 0.5}));
  const std::vector<std::vector<double>> ragged = {{1.0, 0.5}, {0.0}};
  EXPECT_FALSE(MeanCurve(ragged).ok());
}

TEST(MedianTest, OddEvenAndEmpty) {
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0, 2.0, 3.0}), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

}  // namespace
}  // namespace wingman::eval
