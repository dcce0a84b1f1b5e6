// wingman-planner-example: a stand-in for the navigation process of SPEC section 1, run as a
// separate process beside wingmand.
//
// Flying mode (default): at --rate-hz (10 Hz, the paper's planning rate) it asks the daemon for
// the follow waypoint of a session and flies a simulated follower towards it at up to --speed
// m/s (a point-mass in the world frame, identity orientation), printing one line per tick.
//
//   wingmand &                                                   # the daemon
//   wingman track synthetic --keep --session leader &            # a camera process feeding frames
//   wingman-planner-example --session leader --duration-s 10     # this planner
//
// The follower pose's timestamp is the latest frame's (the camera and SLAM are assumed to share
// a clock). --broadcast x,y,z adds a fixed leader broadcast position (to see the fusion rule).
//
// Flight mode (--flight DIR, a wingman-sim output): the frames were rendered along the
// simulator's follower path, so the planner does not fly; it watches the session's estimates
// (WatchRangeBearing, one per processed frame), asks for a follow waypoint at --rate-hz with the
// simulator's follower pose of that frame (as its SLAM would give it), and prints per second of
// flight the true and estimated range, azimuth and elevation and the waypoint, then a summary
// (range and bearing errors, re-acquisitions, waypoint quality; flight_report.h) and, with
// --plot FILE, a PNG of true vs estimated range and bearing. It waits up to --wait-s (10) for the
// session to appear and ends with the flight's last frame or when the session closes.
//
//   wingman track DIR --session leader --realtime &
//   wingman-planner-example --session leader --flight DIR --plot flight.png
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <optional>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "client/client.h"
#include "examples/planner/flight_report.h"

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

