// Tests of the synthetic sequence generator: determinism, frame types, exact ground truth, the
// documented events (occlusion, exit and re-entry), option validation and the draw_target switch.
#include "service/sequence/synthetic.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace wingman::sequence {

// Lets gtest print looks by name (found by argument-dependent lookup).
void PrintTo(SyntheticLook look, std::ostream* os) { *os << SyntheticLookName(look); }

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::unique_ptr<SyntheticSequence> MakeOrDie(const SyntheticOptions& options) {
  auto seq = SyntheticSequence::Create(options);
  EXPECT_TRUE(seq.ok()) << seq.status();
  return seq.ok() ? *std::move(seq) : nullptr;
}

SyntheticOptions Options(SyntheticLook look, std::uint64_t seed = 1) {
  SyntheticOptions options;
  options.look = look;
  options.seed = seed;
  return options;
}

double MaxAbsDiff(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

// The tight box of a mask's nonzero pixels, as a ground-truth box (nullopt when empty).
GroundTruthBox MaskBox(const cv::Mat& mask) {
  if (cv::countNonZero(mask) == 0) return std::nullopt;
  std::vector<cv::Point> points;
  cv::findNonZero(mask, points);
  return cv::Rect2f(cv::boundingRect(points));
}

class SyntheticLookTest : public ::testing::TestWithParam<SyntheticLook> {};

INSTANTIATE_TEST_SUITE_P(Looks, SyntheticLookTest,
                         ::testing::Values(SyntheticLook::kDay, SyntheticLook::kThermal),
                         [](const auto& param_info) {
                           return SyntheticLookName(param_info.param);
                         });

TEST_P(SyntheticLookTest, SameOptionsGiveIdenticalPixelsAndGroundTruth) {
  auto a = MakeOrDie(Options(GetParam()));
  auto b = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->AllGroundTruth(), b->AllGroundTruth());
  // Out of order on one side: frames depend on the index only.
  for (int i : {200, 0, 104, 299}) {
    auto fa = a->Frame(i);
    auto fb = b->Frame(i);
    ASSERT_TRUE(fa.ok() && fb.ok());
    EXPECT_EQ(MaxAbsDiff(*fa, *fb), 0.0) << "frame " << i;
  }
  auto again = a->Frame(200);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(MaxAbsDiff(*again, *b->Frame(200)), 0.0);
}

TEST_P(SyntheticLookTest, DifferentSeedGivesDifferentPixelsAndPath) {
  auto a = MakeOrDie(Options(GetParam(), 1));
  auto b = MakeOrDie(Options(GetParam(), 2));
  ASSERT_TRUE(a && b);
  EXPECT_GT(MaxAbsDiff(*a->Frame(0), *b->Frame(0)), 0.0);
  EXPECT_GT(MaxAbsDiff(*a->Frame(150), *b->Frame(150)), 0.0);
  EXPECT_NE(a->AllGroundTruth(), b->AllGroundTruth());
}

TEST_P(SyntheticLookTest, FramesHaveTheLooksTypeAndSize) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  const int type = GetParam() == SyntheticLook::kDay ? CV_8UC3 : CV_16UC1;
  for (int i : {0, 150, 299}) {
    auto frame = seq->Render(i);
    ASSERT_TRUE(frame.ok()) << frame.status();
    EXPECT_EQ(frame->image.type(), type);
    EXPECT_EQ(frame->image.size(), cv::Size(640, 480));
    EXPECT_EQ(frame->target_mask.type(), CV_8UC1);
    EXPECT_EQ(frame->visible_mask.type(), CV_8UC1);
    EXPECT_EQ(frame->target_mask.size(), cv::Size(640, 480));
  }
}

