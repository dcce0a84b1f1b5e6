// Tests of service/geometry: range/bearing against hand-computed cases (with and without
// distortion), frame transforms and propagated uncertainty, calibration files, follow-point
// selection with its fallbacks, and the vision/broadcast fusion rule.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core/persistence.hpp>
#include <string>

#include "service/geometry/camera.h"
#include "service/geometry/follow.h"
#include "service/geometry/range_bearing.h"

namespace wingman::geometry {
namespace {

CameraModel Pinhole() {
  CameraModel c;
  c.fx = 500.0;
  c.fy = 500.0;
  c.cx = 320.0;
  c.cy = 240.0;
  c.image_size = {640, 480};
  return c;
}

RangeBearingOptions Options(double target_size_m) {
  RangeBearingOptions o;
  o.target_size_m = target_size_m;
  o.smoothing_frames = 1;
  return o;
}

// The OpenCV radial model with k1 only: normalized (x, y) -> pixel.
cv::Point2d DistortK1(const CameraModel& c, double k1, double x, double y) {
  const double f = 1.0 + k1 * (x * x + y * y);
  return {c.cx + c.fx * x * f, c.cy + c.fy * y * f};
}

TEST(RangeBearingTest, CenteredBoxGivesFocalTimesSizeOverPixels) {
  // d = f L / l = 500 * 0.5 / 50 = 5 m, on the optical axis.
  auto r = ComputeRangeBearing(Pinhole(), Options(0.5), {}, {295.0, 225.0, 50.0, 30.0}, 5.0, 5.0,
                               false);
  ASSERT_TRUE(r.ok()) << r.status();
  auto depth = RawDepth(Pinhole(), Options(0.5), {295.0, 225.0, 50.0, 30.0});
  ASSERT_TRUE(depth.ok());
  EXPECT_NEAR(*depth, 5.0, 1e-12);
  EXPECT_NEAR(r->range_m, 5.0, 1e-12);
  EXPECT_NEAR(r->azimuth_rad, 0.0, 1e-12);
  EXPECT_NEAR(r->elevation_rad, 0.0, 1e-12);
  EXPECT_NEAR(r->position_camera.z(), 5.0, 1e-12);
}

TEST(RangeBearingTest, OffAxisBoxSignsAndPosition) {
  // Center (420, 190): x_n = 0.2 (right), y_n = -0.1 (above). l = 25 px -> l_n = 0.05,
  // z = 0.5 / 0.05 = 10 m, P = (2, -1, 10), range = sqrt(105).
  RangeBearingEstimator est(Pinhole(), Options(0.5), {});
  auto r = est.Update({407.5, 180.0, 25.0, 20.0}, false);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->depth_m, 10.0, 1e-9);
  EXPECT_NEAR(r->azimuth_rad, std::atan(0.2), 1e-12);
  EXPECT_NEAR(r->elevation_rad, std::atan(0.1), 1e-12);
  EXPECT_GT(r->azimuth_rad, 0.0);    // right of the axis
  EXPECT_GT(r->elevation_rad, 0.0);  // above the axis
  EXPECT_NEAR(r->position_camera.x(), 2.0, 1e-9);
  EXPECT_NEAR(r->position_camera.y(), -1.0, 1e-9);
  EXPECT_NEAR(r->position_camera.z(), 10.0, 1e-9);
  EXPECT_NEAR(r->range_m, std::sqrt(105.0), 1e-9);
}

TEST(RangeBearingTest, SizeReferenceChoosesTheDimension) {
  CameraModel c = Pinhole();
  c.fy = 400.0;  // non-square pixels
  const cv::Rect2d box(300.0, 220.0, 40.0, 40.0);  // l_n: width 0.08, height 0.1
  RangeBearingOptions o = Options(1.0);
  o.size_reference = SizeReference::kWidth;
  EXPECT_NEAR(*RawDepth(c, o, box), 12.5, 1e-9);
  o.size_reference = SizeReference::kHeight;
  EXPECT_NEAR(*RawDepth(c, o, box), 10.0, 1e-9);
  o.size_reference = SizeReference::kLargerSide;
  EXPECT_NEAR(*RawDepth(c, o, box), 10.0, 1e-9);
  // Area: l_n = sqrt(0.08 x 0.1); with L = 1 the depth is 1 / sqrt(0.008).
  o.size_reference = SizeReference::kArea;
  EXPECT_NEAR(*RawDepth(c, o, box), 1.0 / std::sqrt(0.008), 1e-9);
}

TEST(RangeBearingTest, BearingIsTakenAfterUndistortion) {
  CameraModel c = Pinhole();
  const double k1 = -0.2;
  c.distortion = {k1, 0.0, 0.0, 0.0, 0.0};
  const cv::Point2d px = DistortK1(c, k1, 0.3, -0.2);
  const cv::Rect2d box(px.x - 10.0, px.y - 8.0, 20.0, 16.0);
  auto r = ComputeRangeBearing(c, Options(0.5), {}, box, 4.0, 4.0, false);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->normalized.x, 0.3, 1e-4);
  EXPECT_NEAR(r->normalized.y, -0.2, 1e-4);
  EXPECT_NEAR(r->azimuth_rad, std::atan(0.3), 1e-4);
  EXPECT_NEAR(r->elevation_rad, std::atan(0.2), 1e-4);
  // Without undistortion the azimuth would be atan(0.3 * 0.974): off by more than 0.005 rad.
  EXPECT_GT(std::abs(std::atan(0.3 * 0.974) - std::atan(0.3)), 0.005);
}

