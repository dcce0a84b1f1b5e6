// Re-acquisition by motion (TrackerOptions::motion_acquire): a target whose look changes at once
// (a car turning, seen from above) is lost by every filter, which match only the old look; the
// thing that goes on moving from where it was lost becomes the target again, with its new look
// learned. And the safeguards: a moving thing that stops during its probation is never reported,
// and the target's old look comes back with the loss (the target, returning, is re-detected by
// it); a thin post or a lattice mast moving in parallax near the camera is not taken.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

#include "kernels/backend.h"
#include "service/tracker/tracker.h"
#include "tests/tracker/scene.h"

namespace wingman {
namespace {

using test_scene::IoU;
using test_scene::Scene;
using test_scene::TargetState;

std::unique_ptr<Tracker> MakeTracker(const TrackerOptions& options) {
  auto backend = kernels::CreateBackend({"cpu"});
  EXPECT_TRUE(backend.ok()) << backend.status();
  auto tracker = Tracker::Create(options, std::shared_ptr<kernels::Backend>(std::move(*backend)));
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  return tracker.ok() ? std::move(*tracker) : nullptr;
}

void Print(int t, const TrackResult& r, const char* what) {
  if (std::getenv("WINGMAN_TEST_VERBOSE") == nullptr) return;
  std::printf("%3d %-12s %7.1f %7.1f %6.1f %6.1f psr %6.2f blobs %d %s\n", t,
              TrackStatusName(r.status), r.box.x, r.box.y, r.box.width, r.box.height, r.psr,
              r.moving_blobs, what);
}

// The target moves at (1.5, 0.5) px a frame; at frame kTurn its texture is replaced by another
// one (the same background), and it keeps moving. Returns the first frame with a measurement of
// IoU > 0.5 after the loss the turn causes, or -1; `wrong` counts measurements with IoU < 0.3;
// `size_sigma` gets the last frame's TrackResult::size_sigma (0 on every frame before the turn).
constexpr int kTurn = 30, kAfter = 70;
int RunTurn(const Scene& before, const Scene& after, const TrackerOptions& options, int* wrong,
            int* acquisitions, float* size_sigma) {
  auto tracker = MakeTracker(options);
  if (tracker == nullptr) return -2;
  auto state = [](int t) {
    return TargetState{{180.f + 1.5f * static_cast<float>(t), 200.f + 0.5f * static_cast<float>(t)},
                       1.f};
  };
  EXPECT_TRUE(tracker->Init(before.Render(state(0), 0), before.Box(state(0))).ok());
  int found = -1;
  bool lost = false;  // a frame without a measurement since the turn
  for (int t = 1; t < kTurn + kAfter; ++t) {
    const Scene& scene = t < kTurn ? before : after;
    const auto r = tracker->Update(scene.Render(state(t), t));
    EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
    if (!r.ok()) return -2;
    Print(t, *r, r->motion_acquired ? "motion acquired" : "");
    *acquisitions += r->motion_acquired;
    *size_sigma = r->size_sigma;
    if (t < kTurn) {
      EXPECT_EQ(r->size_sigma, 0.f) << "frame " << t;
    }
    if (!HasMeasurement(r->status)) {
      lost = lost || t >= kTurn;
      continue;
    }
    const float iou = IoU(r->box, scene.Box(state(t)));
    if (iou < 0.3f) ++*wrong;
    if (lost && iou > 0.5f && found < 0) found = t;
  }
  return found;
}

TEST(MotionAcquireTest, ATargetWhoseLookChangesIsTakenAgainByItsMotion) {
  for (std::uint64_t seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene before({640, 480}, {44.f, 32.f}, CV_8UC1, seed);
    const Scene after({640, 480}, {44.f, 32.f}, CV_8UC1, seed, /*target_seed=*/seed + 100);
    const TrackerOptions defaults;
    int wrong = 0, acquisitions = 0;
    float size_sigma = -1.f;
    const int with = RunTurn(before, after, defaults, &wrong, &acquisitions, &size_sigma);
    TrackerOptions off = defaults;
    off.motion_acquire = false;
    int off_wrong = 0, off_acquisitions = 0;
    float off_size_sigma = -1.f;
    const int without = RunTurn(before, after, off, &off_wrong, &off_acquisitions, &off_size_sigma);
    std::printf(
        "[ ACQUIRE ] seed %d: the turned target measured again from frame %d with re-acquisition "
        "by motion (%d acquisition), %d without (-1: not in %d frames)\n",
        static_cast<int>(seed), with, acquisitions, without, kAfter);
    ASSERT_GT(with, kTurn) << "never measured again after the turn";
    // The loss, motion_acquire_frames analysed frames, the probation: well under 30 frames.
    EXPECT_LE(with - kTurn, 30);
    EXPECT_EQ(acquisitions, 1);
    EXPECT_EQ(wrong, 0) << "a measurement off the target";
    // The size taken anew adds its uncertainty (one acquisition: exactly the option's).
    EXPECT_FLOAT_EQ(size_sigma, defaults.motion_acquire_size_sigma);
    EXPECT_EQ(off_acquisitions, 0);
    EXPECT_EQ(off_size_sigma, 0.f);
    EXPECT_TRUE(without < 0 || without > with + 20)
        << "measured as soon without re-acquisition by motion: the scene does not test it";
  }
}

// The target vanishes behind a wall at frame kGone; at once a different object 45 px away, in
// front of the wall, starts moving for kDecoyMoves frames, then stops and stays. It becomes a
// candidate (its motion began at the loss), but stops during its probation: never reported, and
// the loss resumes with the target's own look, which re-detects the target when it comes back
// (moving, elsewhere) at frame kBack.
TEST(MotionAcquireTest, AThingThatStopsMovingFailsItsProbationAndTheOldLookReturns) {
  constexpr int kGone = 30, kDecoyMoves = 10, kBack = 70, kEnd = 130;
  for (std::uint64_t seed : {3u, 4u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene scene({640, 480}, {44.f, 32.f}, CV_8UC1, seed);
    const Scene other({640, 480}, {44.f, 32.f}, CV_8UC1, seed, /*target_seed=*/seed + 100);
    auto tracker = MakeTracker(TrackerOptions{});
    ASSERT_NE(tracker, nullptr);
    auto target = [&](int t) {
      if (t < kGone) return TargetState{{200.f + 1.2f * static_cast<float>(t), 200.f}, 1.f};
      const float u = static_cast<float>(t - kBack);
      return TargetState{{300.f + 1.2f * u, 240.f + 0.4f * u}, 1.f};
    };
    auto decoy = [&](int t) {
      const float u = static_cast<float>(std::min(t, kGone + kDecoyMoves) - kGone);
      return TargetState{{280.f + 1.5f * u, 200.f - 1.f * u}, 1.f};
    };
    ASSERT_TRUE(tracker->Init(scene.Render(target(0), 0), scene.Box(target(0))).ok());
    int acquisitions = 0, back = -1;
    for (int t = 1; t < kEnd; ++t) {
      const bool gone = t >= kGone && t < kBack;
      cv::Mat frame = scene.Render(target(t), t, !gone);
      if (gone) {
        // Behind a wall (a flat block where it vanished).
        cv::rectangle(frame, cv::Rect(180, 148, 110, 105), cv::Scalar::all(90), cv::FILLED);
      }
      if (t >= kGone) {
        const cv::Rect box = cv::Rect(other.Box(decoy(t))) & cv::Rect(0, 0, frame.cols, frame.rows);
        other.Render(decoy(t), t)(box).copyTo(frame(box));
      }
      const auto r = tracker->Update(frame);
      ASSERT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
      Print(t, *r, r->motion_acquired ? "motion acquired" : "");
      acquisitions += r->motion_acquired;
      // A failed probation took nothing: the size is the one followed since Init.
      EXPECT_EQ(r->size_sigma, 0.f) << "frame " << t;
      if (gone && t >= kGone + 6) {
        EXPECT_FALSE(HasMeasurement(r->status))
            << "frame " << t << ": a box while the target is gone, psr " << r->psr;
      }
      if (!gone && t >= kBack && back < 0 && HasMeasurement(r->status) &&
          IoU(r->box, scene.Box(target(t))) > 0.5f) {
        back = t - kBack;
      }
    }
    std::printf(
        "[ ACQUIRE ] seed %d: %d acquisition(s) of the decoy, target re-detected %d frames "
        "after its return\n",
        static_cast<int>(seed), acquisitions, back);
    EXPECT_GE(acquisitions, 1) << "the decoy was never a candidate: the scene does not test it";
    ASSERT_GE(back, 0) << "the target was not re-detected: its look was not restored";
    EXPECT_LE(back, 25);
  }
}

// Something close to the camera moves against the background (parallax) where the target went
// behind it at frame kBehind: a thin post (32 x 120 px, a tall thin moving blob of about the
// target's area: its aspect is not the target's), or a lattice mast (40 px wide blocks 45 px
// tall, 10 px apart, the frame's height: each block's blob has the target's size and aspect,
// but they form a moving column far longer than the target). Neither is taken for the target.
enum class Near { kPost, kMast };
int NearStructureAcquisitions(Near what) {
  constexpr int kBehind = 30, kEnd = 70;
  const Scene scene({640, 480}, {44.f, 32.f}, CV_8UC1, 5);
  auto tracker = MakeTracker(TrackerOptions{});
  if (tracker == nullptr) return -1;
  auto target = [](int t) {
    return TargetState{{200.f + 1.5f * static_cast<float>(t), 220.f}, 1.f};
  };
  EXPECT_TRUE(tracker->Init(scene.Render(target(0), 0), scene.Box(target(0))).ok());
  int acquisitions = 0;
  for (int t = 1; t < kEnd; ++t) {
    cv::Mat frame = scene.Render(target(t), t, t < kBehind);
    // It arrives over the target's place at kBehind and drifts left at 2 px a frame while the
    // background stays.
    const int x = 200 + static_cast<int>(1.5f * kBehind) - 2 * (t - kBehind);
    if (t >= kBehind && what == Near::kPost) {
      for (int i = 0; i < 4; ++i) {  // striped so that it is seen to move
        cv::rectangle(frame, cv::Rect(x - 16 + 8 * i, 160, 8, 120),
                      cv::Scalar::all(i % 2 ? 60 : 160), cv::FILLED);
      }
    } else if (t >= kBehind) {
      for (int y = 0; y < frame.rows; y += 55) {
        cv::rectangle(frame, cv::Rect(x - 20, y, 40, 45), cv::Scalar::all(150), cv::FILLED);
        cv::rectangle(frame, cv::Rect(x - 12, y + 8, 24, 29), cv::Scalar::all(40), cv::FILLED);
      }
    }
    const auto r = tracker->Update(frame);
    EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
    if (!r.ok()) return -1;
    Print(t, *r, r->motion_acquired ? "motion acquired" : "");
    acquisitions += r->motion_acquired;
    if (t >= kBehind + 6) {
      EXPECT_FALSE(HasMeasurement(r->status)) << "frame " << t << ": a box on the structure";
    }
  }
  return acquisitions;
}

TEST(MotionAcquireTest, AThinPostIsNotTheTarget) {
  EXPECT_EQ(NearStructureAcquisitions(Near::kPost), 0);
}

TEST(MotionAcquireTest, ALatticeMastIsNotTheTarget) {
  EXPECT_EQ(NearStructureAcquisitions(Near::kMast), 0);
}

TEST(MotionAcquireTest, OptionsAreValidated) {
  auto bad = [](auto set, const char* name) {
    TrackerOptions o;
    set(o);
    const absl::Status s = o.Validate();
    EXPECT_FALSE(s.ok()) << name;
    EXPECT_NE(s.message().find(name), std::string::npos) << s.message();
  };
  bad([](TrackerOptions& o) { o.motion_acquire_frames = 1; }, "motion_acquire_frames");
  bad([](TrackerOptions& o) { o.motion_acquire_size_band = 0.5f; }, "motion_acquire_size_band");
  bad([](TrackerOptions& o) { o.motion_acquire_aspect_band = 0.9f; }, "motion_acquire_aspect_band");
  bad([](TrackerOptions& o) { o.motion_acquire_area_factor = 0.f; }, "motion_acquire_area_factor");
  bad([](TrackerOptions& o) { o.motion_acquire_resize_ratio = 0.5f; },
      "motion_acquire_resize_ratio");
  bad([](TrackerOptions& o) { o.motion_acquire_learning_rate = 1.5f; },
      "motion_acquire_learning_rate");
  bad([](TrackerOptions& o) { o.motion_acquire_probation = -1; }, "motion_acquire_probation");
  bad([](TrackerOptions& o) { o.motion_acquire_size_psr = std::nanf(""); },
      "motion_acquire_size_psr");
  bad([](TrackerOptions& o) { o.motion_acquire_size_sigma = -0.1f; }, "motion_acquire_size_sigma");
  EXPECT_TRUE(TrackerOptions{}.Validate().ok());
}

}  // namespace
}  // namespace wingman
