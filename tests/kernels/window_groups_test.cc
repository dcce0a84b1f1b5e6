// Grouping of windows that share features (kernels/window_groups.h) against hand-computed
// cases, and the CPU backend's shared-feature path against one window at a time.
#include "kernels/window_groups.h"
#include "tests/kernels/texture.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace wingman::kernels {
namespace {

TEST(WindowGroupsTest, ThreeByThreeBlocksOnTheCellGridFormOneUnion) {
  // Windows of 64x64 frame px over 16x16 cells: 4 frame px a cell. Centres 8 cells apart.
  std::vector<Window> w;
  for (int by = 0; by < 3; ++by) {
    for (int bx = 0; bx < 3; ++bx) {
      w.push_back({{100.f + 32.f * bx, 50.f + 32.f * by}, {64.f, 64.f}});
    }
  }
  const auto groups = GroupAlignedWindows(w, {16, 16});
  ASSERT_EQ(groups.size(), 1u);
  const WindowGroup& g = groups[0];
  EXPECT_EQ(g.members, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  // Union: 16 + 2 * 8 = 32 cells a side, 128 frame px, centred on the middle block.
  EXPECT_EQ(g.union_cells, cv::Size(32, 32));
  EXPECT_FLOAT_EQ(g.union_window.center.x, 132.f);
  EXPECT_FLOAT_EQ(g.union_window.center.y, 82.f);
  EXPECT_FLOAT_EQ(g.union_window.size.width, 128.f);
  EXPECT_FLOAT_EQ(g.union_window.size.height, 128.f);
  EXPECT_EQ(g.first_cell[0], cv::Point(0, 0));
  EXPECT_EQ(g.first_cell[1], cv::Point(8, 0));
  EXPECT_EQ(g.first_cell[5], cv::Point(16, 8));
  EXPECT_EQ(g.first_cell[8], cv::Point(16, 16));
}

TEST(WindowGroupsTest, MisalignedDifferentSizedAndDisjointWindowsStandAlone) {
  std::vector<Window> w = {
      {{100.f, 100.f}, {64.f, 64.f}},
      {{102.f, 100.f}, {64.f, 64.f}},    // half a cell off: its own
      {{108.f, 100.f}, {64.f, 48.f}},    // another size: its own
      {{400.f, 100.f}, {64.f, 64.f}},    // aligned, but no overlap with the first: no sharing
      {{116.f, 96.f}, {64.f, 64.f}},     // 4 and -1 cells from the first: joins it
  };
  const auto groups = GroupAlignedWindows(w, {16, 16});
  ASSERT_EQ(groups.size(), 4u);
  EXPECT_EQ(groups[0].members, (std::vector<int>{0, 4}));
  EXPECT_EQ(groups[0].union_cells, cv::Size(20, 17));
  EXPECT_EQ(groups[0].first_cell[0], cv::Point(0, 1));
  EXPECT_EQ(groups[0].first_cell[1], cv::Point(4, 0));
  EXPECT_FLOAT_EQ(groups[0].union_window.center.x, 108.f);
  EXPECT_FLOAT_EQ(groups[0].union_window.center.y, 98.f);
  EXPECT_EQ(groups[1].members, (std::vector<int>{1}));
  EXPECT_EQ(groups[2].members, (std::vector<int>{2}));
  EXPECT_EQ(groups[3].members, (std::vector<int>{3}));
  EXPECT_EQ(groups[3].union_cells, cv::Size(16, 16));
}

TEST(WindowGroupsTest, UnionsAreBoundedPerSide) {
  std::vector<Window> w = {{{100.f, 100.f}, {64.f, 64.f}}, {{100.f + 4.f * 40, 100.f}, {64.f, 64.f}}};
  // 16 + 40 cells > 50: two windows on their own.
  const auto groups = GroupAlignedWindows(w, {16, 16}, 50);
  ASSERT_EQ(groups.size(), 2u);
  EXPECT_EQ(groups[0].union_cells, cv::Size(16, 16));
}

using testing::Texture;

// A 5x5 block search in one call gives what the 25 windows give one at a time, with and without
// Staple's histograms, gray and colour, decimated or not. The cells cut from the union map equal
// those of each window's own patch except along the window's edge, where fHOG's normalization
// ring sees the real neighbouring pixels instead of the patch's replicated border (the cosine
// window keeps that effect small: below 1 % in PSR/APCE, a few thousandths of a cell in the shift
// of any block with a real peak).
TEST(SharedFeaturesTest, BlockSearchBatchEqualsOneWindowAtATime) {
  struct Case {
    int type;
    float histogram_weight;
    float window_px;  // 64: no decimation (16 cells x 4 px); 160: decimation 2
  };
  for (const Case& c : {Case{CV_8UC1, 0.f, 64.f}, Case{CV_8UC3, 0.3f, 64.f}, Case{CV_8UC1, 0.f, 160.f}}) {
    SCOPED_TRACE(::testing::Message() << "type " << c.type << " hist " << c.histogram_weight
                                    << " window " << c.window_px);
    auto backend = CreateBackend({"cpu"});
    ASSERT_TRUE(backend.ok());
    Backend& b = **backend;
    const Frame frame = FrameOf(Texture(640, 480, 9, c.type), 31);
    TranslationSpec spec;
    spec.cells = {16, 16};
    spec.histogram_weight = c.histogram_weight;
    spec.target_cells = {6.f, 6.f};
    auto id = b.CreateTranslationModel(spec);
    ASSERT_TRUE(id.ok());
    const cv::Size2f size(c.window_px, c.window_px);
    const TranslationUpdateRequest train{*id, {{320.f, 240.f}, size}, 1.f};
    ASSERT_TRUE(b.UpdateTranslation(frame, {&train, 1}).ok());
    // 5x5 blocks 6 cells apart (a cell is window_px / 16 frame px), around (300, 250).
    const float cell = c.window_px / 16.f;
    std::vector<TranslationDetectRequest> blocks;
    std::vector<Window> windows;
    for (int by = -2; by <= 2; ++by) {
      for (int bx = -2; bx <= 2; ++bx) {
        blocks.push_back({*id, {{300.f + 6 * cell * bx, 250.f + 6 * cell * by}, size}, false});
        windows.push_back(blocks.back().window);
      }
    }
    ASSERT_EQ(GroupAlignedWindows(windows, spec.cells).size(), 1u);  // the shared path runs
    std::vector<TranslationDetectResult> batch;
    ASSERT_TRUE(b.DetectTranslation(frame, blocks, &batch).ok());
    for (size_t i = 0; i < blocks.size(); ++i) {
      std::vector<TranslationDetectResult> one;
      ASSERT_TRUE(b.DetectTranslation(frame, {&blocks[i], 1}, &one).ok());
      // A block that could be a re-detection candidate (PSR > 6) agrees to 0.01 cell (0.001
      // measured). A background block's peak is low and flat, its sub-cell fit ill-conditioned:
      // one of the 75 (PSR 5.05, peak 0.20) moves 0.11 cell.
      const double shift_tolerance = one[0].psr > 6.f ? 0.01 : 0.15;
      EXPECT_NEAR(batch[i].shift_cells.x, one[0].shift_cells.x, shift_tolerance) << i;
      EXPECT_NEAR(batch[i].shift_cells.y, one[0].shift_cells.y, shift_tolerance) << i;
      EXPECT_NEAR(batch[i].psr, one[0].psr, 0.01 * std::abs(one[0].psr)) << i;
      EXPECT_NEAR(batch[i].apce, one[0].apce, 0.01 * std::abs(one[0].apce)) << i;
      EXPECT_NEAR(batch[i].peak, one[0].peak, 0.01 * std::abs(one[0].peak)) << i;
    }
    // The middle block finds the trained window (320, 240), 20 px right and 10 px up of it.
    EXPECT_NEAR(batch[12].shift_cells.x, 20.f / cell, 0.25);
    EXPECT_NEAR(batch[12].shift_cells.y, -10.f / cell, 0.25);
  }
}

}  // namespace
}  // namespace wingman::kernels
