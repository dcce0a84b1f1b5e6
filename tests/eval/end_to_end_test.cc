// wingman-eval end to end: a tiny generated sequence on disk, the evaluation library and the
// binary run over it, results.csv and the other reports checked.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "bench/eval/report.h"
#include "bench/eval/runner.h"
#include "service/sequence/sequence.h"
#include "tests/eval/test_sequence.h"

namespace wingman::eval {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 40;

std::vector<std::string> ReadLines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Runs the wingman-eval binary with `args`, output to `log`; returns its exit status.
int RunBinary(const std::string& args, const fs::path& log) {
  const std::string command =
      std::string("'") + WINGMAN_EVAL_BINARY + "' " + args + " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class EndToEndTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::MakeTempDir();
    ASSERT_FALSE(root_.empty());
    data_ = root_ / "data";
    // Frame 0 has no ground truth (init happens on frame 1), frame 20 neither.
    ASSERT_TRUE(testing::WriteTestSequence((data_ / "square").string(), kFrames, {0, 20}).ok());
    ASSERT_TRUE(testing::WriteTestSequence((data_ / "square_b").string(), 12).ok());
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path root_;
  fs::path data_;
};

TEST_F(EndToEndTest, RunSequenceInitializesOnFirstPresentFrame) {
  absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq =
      sequence::DiskSequence::Open((data_ / "square").string());
  ASSERT_TRUE(seq.ok()) << seq.status();
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> kcf = CreateTrackerAdapter("kcf");
  ASSERT_TRUE(kcf.ok());
  absl::StatusOr<SequenceRun> run = RunSequence(**kcf, **seq);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->init_frame, 1);
  EXPECT_EQ(run->updates, kFrames - 2);
  EXPECT_GT(run->fps, 0.0);
  ASSERT_EQ(run->boxes.size(), static_cast<size_t>(kFrames));
  EXPECT_FALSE(run->boxes[0].has_value());  // before init
  ASSERT_TRUE(run->boxes[1].has_value());
  EXPECT_EQ(*run->boxes[1], testing::TargetBox(1));  // the init box, as in OTB
  EXPECT_EQ(run->score.frames, kFrames);
  EXPECT_EQ(run->score.present_frames, kFrames - 2);
  EXPECT_GT(run->score.success_auc, 0.6);  // an easy sequence
  EXPECT_GT(run->score.precision20, 0.9);
}

TEST_F(EndToEndTest, LibraryWritesOneCsvRowPerTrackerAndSequence) {
  EvalOptions options;
  options.data_dir = data_.string();
  options.trackers = {"mosse", "kcf"};
  options.out_dir = (root_ / "out").string();
  std::ostringstream progress;
  const absl::Status status = RunEvaluation(options, progress);
  ASSERT_TRUE(status.ok()) << status << "\n" << progress.str();

  // One progress line per run naming tracker, sequence, frames, AUC and fps.
  EXPECT_NE(progress.str().find("mosse"), std::string::npos) << progress.str();
  EXPECT_NE(progress.str().find("square_b"), std::string::npos) << progress.str();
  EXPECT_NE(progress.str().find("fps"), std::string::npos) << progress.str();

  const std::vector<std::string> lines = ReadLines(root_ / "out" / "results.csv");
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0], kResultsCsvHeader);
  // Sequences in sorted order, trackers in the order given.
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"mosse", "square"}, {"kcf", "square"}, {"mosse", "square_b"}, {"kcf", "square_b"}};
  for (size_t i = 0; i < expected.size(); ++i) {
    const std::vector<std::string> f = absl::StrSplit(lines[i + 1], ',');
    ASSERT_EQ(f.size(), 10u) << lines[i + 1];
    EXPECT_EQ(f[0], expected[i].first);
    EXPECT_EQ(f[1], expected[i].second);
    const bool long_seq = expected[i].second == "square";
    EXPECT_EQ(f[2], long_seq ? "40" : "12");
    EXPECT_EQ(f[3], long_seq ? "38" : "12");
    EXPECT_GT(std::stod(f[4]), 0.6) << lines[i + 1];  // success AUC
    EXPECT_LE(std::stod(f[4]), 1.0) << lines[i + 1];
    EXPECT_GT(std::stod(f[5]), 0.9) << lines[i + 1];  // precision at 20 px
    EXPECT_GT(std::stod(f[6]), 0.0) << lines[i + 1];  // fps
    EXPECT_GE(std::stod(f[9]), 0.0) << lines[i + 1];  // lt_f
    EXPECT_LE(std::stod(f[9]), 1.0) << lines[i + 1];
  }

  // OTB result files: one line per frame, NaN before init, the 1-based init box on frame 1.
  const std::vector<std::string> otb = ReadLines(root_ / "out" / "results" / "kcf" / "square.txt");
  ASSERT_EQ(otb.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(otb[0], "NaN,NaN,NaN,NaN");
  EXPECT_EQ(otb[1], sequence::FormatGroundTruthLine(testing::TargetBox(1)));
  EXPECT_TRUE(fs::exists(root_ / "out" / "results" / "mosse" / "square_b.txt"));
  EXPECT_TRUE(fs::exists(root_ / "out" / "summary.md"));
  EXPECT_TRUE(fs::exists(root_ / "out" / "success_plot.png"));
  EXPECT_TRUE(fs::exists(root_ / "out" / "precision_plot.png"));
}

