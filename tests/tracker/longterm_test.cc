// The long-term helpers (service/tracker/longterm.h) against hand-computed cases: block grid
// centres and the mapping of a block's peak back to frame coordinates, SCR, TS, the number of
// dynamic templates for an APCE ratio and which templates of a hand-made memory are chosen.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "service/tracker/longterm.h"

namespace wingman::longterm {
namespace {

TEST(BlockGridTest, ThreeByThreeCentresOfATwiceEnlargedArea) {
  // Search window 60x40 at (100, 200); the area is 2x: 120x80, top-left (40, 160); blocks are
  // 40x26.67, centres at x = 60, 100, 140 and y = 173.33, 200, 226.67.
  const std::vector<Block> blocks = BlockGrid({100.f, 200.f}, {120.f, 80.f}, 3, {60.f, 40.f});
  ASSERT_EQ(blocks.size(), 9u);
  const float xs[] = {60.f, 100.f, 140.f};
  const float ys[] = {160.f + 40.f / 3.f, 200.f, 240.f - 40.f / 3.f};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      const Block& b = blocks[r * 3 + c];
      EXPECT_EQ(b.row, r);
      EXPECT_EQ(b.col, c);
      EXPECT_NEAR(b.center.x, xs[c], 1e-4);
      EXPECT_NEAR(b.center.y, ys[r], 1e-4);
      EXPECT_EQ(b.window, cv::Size2f(60.f, 40.f));  // every block uses the model's window
    }
  }
}

TEST(SearchAreaTest, GrownAreaKeptInsideTheFrame) {
  // A 60x40 first area, grown 1.5x per repetition: 90x60 at repetition 1, centred on (100, 100).
  BlockSearchSpec spec;
  spec.center = {100.f, 100.f};
  spec.area = {60.f, 40.f};
  spec.growth = 1.5f;
  const cv::Size frame(640, 480);
  EXPECT_EQ(SearchArea(spec, 0, frame), cv::Rect2f(70.f, 80.f, 60.f, 40.f));
  EXPECT_EQ(SearchArea(spec, 1, frame), cv::Rect2f(55.f, 70.f, 90.f, 60.f));
  // Near the corner the area moves inside the frame: center (45, 30).
  spec.center = {10.f, 10.f};
  EXPECT_EQ(SearchArea(spec, 1, frame), cv::Rect2f(0.f, 0.f, 90.f, 60.f));
  // Grown past the frame: capped at it on each axis (and never below the first area).
  spec.center = {320.f, 240.f};
  EXPECT_EQ(SearchArea(spec, 20, frame), cv::Rect2f(0.f, 0.f, 640.f, 480.f));
  // The blocks of that search lie in its area.
  spec.center = {100.f, 100.f};
  spec.grid = 3;
  spec.window = {30.f, 20.f};
  const cv::Rect2f area = SearchArea(spec, 1, frame);
  for (const Block& b : BlockSearch(spec, 1, frame)) EXPECT_TRUE(area.contains(b.center));
}

TEST(BlockGridTest, FiveByFiveOutOfViewGrid) {
  // 3x of a 50x50 window around (300, 100): 150x150, top-left (225, 25), blocks 30 px.
  const std::vector<Block> blocks = BlockGrid({300.f, 100.f}, {150.f, 150.f}, 5, {50.f, 50.f});
  ASSERT_EQ(blocks.size(), 25u);
  EXPECT_NEAR(blocks.front().center.x, 240.f, 1e-4);
  EXPECT_NEAR(blocks.front().center.y, 40.f, 1e-4);
  EXPECT_NEAR(blocks[12].center.x, 300.f, 1e-4);  // the middle block is the area's centre
  EXPECT_NEAR(blocks[12].center.y, 100.f, 1e-4);
  EXPECT_NEAR(blocks.back().center.x, 360.f, 1e-4);
  EXPECT_NEAR(blocks.back().center.y, 160.f, 1e-4);
  EXPECT_EQ(blocks[7].row, 1);  // row-major
  EXPECT_EQ(blocks[7].col, 2);
  EXPECT_NEAR(blocks[7].center.x, 300.f, 1e-4);
  EXPECT_NEAR(blocks[7].center.y, 70.f, 1e-4);
}

