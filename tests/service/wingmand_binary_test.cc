// Runs the real wingmand binary on a loopback port and drives it with the wingman CLI and
// wingman::Client: health, a tracked synthetic sequence in --json (one object per frame with the
// required keys), range queries, bad usage, and a clean stop on SIGTERM. WINGMAND_BINARY and
// WINGMAN_CLI_BINARY are set by tests/service/CMakeLists.txt.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/client.h"
#include "tests/service/test_frames.h"

#include <opencv2/imgcodecs.hpp>

namespace {

struct RunResult {
  int exit_code = -1;
  std::string output;
};

RunResult RunCli(const std::string& args) {
  RunResult r;
  const std::string command = std::string(WINGMAN_CLI_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return r;
  char buffer[4096];
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class WingmandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    log_path_ = (std::filesystem::path(testing::TempDir()) /
                 ("wingmand_" + std::to_string(getpid()) + ".log"))
                    .string();
    int out[2];
    ASSERT_EQ(pipe(out), 0);
    pid_ = fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      dup2(out[1], 1);
      FILE* log = std::fopen(log_path_.c_str(), "w");
      if (log != nullptr) dup2(fileno(log), 2);
      close(out[0]);
      execl(WINGMAND_BINARY, "wingmand", "--listen", "127.0.0.1:0", "--max-sessions", "3",
            "--log-level", "info", static_cast<char*>(nullptr));
      _exit(127);
    }
    close(out[1]);
    FILE* in = fdopen(out[0], "r");
    char line[256] = {};
    ASSERT_NE(std::fgets(line, sizeof(line), in), nullptr) << "wingmand did not start";
    std::fclose(in);
    const std::string text(line);
    const std::string prefix = "wingmand listening on ";
    ASSERT_TRUE(absl::StartsWith(text, prefix)) << text;
    address_ = std::string(absl::StripAsciiWhitespace(text.substr(prefix.size())));
  }

  void TearDown() override {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }

  // Sends SIGTERM and returns the exit status (-1 if it does not exit within 10 s).
  int Stop() {
    kill(pid_, SIGTERM);
    for (int i = 0; i < 200; ++i) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return -1;
  }

  std::string Log() const {
    std::ifstream f(log_path_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }

  pid_t pid_ = -1;
  std::string address_;
  std::string log_path_;
};

TEST_F(WingmandTest, CliTracksThroughTheDaemonAndItStopsOnSigterm) {
  RunResult health = RunCli("--server " + address_ + " health");
  EXPECT_EQ(health.exit_code, 0) << health.output;
  EXPECT_TRUE(absl::StrContains(health.output, "SERVING")) << health.output;

  RunResult track = RunCli("--server " + address_ +
                        " track synthetic --frames 12 --json --keep --session flight --target-size 0.4");
  ASSERT_EQ(track.exit_code, 0) << track.output;
  int objects = 0;
  for (absl::string_view line : absl::StrSplit(track.output, '\n')) {
    if (!absl::StartsWith(line, "{")) continue;
    ++objects;
    for (const char* key : {"\"frame\":", "\"status\":", "\"box\":", "\"range_m\":",
                            "\"azimuth_rad\":", "\"elevation_rad\":"}) {
      EXPECT_TRUE(absl::StrContains(line, key)) << line << " lacks " << key;
    }
  }
  EXPECT_EQ(objects, 12) << track.output;
  EXPECT_TRUE(absl::StrContains(track.output, "\"status\":\"tracking\"")) << track.output;

  RunResult range = RunCli("--server " + address_ + " range --session flight --json");
  EXPECT_EQ(range.exit_code, 0) << range.output;
  EXPECT_TRUE(absl::StrContains(range.output, "\"frame\":11")) << range.output;
  RunResult sessions = RunCli("--server " + address_ + " sessions");
  EXPECT_TRUE(absl::StrContains(sessions.output, "flight")) << sessions.output;
  EXPECT_TRUE(absl::StrContains(sessions.output, "size 0.4 m (larger)")) << sessions.output;
  RunResult unknown = RunCli("--server " + address_ + " range --session nope");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_TRUE(absl::StrContains(unknown.output, "NOT_FOUND")) << unknown.output;
  RunResult usage = RunCli("--server " + address_ + " track");
  EXPECT_EQ(usage.exit_code, 2);

  // The C++ client sees the same daemon.
  wingman::ClientOptions o;
  o.address = address_;
  auto client = wingman::Client::Connect(o);
  ASSERT_TRUE(client.ok());
  auto list = (*client)->ListSessions();
  ASSERT_TRUE(list.ok()) << list.status();
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].frames_processed(), 12u);

  EXPECT_EQ(Stop(), 0);
  const std::string log = Log();
  EXPECT_TRUE(absl::StrContains(log, "event=session_open session=flight")) << log;
  EXPECT_TRUE(absl::StrContains(log, "event=shutdown_done")) << log;
}

