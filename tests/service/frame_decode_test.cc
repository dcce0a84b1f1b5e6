// Tests of the daemon's frame decoding (service/daemon/frame_decode.h): raw formats with padded
// strides (no copy), encoded PNG/JPEG of each pixel type, and the rejections with their messages.
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/match.h"
#include "service/daemon/frame_decode.h"

namespace wingman::daemon {
namespace {

namespace v1 = wingman::v1;

cv::Mat Ramp16(int w, int h) {
  cv::Mat m(h, w, CV_16UC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) m.at<uint16_t>(y, x) = static_cast<uint16_t>(1000 + 37 * x + 101 * y);
  }
  return m;
}

TEST(FrameDecodeTest, Gray16WithPaddedStrideKeepsEveryPixel) {
  const cv::Mat src = Ramp16(20, 17);
  const int stride = 20 * 2 + 6;
  v1::Frame f;
  f.set_format(v1::PIXEL_FORMAT_GRAY16);
  f.set_width(20);
  f.set_height(17);
  f.set_stride_bytes(stride);
  std::string data(stride * 17, '\0');
  for (int y = 0; y < 17; ++y) std::memcpy(&data[y * stride], src.ptr(y), 40);
  f.set_data(data);
  auto d = DecodeFrame(&f, {20, 17});
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->image.type(), CV_16UC1);
  EXPECT_EQ(d->image.step, static_cast<size_t>(stride));
  EXPECT_EQ(cv::norm(d->image, src, cv::NORM_INF), 0.0);
  EXPECT_TRUE(f.data().empty());  // the bytes moved into the decoded frame
}

TEST(FrameDecodeTest, LastRowMayOmitItsPadding) {
  v1::Frame f;
  f.set_format(v1::PIXEL_FORMAT_GRAY8);
  f.set_width(16);
  f.set_height(16);
  f.set_stride_bytes(32);
  f.set_data(std::string(32 * 15 + 16, 'a'));
  EXPECT_TRUE(DecodeFrame(&f, {16, 16}).ok());
  f.set_data(std::string(32 * 15 + 15, 'a'));
  auto d = DecodeFrame(&f, {16, 16});
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(d.status().message(), "needs 496")) << d.status();
}

TEST(FrameDecodeTest, EncodedFramesDecodeToTheirPixelTypes) {
  const cv::Mat gray16 = Ramp16(32, 24);
  std::vector<uchar> buf;
  ASSERT_TRUE(cv::imencode(".png", gray16, buf));
  v1::Frame f;
  f.set_format(v1::PIXEL_FORMAT_PNG);
  f.set_data(buf.data(), buf.size());
  auto d = DecodeFrame(&f, {32, 24});
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->image.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(d->image, gray16, cv::NORM_INF), 0.0);

  cv::Mat bgra(24, 32, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  ASSERT_TRUE(cv::imencode(".png", bgra, buf));
  f.set_data(buf.data(), buf.size());
  d = DecodeFrame(&f, {32, 24});
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->image.type(), CV_8UC3);

  cv::Mat bgr(24, 32, CV_8UC3, cv::Scalar(50, 100, 150));
  ASSERT_TRUE(cv::imencode(".jpg", bgr, buf));
  f.set_format(v1::PIXEL_FORMAT_JPEG);
  f.set_data(buf.data(), buf.size());
  d = DecodeFrame(&f, {32, 24});
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->image.type(), CV_8UC3);
  EXPECT_NEAR(d->image.at<cv::Vec3b>(10, 10)[2], 150, 4);
}

TEST(FrameDecodeTest, RejectionsNameTheProblem) {
  v1::Frame f;
  f.set_format(v1::PIXEL_FORMAT_GRAY16);
  f.set_width(16);
  f.set_height(16);
  f.set_stride_bytes(33);
  f.set_data(std::string(33 * 16, 'a'));
  EXPECT_TRUE(absl::StrContains(DecodeFrame(&f, {16, 16}).status().message(), "odd"));
  f.set_stride_bytes(20);
  EXPECT_TRUE(absl::StrContains(DecodeFrame(&f, {16, 16}).status().message(), "stride 20"));
  f.set_stride_bytes(0);
  f.set_height(15);
  EXPECT_TRUE(absl::StrContains(DecodeFrame(&f, {16, 16}).status().message(), "16x15"));
  f.set_format(v1::PIXEL_FORMAT_PNG);
  f.set_data("not a png at all, just text");
  EXPECT_TRUE(absl::StrContains(DecodeFrame(&f, {16, 16}).status().message(), "not a PNG"));
  f.set_format(v1::PIXEL_FORMAT_JPEG);
  f.set_data(std::string("\xFF\xD8\x01\x02\x03\x04\xFF\xD9", 8));
  auto d = DecodeFrame(&f, {16, 16});
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(absl::StrContains(d.status().message(), "could not be decoded")) << d.status();
  // A JPEG of another size is refused from its header, before decoding.
  cv::Mat other(30, 40, CV_8UC3, cv::Scalar(1, 2, 3));
  std::vector<uchar> buf;
  ASSERT_TRUE(cv::imencode(".jpg", other, buf));
  f.set_data(buf.data(), buf.size());
  d = DecodeFrame(&f, {16, 16});
  EXPECT_TRUE(absl::StrContains(d.status().message(), "JPEG is 40x30")) << d.status();
  f.set_format(static_cast<v1::PixelFormat>(42));
  EXPECT_TRUE(absl::StrContains(DecodeFrame(&f, {16, 16}).status().message(), "pixel format"));
}

}  // namespace
}  // namespace wingman::daemon
