// Loss handling (SPEC section 2, Algorithm 1, and section 4; service/tracker/tracker.h): when the
// target vanishes (the frame shows the bare background, a uniform gray, or pure noise) the
// tracker must report a loss within a few frames, and while lost it must not learn (model_updated
// false, no filter update reaches the backend, the box is flagged as a prediction, never a
// measurement). Every result's status must agree with the thresholds on its PSR, and a model kept
// clean during the loss must recognise the target when it comes back.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include "kernels/backend.h"
#include "service/tracker/tracker.h"
#include "tests/tracker/recording_backend.h"
#include "tests/tracker/scene.h"

namespace wingman {
namespace {

using test_scene::Scene;
using test_scene::SmoothTexture;
using test_scene::TargetState;

// The relation of a result's status to its PSR (tracker.h, TrackStatus and TrackerOptions;
// tracker.cc, Update):
//   psr <= psr_lost => no measurement (lost, re-detecting or absent); a measurement below T_m is
//                  never reported (a re-acquisition needs redetect_confirm_psr > T_m);
//   kTracking  <=> the translation filter learned (model_updated), which needs psr > psr_update
//                  (and the APCE gate), so a measurement with psr <= psr_update is kUncertain;
//   redetector_candidate => a measurement with psr > psr_redetector;
//   a frame without a measurement runs no scale estimation (scale_psr 0), learns nothing and
//   its box is a prediction (except a motion acquisition and its probation: H_t and the scale
//   filter learn the new look, nothing else does, and nothing is reported).
void ExpectConsistent(const TrackResult& r, const TrackerOptions& o, const std::string& where) {
  SCOPED_TRACE(where);
  ASSERT_TRUE(std::isfinite(r.psr) && std::isfinite(r.apce) && std::isfinite(r.scale_psr));
  if (r.psr <= o.psr_lost) {
    EXPECT_FALSE(HasMeasurement(r.status)) << TrackStatusName(r.status) << " psr " << r.psr;
  }
  // (A motion acquisition and its probation learn the new look without reporting it.)
  const bool motion_learning = r.motion_acquired || r.motion_probation;
  EXPECT_EQ(r.status == TrackStatus::kTracking, r.model_updated && !motion_learning)
      << TrackStatusName(r.status) << " psr " << r.psr;
  if (r.status == TrackStatus::kTracking) {
    EXPECT_GT(r.psr, o.psr_update);
  }
  if (HasMeasurement(r.status) && r.psr <= o.psr_update) {
    EXPECT_EQ(r.status, TrackStatus::kUncertain) << "psr " << r.psr;
  }
  if (r.redetector_candidate) {
    EXPECT_TRUE(HasMeasurement(r.status));
    EXPECT_GT(r.psr, o.psr_redetector);
  }
  EXPECT_EQ(HasMeasurement(r.status), !r.predicted) << TrackStatusName(r.status);
  if (!HasMeasurement(r.status)) {
    EXPECT_FALSE(r.model_updated && !motion_learning);
    EXPECT_FALSE(r.redetector_updated);
    EXPECT_FALSE(r.template_stored);
    if (!motion_learning) {
      EXPECT_EQ(r.scale_psr, 0.f);
    }
  }
}

// What the frames show once the target is gone.
enum class Vanish { kBackground, kGray, kNoise };

std::string VanishName(Vanish v) {
  switch (v) {
    case Vanish::kBackground:
      return "background";
    case Vanish::kGray:
      return "gray";
    case Vanish::kNoise:
      return "noise";
  }
  return "?";
}

struct Param {
  Vanish vanish;
  int type;
};

std::string TypeName(int type) {
  return type == CV_8UC1 ? "gray8" : type == CV_8UC3 ? "bgr8" : "thermal16";
}

// Lets gtest print parameters by name.
void PrintTo(const Param& p, std::ostream* os) {
  *os << VanishName(p.vanish) << "/" << TypeName(p.type);
}

constexpr int kVisible = 20;  // frames 0..19 show the target
constexpr int kGone = 25;     // then 25 frames without it
constexpr int kBack = 15;     // then it is back where it was last seen
constexpr int kFrames = kVisible + kGone + kBack;
// "Within a few frames": the first lost report may come at most this many frames after the
// target vanished (0 = on the first empty frame).
constexpr int kMaxFramesToLost = 4;
// Scene seeds (textures, noise): each scenario is run on all of them.
constexpr std::array<std::uint64_t, 3> kSeeds = {1, 2, 3};

TargetState Path(int t) {
  const int tt = std::min(t, kVisible - 1);  // it stops where it vanished
  return TargetState{{120.f + 1.7f * tt, 110.f + 0.8f * tt}, 1.f};
}

cv::Mat ScenarioFrame(const Scene& scene, const Param& p, int t) {
  if (t < kVisible || t >= kVisible + kGone) return scene.Render(Path(t), t);
  cv::Mat f = scene.Render(Path(t), t, /*draw_target=*/false);
  switch (p.vanish) {
    case Vanish::kBackground:
      break;
    case Vanish::kGray:
      f.setTo(cv::Scalar::all(p.type == CV_16UC1 ? 7000 : 128));
      break;
    case Vanish::kNoise: {
      cv::RNG rng(1000 + t);
      rng.fill(f, cv::RNG::UNIFORM, p.type == CV_16UC1 ? 2000 : 0,
               p.type == CV_16UC1 ? 12000 : 256);
      break;
    }
  }
  return f;
}

// One run of a scenario: the results, what reached the backend, and the failures of the checks
// that every frame must pass (collected here, reported by the test).
struct Scenario {
  std::vector<TrackResult> results;      // index = frame; [0] unused (Init)
  std::vector<int> translation_updates;  // backend translation updates during frame t's Update
  std::vector<int> scale_updates;
  int first_lost = -1;  // first frame without a measurement in the gap, -1 if none
  int lost_in_gap = 0;
};

const Scenario& RunScenario(const Param& p, std::uint64_t seed) {
  // Both tests of a parameter look at the same runs.
  static std::map<std::tuple<int, int, std::uint64_t>, Scenario> cache;
  const auto key = std::make_tuple(static_cast<int>(p.vanish), p.type, seed);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  Scenario& sc = cache[key];
  const Scene scene({320, 240}, {40.f, 32.f}, p.type, seed);
  auto counting = std::make_shared<testing::RecordingBackend>(*kernels::CreateBackend({"cpu"}));
  auto tracker = Tracker::Create(TrackerOptions{}, counting);
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return sc;
  const absl::Status init = (*tracker)->Init(ScenarioFrame(scene, p, 0), scene.Box(Path(0)));
  EXPECT_TRUE(init.ok()) << init;
  if (!init.ok()) return sc;
  sc.results.resize(kFrames);
  sc.translation_updates.assign(kFrames, 0);
  sc.scale_updates.assign(kFrames, 0);
  for (int t = 1; t < kFrames; ++t) {
    const int tu0 = counting->translation_updates;
    const int su0 = counting->scale_updates;
    const auto r = (*tracker)->Update(ScenarioFrame(scene, p, t));
    EXPECT_TRUE(r.ok()) << "frame " << t << ": " << r.status();
    if (!r.ok()) {
      sc.results.resize(t);
      return sc;
    }
    sc.results[t] = *r;
    sc.translation_updates[t] = counting->translation_updates - tu0;
    sc.scale_updates[t] = counting->scale_updates - su0;
    if (t >= kVisible && t < kVisible + kGone && !HasMeasurement(r->status)) {
      if (sc.first_lost < 0) sc.first_lost = t;
      ++sc.lost_in_gap;
    }
  }
  return sc;
}

class LostTest : public ::testing::TestWithParam<Param> {};

// While the target is visible the tracker tracks; once it is gone, nothing is learned (no frame
// of the gap updates a filter, whatever its status), frames without a measurement report a
// predicted box that stays near the last good one (the motion model's velocity decays), every
// status agrees with its PSR, and when the target comes back the clean model finds it again.
TEST_P(LostTest, DoesNotLearnWhileTheTargetIsGone) {
  const TrackerOptions options;
  for (std::uint64_t seed : kSeeds) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Scenario& sc = RunScenario(GetParam(), seed);
    ASSERT_EQ(static_cast<int>(sc.results.size()), kFrames);
    cv::Rect2f last_good;  // the last box with status kTracking
    for (int t = 1; t < kFrames; ++t) {
      const TrackResult& r = sc.results[t];
      const std::string where = "frame " + std::to_string(t);
      ExpectConsistent(r, options, where);
      // model_updated (H_t), redetector_updated (H_rd) and template_stored report exactly what
      // reached the backend; the scale filter learns only on frames where H_t does.
      EXPECT_EQ(sc.translation_updates[t], (r.model_updated ? 1 : 0) +
                                               (r.redetector_updated ? 1 : 0) +
                                               (r.template_stored ? 1 : 0))
          << where;
      if (!r.model_updated) {
        EXPECT_EQ(sc.scale_updates[t], 0) << where;
      }
      if (t < kVisible) {
        EXPECT_TRUE(HasMeasurement(r.status)) << where << " psr " << r.psr;
      } else if (t < kVisible + kGone) {
        EXPECT_FALSE(r.model_updated)
            << where << " (target gone) psr " << r.psr << " apce " << r.apce;
      }
      if (!HasMeasurement(r.status)) {
        // The prediction: the last reliably measured box (here: the last tracked one, or a later
        // one with PSR >= weak_psr) moved by a decaying velocity (a few px/frame here).
        EXPECT_TRUE(r.predicted) << where;
        EXPECT_LT(cv::norm(r.box.tl() - last_good.tl()), 0.5 * (last_good.width + last_good.height))
            << where << ": the prediction ran away from the last confident box";
      } else if (r.status == TrackStatus::kTracking) {
        last_good = r.box;
      }
    }
    // The target is back where it vanished: found again within 3 frames, tracked at the end.
    int found = -1;
    for (int t = kVisible + kGone; t < kFrames && found < 0; ++t) {
      if (HasMeasurement(sc.results[t].status)) found = t;
    }
    std::string after;
    for (int t = kVisible + kGone; t < kFrames; ++t) {
      after += " " + std::string(TrackStatusName(sc.results[t].status)) + "/" +
               std::to_string(sc.results[t].psr).substr(0, 4) + "@" +
               std::to_string(static_cast<int>(sc.results[t].center.x)) + "," +
               std::to_string(static_cast<int>(sc.results[t].center.y));
    }
    ASSERT_GE(found, 0) << "did not recover when the target came back:" << after;
    EXPECT_LE(found - (kVisible + kGone), 3);
    const TrackResult& last = sc.results.back();
    EXPECT_EQ(last.status, TrackStatus::kTracking) << "psr " << last.psr;
    const cv::Rect2f gt =
        Scene({320, 240}, {40.f, 32.f}, GetParam().type, seed).Box(Path(kFrames - 1));
    EXPECT_NEAR(last.center.x, gt.x + 0.5f * gt.width, 3.f);
    EXPECT_NEAR(last.center.y, gt.y + 0.5f * gt.height, 3.f);
  }
}

// The target vanishes: no measurement (PSR <= psr_lost, or the status recognizer's drift rules)
// within kMaxFramesToLost frames.
//
// Exception: on gray frames, a bare background of the very same texture statistics as the
// target answers with PSR 5.2-6.1, at the absolute threshold, so PSR alone cannot call it lost
// (on colour frames the histograms tell the two apart). There the tracker must never claim to
// track confidently nor learn the background, and the status recognizer's weak-streak rule
// (more than uncertain_lost_frames uncertain frames with low TS and PSR) must declare the loss
// within kMaxFramesToLost + uncertain_lost_frames + 1 frames.
TEST_P(LostTest, ReportsLostWithinAFewFrames) {
  int max_frames_to_lost = kMaxFramesToLost;
  if (GetParam().vanish == Vanish::kBackground && GetParam().type != CV_8UC3) {
    for (std::uint64_t seed : kSeeds) {
      SCOPED_TRACE(::testing::Message() << "seed " << seed);
      const Scenario& sc = RunScenario(GetParam(), seed);
      for (int t = kVisible; t < kVisible + kGone; ++t) {
        EXPECT_NE(sc.results[t].status, TrackStatus::kTracking) << "frame " << t;
        EXPECT_FALSE(sc.results[t].model_updated) << "frame " << t;
      }
    }
    max_frames_to_lost += TrackerOptions{}.uncertain_lost_frames + 1;
  }
  for (std::uint64_t seed : kSeeds) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    const Scenario& sc = RunScenario(GetParam(), seed);
    ASSERT_EQ(static_cast<int>(sc.results.size()), kFrames);
    std::string psrs;
    for (int t = kVisible; t < kVisible + kGone; ++t) {
      psrs += " " + std::to_string(sc.results[t].psr).substr(0, 4);
    }
    if (sc.first_lost < 0) {
      ADD_FAILURE() << "never reported lost in " << kGone << " frames without the target; psr_lost "
                    << TrackerOptions{}.psr_lost << ", PSRs of the gap:" << psrs;
      continue;
    }
    EXPECT_LE(sc.first_lost - kVisible, max_frames_to_lost)
        << "first lost on the " << sc.first_lost - kVisible + 1
        << "th frame without the target; psr_lost " << TrackerOptions{}.psr_lost
        << ", PSRs of the gap:" << psrs;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Vanishing, LostTest,
    ::testing::Values(Param{Vanish::kBackground, CV_8UC1}, Param{Vanish::kBackground, CV_8UC3},
                      Param{Vanish::kBackground, CV_16UC1}, Param{Vanish::kGray, CV_8UC1},
                      Param{Vanish::kGray, CV_8UC3}, Param{Vanish::kGray, CV_16UC1},
                      Param{Vanish::kNoise, CV_8UC1}, Param{Vanish::kNoise, CV_8UC3},
                      Param{Vanish::kNoise, CV_16UC1}),
    [](const auto& param_info) {
      return VanishName(param_info.param.vanish) + "_" + TypeName(param_info.param.type);
    });

}  // namespace
}  // namespace wingman
