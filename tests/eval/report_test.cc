#include "bench/eval/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "tests/eval/test_sequence.h"

namespace wingman::eval {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A run whose score is made by ScoreSequence from `results` against a constant box.
SequenceRun MakeRun(const std::string& tracker, const std::string& sequence,
                    const std::vector<OptionalBox>& results, double fps) {
  const std::vector<OptionalBox> gt(results.size(), cv::Rect2f(10, 10, 20, 20));
  SequenceRun run;
  run.tracker = tracker;
  run.sequence = sequence;
  run.boxes = results;
  run.score = ScoreSequence(results, gt).value();
  run.fps = fps;
  return run;
}

TEST(ResultsCsvTest, HeaderIsExactlyTheSpecifiedColumns) {
  // The original columns first and in order, the long-term ones appended.
  EXPECT_EQ(std::string(kResultsCsvHeader),
            "tracker,sequence,frames,present_frames,success_auc,precision20,fps,lt_precision,"
            "lt_recall,lt_f");
  EXPECT_EQ(FormatResultsCsv({}),
            "tracker,sequence,frames,present_frames,success_auc,precision20,fps,lt_precision,"
            "lt_recall,lt_f\n");
}

SequenceRun StartRun(const std::string& tracker, const std::string& sequence, int start,
                     double auc) {
  SequenceRun run;
  run.tracker = tracker;
  run.sequence = sequence;
  run.start = start;
  run.start_offset_px = StartOffsetPx(start);
  run.score.success_auc = auc;
  run.score.precision20 = 0.5;
  run.long_term.f = 0.25;
  return run;
}

TEST(StartsReportTest, CsvRowsAndTheSpreadOverStarts) {
  const std::vector<SequenceRun> runs = {StartRun("a", "s1", 0, 0.6), StartRun("a", "s1", 1, 0.2),
                                         StartRun("a", "s2", 0, 0.8), StartRun("a", "s2", 1, 0.4)};
  EXPECT_EQ(FormatStartsCsv(runs),
            "tracker,sequence,start,offset_px,success_auc,precision20,lt_f\n"
            "a,s1,0,0.000,0.6000,0.5000,0.2500\n"
            "a,s1,1,0.001,0.2000,0.5000,0.2500\n"
            "a,s2,0,0.000,0.8000,0.5000,0.2500\n"
            "a,s2,1,0.001,0.4000,0.5000,0.2500\n");
  // Start 0: mean 0.7 over the sequences, start 1: 0.3; their mean 0.5, range 0.3-0.7. A tracker
  // without runs (b) gets n/a, not a crash; per sequence the mean over starts and its range.
  const std::string md = FormatStartsMarkdown({"a", "b"}, {"s1", "s2"}, runs, 2);
  EXPECT_NE(md.find("| a | 0.700 | 0.300 | **0.500** | 0.300-0.700 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| b | n/a | n/a | **n/a** | n/a |"), std::string::npos) << md;
  EXPECT_NE(md.find("| s1 | 0.400 (0.200-0.600) | n/a (n/a) |"), std::string::npos) << md;
  EXPECT_NE(md.find("+0.001"), std::string::npos) << md;
}

TEST(ResultsCsvTest, OneRowPerRunWithFixedDecimals) {
  SequenceRun run;
  run.tracker = "kcf";
  run.sequence = "otb_couple";
  run.score.frames = 140;
  run.score.present_frames = 139;
  run.score.success_auc = 0.51234;
  run.score.precision20 = 0.8;
  run.fps = 123.456;
  run.long_term.precision = 0.25;
  run.long_term.recall = 0.5;
  run.long_term.f = 1.0 / 3.0;
  SequenceRun second = run;
  second.tracker = "mosse";
  EXPECT_EQ(FormatResultsCsv({run, second}),
            "tracker,sequence,frames,present_frames,success_auc,precision20,fps,lt_precision,"
            "lt_recall,lt_f\n"
            "kcf,otb_couple,140,139,0.5123,0.8000,123.5,0.2500,0.5000,0.3333\n"
            "mosse,otb_couple,140,139,0.5123,0.8000,123.5,0.2500,0.5000,0.3333\n");
}

TEST(OtbResultFileTest, OneBasedBoxesAndNaNForLostFrames) {
  const std::string dir = testing::MakeTempDir();
  ASSERT_FALSE(dir.empty());
  const std::string path = dir + "/seq.txt";
  const std::vector<OptionalBox> boxes = {cv::Rect2f(0, 0, 10, 20), std::nullopt,
                                          cv::Rect2f(4.5f, 2.25f, 8, 8)};
  ASSERT_TRUE(WriteOtbResultFile(path, boxes).ok());
  EXPECT_EQ(ReadFile(path), "1,1,10,20\nNaN,NaN,NaN,NaN\n5.5,3.25,8,8\n");
  fs::remove_all(dir);
}

TEST(SummarizeTest, MeansOverSequencesAndMedianFps) {
  const cv::Rect2f hit(10, 10, 20, 20);
  const std::vector<SequenceRun> runs = {
      MakeRun("a", "s1", {hit, hit}, 10.0),                     // AUC 20/21, P 1
      MakeRun("a", "s2", {hit, std::nullopt}, 30.0),            // AUC 10/21, P 0.5
      MakeRun("a", "s3", {std::nullopt, std::nullopt}, 100.0),  // AUC 0, P 0
      MakeRun("b", "s1", {hit, hit}, 5.0),
  };
  const std::vector<std::string> trackers = {"a", "b", "c"};
  const std::vector<TrackerSummary> s = Summarize(trackers, runs);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].tracker, "a");
  EXPECT_EQ(s[0].sequences, 3);
  EXPECT_DOUBLE_EQ(s[0].mean_success_auc, 30.0 / 21.0 / 3.0);
  EXPECT_DOUBLE_EQ(s[0].mean_precision20, 0.5);
  EXPECT_DOUBLE_EQ(s[0].median_fps, 30.0);
  ASSERT_EQ(s[0].success_curve.size(), 21u);
  EXPECT_DOUBLE_EQ(s[0].success_curve[0], 0.5);
  EXPECT_DOUBLE_EQ(Auc(s[0].success_curve), s[0].mean_success_auc);
  EXPECT_EQ(s[1].sequences, 1);
  EXPECT_EQ(s[2].sequences, 0);  // no runs: NaN means, no curves
  EXPECT_TRUE(std::isnan(s[2].mean_success_auc));
  EXPECT_TRUE(s[2].success_curve.empty());
}

