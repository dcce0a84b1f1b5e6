// wingmand: the wingman perception daemon. Serves wingman.v1.Wingman (proto/wingman/v1), the
// grpc.health.v1 health service and server reflection on --listen (default 127.0.0.1:50151),
// and stops cleanly on SIGTERM/SIGINT (queued frames are processed, streams end, sessions
// close). Exit status: 0 after a clean stop, 1 when it cannot listen, 2 for bad flags.
#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <algorithm>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "service/daemon/log.h"
#include "service/daemon/server.h"

ABSL_FLAG(std::string, listen, wingman::daemon::kDefaultListenAddress,
          "address to listen on, host:port (port 0 picks a free one)");
ABSL_FLAG(int, max_sessions, 16, "most sessions open at once");
ABSL_FLAG(int64_t, max_frame_pixels, 4096LL * 4096LL, "largest width x height of a session");
ABSL_FLAG(int, max_message_bytes, 64 << 20,
          "largest gRPC message in bytes (a raw 1080p BGR frame is 6.2 MB)");
ABSL_FLAG(std::string, backend, "auto", "compute backend of sessions that do not choose: auto, cpu, vulkan");
ABSL_FLAG(std::string, log_level, "info", "debug, info, warn, error or off");
ABSL_FLAG(int, worker_nice, 0,
          "nice value added to each session's tracking thread (0..19); > 0 lets queries preempt "
          "tracking on a saturated CPU");
ABSL_FLAG(int, drain_ms, 2000, "on SIGTERM/SIGINT, how long queued work may finish, milliseconds");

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
  std::string bad;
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

  wingman::daemon::Server server(options);
  if (absl::Status s = server.Start(absl::GetFlag(FLAGS_listen)); !s.ok()) {
    Log(LogLevel::kError, "start_failed", {{"error", std::string(s.message())}});
    return 1;
  }
  std::printf("wingmand listening on %s\n", server.address().c_str());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&signals, &sig);
  Log(LogLevel::kInfo, "signal", {{"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"}});
  server.Shutdown();
  return 0;
}
