// wingmand: the wingman perception daemon. Serves wingman.v1.Wingman (proto/wingman/v1), the
// grpc.health.v1 health service and server reflection on --listen (default 127.0.0.1:50151),
// and stops cleanly on SIGTERM/SIGINT (queued frames are processed, streams end, sessions
// close). With --source it also opens a session that reads a camera or file itself. Exit status: 0 after a clean stop, 1 when it cannot listen, 2 for bad flags.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <algorithm>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "service/daemon/frame_source.h"
#include "service/daemon/log.h"
#include "service/daemon/scheduling.h"
#include "service/daemon/server.h"

ABSL_FLAG(std::string, listen, wingman::daemon::kDefaultListenAddress,
          "address to listen on, host:port (port 0 picks a free one)");
ABSL_FLAG(int, max_sessions, 16, "most sessions open at once");
ABSL_FLAG(int64_t, max_frame_pixels, 4096LL * 4096LL, "largest width x height of a session");
ABSL_FLAG(int, max_message_bytes, 64 << 20,
          "largest gRPC message in bytes (a raw 1080p BGR frame is 6.2 MB)");
ABSL_FLAG(std::string, backend, "auto", "compute backend of sessions that do not choose: auto, cpu, vulkan");
ABSL_FLAG(bool, share_backend, false,
          "sessions share one backend per backend kind, their trackers' steps merged into calls "
          "over several frames (one submission for every camera on a GPU; on the CPU backend it "
          "serializes the sessions' tracking)");
ABSL_FLAG(int, batch_wait_us, 2000,
          "with --share_backend: the longest a tracking step waits for the other sessions' "
          "steps, microseconds (0..100000)");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warn, error or off");
ABSL_FLAG(int, worker_nice, 0,
          "nice value added to each session's tracking thread (0..19); > 0 lets queries preempt "
          "tracking on a saturated CPU");
ABSL_FLAG(bool, worker_idle, false,
          "run each session's tracking thread under SCHED_IDLE, so that queries and frame reception "
          "preempt it at once (only where nothing else busy runs at normal priority: it would "
          "starve the tracking)");
ABSL_FLAG(int, realtime_priority, 0,
          "1..99: run frame reception and queries (gRPC's threads) under SCHED_FIFO at this "
          "priority, so that a planner's query is answered at once however busy the CPU; the "
          "tracking threads stay at normal priority (needs root or CAP_SYS_NICE; 0 = off)");
ABSL_FLAG(int, drain_ms, 2000, "on SIGTERM/SIGINT, how long queued work may finish, milliseconds");
ABSL_FLAG(std::string, source, "",
          "open a session at start that reads this source itself: a video file, an image folder "
          "or pattern (dir/%06d.png), a V4L2 device index, or a GStreamer pipeline ending in an "
          "appsink");
ABSL_FLAG(std::string, source_session, "camera", "the --source session's id");
ABSL_FLAG(std::string, source_calibration, "",
          "calibration file of the --source camera (OpenCV FileStorage or ROS camera_info); "
          "without it fx = fy = the image width and the principal point at the center");
ABSL_FLAG(double, source_target_size, 0.0,
          "the target's size in metres (0: the calibration file's target_size_m)");
ABSL_FLAG(std::string, source_init, "", "x,y,w,h: the target's box on the source's first frame");
ABSL_FLAG(double, source_fps, 0.0, "rate a file source plays at (0: the video's, else 30)");
ABSL_FLAG(std::string, source_camera_type, "day", "day or thermal");