TEST(RangeBearingTest, SizeIsMeasuredAfterUndistortion) {
  CameraModel c = Pinhole();
  const double k1 = -0.2;
  c.distortion = {k1, 0.0, 0.0, 0.0};
  // Edges at normalized x = -0.2 and +0.2 on the axis: l_n = 0.4, so z = 2 / 0.4 = 5 m.
  const cv::Point2d left = DistortK1(c, k1, -0.2, 0.0);
  const cv::Point2d right = DistortK1(c, k1, 0.2, 0.0);
  const cv::Rect2d box(left.x, c.cy - 20.0, right.x - left.x, 40.0);
  RangeBearingOptions o = Options(2.0);
  o.size_reference = SizeReference::kWidth;
  auto d = RawDepth(c, o, box);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_NEAR(*d, 5.0, 5e-4);
  // The distorted width (0.4 * 0.992) would say 5.04 m.
  EXPECT_GT(std::abs(2.0 / (box.width / c.fx) - 5.0), 0.03);
}

TEST(RangeBearingTest, MedianSmoothingRejectsAnOutlier) {
  RangeBearingOptions o = Options(0.5);
  o.smoothing_frames = 5;
  RangeBearingEstimator est(Pinhole(), o, {});
  const cv::Rect2d near(295.0, 225.0, 50.0, 30.0);  // 5 m
  const cv::Rect2d far(307.5, 232.5, 25.0, 15.0);   // 10 m
  for (const auto& b : {near, near, far, near}) ASSERT_TRUE(est.Update(b, false).ok());
  auto r = est.Update(far, false);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->depth_m, 5.0, 1e-9);
  EXPECT_NEAR(r->raw_range_m, 10.0, 1e-9);
  est.Reset();
  r = est.Update(far, false);
  EXPECT_NEAR(r->depth_m, 10.0, 1e-9);
}

