// The box Kalman filter against a hand-computed predict/correct step, and its behaviour on a
// constant-velocity track and through a gap without measurements.
#include "service/tracker/kalman.h"

#include <gtest/gtest.h>

namespace wingman {
namespace {

// By hand, P0 = I, Q = 0.1 I, R = I. Predict: P' = F F^T + Q, so P'(x,x) = 2.1, P'(x,vx) = 1,
// P'(vx,vx) = 1.1, P'(w,w) = 1.1. Correct with a center x observed 3 px right of the prediction:
// S(x,x) = 3.1, K(x) = 2.1 / 3.1, K(vx) = 1 / 3.1, so x = 10 + 3 * 2.1 / 3.1 = 12.0322581,
// vx = 3 / 3.1 = 0.9677419, P(x,x) = 2.1 - 2.1^2 / 3.1 = 0.6774194,
// P(vx,vx) = 1.1 - 1 / 3.1 = 0.7774194; w, observed 2 px wider: K(w) = 1.1 / 2.1,
// w = 20 + 2 * 1.1 / 2.1 = 21.0476190.
TEST(BoxKalmanFilterTest, OneStepMatchesHandComputation) {
  BoxKalmanFilter kf;
  kf.Init({0.f, 0.f, 20.f, 10.f});  // center (10, 5)
  const cv::Rect2f predicted = kf.Predict();
  EXPECT_NEAR(predicted.x + 0.5f * predicted.width, 10.f, 1e-6);
  EXPECT_NEAR(kf.covariance()(0, 0), 2.1, 1e-12);
  EXPECT_NEAR(kf.covariance()(0, 4), 1.0, 1e-12);
  EXPECT_NEAR(kf.covariance()(4, 4), 1.1, 1e-12);
  EXPECT_NEAR(kf.covariance()(2, 2), 1.1, 1e-12);
  // Observed: center (13, 5), size 22 x 10.
  kf.Correct({13.f - 11.f, 0.f, 22.f, 10.f});
  EXPECT_NEAR(kf.state()(0), 10.0 + 3.0 * 2.1 / 3.1, 1e-9);
  EXPECT_NEAR(kf.state()(4), 3.0 / 3.1, 1e-9);
  EXPECT_NEAR(kf.state()(1), 5.0, 1e-9);
  EXPECT_NEAR(kf.state()(5), 0.0, 1e-9);
  EXPECT_NEAR(kf.state()(2), 20.0 + 2.0 * 1.1 / 2.1, 1e-9);
  EXPECT_NEAR(kf.covariance()(0, 0), 2.1 / 3.1, 1e-9);
  EXPECT_NEAR(kf.covariance()(4, 4), 1.1 - 1.0 / 3.1, 1e-9);
  // The covariance stays symmetric.
  EXPECT_NEAR((kf.covariance() - kf.covariance().transpose()).norm(), 0.0, 1e-12);
}

// On a constant-velocity track the velocity converges, and through a gap without measurements
// the prediction continues the motion.
TEST(BoxKalmanFilterTest, LearnsVelocityAndPredictsThroughAGap) {
  BoxKalmanFilter kf;
  kf.Init({100.f, 50.f, 30.f, 20.f});
  for (int t = 1; t <= 40; ++t) {
    kf.Predict();
    kf.Correct({100.f + 3.f * t, 50.f - 1.5f * t, 30.f, 20.f});
  }
  EXPECT_NEAR(kf.velocity().x, 3.f, 0.05f);
  EXPECT_NEAR(kf.velocity().y, -1.5f, 0.05f);
  cv::Rect2f b;
  for (int t = 41; t <= 50; ++t) b = kf.Predict();  // occluded: prediction only
  EXPECT_NEAR(b.x, 100.f + 3.f * 50, 1.0f);
  EXPECT_NEAR(b.y, 50.f - 1.5f * 50, 1.0f);
  EXPECT_NEAR(b.width, 30.f, 0.1f);
  // Uncertainty grows without measurements.
  BoxKalmanFilter fresh;
  fresh.Init({0.f, 0.f, 10.f, 10.f});
  const double before = fresh.covariance()(0, 0);
  fresh.Predict();
  fresh.Predict();
  EXPECT_GT(fresh.covariance()(0, 0), before);
}

}  // namespace
}  // namespace wingman
