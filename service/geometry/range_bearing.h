// Range and bearing of the tracked leader from its box (SPEC section 3, paper 000 III.C).
//
// Bearing: the box center (x + w/2, y + h/2) is undistorted to normalized coordinates
// (x_n, y_n) (cv::undistortPoints with the camera matrix and distortion); then, as SPEC's
// theta = arctan(q / f) with q the offset from the principal point after undistortion,
//   azimuth   = atan(x_n)   positive when the target is right of the optical axis,
//   elevation = atan(-y_n)  positive when it is above the axis.
// Range: SPEC's d = f L / l, with L the target's physical size (metres) and l its size in the
// image. l is measured after undistortion: the box's left/right edge midpoints (width) or
// top/bottom edge midpoints (height) are undistorted and l_n = l / f is their distance in
// normalized coordinates, so d = L / l_n. Which dimension is l is SizeReference (default: the
// larger of the normalized width and height, against L = the target's largest extent). d is
// taken as the depth z along the optical axis (exact for a target parallel to the image plane);
// the 3-D position is P_cam = z (x_n, y_n, 1), and the range is |P_cam| = z sqrt(1 + x_n^2 +
// y_n^2), which equals d on the axis. Smoothing: the depth is the median of the raw depths of
// the last N frames with a box (RangeBearingEstimator; N = 5 by default).
//
// Uncertainty: the box center has a standard deviation of center_sigma_px and the measured size
// l one of sigma_l = sqrt(size_sigma_px^2 + (size_sigma_frac l)^2) (both doubled for an
// uncertain box); the size may also be off as a whole by the relative standard deviation s that
// the tracker reports (TrackResult::size_sigma: after a re-acquisition that took the size anew).
// First-order propagation:
//   sigma_z / z = sqrt((sigma_l / l)^2 + s^2),  sigma_xn = sigma_c / fx,  sigma_yn = sigma_c / fy,
//   Cov(P_cam) = J diag(sigma_z^2, sigma_xn^2, sigma_yn^2) J^T with J = d(z x_n, z y_n, z) /
//   d(z, x_n, y_n); sigma_az = sigma_xn / (1 + x_n^2), sigma_el = sigma_yn / (1 + y_n^2),
//   sigma_range = range sigma_z / z. The body-frame covariance is R Cov R^T.
#ifndef WINGMAN_SERVICE_GEOMETRY_RANGE_BEARING_H_
#define WINGMAN_SERVICE_GEOMETRY_RANGE_BEARING_H_

#include <deque>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "service/geometry/camera.h"

namespace wingman::geometry {

// Which image dimension is l in d = f L / l.
enum class SizeReference {
  kLargerSide,  // the larger of the undistorted normalized width and height
  kWidth,       // the width
  kHeight,      // the height
  // sqrt(width x height) against L = sqrt(W x H): the box's area scale, which a tracker with one
  // scale factor estimates even when the target's aspect changes (a turning leader)
  kArea,
};

// The target size L a calibration file gives for a size reference: its width or height when the
// file gives them (the larger for kLargerSide, sqrt(W H) for kArea when it gives both), else its
// single target_size_m; 0 if none.
double CalibrationTargetSize(const Calibration& calibration, SizeReference reference);

// The size reference a session uses when the caller names none and the target size comes from a
// calibration file: kArea when the file gives the target's width and height (the tracker
// estimates one scale factor, so its box keeps its initial aspect while a turning leader's
// changes; the area scale is what it measures), else kLargerSide.
SizeReference DefaultSizeReference(const Calibration& calibration);

struct RangeBearingOptions {
  double target_size_m = 0.0;  // L, metres (> 0)
  SizeReference size_reference = SizeReference::kLargerSide;
  int smoothing_frames = 5;      // median over this many raw depths (1..100; 1 = none)
  double center_sigma_px = 1.0;  // box center standard deviation, pixels (> 0)
  double size_sigma_px = 2.0;    // measured size standard deviation, pixels (> 0)
  // ... and relative to the size (>= 0), in quadrature with the pixels: the tracker's box is off
  // by a few percent beyond pixel noise (its scale steps, slow drift). 0.04: on the 16 simulated
  // flights of bench/sim_sweep.sh 96.5 % of the measured ranges fall within 2 range sigmas
  // (90.0 % with the pixels alone; 81.6 % against 74.8 % on six other flights, two of which
  // track a box ~20 % off the leader's size for most of their frames).
  double size_sigma_frac = 0.04;

