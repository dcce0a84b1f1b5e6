// The simulator's geometry against hand computations: projection with and without distortion
// (and its inversion by cv::undistortPoints), range/azimuth/elevation conventions, rotations and
// the camera mounting, camera validation, and the flights' formation limits.
#include "service/sim/geometry.h"

#include <gtest/gtest.h>

#include <cmath>

#include "service/sim/flight.h"

namespace wingman::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

CameraModel Camera640() {
  CameraModel c;
  c.image_size = {640, 480};
  c.fx = 500;
  c.fy = 520;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

TEST(SimGeometryTest, ProjectsWithoutDistortionAsPinhole) {
  const CameraModel c = Camera640();
  // X/Z = 0.1, Y/Z = -0.05: u = 319.5 + 500 * 0.1, v = 239.5 - 520 * 0.05.
  const cv::Point2d p = ProjectPoint(c, {0.5, -0.25, 5});
  EXPECT_NEAR(p.x, 369.5, 1e-9);
  EXPECT_NEAR(p.y, 213.5, 1e-9);
  const cv::Point2d center = ProjectPoint(c, {0, 0, 7});
  EXPECT_NEAR(center.x, 319.5, 1e-12);
  EXPECT_NEAR(center.y, 239.5, 1e-12);
}

TEST(SimGeometryTest, ProjectsWithDistortionAsOpenCvModel) {
  CameraModel c = Camera640();
  c.distortion = {-0.2, 0.05, 0.001, -0.002, 0.01};
  // x = 0.2, y = 0.1 (point (0.8, 0.4, 4)); r^2 = 0.05, r^4 = 0.0025, r^6 = 0.000125:
  //   radial = 1 - 0.2 * 0.05 + 0.05 * 0.0025 + 0.01 * 0.000125 = 0.99012625
  //   x' = 0.2 * radial + 2 * 0.001 * 0.2 * 0.1 + (-0.002) * (0.05 + 2 * 0.04)
  //      = 0.19802525 + 0.00004 - 0.00026 = 0.19780525
  //   y' = 0.1 * radial + 0.001 * (0.05 + 2 * 0.01) + 2 * (-0.002) * 0.2 * 0.1
  //      = 0.099012625 + 0.00007 - 0.00008 = 0.099002625
  //   u = 500 x' + 319.5 = 418.402625, v = 520 y' + 239.5 = 290.981365
  const cv::Point2d p = ProjectPoint(c, {0.8, 0.4, 4});
  EXPECT_NEAR(p.x, 418.402625, 1e-6);
  EXPECT_NEAR(p.y, 290.981365, 1e-6);
  // cv::undistortPoints (the daemon's inverse) gives back the normalized point.
  const std::vector<cv::Point2d> n = UndistortToNormalized(c, {p});
  EXPECT_NEAR(n[0].x, 0.2, 1e-9);
  EXPECT_NEAR(n[0].y, 0.1, 1e-9);
}

TEST(SimGeometryTest, RangeAndBearingFollowTheConventions) {
  // Right and above the optical axis: azimuth > 0, elevation > 0.
  RangeBearing rb = RangeBearingOf({1, -1, 1});
  EXPECT_NEAR(rb.range_m, std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(rb.azimuth_rad, kPi / 4, 1e-12);
  EXPECT_NEAR(rb.elevation_rad, kPi / 4, 1e-12);
  // Left and below: atan(-2 / 4) and atan(-1 / 4).
  rb = RangeBearingOf({-2, 1, 4});
  EXPECT_NEAR(rb.range_m, std::sqrt(21.0), 1e-12);
  EXPECT_NEAR(rb.azimuth_rad, std::atan(-0.5), 1e-12);
  EXPECT_NEAR(rb.elevation_rad, std::atan(-0.25), 1e-12);
  const cv::Vec3d back = PointFromRangeBearing(rb);
  EXPECT_NEAR(cv::norm(back - cv::Vec3d(-2, 1, 4)), 0, 1e-12);
}

TEST(SimGeometryTest, RotationsRoundTrip) {
  const cv::Matx33d r = RotationFromYawPitchRoll(0.7, -0.3, 0.2);
  const cv::Vec3d ypr = YawPitchRollOf(r);
  EXPECT_NEAR(ypr[0], 0.7, 1e-12);
  EXPECT_NEAR(ypr[1], -0.3, 1e-12);
  EXPECT_NEAR(ypr[2], 0.2, 1e-12);
  // Yaw 90 degrees: body x points north; quaternion (cos 45, 0, 0, sin 45).
  const cv::Matx33d yaw90 = RotationFromYawPitchRoll(kPi / 2, 0, 0);
  EXPECT_NEAR(cv::norm(yaw90 * cv::Vec3d(1, 0, 0) - cv::Vec3d(0, 1, 0)), 0, 1e-12);
  const cv::Vec4d q = QuaternionOf(yaw90);
  EXPECT_NEAR(q[0], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q[3], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q[1], 0, 1e-12);
  // Positive pitch is nose down in FLU.
  EXPECT_LT((RotationFromYawPitchRoll(0, 0.2, 0) * cv::Vec3d(1, 0, 0))[2], 0);
}

TEST(SimGeometryTest, ForwardCameraLooksAlongBodyX) {
  const Pose cam = CameraToBody(0, {0.1, 0, 0});
  // Camera z = body x, camera x (right) = body -y, camera y (down) = body -z.
  EXPECT_NEAR(cv::norm(cam.rotation * cv::Vec3d(0, 0, 1) - cv::Vec3d(1, 0, 0)), 0, 1e-12);
  EXPECT_NEAR(cv::norm(cam.rotation * cv::Vec3d(1, 0, 0) - cv::Vec3d(0, -1, 0)), 0, 1e-12);
  EXPECT_NEAR(cv::norm(cam.rotation * cv::Vec3d(0, 1, 0) - cv::Vec3d(0, 0, -1)), 0, 1e-12);
  // Pitched up 10 degrees: the optical axis rises.
  const Pose up = CameraToBody(10 * kPi / 180, {0, 0, 0});
  const cv::Vec3d axis = up.rotation * cv::Vec3d(0, 0, 1);
  EXPECT_NEAR(axis[2], std::sin(10 * kPi / 180), 1e-12);
  EXPECT_GT(axis[0], 0.98);
}

TEST(SimGeometryTest, CameraValidationNamesTheProblem) {
  CameraModel c = Camera640();
  EXPECT_TRUE(c.Validate().ok());
  c.fx = -1;
  EXPECT_NE(c.Validate().message().find("fx"), std::string::npos);
  c = Camera640();
  c.cx = 700;
  EXPECT_NE(c.Validate().message().find("cx"), std::string::npos);
  c = Camera640();
  c.distortion = {-1.5, 0, 0, 0, 0};  // r (1 - 1.5 r^2) turns back at r = 0.47
  const absl::Status s = c.Validate();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("folds back"), std::string::npos) << s.message();
  c.distortion = {std::nan(""), 0, 0, 0, 0};
  EXPECT_FALSE(c.Validate().ok());
}

TEST(SimGeometryTest, MaxNormalizedRadiusLiesBeyondTheCorners) {
  CameraModel c = Camera640();
  c.fy = 500;
  // Corner (-0.5, -0.5): (320 / 500, 240 / 500) -> 0.8; 1.3x that.
  EXPECT_NEAR(c.MaxNormalizedRadius(), 1.3 * 0.8, 1e-3);
  c.distortion = {-0.2, 0, 0, 0, 0};  // barrel: the corners see farther out
  EXPECT_GT(c.MaxNormalizedRadius(), 1.3 * 0.8);
}

TEST(SimFlightTest, FormationStaysWithinTheRangeLimits) {
  for (FlightPath path :
       {FlightPath::kTandem, FlightPath::kOrbit, FlightPath::kZigzag, FlightPath::kClimb}) {
    FlightParams p;
    p.path = path;
    p.seed = 5;
    p.duration_s = 40;
    const Flight flight(p);
    double lo = 1e9, hi = 0;
    for (double t = 0; t <= p.duration_s; t += 0.1) {
      const FlightState s = flight.At(t);
      const double d = cv::norm(s.leader.position - s.follower.position);
      lo = std::min(lo, d);
      hi = std::max(hi, d);
      // The follower looks roughly at the leader (without the exit excursion).
      const cv::Vec3d to_leader = s.follower.ApplyInverse(s.leader.position);
      EXPECT_GT(to_leader[0], 0) << FlightPathName(path) << " t=" << t;
    }
    EXPECT_GE(lo, p.range_min_m - 1e-6) << FlightPathName(path);
    EXPECT_LE(hi, p.range_max_m + 1e-6) << FlightPathName(path);
    EXPECT_GT(hi - lo, 2.0) << FlightPathName(path) << ": the range should change";
  }
}

TEST(SimFlightTest, PathsParseByName) {
  EXPECT_EQ(*ParseFlightPath("orbit"), FlightPath::kOrbit);
  EXPECT_EQ(*ParseFlightPath("climb"), FlightPath::kClimb);
  const absl::StatusOr<FlightPath> bad = ParseFlightPath("loop");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("tandem"), std::string::npos);
}

TEST(SimFlightTest, SameSeedSameFlight) {
  FlightParams p;
  p.seed = 9;
  const Flight a(p), b(p);
  p.seed = 10;
  const Flight c(p);
  const FlightState sa = a.At(3.3), sb = b.At(3.3), sc = c.At(3.3);
  EXPECT_EQ(cv::norm(sa.follower.position - sb.follower.position), 0);
  EXPECT_EQ(cv::norm(sa.leader.rotation - sb.leader.rotation), 0);
  EXPECT_GT(cv::norm(sa.follower.position - sc.follower.position), 0.1);
}

}  // namespace
}  // namespace wingman::sim
