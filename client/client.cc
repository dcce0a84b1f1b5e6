// wingman::Client (client.h).
#include "client/client.h"

#include <cstring>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"

namespace wingman {
namespace {

namespace v1 = wingman::v1;

absl::Status FromGrpc(const char* call, const grpc::Status& s) {
  if (s.ok()) return absl::OkStatus();
  const auto code = static_cast<absl::StatusCode>(s.error_code());
  return absl::Status(code, absl::StrCat(call, ": ", absl::StatusCodeToString(code), ": ",
                                         s.error_message()));
}

}  // namespace

absl::StatusOr<v1::Frame> MakeRawFrame(const cv::Mat& image, int64_t timestamp_ns) {
  v1::Frame f;
  switch (image.type()) {
    case CV_8UC1:
      f.set_format(v1::PIXEL_FORMAT_GRAY8);
      break;
    case CV_8UC3:
      f.set_format(v1::PIXEL_FORMAT_BGR8);
      break;
    case CV_16UC1:
      f.set_format(v1::PIXEL_FORMAT_GRAY16);
      break;
    default:
      return absl::InvalidArgumentError("MakeRawFrame: image must be CV_8UC1, CV_8UC3 or CV_16UC1");
  }
  if (image.empty()) return absl::InvalidArgumentError("MakeRawFrame: empty image");
  const size_t row = image.cols * image.elemSize();
  f.set_width(image.cols);
  f.set_height(image.rows);
  f.set_stride_bytes(static_cast<uint32_t>(row));
  f.set_timestamp_ns(timestamp_ns);
  std::string* data = f.mutable_data();
  data->resize(row * image.rows);
  for (int r = 0; r < image.rows; ++r) std::memcpy(&(*data)[r * row], image.ptr(r), row);
  return f;
}

absl::StatusOr<v1::Frame> MakeEncodedFrame(const cv::Mat& image, const std::string& ext,
                                           int64_t timestamp_ns) {
  v1::Frame f;
  if (ext == ".jpg" || ext == ".jpeg") {
    f.set_format(v1::PIXEL_FORMAT_JPEG);
  } else if (ext == ".png") {
    f.set_format(v1::PIXEL_FORMAT_PNG);
  } else {
    return absl::InvalidArgumentError(absl::StrCat("MakeEncodedFrame: unknown extension '", ext, "'"));
  }
  std::vector<uchar> buf;
  try {
    if (!cv::imencode(ext, image, buf)) return absl::InternalError("MakeEncodedFrame: encoding failed");
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("MakeEncodedFrame: ", e.what()));
  }
  f.set_width(image.cols);
  f.set_height(image.rows);
  f.set_timestamp_ns(timestamp_ns);
  f.set_data(reinterpret_cast<const char*>(buf.data()), buf.size());
  return f;
}

std::string TrackStatusText(v1::TrackStatus status) {
  switch (status) {
    case v1::TRACK_STATUS_TRACKING:
      return "tracking";
    case v1::TRACK_STATUS_UNCERTAIN:
      return "uncertain";
    case v1::TRACK_STATUS_LOST:
      return "lost";
    case v1::TRACK_STATUS_NO_TARGET:
      return "no_target";
    case v1::TRACK_STATUS_INITIALIZED:
      return "initialized";
    case v1::TRACK_STATUS_DROPPED:
      return "dropped";
    case v1::TRACK_STATUS_REDETECTING:
      return "redetecting";
    case v1::TRACK_STATUS_ABSENT:
      return "absent";
    case v1::TRACK_STATUS_SEARCHING:
      return "searching";
    case v1::TRACK_STATUS_STANDBY:
      return "standby";
    default:
      return "unspecified";
  }
}

