// End-to-end accuracy of range and bearing through the service: a planar textured target of
// known size (0.5 m x 0.3 m) flies a known 3-D path in front of a pinhole camera with radial
// distortion; its frames are rendered by projecting its corners (cv::projectPoints) and warping
// its texture, streamed into an in-process daemon, and the answers are compared with the truth:
// median relative range error under 10% and bearing errors under 1 degree. The follower itself
// flies forward at 2.5 m/s (world frame = body frame at frame 0, camera = body), asks for the
// follow waypoint every frame, and the answers are checked against the fusion and follow rules.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "client/client.h"
#include "service/daemon/log.h"
#include "service/daemon/server.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;

constexpr double kFx = 500.0, kFy = 500.0, kCx = 320.0, kCy = 240.0, kK1 = -0.1;
constexpr double kWidthM = 0.5, kHeightM = 0.3;

struct Truth {
  double range_m, azimuth_rad, elevation_rad;
};

// The target's center in the camera frame at frame i: it recedes from 5 to 7 m while drifting
// right and up.
cv::Point3d Center(int i) {
  const double t = i / 39.0;
  return {-0.6 + 1.2 * t, 0.25 - 0.4 * t, 5.0 + 2.0 * t};
}

cv::Mat Texture() {
  cv::Mat tex(60, 100, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(tex, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(tex, tex, {0, 0}, 2.0);
  cv::rectangle(tex, {0, 0}, {99, 59}, cv::Scalar(20, 20, 20), 6);
  cv::line(tex, {0, 0}, {99, 59}, cv::Scalar(240, 240, 240), 4);
  cv::line(tex, {99, 0}, {0, 59}, cv::Scalar(240, 240, 240), 4);
  return tex;
}

// Renders frame i and returns the target's projected bounding box.
cv::Rect2f Render(int i, const cv::Mat& background, const cv::Mat& texture, cv::Mat* frame) {
  const cv::Point3d c = Center(i);
  const std::vector<cv::Point3d> corners = {{c.x - kWidthM / 2, c.y - kHeightM / 2, c.z},
                                            {c.x + kWidthM / 2, c.y - kHeightM / 2, c.z},
                                            {c.x + kWidthM / 2, c.y + kHeightM / 2, c.z},
                                            {c.x - kWidthM / 2, c.y + kHeightM / 2, c.z}};
  const cv::Matx33d k(kFx, 0, kCx, 0, kFy, kCy, 0, 0, 1);
  std::vector<cv::Point2d> px;
  cv::projectPoints(corners, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                    std::vector<double>{kK1, 0, 0, 0}, px);
  std::vector<cv::Point2f> dst(px.begin(), px.end());
  const std::vector<cv::Point2f> src = {{0, 0},
                                        {static_cast<float>(texture.cols), 0},
                                        {static_cast<float>(texture.cols), static_cast<float>(texture.rows)},
                                        {0, static_cast<float>(texture.rows)}};
  const cv::Mat h = cv::getPerspectiveTransform(src, dst);
  cv::Mat warped, mask;
  cv::warpPerspective(texture, warped, h, background.size(), cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(texture.size(), CV_8UC1, cv::Scalar(255)), mask, h, background.size(),
                      cv::INTER_LINEAR);
  *frame = background.clone();
  warped.copyTo(*frame, mask > 127);
  return cv::boundingRect(dst);
}

Truth TruthAt(int i) {
  const cv::Point3d c = Center(i);
  return {std::sqrt(c.x * c.x + c.y * c.y + c.z * c.z), std::atan2(c.x, c.z), std::atan2(-c.y, c.z)};
}

TEST(AccuracyTest, RangeAndBearingOfAKnownTargetThroughTheService) {
  daemon::SetLogLevel(daemon::LogLevel::kWarn);
  daemon::Server server({});
  ASSERT_TRUE(server.Start("127.0.0.1:0").ok());
  ClientOptions co;
  co.address = server.address();
  auto client = Client::Connect(co);
  ASSERT_TRUE(client.ok());

  v1::OpenSessionRequest req;
  req.set_session_id("flight");
  req.set_image_width(640);
  req.set_image_height(480);
  auto* k = req.mutable_intrinsics();
  k->set_fx(kFx);
  k->set_fy(kFy);
  k->set_cx(kCx);
  k->set_cy(kCy);
  for (double d : {kK1, 0.0, 0.0, 0.0}) k->add_distortion(d);
  req.set_target_size_m(kWidthM);  // the larger side
  req.mutable_geometry()->set_smoothing_frames(3);
  req.set_backend(v1::BACKEND_CPU);
  ASSERT_TRUE((*client)->OpenSession(req).ok());

  cv::Mat background(480, 640, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(background, cv::RNG::UNIFORM, 60, 200);
  cv::GaussianBlur(background, background, {0, 0}, 6.0);
  const cv::Mat texture = Texture();

  auto stream = (*client)->StartTrack("flight");
  ASSERT_TRUE(stream.ok());
  std::vector<double> range_err, az_err, el_err;
  int trajectory_answers = 0;
  for (int i = 0; i < 40; ++i) {
    cv::Mat frame;
    const cv::Rect2f box = Render(i, background, texture, &frame);
    ASSERT_TRUE((*stream)->Send(*MakeRawFrame(frame, i * 40'000'000LL), i,
                                i == 0 ? std::optional<cv::Rect2f>(box) : std::nullopt)
                    .ok());
    auto r = (*stream)->Receive();
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_TRUE(r->range_bearing().valid()) << "frame " << i << " status " << r->status();
    const Truth t = TruthAt(i);
    range_err.push_back(std::abs(r->range_bearing().range_m() - t.range_m) / t.range_m);
    az_err.push_back(std::abs(r->range_bearing().azimuth_rad() - t.azimuth_rad));
    el_err.push_back(std::abs(r->range_bearing().elevation_rad() - t.elevation_rad));

    // The follow waypoint: follower at (0, 0, 0.1 i), the leader truly at follower + Center(i).
    const cv::Point3d follower(0.0, 0.0, 0.1 * i);
    const cv::Point3d leader = follower + Center(i);
    v1::GetFollowWaypointRequest wreq;
    wreq.set_session_id("flight");
    wreq.mutable_follower_pose()->mutable_position()->set_z(follower.z);
    wreq.mutable_follower_pose()->set_timestamp_ns(i * 40'000'000LL);
    if (i % 10 == 5) {  // a broadcast 3 m off: the broadcast wins
      wreq.mutable_leader_broadcast()->set_x(leader.x + 3.0);
      wreq.mutable_leader_broadcast()->set_y(leader.y);
      wreq.mutable_leader_broadcast()->set_z(leader.z);
    } else if (i % 10 == 7) {  // a broadcast that agrees within the tolerance: vision wins
      wreq.mutable_leader_broadcast()->set_x(leader.x + 0.3);
      wreq.mutable_leader_broadcast()->set_y(leader.y);
      wreq.mutable_leader_broadcast()->set_z(leader.z);
    }
    auto wp = (*client)->GetFollowWaypoint(wreq);
    ASSERT_TRUE(wp.ok()) << wp.status();
    ASSERT_TRUE(wp->valid());
    EXPECT_EQ(wp->source(), i % 10 == 5 ? v1::LEADER_SOURCE_BROADCAST : v1::LEADER_SOURCE_VISION)
        << "frame " << i;
    const cv::Point3d fused(wp->leader_position().x(), wp->leader_position().y(),
                            wp->leader_position().z());
    const cv::Point3d goal(wp->waypoint().x(), wp->waypoint().y(), wp->waypoint().z());
    if (wp->source() == v1::LEADER_SOURCE_VISION) {
      EXPECT_LT(cv::norm(fused - leader), 0.1 * cv::norm(Center(i))) << "frame " << i;
    }
    if (wp->selection() == v1::WAYPOINT_SELECTION_TRAJECTORY) {
      ++trajectory_answers;
      EXPECT_GE(cv::norm(goal - fused), 3.0 - 1e-9) << "frame " << i;
    } else {
      EXPECT_NEAR(cv::norm(goal - fused), 3.0, 1e-6) << "frame " << i;  // a fallback point
    }
  }
  // The leader covers about 6 m in the world: the later waypoints come from its trajectory.
  EXPECT_GE(trajectory_answers, 10);
  ASSERT_TRUE((*stream)->Finish().ok());
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double deg = M_PI / 180.0;
  EXPECT_LT(range_err[0], 0.03);  // the init box itself
  EXPECT_LT(median(range_err), 0.10);
  EXPECT_LT(median(az_err), 1.0 * deg);
  EXPECT_LT(median(el_err), 1.0 * deg);
  EXPECT_LT(*std::max_element(az_err.begin(), az_err.end()), 1.0 * deg);
  EXPECT_LT(*std::max_element(el_err.begin(), el_err.end()), 1.0 * deg);
  std::printf("median relative range error %.4f, max %.4f; median bearing error az %.4f el %.4f deg\n",
              median(range_err), *std::max_element(range_err.begin(), range_err.end()),
              median(az_err) / deg, median(el_err) / deg);
  server.Shutdown();
}

}  // namespace
}  // namespace wingman
