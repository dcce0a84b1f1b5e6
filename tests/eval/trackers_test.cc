#include "bench/eval/trackers.h"

#include <gtest/gtest.h>

#include <iostream>

#include <opencv2/imgproc.hpp>
#include <string>

#include "service/sequence/metrics.h"
#include "tests/eval/test_sequence.h"

namespace wingman::eval {
namespace {

using testing::RenderFrame;
using testing::TargetBox;

constexpr int kFrames = 15;

TEST(TrackerAdapterTest, EveryKnownNameCreatesATrackerOfThatName) {
  for (const std::string& name : TrackerNames()) {
    absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter(name);
    if (name == "wingman-vulkan" && absl::IsUnavailable(tracker.status())) {
      std::cout << "no Vulkan device: " << tracker.status() << "\n";  // the clear error
      continue;
    }
    ASSERT_TRUE(tracker.ok()) << name << ": " << tracker.status();
    EXPECT_EQ((*tracker)->name(), name);
    EXPECT_TRUE(IsKnownTracker(name));
  }
}

TEST(TrackerAdapterTest, UnknownNameIsInvalidArgument) {
  EXPECT_FALSE(IsKnownTracker("goturn"));
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter("goturn");
  EXPECT_EQ(tracker.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(tracker.status().message().find("kcf"), std::string::npos)
      << "the error should list the known trackers: " << tracker.status();
}

TEST(TrackerAdapterTest, UpdateBeforeInitIsFailedPrecondition) {
  for (const char* name : {"csrt", "kcf", "mosse", "tld"}) {
    absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter(name);
    ASSERT_TRUE(tracker.ok());
    EXPECT_EQ((*tracker)->Update(RenderFrame(0)).status().code(),
              absl::StatusCode::kFailedPrecondition)
        << name;
  }
}

TEST(TrackerAdapterTest, OpenCvTrackersRejectDegenerateInitBox) {
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter("kcf");
  ASSERT_TRUE(tracker.ok());
  EXPECT_EQ((*tracker)->Init(RenderFrame(0), cv::Rect2f(10, 10, 0, 5)).code(),
            absl::StatusCode::kInvalidArgument);
}

// Tracks the synthetic square for kFrames frames; every frame should overlap the truth well.
void ExpectFollowsSquare(const std::string& name, int frame_type) {
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter(name);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  auto convert = [frame_type](const cv::Mat& bgr) {
    if (frame_type == CV_8UC3) return bgr;
    cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    if (frame_type == CV_16UC1) gray.convertTo(gray, CV_16U, 256.0);
    return gray;
  };
  ASSERT_TRUE((*tracker)->Init(convert(RenderFrame(0)), TargetBox(0)).ok());
  for (int i = 1; i < kFrames; ++i) {
    absl::StatusOr<TrackerOutput> out = (*tracker)->Update(convert(RenderFrame(i)));
    ASSERT_TRUE(out.ok()) << name << " frame " << i << ": " << out.status();
    ASSERT_TRUE(out->box.has_value()) << name << " lost the square at frame " << i;
    EXPECT_GT(out->confidence, 0.f) << name;
    EXPECT_GT(IoU(*out->box, TargetBox(i)), 0.5) << name << " frame " << i;
  }
}

TEST(TrackerAdapterTest, CsrtFollowsSquare) { ExpectFollowsSquare("csrt", CV_8UC3); }
TEST(TrackerAdapterTest, KcfFollowsSquare) { ExpectFollowsSquare("kcf", CV_8UC3); }
TEST(TrackerAdapterTest, MosseFollowsSquare) { ExpectFollowsSquare("mosse", CV_8UC3); }
TEST(TrackerAdapterTest, WingmanFollowsSquare) { ExpectFollowsSquare("wingman", CV_8UC3); }
TEST(TrackerAdapterTest, OpenCvTrackersAcceptGrayFrames) {
  ExpectFollowsSquare("kcf", CV_8UC1);
  ExpectFollowsSquare("csrt", CV_8UC1);
}
TEST(TrackerAdapterTest, OpenCvTrackersAccept16BitFrames) {
  ExpectFollowsSquare("kcf", CV_16UC1);
  ExpectFollowsSquare("mosse", CV_16UC1);
}

TEST(TrackerAdapterTest, TldRunsOnSquare) {
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> tracker = CreateTrackerAdapter("tld");
  ASSERT_TRUE(tracker.ok());
  ASSERT_TRUE((*tracker)->Init(RenderFrame(0), TargetBox(0)).ok());
  for (int i = 1; i < 5; ++i) {
    EXPECT_TRUE((*tracker)->Update(RenderFrame(i)).ok()) << "frame " << i;
  }
}

}  // namespace
}  // namespace wingman::eval
