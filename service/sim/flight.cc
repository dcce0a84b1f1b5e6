#include "service/sim/flight.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"
#include "service/sim/random.h"

namespace wingman::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.81;      // m/s^2
constexpr double kTrackStep = 0.002;   // s between samples of the integrated track
constexpr double kOrbitRadius = 12.0;  // m
constexpr double kLookLag = 0.4;       // s: the follower looks where the leader was this long ago
constexpr double kDiffStep = 0.05;     // s: step of the numerical accelerations

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// A smoothed square wave in [-1, 1] with period `period` (tanh-shaped switches; `sharpness` 1
// is nearly a sine, 3 nearly square).
double SoftSquare(double t, double period, double phase, double sharpness) {
  return std::tanh(sharpness * std::sin(2 * kPi * t / period + phase)) / std::tanh(sharpness);
}

cv::Vec3d Normalized(const cv::Vec3d& v) {
  const double n = cv::norm(v);
  return n > 1e-12 ? v / n : cv::Vec3d(1, 0, 0);
}

}  // namespace

const char* FlightPathName(FlightPath path) {
  switch (path) {
    case FlightPath::kTandem:
      return "tandem";
    case FlightPath::kOrbit:
      return "orbit";
    case FlightPath::kZigzag:
      return "zigzag";
    case FlightPath::kClimb:
      return "climb";
  }
  return "tandem";
}

absl::StatusOr<FlightPath> ParseFlightPath(std::string_view name) {
  for (FlightPath p :
       {FlightPath::kTandem, FlightPath::kOrbit, FlightPath::kZigzag, FlightPath::kClimb}) {
    if (name == FlightPathName(p)) return p;
  }
  return absl::InvalidArgumentError(absl::StrFormat(
      "unknown flight path \"%s\" (valid: tandem, orbit, zigzag, climb)", std::string(name)));
}

Flight::Flight(const FlightParams& params) : params_(params) {
  Rng rng(StreamSeed(params.seed, 11));
  heading0_ = rng.Uniform(-kPi, kPi);
  for (double& p : phase_) p = rng.Uniform(0, 2 * kPi);
  if (params_.exit_and_reentry && rng.Sign() < 0) params_.exit_yaw_rad = -params_.exit_yaw_rad;

  // Integrate the track velocity from t = 0 (the leader at (0, 0, altitude)) both ways, over the
  // flight plus the lag of the farthest follower.
  const double back = 2 * params_.range_max_m / std::max(0.1, params_.speed_mps) + 2 + kLookLag;
  const int before = static_cast<int>(std::ceil(back / kTrackStep));
  const int after = static_cast<int>(std::ceil((params_.duration_s + 2) / kTrackStep));
  t0_ = -before * kTrackStep;
  track_.assign(before + after + 1, cv::Vec3d(0, 0, 0));
  track_[before] = cv::Vec3d(0, 0, params_.altitude_m);
  for (int k = before + 1; k < static_cast<int>(track_.size()); ++k) {
    const double t = t0_ + k * kTrackStep;
    track_[k] =
        track_[k - 1] + 0.5 * kTrackStep * (TrackVelocity(t - kTrackStep) + TrackVelocity(t));
  }
  for (int k = before - 1; k >= 0; --k) {
    const double t = t0_ + k * kTrackStep;
    track_[k] =
        track_[k + 1] - 0.5 * kTrackStep * (TrackVelocity(t) + TrackVelocity(t + kTrackStep));
  }
}

cv::Vec3d Flight::TrackVelocity(double t) const {
  const double* ph = phase_;
  double heading = heading0_, climb = 0;
  switch (params_.path) {
    case FlightPath::kTandem:
      heading +=
          0.6 * std::sin(2 * kPi * t / 24 + ph[0]) + 0.25 * std::sin(2 * kPi * t / 9.5 + ph[1]);
      climb = 0.07 * std::sin(2 * kPi * t / 15 + ph[2]);
      break;
    case FlightPath::kOrbit:
      heading += params_.speed_mps / kOrbitRadius * t;
      climb = 0.03 * std::sin(2 * kPi * t / 13 + ph[2]);
      break;
    case FlightPath::kZigzag:
      heading += 0.6 * SoftSquare(t, 10, ph[0], 1.5);
      climb = 0.03 * std::sin(2 * kPi * t / 13 + ph[2]);
      break;
    case FlightPath::kClimb:
      heading += 0.3 * std::sin(2 * kPi * t / 20 + ph[0]);
      climb = 0.25 * SoftSquare(t, 14, ph[2], 2);
      break;
  }
  const double speed = params_.speed_mps * (1 + 0.1 * std::sin(2 * kPi * t / 11 + ph[3]));
  return speed * cv::Vec3d(std::cos(climb) * std::cos(heading), std::cos(climb) * std::sin(heading),
                           std::sin(climb));
}

cv::Vec3d Flight::Track(double t) const {
  const double f = (t - t0_) / kTrackStep;
  const int last = static_cast<int>(track_.size()) - 1;
  if (f <= 0) return track_.front();
  if (f >= last) return track_.back();
  const int k = static_cast<int>(f);
  const double w = f - k;
  return track_[k] * (1 - w) + track_[k + 1] * w;
}

