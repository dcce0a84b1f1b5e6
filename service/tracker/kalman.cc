#include "service/tracker/kalman.h"

#include <Eigen/Dense>

namespace wingman {
namespace {

using Observation = Eigen::Matrix<double, 4, 6>;

Observation ObservationMatrix() {
  Observation h = Observation::Zero();
  h.leftCols<4>().setIdentity();
  return h;
}

}  // namespace

BoxKalmanFilter::BoxKalmanFilter(const KalmanOptions& options) : options_(options) {
  transition_.setIdentity();
  transition_(0, 4) = 1.0;  // x += vx
  transition_(1, 5) = 1.0;  // y += vy
}

void BoxKalmanFilter::Init(const cv::Rect2f& box) {
  state_ << box.x + 0.5 * box.width, box.y + 0.5 * box.height, box.width, box.height, 0.0, 0.0;
  covariance_ = Covariance::Identity() * options_.initial_variance;
  initialized_ = true;
}

cv::Rect2f BoxKalmanFilter::Predict() {
  state_ = transition_ * state_;
  covariance_ = transition_ * covariance_ * transition_.transpose() +
                Covariance::Identity() * options_.process_noise;
  return box();
}

cv::Rect2f BoxKalmanFilter::Correct(const cv::Rect2f& observed) {
  static const Observation h = ObservationMatrix();
  Measurement z;
  z << observed.x + 0.5 * observed.width, observed.y + 0.5 * observed.height, observed.width,
      observed.height;
  const Eigen::Matrix4d s =
      h * covariance_ * h.transpose() + Eigen::Matrix4d::Identity() * options_.measurement_noise;
  // K = P H^T S^-1, through a Cholesky solve (S is symmetric positive definite).
  const Eigen::Matrix<double, 6, 4> k =
      s.llt().solve(h * covariance_.transpose()).transpose();
  state_ += k * (z - h * state_);
  covariance_ = (Covariance::Identity() - k * h) * covariance_;
  return box();
}

void BoxKalmanFilter::SetVelocity(cv::Point2f velocity) {
  state_(4) = velocity.x;
  state_(5) = velocity.y;
}

void BoxKalmanFilter::DampVelocity(double factor) {
  state_(4) *= factor;
  state_(5) *= factor;
}

cv::Rect2f BoxKalmanFilter::box() const {
  const float w = static_cast<float>(state_(2));
  const float h = static_cast<float>(state_(3));
  return {static_cast<float>(state_(0)) - 0.5f * w, static_cast<float>(state_(1)) - 0.5f * h, w,
          h};
}

cv::Point2f BoxKalmanFilter::velocity() const {
  return {static_cast<float>(state_(4)), static_cast<float>(state_(5))};
}

}  // namespace wingman
