// wingman-service-bench: what the gRPC service adds over the tracker alone, and how fast a query
// answers while sessions stream. Runs an in-process wingmand server on loopback and drives it with
// wingman::Client; frames are the built-in synthetic day sequence (640x480), rendered first.
//
// 1. Added latency per frame: the client's round trip (Send -> Receive, lockstep) minus the
//    tracker's own time for that frame (TrackResponse.tracker_ms), for raw BGR8, raw GRAY8 and
//    JPEG frames; plus Tracker::Update alone in-process as the baseline. Median and p99.
// 2. GetRangeBearing latency while N sessions (default 4) stream: median and p99, twice: each
//    session sending its frames at a camera's rate (--fps, default 30: what a follower's cameras
//    do), and each sending as fast as the daemon answers (lockstep: the daemon saturated, every
//    core busy tracking). Each session's frames come from its own camera process (this binary,
//    started again with --camera-client) over its own connection; the planner's queries come
//    from this process over another, 2 ms apart.
//
//   wingman-service-bench [--frames 90] [--queries 2000] [--sessions 4] [--fps 30]
//       [--stream bgr|gray] [--track 1|0] [--camera-nice N] [--worker-nice N] [--worker-idle 1]
//       [--realtime N] [--server ADDR]
//       [--dump PREFIX]
//   --stream: the streaming sessions' pixel format (raw BGR8, 921 KB, or GRAY8, 307 KB, a frame);
//   --track 0: the sessions get no target (the transport alone, no tracking); --camera-nice: the
//   camera processes' nice; --worker-nice, --worker-idle: the in-process daemon's wingmand
//   --worker_nice and --worker_idle; --realtime N: the in-process daemon and the planner's
//   queries under SCHED_FIFO at priority N (wingmand --realtime_priority; the camera processes
//   and the tracking threads stay at SCHED_OTHER; needs root or CAP_SYS_NICE);
//   --server: measure an external wingmand instead of the in-process one; --dump: write every
//   query latency (ms) to PREFIX.paced and PREFIX.lockstep.
// 3. Unless --realtime or --server is given, part 2 once more (the process re-executes itself) with the
//    deployment that meets the 1 ms p99 on two cores (README, "Service latency"): the daemon and
//    the planner's queries under SCHED_FIFO --realtime-pass N (default 10), the tracking threads
//    under SCHED_IDLE (--worker-idle 1); skipped with a line saying why where SCHED_FIFO is not
//    permitted (--skip-if-denied 1). --realtime-pass 0 leaves it out. --queries-only 1 runs
//    part 2 alone.
#include <algorithm>
#include <cerrno>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include "client/client.h"
#include "service/daemon/log.h"
#include "service/daemon/scheduling.h"
#include "service/daemon/server.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"

namespace {

namespace v1 = wingman::v1;
using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

struct Stats {
  double median = 0.0;
  double p99 = 0.0;
};

Stats Summarize(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(v.size())))];
  return s;
}

v1::OpenSessionRequest Request(const std::string& id) {
  v1::OpenSessionRequest req;
  req.set_session_id(id);
  req.set_image_width(640);
  req.set_image_height(480);
  auto* k = req.mutable_intrinsics();
  k->set_fx(600.0);
  k->set_fy(600.0);
  k->set_cx(319.5);
  k->set_cy(239.5);
  req.set_target_size_m(0.5);
  req.set_backend(v1::BACKEND_CPU);
  return req;
}

