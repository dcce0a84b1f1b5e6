// wingman-planner-example: a stand-in for the navigation process of SPEC section 1, run as a
// separate process beside wingmand. At --rate-hz (10 Hz, the paper's planning rate) it asks the
// daemon for the follow waypoint of a session and flies a simulated follower towards it at up to
// --speed m/s (a point-mass in the world frame, identity orientation), printing one line per tick.
//
//   wingmand &                                                   # the daemon
//   wingman track synthetic --keep --session leader &            # a camera process feeding frames
//   wingman-planner-example --session leader --duration-s 10     # this planner
//
// The follower pose's timestamp is the latest frame's (the camera and SLAM are assumed to share
// a clock). --broadcast x,y,z adds a fixed leader broadcast position (to see the fusion rule).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include <Eigen/Core>

#include "client/client.h"

namespace {

namespace v1 = wingman::v1;

const char* SourceName(v1::LeaderSource s) {
  switch (s) {
    case v1::LEADER_SOURCE_VISION:
      return "vision";
    case v1::LEADER_SOURCE_BROADCAST:
      return "broadcast";
    default:
      return "none";
  }
}

const char* SelectionName(v1::WaypointSelection s) {
  switch (s) {
    case v1::WAYPOINT_SELECTION_TRAJECTORY:
      return "trajectory";
    case v1::WAYPOINT_SELECTION_MOTION_FALLBACK:
      return "motion_fallback";
    default:
      return "hold_fallback";
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = "127.0.0.1:50151", session;
  double rate_hz = 10.0, duration_s = 10.0, speed = 2.0;
  bool has_broadcast = false;
  Eigen::Vector3d broadcast = Eigen::Vector3d::Zero();
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--server") server = value;
    else if (flag == "--session") session = value;
    else if (flag == "--rate-hz") rate_hz = std::atof(value.c_str());
    else if (flag == "--duration-s") duration_s = std::atof(value.c_str());
    else if (flag == "--speed") speed = std::atof(value.c_str());
    else if (flag == "--broadcast" &&
             std::sscanf(value.c_str(), "%lf,%lf,%lf", &broadcast.x(), &broadcast.y(), &broadcast.z()) == 3) {
      has_broadcast = true;
    } else {
      std::fprintf(stderr, "wingman-planner-example: bad flag %s %s\n", flag.c_str(), value.c_str());
      return 2;
    }
  }
  if (session.empty() || !(rate_hz > 0.0) || !(speed > 0.0)) {
    std::fprintf(stderr,
                 "usage: wingman-planner-example --session ID [--server ADDR] [--rate-hz 10] "
                 "[--duration-s 10] [--speed 2] [--broadcast x,y,z]\n");
    return 2;
  }
  wingman::ClientOptions options;
  options.address = server;
  options.deadline = std::chrono::milliseconds(500);
  auto client = wingman::Client::Connect(options);
  if (!client.ok()) return 1;

  Eigen::Vector3d follower = Eigen::Vector3d::Zero();
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  const int ticks = static_cast<int>(duration_s * rate_hz);
  int answered = 0;
  for (int tick = 0; tick < ticks; ++tick) {
    const auto t0 = std::chrono::steady_clock::now();
    auto latest = (*client)->GetRangeBearing(session);
    v1::GetFollowWaypointRequest req;
    req.set_session_id(session);
    auto* pose = req.mutable_follower_pose();
    pose->mutable_position()->set_x(follower.x());
    pose->mutable_position()->set_y(follower.y());
    pose->mutable_position()->set_z(follower.z());
    pose->set_timestamp_ns(latest.ok() ? latest->timestamp_ns() : 0);
    if (has_broadcast) {
      req.mutable_leader_broadcast()->set_x(broadcast.x());
      req.mutable_leader_broadcast()->set_y(broadcast.y());
      req.mutable_leader_broadcast()->set_z(broadcast.z());
    }
    auto wp = (*client)->GetFollowWaypoint(req);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!wp.ok()) {
      std::printf("t=%5.1fs  %s\n", tick / rate_hz, std::string(wp.status().message()).c_str());
    } else if (!wp->valid()) {
      std::printf("t=%5.1fs  no waypoint (leader not seen, no broadcast); holding at (%.2f, %.2f, %.2f)\n",
                  tick / rate_hz, follower.x(), follower.y(), follower.z());
    } else {
      ++answered;
      const Eigen::Vector3d goal(wp->waypoint().x(), wp->waypoint().y(), wp->waypoint().z());
      const Eigen::Vector3d step = goal - follower;
      const double max_step = speed / rate_hz;
      follower += step.norm() > max_step ? Eigen::Vector3d(step.normalized() * max_step) : step;
      std::printf("t=%5.1fs  range %5.2f m  leader (%6.2f, %6.2f, %6.2f)  waypoint (%6.2f, %6.2f, %6.2f) "
                  "[%s, %s]  follower (%6.2f, %6.2f, %6.2f)  %.2f ms\n",
                  tick / rate_hz, latest.ok() && latest->valid() ? latest->range_m() : NAN,
                  wp->leader_position().x(), wp->leader_position().y(), wp->leader_position().z(),
                  goal.x(), goal.y(), goal.z(), SourceName(wp->source()), SelectionName(wp->selection()),
                  follower.x(), follower.y(), follower.z(), ms);
    }
    std::fflush(stdout);
    std::this_thread::sleep_until(t0 + period);
  }
  std::printf("summary: ticks=%d waypoints=%d\n", ticks, answered);
  return answered > 0 ? 0 : 1;
}
