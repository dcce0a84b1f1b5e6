// Runs wingman-train and wingman-track --detector as subprocesses: a detector trained from an
// OTB-layout sequence on disk (or a folder of images with a box file) starts wingman-track by
// itself on another sequence where the target appears after a few frames; exit codes of bad
// usage and broken files. WINGMAN_TRAIN_BINARY and WINGMAN_TRACK_BINARY are the binaries' paths
// (tests/tools/CMakeLists.txt).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "service/sequence/metrics.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/detector.h"

namespace {

namespace fs = std::filesystem;
using wingman::sequence::GroundTruthBox;
using wingman::sequence::SequenceSource;
using wingman::sequence::SyntheticOptions;
using wingman::sequence::SyntheticSequence;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

RunResult Run(const std::string& binary, const std::string& args) {
  RunResult r;
  const std::string command = binary + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

RunResult Train(const std::string& args) { return Run(WINGMAN_TRAIN_BINARY, args); }
RunResult Track(const std::string& args) { return Run(WINGMAN_TRACK_BINARY, args); }

// The key=value fields of the last "summary: " line.
std::map<std::string, double> Summary(const std::string& output) {
  std::map<std::string, double> fields;
  std::string summary;
  for (absl::string_view line : absl::StrSplit(output, '\n')) {
    if (absl::StartsWith(line, "summary: ")) summary = std::string(line.substr(9));
  }
  for (absl::string_view field : absl::StrSplit(summary, ' ', absl::SkipEmpty())) {
    const std::vector<std::string> kv = absl::StrSplit(field, absl::MaxSplits('=', 1));
    double v = 0.0;
    if (kv.size() == 2 && absl::SimpleAtod(kv[1], &v)) fields[kv[0]] = v;
  }
  return fields;
}

// Mean IoU of a run's boxes (OTB layout, NaN for no box: IoU 0) with the ground truth over the
// `count` frames from `from` that have ground truth.
double MeanIou(const std::string& boxes_path, const std::string& truth_path, int from, int count) {
  auto boxes = wingman::sequence::ReadGroundTruthFile(boxes_path);
  auto truth = wingman::sequence::ReadGroundTruthFile(truth_path);
  EXPECT_TRUE(boxes.ok() && truth.ok()) << boxes_path << ", " << truth_path;
  if (!boxes.ok() || !truth.ok()) return 0.0;
  double sum = 0.0;
  int scored = 0;
  for (int i = from; i < static_cast<int>(std::min(boxes->size(), truth->size())) && scored < count;
       ++i) {
    if (!(*truth)[i]) continue;
    sum += (*boxes)[i] ? wingman::eval::IoU(*(*boxes)[i], *(*truth)[i]) : 0.0;
    ++scored;
  }
  EXPECT_EQ(scored, count) << boxes_path;
  return scored > 0 ? sum / scored : 0.0;
}

// The generator's scene at 320x240 without the pole, the exit or the look-alike drone.
SyntheticOptions SmallScene(int num_frames) {
  SyntheticOptions options;
  options.num_frames = num_frames;
  options.frame_size = {320, 240};
  options.target_size = {36.f, 24.f};
  options.occlusion = false;
  options.exit_and_reentry = false;
  options.distractors = false;
  return options;
}

// Frames [0, appear) from the scene without the target (ground truth absent), the rest with it.
class AppearingTarget : public SequenceSource {
 public:
  AppearingTarget(std::unique_ptr<SyntheticSequence> with,
                  std::unique_ptr<SyntheticSequence> without, int appear)
      : with_(std::move(with)), without_(std::move(without)), appear_(appear) {}
  const std::string& name() const override { return with_->name(); }
  int size() const override { return with_->size(); }
  absl::StatusOr<cv::Mat> Frame(int i) const override {
    return (i < appear_ ? without_ : with_)->Frame(i);
  }
  GroundTruthBox GroundTruth(int i) const override {
    return i < appear_ ? GroundTruthBox{} : with_->GroundTruth(i);
  }

 private:
  std::unique_ptr<SyntheticSequence> with_, without_;
  int appear_;
};

class TrainBinaryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(
        (fs::path(testing::TempDir()) / ("wingman_train_" + std::to_string(getpid()))).string());
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    auto train = SyntheticSequence::Create(SmallScene(45));
    ASSERT_TRUE(train.ok()) << train.status();
    ASSERT_TRUE(wingman::sequence::WriteSequence(**train, *dir_ + "/train").ok());
    SyntheticOptions options = SmallScene(150);
    options.seed = 1;
    auto with = SyntheticSequence::Create(options);
    options.draw_target = false;
    auto without = SyntheticSequence::Create(options);
    ASSERT_TRUE(with.ok() && without.ok());
    const AppearingTarget appearing(*std::move(with), *std::move(without), kAppear);
    ASSERT_TRUE(wingman::sequence::WriteSequence(appearing, *dir_ + "/track").ok());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }

  static constexpr int kAppear = 12;
  static std::string* dir_;
};

std::string* TrainBinaryTest::dir_ = nullptr;

TEST_F(TrainBinaryTest, TrainsFromASequenceThenTrackStartsByItself) {
  const std::string model = *dir_ + "/model.pb";
  const RunResult t = Train("--out " + model + " --every 3 " + *dir_ + "/train");
  ASSERT_EQ(t.exit_code, 0) << t.output;
  EXPECT_TRUE(absl::StrContains(t.output, "self-check")) << t.output;
  std::map<std::string, double> s = Summary(t.output);
  EXPECT_EQ(s["sources"], 1);
  EXPECT_EQ(s["annotated"], 45);
  EXPECT_EQ(s["frames_used"], 15);
  EXPECT_GE(s["samples"], 12);
  EXPECT_GT(s["mean_psr"], 10.0) << t.output;
  EXPECT_EQ(s["search_hits"], s["search_frames"]) << t.output;
  EXPECT_GT(s["bytes"], 10000);
  absl::StatusOr<wingman::DetectorModel> read = wingman::ReadDetectorModel(model);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->stats.samples, s["samples"]);

  // The target of the tracking sequence appears on frame kAppear: the tracker searches until
  // then and starts within detector_interval + 1 frames.
  const std::string out = *dir_ + "/out";
  const RunResult r =
      Track("--seq " + *dir_ + "/track --detector " + model + " --no-video --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  s = Summary(r.output);
  EXPECT_GE(s["detected_frame"], kAppear) << r.output;
  EXPECT_LE(s["detected_frame"], kAppear + 6) << r.output;
  EXPECT_EQ(s["searching"], s["detected_frame"]) << r.output;
  // Started by the detector, the tracker follows the target about as well as started from the
  // ground truth on the target's first frame: over the 40 frames after the detection, the mean
  // IoU is within 0.1 of the other run's on the same frames. (Not the whole runs' AUCs: a later
  // loss and re-detection happens in one run or the other by rounding, as tracking bifurcates.)
  const RunResult g = Track("--seq " + *dir_ + "/track --no-video --quiet --out " + out + "_gt");
  ASSERT_EQ(g.exit_code, 0) << g.output;
  const int from = static_cast<int>(s["detected_frame"]);
  const double detected = MeanIou(out + "/boxes.txt", *dir_ + "/track/groundtruth.txt", from, 40);
  const double started = MeanIou(out + "_gt/boxes.txt", *dir_ + "/track/groundtruth.txt", from, 40);
  EXPECT_GT(detected, 0.7) << r.output;
  EXPECT_GT(detected, started - 0.1) << r.output << g.output;
  EXPECT_TRUE(absl::StrContains(r.output, "searching")) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, "  detected\n")) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, "detected on frame")) << r.output;
  auto boxes = wingman::sequence::ReadGroundTruthFile(out + "/boxes.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  EXPECT_FALSE((*boxes)[0].has_value());  // searching: no box
}