TEST(RangeBearingTest, UncertaintyPropagatesFromPixelSigmas) {
  // On the axis at 5 m with l = 50 px: sigma_z = 5 * 2 / 50 = 0.2 m; sigma_x = 5 * 1 / 500.
  RangeBearingOptions o = Options(0.5);
  o.size_sigma_frac = 0.0;  // the pixels alone (the relative part: below)
  RangeBearingEstimator est(Pinhole(), o, {});
  auto r = est.Update({295.0, 225.0, 50.0, 30.0}, false);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->range_sigma_m, 0.2, 1e-9);
  EXPECT_NEAR(r->azimuth_sigma_rad, 0.002, 1e-12);
  EXPECT_NEAR(r->elevation_sigma_rad, 0.002, 1e-12);
  EXPECT_NEAR(r->covariance_camera(0, 0), 1e-4, 1e-12);
  EXPECT_NEAR(r->covariance_camera(1, 1), 1e-4, 1e-12);
  EXPECT_NEAR(r->covariance_camera(2, 2), 0.04, 1e-12);
  EXPECT_NEAR(r->covariance_camera(0, 2), 0.0, 1e-12);
  auto u = est.Update({295.0, 225.0, 50.0, 30.0}, true);
  EXPECT_NEAR(u->range_sigma_m, 0.4, 1e-9);
}

// The size's relative sigma (default 0.04) joins the pixels' in quadrature, both doubled while
// uncertain: 50 px -> sqrt(0.04^2 + 0.04^2) of 5 m; 200 px (1.25 m) -> sqrt(0.01^2 + 0.04^2).
TEST(RangeBearingTest, SizeSigmaHasARelativePart) {
  RangeBearingEstimator est(Pinhole(), Options(0.5), {});
  EXPECT_DOUBLE_EQ(RangeBearingOptions{}.size_sigma_frac, 0.04);
  auto r = est.Update({295.0, 225.0, 50.0, 30.0}, false);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->range_sigma_m, 5.0 * std::hypot(0.04, 0.04), 1e-9);
  auto u = est.Update({295.0, 225.0, 50.0, 30.0}, true);
  EXPECT_NEAR(u->range_sigma_m, 5.0 * std::hypot(0.08, 0.08), 1e-9);
  auto big = est.Update({220.0, 180.0, 200.0, 120.0}, false);
  ASSERT_TRUE(big.ok());
  EXPECT_NEAR(big->raw_range_m, 1.25, 1e-9);
  EXPECT_NEAR(big->range_sigma_m / big->range_m, std::hypot(0.01, 0.04), 1e-9);
  RangeBearingOptions bad = Options(0.5);
  bad.size_sigma_frac = -0.01;
  EXPECT_NE(bad.Validate().message().find("size_sigma_frac"), std::string::npos);
  bad.size_sigma_frac = std::nan("");
  EXPECT_FALSE(bad.Validate().ok());
}

