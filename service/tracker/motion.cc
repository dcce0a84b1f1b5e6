#include "service/tracker/motion.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace wingman::motion {

void AnalysisImage(const cv::Mat& frame, float scale, cv::Mat* gray, cv::Mat* out) {
  const cv::Mat* source = &frame;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, *gray, cv::COLOR_BGR2GRAY);
    source = gray;
  } else if (frame.depth() == CV_16U) {
    double lo = 0.0, hi = 0.0;
    cv::minMaxLoc(frame, &lo, &hi);
    const double range = std::max(1.0, hi - lo);
    frame.convertTo(*gray, CV_8U, 255.0 / range, -lo * 255.0 / range);
    source = gray;
  }
  if (scale >= 1.f) {
    source->copyTo(*out);
  } else {
    cv::resize(*source, *out, cv::Size(), scale, scale, cv::INTER_AREA);
  }
}

cv::Mat AnalysisImage(const cv::Mat& frame, float scale) {
  cv::Mat gray, out;
  AnalysisImage(frame, scale, &gray, &out);
  return out;
}

std::vector<MovingBlob> MovingBlobs(const cv::Mat& prev_gray, const cv::Mat& gray,
                                    const MotionOptions& options, cv::Mat* homography,
                                    MotionWorkspace* workspace) {
  MotionWorkspace local;
  MotionWorkspace& w = workspace != nullptr ? *workspace : local;
  if (homography != nullptr) homography->release();
  std::vector<MovingBlob> blobs;
  if (prev_gray.empty() || prev_gray.size() != gray.size() || prev_gray.type() != CV_8UC1 ||
      gray.type() != CV_8UC1) {
    return blobs;
  }
  // The background's motion: points of the previous image on a regular grid tracked into this
  // one, a RANSAC homography over them. A grid rather than detected corners
  // (cv::goodFeaturesToTrack costs 10 ms at 640x360 here): LK drops the points without texture
  // (its minimum eigenvalue), RANSAC the ones on moving objects.
  std::vector<cv::Point2f>& from = w.from;
  from.clear();
  const int side = std::max(2, options.grid_side);
  const float margin = 8.f;
  const float step_x =
      (static_cast<float>(gray.cols) - 2.f * margin) / static_cast<float>(side - 1);
  const float step_y =
      (static_cast<float>(gray.rows) - 2.f * margin) / static_cast<float>(side - 1);
  if (step_x <= 0.f || step_y <= 0.f) return blobs;
  for (int r = 0; r < side; ++r) {
    for (int c = 0; c < side; ++c) {
      from.emplace_back(margin + static_cast<float>(c) * step_x,
                        margin + static_cast<float>(r) * step_y);
    }
  }
  std::vector<cv::Point2f>& to = w.to;
  std::vector<uchar>& found = w.found;
  cv::calcOpticalFlowPyrLK(
      prev_gray, gray, from, to, found, w.error, cv::Size(15, 15), 3,
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03), 0, 1e-3);
  std::vector<cv::Point2f>& a = w.a;
  std::vector<cv::Point2f>& b = w.b;
  a.clear();
  b.clear();
  for (size_t i = 0; i < from.size(); ++i) {
    if (found[i]) {
      a.push_back(from[i]);
      b.push_back(to[i]);
    }
  }
  if (static_cast<int>(a.size()) < options.min_inliers) return blobs;
  std::vector<uchar>& inlier = w.inlier;
  const cv::Mat h = cv::findHomography(a, b, cv::RANSAC, 1.5, inlier);
  if (h.empty() || cv::countNonZero(inlier) < options.min_inliers) return blobs;
  if (homography != nullptr) *homography = h.clone();

  // What differs once the previous image is moved onto this one, where both saw the scene.
  cv::warpPerspective(prev_gray, w.warped, h, gray.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  if (w.ones.size() != prev_gray.size()) w.ones.create(prev_gray.size(), CV_8UC1);
  w.ones.setTo(cv::Scalar(255));
  cv::warpPerspective(w.ones, w.valid, h, gray.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT);
  // Away from the warp's edge and the frame's border by `border` px.
  cv::rectangle(w.valid, cv::Rect(0, 0, w.valid.cols, w.valid.rows), cv::Scalar(0), 1);
  if (options.border > 0) {
    cv::erode(w.valid, w.valid, cv::Mat(), cv::Point(-1, -1), options.border);
  }
  cv::absdiff(gray, w.warped, w.diff);
  cv::GaussianBlur(w.diff, w.diff, cv::Size(5, 5), 0.0);
  cv::compare(w.valid, 0, w.invalid, cv::CMP_EQ);
  w.diff.setTo(0, w.invalid);
  cv::threshold(w.diff, w.moving, options.diff_threshold, 255, cv::THRESH_BINARY);

  const int n =
      cv::connectedComponentsWithStats(w.moving, w.labels, w.stats, w.centroids, 8, CV_32S);
  if (n <= 1) return blobs;
  w.sum.assign(n, 0.0);
  w.sx.assign(n, 0.0);
  w.sy.assign(n, 0.0);
  for (int y = 0; y < w.labels.rows; ++y) {
    const int* l = w.labels.ptr<int>(y);
    const uchar* d = w.diff.ptr<uchar>(y);
    for (int x = 0; x < w.labels.cols; ++x) {
      if (l[x] == 0) continue;
      w.sum[l[x]] += d[x];
      w.sx[l[x]] += static_cast<double>(d[x]) * x;
      w.sy[l[x]] += static_cast<double>(d[x]) * y;
    }
  }
  const float to_frame = 1.f / options.scale;
  for (int i = 1; i < n; ++i) {
    const int area = w.stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < options.min_area || w.sum[i] <= 0.0) continue;
    MovingBlob blob;
    blob.box = cv::Rect2f(static_cast<float>(w.stats.at<int>(i, cv::CC_STAT_LEFT)) * to_frame,
                          static_cast<float>(w.stats.at<int>(i, cv::CC_STAT_TOP)) * to_frame,
                          static_cast<float>(w.stats.at<int>(i, cv::CC_STAT_WIDTH)) * to_frame,
                          static_cast<float>(w.stats.at<int>(i, cv::CC_STAT_HEIGHT)) * to_frame);
    // Pixel centers: analysis px (x + 0.5) / scale - 0.5 in frame px.
    blob.center = {(static_cast<float>(w.sx[i] / w.sum[i]) + 0.5f) * to_frame - 0.5f,
                   (static_cast<float>(w.sy[i] / w.sum[i]) + 0.5f) * to_frame - 0.5f};
    blob.area = static_cast<float>(area) * to_frame * to_frame;
    blob.strength = static_cast<float>(w.sum[i]);
    blobs.push_back(blob);
  }
  std::sort(blobs.begin(), blobs.end(),
            [](const MovingBlob& x, const MovingBlob& y) { return x.strength > y.strength; });
  return blobs;
}

std::vector<MovingBlob> MotionDetector::Step(const cv::Mat& frame) {
  AnalysisImage(frame, options_.scale, &gray_, &current_);
  std::vector<MovingBlob> blobs;
  if (!prev_.empty() && prev_frame_size_ == frame.size()) {
    blobs = MovingBlobs(prev_, current_, options_, nullptr, &workspace_);
  }
  std::swap(prev_, current_);
  prev_frame_size_ = frame.size();
  return blobs;
}

void MotionDetector::Remember(const cv::Mat& frame) {
  AnalysisImage(frame, options_.scale, &gray_, &prev_);
  prev_frame_size_ = frame.size();
}

}  // namespace wingman::motion
