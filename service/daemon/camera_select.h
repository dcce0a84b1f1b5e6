// Day/thermal camera selection of a session that carries both cameras (proto CameraSelection).
//
// The rule: the day image's illumination is the mean gray level of the frame in 8-bit units
// (for BGR the luma 0.299 R + 0.587 G + 0.114 B, as cv::cvtColor; 16-bit frames are scaled by
// 1/257). The day camera is active while the scene is lit; the session switches to the thermal
// camera after `hold_frames` consecutive day frames darker than `dark_threshold`, and back to the
// day camera after `hold_frames` consecutive day frames brighter than `bright_threshold`. The gap
// between the two thresholds (hysteresis) and the hold keep a scene near one threshold, or a
// single dark or bright frame (a shadow, the sun in the lens), from flapping the choice.
// Defaults: dark 40, bright 60 (of 255: dusk, or a shaded forest, is below 40), hold 15 frames
// (half a second at 30 fps).
//
// Only day frames are measured (a thermal image says nothing about visible light); the thermal
// camera's frames are tracked while it is active and ignored otherwise.
#ifndef WINGMAN_SERVICE_DAEMON_CAMERA_SELECT_H_
#define WINGMAN_SERVICE_DAEMON_CAMERA_SELECT_H_

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace wingman::daemon {

// The mean gray level of an image in 8-bit units (see the file comment); 0 for an empty image.
double Illumination(const cv::Mat& image);

struct CameraSelectionOptions {
  double dark_threshold = 40.0;    // gray levels (0..255)
  double bright_threshold = 60.0;  // > dark_threshold
  int hold_frames = 15;            // 1..10000

  // INVALID_ARGUMENT naming the bad field.
  absl::Status Validate() const;
};

// The selection state machine (thread-compatible).
class CameraSelector {
 public:
  enum class Camera { kDay, kThermal };

  explicit CameraSelector(const CameraSelectionOptions& options) : options_(options) {}

  // Feeds one day frame's illumination; returns true when this frame switches the active camera.
  bool ObserveDay(double illumination);

  Camera active() const { return active_; }
  // Switches so far.
  int switches() const { return switches_; }

 private:
  CameraSelectionOptions options_;
  Camera active_ = Camera::kDay;
  int streak_ = 0;  // consecutive day frames that argue for the other camera
  int switches_ = 0;
};

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_CAMERA_SELECT_H_
