// The planner example's flight mode (`wingman-planner-example --flight DIR`): compares what
// wingmand answers during a wingman-sim flight with the flight's truth, second by second, and
// sums it up. The planner does not fly here: the frames were rendered along the simulator's own
// follower path, so the follower pose it sends with each waypoint request is the simulator's
// (standing in for the follower's SLAM), and the waypoint is judged against the true leader path.
//
// Measures (all over the frames the planner saw, i.e. that the daemon processed):
//   - range error |est - true| / true and bearing errors |est - true| (azimuth, elevation), on
//     frames where the leader is visible and the daemon gave a measurement (valid);
//   - coverage: visible frames with a measurement / visible frames the planner saw;
//   - false measurements: frames with a measurement while the leader is not visible;
//   - re-acquisitions: each time the leader becomes visible again after at least one frame out of
//     sight, the delay in frames until the daemon measures it again with box IoU > 0.5 (never:
//     not re-acquired before it was out of sight again or the flight ended);
//   - waypoints: the distance from each waypoint to the nearest true leader position of the
//     past (how well it lies on the leader's path) and from the true current leader position
//     (the safety distance, 3 m by default, is the aim).
#ifndef WINGMAN_EXAMPLES_PLANNER_FLIGHT_REPORT_H_
#define WINGMAN_EXAMPLES_PLANNER_FLIGHT_REPORT_H_

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "absl/status/statusor.h"

namespace wingman::planner {

// One frame of a wingman-sim flight (truth.csv, poses.csv, groundtruth.txt).
struct FlightFrame {
  int frame = 0;
  double timestamp_s = 0;
  double range_m = 0, azimuth_rad = 0, elevation_rad = 0;
  bool visible = false;
  std::optional<cv::Rect2d> box;  // the leader's box when visible
  Eigen::Vector3d follower_position = Eigen::Vector3d::Zero();      // world, metres
  Eigen::Quaterniond follower_rotation = Eigen::Quaterniond::Identity();  // body -> world
  Eigen::Vector3d leader_position = Eigen::Vector3d::Zero();        // world, metres
};

// Reads DIR/truth.csv, DIR/poses.csv and DIR/groundtruth.txt. NOT_FOUND when a file is missing;
// INVALID_ARGUMENT naming the file and line when one is malformed or the files disagree on the
// number of frames.
absl::StatusOr<std::vector<FlightFrame>> LoadFlight(const std::string& dir);

// What the daemon answered for one processed frame.
struct Answer {
  int frame = 0;
  std::string status;      // "tracking", "lost", ... (wingman::TrackStatusText)
  bool valid = false;      // a measurement (RangeBearing.valid)
  double range_m = 0, azimuth_rad = 0, elevation_rad = 0;
  std::optional<cv::Rect2d> box;  // the box the estimate comes from
  // The follow waypoint asked for at this frame, if one was asked for and valid.
  std::optional<Eigen::Vector3d> waypoint;
  std::string waypoint_source;  // "vision", "broadcast", "none"
};

struct Reacquisition {
  int reappeared_frame = 0;
  int delay_frames = -1;  // -1: not re-acquired
};

struct FlightSummary {
  int frames_seen = 0, visible_seen = 0, measured_visible = 0, false_measurements = 0;
  double range_error_median = 0, range_error_p90 = 0;  // relative
  double azimuth_error_median_deg = 0, elevation_error_median_deg = 0;
  double bearing_error_p90_deg = 0;  // the larger of azimuth and elevation error, p90
  std::vector<Reacquisition> reacquisitions;
  int waypoints = 0;
  double waypoint_path_distance_median_m = 0;  // to the nearest past true leader position
  double waypoint_leader_distance_median_m = 0;  // to the true current leader position
};

class FlightReport {
 public:
  explicit FlightReport(std::vector<FlightFrame> flight) : flight_(std::move(flight)) {}

  const std::vector<FlightFrame>& flight() const { return flight_; }
  // Records an answer; answers for frames outside the flight are ignored (false).
  bool Add(const Answer& answer);
  const std::vector<Answer>& answers() const { return answers_; }

  FlightSummary Summarize() const;

  // The per-second table's header and the row of the latest answer at or before second `t_s`.
  static std::string RowHeader();
  std::string Row(double t_s) const;
  // The summary as text lines.
  static std::string SummaryText(const FlightSummary& s);

  // A plot a person can look at: true vs estimated range, azimuth and elevation over the
  // flight, with the leader's visibility and the tracker's status below. PNG via cv::imwrite.
  absl::Status WritePlot(const std::string& path) const;

 private:
  std::vector<FlightFrame> flight_;
  std::vector<Answer> answers_;  // in frame order (the daemon processes frames in order)
};

}  // namespace wingman::planner

#endif  // WINGMAN_EXAMPLES_PLANNER_FLIGHT_REPORT_H_
