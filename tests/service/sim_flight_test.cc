// End to end through the service on wingman-sim flights: a day flight and a thermal flight with
// other intrinsics, distortion, target size and path are rendered by service/sim in memory and
// streamed into one in-process daemon as two sessions at once (two camera threads), each with the
// simulator's calibration (intrinsics, distortion, camera_to_body, target size). The answers are
// compared with the simulator's truth: median relative range error under 10% and median bearing
// errors under 1 degree on the frames where the leader is visible and the daemon measured it; the
// follow waypoints (asked every third frame with the simulator's follower pose, as SLAM would
// give it) must lie on the leader's true past path and, when taken from the trajectory, at least
// the safety distance from the fused leader position.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "client/client.h"
#include "service/daemon/log.h"
#include "service/daemon/server.h"
#include "service/sim/simulator.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;

struct FlightResult {
  std::string label;
  int visible = 0, measured = 0, false_measurements = 0, waypoints = 0, trajectory_waypoints = 0;
  std::vector<double> range_err, az_err_deg, el_err_deg, waypoint_path_m;
  double min_safety_margin_m = std::numeric_limits<double>::infinity();
  std::string failure;  // empty when the stream ran to the end
};

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

v1::Transform ToTransform(const sim::Pose& p) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r(i, j) = p.rotation(i, j);
  }
  const Eigen::Quaterniond q(r);
  v1::Transform t;
  t.set_qw(q.w());
  t.set_qx(q.x());
  t.set_qy(q.y());
  t.set_qz(q.z());
  t.set_tx(p.position[0]);
  t.set_ty(p.position[1]);
  t.set_tz(p.position[2]);
  return t;
}

// Streams one flight into a session of `address` and scores the answers.
FlightResult Fly(const std::string& address, const sim::SimOptions& options, const std::string& id) {
  FlightResult out;
  out.label = id;
  auto sim = sim::FlightSimulator::Create(options);
  if (!sim.ok()) {
    out.failure = std::string(sim.status().message());
    return out;
  }
  ClientOptions co;
  co.address = address;
  auto client = Client::Connect(co);
  if (!client.ok()) {
    out.failure = std::string(client.status().message());
    return out;
  }
  const sim::CameraModel& cam = options.camera;
  v1::OpenSessionRequest req;
  req.set_session_id(id);
  req.set_image_width(cam.image_size.width);
  req.set_image_height(cam.image_size.height);
  req.set_camera_type(options.look == sim::Look::kThermal ? v1::CAMERA_TYPE_THERMAL
                                                          : v1::CAMERA_TYPE_DAY);
  auto* k = req.mutable_intrinsics();
  k->set_fx(cam.fx);
  k->set_fy(cam.fy);
  k->set_cx(cam.cx);
  k->set_cy(cam.cy);
  for (double d : cam.distortion) k->add_distortion(d);
  req.set_target_size_m(std::max(options.target_size_m.width, options.target_size_m.height));
  *req.mutable_camera_to_body() = ToTransform(options.camera_to_body);
  req.set_backend(v1::BACKEND_CPU);
  if (auto info = (*client)->OpenSession(req); !info.ok()) {
    out.failure = std::string(info.status().message());
    return out;
  }
  auto stream = (*client)->StartTrack(id);
  if (!stream.ok()) {
    out.failure = std::string(stream.status().message());
    return out;
  }
  constexpr double kDeg = 180.0 / M_PI;
  for (int i = 0; i < (*sim)->size(); ++i) {
    auto frame = (*sim)->Render(i);
    if (!frame.ok()) {
      out.failure = std::string(frame.status().message());
      return out;
    }
    const sim::FrameTruth& t = frame->truth;
    const int64_t ts = static_cast<int64_t>(std::llround(t.timestamp_s * 1e9));
    auto msg = MakeRawFrame(frame->image, ts);
    std::optional<cv::Rect2f> init;
    if (i == 0) init = *t.box;  // the flights start with the leader in view
    if (auto s = (*stream)->Send(*std::move(msg), i, init); !s.ok()) {
      out.failure = std::string(s.message());
      return out;
    }
    auto r = (*stream)->Receive();
    if (!r.ok()) {
      out.failure = std::string(r.status().message());
      return out;
    }
    const v1::RangeBearing& rb = r->range_bearing();
    if (t.visible) {
      ++out.visible;
      if (rb.valid()) {
        ++out.measured;
        out.range_err.push_back(std::abs(rb.range_m() - t.range_bearing.range_m) /
                                t.range_bearing.range_m);
        out.az_err_deg.push_back(std::abs(rb.azimuth_rad() - t.range_bearing.azimuth_rad) * kDeg);
        out.el_err_deg.push_back(std::abs(rb.elevation_rad() - t.range_bearing.elevation_rad) * kDeg);
      }
    } else if (rb.valid() && t.visible_fraction < 0.2) {
      ++out.false_measurements;  // a measurement while the leader is (nearly) hidden
    }
    if (i % 3 != 0) continue;
    v1::GetFollowWaypointRequest wreq;
    wreq.set_session_id(id);
    auto* pose = wreq.mutable_follower_pose();
    const v1::Transform f = ToTransform(t.follower);
    pose->mutable_position()->set_x(f.tx());
    pose->mutable_position()->set_y(f.ty());
    pose->mutable_position()->set_z(f.tz());
    pose->set_qw(f.qw());
    pose->set_qx(f.qx());
    pose->set_qy(f.qy());
    pose->set_qz(f.qz());
    pose->set_timestamp_ns(ts);
    auto wp = (*client)->GetFollowWaypoint(wreq);
    if (!wp.ok()) {
      out.failure = std::string(wp.status().message());
      return out;
    }
    if (!wp->valid()) continue;
    ++out.waypoints;
    const cv::Vec3d goal(wp->waypoint().x(), wp->waypoint().y(), wp->waypoint().z());
    double nearest = std::numeric_limits<double>::infinity();
    for (int g = 0; g <= i; ++g) {
      nearest = std::min(nearest, cv::norm(goal - (*sim)->truth(g).leader.position));
    }
    out.waypoint_path_m.push_back(nearest);
    if (wp->selection() == v1::WAYPOINT_SELECTION_TRAJECTORY) {
      ++out.trajectory_waypoints;
      const cv::Vec3d fused(wp->leader_position().x(), wp->leader_position().y(),
                            wp->leader_position().z());
      out.min_safety_margin_m = std::min(out.min_safety_margin_m, cv::norm(goal - fused));
    }
  }
  if (auto s = (*stream)->Finish(); !s.ok()) out.failure = std::string(s.message());
  (*client)->CloseSession(id).IgnoreError();
  return out;
}

