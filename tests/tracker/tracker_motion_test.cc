// Tracking on generated scenes with exact ground truth: a smooth random texture (the target)
// pasted with sub-pixel accuracy over another smooth random texture (the background), moving
// along a known path. Checks accuracy for every frame type, the scale estimate on a known
// growth, and robustness (finite results, no crash) for tiny boxes, boxes at and past the frame
// border, a target that runs into a corner, and a box almost as large as the frame.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "service/tracker/tracker.h"
#include "tests/tracker/scene.h"

namespace wingman {
namespace {

using test_scene::IoU;
using test_scene::Scene;
using test_scene::SmoothTexture;
using test_scene::TargetState;

double CenterError(const cv::Rect2f& a, const cv::Rect2f& b) {
  const cv::Point2f ca(a.x + 0.5f * a.width, a.y + 0.5f * a.height);
  const cv::Point2f cb(b.x + 0.5f * b.width, b.y + 0.5f * b.height);
  return cv::norm(ca - cb);
}

bool Finite(const TrackResult& r) {
  return std::isfinite(r.box.x) && std::isfinite(r.box.y) && std::isfinite(r.box.width) &&
         std::isfinite(r.box.height) && std::isfinite(r.center.x) && std::isfinite(r.center.y) &&
         std::isfinite(r.scale) && std::isfinite(r.psr) && std::isfinite(r.apce) &&
         std::isfinite(r.scale_psr) && std::isfinite(r.time_ms) && r.box.width > 0.f &&
         r.box.height > 0.f;
}

struct RunStats {
  double mean_iou = 0.0;
  double final_center_error = 0.0;
  double final_iou = 0.0;
  float final_scale = 1.f;
  int lost = 0;
  int frames = 0;
  std::vector<TrackResult> results;
};

// Initializes on frame 0's exact box and tracks frames 1..n-1 of `path`. Every result must be
// finite and the status OK; a lost frame counts IoU 0.
RunStats Track(const Scene& scene, const std::function<TargetState(int)>& path, int n,
               const TrackerOptions& options = TrackerOptions{}) {
  RunStats st;
  auto tracker = Tracker::Create(options);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return st;
  const absl::Status init = (*tracker)->Init(scene.Render(path(0), 0), scene.Box(path(0)));
  EXPECT_TRUE(init.ok()) << init;
  if (!init.ok()) return st;
  double iou_sum = 0.0;
  for (int i = 1; i < n; ++i) {
    const TargetState s = path(i);
    const auto r = (*tracker)->Update(scene.Render(s, i));
    EXPECT_TRUE(r.ok()) << "frame " << i << ": " << r.status();
    if (!r.ok()) return st;
    EXPECT_TRUE(Finite(*r)) << "frame " << i << " box " << r->box << " psr " << r->psr;
    const cv::Rect2f gt = scene.Box(s);
    const double iou = r->status == TrackStatus::kLost ? 0.0 : IoU(r->box, gt);
    iou_sum += iou;
    st.lost += r->status == TrackStatus::kLost;
    st.final_iou = iou;
    st.final_center_error = CenterError(r->box, gt);
    st.final_scale = r->scale;
    st.results.push_back(*r);
  }
  st.frames = n - 1;
  st.mean_iou = iou_sum / st.frames;
  return st;
}

std::string TypeName(int type) {
  switch (type) {
    case CV_8UC1:
      return "gray8";
    case CV_8UC3:
      return "bgr8";
    case CV_16UC1:
      return "thermal16";
  }
  return "other";
}

class MotionTest : public ::testing::TestWithParam<int> {};

INSTANTIATE_TEST_SUITE_P(FrameTypes, MotionTest, ::testing::Values(CV_8UC1, CV_8UC3, CV_16UC1),
                         [](const auto& param_info) { return TypeName(param_info.param); });

// A Lissajous path through a 320x240 frame, up to about 3 px/frame on each axis, never integer.
TEST_P(MotionTest, FollowsSmoothPath) {
  const Scene scene({320, 240}, {40.f, 30.f}, GetParam());
  auto path = [](int t) {
    return TargetState{{160.f + 80.f * std::sin(0.035f * t),
                        120.f + 55.f * std::sin(0.05f * t + 0.3f) - 55.f * std::sin(0.3f)},
                       1.f};
  };
  const RunStats st = Track(scene, path, 90);
  RecordProperty("mean_iou", std::to_string(st.mean_iou));
  EXPECT_GT(st.mean_iou, 0.7) << "lost " << st.lost << " of " << st.frames;
  EXPECT_LT(st.final_center_error, 3.0);
  EXPECT_EQ(st.lost, 0);
}

// Constant velocity with sub-pixel steps (2.3, -1.7 px/frame).
TEST_P(MotionTest, FollowsLinearSubpixelMotion) {
  const Scene scene({320, 240}, {36.f, 44.f}, GetParam(), 2);
  auto path = [](int t) { return TargetState{{70.3f + 2.3f * t, 180.6f - 1.7f * t}, 1.f}; };
  const RunStats st = Track(scene, path, 70);
  EXPECT_GT(st.mean_iou, 0.7) << "lost " << st.lost;
  EXPECT_LT(st.final_center_error, 3.0);
}

// Growth by 1.25x over 50 frames (about 0.45 %/frame) while drifting: the scale estimate must
// follow within 5 %.
TEST_P(MotionTest, FollowsScaleGrowth) {
  const Scene scene({320, 240}, {48.f, 36.f}, GetParam(), 3);
  auto path = [](int t) {
    return TargetState{{140.f + 0.7f * t, 110.f + 0.4f * t}, std::pow(1.25f, t / 50.f)};
  };
  const RunStats st = Track(scene, path, 51);
  EXPECT_NEAR(st.final_scale, 1.25f, 0.05f * 1.25f);
  EXPECT_GT(st.mean_iou, 0.7);
  EXPECT_LT(st.final_center_error, 3.0);
  // The estimate follows along the way, not only at the end.
  for (int t = 20; t < 50; t += 10) {
    const float truth = std::pow(1.25f, t / 50.f);
    EXPECT_NEAR(st.results[t - 1].scale / truth, 1.f, 0.05f) << "frame " << t;
  }
}

// Shrinking by 0.5 %/frame (to 0.78x over 50 frames).
TEST_P(MotionTest, FollowsScaleShrink) {
  const Scene scene({320, 240}, {56.f, 44.f}, GetParam(), 4);
  auto path = [](int t) {
    return TargetState{{170.f - 0.6f * t, 120.f + 0.3f * t},
                       std::pow(0.995f, static_cast<float>(t))};
  };
  const RunStats st = Track(scene, path, 51);
  const float truth = std::pow(0.995f, 50.f);
  EXPECT_NEAR(st.final_scale / truth, 1.f, 0.05f);
  EXPECT_GT(st.mean_iou, 0.7);
  EXPECT_LT(st.final_center_error, 3.0);
}

// A box almost as large as the frame: the tracker works at a downsampled resolution (the search
// window, about 995 px on a side, maps to 160 working px: one working px is about 6.2 frame px),
// so the center is held to 2 working px rather than 3 frame px. Measured: mean IoU 0.97, final
// center error about 9 px (the estimate lags the motion a little at this resolution).
TEST_P(MotionTest, VeryLargeBox) {
  const Scene scene({640, 480}, {600.f, 400.f}, GetParam(), 5);
  auto path = [](int t) { return TargetState{{320.f + 1.3f * t, 240.f - 0.9f * t}, 1.f}; };
  const RunStats st = Track(scene, path, 25);
  EXPECT_GT(st.mean_iou, 0.7);
  EXPECT_LT(st.final_center_error, 12.4);
  EXPECT_GT(st.final_iou, 0.8);
  EXPECT_EQ(st.lost, 0);
}

// Robustness cases: the results must be finite (Track checks every frame) and Update must not fail.
class EdgeCaseTest : public ::testing::TestWithParam<int> {};

INSTANTIATE_TEST_SUITE_P(FrameTypes, EdgeCaseTest, ::testing::Values(CV_8UC1, CV_8UC3, CV_16UC1),
                         [](const auto& param_info) { return TypeName(param_info.param); });

TEST_P(EdgeCaseTest, TinyBoxes) {
  for (const cv::Size2f size :
       {cv::Size2f(3.f, 3.f), cv::Size2f(6.f, 4.f), cv::Size2f(1.f, 1.f), cv::Size2f(2.5f, 7.f)}) {
    SCOPED_TRACE(::testing::Message() << "box " << size);
    const Scene scene({160, 120}, size, GetParam(), 6);
    auto path = [](int t) { return TargetState{{80.3f + 0.6f * t, 60.2f + 0.3f * t}, 1.f}; };
    const RunStats st = Track(scene, path, 20);
    EXPECT_EQ(st.frames, 19);
    for (const auto& r : st.results) {
      EXPECT_GE(r.scale, TrackerOptions{}.min_scale);
      EXPECT_LE(r.scale, TrackerOptions{}.max_scale);
    }
  }
}

// The box overlaps the frame (the tracker clamps the center to keep half a target inside).
void ExpectOverlapsFrame(const std::vector<TrackResult>& results, cv::Size frame) {
  const cv::Rect2f image(0.f, 0.f, static_cast<float>(frame.width),
                         static_cast<float>(frame.height));
  for (size_t i = 0; i < results.size(); ++i) {
    EXPECT_GT((results[i].box & image).area(), 0.f) << "frame " << i + 1 << " " << results[i].box;
  }
}

TEST_P(EdgeCaseTest, BoxPartlyPastTheBorder) {
  // Init at x = -5 (5 px outside), the target then moves into the frame.
  const Scene scene({320, 240}, {30.f, 26.f}, GetParam(), 7);
  auto path = [](int t) { return TargetState{{10.f + 1.1f * t, 120.f + 0.3f * t}, 1.f}; };
  ASSERT_FLOAT_EQ(scene.Box(path(0)).x, -5.f);
  const RunStats st = Track(scene, path, 30);
  EXPECT_EQ(st.frames, 29);
  ExpectOverlapsFrame(st.results, scene.frame_size());
  EXPECT_GT(st.mean_iou, 0.5);
}

TEST_P(EdgeCaseTest, BoxAtEveryBorder) {
  const cv::Size frame(200, 150);
  // Flush with, and partly past, each edge; the target stays put.
  const std::vector<cv::Point2f> centers = {
      {10.f, 75.f}, {190.f, 75.f},  {100.f, 8.f}, {100.f, 142.f},  // flush with an edge
      {3.f, 75.f},  {197.f, 75.f},  {100.f, 1.f}, {100.f, 149.f},  // mostly outside
      {0.5f, 0.5f}, {199.f, 149.f},                                // corners
  };
  for (const auto& c : centers) {
    SCOPED_TRACE(::testing::Message() << "center " << c);
    const Scene scene(frame, {20.f, 16.f}, GetParam(), 8);
    auto path = [c](int t) { return TargetState{{c.x + 0.1f * t, c.y}, 1.f}; };
    const RunStats st = Track(scene, path, 10);
    EXPECT_EQ(st.frames, 9);
    ExpectOverlapsFrame(st.results, frame);
  }
}

TEST_P(EdgeCaseTest, TargetRunsIntoTheCorner) {
  // From the middle to the top-left corner and 30 px beyond it, then it stays out of view.
  const Scene scene({240, 180}, {32.f, 24.f}, GetParam(), 9);
  auto path = [](int t) {
    const float u = std::min(1.f, t / 40.f);
    return TargetState{{120.f - u * 150.f, 90.f - u * 120.f}, 1.f};
  };
  const RunStats st = Track(scene, path, 60);
  EXPECT_EQ(st.frames, 59);
  ExpectOverlapsFrame(st.results, scene.frame_size());
}

TEST_P(EdgeCaseTest, VeryLargeBoxFillingTheFrame) {
  // The box is the whole frame, and then a bit larger than it.
  for (const cv::Size2f size : {cv::Size2f(640.f, 480.f), cv::Size2f(700.f, 520.f)}) {
    SCOPED_TRACE(::testing::Message() << "box " << size);
    const Scene scene({640, 480}, size, GetParam(), 10);
    auto path = [](int t) { return TargetState{{320.f + 0.5f * t, 240.f}, 1.f}; };
    const RunStats st = Track(scene, path, 6);
    EXPECT_EQ(st.frames, 5);
  }
}

}  // namespace
}  // namespace wingman
