// Turns a wingman.v1.Frame into a cv::Mat the tracker accepts, checking everything a client can
// get wrong: the pixel format, the size against the session's, the stride, truncated raw data,
// and encoded (JPEG/PNG) bytes that are not an image, are truncated, or decode to another size.
#ifndef WINGMAN_SERVICE_DAEMON_FRAME_DECODE_H_
#define WINGMAN_SERVICE_DAEMON_FRAME_DECODE_H_

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "wingman/v1/wingman.pb.h"

namespace wingman::daemon {

// A decoded frame. For raw formats `image` points into `storage` (no copy); keep them together.
struct DecodedFrame {
  std::string storage;  // the raw bytes taken from the request (raw formats only)
  cv::Mat image;        // CV_8UC1, CV_8UC3 (BGR) or CV_16UC1
};

// Decodes `frame`, taking its data (the request's data field is left empty). `expected` is the
// session's image size. INVALID_ARGUMENT naming the problem: unspecified format, a size other
// than `expected`, a stride below width x bytes per pixel (or odd for GRAY16), fewer bytes than
// the size and stride need, encoded bytes that are not a JPEG/PNG, are truncated, fail to
// decode, or decode to another size or an unsupported type.
absl::StatusOr<DecodedFrame> DecodeFrame(wingman::v1::Frame* frame, cv::Size expected);

// Name of a pixel format ("GRAY8", ...).
const char* PixelFormatName(wingman::v1::PixelFormat format);

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_FRAME_DECODE_H_
