// Follow waypoints and vision/radio fusion (SPEC section 3, paper 000 V.B).
//
// The leader's trajectory is stored in world coordinates with timestamps. The follower's goal is
// the most recent stored leader position that is at least the safety distance (default 3 m)
// from the leader's current position (kTrajectory). When none is that far (a short or a
// stationary trajectory), the fallback is the point at the safety distance behind the leader
// along its direction of motion (kMotionFallback; the direction from the most recent stored
// position at least kMinMotionM away to the current one); with no motion known either, the point
// at the safety distance from the leader towards the follower (kHoldFallback).
//
// Fusion: when both the vision estimate and the leader's broadcast position exist and differ by
// more than the tolerance (default 1.41 m), the broadcast is used; when they agree, vision (the
// broadcast lags); when vision has lost the leader, the broadcast; with neither, no waypoint.
#ifndef WINGMAN_SERVICE_GEOMETRY_FOLLOW_H_
#define WINGMAN_SERVICE_GEOMETRY_FOLLOW_H_

#include <cstdint>
#include <deque>
#include <optional>

#include <Eigen/Core>

#include "absl/status/status.h"

namespace wingman::geometry {

// Motion shorter than this (metres) does not define a direction.
inline constexpr double kMinMotionM = 0.05;

struct FollowOptions {
  double safety_distance_m = 3.0;    // SPEC section 3
  double fusion_tolerance_m = 1.41;  // paper 000
  double max_vision_age_s = 0.5;     // an older vision estimate counts as lost
  double trajectory_horizon_s = 60.0;  // older positions are forgotten
  int max_points = 4096;             // at most this many positions are kept

  // INVALID_ARGUMENT naming the bad field.
  absl::Status Validate() const;
};

enum class LeaderSource { kVision, kBroadcast, kNone };
enum class WaypointSelection { kTrajectory, kMotionFallback, kHoldFallback };

const char* LeaderSourceName(LeaderSource source);
const char* WaypointSelectionName(WaypointSelection selection);

struct FusedLeader {
  LeaderSource source = LeaderSource::kNone;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world frame, metres
  double difference_m = -1.0;  // |vision - broadcast| when both exist, else -1
};

// The fusion rule above. Positions in the world frame, metres.
FusedLeader FuseLeader(const std::optional<Eigen::Vector3d>& vision,
                       const std::optional<Eigen::Vector3d>& broadcast, double tolerance_m);

struct FollowPoint {
  Eigen::Vector3d waypoint = Eigen::Vector3d::Zero();  // world frame, metres
  WaypointSelection selection = WaypointSelection::kHoldFallback;
};

// The leader's stored trajectory (world frame) and the follow-point rule.
class LeaderTrajectory {
 public:
  explicit LeaderTrajectory(FollowOptions options) : options_(options) {}

  // Stores the leader's position at time t_ns (nanoseconds) and forgets positions older than
  // the horizon. A position with a timestamp before the newest stored one is ignored.
  void Add(std::int64_t t_ns, const Eigen::Vector3d& position);

  // The follow point for the leader at `leader` and the follower at `follower` (world frame).
  FollowPoint Select(const Eigen::Vector3d& leader, const Eigen::Vector3d& follower) const;

  int size() const { return static_cast<int>(points_.size()); }
  const FollowOptions& options() const { return options_; }

 private:
  struct Stamped {
    std::int64_t t_ns;
    Eigen::Vector3d p;
  };
  const FollowOptions options_;
  std::deque<Stamped> points_;
};

}  // namespace wingman::geometry

#endif  // WINGMAN_SERVICE_GEOMETRY_FOLLOW_H_
