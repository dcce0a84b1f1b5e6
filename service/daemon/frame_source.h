// Frames a session reads itself (OpenSessionRequest.source) instead of receiving them through
// Track: a camera process that is part of the daemon. The source string is one of
//   - a V4L2 device index ("0", "1", ...): cv::VideoCapture(index, CAP_V4L2), live;
//   - a GStreamer pipeline (contains '!', ending in an appsink): CAP_GSTREAMER, live;
//   - a folder of image files (or an OTB sequence folder with img/): its .jpg/.png files in name
//     order, read with IMREAD_UNCHANGED (16-bit thermal PNGs stay 16-bit);
//   - an image-sequence pattern with a printf field ("frames/%06d.jpg"): CAP_IMAGES;
//   - a video file: cv::VideoCapture (FFmpeg).
// Files are played at a frame rate (the video's, else 30 fps, or the session's source_fps);
// live sources deliver at their own rate.
#ifndef WINGMAN_SERVICE_DAEMON_FRAME_SOURCE_H_
#define WINGMAN_SERVICE_DAEMON_FRAME_SOURCE_H_

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "absl/status/statusor.h"

namespace wingman::daemon {

class FrameSource {
 public:
  // Opens a source and reads its first frame (to learn the image size and type). NOT_FOUND for a
  // missing file or folder; INVALID_ARGUMENT naming the source when OpenCV cannot open or read it.
  static absl::StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& spec);

  // The next frame (the first one on the first call); an empty Mat at the end of a file source.
  // UNAVAILABLE when a live source stops delivering.
  absl::StatusOr<cv::Mat> Next();

  const std::string& spec() const { return spec_; }
  bool live() const { return live_; }
  // The rate a file plays at when the session gives none: the video's, else 30.
  double native_fps() const { return native_fps_; }
  cv::Size size() const { return first_.size(); }
  int type() const { return first_.type(); }

 private:
  FrameSource() = default;
  std::string spec_;
  bool live_ = false;
  double native_fps_ = 30.0;
  std::unique_ptr<cv::VideoCapture> capture_;  // video, pattern, device, pipeline
  std::vector<std::string> files_;             // folder
  size_t next_file_ = 0;
  cv::Mat first_;
  bool first_taken_ = false;
};

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_FRAME_SOURCE_H_
