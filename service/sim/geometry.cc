#include "service/sim/geometry.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wingman::sim {
namespace {

// r (1 + k1 r^2 + k2 r^4 + k3 r^6): the radial part of OpenCV's distortion.
double DistortedRadius(const std::array<double, 5>& d, double r) {
  const double r2 = r * r;
  return r * (1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4])));
}

// The undistorted normalized radius whose distorted radius is `target`, scanning out from 0 while
// the map increases; -1 when it stops increasing first.
double InvertRadius(const std::array<double, 5>& d, double target) {
  constexpr double kStep = 1e-4;
  double prev = 0;
  for (double r = kStep; r < 20; r += kStep) {
    const double v = DistortedRadius(d, r);
    if (v <= prev) return -1;
    if (v >= target) return r - kStep * (v - target) / (v - prev);
    prev = v;
  }
  return -1;
}

// The largest distorted normalized radius of the image corners.
double CornerRadius(const CameraModel& c) {
  double best = 0;
  for (double u : {-0.5, c.image_size.width - 0.5}) {
    for (double v : {-0.5, c.image_size.height - 0.5}) {
      best = std::max(best, std::hypot((u - c.cx) / c.fx, (v - c.cy) / c.fy));
    }
  }
  return best;
}

}  // namespace

cv::Matx33d RotationFromYawPitchRoll(double yaw, double pitch, double roll) {
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  const double cr = std::cos(roll), sr = std::sin(roll);
  const cv::Matx33d rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  const cv::Matx33d ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp);
  const cv::Matx33d rx(1, 0, 0, 0, cr, -sr, 0, sr, cr);
  return rz * ry * rx;
}

cv::Vec3d YawPitchRollOf(const cv::Matx33d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(1, 0), r(0, 0)), pitch, std::atan2(r(2, 1), r(2, 2))};
}

cv::Vec4d QuaternionOf(const cv::Matx33d& r) {
  // Shepperd's method: pivot on the largest of w, x, y, z.
  const double t = r(0, 0) + r(1, 1) + r(2, 2);
  cv::Vec4d q;
  if (t > r(0, 0) && t > r(1, 1) && t > r(2, 2)) {
    const double s = 2 * std::sqrt(1 + t);
    q = {s / 4, (r(2, 1) - r(1, 2)) / s, (r(0, 2) - r(2, 0)) / s, (r(1, 0) - r(0, 1)) / s};
  } else if (r(0, 0) >= r(1, 1) && r(0, 0) >= r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(0, 0) - r(1, 1) - r(2, 2));
    q = {(r(2, 1) - r(1, 2)) / s, s / 4, (r(0, 1) + r(1, 0)) / s, (r(0, 2) + r(2, 0)) / s};
  } else if (r(1, 1) >= r(2, 2)) {
    const double s = 2 * std::sqrt(1 + r(1, 1) - r(0, 0) - r(2, 2));
    q = {(r(0, 2) - r(2, 0)) / s, (r(0, 1) + r(1, 0)) / s, s / 4, (r(1, 2) + r(2, 1)) / s};
  } else {
    const double s = 2 * std::sqrt(1 + r(2, 2) - r(0, 0) - r(1, 1));
    q = {(r(1, 0) - r(0, 1)) / s, (r(0, 2) + r(2, 0)) / s, (r(1, 2) + r(2, 1)) / s, s / 4};
  }
  if (q[0] < 0) q = -q;
  return q / cv::norm(q);
}

cv::Matx33d ForwardCameraRotation() {
  // Columns: the camera's x, y, z axes in body coordinates.
  // clang-format off
  return cv::Matx33d(0, 0, 1,
                     -1, 0, 0,
                     0, -1, 0);
  // clang-format on
}

Pose CameraToBody(double pitch_up_rad, const cv::Vec3d& offset_m) {
  // Nose-up about body y (left) is a negative rotation in FLU.
  return {RotationFromYawPitchRoll(0, -pitch_up_rad, 0) * ForwardCameraRotation(), offset_m};
}

cv::Mat CameraModel::CameraMatrix() const {
  return (cv::Mat_<double>(3, 3) << fx, 0, cx, 0, fy, cy, 0, 0, 1);
}

