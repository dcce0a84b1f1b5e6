// Day/thermal camera selection (camera_select.h).
#include "service/daemon/camera_select.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace wingman::daemon {

double Illumination(const cv::Mat& image) {
  if (image.empty()) return 0.0;
  if (image.channels() == 3) {
    const cv::Scalar m = cv::mean(image);
    const double luma = 0.114 * m[0] + 0.587 * m[1] + 0.299 * m[2];  // B, G, R
    return image.depth() == CV_16U ? luma / 257.0 : luma;
  }
  const double m = cv::mean(image)[0];
  return image.depth() == CV_16U ? m / 257.0 : m;
}

absl::Status CameraSelectionOptions::Validate() const {
  if (!std::isfinite(dark_threshold) || dark_threshold < 0.0 || dark_threshold > 255.0) {
    return absl::InvalidArgumentError(absl::StrCat("camera_selection.dark_threshold = ",
                                                   dark_threshold, " must be in [0, 255]"));
  }
  if (!std::isfinite(bright_threshold) || bright_threshold <= dark_threshold ||
      bright_threshold > 255.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("camera_selection.bright_threshold = ", bright_threshold,
                     " must be in (dark_threshold = ", dark_threshold, ", 255]"));
  }
  if (hold_frames < 1 || hold_frames > 10000) {
    return absl::InvalidArgumentError(absl::StrCat("camera_selection.hold_frames = ", hold_frames,
                                                   " must be in [1, 10000]"));
  }
  return absl::OkStatus();
}

bool CameraSelector::ObserveDay(double illumination) {
  const bool argues_for_switch = active_ == Camera::kDay
                                     ? illumination < options_.dark_threshold
                                     : illumination > options_.bright_threshold;
  streak_ = argues_for_switch ? streak_ + 1 : 0;
  if (streak_ < options_.hold_frames) return false;
  active_ = active_ == Camera::kDay ? Camera::kThermal : Camera::kDay;
  streak_ = 0;
  ++switches_;
  return true;
}

}  // namespace wingman::daemon