TEST(BlockGridTest, SpacingRoundedToWholeCells) {
  // Window 64x48 over 16x12 cells: 4 px a cell. 3x3 blocks of a 2x area (128x96): spacing
  // 42.67 px = 10.67 cells -> 11 cells = 44 px; 96 / 3 = 32 px = 8 cells stays 32.
  const std::vector<Block> blocks = BlockGrid({100.f, 200.f}, {128.f, 96.f}, 3, {64.f, 48.f}, {16, 12});
  ASSERT_EQ(blocks.size(), 9u);
  EXPECT_NEAR(blocks[0].center.x, 56.f, 1e-4);
  EXPECT_NEAR(blocks[0].center.y, 168.f, 1e-4);
  EXPECT_NEAR(blocks[4].center.x, 100.f, 1e-4);  // the middle block stays on the area's centre
  EXPECT_NEAR(blocks[4].center.y, 200.f, 1e-4);
  EXPECT_NEAR(blocks[8].center.x, 144.f, 1e-4);
  EXPECT_NEAR(blocks[8].center.y, 232.f, 1e-4);
  // An even grid: 4x4 over 128 px, spacing 32 px = 8 cells; centres at +-16 and +-48.
  const std::vector<Block> even = BlockGrid({0.f, 0.f}, {128.f, 128.f}, 4, {64.f, 64.f}, {16, 16});
  EXPECT_NEAR(even[0].center.x, -48.f, 1e-4);
  EXPECT_NEAR(even[1].center.x, -16.f, 1e-4);
  EXPECT_NEAR(even[15].center.y, 48.f, 1e-4);
}

TEST(BlockGridTest, DegenerateGrids) {
  EXPECT_TRUE(BlockGrid({0.f, 0.f}, {10.f, 10.f}, 0, {5.f, 5.f}).empty());
  const std::vector<Block> one = BlockGrid({7.f, 9.f}, {10.f, 10.f}, 1, {5.f, 5.f});
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].center, cv::Point2f(7.f, 9.f));
}

TEST(ScaleFactorsTest, PowersOfTheStepCentredOnOne) {
  const std::vector<float> three = ScaleFactors(3, 1.6f);
  ASSERT_EQ(three.size(), 3u);
  EXPECT_NEAR(three[0], 0.625f, 1e-6);  // 1 / 1.6
  EXPECT_EQ(three[1], 1.f);
  EXPECT_NEAR(three[2], 1.6f, 1e-6);
  // An even count straddles 1: 2^-0.5, 2^0.5.
  const std::vector<float> two = ScaleFactors(2, 2.f);
  ASSERT_EQ(two.size(), 2u);
  EXPECT_NEAR(two[0], 0.70710678f, 1e-6);
  EXPECT_NEAR(two[1], 1.41421356f, 1e-6);
  const std::vector<float> five = ScaleFactors(5, 1.5f);
  ASSERT_EQ(five.size(), 5u);
  EXPECT_NEAR(five[0], 1.f / 2.25f, 1e-6);
  EXPECT_NEAR(five[4], 2.25f, 1e-6);
  // One size, or no step: the current size only.
  EXPECT_EQ(ScaleFactors(1, 1.6f), std::vector<float>{1.f});
  EXPECT_EQ(ScaleFactors(3, 1.f), std::vector<float>{1.f});
  EXPECT_EQ(ScaleFactors(0, 2.f), std::vector<float>{1.f});
}

TEST(GridForScaleTest, SmallerWindowsGetMoreBlocksOverTheSameArea) {
  EXPECT_EQ(GridForScale(3, 1.f, 8), 3);
  EXPECT_EQ(GridForScale(3, 0.625f, 8), 5);   // ceil(4.8)
  EXPECT_EQ(GridForScale(3, 0.5f, 8), 6);     // exactly 6, no rounding up to 7
  EXPECT_EQ(GridForScale(3, 1.6f, 8), 2);     // ceil(1.875)
  EXPECT_EQ(GridForScale(3, 4.f, 8), 1);      // never below one block
  EXPECT_EQ(GridForScale(5, 0.625f, 6), 6);   // capped: 8 -> 6
  EXPECT_EQ(GridForScale(5, 0.625f, 16), 8);
}

