// RPC handlers of wingman.v1.Wingman (service.h).
#include "service/daemon/service.h"

#include <cmath>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "service/daemon/camera_select.h"
#include "service/daemon/convert.h"
#include "service/daemon/log.h"

namespace wingman::daemon {
namespace {

using grpc::ServerContext;
using grpc::Status;
namespace v1 = wingman::v1;

bool ValidId(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) return false;
  }
  return true;
}

// Writes a Track stream's responses; the worker calls Write, Close calls Cancel.
class StreamSink final : public ResultSink {
 public:
  StreamSink(ServerContext* ctx, grpc::ServerReaderWriter<v1::TrackResponse, v1::TrackRequest>* s)
      : ctx_(ctx), stream_(s) {}
  bool Write(const v1::TrackResponse& response) override { return stream_->Write(response); }
  void Cancel() override { ctx_->TryCancel(); }

 private:
  ServerContext* ctx_;
  grpc::ServerReaderWriter<v1::TrackResponse, v1::TrackRequest>* stream_;
};

}  // namespace

WingmanService::~WingmanService() { CloseAll(); }

absl::StatusOr<std::shared_ptr<kernels::BackendGroup>> WingmanService::SharedBackendLocked(
    const std::string& kind) {
  auto it = backend_groups_.find(kind);
  if (it != backend_groups_.end() && !it->second->failed()) return it->second;
  auto backend = CreateSessionBackend(kind);
  if (!backend.ok()) return backend.status();
  kernels::BackendGroupOptions go;
  go.max_wait = options_.batch_wait;
  auto group = kernels::BackendGroup::Create(*std::move(backend), go);
  Log(LogLevel::kInfo, "shared_backend",
      {{"kind", kind},
       {"backend", std::string(group->backend_name())},
       {"batch_wait_us", absl::StrCat(options_.batch_wait.count())}});
  // Sessions on a failed group keep it (and fail); new sessions get this one.
  backend_groups_[kind] = group;
  return group;
}

absl::StatusOr<std::shared_ptr<Session>> WingmanService::Find(const std::string& id) const {
  if (id.empty()) return absl::InvalidArgumentError("session_id is required");
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) {
    return absl::NotFoundError(absl::StrCat("unknown session '", id, "'"));
  }
  return it->second;
}

absl::Status WingmanService::CheckImageSize(cv::Size size) const {
  if (size.width < 16 || size.height < 16) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", size.width, "x", size.height,
                                                   ": each side must be >= 16 pixels"));
  }
  if (static_cast<int64_t>(size.width) * size.height > options_.max_frame_pixels) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "image size ", size.width, "x", size.height, " exceeds --max-frame-pixels ",
        options_.max_frame_pixels));
  }
  return absl::OkStatus();
}

absl::StatusOr<CameraSetup> WingmanService::ResolveSecondCamera(const v1::SecondCamera& req,
                                                                v1::CameraType primary) const {
  auto bad = [](const absl::Status& s) {
    return absl::Status(s.code(), absl::StrCat("second_camera: ", s.message()));
  };
  CameraSetup c;
  if (req.camera_type() != v1::CAMERA_TYPE_DAY && req.camera_type() != v1::CAMERA_TYPE_THERMAL) {
    return bad(absl::InvalidArgumentError("camera_type must be DAY or THERMAL"));
  }
  if (req.camera_type() == primary) {
    return bad(absl::InvalidArgumentError(
        "camera_type must differ from the session's camera_type (one day, one thermal camera)"));
  }
  c.type = req.camera_type();
  switch (req.calibration_case()) {
    case v1::SecondCamera::kIntrinsics:
      c.camera = ToCameraModel(req.intrinsics());
      break;
    case v1::SecondCamera::kCalibrationFile: {
      auto cal = geometry::LoadCalibration(req.calibration_file());
      if (!cal.ok()) return bad(absl::InvalidArgumentError(std::string(cal.status().message())));
      c.camera = cal->camera;
      if (cal->has_camera_to_body) c.camera_to_body = cal->camera_to_body;
      break;
    }
    default:
      return bad(absl::InvalidArgumentError("intrinsics or calibration_file is required"));
  }
  if (req.image_width() != 0 || req.image_height() != 0) {
    const cv::Size size(static_cast<int>(std::min<uint32_t>(req.image_width(), 1u << 30)),
                        static_cast<int>(std::min<uint32_t>(req.image_height(), 1u << 30)));
    if (c.camera.image_size.area() > 0 && c.camera.image_size != size) {
      return bad(absl::InvalidArgumentError(absl::StrCat(
          "image size ", size.width, "x", size.height, " differs from the calibration file's ",
          c.camera.image_size.width, "x", c.camera.image_size.height)));
    }
    c.camera.image_size = size;
  }
  if (absl::Status s = CheckImageSize(c.camera.image_size); !s.ok()) return bad(s);
  if (absl::Status s = c.camera.Validate(); !s.ok()) return bad(s);
  if (req.has_camera_to_body()) {
    auto t = ToTransform(req.camera_to_body());
    if (!t.ok()) return bad(t.status());
    c.camera_to_body = *t;
  }
  return c;
}

