// Informative check that the simulated look is trackable: wingman::Tracker, initialized on the
// first true box, follows a few seconds of a simulated tandem flight (day and thermal). Prints
// the mean IoU (and the rendering rate) and asserts a loose floor, so that a look the tracker
// cannot hold is noticed.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "service/sequence/metrics.h"
#include "service/sim/simulator.h"
#include "service/tracker/tracker.h"

namespace wingman::sim {
namespace {

// Tracks `frames` frames of a flight; returns the mean IoU over the frames with a true box after
// the first (a lost frame counts 0).
double TrackFlight(const SimOptions& options, const char* label) {
  absl::StatusOr<std::unique_ptr<FlightSimulator>> sim = FlightSimulator::Create(options);
  EXPECT_TRUE(sim.ok()) << sim.status();
  if (!sim.ok()) return 0;
  TrackerOptions to;
  absl::StatusOr<std::unique_ptr<Tracker>> tracker = Tracker::Create(to);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return 0;
  double sum = 0, render_s = 0;
  int n = 0, lost = 0;
  bool started = false;
  for (int i = 0; i < (*sim)->size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    absl::StatusOr<SimFrame> frame = (*sim)->Render(i);
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) return 0;
    const sequence::GroundTruthBox& truth = frame->truth.box;
    if (!started) {
      if (!truth) continue;
      EXPECT_TRUE((*tracker)->Init(frame->image, *truth).ok());
      started = true;
      continue;
    }
    absl::StatusOr<TrackResult> r = (*tracker)->Update(frame->image);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok() || !truth) continue;
    ++n;
    if (r->status == TrackStatus::kLost) {
      ++lost;
      continue;
    }
    sum += eval::IoU(r->box, *truth);
  }
  const double mean = n > 0 ? sum / n : 0;
  std::printf("[%s] frames=%d scored=%d lost=%d mean_iou=%.3f render_fps=%.1f\n", label,
              (*sim)->size(), n, lost, mean, (*sim)->size() / std::max(1e-9, render_s));
  return mean;
}

TEST(SimTrackingTest, TrackerFollowsADayTandemFlight) {
  SimOptions o;
  o.num_frames = 120;  // 4 s at 30 fps
  o.seed = 1;
  EXPECT_GT(TrackFlight(o, "day tandem"), 0.5);
}

TEST(SimTrackingTest, TrackerFollowsAThermalZigzagFlight) {
  SimOptions o;
  o.num_frames = 120;
  o.seed = 3;
  o.look = Look::kThermal;
  o.path = FlightPath::kZigzag;
  EXPECT_GT(TrackFlight(o, "thermal zigzag"), 0.5);
}

}  // namespace
}  // namespace wingman::sim