// A 76x68 px window over 19x17 cells (4 px a cell) in a 640x480 frame; the first search is 3x3
// blocks over 152x136 px, at the sizes 0.625, 1 and 1.6.
BlockSearchSpec ThreeSizeSpec(float growth) {
  BlockSearchSpec spec;
  spec.center = {100.f, 100.f};
  spec.area = {152.f, 136.f};
  spec.grid = 3;
  spec.growth = growth;
  spec.max_grid = 8;
  spec.window = {76.f, 68.f};
  spec.cells = {19, 17};
  spec.factors = ScaleFactors(3, 1.6f);
  return spec;
}

TEST(BlockSearchTest, FirstSearchHasAGridPerSizeCurrentSizeFirst) {
  const std::vector<Block> b = BlockSearch(ThreeSizeSpec(1.5f), 0, {640, 480});
  ASSERT_EQ(b.size(), 9u + 25u + 4u);
  // Size 1: spacing 152 / 3 = 50.67 px = 12.67 cells -> 13 cells = 52 px; 136 / 3 = 45.33 px
  // = 11.33 cells -> 11 = 44 px. The area lies inside the frame: centred on (100, 100).
  EXPECT_EQ(b[0].window, cv::Size2f(76.f, 68.f));
  EXPECT_NEAR(b[0].center.x, 48.f, 1e-4);
  EXPECT_NEAR(b[0].center.y, 56.f, 1e-4);
  EXPECT_NEAR(b[4].center.x, 100.f, 1e-4);
  // Size 0.625: 47.5x42.5 px windows (2.5 px a cell), ceil(3 / 0.625) = 5 a side; spacing
  // 30.4 px = 12.16 cells -> 12 = 30 px, 27.2 px = 10.88 cells -> 11 = 27.5 px.
  EXPECT_EQ(b[9].window, cv::Size2f(47.5f, 42.5f));
  EXPECT_NEAR(b[9].center.x, 40.f, 1e-4);
  EXPECT_NEAR(b[9].center.y, 45.f, 1e-4);
  // Size 1.6: 121.6x108.8 px windows (6.4 px a cell), ceil(3 / 1.6) = 2 a side; spacing 76 px
  // = 11.875 cells -> 12 = 76.8 px, 68 px = 10.625 cells -> 11 = 70.4 px; centres at +-half.
  EXPECT_NEAR(b[34].window.width, 121.6f, 1e-4);
  EXPECT_NEAR(b[34].center.x, 61.6f, 1e-4);
  EXPECT_NEAR(b[34].center.y, 64.8f, 1e-4);
}

TEST(BlockSearchTest, RepetitionsGrowTheAreaAndTheGridUpToTheFrame) {
  const BlockSearchSpec spec = ThreeSizeSpec(1.5f);
  // Second search: 228x204 px, 5x5 blocks; its centre moved inside the frame to (114, 102).
  const std::vector<Block> second = BlockSearch(spec, 1, {640, 480});
  ASSERT_EQ(second.size(), 25u + 64u + 16u);  // 5, ceil(5 / 0.625) = 8, ceil(5 / 1.6) = 4
  EXPECT_NEAR(second[12].center.x, 114.f, 1e-4);
  EXPECT_NEAR(second[12].center.y, 102.f, 1e-4);
  // Fifth: 1.5^4 = 5.06 x the area, capped at the frame (640x480, centred on it); the grid
  // ceil(3 x 640 / 152) = 13 capped at 8 (and 8 at size 0.625), ceil(8 / 1.6) = 5 at size 1.6.
  const std::vector<Block> fifth = BlockSearch(spec, 4, {640, 480});
  ASSERT_EQ(fifth.size(), 64u + 64u + 25u);
  const cv::Point2f mid = 0.5f * (fifth[27].center + fifth[36].center);  // rows 3 and 4, col 3 & 4
  EXPECT_NEAR(0.5f * (fifth[27].center.x + fifth[28].center.x), 320.f, 1e-3);
  EXPECT_NEAR(mid.y, 240.f, 1e-3);
  // No growth: every repetition is the first search.
  EXPECT_EQ(BlockSearch(ThreeSizeSpec(1.f), 5, {640, 480}).size(), 38u);
  // An even count of sizes (2^-0.5, 2^0.5): grids at those two only, none at the current size.
  BlockSearchSpec even = ThreeSizeSpec(1.f);
  even.factors = ScaleFactors(2, 2.f);
  const std::vector<Block> two = BlockSearch(even, 0, {640, 480});
  ASSERT_EQ(two.size(), 25u + 9u);  // ceil(3 / 0.707) = 5 and ceil(3 / 1.414) = 3 a side
  for (const Block& b : two) {
    EXPECT_TRUE(std::abs(b.window.width - 76.f * 0.70710678f) < 1e-3f ||
                std::abs(b.window.width - 76.f * 1.41421356f) < 1e-3f)
        << b.window.width;
  }
  // One size: the paper's 3x3 search.
  BlockSearchSpec one = ThreeSizeSpec(1.f);
  one.factors = {1.f};
  EXPECT_EQ(BlockSearch(one, 0, {640, 480}).size(), 9u);
}

