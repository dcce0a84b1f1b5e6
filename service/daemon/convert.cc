// Conversions between wingman.v1 and the core (convert.h).
#include "service/daemon/convert.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace wingman::daemon {

grpc::Status ToGrpc(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

absl::StatusOr<TrackerOptions> ToTrackerOptions(const wingman::v1::TrackerOptions& p) {
  TrackerOptions o;
#define WINGMAN_TAKE(field) \
  if (p.has_##field()) o.field = p.field();
  WINGMAN_TAKE(padding)
  WINGMAN_TAKE(cell_size)
  WINGMAN_TAKE(min_window_px)
  WINGMAN_TAKE(max_window_px)
  WINGMAN_TAKE(output_sigma_factor)
  WINGMAN_TAKE(learning_rate)
  WINGMAN_TAKE(lambda)
  WINGMAN_TAKE(psr_exclusion_cells)
  WINGMAN_TAKE(histogram_weight)
  WINGMAN_TAKE(histogram_learning_rate)
  WINGMAN_TAKE(histogram_bins)
  WINGMAN_TAKE(num_scales)
  WINGMAN_TAKE(scale_step)
  WINGMAN_TAKE(scale_sigma_factor)
  WINGMAN_TAKE(scale_learning_rate)
  WINGMAN_TAKE(scale_lambda)
  WINGMAN_TAKE(scale_model_max_area)
  WINGMAN_TAKE(scale_update_psr)
  WINGMAN_TAKE(scale_apply_psr)
  WINGMAN_TAKE(min_scale)
  WINGMAN_TAKE(max_scale)
  WINGMAN_TAKE(psr_lost)
  WINGMAN_TAKE(psr_lost_ratio)
  WINGMAN_TAKE(psr_update)
  WINGMAN_TAKE(psr_redetector)
  WINGMAN_TAKE(apce_update_ratio)
  WINGMAN_TAKE(apce_mean_frames)
  WINGMAN_TAKE(gated_learning_factor)
  WINGMAN_TAKE(gated_learning_psr)
  WINGMAN_TAKE(long_term)
  WINGMAN_TAKE(apce_drift_ratio)
  WINGMAN_TAKE(ts_quality)
  WINGMAN_TAKE(ts_penalty_k)
  WINGMAN_TAKE(ts_window_weight)
  WINGMAN_TAKE(scr_band)
  WINGMAN_TAKE(scr_history)
  WINGMAN_TAKE(drift_needs_scr)
  WINGMAN_TAKE(uncertain_lost_frames)
  WINGMAN_TAKE(weak_psr)
  WINGMAN_TAKE(kalman_process_noise)
  WINGMAN_TAKE(kalman_measurement_noise)
  WINGMAN_TAKE(loss_velocity_decay)
  WINGMAN_TAKE(redetector_learning_rate)
  WINGMAN_TAKE(redetector_update_interval)
  WINGMAN_TAKE(redetect_candidate_psr)
  WINGMAN_TAKE(redetect_confirm_psr)
  WINGMAN_TAKE(redetect_confirm_apce_ratio)
  WINGMAN_TAKE(redetect_probation)
  WINGMAN_TAKE(redetect_distance_sigma)
  WINGMAN_TAKE(redetect_confirm_candidates)
  WINGMAN_TAKE(block_search_after)
  WINGMAN_TAKE(block_search_interval)
  WINGMAN_TAKE(block_area_factor)
  WINGMAN_TAKE(block_grid)
  WINGMAN_TAKE(oov_area_factor)
  WINGMAN_TAKE(oov_block_grid)
  WINGMAN_TAKE(max_blocks_per_frame)
  WINGMAN_TAKE(redetect_size_blend)
  WINGMAN_TAKE(redetect_num_scales)
  WINGMAN_TAKE(redetect_scale_step)
  WINGMAN_TAKE(redetect_size_psr_penalty)
  WINGMAN_TAKE(block_search_growth)
  WINGMAN_TAKE(block_search_max_grid)
  WINGMAN_TAKE(trajectory_history)
  WINGMAN_TAKE(template_memory_size)
  WINGMAN_TAKE(template_interval)
  WINGMAN_TAKE(template_max_used)
  WINGMAN_TAKE(template_stride)
  WINGMAN_TAKE(template_sigmoid_center)
  WINGMAN_TAKE(template_sigmoid_slope)
  WINGMAN_TAKE(detector_interval)
  WINGMAN_TAKE(detector_num_scales)
  WINGMAN_TAKE(detector_scale_step)
  WINGMAN_TAKE(detector_stride)
  WINGMAN_TAKE(detector_candidates)
  WINGMAN_TAKE(detector_psr)
  WINGMAN_TAKE(detector_peak_ratio)
  WINGMAN_TAKE(detector_redetect)
  WINGMAN_TAKE(motion_redetect)
  WINGMAN_TAKE(motion_candidates)
  WINGMAN_TAKE(motion_confirm_psr)
  WINGMAN_TAKE(motion_scale)
  WINGMAN_TAKE(motion_diff_threshold)
  WINGMAN_TAKE(motion_search_factor)
  WINGMAN_TAKE(motion_acquire)
  WINGMAN_TAKE(motion_acquire_frames)
  WINGMAN_TAKE(motion_acquire_size_band)
  WINGMAN_TAKE(motion_acquire_aspect_band)
  WINGMAN_TAKE(motion_acquire_area_factor)
  WINGMAN_TAKE(motion_acquire_resize_ratio)
  WINGMAN_TAKE(motion_acquire_probation)
  WINGMAN_TAKE(motion_acquire_learning_rate)
  WINGMAN_TAKE(motion_acquire_size_psr)
  WINGMAN_TAKE(oov_interior_confirm_factor)
  WINGMAN_TAKE(motion_acquire_size_sigma)
#undef WINGMAN_TAKE
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  return o;
}

absl::StatusOr<geometry::SizeReference> ToSizeReference(const wingman::v1::GeometryOptions& p,
                                                        geometry::SizeReference unset) {
  if (!p.has_size_reference()) return unset;
  switch (p.size_reference()) {
    case wingman::v1::SIZE_REFERENCE_UNSPECIFIED:
      return unset;
    case wingman::v1::SIZE_REFERENCE_LARGER_SIDE:
      return geometry::SizeReference::kLargerSide;
    case wingman::v1::SIZE_REFERENCE_WIDTH:
      return geometry::SizeReference::kWidth;
    case wingman::v1::SIZE_REFERENCE_HEIGHT:
      return geometry::SizeReference::kHeight;
    case wingman::v1::SIZE_REFERENCE_AREA:
      return geometry::SizeReference::kArea;
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          "geometry.size_reference = ", static_cast<int>(p.size_reference()), " unknown"));
  }
}

