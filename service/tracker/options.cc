// TrackerOptions validation and the status names (service/tracker/tracker.h).
#include <cmath>

#include "absl/strings/str_cat.h"
#include "service/tracker/tracker.h"

namespace wingman {
namespace {

absl::Status Bad(const char* field, float value, const char* rule) {
  return absl::InvalidArgumentError(absl::StrCat("TrackerOptions.", field, " = ", value, ": ", rule));
}

}  // namespace

absl::Status TrackerOptions::Validate() const {
  auto finite = [](float v) { return std::isfinite(v); };
  if (!finite(padding) || padding < 0.f || padding > 10.f) return Bad("padding", padding, "in [0, 10]");
  if (cell_size < 1 || cell_size > 16) return Bad("cell_size", cell_size, "in [1, 16]");
  if (!finite(min_window_px) || min_window_px < 8.f * cell_size) {
    return Bad("min_window_px", min_window_px, ">= 8 cells");
  }
  if (!finite(max_window_px) || max_window_px < min_window_px || max_window_px > 1024.f) {
    return Bad("max_window_px", max_window_px, "in [min_window_px, 1024]");
  }
  if (!finite(output_sigma_factor) || output_sigma_factor <= 0.f) {
    return Bad("output_sigma_factor", output_sigma_factor, "> 0");
  }
  if (!(learning_rate > 0.f && learning_rate <= 1.f)) {
    return Bad("learning_rate", learning_rate, "in (0, 1]");
  }
  if (!(lambda > 0.f) || !finite(lambda)) return Bad("lambda", lambda, "> 0");
  if (psr_exclusion_cells < 0 || psr_exclusion_cells > 8) {
    return Bad("psr_exclusion_cells", psr_exclusion_cells, "in [0, 8]");
  }
  if (!(histogram_weight >= 0.f && histogram_weight <= 1.f)) {
    return Bad("histogram_weight", histogram_weight, "in [0, 1] (0 disables the histograms)");
  }
  if (!(histogram_learning_rate > 0.f && histogram_learning_rate <= 1.f)) {
    return Bad("histogram_learning_rate", histogram_learning_rate, "in (0, 1]");
  }
  if (histogram_bins < 2 || histogram_bins > 64) {
    return Bad("histogram_bins", histogram_bins, "in [2, 64]");
  }
  if (num_scales < 1 || num_scales > 129 || num_scales % 2 == 0) {
    return Bad("num_scales", num_scales, "odd, in [1, 129] (1 disables scale estimation)");
  }
  if (!(scale_step > 1.f && scale_step < 2.f)) return Bad("scale_step", scale_step, "in (1, 2)");
  if (!(scale_sigma_factor > 0.f) || !finite(scale_sigma_factor)) {
    return Bad("scale_sigma_factor", scale_sigma_factor, "> 0");
  }
  if (!(scale_learning_rate > 0.f && scale_learning_rate <= 1.f)) {
    return Bad("scale_learning_rate", scale_learning_rate, "in (0, 1]");
  }
  if (!(scale_lambda > 0.f) || !finite(scale_lambda)) return Bad("scale_lambda", scale_lambda, "> 0");
  if (!(scale_model_max_area >= 64.f && scale_model_max_area <= 16384.f)) {
    return Bad("scale_model_max_area", scale_model_max_area, "in [64, 16384]");
  }
  if (!finite(scale_update_psr)) return Bad("scale_update_psr", scale_update_psr, "finite");
  if (!finite(scale_apply_psr)) return Bad("scale_apply_psr", scale_apply_psr, "finite");
  if (!(min_scale > 0.f && min_scale <= 1.f)) return Bad("min_scale", min_scale, "in (0, 1]");
  if (!(max_scale >= 1.f) || !finite(max_scale)) return Bad("max_scale", max_scale, ">= 1");
  if (!finite(psr_lost)) return Bad("psr_lost", psr_lost, "finite");
  if (!finite(psr_update)) return Bad("psr_update", psr_update, "finite");
  if (!finite(psr_redetector)) return Bad("psr_redetector", psr_redetector, "finite");
  if (!(psr_lost_ratio >= 0.f && psr_lost_ratio < 1.f)) {
    return Bad("psr_lost_ratio", psr_lost_ratio, "in [0, 1) (0 disables the relative rule)");
  }
  if (!(gated_learning_factor >= 0.f && gated_learning_factor <= 1.f)) {
    return Bad("gated_learning_factor", gated_learning_factor, "in [0, 1] (0: no learning)");
  }
  if (!(motion_search_factor >= 0.f && motion_search_factor <= 2.f)) {
    return Bad("motion_search_factor", motion_search_factor, "in [0, 2] (0: no prediction)");
  }
  if (motion_candidates < 0 || motion_candidates > 64) {
    return Bad("motion_candidates", motion_candidates, "in [0, 64]");
  }
  if (!finite(motion_confirm_psr)) return Bad("motion_confirm_psr", motion_confirm_psr, "finite");
  if (!(motion_scale > 0.f && motion_scale <= 1.f)) {
    return Bad("motion_scale", motion_scale, "in (0, 1]");
  }
  if (!(motion_diff_threshold > 0.f && motion_diff_threshold < 255.f)) {
    return Bad("motion_diff_threshold", motion_diff_threshold, "in (0, 255) gray levels");
  }
  if (motion_acquire_frames < 2 || motion_acquire_frames > 1000) {
    return Bad("motion_acquire_frames", motion_acquire_frames, "in [2, 1000]");
  }
  if (!(motion_acquire_size_band >= 1.f) || !finite(motion_acquire_size_band)) {
    return Bad("motion_acquire_size_band", motion_acquire_size_band, ">= 1");
  }
  if (!(motion_acquire_area_factor > 0.f && motion_acquire_area_factor <= 16.f)) {
    return Bad("motion_acquire_area_factor", motion_acquire_area_factor, "in (0, 16]");
  }
  if (!(motion_acquire_resize_ratio >= 1.f) || !finite(motion_acquire_resize_ratio)) {
    return Bad("motion_acquire_resize_ratio", motion_acquire_resize_ratio, ">= 1");
  }
  if (!(motion_acquire_aspect_band >= 1.f) || !finite(motion_acquire_aspect_band)) {
    return Bad("motion_acquire_aspect_band", motion_acquire_aspect_band, ">= 1");
  }
  if (!(motion_acquire_learning_rate > 0.f && motion_acquire_learning_rate <= 1.f)) {
    return Bad("motion_acquire_learning_rate", motion_acquire_learning_rate,
               "in (0, 1] (1: the look is learned anew)");
  }
  if (!finite(motion_acquire_size_psr)) {
    return Bad("motion_acquire_size_psr", motion_acquire_size_psr, "finite");
  }
  if (motion_acquire_probation < 0 || motion_acquire_probation > 1000) {
    return Bad("motion_acquire_probation", motion_acquire_probation, "in [0, 1000]");
  }
  if (!(motion_acquire_size_sigma >= 0.f && motion_acquire_size_sigma <= 10.f)) {
    return Bad("motion_acquire_size_sigma", motion_acquire_size_sigma, "in [0, 10]");
  }
  if (apce_mean_frames < 0 || apce_mean_frames > 100000) {
    return Bad("apce_mean_frames", apce_mean_frames, "in [0, 100000] (0 = all learned frames)");
  }
  if (!(apce_update_ratio >= 0.f && apce_update_ratio <= 1.f)) {
    return Bad("apce_update_ratio", apce_update_ratio, "in [0, 1] (0 disables the gate)");
  }
  if (!(apce_drift_ratio >= 0.f && apce_drift_ratio <= 1.f)) {
    return Bad("apce_drift_ratio", apce_drift_ratio, "in [0, 1]");
  }
  if (!(ts_quality >= 0.f && ts_quality <= 1.f)) return Bad("ts_quality", ts_quality, "in [0, 1]");
  if (!(ts_penalty_k >= 0.f) || !finite(ts_penalty_k)) {
    return Bad("ts_penalty_k", ts_penalty_k, ">= 0");
  }
  if (!(ts_window_weight >= 0.f && ts_window_weight <= 1.f)) {
    return Bad("ts_window_weight", ts_window_weight, "in [0, 1]");
  }
  if (!(scr_band > 1.f) || !finite(scr_band)) return Bad("scr_band", scr_band, "> 1");
  if (uncertain_lost_frames < 0) {
    return Bad("uncertain_lost_frames", uncertain_lost_frames, ">= 0 (0 disables the rule)");
  }
  if (!finite(weak_psr)) return Bad("weak_psr", weak_psr, "finite");
  if (scr_history < 2 || scr_history > 1000) return Bad("scr_history", scr_history, "in [2, 1000]");
  if (!(kalman_process_noise > 0.0) || !std::isfinite(kalman_process_noise)) {
    return Bad("kalman_process_noise", static_cast<float>(kalman_process_noise), "> 0");
  }
  if (!(kalman_measurement_noise > 0.0) || !std::isfinite(kalman_measurement_noise)) {
    return Bad("kalman_measurement_noise", static_cast<float>(kalman_measurement_noise), "> 0");
  }
  if (!(loss_velocity_decay >= 0.f && loss_velocity_decay <= 1.f)) {
    return Bad("loss_velocity_decay", loss_velocity_decay, "in [0, 1]");
  }
  if (!(redetector_learning_rate > 0.f && redetector_learning_rate <= 1.f)) {
    return Bad("redetector_learning_rate", redetector_learning_rate, "in (0, 1]");
  }
  if (redetector_update_interval < 1) {
    return Bad("redetector_update_interval", redetector_update_interval, ">= 1");
  }
  if (!finite(redetect_candidate_psr)) {
    return Bad("redetect_candidate_psr", redetect_candidate_psr, "finite");
  }
  if (!finite(redetect_confirm_psr) || redetect_confirm_psr <= psr_lost) {
    return Bad("redetect_confirm_psr", redetect_confirm_psr, "finite and > psr_lost");
  }
  if (!(redetect_confirm_apce_ratio >= 0.f && redetect_confirm_apce_ratio <= 1.f)) {
    return Bad("redetect_confirm_apce_ratio", redetect_confirm_apce_ratio, "in [0, 1]");
  }
  if (redetect_probation < 0 || redetect_probation > 100) {
    return Bad("redetect_probation", redetect_probation, "in [0, 100]");
  }
  if (!(redetect_distance_sigma > 0.f) || !finite(redetect_distance_sigma)) {
    return Bad("redetect_distance_sigma", redetect_distance_sigma, "> 0");
  }
  if (redetect_confirm_candidates < 1 || redetect_confirm_candidates > 16) {
    return Bad("redetect_confirm_candidates", redetect_confirm_candidates, "in [1, 16]");
  }
  if (block_search_after < 1) return Bad("block_search_after", block_search_after, ">= 1");
  if (block_search_interval < 1) {
    return Bad("block_search_interval", block_search_interval, ">= 1");
  }
  if (!(block_area_factor >= 1.f && block_area_factor <= 10.f)) {
    return Bad("block_area_factor", block_area_factor, "in [1, 10]");
  }
  if (block_grid < 1 || block_grid > 9) return Bad("block_grid", block_grid, "in [1, 9]");
  if (!(oov_area_factor >= 1.f && oov_area_factor <= 10.f)) {
    return Bad("oov_area_factor", oov_area_factor, "in [1, 10]");
  }
  if (oov_block_grid < 1 || oov_block_grid > 9) {
    return Bad("oov_block_grid", oov_block_grid, "in [1, 9]");
  }
  if (!(oov_interior_confirm_factor >= 1.f && oov_interior_confirm_factor <= 10.f)) {
    return Bad("oov_interior_confirm_factor", oov_interior_confirm_factor, "in [1, 10]");
  }
  if (max_blocks_per_frame < 0) {
    return Bad("max_blocks_per_frame", max_blocks_per_frame, ">= 0 (0: chosen by backend)");
  }
  if (!(redetect_size_blend >= 0.f && redetect_size_blend <= 1.f)) {
    return Bad("redetect_size_blend", redetect_size_blend, "in [0, 1]");
  }
  if (!(block_search_growth >= 1.f && block_search_growth <= 4.f)) {
    return Bad("block_search_growth", block_search_growth, "in [1, 4]");
  }
  if (block_search_max_grid < 1 || block_search_max_grid > 16) {
    return Bad("block_search_max_grid", block_search_max_grid, "in [1, 16]");
  }
  if (redetect_num_scales < 1 || redetect_num_scales > 7) {
    return Bad("redetect_num_scales", redetect_num_scales, "in [1, 7]");
  }
  if (!(redetect_scale_step >= 1.f && redetect_scale_step <= 4.f)) {
    return Bad("redetect_scale_step", redetect_scale_step, "in [1, 4]");
  }
  if (!(redetect_size_psr_penalty >= 0.f && redetect_size_psr_penalty <= 100.f)) {
    return Bad("redetect_size_psr_penalty", redetect_size_psr_penalty, "in [0, 100]");
  }
  if (trajectory_history < 1) return Bad("trajectory_history", trajectory_history, ">= 1");
  if (template_memory_size < 0 || template_memory_size > 64) {
    return Bad("template_memory_size", template_memory_size, "in [0, 64]");
  }
  if (template_interval < 1) return Bad("template_interval", template_interval, ">= 1");
  if (template_max_used < 1 || template_max_used > 10) {
    return Bad("template_max_used", template_max_used, "in [1, 10] (1 disables the memory)");
  }
  if (template_stride < 1) return Bad("template_stride", template_stride, ">= 1");
  if (!finite(template_sigmoid_center)) {
    return Bad("template_sigmoid_center", template_sigmoid_center, "finite");
  }
  if (!(template_sigmoid_slope > 0.f) || !finite(template_sigmoid_slope)) {
    return Bad("template_sigmoid_slope", template_sigmoid_slope, "> 0");
  }
  if (detector_interval < 1) return Bad("detector_interval", detector_interval, ">= 1");
  if (!finite(detector_psr)) return Bad("detector_psr", detector_psr, "finite");
  if (detector_num_scales < 1 || detector_num_scales > 15 || detector_num_scales % 2 == 0) {
    return Bad("detector_num_scales", detector_num_scales, "odd, in [1, 15]");
  }
  if (!(detector_scale_step > 1.f && detector_scale_step <= 4.f)) {
    return Bad("detector_scale_step", detector_scale_step, "in (1, 4]");
  }
  if (!(detector_stride >= 0.1f && detector_stride <= 1.f)) {
    return Bad("detector_stride", detector_stride, "in [0.1, 1]");
  }
  if (detector_candidates < 1 || detector_candidates > 16) {
    return Bad("detector_candidates", detector_candidates, "in [1, 16]");
  }
  if (!(detector_peak_ratio >= 0.f && detector_peak_ratio <= 2.f)) {
    return Bad("detector_peak_ratio", detector_peak_ratio, "in [0, 2] (0 disables the rule)");
  }
  if (!(psr_lost < psr_update && psr_update < psr_redetector)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "TrackerOptions: thresholds must satisfy psr_lost (T_m = ", psr_lost,
        ") < psr_update (T_t = ", psr_update, ") < psr_redetector (T_d = ", psr_redetector, ")"));
  }
  return absl::OkStatus();
}

const char* TrackStatusName(TrackStatus status) {
  switch (status) {
    case TrackStatus::kTracking:
      return "tracking";
    case TrackStatus::kUncertain:
      return "uncertain";
    case TrackStatus::kLost:
      return "lost";
    case TrackStatus::kRedetecting:
      return "redetecting";
    case TrackStatus::kAbsent:
      return "absent";
    case TrackStatus::kSearching:
      return "searching";
  }
  return "?";
}

}  // namespace wingman
