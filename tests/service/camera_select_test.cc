// Day/thermal camera selection (service/daemon/camera_select.h): the illumination measure on
// hand-made images and the hysteresis state machine on hand-made illumination sequences.
#include "service/daemon/camera_select.h"

#include <gtest/gtest.h>

namespace wingman::daemon {
namespace {

TEST(IlluminationTest, MeanGrayLevelInEightBitUnits) {
  EXPECT_DOUBLE_EQ(Illumination(cv::Mat(10, 10, CV_8UC1, cv::Scalar(100))), 100.0);
  // BGR (10, 20, 30): luma 0.114 * 10 + 0.587 * 20 + 0.299 * 30 = 21.85.
  EXPECT_NEAR(Illumination(cv::Mat(4, 6, CV_8UC3, cv::Scalar(10, 20, 30))), 21.85, 1e-9);
  EXPECT_NEAR(Illumination(cv::Mat(4, 4, CV_16UC1, cv::Scalar(257 * 50))), 50.0, 1e-9);
  cv::Mat half(2, 2, CV_8UC1, cv::Scalar(0));
  half.row(0).setTo(200);
  EXPECT_DOUBLE_EQ(Illumination(half), 100.0);
  EXPECT_EQ(Illumination(cv::Mat()), 0.0);
}

TEST(CameraSelectorTest, SwitchesAfterTheHoldAndOnlyAcrossTheGap) {
  CameraSelectionOptions o;  // dark 40, bright 60, hold 15
  ASSERT_TRUE(o.Validate().ok());
  o.hold_frames = 3;
  CameraSelector s(o);
  EXPECT_EQ(s.active(), CameraSelector::Camera::kDay);
  // Two dark frames, then a lit one: the streak restarts, no switch.
  EXPECT_FALSE(s.ObserveDay(10));
  EXPECT_FALSE(s.ObserveDay(10));
  EXPECT_FALSE(s.ObserveDay(45));
  EXPECT_FALSE(s.ObserveDay(39));
  EXPECT_FALSE(s.ObserveDay(39));
  EXPECT_TRUE(s.ObserveDay(39));  // the third dark frame in a row
  EXPECT_EQ(s.active(), CameraSelector::Camera::kThermal);
  // Inside the gap (40..60) nothing moves it back, however long.
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(s.ObserveDay(i % 2 ? 41 : 59));
  EXPECT_EQ(s.active(), CameraSelector::Camera::kThermal);
  EXPECT_FALSE(s.ObserveDay(61));
  EXPECT_FALSE(s.ObserveDay(61));
  EXPECT_TRUE(s.ObserveDay(200));
  EXPECT_EQ(s.active(), CameraSelector::Camera::kDay);
  EXPECT_EQ(s.switches(), 2);
}

TEST(CameraSelectorTest, AFlickerAroundOneThresholdDoesNotFlap) {
  CameraSelectionOptions o;
  CameraSelector s(o);
  // Illumination alternating 35 / 65 every frame: never 15 frames in a row on one side.
  for (int i = 0; i < 300; ++i) EXPECT_FALSE(s.ObserveDay(i % 2 ? 35 : 65)) << i;
  EXPECT_EQ(s.switches(), 0);
}

TEST(CameraSelectorTest, BadOptionsNameTheField) {
  CameraSelectionOptions o;
  o.bright_threshold = 30;
  EXPECT_NE(o.Validate().message().find("bright_threshold"), std::string::npos);
  o = {};
  o.hold_frames = 0;
  EXPECT_NE(o.Validate().message().find("hold_frames"), std::string::npos);
  o = {};
  o.dark_threshold = -1;
  EXPECT_NE(o.Validate().message().find("dark_threshold"), std::string::npos);
}

}  // namespace
}  // namespace wingman::daemon
