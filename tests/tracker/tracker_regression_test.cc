// Accuracy regressions of the tracker: success AUC (OTB one-pass evaluation) on the built-in
// synthetic day and thermal sequences up to the occlusion, and on a few real dev-set sequences
// (skipped when the data is absent). The thresholds sit about 0.1-0.15 below the measured values:
// tuning noise passes, a broken tracker (wrong sign of a shift, a dead scale filter, a model that
// never learns, a broken feature channel) does not.
//
// Data directory: $WINGMAN_DATA_DIR if set, else WINGMAN_DEFAULT_DATA_DIR (set by CMake to
// ../shared/data/sequences next to the source tree).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

#ifndef WINGMAN_DEFAULT_DATA_DIR
#define WINGMAN_DEFAULT_DATA_DIR ""
#endif

namespace wingman {
namespace {

using sequence::GroundTruthBox;
using sequence::SequenceSource;

std::string DataDir() {
  const char* env = std::getenv("WINGMAN_DATA_DIR");
  if (env != nullptr && env[0] != '\0') return env;
  return WINGMAN_DEFAULT_DATA_DIR;
}

double IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0.f ? inter / uni : 0.0;
}

// Success AUC: the mean over the 21 thresholds 0, 0.05, ..., 1 of the fraction of frames whose
// IoU is strictly greater than the threshold.
double SuccessAuc(const std::vector<double>& ious) {
  if (ious.empty()) return 0.0;
  double sum = 0.0;
  for (int k = 0; k <= 20; ++k) {
    const double threshold = 0.05 * k;
    int above = 0;
    for (double iou : ious) above += iou > threshold;
    sum += static_cast<double>(above) / ious.size();
  }
  return sum / 21.0;
}

struct Evaluation {
  double auc = 0.0;
  int frames = 0;  // scored frames
  int lost = 0;
  double ms_per_frame = 0.0;
};

// One-pass evaluation: Init on frame 0's ground truth, Update on frames 1..end-1. Frames whose
// ground truth is absent are not scored; a lost frame scores IoU 0.
Evaluation Evaluate(const SequenceSource& seq, int end) {
  Evaluation ev;
  auto tracker = Tracker::Create(TrackerOptions{});
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return ev;
  auto first = seq.Frame(0);
  EXPECT_TRUE(first.ok()) << first.status();
  const GroundTruthBox init_box = seq.GroundTruth(0);
  EXPECT_TRUE(init_box.has_value()) << seq.name() << ": no ground truth on frame 0";
  if (!first.ok() || !init_box) return ev;
  const absl::Status init = (*tracker)->Init(*first, *init_box);
  EXPECT_TRUE(init.ok()) << init;
  if (!init.ok()) return ev;
  std::vector<double> ious;
  double tracker_ms = 0.0;
  for (int i = 1; i < end; ++i) {
    auto frame = seq.Frame(i);
    EXPECT_TRUE(frame.ok()) << seq.name() << " frame " << i << ": " << frame.status();
    if (!frame.ok()) return ev;
    const auto r = (*tracker)->Update(*frame);
    EXPECT_TRUE(r.ok()) << seq.name() << " frame " << i << ": " << r.status();
    if (!r.ok()) return ev;
    EXPECT_TRUE(std::isfinite(r->box.x) && std::isfinite(r->box.y) && std::isfinite(r->box.width) &&
                std::isfinite(r->box.height) && std::isfinite(r->psr))
        << seq.name() << " frame " << i;
    tracker_ms += r->time_ms;
    const GroundTruthBox gt = seq.GroundTruth(i);
    if (!gt) continue;
    const bool lost = !HasMeasurement(r->status);  // no measurement: scored as a failure
    ev.lost += lost;
    ious.push_back(lost ? 0.0 : IoU(r->box, *gt));
  }
  ev.frames = static_cast<int>(ious.size());
  ev.auc = SuccessAuc(ious);
  ev.ms_per_frame = end > 1 ? tracker_ms / (end - 1) : 0.0;
  return ev;
}

void Record(const std::string& name, const Evaluation& ev, double threshold) {
  std::printf("[ AUC      ] %s: %.3f over %d frames (%d lost), threshold %.2f, %.1f ms/frame\n",
              name.c_str(), ev.auc, ev.frames, ev.lost, threshold, ev.ms_per_frame);
  ::testing::Test::RecordProperty("auc", std::to_string(ev.auc));
}

TEST(SuccessAucTest, MatchesHandComputation) {
  EXPECT_DOUBLE_EQ(SuccessAuc({1.0, 1.0}), 20.0 / 21.0);  // IoU 1 is not > 1
  EXPECT_DOUBLE_EQ(SuccessAuc({0.0, 0.0}), 0.0);          // nor is 0 > 0
  // 0.5: above the thresholds 0 .. 0.45 (10 of them), not above 0.5.
  EXPECT_NEAR(SuccessAuc({0.5}), 10.0 / 21.0, 1e-12);
  EXPECT_NEAR(SuccessAuc({0.5, 0.0}), 5.0 / 21.0, 1e-12);
  EXPECT_NEAR(SuccessAuc({0.52}), 11.0 / 21.0, 1e-12);
}

// --- (a) the built-in synthetic sequences, frames before the occlusion --------------------------

struct SyntheticCase {
  sequence::SyntheticLook look;
  double min_auc;
};

class SyntheticRegressionTest : public ::testing::TestWithParam<SyntheticCase> {};

// Measured (default TrackerOptions at the time of writing: psr_lost 5, psr_update 6,
// psr_redetector 10, apce_update_ratio 0.45; CPU backend): day 0.840, thermal 0.856, both over
// the 96 frames 1..96 (the occlusion begins at frame 97), none lost.
INSTANTIATE_TEST_SUITE_P(Looks, SyntheticRegressionTest,
                         ::testing::Values(SyntheticCase{sequence::SyntheticLook::kDay, 0.72},
                                           SyntheticCase{sequence::SyntheticLook::kThermal, 0.73}),
                         [](const auto& param_info) {
                           return std::string(sequence::SyntheticLookName(param_info.param.look));
                         });

TEST_P(SyntheticRegressionTest, AucBeforeOcclusion) {
  auto seq = sequence::MakeBuiltinSynthetic(GetParam().look);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const sequence::FrameRange occlusion = (*seq)->occlusion();
  ASSERT_FALSE(occlusion.empty());
  ASSERT_GT(occlusion.begin, 20);
  const Evaluation ev = Evaluate(**seq, occlusion.begin);
  Record((*seq)->name(), ev, GetParam().min_auc);
  EXPECT_GE(ev.frames, occlusion.begin - 1 - 5);  // nearly every frame before it has a box
  EXPECT_GT(ev.auc, GetParam().min_auc);
}

// --- (b) real dev-set sequences ---------------------------------------------------------------

struct DiskCase {
  const char* name;
  double min_auc;
};

class DevSetRegressionTest : public ::testing::TestWithParam<DiskCase> {};

// Measured (same options): otb_crossing 0.784 (119 frames, none lost), otb_couple 0.635
// (139 frames, 19 lost), vottir2015_horse (thermal) 0.695 (347 frames, none lost).
INSTANTIATE_TEST_SUITE_P(Sequences, DevSetRegressionTest,
                         ::testing::Values(DiskCase{"otb_crossing", 0.63},
                                           DiskCase{"otb_couple", 0.48},
                                           DiskCase{"vottir2015_horse", 0.54}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST_P(DevSetRegressionTest, AucOverTheSequence) {
  const std::string dir = DataDir() + "/" + GetParam().name;
  if (!std::filesystem::is_directory(dir)) {
    GTEST_SKIP() << "dev-set sequence not found: " << dir
                 << " (set WINGMAN_DATA_DIR to the directory holding the OTB-layout sequences)";
  }
  auto seq = sequence::DiskSequence::Open(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const Evaluation ev = Evaluate(**seq, (*seq)->size());
  Record((*seq)->name(), ev, GetParam().min_auc);
  EXPECT_GT(ev.frames, (*seq)->size() / 2);
  EXPECT_GT(ev.auc, GetParam().min_auc);
}

}  // namespace
}  // namespace wingman
