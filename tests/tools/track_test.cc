// Unit tests of wingman-track's helpers: command-line parsing, scoring and rendering.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "service/tools/annotate.h"
#include "service/tools/track_cli.h"
#include "service/tools/track_stats.h"

namespace wingman::tools {
namespace {

using Args = std::vector<std::string>;

// --- command line ---

TEST(ParseTrackCommandLineTest, DefaultsWithNoArguments) {
  absl::StatusOr<TrackCommandLine> cl = ParseTrackCommandLine(Args{});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_FALSE(cl->help);
  EXPECT_EQ(cl->synthetic, sequence::SyntheticLook::kDay);
  EXPECT_TRUE(cl->seq_dir.empty());
  EXPECT_FALSE(cl->init.has_value());
  EXPECT_EQ(cl->max_frames, 0);
  EXPECT_EQ(cl->out_dir, kDefaultOutDir);
  EXPECT_FALSE(cl->quiet);
  EXPECT_TRUE(cl->video);
  EXPECT_EQ(cl->tracker.padding, TrackerOptions{}.padding);
}

TEST(ParseTrackCommandLineTest, ParsesToolFlags) {
  absl::StatusOr<TrackCommandLine> cl =
      ParseTrackCommandLine(Args{"--synthetic", "thermal", "--frames=60", "--out", "/o",
                                 "--init", "10,20.5,30,40", "--quiet", "--no-video"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->synthetic, sequence::SyntheticLook::kThermal);
  EXPECT_EQ(cl->max_frames, 60);
  EXPECT_EQ(cl->out_dir, "/o");
  ASSERT_TRUE(cl->init.has_value());
  EXPECT_EQ(*cl->init, cv::Rect2f(10.f, 20.5f, 30.f, 40.f));
  EXPECT_TRUE(cl->quiet);
  EXPECT_FALSE(cl->video);

  cl = ParseTrackCommandLine(Args{"--seq=/data/seq"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->seq_dir, "/data/seq");
  EXPECT_EQ(cl->backend, "auto");
  EXPECT_EQ(cl->device, -1);

  cl = ParseTrackCommandLine(Args{"--backend", "vulkan", "--device=1"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->backend, "vulkan");
  EXPECT_EQ(cl->device, 1);
}

TEST(ParseTrackCommandLineTest, TrackerFlagsSetTheirFields) {
  absl::StatusOr<TrackCommandLine> cl = ParseTrackCommandLine(
      Args{"--padding", "1.5", "--learning-rate=0.05", "--histogram-weight", "0", "--num-scales",
           "17", "--psr-lost", "2.5", "--psr-update", "5", "--cell-size", "2"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_FLOAT_EQ(cl->tracker.padding, 1.5f);
  EXPECT_FLOAT_EQ(cl->tracker.learning_rate, 0.05f);
  EXPECT_FLOAT_EQ(cl->tracker.histogram_weight, 0.f);
  EXPECT_EQ(cl->tracker.num_scales, 17);
  EXPECT_FLOAT_EQ(cl->tracker.psr_lost, 2.5f);
  EXPECT_FLOAT_EQ(cl->tracker.psr_update, 5.f);
  EXPECT_EQ(cl->tracker.cell_size, 2);
}

// Every tracker flag is listed in --help with its default and accepts its field's default.
TEST(ParseTrackCommandLineTest, EveryTrackerFlagAcceptsItsDefault) {
  const TrackerOptions defaults;
  const std::string usage = TrackUsage();
  for (const TrackerFlag& f : TrackerFlags()) {
    EXPECT_NE(usage.find(f.name), std::string::npos) << f.name;
    EXPECT_NE(usage.find("[" + TrackerFlagDefault(f) + "]"), std::string::npos) << f.name;
    std::string value;
    if (auto* fp = std::get_if<float TrackerOptions::*>(&f.field)) {
      value = absl::StrFormat("%.9g", defaults.*(*fp));
    } else if (auto* ip = std::get_if<int TrackerOptions::*>(&f.field)) {
      value = std::to_string(defaults.*(*ip));
    } else if (auto* dp = std::get_if<double TrackerOptions::*>(&f.field)) {
      value = absl::StrFormat("%.17g", defaults.*(*dp));
    } else {
      value = defaults.*std::get<bool TrackerOptions::*>(f.field) ? "on" : "off";
    }
    absl::StatusOr<TrackCommandLine> cl = ParseTrackCommandLine(Args{f.name, value});
    ASSERT_TRUE(cl.ok()) << f.name << " " << value << ": " << cl.status();
  }
}

// The long-term and detector options are flags too; switches take on|off.
TEST(ParseTrackCommandLineTest, LongTermAndDetectorFlagsSetTheirFields) {
  absl::StatusOr<TrackCommandLine> cl = ParseTrackCommandLine(
      Args{"--long-term", "off", "--block-search-interval", "15", "--kalman-process-noise=0.5",
           "--template-max-used", "1", "--drift-needs-scr=off", "--detector", "/m.pb",
           "--detector-interval", "3", "--detector-psr", "12.5", "--detector-redetect", "off"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_FALSE(cl->tracker.long_term);
  EXPECT_EQ(cl->tracker.block_search_interval, 15);
  EXPECT_DOUBLE_EQ(cl->tracker.kalman_process_noise, 0.5);
  EXPECT_EQ(cl->tracker.template_max_used, 1);
  EXPECT_FALSE(cl->tracker.drift_needs_scr);
  EXPECT_EQ(cl->detector, "/m.pb");
  EXPECT_EQ(cl->tracker.detector_interval, 3);
  EXPECT_FLOAT_EQ(cl->tracker.detector_psr, 12.5f);
  EXPECT_FALSE(cl->tracker.detector_redetect);
  cl = ParseTrackCommandLine(Args{"--long-term=on"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_TRUE(cl->tracker.long_term);
}

// Flags have distinct names and fields, a help line and a --help section each.
TEST(ParseTrackCommandLineTest, FlagsAreDistinctAndDocumented) {
  const std::vector<TrackerFlag>& flags = TrackerFlags();
  std::set<std::string> names;
  for (size_t i = 0; i < flags.size(); ++i) {
    EXPECT_TRUE(names.insert(flags[i].name).second) << "duplicate " << flags[i].name;
    EXPECT_TRUE(flags[i].help != nullptr && flags[i].help[0] != '\0') << flags[i].name;
    EXPECT_TRUE(flags[i].group != nullptr && flags[i].group[0] != '\0') << flags[i].name;
    for (size_t j = 0; j < i; ++j) {
      EXPECT_FALSE(flags[i].field == flags[j].field) << flags[i].name << " " << flags[j].name;
    }
  }
}

TEST(ParseTrackCommandLineTest, HelpNeedsNothingElse) {
  absl::StatusOr<TrackCommandLine> cl = ParseTrackCommandLine(Args{"--bogus", "x"});
  EXPECT_FALSE(cl.ok());
  cl = ParseTrackCommandLine(Args{"--help", "--bogus"});
  ASSERT_TRUE(cl.ok());
  EXPECT_TRUE(cl->help);
  EXPECT_NE(TrackUsage().find("--synthetic"), std::string::npos);
}

TEST(ParseTrackCommandLineTest, RejectsBadCommandLines) {
  const std::vector<Args> bad = {
      {"--bogus"},                            // unknown flag
      {"stray"},                              // positional argument
      {"--out"},                              // missing value
      {"--out", "--quiet"},                   // a flag is not a value
      {"--out="},                             // empty value
      {"--quiet=yes"},                        // switch with a value
      {"--synthetic", "night"},               // unknown look
      {"--synthetic", "day", "--seq", "/s"},  // two sources
      {"--frames", "0"},                      // < 1
      {"--frames", "ten"},                    // not a number
      {"--init", "1,2,3"},                    // three fields
      {"--init", "1,2,0,4"},                  // w = 0
      {"--init", "1,2,nan,4"},                // not finite
      {"--padding", "abc"},                   // not a number
      {"--padding", "inf"},                   // not finite
      {"--padding", "11"},                    // Validate(): out of range
      {"--num-scales", "4"},                  // Validate(): even
      {"--num-scales", "3.5"},                // not an integer
      {"--psr-lost", "50"},                   // Validate(): T_m >= T_t
      {"--backend", "cuda"},                  // unknown backend
      {"--device", "-2"},                     // negative device index
      {"--long-term", "maybe"},               // a switch takes on|off
      {"--long-term", "1"},                   // ... not a number
      {"--kalman-process-noise", "0"},        // Validate(): > 0
      {"--kalman-process-noise", "nan"},      // not finite
      {"--block-search-interval", "0"},       // Validate(): >= 1
      {"--template-max-used", "11"},          // Validate(): in [1, 10]
      {"--detector-interval", "0"},           // Validate(): >= 1
      {"--detector-num-scales", "2"},         // Validate(): odd
      {"--detector"},                         // missing value
      {"--detector="},                        // empty value
  };
  for (const Args& args : bad) {
    EXPECT_EQ(ParseTrackCommandLine(args).status().code(), absl::StatusCode::kInvalidArgument)
        << args.front() << (args.size() > 1 ? " " + args[1] : "");
  }
}

// --- scoring ---

TEST(TrackStatsTest, IoUAndCenterError) {
  const cv::Rect2f a(0, 0, 10, 10);
  EXPECT_DOUBLE_EQ(eval::IoU(a, a), 1.0);
  EXPECT_DOUBLE_EQ(eval::IoU(a, cv::Rect2f(5, 0, 10, 10)), 50.0 / 150.0);
  EXPECT_DOUBLE_EQ(eval::IoU(a, cv::Rect2f(10, 0, 10, 10)), 0.0);  // touching
  EXPECT_DOUBLE_EQ(eval::IoU(a, cv::Rect2f(0, 0, 0, 10)), 0.0);
  EXPECT_DOUBLE_EQ(eval::IoU(a, cv::Rect2f(std::nanf(""), 0, 10, 10)), 0.0);
  EXPECT_DOUBLE_EQ(eval::CenterError(a, cv::Rect2f(3, 4, 10, 10)), 5.0);
}

TEST(TrackStatsTest, SuccessAucUsesStrictThresholds) {
  EXPECT_DOUBLE_EQ(eval::Auc(eval::SuccessCurve({})), 0.0);
  EXPECT_DOUBLE_EQ(eval::Auc(eval::SuccessCurve({0.0})), 0.0);
  EXPECT_DOUBLE_EQ(eval::Auc(eval::SuccessCurve({1.0})), 20.0 / 21.0);  // fails only at t = 1
  EXPECT_DOUBLE_EQ(eval::Auc(eval::SuccessCurve({0.5})), 10.0 / 21.0);  // > 0, 0.05, ..., 0.45
  EXPECT_DOUBLE_EQ(eval::Auc(eval::SuccessCurve({1.0, 0.0})), 10.0 / 21.0);
}

TEST(TrackStatsTest, PrecisionAndPercentile) {
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(eval::PrecisionAt({}, 20.0), 0.0);
  EXPECT_DOUBLE_EQ(eval::PrecisionAt({0.0, 20.0, 20.5, inf}, 20.0), 0.5);
  EXPECT_TRUE(std::isnan(Percentile({}, 50.0)));
  EXPECT_DOUBLE_EQ(Percentile({3.0, 1.0, 2.0}, 50.0), 2.0);
  EXPECT_DOUBLE_EQ(Percentile({1.0, 2.0, 3.0, 4.0}, 50.0), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({0.0, 10.0}, 90.0), 9.0);
  EXPECT_DOUBLE_EQ(Percentile({7.0}, 90.0), 7.0);
}

TEST(TrackStatsTest, ScoreRunDropsAbsentFramesAndCountsLostAsFailures) {
  const cv::Rect2f box(0, 0, 10, 10);
  const std::vector<std::optional<cv::Rect2f>> results = {box, std::nullopt, box, box};
  const std::vector<std::optional<cv::Rect2f>> gt = {box, box, std::nullopt,
                                                     cv::Rect2f(100, 100, 10, 10)};
  const RunScore s = ScoreRun(results, gt);
  EXPECT_EQ(s.frames, 4);
  EXPECT_EQ(s.present_frames, 3);
  EXPECT_DOUBLE_EQ(s.mean_iou, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.success_auc, (20.0 / 21.0) / 3.0);
  EXPECT_DOUBLE_EQ(s.precision20, 1.0 / 3.0);
}

// --profile's report: per-frame host phases and device time, kernels largest first with their
// shares; a backend that measured nothing gets one line.
TEST(TrackStatsTest, ProfileLinesReportPerFrameLargestFirst) {
  kernels::BackendProfile p;
  p.measured = true;
  p.calls = 40;
  p.host_prepare_ms = 2.0;
  p.host_submit_wait_ms = 50.0;
  p.kernels = {{"sample", 10, 10.0}, {"fhog_features", 10, 30.0}, {"peak", 5, 0.0}};
  const std::vector<std::string> lines = ProfileLines(p, "vulkan", 10);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0],
            "profile: vulkan backend, 10 frames, 40 submissions; per frame: host prepare 0.200 ms, "
            "submit+wait 5.000 ms (device 4.000 ms inside)");
  EXPECT_EQ(lines[1], "profile: fhog_features         3.000 ms/frame  75.0 %   1.00 dispatches/frame");
  EXPECT_EQ(lines[2], "profile: sample                1.000 ms/frame  25.0 %   1.00 dispatches/frame");
  EXPECT_EQ(lines[3], "profile: peak                  0.000 ms/frame   0.0 %   0.50 dispatches/frame");
  // Host phases without timestamps.
  p.kernels.clear();
  const std::vector<std::string> no_timestamps = ProfileLines(p, "vulkan", 10);
  ASSERT_EQ(no_timestamps.size(), 1u);
  EXPECT_NE(no_timestamps[0].find("the device reports no timestamps"), std::string::npos);
  const std::vector<std::string> cpu = ProfileLines(kernels::BackendProfile{}, "cpu", 10);
  ASSERT_EQ(cpu.size(), 1u);
  EXPECT_EQ(cpu[0].rfind("profile: the cpu backend measures nothing", 0), 0u) << cpu[0];
}

// --- rendering ---

TEST(AnnotateTest, ThermalFramesAreStretchedTo8Bit) {
  cv::Mat thermal(48, 64, CV_16UC1);
  for (int y = 0; y < thermal.rows; ++y) {
    for (int x = 0; x < thermal.cols; ++x) thermal.at<uint16_t>(y, x) = 4000 + 50 * x;
  }
  const cv::Mat bgr = ToDisplayBgr(thermal);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  ASSERT_EQ(bgr.size(), thermal.size());
  double lo = 0, hi = 0;
  cv::minMaxLoc(bgr.reshape(1), &lo, &hi);
  EXPECT_LE(lo, 5);
  EXPECT_GE(hi, 250);
  // Brightness grows with the counts.
  EXPECT_LT(bgr.at<cv::Vec3b>(10, 10)[0], bgr.at<cv::Vec3b>(10, 50)[0]);

  EXPECT_EQ(ToDisplayBgr(cv::Mat(8, 8, CV_8UC1, cv::Scalar(7))).type(), CV_8UC3);
  EXPECT_TRUE(ToDisplayBgr(cv::Mat()).empty());
  // A flat thermal frame does not divide by zero.
  EXPECT_EQ(ToDisplayBgr(cv::Mat(8, 8, CV_16UC1, cv::Scalar(5000))).type(), CV_8UC3);
}

TEST(AnnotateTest, DrawsBoxesInTheirColours) {
  cv::Mat image(120, 160, CV_8UC3, cv::Scalar(0, 0, 0));
  AnnotateFrame(image, cv::Rect2f(20, 40, 40, 30), FrameState::kTracking,
                cv::Rect2f(90, 40, 40, 30), "frame 1");
  const cv::Scalar green = StateColor(FrameState::kTracking);
  const cv::Vec3b tracker_px = image.at<cv::Vec3b>(55, 20);  // left edge of the tracker box
  const cv::Vec3b gt_px = image.at<cv::Vec3b>(55, 90);       // left edge of the ground truth
  EXPECT_EQ(tracker_px[1], static_cast<uchar>(green[1]));
  EXPECT_EQ(gt_px[0], static_cast<uchar>(kGroundTruthColor[0]));
  EXPECT_EQ(gt_px[2], static_cast<uchar>(kGroundTruthColor[2]));
  EXPECT_EQ(image.at<cv::Vec3b>(55, 40), cv::Vec3b(0, 0, 0));  // inside stays untouched
  EXPECT_NE(StateColor(FrameState::kLost), StateColor(FrameState::kTracking));
  EXPECT_NE(StateColor(FrameState::kUncertain), StateColor(FrameState::kTracking));
}

TEST(AnnotateTest, EvenlySpacedIndices) {
  const std::vector<int> twelve = EvenlySpaced(300, 12);
  ASSERT_EQ(twelve.size(), 12u);
  EXPECT_EQ(twelve.front(), 0);
  EXPECT_EQ(twelve.back(), 299);
  for (size_t i = 1; i < twelve.size(); ++i) EXPECT_GT(twelve[i], twelve[i - 1]);
  EXPECT_EQ(EvenlySpaced(5, 12), (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(EvenlySpaced(1, 12), (std::vector<int>{0}));
  EXPECT_TRUE(EvenlySpaced(0, 12).empty());
}

TEST(AnnotateTest, ContactSheetGrid) {
  const std::vector<cv::Mat> tiles(5, cv::Mat(48, 64, CV_8UC3, cv::Scalar(255, 255, 255)));
  const cv::Mat sheet = ContactSheet(tiles, 4, 32);
  // 4 columns x 2 rows of 32x24 tiles with 4-px gaps.
  EXPECT_EQ(sheet.cols, 4 + 4 * (32 + 4));
  EXPECT_EQ(sheet.rows, 4 + 2 * (24 + 4));
  EXPECT_EQ(sheet.at<cv::Vec3b>(4 + 12, 4 + 16), cv::Vec3b(255, 255, 255));  // first tile
  EXPECT_EQ(sheet.at<cv::Vec3b>(sheet.rows - 10, sheet.cols - 10),
            cv::Vec3b(40, 40, 40));  // the empty slot
  EXPECT_TRUE(ContactSheet({}, 4, 32).empty());
}

}  // namespace
}  // namespace wingman::tools