// The tracker's relative size uncertainty s (after a re-acquisition that took the size anew)
// adds to the pixel one in quadrature: 50 px, 2 px sigma -> 0.04; with s = 0.3 the relative depth
// sigma is sqrt(0.04^2 + 0.3^2) at z = 5 m on the axis, the covariance's z variance its square.
TEST(RangeBearingTest, TrackerSizeUncertaintyAddsInQuadrature) {
  RangeBearingOptions o = Options(0.5);
  o.smoothing_frames = 3;
  o.size_sigma_frac = 0.0;
  RangeBearingEstimator est(Pinhole(), o, {});
  auto r = est.Update({295.0, 225.0, 50.0, 30.0}, false, 0.3);
  ASSERT_TRUE(r.ok()) << r.status();
  const double rel = std::sqrt(0.04 * 0.04 + 0.3 * 0.3);
  EXPECT_NEAR(r->range_sigma_m, 5.0 * rel, 1e-9);
  EXPECT_NEAR(r->covariance_camera(2, 2), 25.0 * rel * rel, 1e-9);
  EXPECT_NEAR(r->azimuth_sigma_rad, 0.002, 1e-12);  // the bearing does not depend on the size
  // Uncertain doubles only the pixel part.
  auto u = est.Update({295.0, 225.0, 50.0, 30.0}, true, 0.3);
  ASSERT_TRUE(u.ok());
  EXPECT_NEAR(u->range_sigma_m, 5.0 * std::sqrt(0.08 * 0.08 + 0.3 * 0.3), 1e-9);
  // A bad s is refused before the depth history moves: were the three 2.5 m depths kept, the
  // median of the last three would be 2.5 m.
  for (double bad : {-0.1, std::nan(""), std::numeric_limits<double>::infinity()}) {
    auto b = est.Update({295.0, 225.0, 100.0, 60.0}, false, bad);
    ASSERT_FALSE(b.ok());
    EXPECT_EQ(b.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(b.status().message().find("size_sigma_rel"), std::string::npos);
  }
  auto again = est.Update({295.0, 225.0, 50.0, 30.0}, false);
  ASSERT_TRUE(again.ok());
  EXPECT_NEAR(again->depth_m, 5.0, 1e-9);
  EXPECT_NEAR(again->range_sigma_m, 0.2, 1e-9);
  EXPECT_FALSE(ComputeRangeBearing(Pinhole(), Options(0.5), {}, {295.0, 225.0, 50.0, 30.0}, 5.0,
                                   5.0, false, -1.0)
                   .ok());
}

TEST(RangeBearingTest, CameraToBodyTransformMovesPositionAndCovariance) {
  // q = (0.5, 0.5, 0.5, 0.5): camera x -> body y, camera y -> body z, camera z -> body x.
  auto t = MakeTransform(0.5, 0.5, 0.5, 0.5, 0.1, 0.0, 0.0);
  ASSERT_TRUE(t.ok());
  RangeBearingEstimator est(Pinhole(), Options(0.5), *t);
  auto r = est.Update({407.5, 180.0, 25.0, 20.0}, false);  // P_cam = (2, -1, 10)
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->position_body.x(), 10.1, 1e-9);
  EXPECT_NEAR(r->position_body.y(), 2.0, 1e-9);
  EXPECT_NEAR(r->position_body.z(), -1.0, 1e-9);
  EXPECT_NEAR(r->covariance_body(0, 0), r->covariance_camera(2, 2), 1e-12);
  EXPECT_NEAR(r->covariance_body(1, 1), r->covariance_camera(0, 0), 1e-12);
  EXPECT_NEAR(r->covariance_body(0, 1), r->covariance_camera(2, 0), 1e-12);
}

