// Moving-object cue for re-detection: what moves against the background between two frames.
//
// A follower's camera moves, so a plain frame difference lights up the whole image. The
// background's motion between the previous frame and this one is estimated as a homography from
// a grid of points tracked with pyramidal Lucas-Kanade (RANSAC rejects the points on moving
// objects); the previous frame warped by it is subtracted from this one, and what still differs, in
// connected blobs, is where something moved on its own: a car on a road, a leader crossing the
// terrain. The tracker confirms the blobs with H_t while the target is lost
// (TrackerOptions::motion_redetect): the correlation filters alone cannot tell a small or turned
// target from the background patches that look like it, which do not move.
#ifndef WINGMAN_SERVICE_TRACKER_MOTION_H_
#define WINGMAN_SERVICE_TRACKER_MOTION_H_

#include <opencv2/core.hpp>
#include <vector>

namespace wingman::motion {

struct MotionOptions {
  float scale = 0.5f;           // the analysis runs on frames resized by this (0, 1]
  int grid_side = 17;           // grid_side^2 points tracked for the background motion
  int min_inliers = 20;         // fewer RANSAC inliers: no background motion, no blobs
  float diff_threshold = 25.f;  // gray levels (8-bit) of difference that count as motion
  int border = 4;        // analysis px: blobs this near the frame or the warp's edge are dropped
  float min_area = 4.f;  // analysis px: smaller blobs are noise
};

// A region that moved against the background, in the frame's px.
struct MovingBlob {
  cv::Rect2f box;
  cv::Point2f center;    // the difference-weighted centroid
  float area = 0.f;      // frame px of the blob
  float strength = 0.f;  // the blob's summed difference (8-bit levels x analysis px)
};

// The frame as the analysis sees it: 8-bit gray resized by `scale` (BGR converted, 16-bit
// stretched from its own min..max).
cv::Mat AnalysisImage(const cv::Mat& frame, float scale);
// The same into `out`, with `gray` for the full-size gray image (both reused when they fit).
void AnalysisImage(const cv::Mat& frame, float scale, cv::Mat* gray, cv::Mat* out);

// Buffers of MovingBlobs, kept from frame to frame so that a loss does not fault in fresh
// memory on every frame (docs/architecture.md, "Memory").
struct MotionWorkspace {
  cv::Mat warped, valid, invalid, ones, diff, moving, labels, stats, centroids;
  std::vector<cv::Point2f> from, to, a, b;
  std::vector<uchar> found, inlier;
  std::vector<float> error;
  std::vector<double> sum, sx, sy;
};

// The blobs of `gray` (an AnalysisImage) that differ from `prev_gray` after the background
// motion between them is compensated; strongest first. Empty when the background motion cannot
// be estimated. `homography` (optional) receives the prev -> current background homography of
// the analysis images (empty when none was found).
std::vector<MovingBlob> MovingBlobs(const cv::Mat& prev_gray, const cv::Mat& gray,
                                    const MotionOptions& options, cv::Mat* homography = nullptr,
                                    MotionWorkspace* workspace = nullptr);

// Frame to frame: keeps the previous analysis image.
class MotionDetector {
 public:
  explicit MotionDetector(const MotionOptions& options = {}) : options_(options) {}
  // The blobs that moved since the previous frame given (none on the first one after Reset, or
  // after a frame of another size).
  std::vector<MovingBlob> Step(const cv::Mat& frame);
  // Keeps `frame` as the previous one without analysing it.
  void Remember(const cv::Mat& frame);
  void Reset() { prev_.release(); }
  bool has_previous() const { return !prev_.empty(); }

 private:
  MotionOptions options_;
  MotionWorkspace workspace_;
  cv::Mat prev_, current_, gray_;
  cv::Size prev_frame_size_;
};

}  // namespace wingman::motion

#endif  // WINGMAN_SERVICE_TRACKER_MOTION_H_