absl::StatusOr<std::unique_ptr<Client>> Client::Connect(const ClientOptions& options) {
  if (options.address.empty()) return absl::InvalidArgumentError("Connect: empty address");
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  args.SetMaxSendMessageSize(options.max_message_bytes);
  // Every Client gets its own connection. gRPC otherwise shares one TCP connection among all
  // channels of a process to the same address, and a planner's small queries would then queue
  // behind a camera's megabyte frames on it (head-of-line blocking: 15-20 ms p99 measured).
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto channel =
      grpc::CreateCustomChannel(options.address, grpc::InsecureChannelCredentials(), args);
  if (channel == nullptr) {
    return absl::InvalidArgumentError(absl::StrCat("Connect: bad address '", options.address, "'"));
  }
  return std::unique_ptr<Client>(new Client(options, std::move(channel)));
}

Client::Client(ClientOptions options, std::shared_ptr<grpc::Channel> channel)
    : options_(std::move(options)),
      channel_(std::move(channel)),
      stub_(v1::Wingman::NewStub(channel_)),
      health_(grpc::health::v1::Health::NewStub(channel_)) {}

void Client::SetDeadline(grpc::ClientContext* ctx) const {
  ctx->set_deadline(std::chrono::system_clock::now() + options_.deadline);
}

absl::StatusOr<v1::SessionInfo> Client::OpenSession(const v1::OpenSessionRequest& req) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::SessionInfo resp;
  if (auto s = FromGrpc("OpenSession", stub_->OpenSession(&ctx, req, &resp)); !s.ok()) return s;
  return resp;
}

absl::Status Client::CloseSession(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::CloseSessionRequest req;
  req.set_session_id(session_id);
  v1::CloseSessionResponse resp;
  return FromGrpc("CloseSession", stub_->CloseSession(&ctx, req, &resp));
}

absl::StatusOr<std::vector<v1::SessionInfo>> Client::ListSessions() {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::ListSessionsResponse resp;
  if (auto s = FromGrpc("ListSessions", stub_->ListSessions(&ctx, {}, &resp)); !s.ok()) return s;
  return std::vector<v1::SessionInfo>(resp.sessions().begin(), resp.sessions().end());
}

absl::StatusOr<v1::SessionInfo> Client::DescribeSession(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::DescribeSessionRequest req;
  req.set_session_id(session_id);
  v1::SessionInfo resp;
  if (auto s = FromGrpc("DescribeSession", stub_->DescribeSession(&ctx, req, &resp)); !s.ok()) {
    return s;
  }
  return resp;
}

absl::Status Client::InitTarget(const std::string& session_id, const cv::Rect2f& box) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::InitTargetRequest req;
  req.set_session_id(session_id);
  req.mutable_box()->set_x(box.x);
  req.mutable_box()->set_y(box.y);
  req.mutable_box()->set_w(box.width);
  req.mutable_box()->set_h(box.height);
  v1::InitTargetResponse resp;
  return FromGrpc("InitTarget", stub_->InitTarget(&ctx, req, &resp));
}

absl::Status Client::CancelTarget(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::CancelTargetRequest req;
  req.set_session_id(session_id);
  v1::CancelTargetResponse resp;
  return FromGrpc("CancelTarget", stub_->CancelTarget(&ctx, req, &resp));
}

absl::StatusOr<v1::RangeBearing> Client::GetRangeBearing(const std::string& session_id,
                                                         int64_t timestamp_ns, double max_age_s) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::GetRangeBearingRequest req;
  req.set_session_id(session_id);
  req.set_timestamp_ns(timestamp_ns);
  req.set_max_age_s(max_age_s);
  v1::RangeBearing resp;
  if (auto s = FromGrpc("GetRangeBearing", stub_->GetRangeBearing(&ctx, req, &resp)); !s.ok()) {
    return s;
  }
  return resp;
}

absl::Status Client::WatchRangeBearing(
    const std::string& session_id, const std::function<bool(const v1::RangeBearing&)>& on_update,
    std::chrono::milliseconds max_duration) {
  grpc::ClientContext ctx;
  std::chrono::milliseconds limit = max_duration;
  if (options_.stream_deadline.count() > 0 &&
      (limit.count() == 0 || options_.stream_deadline < limit)) {
    limit = options_.stream_deadline;
  }
  if (limit.count() > 0) ctx.set_deadline(std::chrono::system_clock::now() + limit);
  v1::WatchRangeBearingRequest req;
  req.set_session_id(session_id);
  auto reader = stub_->WatchRangeBearing(&ctx, req);
  v1::RangeBearing rb;
  bool stopped = false;
  while (reader->Read(&rb)) {
    if (!on_update(rb)) {
      stopped = true;
      ctx.TryCancel();
      break;
    }
  }
  const grpc::Status s = reader->Finish();
  if (stopped) return absl::OkStatus();
  if (s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED && max_duration.count() > 0 &&
      limit == max_duration) {
    return absl::OkStatus();
  }
  return FromGrpc("WatchRangeBearing", s);
}