TEST_P(SyntheticLookTest, GroundTruthIsTheTightBoxOfTheTargetMask) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  int unoccluded_checked = 0;
  for (int i = 0; i < seq->size(); i += 3) {
    auto frame = seq->Render(i);
    ASSERT_TRUE(frame.ok()) << frame.status();
    const SyntheticFrameInfo& info = seq->info(i);
    const GroundTruthBox gt = seq->GroundTruth(i);
    ASSERT_EQ(gt.has_value(), info.present) << "frame " << i;
    EXPECT_EQ(info.present, info.visible_fraction >= kMinVisibleFraction) << "frame " << i;
    EXPECT_LE(info.visible_fraction, info.in_frame_fraction);
    // The visible mask is the target mask minus the pole.
    EXPECT_EQ(cv::countNonZero(frame->visible_mask & ~frame->target_mask), 0);
    const int target_pixels = cv::countNonZero(frame->target_mask);
    const int visible_pixels = cv::countNonZero(frame->visible_mask);
    if (info.in_frame_fraction == 1.f && target_pixels > 0) {
      EXPECT_FLOAT_EQ(info.visible_fraction, static_cast<float>(visible_pixels) / target_pixels)
          << "frame " << i;
    }
    if (!gt) continue;
    EXPECT_EQ(gt, MaskBox(frame->target_mask)) << "frame " << i;
    if (visible_pixels == target_pixels) {  // nothing behind the pole
      EXPECT_EQ(gt, MaskBox(frame->visible_mask)) << "frame " << i;
      ++unoccluded_checked;
    }
  }
  EXPECT_GT(unoccluded_checked, 50);
}

TEST_P(SyntheticLookTest, FirstFrameBoxIsTheTargetSize) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  const GroundTruthBox gt = seq->GroundTruth(0);
  ASSERT_TRUE(gt.has_value());
  EXPECT_NEAR(gt->width, 56, 1.5);
  EXPECT_NEAR(gt->height, 36, 1.5);
  EXPECT_FLOAT_EQ(seq->info(0).scale, 1.f);
  EXPECT_NEAR(gt->x + gt->width / 2, seq->info(0).center.x + 0.5, 1.0);
}

TEST_P(SyntheticLookTest, EventsAreMarkedAbsentNearTheDocumentedFractions) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  const int n = seq->size();
  const FrameRange occ = seq->occlusion();
  const FrameRange out = seq->out_of_view();
  ASSERT_FALSE(occ.empty());
  ASSERT_FALSE(out.empty());
  // The pole: centered near 35%, a few percent of the sequence long.
  EXPECT_NEAR((occ.begin + occ.end) / 2.0, 0.35 * n, 0.03 * n);
  EXPECT_GE(occ.size(), 3);
  EXPECT_LE(occ.size(), 0.1 * n);
  // Exit around 62%, re-entry around 76%.
  EXPECT_NEAR(out.begin, 0.62 * n, 0.04 * n);
  EXPECT_NEAR(out.end, 0.76 * n, 0.04 * n);
  for (int i = occ.begin; i < occ.end; ++i) {
    EXPECT_FALSE(seq->GroundTruth(i).has_value()) << "frame " << i;
    EXPECT_GE(seq->info(i).in_frame_fraction, kMinVisibleFraction) << "frame " << i;
  }
  for (int i = out.begin; i < out.end; ++i) {
    EXPECT_FALSE(seq->GroundTruth(i).has_value()) << "frame " << i;
    EXPECT_LT(seq->info(i).in_frame_fraction, kMinVisibleFraction) << "frame " << i;
  }
  // Present around the events, and absent nowhere else.
  for (int i : {0, occ.begin - 1, occ.end, out.begin - 1, out.end, n - 1}) {
    EXPECT_TRUE(seq->GroundTruth(i).has_value()) << "frame " << i;
  }
  int absent = 0;
  for (int i = 0; i < n; ++i) absent += !seq->GroundTruth(i).has_value();
  EXPECT_EQ(absent, occ.size() + out.size());
}