absl::StatusOr<SessionConfig> WingmanService::Resolve(const v1::OpenSessionRequest& req) const {
  SessionConfig c;
  std::optional<geometry::Calibration> file;
  switch (req.calibration_case()) {
    case v1::OpenSessionRequest::kIntrinsics:
      c.camera = ToCameraModel(req.intrinsics());
      break;
    case v1::OpenSessionRequest::kCalibrationFile: {
      auto cal = geometry::LoadCalibration(req.calibration_file());
      if (!cal.ok()) return absl::InvalidArgumentError(std::string(cal.status().message()));
      c.camera = cal->camera;
      file = *std::move(cal);
      break;
    }
    default:
      return absl::InvalidArgumentError("intrinsics or calibration_file is required");
  }
  if (req.image_width() != 0 || req.image_height() != 0) {
    const cv::Size size(static_cast<int>(std::min<uint32_t>(req.image_width(), 1u << 30)),
                        static_cast<int>(std::min<uint32_t>(req.image_height(), 1u << 30)));
    if (c.camera.image_size.area() > 0 && c.camera.image_size != size) {
      return absl::InvalidArgumentError(absl::StrCat(
          "image size ", size.width, "x", size.height, " differs from the calibration file's ",
          c.camera.image_size.width, "x", c.camera.image_size.height));
    }
    c.camera.image_size = size;
  }
  if (!req.source().empty()) {
    if (req.has_second_camera()) {
      return absl::InvalidArgumentError("a session with a source has one camera (no second_camera)");
    }
    auto source = FrameSource::Open(req.source());
    if (!source.ok()) return source.status();
    c.source = std::shared_ptr<FrameSource>(*std::move(source));
    if (c.camera.image_size.area() == 0) {
      c.camera.image_size = c.source->size();
    } else if (c.camera.image_size != c.source->size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "source '", req.source(), "' has ", c.source->size().width, "x", c.source->size().height,
          " frames; the session's image size is ", c.camera.image_size.width, "x",
          c.camera.image_size.height));
    }
    if (req.has_source_fps()) {
      if (!(req.source_fps() > 0.0 && req.source_fps() <= 1000.0)) {
        return absl::InvalidArgumentError(
            absl::StrCat("source_fps = ", req.source_fps(), " must be in (0, 1000]"));
      }
      c.source_fps = req.source_fps();
    }
  } else if (req.has_source_fps() || req.has_source_init_box()) {
    return absl::InvalidArgumentError("source_fps and source_init_box need a source");
  }
  if (!req.detector_model_file().empty() && !req.detector_model().empty()) {
    return absl::InvalidArgumentError("give detector_model_file or detector_model, not both");
  }
  if (!req.detector_model_file().empty() || !req.detector_model().empty()) {
    auto model = req.detector_model_file().empty()
                     ? ParseDetectorModel(req.detector_model(), "detector_model")
                     : ReadDetectorModel(req.detector_model_file());
    if (!model.ok()) return model.status();
    c.detector = std::make_shared<const DetectorModel>(*std::move(model));
  }
  if (absl::Status s = CheckImageSize(c.camera.image_size); !s.ok()) return s;
  if (absl::Status s = c.camera.Validate(); !s.ok()) return s;
  if (req.has_source_init_box()) {
    auto box = ToBox(req.source_init_box(), c.camera.image_size);
    if (!box.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("source_init_box: ", box.status().message()));
    }
    c.source_init = *box;
  }
  // The target size from the calibration file when the request gives none; the size reference
  // then defaults to the area scale if the file gives the target's width and height
  // (geometry::DefaultSizeReference), else (and for an inline size) to the larger side.
  const bool size_from_file = req.target_size_m() == 0.0 && file;
  auto reference = ToSizeReference(req.geometry(), size_from_file
                                                       ? geometry::DefaultSizeReference(*file)
                                                       : geometry::SizeReference::kLargerSide);
  if (!reference.ok()) return reference.status();
  const double target = size_from_file ? geometry::CalibrationTargetSize(*file, *reference)
                                       : req.target_size_m();
  if (target == 0.0) {
    return absl::InvalidArgumentError(
        "target_size_m is required (> 0, metres) when the calibration does not give it");
  }
  auto rb = ToRangeBearingOptions(req.geometry(), target, *reference);
  if (!rb.ok()) return rb.status();
  c.range_bearing = *rb;
  if (req.has_camera_to_body()) {
    auto t = ToTransform(req.camera_to_body());
    if (!t.ok()) return t.status();
    c.camera_to_body = *t;
  } else if (file && file->has_camera_to_body) {
    c.camera_to_body = file->camera_to_body;
  }
  auto follow = ToFollowOptions(req.follow());
  if (!follow.ok()) return follow.status();
  c.follow = *follow;
  auto tracker = ToTrackerOptions(req.tracker());
  if (!tracker.ok()) return tracker.status();
  c.tracker = *tracker;
  switch (req.backend()) {
    case v1::BACKEND_UNSPECIFIED:
      c.backend = options_.backend;
      break;
    case v1::BACKEND_AUTO:
      c.backend = "auto";
      break;
    case v1::BACKEND_CPU:
      c.backend = "cpu";
      break;
    case v1::BACKEND_VULKAN:
      c.backend = "vulkan";
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("backend ", static_cast<int>(req.backend()), " unknown"));
  }
  c.worker_nice = options_.worker_nice;
  c.worker_idle = options_.worker_idle;
  c.camera_type = req.camera_type() == v1::CAMERA_TYPE_THERMAL ? v1::CAMERA_TYPE_THERMAL
                                                                : v1::CAMERA_TYPE_DAY;
  if (req.has_second_camera()) {
    auto second = ResolveSecondCamera(req.second_camera(), c.camera_type);
    if (!second.ok()) return second.status();
    c.second_camera = *std::move(second);
    const v1::CameraSelection& sel = req.camera_selection();
    if (sel.has_dark_threshold()) c.selection.dark_threshold = sel.dark_threshold();
    if (sel.has_bright_threshold()) c.selection.bright_threshold = sel.bright_threshold();
    if (sel.has_hold_frames()) {
      c.selection.hold_frames = static_cast<int>(std::min<uint32_t>(sel.hold_frames(), 1u << 30));
    }
    if (absl::Status s = c.selection.Validate(); !s.ok()) return s;
  } else if (req.has_camera_selection()) {
    return absl::InvalidArgumentError("camera_selection needs a second_camera");
  }
  if (req.has_queue_capacity()) {
    if (req.queue_capacity() < 1 || req.queue_capacity() > 64) {
      return absl::InvalidArgumentError(
          absl::StrCat("queue_capacity = ", req.queue_capacity(), " must be in [1, 64]"));
    }
    c.queue_capacity = static_cast<int>(req.queue_capacity());
  }
  return c;
}