// Flying mode: a point-mass follower flies towards the waypoints.
int Fly(wingman::Client& client, const std::string& session, double rate_hz, double duration_s,
        double speed, const std::optional<Eigen::Vector3d>& broadcast) {
  Eigen::Vector3d follower = Eigen::Vector3d::Zero();
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  const int ticks = static_cast<int>(duration_s * rate_hz);
  int answered = 0;
  for (int tick = 0; tick < ticks; ++tick) {
    const auto t0 = std::chrono::steady_clock::now();
    auto latest = client.GetRangeBearing(session);
    v1::GetFollowWaypointRequest req;
    req.set_session_id(session);
    auto* pose = req.mutable_follower_pose();
    pose->mutable_position()->set_x(follower.x());
    pose->mutable_position()->set_y(follower.y());
    pose->mutable_position()->set_z(follower.z());
    pose->set_timestamp_ns(latest.ok() ? latest->timestamp_ns() : 0);
    if (broadcast) {
      req.mutable_leader_broadcast()->set_x(broadcast->x());
      req.mutable_leader_broadcast()->set_y(broadcast->y());
      req.mutable_leader_broadcast()->set_z(broadcast->z());
    }
    auto wp = client.GetFollowWaypoint(req);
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

// Flight mode: watch the estimates of a wingman-sim flight and judge them against its truth.
int Watch(wingman::Client& client, const std::string& session, const std::string& flight_dir,
          double rate_hz, double wait_s, const std::string& plot) {
  auto flight = wingman::planner::LoadFlight(flight_dir);
  if (!flight.ok()) {
    std::fprintf(stderr, "wingman-planner-example: %s\n", std::string(flight.status().message()).c_str());
    return 1;
  }
  wingman::planner::FlightReport report(*std::move(flight));
  const std::vector<wingman::planner::FlightFrame>& truth = report.flight();
  // The camera process opens the session: wait for it.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  while (!client.DescribeSession(session).ok()) {
    if (std::chrono::steady_clock::now() > give_up) {
      std::fprintf(stderr, "wingman-planner-example: no session '%s' after %.0f s\n",
                   session.c_str(), wait_s);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::printf("planner: session %s, flight %s (%zu frames, %.1f s)\n%s\n", session.c_str(),
              flight_dir.c_str(), truth.size(), truth.back().timestamp_s,
              wingman::planner::FlightReport::RowHeader().c_str());
  std::fflush(stdout);
  const double period_s = 1.0 / rate_hz;
  double next_waypoint_s = -1.0, next_row_s = 1.0;
  absl::Status watch = client.WatchRangeBearing(
      session,
      [&](const v1::RangeBearing& rb) {
        const int frame = static_cast<int>(rb.frame_index());
        if (frame >= static_cast<int>(truth.size())) return false;
        const wingman::planner::FlightFrame& t = truth[frame];
        wingman::planner::Answer a;
        a.frame = frame;
        a.status = wingman::TrackStatusText(rb.status());
        a.valid = rb.valid();
        a.range_m = rb.range_m();
        a.azimuth_rad = rb.azimuth_rad();
        a.elevation_rad = rb.elevation_rad();
        if (rb.has_box() && rb.box().w() > 0) {
          a.box = cv::Rect2d(rb.box().x(), rb.box().y(), rb.box().w(), rb.box().h());
        }
        if (t.timestamp_s >= next_waypoint_s) {
          next_waypoint_s = t.timestamp_s + period_s;
          v1::GetFollowWaypointRequest req;
          req.set_session_id(session);
          auto* pose = req.mutable_follower_pose();
          pose->mutable_position()->set_x(t.follower_position.x());
          pose->mutable_position()->set_y(t.follower_position.y());
          pose->mutable_position()->set_z(t.follower_position.z());
          pose->set_qw(t.follower_rotation.w());
          pose->set_qx(t.follower_rotation.x());
          pose->set_qy(t.follower_rotation.y());
          pose->set_qz(t.follower_rotation.z());
          pose->set_timestamp_ns(rb.timestamp_ns());
          auto wp = client.GetFollowWaypoint(req);
          if (wp.ok() && wp->valid()) {
            a.waypoint = Eigen::Vector3d(wp->waypoint().x(), wp->waypoint().y(), wp->waypoint().z());
            a.waypoint_source = SourceName(wp->source());
          }
        }
        report.Add(a);
        while (t.timestamp_s + 1e-9 >= next_row_s) {
          std::printf("%s\n", report.Row(next_row_s).c_str());
          next_row_s += 1.0;
        }
        std::fflush(stdout);
        return frame + 1 < static_cast<int>(truth.size());
      },
      std::chrono::milliseconds(static_cast<int64_t>(1000 * (truth.back().timestamp_s + 60.0))));
  // A session closed by the camera process at the end of the flight ends the watch: CANCELLED.
  if (!watch.ok() && !absl::IsCancelled(watch)) {
    std::fprintf(stderr, "wingman-planner-example: %s\n", std::string(watch.message()).c_str());
    if (report.answers().empty()) return 1;
  }
  if (report.answers().empty()) {
    std::fprintf(stderr, "wingman-planner-example: no estimates arrived\n");
    return 1;
  }
  std::printf("%s", wingman::planner::FlightReport::SummaryText(report.Summarize()).c_str());
  if (!plot.empty()) {
    if (absl::Status s = report.WritePlot(plot); !s.ok()) {
      std::fprintf(stderr, "wingman-planner-example: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("plot: %s\n", plot.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string server = "127.0.0.1:50151", session, flight, plot;
  double rate_hz = 10.0, duration_s = 10.0, speed = 2.0, wait_s = 10.0;
  std::optional<Eigen::Vector3d> broadcast;
  constexpr char kUsage[] =
      "usage: wingman-planner-example --session ID [--server ADDR] [--rate-hz 10]\n"
      "         [--duration-s 10] [--speed 2] [--broadcast x,y,z]        (flying mode)\n"
      "       wingman-planner-example --session ID --flight DIR [--plot FILE.png] [--wait-s 10]\n"
      "         [--server ADDR] [--rate-hz 10]                           (flight mode)\n";
  for (int i = 1; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "wingman-planner-example: %s needs a value\n%s", flag.c_str(), kUsage);
      return 2;
    }
    const std::string value = argv[i + 1];
    Eigen::Vector3d b;
    if (flag == "--server") server = value;
    else if (flag == "--session") session = value;
    else if (flag == "--flight") flight = value;
    else if (flag == "--plot") plot = value;
    else if (flag == "--rate-hz") rate_hz = std::atof(value.c_str());
    else if (flag == "--duration-s") duration_s = std::atof(value.c_str());
    else if (flag == "--wait-s") wait_s = std::atof(value.c_str());
    else if (flag == "--speed") speed = std::atof(value.c_str());
    else if (flag == "--broadcast" &&
             std::sscanf(value.c_str(), "%lf,%lf,%lf", &b.x(), &b.y(), &b.z()) == 3) {
      broadcast = b;
    } else {
      std::fprintf(stderr, "wingman-planner-example: bad flag %s %s\n%s", flag.c_str(),
                   value.c_str(), kUsage);
      return 2;
    }
  }
  if (session.empty() || !(rate_hz > 0.0) || !(speed > 0.0) || !(wait_s >= 0.0)) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  wingman::ClientOptions options;
  options.address = server;
  options.deadline = std::chrono::milliseconds(500);
  auto client = wingman::Client::Connect(options);
  if (!client.ok()) {
    std::fprintf(stderr, "wingman-planner-example: %s\n", std::string(client.status().message()).c_str());
    return 1;
  }
  if (!flight.empty()) return Watch(**client, session, flight, rate_hz, wait_s, plot);
  return Fly(**client, session, rate_hz, duration_s, speed, broadcast);
}
