// The kernels' own types (kernels/types.h): geometry and its exchange with OpenCV's, rectangle
// algebra, arrays that keep their storage, and the cv::Mat bridges of kernels/opencv_interop.h.
#include "kernels/types.h"

#include <gtest/gtest.h>

#include <complex>
#include <cstdint>
#include <opencv2/core.hpp>

#include "kernels/opencv_interop.h"

namespace wingman::kernels {
namespace {

TEST(GeometryTest, ExchangesValuesWithOpenCv) {
  const Point2f p = cv::Point2f(1.5f, -2.f);
  EXPECT_EQ(p, Point2f(1.5f, -2.f));
  const cv::Point2f back = p;
  EXPECT_EQ(back, cv::Point2f(1.5f, -2.f));
  const Size s = cv::Size(640, 480);
  EXPECT_EQ(s.area(), 640 * 480);
  const cv::Size2f sf = Size2f(2.5f, 3.f);
  EXPECT_EQ(sf, cv::Size2f(2.5f, 3.f));
  const Rect r = cv::Rect(1, 2, 3, 4);
  const cv::Rect cr = r;
  EXPECT_EQ(cr, cv::Rect(1, 2, 3, 4));
  // Mixed arithmetic goes through the kernels' operators.
  EXPECT_EQ(p + cv::Point2f(0.5f, 2.f), Point2f(2.f, 0.f));
  EXPECT_EQ(0.5f * (p + p), p);
  Point2f q = p;
  q += cv::Point2f(1.f, 1.f);
  EXPECT_EQ(q, Point2f(2.5f, -1.f));
  EXPECT_EQ(Size(3, 4) * 2, Size(6, 8));
  EXPECT_EQ(Size(3, 4) + Size(1, 1), Size(4, 5));
  EXPECT_EQ(Point2f(Point(3, 4)), Point2f(3.f, 4.f));
}

TEST(GeometryTest, RectangleAlgebraMatchesOpenCv) {
  const cv::Rect a(-5, 3, 20, 10), b(8, -2, 7, 30), c(40, 40, 2, 2);
  EXPECT_EQ(Rect(a) & Rect(b), Rect(a & b));
  EXPECT_EQ(Rect(a) | Rect(b), Rect(a | b));
  EXPECT_TRUE((Rect(a) & Rect(c)).empty());
  EXPECT_EQ(Rect(a) | Rect(), Rect(a));
  EXPECT_EQ(Rect(a).br(), Point(15, 13));
  EXPECT_EQ(Rect(Point(1, 2), Size(3, 4)), Rect(1, 2, 3, 4));
}

TEST(Array2DTest, CreateKeepsLargeEnoughStorage) {
  Plane p(4, 15, 1.f);
  EXPECT_EQ(p.size(), Size(15, 4));
  EXPECT_EQ(p.at(3, 14), 1.f);
  const float* first = p.data();
  p.Create(6, 10);  // 60 values: no new memory
  EXPECT_EQ(p.data(), first);
  EXPECT_EQ(p.rows(), 6);
  EXPECT_EQ(p.cols(), 10);
  EXPECT_EQ(p.row(2), p.data() + 20);
  p.Create(10, 10);  // grows
  EXPECT_GE(p.capacity(), 100u);
  p.Assign(2, 2, 7.f);
  EXPECT_EQ(p.at(1, 1), 7.f);
  p.Release();
  EXPECT_TRUE(p.empty());
  EXPECT_EQ(p.capacity(), 0u);
}

TEST(Array2DTest, ViewsAndRowRanges) {
  Plane p(5, 3);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 3; ++c) p.at(r, c) = static_cast<float>(10 * r + c);
  }
  const PlaneView v = p;
  EXPECT_EQ(v.rows, 5);
  EXPECT_EQ(v.row(4)[2], 42.f);
  const PlaneView mid = v.RowRange(1, 3);
  EXPECT_EQ(mid.rows, 2);
  EXPECT_EQ(mid.row(0)[0], 10.f);
  EXPECT_EQ(mid.row(1)[1], 21.f);
}

TEST(OpenCvInteropTest, FramesAndPlanes) {
  cv::Mat bgr(3, 5, CV_8UC3, cv::Scalar(1, 2, 3));
  Frame f = FrameOf(bgr, 9);
  EXPECT_EQ(f.id, 9u);
  EXPECT_EQ(f.image.format, PixelFormat::kBgr8);
  EXPECT_EQ(f.image.size(), Size(5, 3));
  EXPECT_EQ(f.image.row<std::uint8_t>(2)[3 * 4 + 2], 3);
  bgr.release();  // the frame keeps the pixels
  EXPECT_EQ(f.image.row<std::uint8_t>(2)[3 * 4 + 2], 3);
  EXPECT_EQ(ImageViewOf(cv::Mat(2, 2, CV_16UC1)).format, PixelFormat::kGray16);
  EXPECT_TRUE(ImageViewOf(cv::Mat(2, 2, CV_32FC1)).empty());  // not a frame type
  EXPECT_TRUE(ImageViewOf(cv::Mat()).empty());
  const cv::Mat view_back = MatOf(f.image);
  EXPECT_EQ(view_back.type(), CV_8UC3);
  EXPECT_EQ(view_back.at<cv::Vec3b>(1, 1), cv::Vec3b(1, 2, 3));

  cv::Mat m(2, 3, CV_32FC1);
  for (int i = 0; i < 6; ++i) m.at<float>(i / 3, i % 3) = static_cast<float>(i);
  const Plane p = PlaneOf(m(cv::Rect(1, 0, 2, 2)));  // a view: copied row by row
  EXPECT_EQ(p.size(), Size(2, 2));
  EXPECT_EQ(p.at(1, 1), 5.f);
  EXPECT_EQ(PlaneViewOf(m).row(1)[2], 5.f);
  cv::Mat c(1, 2, CV_32FC2, cv::Scalar(1.f, -1.f));
  const ComplexPlane cp = ComplexPlaneOf(c);
  EXPECT_EQ(cp.at(0, 1), std::complex<float>(1.f, -1.f));
  EXPECT_EQ(MatOf(cp).at<cv::Vec2f>(0, 0), cv::Vec2f(1.f, -1.f));
}

}  // namespace
}  // namespace wingman::kernels
