// wingman::Client: the small synchronous C++ client of wingmand that a planner or a camera
// process links. Every unary call has a deadline (ClientOptions::deadline); errors are
// absl::Status with the gRPC code and a message that starts with the call's name
// ("OpenSession: INVALID_ARGUMENT: ...").
//
//   auto client = wingman::Client::Connect({.address = "127.0.0.1:50151"});
//   auto info = (*client)->OpenSession(request);
//   auto stream = (*client)->StartTrack(info->session_id());
//   (*stream)->Send(wingman::MakeRawFrame(image, t_ns), 0, box);  // then Receive()
//   auto rb = (*client)->GetRangeBearing(info->session_id());
#ifndef WINGMAN_CLIENT_CLIENT_H_
#define WINGMAN_CLIENT_CLIENT_H_

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "wingman/v1/wingman.grpc.pb.h"

namespace wingman {

struct ClientOptions {
  std::string address = "127.0.0.1:50151";  // wingmand's --listen
  std::chrono::milliseconds deadline{5000};   // of every unary call
  // Of a whole Track or Watch stream; 0 = none (streams run until finished or cancelled).
  std::chrono::milliseconds stream_deadline{0};
  int max_message_bytes = 64 << 20;  // raw 1080p BGR frames are 6.2 MB
};

// A raw Frame message from an image: CV_8UC1 -> GRAY8, CV_8UC3 -> BGR8, CV_16UC1 -> GRAY16 (the
// rows are copied tightly packed). INVALID_ARGUMENT for other types or an empty image.
absl::StatusOr<wingman::v1::Frame> MakeRawFrame(const cv::Mat& image, int64_t timestamp_ns);
// An encoded Frame (".jpg" or ".png").
absl::StatusOr<wingman::v1::Frame> MakeEncodedFrame(const cv::Mat& image, const std::string& ext,
                                                    int64_t timestamp_ns);

// The status name of a TrackStatus in lower case ("tracking", "lost", ...).
std::string TrackStatusText(wingman::v1::TrackStatus status);

class Client {
 public:
  // Creates a channel to options.address (does not wait for the server).
  static absl::StatusOr<std::unique_ptr<Client>> Connect(const ClientOptions& options);

  absl::StatusOr<wingman::v1::SessionInfo> OpenSession(const wingman::v1::OpenSessionRequest& req);
  absl::Status CloseSession(const std::string& session_id);
  absl::StatusOr<std::vector<wingman::v1::SessionInfo>> ListSessions();
  absl::StatusOr<wingman::v1::SessionInfo> DescribeSession(const std::string& session_id);
  // Box in frame pixels of the next processed frame.
  absl::Status InitTarget(const std::string& session_id, const cv::Rect2f& box);
  absl::Status CancelTarget(const std::string& session_id);
  // The latest estimate (timestamp_ns 0) or the one nearest to a capture timestamp; with
  // max_age_s > 0 an older answer is FAILED_PRECONDITION.
  absl::StatusOr<wingman::v1::RangeBearing> GetRangeBearing(const std::string& session_id,
                                                            int64_t timestamp_ns = 0,
                                                            double max_age_s = 0.0);
  // Calls `on_update` for every pushed estimate until it returns false, the stream ends, or
  // `max_duration` (0 = no limit) passes. OK when stopped by the callback or the duration.
  absl::Status WatchRangeBearing(const std::string& session_id,
                                 const std::function<bool(const wingman::v1::RangeBearing&)>& on_update,
                                 std::chrono::milliseconds max_duration = std::chrono::milliseconds(0));
  absl::StatusOr<wingman::v1::FollowWaypoint> GetFollowWaypoint(
      const wingman::v1::GetFollowWaypointRequest& req);
  absl::StatusOr<wingman::v1::SessionMetrics> GetSessionMetrics(const std::string& session_id);
  // grpc.health.v1 Check: true when SERVING. `service` "" = the whole server.
  absl::StatusOr<bool> Health(const std::string& service = "");

  // A Track stream: Send frames, Receive one response per frame, in order.
  class TrackStream {
   public:
    ~TrackStream();
    // Sends one frame (with an optional init box for this very frame). FAILED_PRECONDITION after
    // Finish; UNAVAILABLE when the stream is broken (Finish then gives the server's status).
    absl::Status Send(wingman::v1::Frame frame, uint64_t sequence = 0,
                      std::optional<cv::Rect2f> init_box = std::nullopt);
    // The next response; OUT_OF_RANGE when the stream has ended (Finish gives why).
    absl::StatusOr<wingman::v1::TrackResponse> Receive();
    // Half-closes, reads and discards remaining responses into `rest` (if given), and returns
    // the stream's final status.
    absl::Status Finish(std::vector<wingman::v1::TrackResponse>* rest = nullptr);
    // Cancels the stream from the client side.
    void Cancel();

   private:
    friend class Client;
    TrackStream() = default;
    std::string session_id_;
    bool first_ = true;
    bool writes_done_ = false;
    bool finished_ = false;
    grpc::ClientContext ctx_;
    std::unique_ptr<grpc::ClientReaderWriter<wingman::v1::TrackRequest, wingman::v1::TrackResponse>>
        stream_;
  };
  absl::StatusOr<std::unique_ptr<TrackStream>> StartTrack(const std::string& session_id);

  const ClientOptions& options() const { return options_; }

 private:
  explicit Client(ClientOptions options, std::shared_ptr<grpc::Channel> channel);
  void SetDeadline(grpc::ClientContext* ctx) const;

  const ClientOptions options_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<wingman::v1::Wingman::Stub> stub_;
  std::unique_ptr<grpc::health::v1::Health::Stub> health_;
};

}  // namespace wingman

#endif  // WINGMAN_CLIENT_CLIENT_H_
