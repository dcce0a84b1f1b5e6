// Runs the wingman-track binary as a subprocess: exit codes, the files it writes and its summary
// line. WINGMAN_TRACK_BINARY is the binary's path, set by tests/tools/CMakeLists.txt.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"

namespace {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

// Runs wingman-track with `args` (already shell-safe) and captures its output.
RunResult RunTrack(const std::string& args) {
  RunResult r;
  const std::string command = std::string(WINGMAN_TRACK_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A fresh, empty directory for one test.
std::string TempDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) /
                       ("wingman_track_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

// The key=value fields of the last line starting with "summary: "; empty when there is none.
std::map<std::string, std::string> SummaryFields(const std::string& output) {
  std::map<std::string, std::string> fields;
  std::string summary;
  for (absl::string_view line : absl::StrSplit(output, '\n')) {
    if (absl::StartsWith(line, "summary: ")) summary = std::string(line.substr(9));
  }
  for (absl::string_view field : absl::StrSplit(summary, ' ', absl::SkipEmpty())) {
    const std::vector<std::string> kv = absl::StrSplit(field, absl::MaxSplits('=', 1));
    if (kv.size() == 2) fields[kv[0]] = kv[1];
  }
  return fields;
}

double Number(const std::map<std::string, std::string>& fields, const std::string& key) {
  double v = -1.0;
  const auto it = fields.find(key);
  if (it == fields.end() || !absl::SimpleAtod(it->second, &v)) {
    ADD_FAILURE() << "summary has no number '" << key << "'";
    return -1.0;
  }
  return v;
}

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  return lines;
}

// The last line of the output (without its newline).
std::string LastLine(const std::string& output) {
  std::string text = output;
  while (!text.empty() && text.back() == '\n') text.pop_back();
  const size_t nl = text.rfind('\n');
  return nl == std::string::npos ? text : text.substr(nl + 1);
}

// The first 60 thermal frames come before the occlusion: a working tracker follows the target.
TEST(TrackBinaryTest, ThermalSixtyFrames) {
  const std::string out = TempDir("thermal");
  const RunResult r = RunTrack("--synthetic thermal --frames 60 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;

  EXPECT_TRUE(absl::StartsWith(LastLine(r.output), "summary: ")) << LastLine(r.output);
  const std::map<std::string, std::string> s = SummaryFields(r.output);
  EXPECT_EQ(Number(s, "frames"), 60);
  EXPECT_EQ(Number(s, "present"), 60);
  EXPECT_GT(Number(s, "auc"), 0.3) << r.output;
  EXPECT_GT(Number(s, "precision20"), 0.5) << r.output;
  EXPECT_GT(Number(s, "fps"), 0.0);
  EXPECT_EQ(Number(s, "tracking") + Number(s, "uncertain") + Number(s, "lost"), 59);

  // One line per frame (frame 0 is the init frame) before the summary.
  EXPECT_TRUE(absl::StrContains(r.output, "    0 init ")) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, "\n   59 ")) << r.output;

  EXPECT_EQ(CountLines(out + "/boxes.txt"), 60);
  ASSERT_TRUE(fs::exists(out + "/strip.png"));
  const cv::Mat strip = cv::imread(out + "/strip.png");
  EXPECT_FALSE(strip.empty());
  EXPECT_EQ(strip.type(), CV_8UC3);
  ASSERT_TRUE(fs::exists(out + "/track.avi"));
  EXPECT_GT(fs::file_size(out + "/track.avi"), 10000u);
  cv::VideoCapture video(out + "/track.avi");
  if (video.isOpened()) {  // reading back needs a decoder; the writer only needs MJPG
    EXPECT_EQ(static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT)), 60);
    cv::Mat frame;
    ASSERT_TRUE(video.read(frame));
    EXPECT_EQ(frame.size(), cv::Size(640, 480));
  }
}

TEST(TrackBinaryTest, QuietPrintsOnlyTheSummaryAndNoVideoSkipsTheVideo) {
  const std::string out = TempDir("quiet");
  const RunResult r = RunTrack("--frames 5 --quiet --no-video --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(absl::StrContains(r.output, "frame status")) << r.output;  // the header
  EXPECT_FALSE(absl::StrContains(r.output, "    0 init ")) << r.output;   // a frame line
  EXPECT_EQ(Number(SummaryFields(r.output), "frames"), 5);
  EXPECT_FALSE(fs::exists(out + "/track.avi"));
  EXPECT_TRUE(fs::exists(out + "/strip.png"));
  EXPECT_EQ(CountLines(out + "/boxes.txt"), 5);
}

// --profile: on the CPU backend one line says it measures nothing; on Vulkan (lavapipe in CI)
// the host phases and the shaders' device time per frame come before the summary, which stays
// the last line, and the boxes are those of a run without it.
TEST(TrackBinaryTest, ProfileReportsTheBackendsTime) {
  const std::string out = TempDir("profile");
  const RunResult cpu = RunTrack("--frames 8 --quiet --no-video --backend cpu --profile --out " + out);
  ASSERT_EQ(cpu.exit_code, 0) << cpu.output;
  EXPECT_TRUE(absl::StrContains(cpu.output, "profile: the cpu backend measures nothing"))
      << cpu.output;
  const RunResult vk =
      RunTrack("--frames 8 --quiet --no-video --backend vulkan --profile --out " + out);
  if (vk.exit_code != 0 && absl::StrContains(vk.output, "UNAVAILABLE")) {
    GTEST_SKIP() << "no Vulkan device: " << vk.output;
  }
  ASSERT_EQ(vk.exit_code, 0) << vk.output;
  std::ifstream profiled_boxes(out + "/boxes.txt");
  const std::string with_profile((std::istreambuf_iterator<char>(profiled_boxes)),
                                 std::istreambuf_iterator<char>());
  EXPECT_TRUE(absl::StrContains(vk.output, "profile: vulkan backend, 8 frames")) << vk.output;
  EXPECT_TRUE(absl::StrContains(vk.output, "profile: fhog_features ")) << vk.output;
  const std::vector<std::string> lines = absl::StrSplit(vk.output, '\n', absl::SkipEmpty());
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back().rfind("summary: ", 0), 0u) << vk.output;
  const RunResult plain = RunTrack("--frames 8 --quiet --no-video --backend vulkan --out " + out);
  ASSERT_EQ(plain.exit_code, 0) << plain.output;
  EXPECT_FALSE(absl::StrContains(plain.output, "profile:")) << plain.output;
  std::ifstream plain_boxes(out + "/boxes.txt");
  const std::string without((std::istreambuf_iterator<char>(plain_boxes)),
                            std::istreambuf_iterator<char>());
  EXPECT_EQ(with_profile, without);
}

