// wingman-sim's command line: the parser in-process (defaults, every error names its flag) and
// the binary as a subprocess (the files it writes, their exact headers, calibration.yaml read
// back with cv::FileStorage, thermal 16-bit PNGs, NaN lines where the leader is not visible,
// failures with a message and exit status 2). WINGMAN_SIM_BINARY is set by CMakeLists.txt.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_split.h"
#include "service/sequence/sequence.h"
#include "service/sim/sim_cli.h"
#include "service/sim/writer.h"

namespace wingman::sim {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

RunResult RunSim(const std::string& args) {
  RunResult r;
  const std::string command = std::string(WINGMAN_SIM_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string TempDir(const std::string& name) {
  const fs::path dir =
      fs::path(testing::TempDir()) / ("wingman_sim_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(dir);
  return dir.string();
}

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

absl::StatusOr<SimCommandLine> Parse(std::vector<std::string> args) {
  return ParseSimCommandLine(args);
}

TEST(SimCliTest, DefaultsAndDerivedCameraValues) {
  absl::StatusOr<SimCommandLine> cl = Parse({"--out", "/tmp/x", "--seed", "12"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_EQ(cl->options.seed, 12u);
  EXPECT_EQ(cl->options.num_frames, 300);
  EXPECT_DOUBLE_EQ(cl->options.camera.cx, 319.5);
  EXPECT_DOUBLE_EQ(cl->options.camera.cy, 239.5);
  cl = Parse({"--out=/tmp/x", "--width", "800", "--height=600", "--fx", "700", "--look", "thermal",
              "--path", "climb", "--exit", "--occluders", "2", "--distortion",
              "-0.1,0.02,0,0,0.001", "--target-size", "0.5x0.2", "--camera-pitch", "5"});
  ASSERT_TRUE(cl.ok()) << cl.status();
  EXPECT_DOUBLE_EQ(cl->options.camera.fy, 700);  // fy follows fx
  EXPECT_DOUBLE_EQ(cl->options.camera.cx, 399.5);
  EXPECT_DOUBLE_EQ(cl->options.camera.cy, 299.5);
  EXPECT_EQ(cl->options.look, Look::kThermal);
  EXPECT_EQ(cl->options.path, FlightPath::kClimb);
  EXPECT_TRUE(cl->options.exit_and_reentry);
  EXPECT_EQ(cl->options.num_occluders, 2);
  EXPECT_DOUBLE_EQ(cl->options.camera.distortion[0], -0.1);
  EXPECT_DOUBLE_EQ(cl->options.camera.distortion[4], 0.001);
  EXPECT_DOUBLE_EQ(cl->options.target_size_m.width, 0.5);
  EXPECT_DOUBLE_EQ(cl->options.target_size_m.height, 0.2);
  EXPECT_GT((cl->options.camera_to_body.rotation * cv::Vec3d(0, 0, 1))[2], 0.08);
}

TEST(SimCliTest, ErrorsNameTheFlag) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--seed", "1"}, "--out"},
      {{"--out", "d", "--frames", "abc"}, "--frames"},
      {{"--out", "d", "--look", "night"}, "--look"},
      {{"--out", "d", "--distortion", "1,2"}, "--distortion"},
      {{"--out", "d", "--target-size", "0.6"}, "--target-size"},
      {{"--out", "d", "--path", "loop"}, "--path"},
      {{"--out", "d", "--bogus"}, "unknown flag"},
      {{"--out", "d", "stray"}, "unexpected argument"},
      {{"--out", "d", "--fx"}, "--fx needs a value"},
      {{"--out", "d", "--fx", "nan"}, "--fx"},
      {{"--out", "d", "--seed", "-3"}, "--seed"},
      {{"--out", "d", "--exit=1"}, "--exit takes no value"},
      {{"--out", "d", "--frames", "0"}, "num_frames"},
      {{"--out", "d", "--range-min", "9"}, "range"},
      {{"--out", "d", "--cx", "900"}, "cx"},
      {{"--out", "d", "--distortion", "-2,0,0,0,0"}, "folds back"},
  };
  for (const auto& [args, needle] : cases) {
    absl::StatusOr<SimCommandLine> cl = Parse(args);
    ASSERT_FALSE(cl.ok()) << args.back();
    EXPECT_EQ(cl.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(cl.status().message().find(needle), std::string::npos)
        << "'" << cl.status().message() << "' should mention " << needle;
  }
  EXPECT_TRUE(Parse({"--help"})->help);
}

TEST(SimCliTest, BinaryWritesEveryFileWithTheExactHeaders) {
  const std::string dir = TempDir("day");
  const RunResult r = RunSim("--out " + dir + " --seed 3 --frames 12");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("summary: "), std::string::npos) << r.output;
  for (int i = 0; i < 12; ++i) {
    const std::string path = dir + "/img/" + FrameFileName(i, Look::kDay);
    const cv::Mat im = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(im.empty()) << path;
    EXPECT_EQ(im.type(), CV_8UC3);
    EXPECT_EQ(im.size(), cv::Size(640, 480));
  }
  EXPECT_FALSE(fs::exists(dir + "/img/000012.jpg"));
  EXPECT_TRUE(fs::exists(dir + "/img/000000.jpg"));

  const std::vector<std::string> truth = Lines(dir + "/truth.csv");
  ASSERT_EQ(truth.size(), 13u);
  EXPECT_EQ(truth[0], "frame,timestamp,range_m,azimuth_rad,elevation_rad,visible");
  const std::vector<std::string> row = absl::StrSplit(truth[2], ',');
  ASSERT_EQ(row.size(), 6u);
  EXPECT_EQ(row[0], "1");
  EXPECT_EQ(row[1], "0.033333");
  const double range = std::stod(row[2]);
  EXPECT_GE(range, 2.8);
  EXPECT_LE(range, 8.2);

  const std::vector<std::string> poses = Lines(dir + "/poses.csv");
  ASSERT_EQ(poses.size(), 13u);
  EXPECT_EQ(poses[0], kPosesCsvHeader);
  EXPECT_EQ(std::vector<std::string>(absl::StrSplit(poses[0], ',')).size(),
            std::vector<std::string>(absl::StrSplit(poses[5], ',')).size());

  // groundtruth.txt parses as SPEC section 5 and matches the frames.
  absl::StatusOr<std::unique_ptr<sequence::DiskSequence>> seq = sequence::DiskSequence::Open(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ((*seq)->size(), 12);

  cv::FileStorage fs(dir + "/calibration.yaml", cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  ASSERT_EQ(k.size(), cv::Size(3, 3));
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), 500);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 1), 500);
  EXPECT_DOUBLE_EQ(k.at<double>(0, 2), 319.5);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 2), 239.5);
  EXPECT_EQ(d.total(), 5u);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 480);
  std::vector<double> size;
  fs["target_size_m"] >> size;
  ASSERT_EQ(size.size(), 2u);
  EXPECT_DOUBLE_EQ(size[0], 0.6);
  EXPECT_DOUBLE_EQ(size[1], 0.25);
  EXPECT_DOUBLE_EQ(static_cast<double>(fs["target_width_m"]), 0.6);
  EXPECT_EQ(static_cast<std::string>(fs["camera_type"]), "day");
  cv::Mat t;
  fs["camera_to_body"] >> t;
  EXPECT_EQ(t.size(), cv::Size(4, 4));
  EXPECT_DOUBLE_EQ(t.at<double>(0, 3), 0.1);
}