TEST(RangeBearingTest, BadInputsAreInvalidArgument) {
  EXPECT_EQ(Options(std::nan("")).Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Options(-1.0).Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Options(0.3).Validate().ok());
  CameraModel c = Pinhole();
  c.fx = std::nan("");
  EXPECT_EQ(c.Validate().code(), absl::StatusCode::kInvalidArgument);
  c = Pinhole();
  c.fy = -2.0;
  EXPECT_EQ(c.Validate().code(), absl::StatusCode::kInvalidArgument);
  c = Pinhole();
  c.distortion = {0.1, 0.2, 0.3};
  EXPECT_EQ(c.Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RawDepth(Pinhole(), Options(0.5), {10.0, 10.0, 0.0, 5.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(MakeTransform(std::nan(""), 0, 0, 0, 0, 0, 0).ok());
}

class CalibrationTest : public ::testing::Test {
 protected:
  std::string Path(const std::string& name) {
    auto dir = std::filesystem::temp_directory_path() /
               ("wingman_geometry_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    return (dir / name).string();
  }
};

TEST_F(CalibrationTest, ReadsOpenCvFileStorage) {
  const std::string path = Path("calib.yaml");
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(600, 0, 330, 0, 610, 250, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 1, 5>(-0.1, 0.01, 0, 0, 0));
    fs << "image_width" << 640 << "image_height" << 480 << "target_size_m" << 0.45;
  }
  auto c = LoadCalibration(path);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_DOUBLE_EQ(c->camera.fx, 600.0);
  EXPECT_DOUBLE_EQ(c->camera.fy, 610.0);
  EXPECT_DOUBLE_EQ(c->camera.cx, 330.0);
  EXPECT_DOUBLE_EQ(c->camera.cy, 250.0);
  ASSERT_EQ(c->camera.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(c->camera.distortion[0], -0.1);
  EXPECT_EQ(c->camera.image_size, cv::Size(640, 480));
  EXPECT_DOUBLE_EQ(c->target_size_m, 0.45);
}

TEST_F(CalibrationTest, ReadsRosCameraInfo) {
  const std::string path = Path("camera_info.yaml");
  std::ofstream(path) << "image_width: 752\nimage_height: 480\ncamera_name: follower\n"
                         "camera_matrix:\n  rows: 3\n  cols: 3\n"
                         "  data: [450.0, 0.0, 376.0, 0.0, 451.0, 240.0, 0.0, 0.0, 1.0]\n"
                         "distortion_model: plumb_bob\ndistortion_coefficients:\n"
                         "  rows: 1\n  cols: 5\n  data: [-0.28, 0.07, 0.0002, 0.00002, 0.0]\n";
  auto c = LoadCalibration(path);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_DOUBLE_EQ(c->camera.fx, 450.0);
  EXPECT_DOUBLE_EQ(c->camera.fy, 451.0);
  EXPECT_DOUBLE_EQ(c->camera.cx, 376.0);
  EXPECT_EQ(c->camera.distortion.size(), 5u);
  EXPECT_EQ(c->camera.image_size, cv::Size(752, 480));
  EXPECT_EQ(c->target_size_m, 0.0);
}

TEST_F(CalibrationTest, ReadsWidthHeightPoseAndRateAsWingmanSimWritesThem) {
  const std::string path = Path("sim_calib.yaml");
  {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(500, 0, 319.5, 0, 500, 239.5, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat(cv::Matx<double, 1, 5>(0, 0, 0, 0, 0));
    fs << "target_size_m" << std::vector<double>{0.6, 0.25} << "fps" << 30.0;
    // Camera z forward -> body x, camera x right -> body -y, camera y down -> body -z; 10 cm ahead.
    fs << "camera_to_body" << cv::Mat(cv::Matx44d(0, 0, 1, 0.1, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 1));
  }
  auto c = LoadCalibration(path);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_DOUBLE_EQ(c->target_width_m, 0.6);
  EXPECT_DOUBLE_EQ(c->target_height_m, 0.25);
  EXPECT_DOUBLE_EQ(c->target_size_m, 0.6);  // the larger side
  EXPECT_DOUBLE_EQ(CalibrationTargetSize(*c, SizeReference::kWidth), 0.6);
  EXPECT_DOUBLE_EQ(CalibrationTargetSize(*c, SizeReference::kHeight), 0.25);
  EXPECT_DOUBLE_EQ(CalibrationTargetSize(*c, SizeReference::kLargerSide), 0.6);
  EXPECT_DOUBLE_EQ(CalibrationTargetSize(*c, SizeReference::kArea), std::sqrt(0.6 * 0.25));
  EXPECT_DOUBLE_EQ(c->fps, 30.0);
  ASSERT_TRUE(c->has_camera_to_body);
  const Eigen::Vector3d forward = c->camera_to_body.Apply(Eigen::Vector3d(0, 0, 2));
  EXPECT_NEAR((forward - Eigen::Vector3d(2.1, 0, 0)).norm(), 0.0, 1e-12);
  const Eigen::Vector3d right = c->camera_to_body.Apply(Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR((right - Eigen::Vector3d(0.1, -1, 0)).norm(), 0.0, 1e-12);

  const std::string bad = Path("bad_pose.yaml");
  {
    cv::FileStorage fs(bad, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1));
    fs << "camera_to_body" << cv::Mat(cv::Matx44d(2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1));
  }
  auto b = LoadCalibration(bad);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(b.status().message().find("camera_to_body"), std::string::npos) << b.status();
  const std::string three = Path("three_sizes.yaml");
  {
    cv::FileStorage fs(three, cv::FileStorage::WRITE);
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1));
    fs << "target_size_m" << std::vector<double>{0.6, 0.25, 0.1};
  }
  EXPECT_EQ(LoadCalibration(three).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(CameraModelTest, ProjectInvertsNormalize) {
  CameraModel cam;
  cam.fx = 500;
  cam.fy = 520;
  cam.cx = 320;
  cam.cy = 240;
  const cv::Point2d p = cam.Project(Eigen::Vector3d(0.5, -0.2, 5.0));
  EXPECT_NEAR(p.x, 320 + 500 * 0.1, 1e-9);
  EXPECT_NEAR(p.y, 240 - 520 * 0.04, 1e-9);
  cam.distortion = {-0.2, 0.05, 0.001, -0.001, 0};
  const cv::Point2d q = cam.Project(Eigen::Vector3d(1.0, 0.6, 4.0));
  const cv::Point2d n = cam.Normalize(q);
  EXPECT_NEAR(n.x, 0.25, 1e-6);
  EXPECT_NEAR(n.y, 0.15, 1e-6);
}

TEST(HandOverTest, ProjectsTheBoxThroughTheThreeDEstimate) {
  CameraModel day;
  day.fx = day.fy = 500;
  day.cx = 320;
  day.cy = 240;
  day.image_size = {640, 480};
  // A box centered at (370, 240), 50 x 20 px at depth 5 m: the target is 0.5 x 0.2 m, 0.5 m right.
  const cv::Rect2d box(345, 230, 50, 20);
  const RigidTransform identity;
  auto same = HandOverBox(day, identity, day, identity, box, 5.0);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_NEAR(same->x, box.x, 1e-9);
  EXPECT_NEAR(same->y, box.y, 1e-9);
  EXPECT_NEAR(same->width, box.width, 1e-9);
  EXPECT_NEAR(same->height, box.height, 1e-9);

  // A thermal camera with half the focal length, mounted 0.5 m to the right of the day camera
  // (its own center at (160, 120)): the target is straight ahead of it at 5 m.
  CameraModel thermal;
  thermal.fx = thermal.fy = 250;
  thermal.cx = 160;
  thermal.cy = 120;
  thermal.image_size = {320, 240};
  RigidTransform right_of_day;
  right_of_day.translation = Eigen::Vector3d(0.5, 0, 0);
  auto t = HandOverBox(day, identity, thermal, right_of_day, box, 5.0);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_NEAR(t->x + t->width / 2, 160.0, 1e-9);
  EXPECT_NEAR(t->y + t->height / 2, 120.0, 1e-9);
  EXPECT_NEAR(t->width, 25.0, 1e-9);   // 250 * 0.5 / 5
  EXPECT_NEAR(t->height, 10.0, 1e-9);  // 250 * 0.2 / 5

  // Behind the other camera, or outside its image: FAILED_PRECONDITION.
  RigidTransform ahead;
  ahead.translation = Eigen::Vector3d(0, 0, 6.0);
  EXPECT_EQ(HandOverBox(day, identity, thermal, ahead, box, 5.0).status().code(),
            absl::StatusCode::kFailedPrecondition);
  RigidTransform far_left;
  far_left.translation = Eigen::Vector3d(-10.0, 0, 0);
  EXPECT_EQ(HandOverBox(day, identity, thermal, far_left, box, 5.0).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(HandOverBox(day, identity, thermal, identity, box, -1.0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(CalibrationTest, MissingFileAndMissingEntries) {
  EXPECT_EQ(LoadCalibration("/nonexistent/calib.yaml").status().code(),
            absl::StatusCode::kNotFound);
  const std::string path = Path("empty.yaml");
  std::ofstream(path) << "%YAML:1.0\nimage_width: 640\n";
  auto c = LoadCalibration(path);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("camera_matrix"), std::string::npos) << c.status();
}

TEST(FollowTest, PicksTheMostRecentPositionBeyondTheSafetyDistance) {
  LeaderTrajectory traj({});
  for (int i = 0; i <= 10; ++i) traj.Add(i * 1'000'000'000LL, Eigen::Vector3d(i, 0, 0));
  const FollowPoint p = traj.Select({10, 0, 0}, {5, 0, 0});
  EXPECT_EQ(p.selection, WaypointSelection::kTrajectory);
  EXPECT_NEAR((p.waypoint - Eigen::Vector3d(7, 0, 0)).norm(), 0.0, 1e-12);
}

TEST(FollowTest, FallsBackAlongTheDirectionOfMotion) {
  LeaderTrajectory traj({});
  traj.Add(0, {0, 0, 0});
  traj.Add(1, {0, 0.5, 0});
  traj.Add(2, {0, 1, 0});
  const FollowPoint p = traj.Select({0, 1, 0}, {5, 5, 5});
  EXPECT_EQ(p.selection, WaypointSelection::kMotionFallback);
  EXPECT_NEAR((p.waypoint - Eigen::Vector3d(0, -2, 0)).norm(), 0.0, 1e-12);
}

TEST(FollowTest, HoldsAtTheSafetyDistanceWithoutMotion) {
  LeaderTrajectory traj({});
  traj.Add(0, {0, 0, 0});
  const FollowPoint p = traj.Select({0, 0, 0}, {0, 4, 0});
  EXPECT_EQ(p.selection, WaypointSelection::kHoldFallback);
  EXPECT_NEAR((p.waypoint - Eigen::Vector3d(0, 3, 0)).norm(), 0.0, 1e-12);
}

TEST(FollowTest, ForgetsOldPositionsAndIgnoresOutOfOrderOnes) {
  FollowOptions o;
  o.trajectory_horizon_s = 2.0;
  LeaderTrajectory traj(o);
  for (int i = 0; i <= 10; ++i) traj.Add(i * 1'000'000'000LL, Eigen::Vector3d(i, 0, 0));
  EXPECT_EQ(traj.size(), 3);  // t = 8, 9, 10 s
  traj.Add(5'000'000'000LL, {100, 0, 0});
  EXPECT_EQ(traj.size(), 3);
  // Only 8..10 remain, none 3 m from 10: the motion fallback.
  EXPECT_EQ(traj.Select({10, 0, 0}, {0, 0, 0}).selection, WaypointSelection::kMotionFallback);
}

TEST(FusionTest, BroadcastWinsBeyondTheTolerance) {
  const Eigen::Vector3d vision(0, 0, 0);
  const FusedLeader far = FuseLeader(vision, Eigen::Vector3d(1.0, 1.0, 0.0), 1.41);  // 1.414 m
  EXPECT_EQ(far.source, LeaderSource::kBroadcast);
  EXPECT_NEAR(far.difference_m, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(far.position.x(), 1.0, 1e-12);
  const FusedLeader near = FuseLeader(vision, Eigen::Vector3d(0.99, 0.99, 0.0), 1.41);  // 1.400
  EXPECT_EQ(near.source, LeaderSource::kVision);
  EXPECT_NEAR(near.position.x(), 0.0, 1e-12);
}

TEST(FusionTest, VisionLostUsesTheBroadcastAndNeitherGivesNone) {
  const FusedLeader b = FuseLeader(std::nullopt, Eigen::Vector3d(3, 4, 5), 1.41);
  EXPECT_EQ(b.source, LeaderSource::kBroadcast);
  EXPECT_EQ(b.difference_m, -1.0);
  EXPECT_EQ(FuseLeader(Eigen::Vector3d(1, 2, 3), std::nullopt, 1.41).source, LeaderSource::kVision);
  EXPECT_EQ(FuseLeader(std::nullopt, std::nullopt, 1.41).source, LeaderSource::kNone);
}

}  // namespace
}  // namespace wingman::geometry
