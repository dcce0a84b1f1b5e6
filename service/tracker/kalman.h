// Constant-velocity Kalman filter of the target box (SPEC section 4, MPBTrack's motion
// prediction): state s = [x, y, w, h, vx, vy] (box center, size, center velocity per frame),
// observation z = [x, y, w, h] (H = [I 0]), transition x += vx, y += vy. Process noise
// Q = q I and measurement noise R = r I (defaults 0.1 and 1, as in the paper). It predicts the
// target while it is occluded, so that the local search can follow the prediction.
#ifndef WINGMAN_SERVICE_TRACKER_KALMAN_H_
#define WINGMAN_SERVICE_TRACKER_KALMAN_H_

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace wingman {

struct KalmanOptions {
  double process_noise = 0.1;      // q of Q = q I
  double measurement_noise = 1.0;  // r of R = r I
  double initial_variance = 1.0;   // P0 = initial_variance I
};

class BoxKalmanFilter {
 public:
  using State = Eigen::Matrix<double, 6, 1>;
  using Covariance = Eigen::Matrix<double, 6, 6>;
  using Measurement = Eigen::Matrix<double, 4, 1>;

  explicit BoxKalmanFilter(const KalmanOptions& options = {});

  // Starts at `box` (frame pixels) with zero velocity and P = P0.
  void Init(const cv::Rect2f& box);

  // Time update, one frame: s = F s, P = F P F^T + Q. Returns the predicted box.
  cv::Rect2f Predict();

  // Measurement update with an observed box: K = P H^T (H P H^T + R)^-1, s += K (z - H s),
  // P = (I - K H) P. Returns the corrected box.
  cv::Rect2f Correct(const cv::Rect2f& box);

  // Sets the center velocity (pixels per frame), e.g. after a re-initialization.
  void SetVelocity(cv::Point2f velocity);

  // Multiplies the velocity by `factor` (e.g. < 1 each frame of an occlusion, so that a long
  // prediction does not run away; 0 stops the prediction where it is).
  void DampVelocity(double factor);

  bool initialized() const { return initialized_; }
  const State& state() const { return state_; }
  const Covariance& covariance() const { return covariance_; }
  // The box of the current state.
  cv::Rect2f box() const;
  // Center velocity, pixels per frame.
  cv::Point2f velocity() const;

 private:
  KalmanOptions options_;
  Eigen::Matrix<double, 6, 6> transition_;
  State state_ = State::Zero();
  Covariance covariance_ = Covariance::Identity();
  bool initialized_ = false;
};

}  // namespace wingman

#endif  // WINGMAN_SERVICE_TRACKER_KALMAN_H_