TEST(SummaryMarkdownTest, TablesNameTrackersSequencesAndFailedRuns) {
  const cv::Rect2f hit(10, 10, 20, 20);
  const std::vector<SequenceRun> runs = {MakeRun("kcf", "s1", {hit, hit}, 10.0),
                                         MakeRun("mosse", "s1", {hit, std::nullopt}, 20.0),
                                         MakeRun("kcf", "s2", {hit, hit}, 30.0)};
  const std::vector<std::string> trackers = {"kcf", "mosse"};
  const std::vector<std::string> sequences = {"s1", "s2"};
  const std::string md = FormatSummaryMarkdown(trackers, sequences, runs);
  EXPECT_NE(md.find("| tracker | sequences | mean AUC | mean P@20 | median fps |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| kcf | 2 | 0.952 | 1.000 | 20.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| sequence | frames | present | kcf | mosse |"), std::string::npos) << md;
  EXPECT_NE(md.find("| s1 | 2 | 2 | **0.952** | 0.476 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| s2 | 2 | 2 | 0.952 | failed |"), std::string::npos) << md;
}

TEST(PlotTest, PlotsAreColorImagesThatShowTheCurves) {
  const cv::Rect2f hit(10, 10, 20, 20);
  const std::vector<SequenceRun> runs = {MakeRun("kcf", "s1", {hit, hit}, 10.0)};
  const std::vector<std::string> trackers = {"kcf"};
  const std::vector<TrackerSummary> summaries = Summarize(trackers, runs);
  for (auto draw : {&DrawSuccessPlot, &DrawPrecisionPlot}) {
    const cv::Mat empty = draw({});
    const cv::Mat plot = draw(summaries);
    ASSERT_EQ(plot.type(), CV_8UC3);
    EXPECT_EQ(plot.size(), empty.size());
    cv::Mat diff;
    cv::absdiff(plot, empty, diff);
    EXPECT_GT(cv::countNonZero(diff.reshape(1)), 500) << "the curve and legend should be drawn";
  }
}

TEST(WriteReportsTest, WritesEveryReportFile) {
  const std::string dir = testing::MakeTempDir();
  ASSERT_FALSE(dir.empty());
  const cv::Rect2f hit(10, 10, 20, 20);
  const std::vector<SequenceRun> runs = {MakeRun("kcf", "s1", {hit, std::nullopt}, 10.0)};
  const std::vector<std::string> trackers = {"kcf"};
  const std::vector<std::string> sequences = {"s1"};
  const std::string out = dir + "/out/nested";
  ASSERT_TRUE(WriteReports(out, trackers, sequences, runs).ok());
  EXPECT_EQ(ReadFile(out + "/results.csv"), FormatResultsCsv(runs));
  EXPECT_EQ(ReadFile(out + "/summary.md"), FormatSummaryMarkdown(trackers, sequences, runs));
  EXPECT_EQ(ReadFile(out + "/results/kcf/s1.txt"), "11,11,20,20\nNaN,NaN,NaN,NaN\n");
  for (const char* png : {"/success_plot.png", "/precision_plot.png"}) {
    const cv::Mat image = cv::imread(out + png);
    EXPECT_FALSE(image.empty()) << png;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wingman::eval
