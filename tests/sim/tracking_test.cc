// Informative check that the simulated look is trackable: wingman::Tracker, initialized on the
// first true box, follows a few seconds of a simulated tandem flight (day and thermal). Prints
// the mean IoU (and the rendering rate) and asserts a loose floor, so that a look the tracker
// cannot hold is noticed. On a flight with an occluder: no measurement while the leader is hidden
// (after a short grace at the start of the occlusion, while it is still partly seen) and the
// leader re-acquired within a bounded number of frames once it is visible again; the same for a
// fast leader that leaves the view and comes back over the frame's edge.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "service/sequence/metrics.h"
#include "service/sim/simulator.h"
#include "service/sim/writer.h"
#include "service/tracker/tracker.h"

namespace wingman::sim {
namespace {

// What one tracked flight gave.
struct FlightRun {
  double mean_iou = 0;     // over the frames with a true box after the first; no measurement: 0
  int hidden_measured = 0; // hidden frames (no true box) past the grace reported with a measurement
  int hidden = 0;          // hidden frames past the grace
  int longest_gap = 0;     // most consecutive visible frames without a measurement of IoU > 0.3
};

// Where the tracked frames come from.
enum class Frames {
  kRendered,  // rendered in memory (lossless)
  kWritten,   // as wingman-sim writes them (day: JPEG) and a user plays them back
};

// Tracks a flight. A hidden frame counts towards hidden_measured when it lies more than
// `grace` frames into its run of hidden frames.
FlightRun TrackFlight(const SimOptions& options, const char* label, int grace = 3,
                      Frames frames = Frames::kRendered) {
  FlightRun run;
  absl::StatusOr<std::unique_ptr<FlightSimulator>> sim = FlightSimulator::Create(options);
  EXPECT_TRUE(sim.ok()) << sim.status();
  if (!sim.ok()) return run;
  std::string dir;
  if (frames == Frames::kWritten) {
    dir = ::testing::TempDir() + "/sim_tracking_" + std::to_string(options.seed) + "_" +
          std::to_string(::getpid());
    std::filesystem::remove_all(dir);
    const absl::Status written = WriteFlight(**sim, dir);
    EXPECT_TRUE(written.ok()) << written;
    if (!written.ok()) return run;
  }
  TrackerOptions to;
  absl::StatusOr<std::unique_ptr<Tracker>> tracker = Tracker::Create(to);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return run;
  // Frame i as written, with its truth.
  auto read = [&](int i) -> absl::StatusOr<SimFrame> {
    const std::string path = dir + "/img/" + FrameFileName(i, options.look);
    SimFrame frame{cv::imread(path, cv::IMREAD_UNCHANGED), (*sim)->truth(i)};
    if (frame.image.empty()) return absl::NotFoundError("cannot read " + path);
    return frame;
  };
  double sum = 0, source_s = 0;  // source_s: rendering or reading the frames
  int n = 0, lost = 0, hidden_run = 0, gap = 0;
  bool started = false;
  for (int i = 0; i < (*sim)->size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    absl::StatusOr<SimFrame> frame = frames == Frames::kRendered ? (*sim)->Render(i) : read(i);
    source_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) return run;
    const sequence::GroundTruthBox& truth = frame->truth.box;
    if (!started) {
      if (!truth) continue;
      EXPECT_TRUE((*tracker)->Init(frame->image, *truth).ok());
      started = true;
      continue;
    }
    absl::StatusOr<TrackResult> r = (*tracker)->Update(frame->image);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) continue;
    if (!truth) {
      if (++hidden_run > grace) {
        ++run.hidden;
        if (HasMeasurement(r->status)) ++run.hidden_measured;
      }
      continue;
    }
    hidden_run = 0;
    ++n;
    // Lost, redetecting and absent boxes are where the tracker searches, not measurements.
    const double iou = HasMeasurement(r->status) ? eval::IoU(r->box, *truth) : 0.0;
    if (!HasMeasurement(r->status)) ++lost;
    sum += iou;
    gap = iou > 0.3 ? 0 : gap + 1;
    run.longest_gap = std::max(run.longest_gap, gap);
  }
  run.mean_iou = n > 0 ? sum / n : 0;
  if (!dir.empty()) std::filesystem::remove_all(dir);
  std::printf(
      "[%s] frames=%d scored=%d unmeasured=%d mean_iou=%.3f hidden=%d hidden_measured=%d "
      "longest_gap=%d %s_fps=%.1f\n",
      label, (*sim)->size(), n, lost, run.mean_iou, run.hidden, run.hidden_measured,
      run.longest_gap, frames == Frames::kRendered ? "render" : "read",
      (*sim)->size() / std::max(1e-9, source_s));
  return run;
}