TEST(StartOffsetTest, AlternatesAroundTheGroundTruthByThousandths) {
  EXPECT_EQ(StartOffsetPx(0), 0.0);
  EXPECT_DOUBLE_EQ(StartOffsetPx(1), 0.001);
  EXPECT_DOUBLE_EQ(StartOffsetPx(2), -0.001);
  EXPECT_DOUBLE_EQ(StartOffsetPx(3), 0.002);
  EXPECT_DOUBLE_EQ(StartOffsetPx(4), -0.002);
  EXPECT_DOUBLE_EQ(StartOffsetPx(5), 0.003);
}

TEST_F(EndToEndTest, RunSequenceStartsFromTheMovedBox) {
  absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq =
      sequence::DiskSequence::Open((data_ / "square").string());
  ASSERT_TRUE(seq.ok()) << seq.status();
  absl::StatusOr<std::unique_ptr<TrackerAdapter>> kcf = CreateTrackerAdapter("kcf");
  ASSERT_TRUE(kcf.ok());
  absl::StatusOr<SequenceRun> run = RunSequence(**kcf, **seq, 0.25);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_DOUBLE_EQ(run->start_offset_px, 0.25);
  ASSERT_TRUE(run->boxes[1].has_value());
  const cv::Rect2f truth = testing::TargetBox(1);
  EXPECT_FLOAT_EQ(run->boxes[1]->x, truth.x + 0.25f);
  EXPECT_FLOAT_EQ(run->boxes[1]->y, truth.y + 0.25f);
  EXPECT_FLOAT_EQ(run->boxes[1]->width, truth.width);
  EXPECT_GT(run->score.success_auc, 0.6);
}