TEST_F(WingmandTest, SigtermEndsOpenStreamsAndExitsCleanly) {
  wingman::ClientOptions o;
  o.address = address_;
  auto client = wingman::Client::Connect(o);
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE((*client)->OpenSession(wingman::testing::SessionRequest("live")).ok());
  const auto& frames = wingman::testing::Frames(wingman::sequence::SyntheticLook::kDay);
  auto stream = (*client)->StartTrack("live");
  ASSERT_TRUE(stream.ok());
  ASSERT_TRUE((*stream)->Send(*wingman::MakeRawFrame(frames.images[0], 1), 0, *frames.truth[0]).ok());
  ASSERT_TRUE((*stream)->Receive().ok());
  absl::Status watch;
  std::thread watcher([&] {
    watch = (*client)->WatchRangeBearing("live", [](const wingman::v1::RangeBearing&) { return true; },
                                         std::chrono::seconds(20));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Stop(), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(8));
  EXPECT_FALSE((*stream)->Finish().ok());  // the daemon ended the stream
  watcher.join();
  EXPECT_FALSE(watch.ok());
  EXPECT_TRUE(absl::StrContains(Log(), "event=shutdown_done")) << Log();
}

// The Python example (examples/python) against the daemon: skipped where Debian's python3-grpcio
// or the generated stubs are missing.
TEST_F(WingmandTest, PythonExampleTracksAndQueries) {
  const std::string python = "/usr/bin/python3";
  const std::string env = std::string("WINGMAN_PY_STUBS=") + WINGMAN_PY_STUBS + " ";
  if (std::system((python + " -c 'import grpc, google.protobuf' >/dev/null 2>&1").c_str()) != 0) {
    GTEST_SKIP() << "python3-grpcio / python3-protobuf are not installed";
  }
  if (!std::filesystem::exists(std::string(WINGMAN_PY_STUBS) + "/wingman/v1/wingman_pb2.py")) {
    GTEST_SKIP() << "no Python stubs (grpc_python_plugin not installed)";
  }
  const auto& frames = wingman::testing::Frames(wingman::sequence::SyntheticLook::kDay);
  const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) /
                                    ("wingman_py_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  for (int i = 0; i < 6; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%04d.png", i + 1);
    ASSERT_TRUE(cv::imwrite((dir / name).string(), frames.images[i]));
  }
  const cv::Rect2f b = *frames.truth[0];
  const std::string script = env + python + " " + WINGMAN_PY_EXAMPLE + " --server " + address_;
  auto run = [](const std::string& command) {
    RunResult r;
    FILE* pipe = popen((command + " 2>&1").c_str(), "r");
    char buffer[4096];
    size_t n = 0;
    while (pipe != nullptr && (n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) r.output.append(buffer, n);
    const int status = pipe != nullptr ? pclose(pipe) : -1;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  };
  RunResult track = run(script + " track " + dir.string() + " --keep --init " +
                        std::to_string(b.x) + "," + std::to_string(b.y) + "," +
                        std::to_string(b.width) + "," + std::to_string(b.height));
  ASSERT_EQ(track.exit_code, 0) << track.output;
  EXPECT_TRUE(absl::StrContains(track.output, "frame    0 initialized")) << track.output;
  EXPECT_TRUE(absl::StrContains(track.output, "frame    5 ")) << track.output;
  EXPECT_FALSE(absl::StrContains(track.output, "dropped")) << track.output;
  RunResult sessions = run(script + " sessions");
  ASSERT_EQ(sessions.exit_code, 0) << sessions.output;
  EXPECT_TRUE(absl::StrContains(sessions.output, "320x240")) << sessions.output;
  const std::string id = sessions.output.substr(0, sessions.output.find(':'));
  RunResult range = run(script + " range --session " + id);
  EXPECT_EQ(range.exit_code, 0) << range.output;
  EXPECT_TRUE(absl::StrContains(range.output, "frame 5 ")) << range.output;
  RunResult unknown = run(script + " range --session nope");
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_TRUE(absl::StrContains(unknown.output, "NOT_FOUND")) << unknown.output;
  std::filesystem::remove_all(dir);
}