TEST(SimTrackingTest, TrackerFollowsADayTandemFlight) {
  SimOptions o;
  o.num_frames = 120;  // 4 s at 30 fps
  o.seed = 1;
  EXPECT_GT(TrackFlight(o, "day tandem").mean_iou, 0.5);
}

TEST(SimTrackingTest, TrackerFollowsAThermalZigzagFlight) {
  SimOptions o;
  o.num_frames = 120;
  o.seed = 3;
  o.look = Look::kThermal;
  o.path = FlightPath::kZigzag;
  EXPECT_GT(TrackFlight(o, "thermal zigzag").mean_iou, 0.5);
}

// A day orbit with a pillar crossing the line of sight (hidden for 11 frames): nothing is
// measured on the pillar or the background while the leader is behind it, and the leader is
// measured again (IoU > 0.3) within a few frames of reappearing.
TEST(SimTrackingTest, NoBoxWhileBehindAPillarAndReacquired) {
  SimOptions o;
  o.seed = 12;
  o.path = FlightPath::kOrbit;
  o.num_occluders = 1;
  const FlightRun run = TrackFlight(o, "day orbit, one occluder");
  ASSERT_GT(run.hidden, 0) << "the pillar never hides the leader: the test checks nothing";
  EXPECT_EQ(run.hidden_measured, 0);
  EXPECT_LE(run.longest_gap, 5);
  EXPECT_GT(run.mean_iou, 0.7);
}

// bench/sim_sweep.sh's fast25: a zigzag flight with a 6 m/s leader that swings out of the view
// over the left edge (frames 57-127) and back over it, nearer than when it left (1.2x its
// width). Tracked from `frames`, it must be measured again within `max_gap` visible frames of
// re-entering, with mean IoU above `min_iou`, and nothing may be measured while it is out of
// view after the frames it takes to leave (its box follows the part still in view for a few
// frames after the truth counts it as gone, as on the long-term tests' exits).
void CheckFastLeaderFlight(Frames frames, const char* label, int max_gap, double min_iou) {
  SimOptions o;
  o.seed = 25;
  o.speed_mps = 6;
  o.path = FlightPath::kZigzag;
  const FlightRun run = TrackFlight(o, label, /*grace=*/8, frames);
  ASSERT_GT(run.hidden, 50) << "the leader never leaves the view: the test checks nothing";
  EXPECT_EQ(run.hidden_measured, 0);
  EXPECT_LE(run.longest_gap, max_gap);
  EXPECT_GT(run.mean_iou, min_iou);
}

// Played from its files (day: JPEG), the leader is re-found half in view, and its PSR on the
// probation frame is below weak_psr (7.65 against 8), which the share of its box inside the frame
// allows for (tracker.h, redetect_probation). Before that rule it was not measured for the next
// 120 frames, from any of six starts; now the longest gap is 2 frames.
TEST(SimTrackingTest, FastLeaderReacquiredAsItComesBackOverTheEdge) {
  CheckFastLeaderFlight(Frames::kWritten, "day zigzag, 6 m/s leader", /*max_gap=*/10,
                        /*min_iou=*/0.75);
}

// Rendered in memory (lossless, as a camera gives it) the leader is re-acquired by its motion as
// it comes back, and 5 frames into the probation it flies away from the follower while the camera
// turns with it, so that it hardly moves against the background (1-15 moving pixels in the
// analysis image) and its moving track ends. The look it had before the loss still confirms it
// (PSR 9-10.5, 8.5 needed), so the acquisition stands (tracker.h, motion_acquire). Before that
// rule it was dropped and the leader was not measured for the next 124 frames; now the longest
// gap is 13.
TEST(SimTrackingTest, FastLeaderHeldWhileItMovesWithTheBackground) {
  CheckFastLeaderFlight(Frames::kRendered, "day zigzag, 6 m/s leader, in memory",
                        /*max_gap=*/20, /*min_iou=*/0.65);
}

}  // namespace
}  // namespace wingman::sim