  // INVALID_ARGUMENT naming the bad field (target size not finite or <= 0, ...).
  absl::Status Validate() const;
};

// One frame's estimate.
struct RangeBearing {
  double range_m = 0.0;        // |P_cam|, metres, from the smoothed depth
  double raw_range_m = 0.0;    // the same from this frame's depth alone
  double depth_m = 0.0;        // smoothed depth z along the optical axis, metres
  double azimuth_rad = 0.0;    // atan(x_n), + right
  double elevation_rad = 0.0;  // atan(-y_n), + up
  cv::Point2d normalized;      // (x_n, y_n) of the box center
  Eigen::Vector3d position_camera = Eigen::Vector3d::Zero();  // metres, camera frame
  Eigen::Vector3d position_body = Eigen::Vector3d::Zero();    // metres, body frame
  Eigen::Matrix3d covariance_camera = Eigen::Matrix3d::Zero();  // metres^2
  Eigen::Matrix3d covariance_body = Eigen::Matrix3d::Zero();    // metres^2
  double range_sigma_m = 0.0;
  double azimuth_sigma_rad = 0.0;
  double elevation_sigma_rad = 0.0;
};

// The raw (unsmoothed) depth of a box: L / l_n, metres. INVALID_ARGUMENT for a box that is not
// finite or has a side <= 0, or whose undistorted size is not positive.
absl::StatusOr<double> RawDepth(const CameraModel& camera, const RangeBearingOptions& options,
                                const cv::Rect2d& box);

// The estimate for `box` given the depth to use (raw or smoothed; raw_depth_m for
// raw_range_m). `uncertain` doubles the pixel sigmas; `size_sigma_rel` is s above (>= 0).
// INVALID_ARGUMENT for a bad box, depth or size sigma.
absl::StatusOr<RangeBearing> ComputeRangeBearing(const CameraModel& camera,
                                                 const RangeBearingOptions& options,
                                                 const RigidTransform& camera_to_body,
                                                 const cv::Rect2d& box, double depth_m,
                                                 double raw_depth_m, bool uncertain,
                                                 double size_sigma_rel = 0.0);

// Per-session estimator: keeps the last N raw depths and smooths with their median.
// Hands a target over from one camera to another of the same body (day <-> thermal): the box
// `box` seen by camera `from` at depth `depth_m` (its range/bearing estimate) is a planar target
// of width box.width / fx * depth and height box.height / fy * depth (undistorted) at the
// estimated 3-D position; that rectangle, facing the other camera, is projected into camera `to`
// (with its distortion) and the box of its projected corners is returned. FAILED_PRECONDITION
// when the target is behind the other camera or its box does not overlap that camera's image.
absl::StatusOr<cv::Rect2d> HandOverBox(const CameraModel& from, const RigidTransform& from_to_body,
                                       const CameraModel& to, const RigidTransform& to_to_body,
                                       const cv::Rect2d& box, double depth_m);

class RangeBearingEstimator {
 public:
  // `camera` and `options` must be valid (Validate()).
  RangeBearingEstimator(CameraModel camera, RangeBearingOptions options,
                        RigidTransform camera_to_body);

  // Adds the box of a new frame and returns its estimate.
  absl::StatusOr<RangeBearing> Update(const cv::Rect2d& box, bool uncertain,
                                      double size_sigma_rel = 0.0);
  // Forgets the depth history (new target).
  void Reset() { depths_.clear(); }

  const CameraModel& camera() const { return camera_; }
  const RangeBearingOptions& options() const { return options_; }
  const RigidTransform& camera_to_body() const { return camera_to_body_; }

 private:
  const CameraModel camera_;
  const RangeBearingOptions options_;
  const RigidTransform camera_to_body_;
  std::deque<double> depths_;
};

}  // namespace wingman::geometry

#endif  // WINGMAN_SERVICE_GEOMETRY_RANGE_BEARING_H_