// With starts > 1 every tracker runs from each start: results.csv keeps the standard runs (start
// 0), starts.csv has every run, and the summary ends with the spread over the starts.
TEST_F(EndToEndTest, SeveralStartsWriteTheirSpread) {
  EvalOptions options;
  options.data_dir = data_.string();
  options.sequences = {"square_b"};
  options.trackers = {"mosse", "kcf"};
  options.starts = 3;
  options.out_dir = (root_ / "out").string();
  std::ostringstream progress;
  const absl::Status status = RunEvaluation(options, progress);
  ASSERT_TRUE(status.ok()) << status << "\n" << progress.str();
  EXPECT_NE(progress.str().find("[6/6]"), std::string::npos) << progress.str();
  EXPECT_NE(progress.str().find("-0.001 px"), std::string::npos) << progress.str();

  EXPECT_EQ(ReadLines(root_ / "out" / "results.csv").size(), 3u);  // header + 2 runs
  const std::vector<std::string> lines = ReadLines(root_ / "out" / "starts.csv");
  ASSERT_EQ(lines.size(), 7u);
  EXPECT_EQ(lines[0], kStartsCsvHeader);
  const std::vector<std::string> offsets = {"0.000", "0.001", "-0.001"};
  for (size_t i = 0; i < 6; ++i) {
    const std::vector<std::string> f = absl::StrSplit(lines[i + 1], ',');
    ASSERT_EQ(f.size(), 7u) << lines[i + 1];
    EXPECT_EQ(f[0], i < 3 ? "mosse" : "kcf");
    EXPECT_EQ(f[1], "square_b");
    EXPECT_EQ(f[2], std::to_string(i % 3));
    EXPECT_EQ(f[3], offsets[i % 3]);
    EXPECT_GT(std::stod(f[4]), 0.6) << lines[i + 1];
  }
  std::ifstream in(root_ / "out" / "summary.md");
  const std::string summary((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(summary.find("## Starting boxes"), std::string::npos);
  EXPECT_NE(summary.find("mean over starts"), std::string::npos);
  EXPECT_NE(summary.find("| square_b |"), std::string::npos);

  options.starts = 0;
  EXPECT_EQ(RunEvaluation(options, progress).code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(EndToEndTest, ResolveSequencesChecksNamesAndDataDir) {
  EvalOptions options;
  options.data_dir = data_.string();
  options.trackers = {"kcf"};
  options.out_dir = (root_ / "out").string();
  options.sequences = {"square_b", "square", "square_b"};
  absl::StatusOr<std::vector<std::string>> names = ResolveSequences(options);
  ASSERT_TRUE(names.ok()) << names.status();
  EXPECT_EQ(*names, (std::vector<std::string>{"square_b", "square"}));

  options.sequences = {"circle"};
  EXPECT_EQ(ResolveSequences(options).status().code(), absl::StatusCode::kNotFound);
  options.sequences = {};
  options.trackers = {"kcf", "nope"};
  EXPECT_EQ(ResolveSequences(options).status().code(), absl::StatusCode::kInvalidArgument);
  options.trackers = {"kcf"};
  options.data_dir = (root_ / "missing").string();
  EXPECT_EQ(ResolveSequences(options).status().code(), absl::StatusCode::kNotFound);
}

TEST_F(EndToEndTest, BinaryRunsAndWritesResults) {
  const fs::path out = root_ / "bin_out";
  const fs::path log = root_ / "log.txt";
  const int code = RunBinary("--data '" + data_.string() + "' --seq square_b --trackers mosse " +
                                 "--out '" + out.string() + "'",
                             log);
  const std::vector<std::string> output = ReadLines(log);
  ASSERT_EQ(code, 0) << (output.empty() ? "" : output.back());
  const std::vector<std::string> lines = ReadLines(out / "results.csv");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], kResultsCsvHeader);
  EXPECT_EQ(lines[1].rfind("mosse,square_b,12,12,", 0), 0u) << lines[1];
}

TEST_F(EndToEndTest, BinaryExitsWithTwoOnUsageErrors) {
  const std::string data = "--data '" + data_.string() + "'";
  const std::string out = "--out '" + (root_ / "o").string() + "'";
  const fs::path log = root_ / "log.txt";
  EXPECT_EQ(RunBinary(data + " --trackers kcf,goturn " + out, log), 2);
  EXPECT_NE(ReadLines(log).at(0).find("goturn"), std::string::npos);
  EXPECT_EQ(RunBinary("--data '" + (root_ / "missing").string() + "' --trackers kcf " + out, log),
            2);
  EXPECT_EQ(RunBinary(data + " --seq circle --trackers kcf " + out, log), 2);
  EXPECT_NE(ReadLines(log).at(0).find("circle"), std::string::npos);
  EXPECT_EQ(RunBinary(data + " --trackers kcf", log), 2);  // no --out
  EXPECT_EQ(RunBinary("--help", log), 0);
  EXPECT_FALSE(fs::exists(root_ / "o")) << "nothing should run on a usage error";
}

}  // namespace
}  // namespace wingman::eval
