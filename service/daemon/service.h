// The wingman.v1.Wingman service of wingmand: the RPC handlers and the session registry. The
// handlers translate between the API and the sessions (session.h) and map every error to a
// grpc::Status through ToGrpc (convert.h); the core never sees gRPC.
#ifndef WINGMAN_SERVICE_DAEMON_SERVICE_H_
#define WINGMAN_SERVICE_DAEMON_SERVICE_H_

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "service/daemon/session.h"
#include "wingman/v1/wingman.grpc.pb.h"

namespace wingman::daemon {

// Limits and defaults of the daemon.
struct ServiceOptions {
  int max_sessions = 16;                        // open sessions at once
  int64_t max_frame_pixels = 4096LL * 4096LL;   // width x height of a session's frames
  std::string backend = "auto";                 // used when a session does not choose
  int worker_nice = 0;  // SessionConfig::worker_nice of every session
  bool worker_idle = false;  // SessionConfig::worker_idle of every session
  // Sessions share one backend per backend kind, their trackers' steps merged into calls over
  // several frames (kernels/batching.h: one submission for every camera on a GPU); each step
  // waits at most batch_wait for the others'.
  bool share_backend = false;
  std::chrono::microseconds batch_wait{2000};
};

class WingmanService final : public wingman::v1::Wingman::Service {
 public:
  explicit WingmanService(ServiceOptions options) : options_(std::move(options)) {}
  ~WingmanService() override;

  grpc::Status OpenSession(grpc::ServerContext* ctx, const wingman::v1::OpenSessionRequest* req,
                           wingman::v1::SessionInfo* resp) override;
  grpc::Status CloseSession(grpc::ServerContext* ctx, const wingman::v1::CloseSessionRequest* req,
                            wingman::v1::CloseSessionResponse* resp) override;
  grpc::Status ListSessions(grpc::ServerContext* ctx, const wingman::v1::ListSessionsRequest* req,
                            wingman::v1::ListSessionsResponse* resp) override;
  grpc::Status DescribeSession(grpc::ServerContext* ctx,
                               const wingman::v1::DescribeSessionRequest* req,
                               wingman::v1::SessionInfo* resp) override;
  grpc::Status Track(grpc::ServerContext* ctx,
                     grpc::ServerReaderWriter<wingman::v1::TrackResponse,
                                              wingman::v1::TrackRequest>* stream) override;
  grpc::Status InitTarget(grpc::ServerContext* ctx, const wingman::v1::InitTargetRequest* req,
                          wingman::v1::InitTargetResponse* resp) override;
  grpc::Status CancelTarget(grpc::ServerContext* ctx, const wingman::v1::CancelTargetRequest* req,
                            wingman::v1::CancelTargetResponse* resp) override;
  grpc::Status GetRangeBearing(grpc::ServerContext* ctx,
                               const wingman::v1::GetRangeBearingRequest* req,
                               wingman::v1::RangeBearing* resp) override;
  grpc::Status WatchRangeBearing(grpc::ServerContext* ctx,
                                 const wingman::v1::WatchRangeBearingRequest* req,
                                 grpc::ServerWriter<wingman::v1::RangeBearing>* writer) override;
  grpc::Status GetFollowWaypoint(grpc::ServerContext* ctx,
                                 const wingman::v1::GetFollowWaypointRequest* req,
                                 wingman::v1::FollowWaypoint* resp) override;
  grpc::Status GetSessionMetrics(grpc::ServerContext* ctx,
                                 const wingman::v1::GetSessionMetricsRequest* req,
                                 wingman::v1::SessionMetrics* resp) override;

  // Shutdown, step 1: refuses new sessions and streams, then lets every session finish its
  // queued frames (up to `timeout`).
  void Drain(std::chrono::milliseconds timeout);
  // Shutdown, step 2: closes every session (their streams end).
  void CloseAll();

  // Number of open sessions.
  int session_count() const;

 private:
  absl::StatusOr<std::shared_ptr<Session>> Find(const std::string& id) const;
  absl::StatusOr<SessionConfig> Resolve(const wingman::v1::OpenSessionRequest& req) const;
  absl::StatusOr<CameraSetup> ResolveSecondCamera(const wingman::v1::SecondCamera& req,
                                                  wingman::v1::CameraType primary) const;
  // INVALID_ARGUMENT / RESOURCE_EXHAUSTED for an image size the daemon does not take.
  absl::Status CheckImageSize(cv::Size size) const;

  // The shared backend of `kind` (share_backend), made on first use and again after a device
  // failure (mu_ held).
  absl::StatusOr<std::shared_ptr<kernels::BackendGroup>> SharedBackendLocked(
      const std::string& kind);

  const ServiceOptions options_;
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::map<std::string, std::shared_ptr<kernels::BackendGroup>> backend_groups_;
  uint64_t next_id_ = 1;
  bool draining_ = false;
};

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_SERVICE_H_
