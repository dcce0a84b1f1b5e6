// Range and bearing from a box (range_bearing.h).
#include "service/geometry/range_bearing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"

namespace wingman::geometry {
namespace {

bool BoxOk(const cv::Rect2d& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.width) &&
         std::isfinite(b.height) && b.width > 0.0 && b.height > 0.0;
}

absl::Status BadBox(const cv::Rect2d& b) {
  return absl::InvalidArgumentError(absl::StrCat("box (", b.x, ", ", b.y, ", ", b.width, ", ",
                                                 b.height, ") is not finite or has a side <= 0"));
}

// The measured size l_n in normalized coordinates, and the focal length it was measured with.
struct NormalizedSize {
  double l_n = 0.0;
  double f = 0.0;
};

NormalizedSize MeasureSize(const CameraModel& camera, SizeReference ref, const cv::Rect2d& b) {
  const double mx = b.x + b.width / 2.0;
  const double my = b.y + b.height / 2.0;
  const cv::Point2d left = camera.Normalize({b.x, my});
  const cv::Point2d right = camera.Normalize({b.x + b.width, my});
  const cv::Point2d top = camera.Normalize({mx, b.y});
  const cv::Point2d bottom = camera.Normalize({mx, b.y + b.height});
  const NormalizedSize w{right.x - left.x, camera.fx};
  const NormalizedSize h{bottom.y - top.y, camera.fy};
  switch (ref) {
    case SizeReference::kWidth:
      return w;
    case SizeReference::kHeight:
      return h;
    case SizeReference::kArea:
      return {std::sqrt(w.l_n * h.l_n), std::sqrt(w.f * h.f)};
    case SizeReference::kLargerSide:
      break;
  }
  return w.l_n >= h.l_n ? w : h;
}

// The tracker's relative size sigma (TrackResult::size_sigma): finite and >= 0.
absl::Status CheckSizeSigma(double size_sigma_rel) {
  if (size_sigma_rel >= 0.0 && std::isfinite(size_sigma_rel)) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("size_sigma_rel ", size_sigma_rel, " must be finite and >= 0"));
}

}  // namespace

double CalibrationTargetSize(const Calibration& calibration, SizeReference reference) {
  const double w = calibration.target_width_m, h = calibration.target_height_m;
  switch (reference) {
    case SizeReference::kWidth:
      if (w > 0.0) return w;
      break;
    case SizeReference::kHeight:
      if (h > 0.0) return h;
      break;
    case SizeReference::kLargerSide:
      if (w > 0.0 || h > 0.0) return std::max(w, h);
      break;
    case SizeReference::kArea:
      if (w > 0.0 && h > 0.0) return std::sqrt(w * h);
      break;
  }
  return calibration.target_size_m;
}

SizeReference DefaultSizeReference(const Calibration& calibration) {
  return calibration.target_width_m > 0.0 && calibration.target_height_m > 0.0
             ? SizeReference::kArea
             : SizeReference::kLargerSide;
}

absl::StatusOr<cv::Rect2d> HandOverBox(const CameraModel& from, const RigidTransform& from_to_body,
                                       const CameraModel& to, const RigidTransform& to_to_body,
                                       const cv::Rect2d& box, double depth_m) {
  if (!BoxOk(box)) return BadBox(box);
  if (!(depth_m > 0.0) || !std::isfinite(depth_m)) {
    return absl::InvalidArgumentError(absl::StrCat("depth ", depth_m, " must be > 0"));
  }
  const cv::Point2d c = from.Normalize({box.x + box.width / 2.0, box.y + box.height / 2.0});
  const cv::Point2d left = from.Normalize({box.x, box.y + box.height / 2.0});
  const cv::Point2d right = from.Normalize({box.x + box.width, box.y + box.height / 2.0});
  const cv::Point2d top = from.Normalize({box.x + box.width / 2.0, box.y});
  const cv::Point2d bottom = from.Normalize({box.x + box.width / 2.0, box.y + box.height});
  const double width_m = (right.x - left.x) * depth_m, height_m = (bottom.y - top.y) * depth_m;
  // camera `from` -> body -> camera `to`.
  const Eigen::Vector3d body = from_to_body.Apply(Eigen::Vector3d(c.x * depth_m, c.y * depth_m, depth_m));
  const Eigen::Vector3d p = to_to_body.rotation.inverse() * (body - to_to_body.translation);
  if (!(p.z() > 0.05)) {
    return absl::FailedPreconditionError("the target is behind the other camera");
  }
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const double sx : {-0.5, 0.5}) {
    for (const double sy : {-0.5, 0.5}) {
      const cv::Point2d q = to.Project(p + Eigen::Vector3d(sx * width_m, sy * height_m, 0.0));
      x0 = std::min(x0, q.x);
      x1 = std::max(x1, q.x);
      y0 = std::min(y0, q.y);
      y1 = std::max(y1, q.y);
    }
  }
  const cv::Rect2d out(x0, y0, x1 - x0, y1 - y0);
  const cv::Rect2d image(0, 0, to.image_size.width, to.image_size.height);
  if (!BoxOk(out) || (to.image_size.area() > 0 && (out & image).area() <= 0.0)) {
    return absl::FailedPreconditionError("the target's box is outside the other camera's image");
  }
  return out;
}