namespace {

// The OpenSessionRequest of --source and its flags.
absl::StatusOr<wingman::v1::OpenSessionRequest> SourceSessionRequest() {
  wingman::v1::OpenSessionRequest req;
  req.set_session_id(absl::GetFlag(FLAGS_source_session));
  req.set_source(absl::GetFlag(FLAGS_source));
  const std::string type = absl::GetFlag(FLAGS_source_camera_type);
  if (type != "day" && type != "thermal") {
    return absl::InvalidArgumentError("--source_camera_type must be day or thermal");
  }
  req.set_camera_type(type == "day" ? wingman::v1::CAMERA_TYPE_DAY : wingman::v1::CAMERA_TYPE_THERMAL);
  if (!absl::GetFlag(FLAGS_source_calibration).empty()) {
    req.set_calibration_file(absl::GetFlag(FLAGS_source_calibration));
  } else {
    // The guess needs the image size: the source's first frame.
    auto source = wingman::daemon::FrameSource::Open(absl::GetFlag(FLAGS_source));
    if (!source.ok()) return source.status();
    const cv::Size size = (*source)->size();
    auto* k = req.mutable_intrinsics();
    k->set_fx(size.width);
    k->set_fy(size.width);
    k->set_cx((size.width - 1) / 2.0);
    k->set_cy((size.height - 1) / 2.0);
  }
  req.set_target_size_m(absl::GetFlag(FLAGS_source_target_size));
  if (absl::GetFlag(FLAGS_source_fps) > 0.0) req.set_source_fps(absl::GetFlag(FLAGS_source_fps));
  if (const std::string init = absl::GetFlag(FLAGS_source_init); !init.empty()) {
    std::vector<std::string> parts = absl::StrSplit(init, ',');
    float v[4];
    bool ok = parts.size() == 4;
    for (int i = 0; ok && i < 4; ++i) ok = absl::SimpleAtof(parts[i], &v[i]);
    if (!ok) return absl::InvalidArgumentError("--source_init must be x,y,w,h");
    auto* b = req.mutable_source_init_box();
    b->set_x(v[0]);
    b->set_y(v[1]);
    b->set_w(v[2]);
    b->set_h(v[3]);
  }
  return req;
}

}  // namespace

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "wingmand: the wingman perception daemon (gRPC). Usage: wingmand [--listen ADDR] ...");
  // Flags may be spelled --max-sessions or --max_sessions: hyphens in a flag's name become
  // underscores (Abseil's spelling) before parsing.
  std::vector<std::string> spelled(argv, argv + argc);
  std::vector<char*> args;
  for (std::string& a : spelled) {
    if (a.rfind("--", 0) == 0) {
      const size_t end = std::min(a.find('='), a.size());
      for (size_t i = 2; i < end; ++i) {
        if (a[i] == '-') a[i] = '_';
      }
    }
    args.push_back(a.data());
  }
  absl::ParseCommandLine(static_cast<int>(args.size()), args.data());
  using wingman::daemon::Log;
  using wingman::daemon::LogLevel;

  auto level = wingman::daemon::ParseLogLevel(absl::GetFlag(FLAGS_log_level));
  if (!level.ok()) {
    std::fprintf(stderr, "wingmand: --log_level: %s\n", std::string(level.status().message()).c_str());
    return 2;
  }
  wingman::daemon::SetLogLevel(*level);
  wingman::daemon::ServerOptions options;
  options.service.max_sessions = absl::GetFlag(FLAGS_max_sessions);
  options.service.max_frame_pixels = absl::GetFlag(FLAGS_max_frame_pixels);
  options.service.backend = absl::GetFlag(FLAGS_backend);
  options.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  options.drain_timeout = std::chrono::milliseconds(absl::GetFlag(FLAGS_drain_ms));
  options.service.worker_nice = absl::GetFlag(FLAGS_worker_nice);
  options.service.worker_idle = absl::GetFlag(FLAGS_worker_idle);
  options.service.share_backend = absl::GetFlag(FLAGS_share_backend);
  options.service.batch_wait = std::chrono::microseconds(absl::GetFlag(FLAGS_batch_wait_us));
  std::string bad;
  if (options.service.batch_wait.count() < 0 || options.service.batch_wait.count() > 100000) {
    bad = "--batch_wait_us must be in [0, 100000]";
  }
  if (options.service.max_sessions < 1) bad = "--max_sessions must be >= 1";
  if (options.service.max_frame_pixels < 256) bad = "--max_frame_pixels must be >= 256";
  if (options.max_message_bytes < 1024) bad = "--max_message_bytes must be >= 1024";
  if (options.drain_timeout.count() < 0) bad = "--drain_ms must be >= 0";
  if (options.service.worker_nice < 0 || options.service.worker_nice > 19) {
    bad = "--worker_nice must be in [0, 19]";
  }
  const std::string& b = options.service.backend;
  if (b != "auto" && b != "cpu" && b != "vulkan") bad = "--backend must be auto, cpu or vulkan";
  if (!bad.empty()) {
    std::fprintf(stderr, "wingmand: %s\n", bad.c_str());
    return 2;
  }

  // Signals are taken synchronously by this thread; every thread started later inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // Before the server starts: its threads inherit the policy (scheduling.h).
  if (const int priority = absl::GetFlag(FLAGS_realtime_priority); priority != 0) {
    if (absl::Status s = wingman::daemon::EnterRealtime(priority); !s.ok()) {
      std::fprintf(stderr, "wingmand: --realtime_priority: %s\n", std::string(s.message()).c_str());
      return 2;
    }
    Log(LogLevel::kInfo, "realtime", {{"policy", "SCHED_FIFO"}, {"priority", absl::StrCat(priority)}});
  }
  wingman::daemon::Server server(options);
  if (absl::Status s = server.Start(absl::GetFlag(FLAGS_listen)); !s.ok()) {
    Log(LogLevel::kError, "start_failed", {{"error", std::string(s.message())}});
    return 1;
  }
  std::printf("wingmand listening on %s\n", server.address().c_str());
  std::fflush(stdout);
  if (!absl::GetFlag(FLAGS_source).empty()) {
    auto req = SourceSessionRequest();
    wingman::v1::SessionInfo info;
    grpc::Status st = req.ok() ? server.service().OpenSession(nullptr, &*req, &info)
                               : grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                              std::string(req.status().message()));
    if (!st.ok()) {
      std::fprintf(stderr, "wingmand: --source: %s\n", st.error_message().c_str());
      server.Shutdown();
      return 2;
    }
    std::printf("session %s reads %s (%ux%u)\n", info.session_id().c_str(), info.source().c_str(),
                info.image_width(), info.image_height());
    std::fflush(stdout);
  }
  int sig = 0;
  sigwait(&signals, &sig);
  Log(LogLevel::kInfo, "signal", {{"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"}});
  server.Shutdown();
  return 0;
}