TEST(SimFlightTest, RangeBearingAndWaypointsOfTwoSimulatedFlightsAtOnce) {
  daemon::SetLogLevel(daemon::LogLevel::kWarn);
  daemon::Server server({});
  ASSERT_TRUE(server.Start("127.0.0.1:0").ok());

  sim::SimOptions day;  // 640x480, f = 500 px, no distortion, a 0.6 x 0.25 m leader
  day.seed = 21;
  day.num_frames = 120;
  day.path = sim::FlightPath::kTandem;

  sim::SimOptions thermal;  // another camera, lens, leader and path
  thermal.seed = 22;
  thermal.num_frames = 120;
  thermal.look = sim::Look::kThermal;
  thermal.path = sim::FlightPath::kOrbit;
  thermal.camera.image_size = {512, 384};
  thermal.camera.fx = thermal.camera.fy = 420;
  thermal.camera.cx = 255.5;
  thermal.camera.cy = 191.5;
  thermal.camera.distortion = {-0.12, 0.02, 0, 0, 0};
  thermal.target_size_m = {0.8, 0.3};

  FlightResult a, b;
  std::thread ta([&] { a = Fly(server.address(), day, "day"); });
  std::thread tb([&] { b = Fly(server.address(), thermal, "thermal"); });
  ta.join();
  tb.join();
  server.Shutdown();

  for (const FlightResult* r : {&a, &b}) {
    SCOPED_TRACE(r->label);
    ASSERT_TRUE(r->failure.empty()) << r->failure;
    std::printf("[%s] visible=%d measured=%d false=%d range_err median %.2f%% ; bearing err median "
                "az %.3f el %.3f deg; waypoints %d (trajectory %d), median distance to the true "
                "path %.2f m, min safety margin %.2f m\n",
                r->label.c_str(), r->visible, r->measured, r->false_measurements,
                100 * Median(r->range_err), Median(r->az_err_deg), Median(r->el_err_deg),
                r->waypoints, r->trajectory_waypoints, Median(r->waypoint_path_m),
                r->min_safety_margin_m);
    EXPECT_GE(r->measured, 0.8 * r->visible);
    EXPECT_LT(Median(r->range_err), 0.10);
    EXPECT_LT(Median(r->az_err_deg), 1.0);
    EXPECT_LT(Median(r->el_err_deg), 1.0);
    EXPECT_EQ(r->false_measurements, 0);
    // Waypoints are the leader's own past positions (as estimated): within a metre of the true
    // path, and from the trajectory they keep the safety distance (3 m) from the fused leader.
    EXPECT_GE(r->waypoints, 30);
    EXPECT_LT(Median(r->waypoint_path_m), 1.0);
    EXPECT_GT(r->trajectory_waypoints, 0);
    EXPECT_GE(r->min_safety_margin_m, 3.0 - 1e-6);
  }
}

}  // namespace
}  // namespace wingman