wingman::v1::SizeReference FromSizeReference(geometry::SizeReference reference) {
  switch (reference) {
    case geometry::SizeReference::kWidth:
      return wingman::v1::SIZE_REFERENCE_WIDTH;
    case geometry::SizeReference::kHeight:
      return wingman::v1::SIZE_REFERENCE_HEIGHT;
    case geometry::SizeReference::kArea:
      return wingman::v1::SIZE_REFERENCE_AREA;
    case geometry::SizeReference::kLargerSide:
      break;
  }
  return wingman::v1::SIZE_REFERENCE_LARGER_SIDE;
}

absl::StatusOr<geometry::RangeBearingOptions> ToRangeBearingOptions(
    const wingman::v1::GeometryOptions& p, double target_size_m,
    geometry::SizeReference unset_reference) {
  geometry::RangeBearingOptions o;
  o.target_size_m = target_size_m;
  auto reference = ToSizeReference(p, unset_reference);
  if (!reference.ok()) return reference.status();
  o.size_reference = *reference;
  if (p.has_smoothing_frames()) o.smoothing_frames = p.smoothing_frames();
  if (p.has_center_sigma_px()) o.center_sigma_px = p.center_sigma_px();
  if (p.has_size_sigma_px()) o.size_sigma_px = p.size_sigma_px();
  if (p.has_size_sigma_frac()) o.size_sigma_frac = p.size_sigma_frac();
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  return o;
}

absl::StatusOr<geometry::FollowOptions> ToFollowOptions(const wingman::v1::FollowOptions& p) {
  geometry::FollowOptions o;
  if (p.has_safety_distance_m()) o.safety_distance_m = p.safety_distance_m();
  if (p.has_fusion_tolerance_m()) o.fusion_tolerance_m = p.fusion_tolerance_m();
  if (p.has_max_vision_age_s()) o.max_vision_age_s = p.max_vision_age_s();
  if (p.has_trajectory_horizon_s()) o.trajectory_horizon_s = p.trajectory_horizon_s();
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  return o;
}

