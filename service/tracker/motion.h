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
  // RANSAC's iterations at most: 500 find the background when at least a quarter of the points
  // are on it (86 %, 98 % at 30 %); a frame mostly covered by something moving (a car that
  // approaches) costs 3 ms instead of the 12 ms of OpenCV's default 2000.
  int ransac_iterations = 500;
  float diff_threshold = 25.f;  // gray levels (8-bit) of difference that count as motion
  int border = 4;        // analysis px: blobs this near the frame or the warp's edge are dropped
  float min_area = 4.f;  // analysis px: smaller blobs are noise
  // More than this share of the compared area differing: the background's motion was not
  // explained (sensor noise, a flash, a shake the homography missed), so no blobs at all.
  float max_moving_fraction = 0.25f;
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
  void Reset() {
    prev_.release();
    homography_.release();
  }
  bool has_previous() const { return !prev_.empty(); }
  // The background's motion found by the last Step, previous -> that frame, in frame px (3x3
  // CV_64F); empty when that Step found none.
  const cv::Mat& homography() const { return homography_; }

 private:
  MotionOptions options_;
  MotionWorkspace workspace_;
  cv::Mat prev_, current_, gray_, homography_;
  cv::Size prev_frame_size_;
};

// A moving object followed from frame to frame: the blobs of one thing on consecutive frames
// (a car's front and back are often two blobs; they join one track).
struct MovingTrack {
  int id = 0;
  cv::Rect2f box;            // this step's blobs' bounding box, frame px
  cv::Point2f center;        // their strength-weighted center
  float strength = 0.f;      // their summed strength
  cv::Point2f first_center;  // where it was first seen (that frame's px)
  int first_step = 0;        // the step it was first seen on (1: the first Step after Reset)
  int hits = 1;              // steps it was seen on
  int misses = 0;            // steps since it was last seen (0: seen on the latest one)
  cv::Point2f velocity;      // its own motion against the background, px per step
};

// Moving blobs associated over steps: a track's last center is carried into the next frame by the
// background's homography and its own velocity, and the blobs whose centers fall within `gate`
// px of that prediction continue it (each blob joins the nearest such track); the others start
// tracks of their own (blobs within `gate` of a stronger new one join it). A track not seen for
// more than max_misses steps is dropped.
class MovingTracks {
 public:
  explicit MovingTracks(int max_misses = 2) : max_misses_(max_misses) {}
  // One analysed frame's blobs; `homography`: previous -> this frame, frame px (empty: none, the
  // identity is used).
  void Step(const std::vector<MovingBlob>& blobs, const cv::Mat& homography, float gate);
  void Reset() {
    tracks_.clear();
    steps_ = 0;
  }
  const std::vector<MovingTrack>& tracks() const { return tracks_; }
  int steps() const { return steps_; }

 private:
  int max_misses_;
  int next_id_ = 1;
  int steps_ = 0;
  std::vector<MovingTrack> tracks_;
};

// `p` moved by the homography `h` (3x3 CV_64F; empty: unchanged).
cv::Point2f Transform(const cv::Mat& h, cv::Point2f p);

}  // namespace wingman::motion

#endif  // WINGMAN_SERVICE_TRACKER_MOTION_H_