cv::Mat CameraModel::DistortionCoefficients() const {
  return (cv::Mat_<double>(1, 5) << distortion[0], distortion[1], distortion[2], distortion[3],
          distortion[4]);
}

absl::Status CameraModel::Validate() const {
  auto bad = [](const char* field, const std::string& rule, const std::string& value) {
    return absl::InvalidArgumentError(
        absl::StrCat("camera ", field, " must be ", rule, " (got ", value, ")"));
  };
  for (int side : {image_size.width, image_size.height}) {
    if (side < 64 || side > 4096) {
      return bad("image size", "64..4096 pixels on each side",
                 absl::StrFormat("%dx%d", image_size.width, image_size.height));
    }
  }
  if (!std::isfinite(fx) || fx <= 0) return bad("fx", "finite and > 0", absl::StrCat(fx));
  if (!std::isfinite(fy) || fy <= 0) return bad("fy", "finite and > 0", absl::StrCat(fy));
  if (!std::isfinite(cx) || cx < 0 || cx > image_size.width - 1) {
    return bad("cx", absl::StrCat("inside the image [0, ", image_size.width - 1, "]"),
               absl::StrCat(cx));
  }
  if (!std::isfinite(cy) || cy < 0 || cy > image_size.height - 1) {
    return bad("cy", absl::StrCat("inside the image [0, ", image_size.height - 1, "]"),
               absl::StrCat(cy));
  }
  for (double k : distortion) {
    if (!std::isfinite(k) || std::abs(k) > 10) {
      return bad("distortion", "finite coefficients with |k| <= 10",
                 absl::StrFormat("%g,%g,%g,%g,%g", distortion[0], distortion[1], distortion[2],
                                 distortion[3], distortion[4]));
    }
  }
  const double r = InvertRadius(distortion, CornerRadius(*this));
  if (r < 0 || InvertRadius(distortion, DistortedRadius(distortion, 1.5 * r)) < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "camera distortion %g,%g,%g,%g,%g folds back inside 1.5x the image corners (radial "
        "distortion must keep growing with the radius there)",
        distortion[0], distortion[1], distortion[2], distortion[3], distortion[4]));
  }
  return absl::OkStatus();
}

double CameraModel::MaxNormalizedRadius() const {
  const double r = InvertRadius(distortion, CornerRadius(*this));
  return 1.3 * (r > 0 ? r : CornerRadius(*this));
}

std::vector<cv::Point2d> ProjectPoints(const CameraModel& camera,
                                       const std::vector<cv::Vec3d>& points_camera) {
  std::vector<cv::Point2d> pixels;
  if (points_camera.empty()) return pixels;
  std::vector<cv::Point3d> object(points_camera.begin(), points_camera.end());
  const cv::Vec3d zero(0, 0, 0);
  cv::projectPoints(object, zero, zero, camera.CameraMatrix(), camera.DistortionCoefficients(),
                    pixels);
  return pixels;
}

cv::Point2d ProjectPoint(const CameraModel& camera, const cv::Vec3d& point_camera) {
  return ProjectPoints(camera, {point_camera}).front();
}

std::vector<cv::Point2d> UndistortToNormalized(const CameraModel& camera,
                                               const std::vector<cv::Point2d>& pixels) {
  std::vector<cv::Point2d> normalized;
  if (pixels.empty()) return normalized;
  cv::undistortPoints(
      pixels, normalized, camera.CameraMatrix(), camera.DistortionCoefficients(), cv::noArray(),
      cv::noArray(), cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  return normalized;
}

RangeBearing RangeBearingOf(const cv::Vec3d& p) {
  return {cv::norm(p), std::atan2(p[0], p[2]), std::atan2(-p[1], p[2])};
}

cv::Vec3d PointFromRangeBearing(const RangeBearing& rb) {
  const cv::Vec3d dir(std::tan(rb.azimuth_rad), -std::tan(rb.elevation_rad), 1);
  return dir * (rb.range_m / cv::norm(dir));
}

}  // namespace wingman::sim