TEST(InsideFrameTest, MovesAWindowIntoTheFrameOrCentresIt) {
  EXPECT_EQ(InsideFrame({10.f, 200.f}, {100.f, 50.f}, {640, 480}), cv::Point2f(50.f, 200.f));
  EXPECT_EQ(InsideFrame({630.f, 470.f}, {100.f, 50.f}, {640, 480}), cv::Point2f(590.f, 455.f));
  EXPECT_EQ(InsideFrame({10.f, 10.f}, {700.f, 50.f}, {640, 480}), cv::Point2f(320.f, 25.f));
}

TEST(BlockPeakToFrameTest, ShiftInCellsBecomesFramePixels) {
  // A 80x40 px window over a 20x10 cell grid: 4 px per cell on both axes.
  const Block b{{200.f, 100.f}, {80.f, 40.f}, 0, 0};
  EXPECT_EQ(BlockPeakToFrame(b, {20, 10}, {0.f, 0.f}), cv::Point2f(200.f, 100.f));
  const cv::Point2f p = BlockPeakToFrame(b, {20, 10}, {2.5f, -1.f});
  EXPECT_NEAR(p.x, 210.f, 1e-5);
  EXPECT_NEAR(p.y, 96.f, 1e-5);
  // Anisotropic: 60 px over 10 cells = 6 px per cell in x, 30 px over 10 = 3 in y.
  const Block c{{0.f, 0.f}, {60.f, 30.f}, 0, 0};
  const cv::Point2f q = BlockPeakToFrame(c, {10, 10}, {-1.f, 2.f});
  EXPECT_NEAR(q.x, -6.f, 1e-5);
  EXPECT_NEAR(q.y, 6.f, 1e-5);
}

TEST(SizeChangeRatioTest, LatterHalfMeanOverCurrent) {
  // Sizes 10, 20, 30, 40: latter half mean 35.
  const std::vector<float> sizes = {10.f, 20.f, 30.f, 40.f};
  EXPECT_NEAR(SizeChangeRatio(sizes, 35.f), 1.f, 1e-6);
  EXPECT_NEAR(SizeChangeRatio(sizes, 10.f), 3.5f, 1e-6);
  // Odd count: latter half = the last 3 of 5 (half = 2): (30 + 40 + 50) / 3 = 40.
  const std::vector<float> five = {10.f, 20.f, 30.f, 40.f, 50.f};
  EXPECT_NEAR(SizeChangeRatio(five, 20.f), 2.f, 1e-6);
  EXPECT_EQ(SizeChangeRatio(std::vector<float>{5.f}, 1.f), 1.f);  // too few sizes
  EXPECT_EQ(SizeChangeRatio(sizes, 0.f), 1.f);
  EXPECT_TRUE(ScrOutsideBand(3.f, 2.8f));
  EXPECT_TRUE(ScrOutsideBand(0.3f, 2.8f));
  EXPECT_FALSE(ScrOutsideBand(1.f, 2.8f));
  EXPECT_FALSE(ScrOutsideBand(2.7f, 2.8f));
}