// Streams `frames` through session `id`, lockstep, frame i sent no earlier than i / fps after
// the first (fps 0: at once); returns per-frame (round trip, tracker ms).
bool StreamOnce(wingman::Client& client, const std::string& id, const std::vector<cv::Mat>& frames,
                const cv::Rect2f& init, const std::string& encode, std::vector<double>* rtt,
                std::vector<double>* added, std::vector<double>* tracker,
                std::vector<double>* in_daemon = nullptr, double fps = 0.0) {
  auto stream = client.StartTrack(id);
  if (!stream.ok()) return false;
  const auto start = Clock::now();
  for (size_t i = 0; i < frames.size(); ++i) {
    if (fps > 0.0) {
      std::this_thread::sleep_until(start + std::chrono::microseconds(
                                                static_cast<int64_t>(1e6 * static_cast<double>(i) / fps)));
    }
    const auto t0 = Clock::now();
    auto msg = encode == "raw" ? wingman::MakeRawFrame(frames[i], static_cast<int64_t>(i))
                               : wingman::MakeEncodedFrame(frames[i], encode, static_cast<int64_t>(i));
    if (!msg.ok()) return false;
    const auto t_send = Clock::now();
    if (!(*stream)->Send(*std::move(msg), i, i == 0 && init.width > 0 ? std::optional<cv::Rect2f>(init) : std::nullopt).ok()) {
      return false;
    }
    auto r = (*stream)->Receive();
    const auto t1 = Clock::now();
    if (!r.ok()) return false;
    (void)t0;
    if (i == 0) continue;  // initialization, not an update
    const double round_trip = Ms(t1 - t_send);
    if (rtt) rtt->push_back(round_trip);
    if (added) added->push_back(round_trip - r->tracker_ms());
    if (tracker) tracker->push_back(r->tracker_ms());
    if (in_daemon) in_daemon->push_back(r->latency_ms() - r->tracker_ms());
  }
  return (*stream)->Finish().ok();
}

struct BenchOptions {
  std::string stream_format = "bgr";
  bool track = true;
  int camera_nice = 0;
  int worker_nice = 0;
  bool worker_idle = false;
  int realtime = 0;
  std::string server;
  std::string dump;
  int realtime_pass = 10;
  bool queries_only = false;
  bool skip_if_denied = false;  // the real-time pass: SCHED_FIFO not permitted is not a failure
};

std::vector<cv::Mat> RenderFrames(int n, bool gray_frames, cv::Rect2f* init) {
  std::vector<cv::Mat> frames;
  auto seq = wingman::sequence::MakeBuiltinSynthetic(wingman::sequence::SyntheticLook::kDay);
  if (!seq.ok()) return frames;
  for (int i = 0; i < n; ++i) {
    cv::Mat f = *(*seq)->Frame(i);
    if (gray_frames) cv::cvtColor(f, f, cv::COLOR_BGR2GRAY);
    frames.push_back(f);
  }
  if (init != nullptr) *init = *(*seq)->GroundTruth(0);
  return frames;
}