TEST_P(SyntheticLookTest, ScaleAndRollStayInTheDocumentedRange) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  float min_scale = 10, max_scale = 0, max_roll = 0;
  for (int i = 0; i < seq->size(); ++i) {
    min_scale = std::min(min_scale, seq->info(i).scale);
    max_scale = std::max(max_scale, seq->info(i).scale);
    max_roll = std::max(max_roll, std::abs(seq->info(i).roll_deg));
  }
  EXPECT_NEAR(min_scale, 0.6f, 0.01f);
  EXPECT_NEAR(max_scale, 1.6f, 0.01f);
  EXPECT_LE(max_roll, 10.f);
  EXPECT_GE(max_roll, 7.f);
}

TEST_P(SyntheticLookTest, DrawTargetFalseChangesOnlyPixelsAroundTheTarget) {
  SyntheticOptions options = Options(GetParam());
  auto with = MakeOrDie(options);
  options.draw_target = false;
  auto without = MakeOrDie(options);
  ASSERT_TRUE(with && without);
  EXPECT_EQ(with->AllGroundTruth(), without->AllGroundTruth());
  for (int i : {0, 60, 150, 250}) {
    auto a = with->Render(i);
    auto b = without->Render(i);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(MaxAbsDiff(a->target_mask, b->target_mask), 0.0);
    cv::Mat diff;
    cv::absdiff(a->image, b->image, diff);
    if (diff.channels() > 1) cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    diff = diff > 0;
    ASSERT_GT(cv::countNonZero(diff), 0) << "frame " << i << ": the target was not drawn";
    // The blur spreads the target by a few pixels at most.
    cv::Mat near_target;
    cv::dilate(a->target_mask, near_target, cv::Mat::ones(15, 15, CV_8UC1));
    EXPECT_EQ(cv::countNonZero(diff & ~near_target), 0) << "frame " << i;
  }
}

TEST_P(SyntheticLookTest, DisablingEventsRemovesThem) {
  SyntheticOptions options = Options(GetParam());
  options.occlusion = false;
  auto no_pole = MakeOrDie(options);
  ASSERT_TRUE(no_pole);
  EXPECT_TRUE(no_pole->occlusion().empty());
  EXPECT_FALSE(no_pole->out_of_view().empty());
  for (int i = 0; i < no_pole->size(); ++i) {
    EXPECT_EQ(no_pole->info(i).visible_fraction, no_pole->info(i).in_frame_fraction);
  }
  options.exit_and_reentry = false;
  auto calm = MakeOrDie(options);
  ASSERT_TRUE(calm);
  EXPECT_TRUE(calm->occlusion().empty());
  EXPECT_TRUE(calm->out_of_view().empty());
  for (int i = 0; i < calm->size(); ++i) {
    EXPECT_TRUE(calm->GroundTruth(i).has_value()) << "frame " << i;
  }
}

TEST_P(SyntheticLookTest, DistractorsChangePixelsButNotGroundTruth) {
  SyntheticOptions options = Options(GetParam());
  auto with = MakeOrDie(options);
  options.distractors = false;
  auto without = MakeOrDie(options);
  ASSERT_TRUE(with && without);
  EXPECT_EQ(with->AllGroundTruth(), without->AllGroundTruth());
  EXPECT_GT(MaxAbsDiff(*with->Frame(60), *without->Frame(60)), 0.0);    // the look-alike
  EXPECT_GT(MaxAbsDiff(*with->Frame(135), *without->Frame(135)), 0.0);  // the bird
}

TEST_P(SyntheticLookTest, NoiseScaleScalesTheSensorNoise) {
  SyntheticOptions options = Options(GetParam());
  options.noise_scale = 0;
  auto clean = MakeOrDie(options);
  options.noise_scale = 1;
  auto noisy = MakeOrDie(options);
  ASSERT_TRUE(clean && noisy);
  cv::Mat a, b;
  clean->Frame(10)->convertTo(a, CV_32F);
  noisy->Frame(10)->convertTo(b, CV_32F);
  cv::Mat d = b - a;
  cv::Scalar mean, stddev;
  cv::meanStdDev(d.reshape(1), mean, stddev);
  const double sigma = GetParam() == SyntheticLook::kDay ? 2.5 : 35.0;
  EXPECT_NEAR(stddev[0], sigma, 0.2 * sigma);
  EXPECT_NEAR(mean[0], 0.0, 0.1 * sigma);
}