TEST(TrackingScoreTest, HandComputedCases) {
  // No size change, no displacement: (1 - w) rel + w.
  EXPECT_NEAR(TrackingScore(0.5f, 1.f, {20.f, 10.f}, {20.f, 10.f}, {0.f, 0.f}, {40.f, 20.f},
                            0.1f, 0.2f),
              0.8f * 0.5f + 0.2f, 1e-6);
  // Peak above the usual one is clamped to 1.
  EXPECT_NEAR(TrackingScore(2.f, 1.f, {20.f, 10.f}, {20.f, 10.f}, {0.f, 0.f}, {40.f, 20.f}, 0.1f,
                          0.f),
              1.f, 1e-6);
  // Size doubled (sqrt area ratio 2), same aspect: p = exp(-k (2 - 1)).
  EXPECT_NEAR(TrackingScore(1.f, 1.f, {40.f, 20.f}, {20.f, 10.f}, {0.f, 0.f}, {40.f, 20.f}, 0.5f,
                          0.f),
              std::exp(-0.5f), 1e-6);
  // Aspect 2 -> 1 with the same area: ratio 2 on r, 1 on s.
  EXPECT_NEAR(TrackingScore(1.f, 1.f, {20.f, 20.f}, {20.f * std::sqrt(2.f), 20.f / std::sqrt(2.f)},
                            {0.f, 0.f}, {40.f, 20.f}, 0.5f, 0.f),
              std::exp(-0.5f), 1e-5);
  // Displacement of a quarter window in x: hann(0.25) = 0.5; a half window: 0.
  EXPECT_NEAR(TrackingScore(0.f, 1.f, {20.f, 10.f}, {20.f, 10.f}, {10.f, 0.f}, {40.f, 20.f}, 0.1f,
                          1.f),
              0.5f, 1e-6);
  EXPECT_NEAR(TrackingScore(0.f, 1.f, {20.f, 10.f}, {20.f, 10.f}, {20.f, 0.f}, {40.f, 20.f}, 0.1f,
                          1.f),
              0.f, 1e-6);
}

TEST(TemplateCountTest, FallsAsApceRises) {
  // s = 1 / (1 + exp(slope (ratio - center))): at the centre s = 0.5, so 1 + round(3 x 0.5) = 3.
  EXPECT_EQ(TemplateCount(0.5f, 4, 0.5f, 12.f), 3);
  EXPECT_EQ(TemplateCount(1.0f, 4, 0.5f, 12.f), 1);   // s = 0.0025: only H_t
  EXPECT_EQ(TemplateCount(0.0f, 4, 0.5f, 12.f), 4);   // s = 0.9975: all of them
  EXPECT_EQ(TemplateCount(0.0f, 1, 0.5f, 12.f), 1);   // memory disabled
  EXPECT_EQ(TemplateCount(0.0f, 10, 0.5f, 12.f), 10);
  int previous = 100;
  for (float r = 0.f; r <= 1.5f; r += 0.05f) {
    const int n = TemplateCount(r, 10, 0.5f, 12.f);
    EXPECT_LE(n, previous) << "ratio " << r;
    previous = n;
  }
}

TEST(SelectTemplatesTest, InitialPlusTheBestOfEachSegment) {
  // Memory: [0] initial, then 1..8 stored, 9 the newest (never chosen).
  const std::vector<float> scores = {1.f, 0.7f, 0.9f, 0.65f, 0.8f, 0.75f, 0.95f, 0.61f, 0.62f,
                                     0.99f};
  // 3 templates: candidates 1..8 in 2 segments [1..4] and [5..8]: best 2 (0.9) and 6 (0.95).
  EXPECT_EQ(SelectTemplates(scores, 3), (std::vector<int>{0, 2, 6}));
  // 5 templates: segments [1,2] [3,4] [5,6] [7,8]: 2, 4, 6, 8.
  EXPECT_EQ(SelectTemplates(scores, 5), (std::vector<int>{0, 2, 4, 6, 8}));
  // 1: the initial one alone.
  EXPECT_EQ(SelectTemplates(scores, 1), (std::vector<int>{0}));
  // More templates than candidates: one per candidate, never the newest.
  const std::vector<float> small = {1.f, 0.7f, 0.8f, 0.9f};
  EXPECT_EQ(SelectTemplates(small, 10), (std::vector<int>{0, 1, 2}));
  // Only the initial template and one newest: the initial alone.
  EXPECT_EQ(SelectTemplates(std::vector<float>{1.f, 0.9f}, 4), (std::vector<int>{0}));
  EXPECT_TRUE(SelectTemplates(std::vector<float>{}, 3).empty());
  // Ties go to the newer template.
  const std::vector<float> ties = {1.f, 0.7f, 0.7f, 0.5f};
  EXPECT_EQ(SelectTemplates(ties, 2), (std::vector<int>{0, 2}));
}

}  // namespace
}  // namespace wingman::longterm