// A camera process: streams session `id` until SIGTERM.
int CameraClient(char** args) {
  const std::string address = args[0], id = args[1];
  const double rate = std::atof(args[2]);
  const bool gray_frames = std::string(args[3]) == "gray", track = std::string(args[4]) == "1";
  const int nice_inc = std::atoi(args[5]), num_frames = std::atoi(args[6]);
  wingman::daemon::LeaveRealtime();  // a camera process of a --realtime bench runs at SCHED_OTHER
  if (nice_inc > 0 && setpriority(PRIO_PROCESS, 0, nice_inc) != 0) std::perror("setpriority");
  cv::Rect2f init;
  const std::vector<cv::Mat> frames = RenderFrames(num_frames, gray_frames, &init);
  if (!track) init = cv::Rect2f();
  wingman::ClientOptions co;
  co.address = address;
  auto camera = wingman::Client::Connect(co);
  if (!camera.ok()) return 1;
  for (;;) {
    if (!StreamOnce(**camera, id, frames, init, "raw", nullptr, nullptr, nullptr, nullptr, rate)) {
      std::fprintf(stderr, "camera process for %s: stream failed\n", id.c_str());
      return 1;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 9 && !std::strcmp(argv[1], "--camera-client")) return CameraClient(argv + 2);
  int num_frames = 200, num_queries = 2000, num_sessions = 4;
  double fps = 30.0;
  BenchOptions opt;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--fps")) fps = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--frames")) num_frames = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--queries")) num_queries = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--sessions")) num_sessions = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--stream")) opt.stream_format = argv[i + 1];
    if (!std::strcmp(argv[i], "--track")) opt.track = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--camera-nice")) opt.camera_nice = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--worker-nice")) opt.worker_nice = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--worker-idle")) opt.worker_idle = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--realtime")) opt.realtime = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--server")) opt.server = argv[i + 1];
    if (!std::strcmp(argv[i], "--dump")) opt.dump = argv[i + 1];
    if (!std::strcmp(argv[i], "--realtime-pass")) opt.realtime_pass = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--queries-only")) opt.queries_only = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--skip-if-denied")) opt.skip_if_denied = std::atoi(argv[i + 1]) != 0;
  }
  if (opt.stream_format != "bgr" && opt.stream_format != "gray") {
    std::fprintf(stderr, "--stream must be bgr or gray\n");
    return 2;
  }
  num_frames = std::clamp(num_frames, 10, 90);  // stay before the occlusion of the sequence
  wingman::daemon::SetLogLevel(wingman::daemon::LogLevel::kWarn);

  cv::Rect2f init;
  const std::vector<cv::Mat> bgr = RenderFrames(num_frames, false, &init);
  if (bgr.empty()) return 1;
  std::vector<cv::Mat> gray;
  for (const cv::Mat& f : bgr) {
    cv::Mat g;
    cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
    gray.push_back(g);
  }
  if (!opt.queries_only) std::printf("frames: %d x 640x480 (synthetic day), init %.0f,%.0f,%.0f,%.0f\n", num_frames,
              init.x, init.y, init.width, init.height);

  // Baseline: the tracker alone.
  if (!opt.queries_only) {
    wingman::kernels::BackendOptions bo;
    bo.kind = "cpu";
    auto tracker = wingman::Tracker::Create({}, std::shared_ptr<wingman::kernels::Backend>(
                                                    std::move(*wingman::kernels::CreateBackend(bo))));
    std::vector<double> t;
    for (int rep = 0; rep < 2; ++rep) {  // the first pass warms up
      t.clear();
      if (!(*tracker)->Init(bgr[0], init).ok()) return 1;
      for (int i = 1; i < num_frames; ++i) {
        const auto t0 = Clock::now();
        auto r = (*tracker)->Update(bgr[i]);
        t.push_back(Ms(Clock::now() - t0));
        if (!r.ok()) return 1;
      }
    }
    const Stats s = Summarize(t);
    std::printf("tracker alone (BGR8, in-process)         : median %7.3f ms  p99 %7.3f ms\n", s.median,
                s.p99);
  }

  // The server's threads and this one (the planner's queries) inherit the policy.
  if (opt.realtime != 0) {
    if (absl::Status s = wingman::daemon::EnterRealtime(opt.realtime); !s.ok()) {
      if (opt.skip_if_denied && absl::IsPermissionDenied(s)) {
        std::printf("  skipped: %s\n", std::string(s.message()).c_str());
        return 0;
      }
      std::fprintf(stderr, "--realtime: %s\n", std::string(s.message()).c_str());
      return 2;
    }
  }
  wingman::daemon::ServerOptions so;
  so.service.max_sessions = 2 * num_sessions + 2;  // the paced and the lockstep ones
  so.service.worker_nice = opt.worker_nice;
  so.service.worker_idle = opt.worker_idle;
  wingman::daemon::Server server(so);
  std::string server_address = opt.server;
  if (server_address.empty()) {
    const char* listen = std::getenv("WINGMAN_BENCH_LISTEN");  // e.g. unix:/tmp/wingmand.sock
    if (!server.Start(listen != nullptr ? listen : "127.0.0.1:0").ok()) return 1;
    server_address = server.address();
    std::printf("server: %s (in-process, worker nice +%d%s%s)\n", server_address.c_str(),
                opt.worker_nice, opt.worker_idle ? ", SCHED_IDLE" : "",
                opt.realtime != 0 ? (", daemon and queries SCHED_FIFO " + std::to_string(opt.realtime)).c_str() : "");
  } else {
    std::printf("server: %s (external)\n", server_address.c_str());
  }
  wingman::ClientOptions co;
  co.address = server_address;
  auto client = wingman::Client::Connect(co);
  if (!client.ok() || !(*client)->OpenSession(Request("bench")).ok()) return 1;

  struct Case {
    const char* name;
    const std::vector<cv::Mat>* frames;
    std::string encode;
  };
  for (const Case& c : {Case{"BGR8 raw (921 KB)", &bgr, "raw"}, Case{"GRAY8 raw (307 KB)", &gray, "raw"},
                        Case{"BGR8 as JPEG", &bgr, ".jpg"}}) {
    if (opt.queries_only) break;
    const std::string id = std::string("bench-") + c.encode + std::to_string(c.frames == &gray);
    if (!(*client)->OpenSession(Request(id)).ok()) return 1;
    std::vector<double> rtt, added, tracker, in_daemon;
    StreamOnce(**client, id, *c.frames, init, c.encode, nullptr, nullptr, nullptr);  // warm-up
    if (!StreamOnce(**client, id, *c.frames, init, c.encode, &rtt, &added, &tracker, &in_daemon)) {
      std::fprintf(stderr, "stream failed\n");
      return 1;
    }
    (*client)->CloseSession(id).IgnoreError();
    const Stats r = Summarize(rtt), a = Summarize(added), t = Summarize(tracker);
    std::printf("%-20s round trip  : median %7.3f ms  p99 %7.3f ms\n", c.name, r.median, r.p99);
    std::printf("%-20s tracker     : median %7.3f ms  p99 %7.3f ms\n", c.name, t.median, t.p99);
    const Stats d = Summarize(in_daemon);
    std::printf("%-20s in daemon   : median %7.3f ms  p99 %7.3f ms  (received -> sent, minus tracker)\n",
                c.name, d.median, d.p99);
    std::printf("%-20s ADDED       : median %7.3f ms  p99 %7.3f ms\n", c.name, a.median, a.p99);
  }

  // Queries while sessions stream, at a camera's rate and then as fast as they can. Each
  // session's frames come from its own camera process over its own connection, the queries from
  // this process's planner client, as in the deployment.
  std::printf("streams: %d camera processes, %s frames, %s, nice +%d\n", num_sessions,
              opt.stream_format == "gray" ? "GRAY8" : "BGR8", opt.track ? "tracking" : "no target",
              opt.camera_nice);
  bool failed = false;
  for (const double rate : {fps, 0.0}) {
    std::vector<std::string> ids;
    for (int s = 0; s < num_sessions; ++s) {
      ids.push_back("stream" + std::to_string(s) + (rate > 0.0 ? "paced" : ""));
      if (auto info = (*client)->OpenSession(Request(ids.back())); !info.ok()) {
        std::fprintf(stderr, "%s\n", std::string(info.status().message()).c_str());
        return 1;
      }
    }
    std::vector<pid_t> cameras;
    const std::string rate_s = std::to_string(rate), nice_s = std::to_string(opt.camera_nice),
                      frames_s = std::to_string(num_frames);
    for (const std::string& id : ids) {
      std::vector<const char*> child = {argv[0],        "--camera-client", server_address.c_str(),
                                        id.c_str(),     rate_s.c_str(),    opt.stream_format.c_str(),
                                        opt.track ? "1" : "0", nice_s.c_str(), frames_s.c_str(),
                                        nullptr};
      pid_t pid = 0;
      if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr,
                      const_cast<char* const*>(child.data()), environ) != 0) {
        std::fprintf(stderr, "cannot start a camera process\n");
        return 1;
      }
      cameras.push_back(pid);
    }
    auto planner = wingman::Client::Connect(co);
    if (!planner.ok()) return 1;
    // Wait until every session has processed frames (each camera process renders its own first).
    for (const std::string& id : ids) {
      for (int tries = 0; tries < 300; ++tries) {
        auto info = (*planner)->DescribeSession(id);
        if (info.ok() && info->frames_processed() > 2) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    std::vector<double> q;
    for (int i = 0; i < num_queries; ++i) {
      const auto t0 = Clock::now();
      auto rb = (*planner)->GetRangeBearing(ids[i % num_sessions]);
      q.push_back(Ms(Clock::now() - t0));
      // Without a target the answer is FAILED_PRECONDITION, still a full round trip.
      if (!rb.ok() && !(!opt.track && absl::IsFailedPrecondition(rb.status()))) {
        std::fprintf(stderr, "query failed: %s\n", std::string(rb.status().message()).c_str());
        failed = true;
        break;
      }
      // A planner asks at 10-50 Hz, not in a busy loop: 2 ms between queries.
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    for (pid_t pid : cameras) kill(pid, SIGTERM);
    for (pid_t pid : cameras) waitpid(pid, nullptr, 0);
    // The paced sessions stay open for the idle queries below.
    if (rate == 0.0) {
      for (const std::string& id : ids) (*client)->CloseSession(id).IgnoreError();
    }
    if (!opt.dump.empty()) {
      if (FILE* f = std::fopen((opt.dump + (rate > 0.0 ? ".paced" : ".lockstep")).c_str(), "w")) {
        for (double v : q) std::fprintf(f, "%.4f\n", v);
        std::fclose(f);
      }
    }
    const Stats qs = Summarize(q);
    std::printf("GetRangeBearing, %d sessions streaming %-11s: median %7.3f ms  p99 %7.3f ms  (%zu queries)\n",
                num_sessions, rate > 0.0 ? (std::to_string(static_cast<int>(rate)) + " fps").c_str() : "lockstep",
                qs.median, qs.p99, q.size());
  }
  std::vector<double> idle;
  for (int i = 0; i < num_queries; ++i) {
    const auto t0 = Clock::now();
    (*client)->GetRangeBearing("stream0paced").IgnoreError();
    idle.push_back(Ms(Clock::now() - t0));
  }
  const Stats is = Summarize(idle);
  std::printf("GetRangeBearing, idle server                        : median %7.3f ms  p99 %7.3f ms\n", is.median,
              is.p99);
  std::printf("machine: %u hardware threads\n", std::thread::hardware_concurrency());
  server.Shutdown();
  if (failed) return 1;
  if (opt.realtime == 0 && opt.server.empty() && opt.realtime_pass > 0) {
    // This process becomes the real-time pass (exec: nothing of the first pass stays behind,
    // no idle client channels or worker threads).
    const std::string priority = std::to_string(opt.realtime_pass), queries = std::to_string(num_queries),
                      sessions = std::to_string(num_sessions), frames = std::to_string(num_frames),
                      rate = std::to_string(fps), nice = std::to_string(opt.camera_nice);
    std::vector<const char*> child = {argv[0],          "--queries-only", "1",
                                      "--realtime",     priority.c_str(), "--worker-idle",
                                      "1",              "--queries",      queries.c_str(),
                                      "--sessions",     sessions.c_str(), "--frames",
                                      frames.c_str(),   "--fps",          rate.c_str(),
                                      "--stream",       opt.stream_format.c_str(),
                                      "--track",        opt.track ? "1" : "0",
                                      "--camera-nice",  nice.c_str(),     "--skip-if-denied",
                                      "1",              nullptr};
    std::printf("real-time deployment (wingmand --realtime_priority %d --worker_idle):\n",
                opt.realtime_pass);
    std::fflush(stdout);
    std::fflush(stderr);
    execv("/proc/self/exe", const_cast<char* const*>(child.data()));
    std::fprintf(stderr, "cannot start the real-time pass: %s\n", std::strerror(errno));
    return 1;
  }
  return 0;
}