Status WingmanService::OpenSession(ServerContext*, const v1::OpenSessionRequest* req,
                                   v1::SessionInfo* resp) {
  if (!req->session_id().empty() && !ValidId(req->session_id())) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("session_id '", req->session_id(),
                     "': use at most 64 letters, digits, '-', '_' or '.'")));
  }
  auto config = Resolve(*req);
  if (!config.ok()) {
    Log(LogLevel::kInfo, "open_rejected", {{"error", std::string(config.status().message())}});
    return ToGrpc(config.status());
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (draining_) return ToGrpc(absl::UnavailableError("wingmand is shutting down"));
  if (static_cast<int>(sessions_.size()) >= options_.max_sessions) {
    return ToGrpc(absl::ResourceExhaustedError(absl::StrCat(
        "too many sessions: ", sessions_.size(), " open, --max-sessions is ", options_.max_sessions)));
  }
  std::string id = req->session_id();
  if (id.empty()) {
    do {
      id = absl::StrCat("s", next_id_++);
    } while (sessions_.count(id) != 0);
  } else if (sessions_.count(id) != 0) {
    return ToGrpc(absl::AlreadyExistsError(absl::StrCat("session '", id, "' already exists")));
  }
  config->id = id;
  if (options_.share_backend) {
    auto group = SharedBackendLocked(config->backend);
    if (!group.ok()) return ToGrpc(group.status());
    config->backend_group = *group;
  }
  auto session = Session::Create(*std::move(config));
  if (!session.ok()) return ToGrpc(session.status());
  sessions_[id] = *session;
  *resp = (*session)->Info();
  Log(LogLevel::kInfo, "session_open",
      {{"session", id},
       {"image", absl::StrCat(resp->image_width(), "x", resp->image_height())},
       {"backend", resp->backend()},
       {"target_size_m", absl::StrCat(resp->target_size_m())},
       {"size_reference", wingman::v1::SizeReference_Name(resp->size_reference())}});
  return Status::OK;
}

