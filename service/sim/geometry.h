// The geometry of the flight-scene simulator: frames, poses, the follower's pinhole camera with
// OpenCV's distortion model, and the true range/azimuth/elevation of a point (SPEC section 3).
//
// Frames (all right-handed, metres, radians):
//   world   x east, y north, z up (z = 0 is the ground plane).
//   body    of either UAV: x forward, y left, z up (FLU); origin at the UAV's center.
//   camera  OpenCV's: x right, y down, z along the optical axis; origin at the projection center.
//
// Orientations are rotations body -> world (p_world = R p_body + position). Their yaw, pitch,
// roll are the ZYX Tait-Bryan angles of R = Rz(yaw) Ry(pitch) Rx(roll): yaw counterclockwise
// from world x seen from above, and, in the FLU body frame, positive pitch = nose down and
// positive roll = right side down.
//
// Bearing (SPEC section 3: theta = arctan(q / f) from the offset q of the undistorted center to
// the principal point): for a point P = (X, Y, Z) in the camera frame with Z > 0,
//   azimuth   = atan(X / Z)    positive to the right of the optical axis,
//   elevation = atan(-Y / Z)   positive above it,
//   range     = |P|            distance from the camera's projection center.
// Conversely P = range * (tan az, -tan el, 1) / |(tan az, -tan el, 1)|. With (u, v) the pixel of
// P undistorted (cv::undistortPoints with P = K), tan az = (u - cx) / fx, tan el = -(v - cy) / fy.
#ifndef WINGMAN_SERVICE_SIM_GEOMETRY_H_
#define WINGMAN_SERVICE_SIM_GEOMETRY_H_

#include <array>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace wingman::sim {

// A rigid pose: rotation (local -> parent) and the local origin in the parent frame, metres.
struct Pose {
  cv::Matx33d rotation = cv::Matx33d::eye();
  cv::Vec3d position{0, 0, 0};

  // A point of the local frame in the parent frame.
  cv::Vec3d Apply(const cv::Vec3d& p) const { return rotation * p + position; }
  // A point of the parent frame in the local frame.
  cv::Vec3d ApplyInverse(const cv::Vec3d& p) const { return rotation.t() * (p - position); }
  // This pose followed by `inner` (inner maps a sub-frame into this local frame).
  Pose Compose(const Pose& inner) const {
    return {rotation * inner.rotation, rotation * inner.position + position};
  }
};

// R = Rz(yaw) Ry(pitch) Rx(roll), radians (see the file comment for the signs).
cv::Matx33d RotationFromYawPitchRoll(double yaw, double pitch, double roll);

// The ZYX angles of a rotation: (yaw, pitch, roll), pitch in [-pi/2, pi/2].
cv::Vec3d YawPitchRollOf(const cv::Matx33d& rotation);

// The unit quaternion (w, x, y, z) of a rotation (Hamilton convention, w >= 0).
cv::Vec4d QuaternionOf(const cv::Matx33d& rotation);

// The camera's rotation in the body frame when it looks along body x with no tilt: camera x =
// body -y, camera y = body -z, camera z = body x.
cv::Matx33d ForwardCameraRotation();

// A camera-to-body transform: the forward camera pitched up by `pitch_up_rad` (negative: down),
// its projection center at `offset_m` in the body frame.
Pose CameraToBody(double pitch_up_rad, const cv::Vec3d& offset_m);

// The follower's camera: intrinsics in pixels (OpenCV: pixel centers at integer coordinates) and
// OpenCV's distortion (k1, k2, p1, p2, k3).
struct CameraModel {
  cv::Size image_size{640, 480};
  double fx = 500, fy = 500;
  double cx = 319.5, cy = 239.5;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};

  // The 3x3 camera matrix (CV_64F).
  cv::Mat CameraMatrix() const;
  // The 1x5 distortion coefficients (CV_64F).
  cv::Mat DistortionCoefficients() const;
  // INVALID_ARGUMENT naming the bad field: image sides 64..4096, fx, fy > 0 and finite, the
  // principal point inside the image, finite coefficients, and a radial distortion that stays
  // monotonic out to 1.5x the image corners (beyond it a projection would fold back).
  absl::Status Validate() const;
  // The largest normalized radius sqrt((X/Z)^2 + (Y/Z)^2) the simulator projects: points beyond
  // it lie outside the image (it is 1.3x the undistorted radius of the farthest image corner).
  double MaxNormalizedRadius() const;
};

// Pixel coordinates (OpenCV convention) of camera-frame points, with cv::projectPoints (so that
// cv::undistortPoints inverts them). Points must have Z > 0.
std::vector<cv::Point2d> ProjectPoints(const CameraModel& camera,
                                       const std::vector<cv::Vec3d>& points_camera);
cv::Point2d ProjectPoint(const CameraModel& camera, const cv::Vec3d& point_camera);

// Normalized undistorted coordinates (X/Z, Y/Z) of pixels (OpenCV convention), iterated to
// convergence.
std::vector<cv::Point2d> UndistortToNormalized(const CameraModel& camera,
                                               const std::vector<cv::Point2d>& pixels);

// True range and bearing of a point in the camera frame (see the file comment).
struct RangeBearing {
  double range_m = 0;
  double azimuth_rad = 0;    // positive right
  double elevation_rad = 0;  // positive up
};
RangeBearing RangeBearingOf(const cv::Vec3d& point_camera);

// The camera-frame point at a range and bearing (the inverse of RangeBearingOf, |angles| < pi/2).
cv::Vec3d PointFromRangeBearing(const RangeBearing& rb);

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_GEOMETRY_H_
