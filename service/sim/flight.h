// The flight of the simulator: a leader flying a named 3-D path and a follower in the tandem
// formation of SPEC section 3 behind it, both as functions of time (world frame, geometry.h).
//
// The leader flies at about `speed_mps` along a track whose heading and climb angle follow the
// path's profile (tandem: gentle turns and climbs; orbit: a steady 12 m-radius circle; zigzag:
// +-35 degree heading switches every 5 s; climb: +-14 degree climbs and descents). The follower
// sits at a distance r(t) in [range_min_m, range_max_m] from the leader (a slow seeded
// oscillation between the limits), on the leader's own track (the track point at distance r
// behind it, as a follower flying to the leader's stored positions would be), swung sideways by up
// to +-22 degrees (at most 2.5 m) and up/down by up to +-4 degrees (at most 0.6 m): formation
// offsets; wide range limits are swept more slowly, so the follower's accelerations stay moderate.
// The follower yaws to look at where the leader was 0.4 s before (a lagging gimbal-less pointing);
// around the given sidestep moments it moves further sideways, plus, with exit_and_reentry, a yaw
// excursion between 38% and 62% of the flight large enough to put the leader out of view. Both UAVs
// tilt as multirotors do: their body z is the thrust direction (acceleration + gravity), the
// follower also has a small seeded vibration. Every choice (phases, start heading) comes from the
// seed.
#ifndef WINGMAN_SERVICE_SIM_FLIGHT_H_
#define WINGMAN_SERVICE_SIM_FLIGHT_H_

#include <cstdint>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "service/sim/geometry.h"

namespace wingman::sim {

// The named paths of the leader.
enum class FlightPath { kTandem, kOrbit, kZigzag, kClimb };

// "tandem", "orbit", "zigzag" or "climb".
const char* FlightPathName(FlightPath path);

// Parses a path name; INVALID_ARGUMENT naming the valid names otherwise.
absl::StatusOr<FlightPath> ParseFlightPath(std::string_view name);

// What the flight is made from (validated by SimOptions::Validate).
struct FlightParams {
  std::uint64_t seed = 1;
  FlightPath path = FlightPath::kTandem;
  double duration_s = 10;  // the flight covers [0, duration_s]
  double speed_mps = 3;    // leader's mean ground speed
  double altitude_m = 12;  // leader's altitude above the ground plane at t = 0
  double range_min_m = 3;  // follower-leader distance limits (body centers)
  double range_max_m = 8;
  bool exit_and_reentry = false;
  double exit_yaw_rad = 1.2;  // the follower's yaw excursion with exit_and_reentry
  // Moments (s) around which the follower steps sideways until it is `sidestep_m` off the
  // leader's track (within +-1.5 s), so that an occluder can stand on the line of sight clear of
  // both UAVs' paths.
  std::vector<double> sidestep_times_s;
  double sidestep_m = 2.2;
};

// Both UAVs at one time.
struct FlightState {
  double time_s = 0;
  Pose follower;  // body -> world
  Pose leader;    // body -> world
};

// A flight (see the file comment); immutable after construction, safe to share between threads.
class Flight {
 public:
  explicit Flight(const FlightParams& params);

  // Both poses at time t (any t in [0, duration_s]; outside it the profiles simply continue).
  FlightState At(double t) const;

  // The leader's center in the world at time t.
  cv::Vec3d LeaderPosition(double t) const;
  // The follower's center in the world at time t.
  cv::Vec3d FollowerPosition(double t) const;

  const FlightParams& params() const { return params_; }

 private:
  cv::Vec3d TrackVelocity(double t) const;
  cv::Vec3d Track(double t) const;
  double Range(double t) const;
  double ExitYaw(double t) const;
  double Swing(double t) const;  // sideways formation angle, rad
  // The time lag of the track point at chord distance r behind the leader's position at t.
  double TrackLag(double t, double r) const;
  Pose Orient(const cv::Vec3d& position, const cv::Vec3d& acceleration, double yaw) const;

  FlightParams params_;
  double heading0_ = 0;
  double phase_[8] = {};
  double t0_ = 0;                 // time of track_[0]
  std::vector<cv::Vec3d> track_;  // leader track sampled every kTrackStep seconds
};

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_FLIGHT_H_