absl::Status RangeBearingOptions::Validate() const {
  if (!std::isfinite(target_size_m) || target_size_m <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("target_size_m = ", target_size_m, " must be finite and > 0"));
  }
  if (smoothing_frames < 1 || smoothing_frames > 100) {
    return absl::InvalidArgumentError(
        absl::StrCat("geometry.smoothing_frames = ", smoothing_frames, " must be in [1, 100]"));
  }
  if (!std::isfinite(center_sigma_px) || center_sigma_px <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("geometry.center_sigma_px = ", center_sigma_px, " must be > 0"));
  }
  if (!std::isfinite(size_sigma_px) || size_sigma_px <= 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("geometry.size_sigma_px = ", size_sigma_px, " must be > 0"));
  }
  if (!std::isfinite(size_sigma_frac) || size_sigma_frac < 0.0 || size_sigma_frac > 1.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("geometry.size_sigma_frac = ", size_sigma_frac, " must be in [0, 1]"));
  }
  return absl::OkStatus();
}

absl::StatusOr<double> RawDepth(const CameraModel& camera, const RangeBearingOptions& options,
                                const cv::Rect2d& box) {
  if (!BoxOk(box)) return BadBox(box);
  const NormalizedSize s = MeasureSize(camera, options.size_reference, box);
  if (!(s.l_n > 0.0) || !std::isfinite(s.l_n)) {
    return absl::InvalidArgumentError("the undistorted box size is not positive");
  }
  return options.target_size_m / s.l_n;
}

absl::StatusOr<RangeBearing> ComputeRangeBearing(const CameraModel& camera,
                                                 const RangeBearingOptions& options,
                                                 const RigidTransform& camera_to_body,
                                                 const cv::Rect2d& box, double depth_m,
                                                 double raw_depth_m, bool uncertain,
                                                 double size_sigma_rel) {
  if (!BoxOk(box)) return BadBox(box);
  if (absl::Status st = CheckSizeSigma(size_sigma_rel); !st.ok()) return st;
  if (!(depth_m > 0.0) || !std::isfinite(depth_m)) {
    return absl::InvalidArgumentError(absl::StrCat("depth ", depth_m, " must be > 0"));
  }
  RangeBearing r;
  const cv::Point2d n = camera.Normalize({box.x + box.width / 2.0, box.y + box.height / 2.0});
  r.normalized = n;
  r.depth_m = depth_m;
  const double ray = std::sqrt(1.0 + n.x * n.x + n.y * n.y);
  r.range_m = depth_m * ray;
  r.raw_range_m = raw_depth_m * ray;
  r.azimuth_rad = std::atan(n.x);
  r.elevation_rad = std::atan(-n.y);
  r.position_camera = Eigen::Vector3d(depth_m * n.x, depth_m * n.y, depth_m);
  r.position_body = camera_to_body.Apply(r.position_camera);

  const double k = uncertain ? 2.0 : 1.0;
  const NormalizedSize s = MeasureSize(camera, options.size_reference, box);
  const double l_px = s.l_n * s.f;
  const double measured = k * std::hypot(options.size_sigma_px / l_px, options.size_sigma_frac);
  const double rel_z = std::hypot(measured, size_sigma_rel);
  const double sigma_z = depth_m * rel_z;
  const double sigma_xn = k * options.center_sigma_px / camera.fx;
  const double sigma_yn = k * options.center_sigma_px / camera.fy;
  Eigen::Matrix3d j;
  j << n.x, depth_m, 0.0,  //
      n.y, 0.0, depth_m,   //
      1.0, 0.0, 0.0;
  const Eigen::Vector3d var(sigma_z * sigma_z, sigma_xn * sigma_xn, sigma_yn * sigma_yn);
  r.covariance_camera = j * var.asDiagonal() * j.transpose();
  r.covariance_body = camera_to_body.ApplyToCovariance(r.covariance_camera);
  r.range_sigma_m = r.range_m * rel_z;
  r.azimuth_sigma_rad = sigma_xn / (1.0 + n.x * n.x);
  r.elevation_sigma_rad = sigma_yn / (1.0 + n.y * n.y);
  return r;
}

RangeBearingEstimator::RangeBearingEstimator(CameraModel camera, RangeBearingOptions options,
                                             RigidTransform camera_to_body)
    : camera_(std::move(camera)),
      options_(options),
      camera_to_body_(std::move(camera_to_body)) {}

absl::StatusOr<RangeBearing> RangeBearingEstimator::Update(const cv::Rect2d& box, bool uncertain,
                                                           double size_sigma_rel) {
  absl::StatusOr<double> raw = RawDepth(camera_, options_, box);
  if (!raw.ok()) return raw.status();
  // Before the depth history moves.
  if (absl::Status st = CheckSizeSigma(size_sigma_rel); !st.ok()) return st;
  depths_.push_back(*raw);
  while (static_cast<int>(depths_.size()) > options_.smoothing_frames) depths_.pop_front();
  std::vector<double> sorted(depths_.begin(), depths_.end());
  std::sort(sorted.begin(), sorted.end());
  const size_t m = sorted.size();
  const double median = m % 2 == 1 ? sorted[m / 2] : 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]);
  return ComputeRangeBearing(camera_, options_, camera_to_body_, box, median, *raw, uncertain,
                             size_sigma_rel);
}

}  // namespace wingman::geometry