TEST_F(WingmandTest, TheDaemonReadsASourceItselfAndTheCliWatchesIt) {
  // An OTB-layout folder: img/ and groundtruth.txt (the CLI takes the first box from it).
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) /
                                    ("wingman_source_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir / "img");
  const wingman::testing::TestFrames frames =
      wingman::testing::MakeFrames(wingman::sequence::SyntheticLook::kDay);
  std::ofstream gt(dir / "groundtruth.txt");
  for (size_t i = 0; i < 20; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.jpg", i);
    ASSERT_TRUE(cv::imwrite((dir / "img" / name).string(), frames.images[i]));
    const auto& b = *frames.truth[i];
    gt << b.x << "," << b.y << "," << b.width << "," << b.height << "\n";
  }
  gt.close();
  // Its calibration.yaml, the CLI's default --calibration, gives the target's width and height:
  // the range then comes from the box's area scale.
  {
    cv::FileStorage fs((dir / "calibration.yaml").string(), cv::FileStorage::WRITE);
    fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << 300, 0, 159.5, 0, 300, 119.5, 0, 0, 1);
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    fs << "image_width" << 320 << "image_height" << 240;
    fs << "target_size_m" << std::vector<double>{0.6, 0.25};
  }
  RunResult track = RunCli("--server " + address_ + " --json track " + dir.string() +
                           " --source-on-daemon --fps 25");
  ASSERT_EQ(track.exit_code, 0) << track.output;
  int objects = 0, measured = 0;
  std::string last;
  for (absl::string_view line : absl::StrSplit(track.output, '\n')) {
    if (!absl::StartsWith(line, "{")) continue;
    ++objects;
    measured += absl::StrContains(line, "\"status\":\"tracking\"");
    last = std::string(line);
  }
  // The watch may start a few frames late, and a slow (sanitizer) build drops frames (newest
  // wins); the last frame always arrives.
  EXPECT_GE(objects, 3) << track.output;
  EXPECT_GE(measured, objects - 2) << track.output;
  EXPECT_TRUE(absl::StartsWith(last, "{\"frame\":19,")) << track.output;
  std::filesystem::remove_all(dir);
  EXPECT_TRUE(absl::StrContains(Log(), "size_reference=SIZE_REFERENCE_AREA")) << Log();

  // wingmand --source with a missing file: exit status 2 and the source named.
  const std::string command = std::string(WINGMAND_BINARY) +
                              " --listen 127.0.0.1:0 --source /nonexistent/video.mp4 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buffer[512];
  std::string out;
  size_t n = 0;
  while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  EXPECT_EQ(WEXITSTATUS(pclose(pipe)), 2) << out;
  EXPECT_TRUE(absl::StrContains(out, "/nonexistent/video.mp4")) << out;
}

TEST_F(WingmandTest, RefusesBadFlags) {
  const auto run = [](const std::string& flags) {
    const std::string command = std::string(WINGMAND_BINARY) + " " + flags + " 2>&1";
    FILE* pipe = popen(command.c_str(), "r");
    std::string out;
    if (pipe == nullptr) return std::make_pair(-1, out);
    char buffer[512];
    size_t n = 0;
    while ((n = fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
    return std::make_pair(WEXITSTATUS(pclose(pipe)), out);
  };
  auto [status, out] = run("--max-sessions 0");
  EXPECT_EQ(status, 2) << out;
  EXPECT_TRUE(absl::StrContains(out, "max_sessions")) << out;
  std::tie(status, out) = run("--listen 127.0.0.1:0 --realtime-priority 100");
  EXPECT_EQ(status, 2) << out;
  EXPECT_TRUE(absl::StrContains(out, "--realtime_priority: real-time priority 100 is outside 1..99"))
      << out;
}

}  // namespace
