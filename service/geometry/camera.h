// The camera model of a session: pinhole intrinsics with OpenCV distortion, the image size, and
// rigid transforms between the camera, body and world frames (SPEC section 3).
//
// Frames: camera +x right, +y down, +z forward (optical axis), metres. Pixel coordinates follow
// OpenCV's camera-matrix convention (the center of pixel (i, j) is at (i, j)); a tracker box
// (x, y, w, h) has its center at (x + w / 2, y + h / 2) in the same coordinates.
#ifndef WINGMAN_SERVICE_GEOMETRY_CAMERA_H_
#define WINGMAN_SERVICE_GEOMETRY_CAMERA_H_

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace wingman::geometry {

// Pinhole camera with OpenCV distortion (k1, k2, p1, p2[, k3[, k4, k5, k6]]).
struct CameraModel {
  double fx = 0.0;  // focal length along x, pixels
  double fy = 0.0;  // focal length along y, pixels
  double cx = 0.0;  // principal point, pixels
  double cy = 0.0;
  std::vector<double> distortion;  // 0, 4, 5 or 8 coefficients; empty = none
  cv::Size image_size;             // pixels; 0 x 0 = not known yet

  // INVALID_ARGUMENT naming the bad value: focal lengths not finite or <= 0, a principal point
  // not finite, a distortion count other than 0/4/5/8 or a coefficient not finite, a negative
  // image size.
  absl::Status Validate() const;

  // The 3x3 camera matrix K.
  cv::Matx33d CameraMatrix() const;

  // Undistorted normalized image coordinates (x_n, y_n) of a pixel: the point (x_n, y_n, 1) of
  // the camera frame projects to it (cv::undistortPoints).
  cv::Point2d Normalize(const cv::Point2d& pixel) const;
  // The pixel a camera-frame point (z > 0) projects to, with distortion (cv::projectPoints).
  cv::Point2d Project(const Eigen::Vector3d& point_camera) const;
};

// A rigid transform p_to = rotation * p_from + translation, metres.
struct RigidTransform {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  // The transformed point.
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  // The transformed 3x3 covariance R C R^T (translation does not change it).
  Eigen::Matrix3d ApplyToCovariance(const Eigen::Matrix3d& c) const;
};

// Builds a transform from a quaternion (w, x, y, z) and a translation. All four quaternion
// components zero = identity; the quaternion is normalized. INVALID_ARGUMENT if a value is not
// finite.
absl::StatusOr<RigidTransform> MakeTransform(double qw, double qx, double qy, double qz,
                                             double tx, double ty, double tz);

// What a calibration file holds.
struct Calibration {
  CameraModel camera;  // intrinsics, distortion, and the image size when given
  // The target's size when the file gives it, else 0. `target_size_m: L` gives one size L (used
  // with whichever image dimension the session measures); `target_size_m: [W, H]` (what
  // wingman-sim writes) or `target_width_m` / `target_height_m` give the width and height, and
  // then target_size_m is the larger of the two (the default size reference, the larger side).
  double target_size_m = 0.0;
  double target_width_m = 0.0;
  double target_height_m = 0.0;
  // `camera_to_body` (a 4x4 homogeneous matrix, camera frame -> body frame) when given.
  bool has_camera_to_body = false;
  RigidTransform camera_to_body;
  double fps = 0.0;  // the camera's frame rate (`fps`) when given, else 0
};

// Loads a calibration file: OpenCV FileStorage YAML/XML with camera_matrix (3x3) and
// distortion_coefficients (optionally image_width, image_height, target_size_m, target_width_m,
// target_height_m, camera_to_body, fps), or a ROS
// camera_info YAML (camera_matrix.data, distortion_coefficients.data, image_width,
// image_height). NOT_FOUND if the file does not exist; INVALID_ARGUMENT naming the file and the
// missing or bad entry otherwise.
absl::StatusOr<Calibration> LoadCalibration(const std::string& path);

}  // namespace wingman::geometry

#endif  // WINGMAN_SERVICE_GEOMETRY_CAMERA_H_
