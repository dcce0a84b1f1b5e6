// Follow waypoints and fusion (follow.h).
#include "service/geometry/follow.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace wingman::geometry {

absl::Status FollowOptions::Validate() const {
  auto bad = [](const char* field, double v, const char* rule) {
    return absl::InvalidArgumentError(absl::StrCat("follow.", field, " = ", v, ": ", rule));
  };
  if (!std::isfinite(safety_distance_m) || safety_distance_m <= 0.0) {
    return bad("safety_distance_m", safety_distance_m, "must be > 0");
  }
  if (!std::isfinite(fusion_tolerance_m) || fusion_tolerance_m <= 0.0) {
    return bad("fusion_tolerance_m", fusion_tolerance_m, "must be > 0");
  }
  if (!std::isfinite(max_vision_age_s) || max_vision_age_s <= 0.0) {
    return bad("max_vision_age_s", max_vision_age_s, "must be > 0");
  }
  if (!std::isfinite(trajectory_horizon_s) || trajectory_horizon_s <= 0.0 ||
      trajectory_horizon_s > 1e6) {
    return bad("trajectory_horizon_s", trajectory_horizon_s, "must be in (0, 1e6]");
  }
  if (max_points < 2) return bad("max_points", max_points, "must be >= 2");
  return absl::OkStatus();
}

const char* LeaderSourceName(LeaderSource source) {
  switch (source) {
    case LeaderSource::kVision:
      return "vision";
    case LeaderSource::kBroadcast:
      return "broadcast";
    case LeaderSource::kNone:
      return "none";
  }
  return "?";
}

const char* WaypointSelectionName(WaypointSelection selection) {
  switch (selection) {
    case WaypointSelection::kTrajectory:
      return "trajectory";
    case WaypointSelection::kMotionFallback:
      return "motion_fallback";
    case WaypointSelection::kHoldFallback:
      return "hold_fallback";
  }
  return "?";
}

FusedLeader FuseLeader(const std::optional<Eigen::Vector3d>& vision,
                       const std::optional<Eigen::Vector3d>& broadcast, double tolerance_m) {
  FusedLeader out;
  if (vision && broadcast) {
    out.difference_m = (*vision - *broadcast).norm();
    if (out.difference_m > tolerance_m) {
      out.source = LeaderSource::kBroadcast;
      out.position = *broadcast;
    } else {
      out.source = LeaderSource::kVision;
      out.position = *vision;
    }
  } else if (vision) {
    out.source = LeaderSource::kVision;
    out.position = *vision;
  } else if (broadcast) {
    out.source = LeaderSource::kBroadcast;
    out.position = *broadcast;
  }
  return out;
}

void LeaderTrajectory::Add(std::int64_t t_ns, const Eigen::Vector3d& position) {
  if (!points_.empty() && t_ns < points_.back().t_ns) return;
  if (!position.allFinite()) return;
  points_.push_back({t_ns, position});
  const double horizon_ns = options_.trajectory_horizon_s * 1e9;
  while (points_.size() > 1 &&
         (static_cast<double>(t_ns) - static_cast<double>(points_.front().t_ns) > horizon_ns ||
                                static_cast<int>(points_.size()) > options_.max_points)) {
    points_.pop_front();
  }
}

FollowPoint LeaderTrajectory::Select(const Eigen::Vector3d& leader,
                                     const Eigen::Vector3d& follower) const {
  const double safety = options_.safety_distance_m;
  FollowPoint out;
  for (auto it = points_.rbegin(); it != points_.rend(); ++it) {
    if ((it->p - leader).norm() >= safety) {
      out.waypoint = it->p;
      out.selection = WaypointSelection::kTrajectory;
      return out;
    }
  }
  for (auto it = points_.rbegin(); it != points_.rend(); ++it) {
    const Eigen::Vector3d motion = leader - it->p;
    if (motion.norm() >= kMinMotionM) {
      out.waypoint = leader - safety * motion.normalized();
      out.selection = WaypointSelection::kMotionFallback;
      return out;
    }
  }
  const Eigen::Vector3d towards = follower - leader;
  out.selection = WaypointSelection::kHoldFallback;
  out.waypoint = towards.norm() > 1e-9 ? Eigen::Vector3d(leader + safety * towards.normalized())
                                       : follower;
  return out;
}

}  // namespace wingman::geometry