// An OTB-layout sequence on disk whose first frames have no ground truth: the tracker starts on
// the first present frame, and the frames before it are NaN in boxes.txt.
TEST(TrackBinaryTest, DiskSequenceStartsAtFirstPresentFrame) {
  const std::string dir = TempDir("disk");
  wingman::sequence::SyntheticOptions options;
  options.num_frames = 12;
  options.occlusion = false;
  options.exit_and_reentry = false;
  auto synthetic = wingman::sequence::SyntheticSequence::Create(options);
  ASSERT_TRUE(synthetic.ok()) << synthetic.status();
  const std::string seq = dir + "/seq";
  ASSERT_TRUE(wingman::sequence::WriteSequence(**synthetic, seq).ok());
  // Blank out the ground truth of the first two frames.
  auto gt = wingman::sequence::ReadGroundTruthFile(seq + "/groundtruth.txt");
  ASSERT_TRUE(gt.ok()) << gt.status();
  (*gt)[0] = std::nullopt;
  (*gt)[1] = std::nullopt;
  ASSERT_TRUE(wingman::sequence::WriteGroundTruthFile(seq + "/groundtruth.txt", *gt).ok());

  const std::string out = dir + "/out";
  const RunResult r = RunTrack("--seq " + seq + " --no-video --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, "    2 init ")) << r.output;
  const std::map<std::string, std::string> s = SummaryFields(r.output);
  EXPECT_EQ(Number(s, "frames"), 12);
  EXPECT_EQ(Number(s, "present"), 10);
  auto boxes = wingman::sequence::ReadGroundTruthFile(out + "/boxes.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  ASSERT_EQ(boxes->size(), 12u);
  EXPECT_FALSE((*boxes)[0].has_value());
  EXPECT_FALSE((*boxes)[1].has_value());
  ASSERT_TRUE((*boxes)[2].has_value());
  EXPECT_NEAR((*boxes)[2]->x, (*gt)[2]->x, 1e-3);  // the init box is the ground truth

  // --init overrides: the tracker starts on frame 0 with that box.
  const RunResult r2 =
      RunTrack("--seq " + seq + " --init 100,100,40,30 --no-video --quiet --out " + out);
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  boxes = wingman::sequence::ReadGroundTruthFile(out + "/boxes.txt");
  ASSERT_TRUE(boxes.ok() && (*boxes)[0].has_value()) << boxes.status();
  EXPECT_NEAR((*boxes)[0]->x, 100.f, 1e-3);
}

TEST(TrackBinaryTest, HelpExitsZero) {
  const RunResult r = RunTrack("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_TRUE(absl::StrContains(r.output, "--synthetic")) << r.output;
  EXPECT_TRUE(absl::StrContains(r.output, "--psr-update")) << r.output;
}

TEST(TrackBinaryTest, BadUsageExitsTwo) {
  const std::string out = TempDir("bad");
  const std::vector<std::string> bad = {
      "--bogus-flag",
      "--frames zero",
      "--synthetic night",
      "--padding 99",              // TrackerOptions::Validate()
      "--psr-lost 6",              // thresholds out of order
      "--seq " + out + "/nowhere",  // no such directory
      "--init 5000,5000,10,10",    // does not overlap the frame
  };
  for (const std::string& args : bad) {
    const RunResult r = RunTrack(args + " --frames 3 --quiet --out " + out);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_TRUE(absl::StrContains(r.output, "wingman-track: ")) << args << ": " << r.output;
  }
  const RunResult r = RunTrack("--bogus-flag");
  EXPECT_TRUE(absl::StrContains(r.output, "--bogus-flag")) << r.output;
}

TEST(TrackBinaryTest, UnwritableOutputExitsOne) {
  const std::string dir = TempDir("unwritable");
  const std::string file = dir + "/a_file";
  std::ofstream(file) << "x";
  // --out below a regular file cannot be created.
  const RunResult r = RunTrack("--frames 3 --quiet --out " + file + "/out");
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

}  // namespace
