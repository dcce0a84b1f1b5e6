// Re-detection after a loss (service/tracker/tracker.h, "Multi-scale re-detection" and the
// growing block search): a target that comes back at another size (nearer or farther than when
// it was lost) or far from where it was lost must be found again, at its new size, and the
// same scenes with the paper's fixed search (one size, the same area every time) show what the
// extensions add. A false re-detection that fails its probation must not move the search.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "kernels/backend.h"
#include "service/tracker/tracker.h"
#include "tests/tracker/scene.h"

namespace wingman {
namespace {

using test_scene::IoU;
using test_scene::Scene;
using test_scene::TargetState;

// The scene: visible for kVisible frames (drifting slowly), gone behind a pillar for kGone
// frames, then back (the pillar gone), still, at `back`, for kBack frames.
constexpr int kVisible = 30;
constexpr int kGone = 30;
constexpr int kBack = 90;

struct Reacquisition {
  int delay = -1;          // frames after the return until IoU > 0.5 with a measurement; -1 never
  float size_ratio = 0.f;  // sqrt(box area / true area) on that frame
  bool false_measurement = false;  // a measurement while the target was gone
};

// A tracker on a CPU backend of its own; null (and a test failure) if either cannot be made.
std::unique_ptr<Tracker> CpuTracker(const TrackerOptions& options) {
  auto backend = kernels::CreateBackend({"cpu"});
  EXPECT_TRUE(backend.ok()) << backend.status();
  if (!backend.ok()) return nullptr;
  auto tracker = Tracker::Create(options, std::shared_ptr<kernels::Backend>(std::move(*backend)));
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  return tracker.ok() ? std::move(*tracker) : nullptr;
}

Reacquisition RunScene(const Scene& scene, TargetState back, const TrackerOptions& options,
                       int flash = -1, std::vector<TrackResult>* results = nullptr) {
  Reacquisition out;
  const std::unique_ptr<Tracker> tracker = CpuTracker(options);
  if (tracker == nullptr) return out;
  auto state = [&](int t) {
    if (t >= kVisible + kGone) return back;
    const int tt = std::min(t, kVisible - 1);
    return TargetState{{200.f + 1.2f * tt, 180.f + 0.6f * tt}, 1.f};
  };
  EXPECT_TRUE(tracker->Init(scene.Render(state(0), 0), scene.Box(state(0))).ok());
  for (int t = 1; t < kVisible + kGone + kBack; ++t) {
    const bool gone = t >= kVisible && t < kVisible + kGone;
    cv::Mat frame = scene.Render(state(t), t, /*draw_target=*/!gone);
    if (gone) {
      // A pillar in front of where the target vanished (a flat column 110 px wide).
      const cv::Point2f c = state(kVisible - 1).center;
      cv::rectangle(frame, cv::Rect(static_cast<int>(c.x) - 55, 0, 110, frame.rows),
                    cv::Scalar::all(90), cv::FILLED);
      if (t == flash) {
        // For this one frame the target shows in front of the pillar where it vanished.
        const cv::Rect box = cv::Rect(scene.Box(state(kVisible - 1))) & cv::Rect(0, 0, frame.cols, frame.rows);
        scene.Render(state(kVisible - 1), t)(box).copyTo(frame(box));
      }
    }
    const auto r = tracker->Update(frame);
    if (results != nullptr && r.ok()) results->push_back(*r);
    EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
    if (!r.ok()) return out;
    if (gone && t >= kVisible + 5 && HasMeasurement(r->status)) out.false_measurement = true;
    if (std::getenv("WINGMAN_TEST_VERBOSE") != nullptr) {
      std::printf("%3d %-12s %7.1f %7.1f %6.1f %6.1f psr %6.2f\n", t, TrackStatusName(r->status),
                  r->box.x, r->box.y, r->box.width, r->box.height, r->psr);
    }
    if (t >= kVisible + kGone && HasMeasurement(r->status)) {
      const cv::Rect2f truth = scene.Box(state(t));
      if (IoU(r->box, truth) > 0.5f) {
        out.delay = t - (kVisible + kGone);
        out.size_ratio = std::sqrt(r->box.area() / truth.area());
        return out;
      }
    }
  }
  return out;
}

TrackerOptions PaperSearch() {
  TrackerOptions o;
  o.redetect_num_scales = 1;
  o.block_search_growth = 1.f;
  return o;
}

struct SizeCase {
  float scale;
  std::uint64_t seed;
};

class RedetectSizeTest : public ::testing::TestWithParam<SizeCase> {};

INSTANTIATE_TEST_SUITE_P(Sizes, RedetectSizeTest,
                         ::testing::Values(SizeCase{0.6f, 1}, SizeCase{0.6f, 2}, SizeCase{1.6f, 1},
                                           SizeCase{1.6f, 2}),
                         [](const auto& param_info) {
                           return (param_info.param.scale < 1.f ? std::string("farther")
                                                          : std::string("nearer")) +
                                  "_seed" + std::to_string(param_info.param.seed);
                         });

// Back 20 px from where it vanished at 0.6 or 1.6 x its size: found again within the first two
// block searches (block_search_after + block_search_interval frames), with a box of about its
// new size; the one-size search does not find it (or not at its size) in the whole return.
TEST_P(RedetectSizeTest, FindsTheTargetBackAtAnotherSize) {
  const SizeCase c = GetParam();
  const Scene scene({480, 360}, {44.f, 32.f}, CV_8UC1, c.seed);
  const TargetState back{{200.f + 1.2f * (kVisible - 1) + 20.f, 180.f + 0.6f * (kVisible - 1) + 10.f},
                         c.scale};
  const TrackerOptions defaults;
  const Reacquisition multi = RunScene(scene, back, defaults);
  EXPECT_FALSE(multi.false_measurement);
  ASSERT_GE(multi.delay, 0) << "never re-acquired";
  EXPECT_LE(multi.delay, defaults.block_search_after + defaults.block_search_interval);
  EXPECT_NEAR(multi.size_ratio, 1.f, 0.2f);
  std::printf("[ REDETECT ] scale %.1f seed %d: re-acquired after %d frames, size ratio %.2f\n",
              c.scale, static_cast<int>(c.seed), multi.delay, multi.size_ratio);
  const Reacquisition single = RunScene(scene, back, PaperSearch());
  std::printf("[ REDETECT ]   one size: delay %d\n", single.delay);
  EXPECT_TRUE(single.delay < 0 || single.delay > multi.delay)
      << "the one-size search found it as fast: the scene does not test the sizes";
}

// Back 190 px from where it vanished, at its size: outside the first search areas (2x the
// 88x76 px window around the prediction), found by a grown search; the fixed area never gets
// there. Nothing is reported while the target is gone.
TEST(RedetectAreaTest, GrownSearchFindsATargetFarFromWhereItWasLost) {
  for (std::uint64_t seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene scene({640, 480}, {44.f, 32.f}, CV_8UC1, seed);
    const TargetState back{{420.f, 330.f}, 1.f};
    const TrackerOptions defaults;
    const Reacquisition grown = RunScene(scene, back, defaults);
    EXPECT_FALSE(grown.false_measurement);
    ASSERT_GE(grown.delay, 0) << "never re-acquired";
    EXPECT_LE(grown.delay, kBack - defaults.block_search_interval);
    EXPECT_NEAR(grown.size_ratio, 1.f, 0.2f);
    const Reacquisition fixed = RunScene(scene, back, PaperSearch());
    std::printf("[ REDETECT ] seed %d: grown search after %d frames, fixed area: %d\n",
                static_cast<int>(seed), grown.delay, fixed.delay);
    EXPECT_LT(fixed.delay, 0) << "the fixed area reached it: the scene does not test the growth";
  }
}

// A re-detection that fails its probation (the target flashes for one frame in front of the
// pillar, then is gone again) resumes the loss where it was: the block searches keep their
// schedule, as without the flash, instead of starting over 20 frames after it; nothing is
// reported as a measurement.
TEST(RedetectProbationTest, FailedProbationResumesTheLoss) {
  const Scene scene({480, 360}, {44.f, 32.f}, CV_8UC1, 1);
  const TargetState back{{400.f, 300.f}, 1.f};
  const TrackerOptions defaults;
  auto first_search = [](const std::vector<TrackResult>& results, int from) {
    for (size_t i = static_cast<size_t>(from); i < results.size(); ++i) {
      if (results[i].blocks_searched > 0) return static_cast<int>(i) + 1;  // frame index
    }
    return -1;
  };
  std::vector<TrackResult> plain;
  RunScene(scene, back, defaults, -1, &plain);
  const int flash = kVisible + 8;
  std::vector<TrackResult> flashed;
  const Reacquisition r = RunScene(scene, back, defaults, flash, &flashed);
  ASSERT_GT(flashed.size(), static_cast<size_t>(flash + 1));
  // results[i] is frame i + 1's.
  EXPECT_TRUE(flashed[flash - 1].redetected) << TrackStatusName(flashed[flash - 1].status);
  EXPECT_EQ(flashed[flash - 1].status, TrackStatus::kRedetecting);  // on probation: no measurement
  EXPECT_EQ(flashed[flash].status, TrackStatus::kLost) << TrackStatusName(flashed[flash].status);
  EXPECT_FALSE(r.false_measurement);
  const int plain_search = first_search(plain, kVisible);
  ASSERT_GT(plain_search, flash);
  EXPECT_EQ(first_search(flashed, flash), plain_search);
}

// A target that goes behind a wall and comes out below it, moving, 65 px from where it vanished:
// within the first search area (2x the window around the prediction), which the block search
// covers only every block_search_interval frames. Its motion against the background
// (TrackerOptions::motion_redetect) finds it within a few frames of its return; without the cue
// the next block search finds it, more than 10 frames later. A moving look-alike far away, outside
// the search areas, is not taken for it: nothing is reported while the target is gone.
TEST(RedetectMotionTest, AMovingTargetIsFoundByItsMotion) {
  constexpr int kSeen = 30, kAway = 25, kMoving = 60;
  const TargetState left_at{{150.f, 150.f}, 1.f};
  auto run = [&](const Scene& scene, const TrackerOptions& options, bool* false_measurement) {
    const std::unique_ptr<Tracker> tracker = CpuTracker(options);
    if (tracker == nullptr) return -2;
    auto state = [&](int t) {
      if (t < kSeen)
        return TargetState{{left_at.center.x - 1.5f * (kSeen - 1 - t), left_at.center.y}, 1.f};
      // Out below the wall at (170, 215), moving down and right at (1, 1.5) px a frame.
      const float u = static_cast<float>(t - kSeen - kAway);
      return TargetState{{170.f + u, 215.f + 1.5f * u}, 1.f};
    };
    EXPECT_TRUE(tracker->Init(scene.Render(state(0), 0), scene.Box(state(0))).ok());
    for (int t = 1; t < kSeen + kAway + kMoving; ++t) {
      const bool away = t >= kSeen && t < kSeen + kAway;
      cv::Mat frame = scene.Render(state(t), t, !away);
      if (t >= kSeen) {
        // It went behind a wall (a flat block 110 x 105 px, there from then on).
        cv::rectangle(frame, cv::Rect(95, 95, 110, 105), cv::Scalar::all(90), cv::FILLED);
        // A look-alike (the target's own texture) moves far away from then on, outside the
        // search areas: it must not end the loss.
        const TargetState other{{560.f - 1.5f * static_cast<float>(t - kSeen), 420.f}, 1.f};
        const cv::Rect box = cv::Rect(scene.Box(other)) & cv::Rect(0, 0, frame.cols, frame.rows);
        scene.Render(other, t)(box).copyTo(frame(box));
      }
      const auto r = tracker->Update(frame);
      EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
      if (!r.ok()) return -2;
      if (std::getenv("WINGMAN_TEST_VERBOSE") != nullptr) {
        std::printf("%3d %-12s %7.1f %7.1f %6.1f %6.1f psr %6.2f blobs %d\n", t,
                    TrackStatusName(r->status), r->box.x, r->box.y, r->box.width, r->box.height,
                    r->psr, r->moving_blobs);
      }
      if (away && t >= kSeen + 5 && HasMeasurement(r->status)) *false_measurement = true;
      if (!away && t >= kSeen && HasMeasurement(r->status) &&
          IoU(r->box, scene.Box(state(t))) > 0.5f) {
        return t - (kSeen + kAway);
      }
    }
    return -1;
  };
  for (std::uint64_t seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene scene({640, 480}, {44.f, 32.f}, CV_8UC1, seed);
    const TrackerOptions defaults;
    bool false_measurement = false;
    const int with_motion = run(scene, defaults, &false_measurement);
    EXPECT_FALSE(false_measurement);
    TrackerOptions off = defaults;
    off.motion_redetect = false;
    bool off_false = false;
    const int without = run(scene, off, &off_false);
    std::printf(
        "[ REDETECT ] seed %d: moving target re-acquired after %d frames with the motion "
        "cue, %d without (-1: not in %d frames)\n",
        static_cast<int>(seed), with_motion, without, kMoving);
    ASSERT_GE(with_motion, 0) << "never re-acquired";
    EXPECT_LE(with_motion, 5);
    EXPECT_TRUE(without < 0 || without > with_motion + 10)
        << "found as fast without the motion cue: the scene does not test it";
  }
}

// A target that leaves over the right edge comes back, still, either deep inside the frame
// (farther than a search window from every edge) or within a window of the edge it left by.
// Out of view, a candidate deep inside needs oov_interior_confirm_factor x the confirmation PSR:
// with the factor at 1 both returns are re-acquired; with it out of reach (10 x a confirmation
// PSR of 15) the one inside is never re-acquired while the one at the edge is, as fast as without
// the factor; at the defaults (1.5 x 8.5) the target's own look, well matched, is taken back
// inside too.
TEST(RedetectOutOfViewTest, DeepInsideNeedsAStrongerConfirmation) {
  constexpr int kIn = 30, kOut = 40, kStill = 80;
  const Scene scene({640, 480}, {40.f, 32.f}, CV_8UC1, 3);
  // Returns the frames after the return until a measurement with IoU > 0.5 (-1: never), and
  // whether a measurement came while the target was away.
  auto run = [&](const TargetState& back, const TrackerOptions& options, bool* false_measurement) {
    const std::unique_ptr<Tracker> tracker = CpuTracker(options);
    if (tracker == nullptr) return -2;
    auto state = [&](int t) {
      if (t >= kIn + kOut) return back;
      return TargetState{{470.f + 7.f * static_cast<float>(t), 240.f}, 1.f};  // x > 660: out
    };
    EXPECT_TRUE(tracker->Init(scene.Render(state(0), 0), scene.Box(state(0))).ok());
    *false_measurement = false;
    bool left = false;
    for (int t = 1; t < kIn + kOut + kStill; ++t) {
      const bool away = t >= kIn && t < kIn + kOut;
      const auto r = tracker->Update(scene.Render(state(t), t, !away));
      EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
      if (!r.ok()) return -2;
      if (std::getenv("WINGMAN_TEST_VERBOSE") != nullptr) {
        std::printf("%3d %-12s %7.1f %7.1f psr %6.2f\n", t, TrackStatusName(r->status), r->box.x,
                    r->box.y, r->psr);
      }
      if (away && r->status == TrackStatus::kAbsent) left = true;
      if (away && t >= kIn + 5 && HasMeasurement(r->status)) *false_measurement = true;
      if (t >= kIn + kOut && HasMeasurement(r->status) && IoU(r->box, scene.Box(back)) > 0.5f) {
        EXPECT_TRUE(left) << "the tracker never saw the target leave the view";
        return t - (kIn + kOut);
      }
    }
    return -1;
  };
  const TargetState inside{{470.f, 240.f}, 1.f};  // 170 px from the edge it left by
  const TargetState edge{{595.f, 240.f}, 1.f};    // 45 px from it (a window: 76 px)
  // The target's own texture comes back matched almost perfectly (PSR above 100), so the two
  // runs that test the factor confirm at PSR 15: a factor of 10 then asks for 150 inside.
  TrackerOptions plain;
  plain.redetect_confirm_psr = 15.f;
  plain.oov_interior_confirm_factor = 1.f;
  TrackerOptions strict = plain;
  strict.oov_interior_confirm_factor = 10.f;
  bool false_measurement = true;
  const int plain_inside = run(inside, plain, &false_measurement);
  EXPECT_FALSE(false_measurement);
  const int strict_inside = run(inside, strict, &false_measurement);
  EXPECT_FALSE(false_measurement);
  // The default's factor (1.5) still lets the target's own look, matched well, back inside.
  const int default_inside = run(inside, TrackerOptions{}, &false_measurement);
  EXPECT_FALSE(false_measurement);
  const int plain_edge = run(edge, plain, &false_measurement);
  const int strict_edge = run(edge, strict, &false_measurement);
  EXPECT_FALSE(false_measurement);
  std::printf(
      "[ OOV      ] inside: %d frames (factor 1), %d (10), %d (default); at the edge: "
      "%d, %d\n",
      plain_inside, strict_inside, default_inside, plain_edge, strict_edge);
  EXPECT_GE(plain_inside, 0) << "not re-acquired inside: the scene does not test the factor";
  EXPECT_EQ(strict_inside, -1);
  EXPECT_GE(default_inside, 0);
  EXPECT_GE(plain_edge, 0);
  EXPECT_EQ(strict_edge, plain_edge);
}

TEST(RedetectOptionsTest, ScalesAndGrowthAreValidated) {
  TrackerOptions o;
  o.redetect_num_scales = 0;
  EXPECT_NE(o.Validate().message().find("redetect_num_scales"), std::string::npos);
  o = {};
  o.redetect_scale_step = 0.9f;
  EXPECT_NE(o.Validate().message().find("redetect_scale_step"), std::string::npos);
  o = {};
  o.redetect_size_psr_penalty = -1.f;
  EXPECT_NE(o.Validate().message().find("redetect_size_psr_penalty"), std::string::npos);
  o = {};
  o.motion_scale = 0.f;
  EXPECT_NE(o.Validate().message().find("motion_scale"), std::string::npos);
  o = {};
  o.motion_diff_threshold = 300.f;
  EXPECT_NE(o.Validate().message().find("motion_diff_threshold"), std::string::npos);
  o = {};
  o.motion_candidates = -1;
  EXPECT_NE(o.Validate().message().find("motion_candidates"), std::string::npos);
  o = {};
  o.motion_search_factor = -0.5f;
  EXPECT_NE(o.Validate().message().find("motion_search_factor"), std::string::npos);
  o = {};
  o.block_search_growth = std::nanf("");
  EXPECT_NE(o.Validate().message().find("block_search_growth"), std::string::npos);
  o = {};
  o.block_search_max_grid = 17;
  EXPECT_NE(o.Validate().message().find("block_search_max_grid"), std::string::npos);
  o = {};
  o.oov_interior_confirm_factor = 0.5f;
  EXPECT_NE(o.Validate().message().find("oov_interior_confirm_factor"), std::string::npos);
  EXPECT_TRUE(TrackerOptions{}.Validate().ok());
}

}  // namespace
}  // namespace wingman