Status WingmanService::CloseSession(ServerContext*, const v1::CloseSessionRequest* req,
                                    v1::CloseSessionResponse*) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(req->session_id());
    if (it == sessions_.end()) {
      return ToGrpc(absl::NotFoundError(absl::StrCat("unknown session '", req->session_id(), "'")));
    }
    session = it->second;
    sessions_.erase(it);
  }
  session->Close();
  Log(LogLevel::kInfo, "session_close", {{"session", req->session_id()}});
  return Status::OK;
}

Status WingmanService::ListSessions(ServerContext*, const v1::ListSessionsRequest*,
                                    v1::ListSessionsResponse* resp) {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [id, s] : sessions_) all.push_back(s);
  }
  for (auto& s : all) *resp->add_sessions() = s->Info();
  return Status::OK;
}

Status WingmanService::DescribeSession(ServerContext*, const v1::DescribeSessionRequest* req,
                                       v1::SessionInfo* resp) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  *resp = (*s)->Info();
  return Status::OK;
}

Status WingmanService::Track(
    ServerContext* ctx, grpc::ServerReaderWriter<v1::TrackResponse, v1::TrackRequest>* stream) {
  v1::TrackRequest req;
  if (!stream->Read(&req)) return Status::OK;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (draining_) return ToGrpc(absl::UnavailableError("wingmand is shutting down"));
  }
  if (req.session_id().empty()) {
    return ToGrpc(absl::InvalidArgumentError("the first TrackRequest must name session_id"));
  }
  auto found = Find(req.session_id());
  if (!found.ok()) return ToGrpc(found.status());
  std::shared_ptr<Session> session = *found;
  const std::string id = session->id();
  StreamSink sink(ctx, stream);
  if (absl::Status s = session->Attach(&sink); !s.ok()) return ToGrpc(s);
  Log(LogLevel::kDebug, "track_start", {{"session", id}, {"peer", ctx->peer()}});
  absl::Status result;
  do {
    const Clock::time_point received = Clock::now();
    if (!req.session_id().empty() && req.session_id() != id) {
      result = absl::InvalidArgumentError(absl::StrCat(
          "TrackRequest names session '", req.session_id(), "' on a stream of '", id, "'"));
      break;
    }
    if (!req.has_frame()) {
      result = absl::InvalidArgumentError("TrackRequest without a frame");
      break;
    }
    auto camera = session->CameraIndex(req.frame().camera());
    if (!camera.ok()) {
      result = camera.status();
      break;
    }
    const cv::Size size = session->camera_model(*camera).image_size;
    auto decoded = DecodeFrame(req.mutable_frame(), size);
    if (!decoded.ok()) {
      result = decoded.status();
      break;
    }
    if (absl::Status s = session->CheckFrameType(decoded->image, *camera); !s.ok()) {
      result = s;
      break;
    }
    PendingFrame pf;
    pf.camera = *camera;
    if (req.has_init_box()) {
      auto box = ToBox(req.init_box(), size);
      if (!box.ok()) {
        result = absl::InvalidArgumentError(absl::StrCat("init_box: ", box.status().message()));
        break;
      }
      pf.init_box = *box;
    }
    pf.frame = *std::move(decoded);
    pf.sequence = req.sequence();
    pf.timestamp_ns = req.frame().timestamp_ns();
    pf.received = received;
    session->Push(std::move(pf));
  } while (!session->closed() && stream->Read(&req));

  if (result.ok() && !ctx->IsCancelled()) session->Drain();
  session->Detach(&sink);
  if (session->closed()) return ToGrpc(absl::CancelledError(absl::StrCat("session '", id, "' closed")));
  if (ctx->IsCancelled()) {
    Log(LogLevel::kInfo, "track_cancelled", {{"session", id}});
    return ToGrpc(absl::CancelledError("client cancelled the stream"));
  }
  if (!result.ok()) {
    Log(LogLevel::kInfo, "track_rejected", {{"session", id}, {"error", std::string(result.message())}});
  }
  return ToGrpc(result);
}