double Flight::Range(double t) const {
  const double mid = 0.5 * (params_.range_min_m + params_.range_max_m);
  const double half = 0.5 * (params_.range_max_m - params_.range_min_m);
  // Wide limits swing slower, so that the follower's acceleration stays near 0.6 m/s^2.
  const double period = std::max(17.0, 2 * kPi * std::sqrt(half / 0.6));
  return mid + half * (0.75 * std::sin(2 * kPi * t / period + phase_[4]) +
                       0.25 * std::sin(2 * kPi * t / (0.37 * period) + phase_[5]));
}

double Flight::ExitYaw(double t) const {
  if (!params_.exit_and_reentry) return 0;
  const double f = t / std::max(1e-6, params_.duration_s);
  return params_.exit_yaw_rad * SmoothStep((f - 0.38) / 0.07) * (1 - SmoothStep((f - 0.55) / 0.07));
}

cv::Vec3d Flight::LeaderPosition(double t) const { return Track(t); }

cv::Vec3d Flight::FollowerPosition(double t) const {
  const cv::Vec3d leader = Track(t);
  const double r = Range(t);
  const cv::Vec3d back = leader - Track(t - TrackLag(t, r));
  double swing = Swing(t);
  for (double tk : params_.sidestep_times_s) {
    const double bump = std::exp(-std::pow((t - tk) / 1.2, 2));
    if (bump < 1e-4) continue;
    const double target = std::asin(std::min(0.7, params_.sidestep_m / r));
    swing = swing * (1 - bump) + std::copysign(target, Swing(tk)) * bump;
  }
  const double heading = std::atan2(back[1], back[0]) + swing;
  const double pitch = std::atan2(back[2], std::hypot(back[0], back[1])) +
                       std::min(0.07, 0.6 / r) * std::sin(2 * kPi * t / 9 + phase_[7]);
  const cv::Vec3d dir(std::cos(pitch) * std::cos(heading), std::cos(pitch) * std::sin(heading),
                      std::sin(pitch));
  return leader - r * dir;
}

double Flight::TrackLag(double t, double r) const {
  // The smallest lag whose chord reaches r: step out, then bisect. The track table reaches back
  // far enough for a chord of 2 range_max_m on a straight track; a tighter path (a small orbit)
  // that never gets that far away takes the farthest point of the search.
  const cv::Vec3d leader = Track(t);
  const double step = 0.1;
  const double max_lag = t - t0_ - 1;
  double lo = 0;
  for (double lag = step; lag <= max_lag; lag += step) {
    if (cv::norm(leader - Track(t - lag)) >= r) {
      double hi = lag;
      for (int it = 0; it < 30; ++it) {
        const double mid = 0.5 * (lo + hi);
        (cv::norm(leader - Track(t - mid)) >= r ? hi : lo) = mid;
      }
      return hi;
    }
    lo = lag;
  }
  return lo;
}

double Flight::Swing(double t) const {
  // Up to 22 degrees, and at most 2.5 m off the track at long range.
  const double amplitude = std::min(0.38, std::asin(std::min(1.0, 2.5 / Range(t))));
  return amplitude * std::sin(2 * kPi * t / 13 + phase_[6]);
}

Pose Flight::Orient(const cv::Vec3d& position, const cv::Vec3d& acceleration, double yaw) const {
  const cv::Vec3d z = Normalized(acceleration + cv::Vec3d(0, 0, kGravity));
  const cv::Vec3d heading(std::cos(yaw), std::sin(yaw), 0);
  const cv::Vec3d y = Normalized(z.cross(heading));
  const cv::Vec3d x = y.cross(z);
  Pose pose;
  pose.rotation = cv::Matx33d(x[0], y[0], z[0], x[1], y[1], z[1], x[2], y[2], z[2]);
  pose.position = position;
  return pose;
}

FlightState Flight::At(double t) const {
  const double h = kDiffStep;
  FlightState s;
  s.time_s = t;
  const cv::Vec3d l0 = Track(t - h), l1 = Track(t), l2 = Track(t + h);
  const cv::Vec3d lv = TrackVelocity(t);
  s.leader = Orient(l1, (l2 - 2 * l1 + l0) / (h * h), std::atan2(lv[1], lv[0]));

  const cv::Vec3d f0 = FollowerPosition(t - h), f1 = FollowerPosition(t),
                  f2 = FollowerPosition(t + h);
  const cv::Vec3d look = Track(t - kLookLag) - f1;
  const double yaw = std::atan2(look[1], look[0]) + ExitYaw(t);
  s.follower = Orient(f1, (f2 - 2 * f1 + f0) / (h * h), yaw);
  // Airframe vibration: a few milliradians at a few hertz.
  const cv::Matx33d shake =
      RotationFromYawPitchRoll(0.003 * std::sin(2 * kPi * 2.9 * t + phase_[0]),
                               0.004 * std::sin(2 * kPi * 3.7 * t + phase_[1]),
                               0.004 * std::sin(2 * kPi * 2.3 * t + phase_[2]));
  s.follower.rotation = s.follower.rotation * shake;
  return s;
}

}  // namespace wingman::sim