geometry::CameraModel ToCameraModel(const wingman::v1::CameraIntrinsics& p) {
  geometry::CameraModel c;
  c.fx = p.fx();
  c.fy = p.fy();
  c.cx = p.cx();
  c.cy = p.cy();
  c.distortion.assign(p.distortion().begin(), p.distortion().end());
  return c;
}

void FromCameraModel(const geometry::CameraModel& c, wingman::v1::CameraIntrinsics* p) {
  p->set_fx(c.fx);
  p->set_fy(c.fy);
  p->set_cx(c.cx);
  p->set_cy(c.cy);
  p->clear_distortion();
  for (double d : c.distortion) p->add_distortion(d);
}

void FromTransform(const geometry::RigidTransform& transform, wingman::v1::Transform* proto) {
  proto->set_qw(transform.rotation.w());
  proto->set_qx(transform.rotation.x());
  proto->set_qy(transform.rotation.y());
  proto->set_qz(transform.rotation.z());
  proto->set_tx(transform.translation.x());
  proto->set_ty(transform.translation.y());
  proto->set_tz(transform.translation.z());
}

absl::StatusOr<geometry::RigidTransform> ToTransform(const wingman::v1::Transform& p) {
  auto t = geometry::MakeTransform(p.qw(), p.qx(), p.qy(), p.qz(), p.tx(), p.ty(), p.tz());
  if (!t.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("camera_to_body: ", t.status().message()));
  }
  return t;
}

absl::StatusOr<cv::Rect2f> ToBox(const wingman::v1::Box& p, cv::Size image) {
  const std::string text = absl::StrCat("box (", p.x(), ", ", p.y(), ", ", p.w(), ", ", p.h(), ")");
  if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.w()) ||
      !std::isfinite(p.h())) {
    return absl::InvalidArgumentError(absl::StrCat(text, " is not finite"));
  }
  if (p.w() < 1.f || p.h() < 1.f) {
    return absl::InvalidArgumentError(absl::StrCat(text, " has a side < 1 pixel (zero size)"));
  }
  // A box may reach past the border (a target entering the view); one that does not overlap
  // the image at all is an error.
  if (p.x() >= image.width || p.y() >= image.height || p.x() + p.w() <= 0.f || p.y() + p.h() <= 0.f) {
    return absl::InvalidArgumentError(absl::StrCat(text, " is outside the ", image.width, "x",
                                                   image.height, " image"));
  }
  return cv::Rect2f(p.x(), p.y(), p.w(), p.h());
}

void FromBox(const cv::Rect2f& b, wingman::v1::Box* p) {
  p->set_x(b.x);
  p->set_y(b.y);
  p->set_w(b.width);
  p->set_h(b.height);
}

wingman::v1::TrackStatus FromTrackStatus(TrackStatus status) {
  switch (status) {
    case TrackStatus::kTracking:
      return wingman::v1::TRACK_STATUS_TRACKING;
    case TrackStatus::kUncertain:
      return wingman::v1::TRACK_STATUS_UNCERTAIN;
    case TrackStatus::kLost:
      return wingman::v1::TRACK_STATUS_LOST;
    case TrackStatus::kRedetecting:
      return wingman::v1::TRACK_STATUS_REDETECTING;
    case TrackStatus::kAbsent:
      return wingman::v1::TRACK_STATUS_ABSENT;
    case TrackStatus::kSearching:
      return wingman::v1::TRACK_STATUS_SEARCHING;
  }
  return wingman::v1::TRACK_STATUS_UNSPECIFIED;
}

void FromRangeBearing(const geometry::RangeBearing& rb, wingman::v1::RangeBearing* p) {
  p->set_range_m(rb.range_m);
  p->set_raw_range_m(rb.raw_range_m);
  p->set_azimuth_rad(rb.azimuth_rad);
  p->set_elevation_rad(rb.elevation_rad);
  auto vec = [](const Eigen::Vector3d& v, wingman::v1::Vector3* out) {
    out->set_x(v.x());
    out->set_y(v.y());
    out->set_z(v.z());
  };
  vec(rb.position_camera, p->mutable_position_camera());
  vec(rb.position_body, p->mutable_position_body());
  p->set_range_sigma_m(rb.range_sigma_m);
  p->set_azimuth_sigma_rad(rb.azimuth_sigma_rad);
  p->set_elevation_sigma_rad(rb.elevation_sigma_rad);
  p->clear_covariance_camera();
  p->clear_covariance_body();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      p->add_covariance_camera(rb.covariance_camera(r, c));
      p->add_covariance_body(rb.covariance_body(r, c));
    }
  }
}

}  // namespace wingman::daemon
