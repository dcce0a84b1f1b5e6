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
  const cv::Mat h = cv::findHomography(a, b, cv::RANSAC, 1.5, inlier, options.ransac_iterations);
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
  const int compared = cv::countNonZero(w.valid);
  if (compared == 0 ||
      cv::countNonZero(w.moving) > static_cast<double>(options.max_moving_fraction) * compared) {
    return blobs;
  }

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
  homography_.release();
  if (!prev_.empty() && prev_frame_size_ == frame.size()) {
    cv::Mat h;
    blobs = MovingBlobs(prev_, current_, options_, &h, &workspace_);
    if (!h.empty()) {
      // Analysis px to frame px: S^-1 H S with S = scale x the identity (pixel centers as in
      // MovingBlob::center are a half-pixel shift either side, which cancels to first order).
      const double s = options_.scale;
      const cv::Mat scale = (cv::Mat_<double>(3, 3) << s, 0, 0, 0, s, 0, 0, 0, 1);
      const cv::Mat unscale = (cv::Mat_<double>(3, 3) << 1 / s, 0, 0, 0, 1 / s, 0, 0, 0, 1);
      homography_ = unscale * h * scale;
    }
  }
  std::swap(prev_, current_);
  prev_frame_size_ = frame.size();
  return blobs;
}

void MotionDetector::Remember(const cv::Mat& frame) {
  AnalysisImage(frame, options_.scale, &gray_, &prev_);
  prev_frame_size_ = frame.size();
}

cv::Point2f Transform(const cv::Mat& h, cv::Point2f p) {
  if (h.empty()) return p;
  const double* m = h.ptr<double>(0);
  const double w = m[6] * p.x + m[7] * p.y + m[8];
  if (std::abs(w) < 1e-9) return p;
  return {static_cast<float>((m[0] * p.x + m[1] * p.y + m[2]) / w),
          static_cast<float>((m[3] * p.x + m[4] * p.y + m[5]) / w)};
}

void MovingTracks::Step(const std::vector<MovingBlob>& blobs, const cv::Mat& homography,
                        float gate) {
  ++steps_;
  // Where each track should be on this frame.
  std::vector<cv::Point2f> predicted;
  predicted.reserve(tracks_.size());
  for (const MovingTrack& t : tracks_) {
    predicted.push_back(Transform(homography, t.center) + t.velocity);
  }
  // Each blob (strongest first) to the nearest predicted track within the gate, else to the
  // nearest new track started on this step within the gate, else a new track.
  struct Joined {
    cv::Rect2f box;
    double sum = 0.0, sx = 0.0, sy = 0.0;
    bool any = false;
    void Add(const MovingBlob& b) {
      box = any ? (box | b.box) : b.box;
      sum += b.strength;
      sx += static_cast<double>(b.strength) * b.center.x;
      sy += static_cast<double>(b.strength) * b.center.y;
      any = true;
    }
    cv::Point2f Center() const {
      return {static_cast<float>(sx / sum), static_cast<float>(sy / sum)};
    }
  };
  std::vector<Joined> joined(tracks_.size());
  std::vector<Joined> fresh;
  std::vector<cv::Point2f> fresh_seed;
  // The index of the point nearest `c` within the gate, or -1.
  auto nearest = [gate](const std::vector<cv::Point2f>& points, cv::Point2f c) {
    int best = -1;
    float best_d = gate;
    for (size_t i = 0; i < points.size(); ++i) {
      const float d = static_cast<float>(cv::norm(c - points[i]));
      if (d <= best_d) {
        best = static_cast<int>(i);
        best_d = d;
      }
    }
    return best;
  };
  for (const MovingBlob& b : blobs) {
    if (!(b.strength > 0.f)) continue;
    if (const int t = nearest(predicted, b.center); t >= 0) {
      joined[t].Add(b);
      continue;
    }
    if (const int best = nearest(fresh_seed, b.center); best >= 0) {
      fresh[best].Add(b);
    } else {
      fresh.emplace_back();
      fresh.back().Add(b);
      fresh_seed.push_back(b.center);
    }
  }
  std::vector<MovingTrack> next;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    MovingTrack t = tracks_[i];
    if (joined[i].any) {
      const cv::Point2f c = joined[i].Center();
      const cv::Point2f own = c - Transform(homography, t.center);
      // A track seen for the first time again after misses: its velocity is per step.
      t.velocity = t.hits == 1 ? own : 0.5f * (t.velocity + own);
      t.center = c;
      t.box = joined[i].box;
      t.strength = static_cast<float>(joined[i].sum);
      ++t.hits;
      t.misses = 0;
    } else {
      if (++t.misses > max_misses_) continue;
      t.box = t.box + (predicted[i] - t.center);
      t.center = predicted[i];
    }
    next.push_back(t);
  }
  for (const Joined& j : fresh) {
    MovingTrack t;
    t.id = next_id_++;
    t.box = j.box;
    t.center = j.Center();
    t.strength = static_cast<float>(j.sum);
    t.first_center = t.center;
    t.first_step = steps_;
    next.push_back(t);
  }
  std::sort(next.begin(), next.end(), [](const MovingTrack& a, const MovingTrack& b) {
    return a.misses != b.misses ? a.misses < b.misses : a.strength > b.strength;
  });
  tracks_ = std::move(next);
}

}  // namespace wingman::motion