Status WingmanService::InitTarget(ServerContext*, const v1::InitTargetRequest* req,
                                  v1::InitTargetResponse*) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  if (!req->has_box()) return ToGrpc(absl::InvalidArgumentError("box is required"));
  auto box = ToBox(req->box(), (*s)->camera_model((*s)->active_camera()).image_size);
  if (!box.ok()) return ToGrpc(box.status());
  (*s)->InitTarget(*box);
  Log(LogLevel::kInfo, "init_target",
      {{"session", req->session_id()},
       {"box", absl::StrCat(box->x, ",", box->y, ",", box->width, ",", box->height)}});
  return Status::OK;
}

Status WingmanService::CancelTarget(ServerContext*, const v1::CancelTargetRequest* req,
                                    v1::CancelTargetResponse*) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  return ToGrpc((*s)->CancelTarget());
}

Status WingmanService::GetRangeBearing(ServerContext*, const v1::GetRangeBearingRequest* req,
                                       v1::RangeBearing* resp) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  if (!std::isfinite(req->max_age_s()) || req->max_age_s() < 0.0) {
    return ToGrpc(absl::InvalidArgumentError(
        absl::StrCat("max_age_s = ", req->max_age_s(), " must be finite and >= 0")));
  }
  auto rb = (*s)->GetRangeBearing(req->timestamp_ns(), req->max_age_s());
  if (!rb.ok()) return ToGrpc(rb.status());
  *resp = *std::move(rb);
  return Status::OK;
}

Status WingmanService::WatchRangeBearing(ServerContext* ctx,
                                         const v1::WatchRangeBearingRequest* req,
                                         grpc::ServerWriter<v1::RangeBearing>* writer) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  std::shared_ptr<Session> session = *s;
  std::shared_ptr<Watcher> watcher = session->Subscribe();
  while (!ctx->IsCancelled()) {
    auto rb = watcher->Next(std::chrono::milliseconds(100));
    if (!rb) {
      if (watcher->closed()) break;
      continue;
    }
    if (!writer->Write(*rb)) break;
  }
  session->Unsubscribe(watcher);
  // A closed watcher of an open session: its source ended (OK); of a closed session: CANCELLED.
  if (watcher->closed() && session->closed()) {
    return ToGrpc(absl::CancelledError(absl::StrCat("session '", session->id(), "' closed")));
  }
  return Status::OK;
}

Status WingmanService::GetFollowWaypoint(ServerContext*, const v1::GetFollowWaypointRequest* req,
                                         v1::FollowWaypoint* resp) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  auto wp = (*s)->GetFollowWaypoint(*req);
  if (!wp.ok()) return ToGrpc(wp.status());
  *resp = *std::move(wp);
  return Status::OK;
}

Status WingmanService::GetSessionMetrics(ServerContext*, const v1::GetSessionMetricsRequest* req,
                                         v1::SessionMetrics* resp) {
  auto s = Find(req->session_id());
  if (!s.ok()) return ToGrpc(s.status());
  *resp = (*s)->Metrics();
  return Status::OK;
}

void WingmanService::Drain(std::chrono::milliseconds timeout) {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    draining_ = true;
    for (auto& [id, s] : sessions_) all.push_back(s);
  }
  const auto deadline = Clock::now() + timeout;
  for (auto& s : all) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    s->Drain(std::max(left, std::chrono::milliseconds(0)));
  }
}

void WingmanService::CloseAll() {
  std::map<std::string, std::shared_ptr<Session>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    draining_ = true;
    all.swap(sessions_);
  }
  for (auto& [id, s] : all) s->Close();
}

int WingmanService::session_count() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(sessions_.size());
}

}  // namespace wingman::daemon