TEST(SimCliTest, ThermalExitFlightWritesSixteenBitFramesAndNaNLines) {
  const std::string dir = TempDir("thermal");
  const RunResult r = RunSim("--out " + dir +
                             " --seed 5 --frames 60 --look thermal --width 320 --height 240"
                             " --fx 260 --fy 250 --cx 158 --cy 121"
                             " --distortion -0.12,0.02,0.001,-0.001,0 --path orbit --exit"
                             " --target-size 0.5x0.2 --range-min 3.5 --range-max 6 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(r.output.empty()) << r.output;
  const cv::Mat im = cv::imread(dir + "/img/000007.png", cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(im.empty());
  EXPECT_EQ(im.type(), CV_16UC1);
  EXPECT_EQ(im.size(), cv::Size(320, 240));
  const std::vector<std::string> truth = Lines(dir + "/truth.csv");
  const std::vector<std::string> gt = Lines(dir + "/groundtruth.txt");
  ASSERT_EQ(truth.size(), 61u);
  ASSERT_EQ(gt.size(), 60u);
  int hidden = 0;
  for (int i = 0; i < 60; ++i) {
    const bool visible = truth[i + 1].back() == '1';
    EXPECT_EQ(gt[i] == "NaN,NaN,NaN,NaN", !visible) << i << ": " << gt[i];
    hidden += visible ? 0 : 1;
  }
  EXPECT_GT(hidden, 3) << "--exit should hide the leader for a while";
  cv::FileStorage fs(dir + "/calibration.yaml", cv::FileStorage::READ);
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), 260);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 1), 250);
  EXPECT_DOUBLE_EQ(k.at<double>(0, 2), 158);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 2), 121);
  EXPECT_DOUBLE_EQ(d.at<double>(0, 0), -0.12);
  EXPECT_DOUBLE_EQ(d.at<double>(0, 3), -0.001);
  EXPECT_EQ(static_cast<std::string>(fs["camera_type"]), "thermal");
}

// Quaternion (w, x, y, z) -> rotation matrix.
cv::Matx33d FromQuaternion(double w, double x, double y, double z) {
  return cv::Matx33d(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                     2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                     2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y));
}

