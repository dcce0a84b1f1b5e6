// The kernels' pixel containers (kernels/types.h) and OpenCV's cv::Mat, for the callers that use
// OpenCV (the tracker, the service, the tests). Header-only: the kernels library itself does not
// include it and needs no OpenCV.
#ifndef WINGMAN_KERNELS_OPENCV_INTEROP_H_
#define WINGMAN_KERNELS_OPENCV_INTEROP_H_

#include <algorithm>
#include <complex>
#include <cstdint>
#include <cstring>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>

#include "kernels/backend.h"
#include "kernels/types.h"

namespace wingman::kernels {

// The pixel format of a frame type: CV_8UC1, CV_8UC3 (BGR) or CV_16UC1; none for any other.
inline std::optional<PixelFormat> PixelFormatOf(int cv_type) {
  switch (cv_type) {
    case CV_8UC1:
      return PixelFormat::kGray8;
    case CV_8UC3:
      return PixelFormat::kBgr8;
    case CV_16UC1:
      return PixelFormat::kGray16;
    default:
      return std::nullopt;
  }
}

inline int CvTypeOf(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBgr8:
      return CV_8UC3;
    case PixelFormat::kGray16:
      return CV_16UC1;
    case PixelFormat::kGray8:
      break;
  }
  return CV_8UC1;
}

// A view of `image`'s pixels: empty (no data) for an empty image or a type other than CV_8UC1,
// CV_8UC3 and CV_16UC1, which the backends then refuse (CheckFrame).
inline ImageView ImageViewOf(const cv::Mat& image) {
  const std::optional<PixelFormat> format = PixelFormatOf(image.type());
  if (image.empty() || !format || image.dims != 2) return {};
  return {image.data, image.cols, image.rows, image.step[0], *format};
}

// A frame on `image` that keeps it alive (cv::Mat shares its pixels; nothing is copied).
inline Frame FrameOf(const cv::Mat& image, std::uint64_t id) {
  auto keep = std::make_shared<const cv::Mat>(image);
  Frame frame{ImageViewOf(*keep), id, nullptr};
  frame.owner = std::move(keep);
  return frame;
}

// A cv::Mat header on a view's pixels (no copy; valid as long as the pixels are).
inline cv::Mat MatOf(const ImageView& view) {
  if (view.empty()) return {};
  return cv::Mat(view.height, view.width, CvTypeOf(view.format),
                 const_cast<std::uint8_t*>(view.data), view.stride);
}

// A cv::Mat header on an array's values (CV_32FC1 / CV_32FC2; no copy: writes go to the array).
inline cv::Mat MatOf(Plane& plane) {
  return cv::Mat(plane.rows(), plane.cols(), CV_32FC1, plane.data());
}
inline cv::Mat MatOf(ComplexPlane& plane) {
  return cv::Mat(plane.rows(), plane.cols(), CV_32FC2, plane.data());
}
// The same for reading (the header must not be written through).
inline cv::Mat MatOf(const Plane& plane) {
  return cv::Mat(plane.rows(), plane.cols(), CV_32FC1, const_cast<float*>(plane.data()));
}
inline cv::Mat MatOf(const ComplexPlane& plane) {
  return cv::Mat(plane.rows(), plane.cols(), CV_32FC2,
                 const_cast<std::complex<float>*>(plane.data()));
}

// A view of a CV_32FC1 matrix's values (CV_Assert on other types).
inline PlaneView PlaneViewOf(const cv::Mat& m) {
  CV_Assert(m.type() == CV_32FC1 && m.dims == 2);
  return {m.ptr<float>(), m.rows, m.cols, m.step[0] / sizeof(float)};
}

// A cv::Mat header on a view's values (no copy).
inline cv::Mat MatOf(const PlaneView& view) {
  return cv::Mat(view.rows, view.cols, CV_32FC1, const_cast<float*>(view.data),
                 view.stride * sizeof(float));
}

// Copies of a CV_32FC1 (PlaneOf) or CV_32FC2 (ComplexPlaneOf) matrix; CV_Assert on other types.
inline Plane PlaneOf(const cv::Mat& m) {
  CV_Assert(m.type() == CV_32FC1);
  Plane out(m.rows, m.cols);
  for (int r = 0; r < m.rows; ++r) std::memcpy(out.row(r), m.ptr<float>(r), m.cols * sizeof(float));
  return out;
}
inline ComplexPlane ComplexPlaneOf(const cv::Mat& m) {
  CV_Assert(m.type() == CV_32FC2);
  ComplexPlane out(m.rows, m.cols);
  for (int r = 0; r < m.rows; ++r) {
    const auto* src = m.ptr<std::complex<float>>(r);
    std::copy(src, src + m.cols, out.row(r));
  }
  return out;
}

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_OPENCV_INTEROP_H_