absl::StatusOr<v1::FollowWaypoint> Client::GetFollowWaypoint(
    const v1::GetFollowWaypointRequest& req) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::FollowWaypoint resp;
  if (auto s = FromGrpc("GetFollowWaypoint", stub_->GetFollowWaypoint(&ctx, req, &resp)); !s.ok()) {
    return s;
  }
  return resp;
}

absl::StatusOr<v1::SessionMetrics> Client::GetSessionMetrics(const std::string& session_id) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  v1::GetSessionMetricsRequest req;
  req.set_session_id(session_id);
  v1::SessionMetrics resp;
  if (auto s = FromGrpc("GetSessionMetrics", stub_->GetSessionMetrics(&ctx, req, &resp)); !s.ok()) {
    return s;
  }
  return resp;
}

absl::StatusOr<bool> Client::Health(const std::string& service) {
  grpc::ClientContext ctx;
  SetDeadline(&ctx);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  if (auto s = FromGrpc("Health", health_->Check(&ctx, req, &resp)); !s.ok()) return s;
  return resp.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

absl::StatusOr<std::unique_ptr<Client::TrackStream>> Client::StartTrack(
    const std::string& session_id) {
  if (session_id.empty()) return absl::InvalidArgumentError("StartTrack: empty session_id");
  std::unique_ptr<TrackStream> t(new TrackStream());
  t->session_id_ = session_id;
  if (options_.stream_deadline.count() > 0) {
    t->ctx_.set_deadline(std::chrono::system_clock::now() + options_.stream_deadline);
  }
  t->stream_ = stub_->Track(&t->ctx_);
  if (t->stream_ == nullptr) return absl::UnavailableError("StartTrack: could not start the stream");
  return t;
}

Client::TrackStream::~TrackStream() {
  if (!finished_) {
    ctx_.TryCancel();
    stream_->Finish().ok();
  }
}

absl::Status Client::TrackStream::Send(v1::Frame frame, uint64_t sequence,
                                       std::optional<cv::Rect2f> init_box) {
  if (writes_done_ || finished_) return absl::FailedPreconditionError("Track: stream finished");
  v1::TrackRequest req;
  if (first_) req.set_session_id(session_id_);
  first_ = false;
  *req.mutable_frame() = std::move(frame);
  req.set_sequence(sequence);
  if (init_box) {
    req.mutable_init_box()->set_x(init_box->x);
    req.mutable_init_box()->set_y(init_box->y);
    req.mutable_init_box()->set_w(init_box->width);
    req.mutable_init_box()->set_h(init_box->height);
  }
  if (!stream_->Write(req)) {
    return absl::UnavailableError("Track: the stream is broken (Finish gives the server's status)");
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::TrackResponse> Client::TrackStream::Receive() {
  if (finished_) return absl::OutOfRangeError("Track: stream finished");
  v1::TrackResponse resp;
  if (!stream_->Read(&resp)) return absl::OutOfRangeError("Track: stream ended");
  return resp;
}

absl::Status Client::TrackStream::Finish(std::vector<v1::TrackResponse>* rest) {
  if (finished_) return absl::FailedPreconditionError("Track: Finish called twice");
  if (!writes_done_) {
    stream_->WritesDone();
    writes_done_ = true;
  }
  v1::TrackResponse resp;
  while (stream_->Read(&resp)) {
    if (rest != nullptr) rest->push_back(resp);
  }
  finished_ = true;
  return FromGrpc("Track", stream_->Finish());
}

void Client::TrackStream::Cancel() { ctx_.TryCancel(); }

}  // namespace wingman