TEST(SimCliTest, FilesAgreeWithEachOther) {
  // From poses.csv and calibration.yaml alone, recompute truth.csv's range and bearing, and
  // check that the leader's center, projected with the calibration, lies in groundtruth.txt's
  // box: the conventions of the files fit together.
  const std::string dir = TempDir("agree");
  const RunResult r = RunSim("--out " + dir +
                             " --seed 8 --frames 20 --path climb --camera-pitch 5"
                             " --camera-offset 0.12,0.03,-0.04"
                             " --distortion -0.2,0.05,0.001,-0.001,0 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  cv::FileStorage fs(dir + "/calibration.yaml", cv::FileStorage::READ);
  cv::Mat k, d, t;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  fs["camera_to_body"] >> t;
  ASSERT_FALSE(k.empty() || d.empty() || t.empty());
  cv::Matx33d r_bc;
  cv::Vec3d t_bc;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r_bc(i, j) = t.at<double>(i, j);
    t_bc[i] = t.at<double>(i, 3);
  }
  const std::vector<std::string> poses = Lines(dir + "/poses.csv");
  const std::vector<std::string> truth = Lines(dir + "/truth.csv");
  absl::StatusOr<std::vector<sequence::GroundTruthBox>> boxes =
      sequence::ReadGroundTruthFile(dir + "/groundtruth.txt");
  ASSERT_TRUE(boxes.ok()) << boxes.status();
  ASSERT_EQ(poses.size(), 21u);
  int checked = 0;
  for (int i = 0; i < 20; ++i) {
    std::vector<double> p, q;
    for (absl::string_view f : absl::StrSplit(poses[i + 1], ','))
      p.push_back(std::stod(std::string(f)));
    for (absl::string_view f : absl::StrSplit(truth[i + 1], ','))
      q.push_back(std::stod(std::string(f)));
    ASSERT_EQ(p.size(), 22u);
    const cv::Vec3d follower(p[2], p[3], p[4]), leader(p[12], p[13], p[14]);
    const cv::Matx33d r_wb = FromQuaternion(p[5], p[6], p[7], p[8]);
    const cv::Matx33d r_wc = r_wb * r_bc;
    const cv::Vec3d c = r_wb * t_bc + follower;
    const cv::Vec3d lc = r_wc.t() * (leader - c);
    EXPECT_NEAR(cv::norm(lc), q[2], 1e-4) << i;
    EXPECT_NEAR(std::atan2(lc[0], lc[2]), q[3], 1e-5) << i;
    EXPECT_NEAR(std::atan2(-lc[1], lc[2]), q[4], 1e-5) << i;
    if (!(*boxes)[i].has_value()) continue;
    std::vector<cv::Point2d> px;
    cv::projectPoints(std::vector<cv::Point3d>{cv::Point3d(lc[0], lc[1], lc[2])},
                      cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, px);
    // groundtruth.txt is read back 0-based: pixel centers sit at +0.5 in box coordinates.
    EXPECT_TRUE((*boxes)[i]->contains(cv::Point2f(px[0].x + 0.5, px[0].y + 0.5))) << i;
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(SimCliTest, SameSeedWritesTheSameBytes) {
  const std::string a = TempDir("same_a"), b = TempDir("same_b");
  ASSERT_EQ(RunSim("--out " + a + " --seed 11 --frames 4 --occluders 1 --quiet").exit_code, 0);
  ASSERT_EQ(RunSim("--out " + b + " --seed 11 --frames 4 --occluders 1 --quiet").exit_code, 0);
  for (const std::string& name : {std::string("img/000003.jpg"), std::string("truth.csv"),
                                  std::string("poses.csv"), std::string("groundtruth.txt")}) {
    std::ifstream fa(a + "/" + name, std::ios::binary), fb(b + "/" + name, std::ios::binary);
    const std::string ca((std::istreambuf_iterator<char>(fa)), {}),
        cb((std::istreambuf_iterator<char>(fb)), {});
    EXPECT_FALSE(ca.empty()) << name;
    EXPECT_EQ(ca, cb) << name;
  }
}

TEST(SimCliTest, BadUsageFailsWithAMessage) {
  RunResult r = RunSim("--seed 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("wingman-sim: --out"), std::string::npos) << r.output;
  r = RunSim("--out /tmp/never --look night");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--look"), std::string::npos) << r.output;
  r = RunSim("--help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--distortion"), std::string::npos);
  // Writing over an existing flight is refused.
  const std::string dir = TempDir("twice");
  ASSERT_EQ(RunSim("--out " + dir + " --frames 2 --quiet").exit_code, 0);
  r = RunSim("--out " + dir + " --frames 2 --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("already holds frames"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wingman::sim