TEST_F(TrainBinaryTest, TrainsFromAnImageFolderWithABoxFile) {
  const std::string images = *dir_ + "/images";
  fs::create_directories(images);
  for (const auto& entry : fs::directory_iterator(*dir_ + "/train/img")) {
    fs::copy_file(entry.path(), fs::path(images) / entry.path().filename(),
                  fs::copy_options::overwrite_existing);
  }
  const std::string boxes = *dir_ + "/boxes.txt";
  fs::copy_file(*dir_ + "/train/groundtruth.txt", boxes, fs::copy_options::overwrite_existing);
  const RunResult t = Train("--out " + *dir_ + "/images.pb --every 5 --quiet --images " + images +
                            " --boxes " + boxes);
  ASSERT_EQ(t.exit_code, 0) << t.output;
  EXPECT_TRUE(absl::StartsWith(t.output, "summary: ")) << t.output;  // --quiet
  EXPECT_EQ(Summary(t.output)["frames_used"], 9);

  // A box file with a line too few is a data error.
  std::ifstream in(boxes);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text = text.substr(0, text.rfind('\n', text.size() - 2) + 1);
  std::ofstream(*dir_ + "/short.txt") << text;
  const RunResult bad =
      Train("--out " + *dir_ + "/x.pb --images " + images + " --boxes " + *dir_ + "/short.txt");
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_TRUE(absl::StrContains(bad.output, "short.txt")) << bad.output;
}

TEST_F(TrainBinaryTest, BadUsageExitsTwo) {
  const std::vector<std::string> bad = {
      "",
      "--help-me",
      *dir_ + "/train",            // no --out
      "--out " + *dir_ + "/m.pb",  // no data
      "--out " + *dir_ + "/m.pb --every 0 " + *dir_ + "/train",
      "--out " + *dir_ + "/m.pb --images " + *dir_ + "/train/img",  // no --boxes
      "--out " + *dir_ + "/m.pb " + *dir_ + "/no_such_sequence",
      "--out " + *dir_ + "/m.pb --images " + *dir_ + "/nowhere --boxes " + *dir_ + "/b.txt",
  };
  for (const std::string& args : bad) {
    const RunResult r = Train(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_TRUE(absl::StrContains(r.output, "wingman-train: ")) << args << ": " << r.output;
  }
  const RunResult help = Train("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_TRUE(absl::StrContains(help.output, "--template-cells")) << help.output;
}

TEST_F(TrainBinaryTest, UnwritableModelExitsOne) {
  const std::string file = *dir_ + "/a_file";
  std::ofstream(file) << "x";
  const RunResult r = Train("--out " + file + "/m.pb --self-check 0 " + *dir_ + "/train");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, file + "/m.pb")) << r.output;
}

// wingman-track: a missing --detector file is bad usage (2), a broken one a runtime error (1),
// both naming the file; bad long-term and detector flag values are bad usage.
TEST_F(TrainBinaryTest, TrackRejectsBadDetectorFilesAndFlags) {
  const std::string out = *dir_ + "/bad_out";
  const std::string missing = *dir_ + "/missing.pb";
  RunResult r = Track("--frames 3 --quiet --no-video --out " + out + " --detector " + missing);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, missing)) << r.output;
  const std::string junk = *dir_ + "/junk.pb";
  std::ofstream(junk) << "not a model";
  r = Track("--frames 3 --quiet --no-video --out " + out + " --detector " + junk);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, junk)) << r.output;
  for (const char* flag :
       {"--long-term maybe", "--block-search-interval 0", "--kalman-measurement-noise -1",
        "--detector-stride 2", "--detector-psr x", "--template-memory-size 99"}) {
    r = Track(std::string(flag) + " --frames 3 --quiet --no-video --out " + out);
    EXPECT_EQ(r.exit_code, 2) << flag << ": " << r.output;
    EXPECT_TRUE(absl::StrContains(r.output, "wingman-track: ")) << flag << ": " << r.output;
  }
}

}  // namespace