TEST_P(SyntheticLookTest, RendersTheSameFromSeveralThreads) {
  auto seq = MakeOrDie(Options(GetParam()));
  ASSERT_TRUE(seq);
  const std::vector<int> frames = {3, 77, 104, 190, 251, 298};
  std::vector<cv::Mat> sequential;
  for (int i : frames) sequential.push_back(*seq->Frame(i));
  std::vector<cv::Mat> parallel(frames.size());
  std::vector<std::thread> threads;
  for (size_t k = 0; k < frames.size(); ++k) {
    threads.emplace_back([&, k] { parallel[k] = *seq->Frame(frames[k]); });
  }
  for (std::thread& t : threads) t.join();
  for (size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(MaxAbsDiff(sequential[k], parallel[k]), 0.0) << "frame " << frames[k];
  }
}

TEST_P(SyntheticLookTest, BadIndexIsOutOfRange) {
  SyntheticOptions options = Options(GetParam());
  options.num_frames = 10;
  options.frame_size = {160, 160};
  options.target_size = {24, 16};
  auto seq = MakeOrDie(options);
  ASSERT_TRUE(seq);
  EXPECT_EQ(seq->Frame(-1).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(seq->Frame(10).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(seq->Render(10).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_TRUE(seq->Frame(9).ok());
}

TEST(SyntheticTest, ThermalTargetIsHotterThanTheScene) {
  auto seq = MakeOrDie(Options(SyntheticLook::kThermal));
  ASSERT_TRUE(seq);
  for (int i : {0, 150, 280}) {
    auto frame = seq->Render(i);
    ASSERT_TRUE(frame.ok());
    double lo = 0, hi = 0;
    cv::minMaxLoc(frame->image, &lo, &hi);
    EXPECT_GE(lo, 1500) << "frame " << i;
    EXPECT_LE(hi, 13000) << "frame " << i;
    const double target = cv::mean(frame->image, frame->visible_mask)[0];
    const double scene = cv::mean(frame->image, frame->target_mask == 0)[0];
    EXPECT_GT(target, scene + 2000) << "frame " << i;
  }
}

TEST(SyntheticTest, ShorterSequencesKeepTheEvents) {
  SyntheticOptions options = Options(SyntheticLook::kDay, 7);
  options.num_frames = 120;
  auto seq = MakeOrDie(options);
  ASSERT_TRUE(seq);
  EXPECT_FALSE(seq->occlusion().empty());
  EXPECT_NEAR((seq->occlusion().begin + seq->occlusion().end) / 2.0, 0.35 * 120, 0.04 * 120);
  EXPECT_NEAR(seq->out_of_view().begin, 0.62 * 120, 0.05 * 120);
  EXPECT_NEAR(seq->out_of_view().end, 0.76 * 120, 0.05 * 120);
}

TEST(SyntheticTest, OtherFrameAndTargetSizes) {
  SyntheticOptions options = Options(SyntheticLook::kThermal, 3);
  options.frame_size = {320, 240};
  options.target_size = {40, 24};
  options.num_frames = 60;
  auto seq = MakeOrDie(options);
  ASSERT_TRUE(seq);
  auto frame = seq->Render(0);
  ASSERT_TRUE(frame.ok());
  EXPECT_EQ(frame->image.size(), cv::Size(320, 240));
  ASSERT_TRUE(seq->GroundTruth(0).has_value());
  EXPECT_NEAR(seq->GroundTruth(0)->width, 40, 1.5);
  EXPECT_EQ(seq->GroundTruth(0), MaskBox(frame->target_mask));
}

TEST(SyntheticTest, ValidateNamesTheBadField) {
  EXPECT_TRUE(SyntheticOptions().Validate().ok());
  struct Case {
    std::string field;
    SyntheticOptions options;
  };
  std::vector<Case> cases;
  auto add = [&](std::string field, auto change) {
    SyntheticOptions o;
    change(o);
    cases.push_back({std::move(field), o});
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  add("num_frames", [](SyntheticOptions& o) { o.num_frames = 9; });
  add("frame_size", [](SyntheticOptions& o) { o.frame_size = {159, 480}; });
  add("frame_size", [](SyntheticOptions& o) { o.frame_size = {640, 100000}; });
  add("target_size", [](SyntheticOptions& o) { o.target_size = {7.5f, 36}; });
  add("target_size", [](SyntheticOptions& o) { o.target_size = {56, 121}; });  // > 480 / 4
  add("target_size", [=](SyntheticOptions& o) { o.target_size = {nan, 36}; });
  add("noise_scale", [](SyntheticOptions& o) { o.noise_scale = -0.5f; });
  add("noise_scale", [=](SyntheticOptions& o) { o.noise_scale = nan; });
  add("look", [](SyntheticOptions& o) { o.look = static_cast<SyntheticLook>(7); });
  for (const Case& c : cases) {
    const absl::Status status = c.options.Validate();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << c.field;
    EXPECT_THAT(std::string(status.message()), HasSubstr(c.field)) << status;
    EXPECT_EQ(SyntheticSequence::Create(c.options).status().code(),
              absl::StatusCode::kInvalidArgument)
        << c.field;
  }
  SyntheticOptions edge;
  edge.num_frames = 10;
  edge.target_size = {120, 8};
  EXPECT_TRUE(edge.Validate().ok());
}

TEST(SyntheticTest, LookNamesRoundTripAndBadNamesListTheValidOnes) {
  for (SyntheticLook look : {SyntheticLook::kDay, SyntheticLook::kThermal}) {
    auto parsed = ParseSyntheticLook(SyntheticLookName(look));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, look);
  }
  auto bad = ParseSyntheticLook("infrared");
  ASSERT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("day"));
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("thermal"));
}

TEST(SyntheticTest, BuiltinSequencesAndNames) {
  auto day = MakeBuiltinSynthetic(SyntheticLook::kDay);
  auto thermal = MakeBuiltinSynthetic(SyntheticLook::kThermal);
  ASSERT_TRUE(day.ok() && thermal.ok());
  EXPECT_EQ((*day)->name(), "synthetic_day");
  EXPECT_EQ((*thermal)->name(), "synthetic_thermal");
  EXPECT_EQ((*day)->size(), 300);
  SyntheticOptions named;
  named.name = "my_seq";
  named.num_frames = 10;
  auto seq = MakeOrDie(named);
  ASSERT_TRUE(seq);
  EXPECT_EQ(seq->name(), "my_seq");
}

TEST(SyntheticTest, WritesAndReadsBackThroughDiskSequence) {
  SyntheticOptions options = Options(SyntheticLook::kThermal, 5);
  options.num_frames = 12;
  options.frame_size = {200, 160};
  options.target_size = {32, 20};
  auto seq = MakeOrDie(options);
  ASSERT_TRUE(seq);
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("wingman_synthetic_roundtrip_" + std::to_string(getpid()));
  fs::remove_all(dir);
  ASSERT_TRUE(WriteSequence(*seq, dir.string()).ok());
  auto disk = DiskSequence::Open(dir.string());
  ASSERT_TRUE(disk.ok()) << disk.status();
  ASSERT_EQ((*disk)->size(), seq->size());
  for (int i = 0; i < seq->size(); ++i) {
    EXPECT_EQ(MaxAbsDiff(*(*disk)->Frame(i), *seq->Frame(i)), 0.0) << "frame " << i;
    const GroundTruthBox a = (*disk)->GroundTruth(i), b = seq->GroundTruth(i);
    ASSERT_EQ(a.has_value(), b.has_value());
    if (a) {
      EXPECT_EQ(*a, *b);
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wingman::sequence
