// A tracking session: queue, worker, results, metrics, follow trajectory (session.h).
#include "service/daemon/session.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "kernels/backend.h"
#include "service/daemon/convert.h"
#include "service/daemon/log.h"

namespace wingman::daemon {
namespace {

constexpr size_t kHistory = 256;
constexpr size_t kLatencyWindow = 1024;
constexpr size_t kWatcherQueue = 16;
constexpr auto kFpsWindow = std::chrono::seconds(5);

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  return v[i];
}

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

int64_t UnixNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Watcher

std::optional<wingman::v1::RangeBearing> Watcher::Next(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || !queue_.empty(); });
  if (queue_.empty()) return std::nullopt;
  wingman::v1::RangeBearing rb = std::move(queue_.front());
  queue_.pop_front();
  return rb;
}

void Watcher::Push(const wingman::v1::RangeBearing& rb) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return;
    queue_.push_back(rb);
    while (queue_.size() > kWatcherQueue) queue_.pop_front();
  }
  cv_.notify_one();
}

void Watcher::Close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool Watcher::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

// ---------------------------------------------------------------------------------------------
// Session

absl::StatusOr<std::shared_ptr<Session>> Session::Create(SessionConfig config) {
  kernels::BackendOptions bo;
  bo.kind = config.backend;
  auto backend = kernels::CreateBackend(bo);
  if (!backend.ok()) {
    return absl::Status(backend.status().code(),
                        absl::StrCat("backend: ", backend.status().message()));
  }
  auto tracker =
      Tracker::Create(config.tracker, std::shared_ptr<kernels::Backend>(std::move(*backend)));
  if (!tracker.ok()) return tracker.status();
  return std::shared_ptr<Session>(new Session(std::move(config), std::move(*tracker)));
}

Session::Session(SessionConfig config, std::unique_ptr<Tracker> tracker)
    : config_(std::move(config)),
      opened_unix_ns_(UnixNs()),
      tracker_(std::move(tracker)),
      estimator_(config_.camera, config_.range_bearing, config_.camera_to_body),
      trajectory_(config_.follow) {
  worker_ = std::thread([this] { Run(); });
}

Session::~Session() { Close(); }

void Session::Close() {
  std::vector<std::shared_ptr<Watcher>> watchers;
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    queue_.clear();
    queued_live_ = 0;
    watchers = watchers_;
    if (attached_sink_ != nullptr) attached_sink_->Cancel();
  }
  cv_.notify_all();
  for (auto& w : watchers) w->Close();
  if (worker_.joinable() && worker_.get_id() != std::this_thread::get_id()) worker_.join();
}

bool Session::closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

absl::Status Session::Attach(ResultSink* sink) {
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) return absl::FailedPreconditionError(absl::StrCat("session '", id(), "' is closed"));
  if (attached_) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' already has a Track stream"));
  }
  attached_ = true;
  attached_sink_ = sink;
  std::lock_guard<std::mutex> sink_lock(sink_mu_);
  sink_ = sink;
  return absl::OkStatus();
}

void Session::Detach(ResultSink* sink) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (attached_sink_ == sink) {
      attached_ = false;
      attached_sink_ = nullptr;
      queue_.clear();
      queued_live_ = 0;
    }
  }
  cv_.notify_all();
  std::lock_guard<std::mutex> sink_lock(sink_mu_);
  if (sink_ == sink) sink_ = nullptr;
}

void Session::Drain(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || (queue_.empty() && !busy_); });
}

absl::Status Session::CheckFrameType(const cv::Mat& image) {
  std::lock_guard<std::mutex> lock(mu_);
  if (frame_type_ < 0) {
    frame_type_ = image.type();
    return absl::OkStatus();
  }
  if (image.type() != frame_type_) {
    auto name = [](int t) {
      return t == CV_8UC1 ? "8-bit gray" : t == CV_8UC3 ? "8-bit BGR" : t == CV_16UC1 ? "16-bit gray" : "?";
    };
    return absl::InvalidArgumentError(absl::StrCat("frame: ", name(image.type()),
                                                   " differs from the session's ",
                                                   name(frame_type_), " frames"));
  }
  return absl::OkStatus();
}

uint64_t Session::Push(PendingFrame frame) {
  uint64_t index = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    index = frames_received_++;
    if (closed_) return index;
    frame.frame_index = index;
    if (queued_live_ >= config_.queue_capacity) {
      for (PendingFrame& old : queue_) {
        if (old.dropped) continue;
        old.dropped = true;
        old.frame = DecodedFrame{};
        if (old.init_box) pending_init_ = old.init_box;  // the init moves to the next frame
        old.init_box.reset();
        ++frames_dropped_;
        --queued_live_;
        break;
      }
    }
    if (frame.init_box) target_set_ = true;
    queue_.push_back(std::move(frame));
    ++queued_live_;
  }
  cv_.notify_all();
  return index;
}

void Session::InitTarget(const cv::Rect2f& box) {
  std::lock_guard<std::mutex> lock(mu_);
  pending_init_ = box;
  target_set_ = true;
}

absl::Status Session::CancelTarget() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!target_set_) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' has no target to cancel (call InitTarget first)"));
  }
  target_set_ = false;
  pending_init_.reset();
  return absl::OkStatus();
}

void Session::Run() {
  if (config_.worker_nice > 0) {
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    if (setpriority(PRIO_PROCESS, tid, getpriority(PRIO_PROCESS, tid) + config_.worker_nice) != 0) {
      Log(LogLevel::kWarn, "worker_nice_failed", {{"session", id()}});
    }
  }
  for (;;) {
    PendingFrame item;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return closed_ || !queue_.empty(); });
      if (closed_) break;
      item = std::move(queue_.front());
      queue_.pop_front();
      if (!item.dropped) --queued_live_;
      busy_ = true;
    }
    if (item.dropped) {
      wingman::v1::TrackResponse r;
      r.set_session_id(id());
      r.set_frame_index(item.frame_index);
      r.set_sequence(item.sequence);
      r.set_timestamp_ns(item.timestamp_ns);
      r.set_status(wingman::v1::TRACK_STATUS_DROPPED);
      {
        std::lock_guard<std::mutex> lock(mu_);
        r.set_dropped_frames(frames_dropped_);
        ++status_counts_[wingman::v1::TRACK_STATUS_DROPPED];
      }
      Emit(r);
    } else {
      Process(item);
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      busy_ = false;
    }
    cv_.notify_all();
  }
}

void Session::Process(PendingFrame& item) {
  wingman::v1::TrackResponse resp;
  resp.set_session_id(id());
  resp.set_frame_index(item.frame_index);
  resp.set_sequence(item.sequence);
  resp.set_timestamp_ns(item.timestamp_ns);
  std::optional<cv::Rect2f> init;
  bool target = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (item.init_box) {
      init = item.init_box;
      pending_init_.reset();
    } else if (pending_init_) {
      init = pending_init_;
      pending_init_.reset();
    }
    target = target_set_;
  }
  const cv::Mat& image = item.frame.image;
  wingman::v1::RangeBearing* rb = resp.mutable_range_bearing();
  std::optional<cv::Rect2f> box;
  bool uncertain = false;
  if (init) {
    absl::Status s = tracker_->Init(image, *init);
    if (s.ok()) {
      resp.set_status(wingman::v1::TRACK_STATUS_INITIALIZED);
      box = *init;
      estimator_.Reset();
      FromBox(*init, resp.mutable_box());
      resp.set_scale(1.f);
    } else {
      Log(LogLevel::kWarn, "init_failed", {{"session", id()}, {"error", std::string(s.message())}});
      std::lock_guard<std::mutex> lock(mu_);
      target_set_ = false;
      resp.set_status(wingman::v1::TRACK_STATUS_NO_TARGET);
    }
  } else if (!target) {
    resp.set_status(wingman::v1::TRACK_STATUS_NO_TARGET);
  } else {
    absl::StatusOr<TrackResult> r = tracker_->Update(image);
    if (!r.ok()) {
      Log(LogLevel::kWarn, "update_failed",
          {{"session", id()}, {"error", std::string(r.status().message())}});
      resp.set_status(wingman::v1::TRACK_STATUS_LOST);
    } else {
      resp.set_status(FromTrackStatus(r->status));
      FromBox(r->box, resp.mutable_box());
      resp.set_psr(r->psr);
      resp.set_apce(r->apce);
      resp.set_scale(r->scale);
      resp.set_tracker_ms(r->time_ms);
      // Only measured boxes become range/bearing answers; a predicted box (lost, re-detecting,
      // absent) is reported as such in the frame result but never as a fresh position.
      if (HasMeasurement(r->status)) {
        box = r->box;
        uncertain = r->status == TrackStatus::kUncertain;
      }
    }
  }
  rb->set_session_id(id());
  rb->set_status(resp.status());
  rb->set_frame_index(item.frame_index);
  rb->set_timestamp_ns(item.timestamp_ns);
  if (resp.has_box()) *rb->mutable_box() = resp.box();
  if (box) {
    auto est = estimator_.Update(cv::Rect2d(box->x, box->y, box->width, box->height), uncertain);
    if (est.ok()) {
      rb->set_valid(true);
      FromRangeBearing(*est, rb);
    }
  }
  const Clock::time_point done = Clock::now();
  resp.set_latency_ms(Ms(done - item.received));
  std::vector<std::shared_ptr<Watcher>> watchers;
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++frames_processed_;
    ++status_counts_[resp.status()];
    resp.set_dropped_frames(frames_dropped_);
    history_.push_back({*rb, done});
    if (history_.size() > kHistory) history_.pop_front();
    latencies_ms_.push_back(resp.latency_ms());
    if (latencies_ms_.size() > kLatencyWindow) latencies_ms_.pop_front();
    if (resp.tracker_ms() > 0.0) {
      tracker_ms_.push_back(resp.tracker_ms());
      if (tracker_ms_.size() > kLatencyWindow) tracker_ms_.pop_front();
    }
    processed_times_.push_back(done);
    while (!processed_times_.empty() && done - processed_times_.front() > kFpsWindow) {
      processed_times_.pop_front();
    }
    watchers = watchers_;
  }
  for (auto& w : watchers) w->Push(*rb);
  Emit(resp);
}

void Session::Emit(const wingman::v1::TrackResponse& response) {
  std::lock_guard<std::mutex> lock(sink_mu_);
  if (sink_ != nullptr) sink_->Write(response);
}

absl::StatusOr<wingman::v1::RangeBearing> Session::GetRangeBearing(int64_t timestamp_ns,
                                                                   double max_age_s) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (history_.empty()) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' has processed no frame yet (stream frames with Track)"));
  }
  const Processed* best = &history_.back();
  if (timestamp_ns != 0) {
    uint64_t best_gap = UINT64_MAX;
    for (const Processed& p : history_) {
      // Unsigned difference: no overflow for any pair of client timestamps.
      const uint64_t a = static_cast<uint64_t>(p.rb.timestamp_ns());
      const uint64_t b = static_cast<uint64_t>(timestamp_ns);
      const uint64_t gap = p.rb.timestamp_ns() >= timestamp_ns ? a - b : b - a;
      if (gap < best_gap) {
        best_gap = gap;
        best = &p;
      }
    }
  }
  if (best->rb.status() == wingman::v1::TRACK_STATUS_NO_TARGET && !target_set_) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' has no target (call InitTarget)"));
  }
  wingman::v1::RangeBearing out = best->rb;
  out.set_age_s(std::chrono::duration<double>(Clock::now() - best->processed).count());
  if (max_age_s > 0.0 && out.age_s() > max_age_s) {
    return absl::FailedPreconditionError(absl::StrCat("session '", id(), "': the estimate is ",
                                                      out.age_s(), " s old (max_age_s ", max_age_s,
                                                      "); no fresher frame was processed"));
  }
  return out;
}

absl::StatusOr<wingman::v1::FollowWaypoint> Session::GetFollowWaypoint(
    const wingman::v1::GetFollowWaypointRequest& request) {
  if (!request.has_follower_pose()) {
    return absl::InvalidArgumentError("follower_pose is required");
  }
  const wingman::v1::Pose& pose = request.follower_pose();
  auto world_from_body =
      geometry::MakeTransform(pose.qw(), pose.qx(), pose.qy(), pose.qz(), pose.position().x(),
                              pose.position().y(), pose.position().z());
  if (!world_from_body.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("follower_pose: ", world_from_body.status().message()));
  }
  std::optional<Eigen::Vector3d> broadcast;
  if (request.has_leader_broadcast()) {
    const auto& b = request.leader_broadcast();
    if (!std::isfinite(b.x()) || !std::isfinite(b.y()) || !std::isfinite(b.z())) {
      return absl::InvalidArgumentError("leader_broadcast is not finite");
    }
    broadcast = Eigen::Vector3d(b.x(), b.y(), b.z());
  }
  wingman::v1::FollowWaypoint out;
  out.set_timestamp_ns(pose.timestamp_ns());
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<Eigen::Vector3d> vision;
  int64_t vision_ts = 0;
  if (!history_.empty()) {
    const wingman::v1::RangeBearing& rb = history_.back().rb;
    *out.mutable_vision() = rb;
    out.mutable_vision()->set_age_s(
        std::chrono::duration<double>(Clock::now() - history_.back().processed).count());
    const double gap_s =
        std::abs(static_cast<double>(pose.timestamp_ns()) - static_cast<double>(rb.timestamp_ns())) * 1e-9;
    if (rb.valid() && gap_s <= config_.follow.max_vision_age_s) {
      const auto& p = rb.position_body();
      vision = world_from_body->Apply(Eigen::Vector3d(p.x(), p.y(), p.z()));
      vision_ts = rb.timestamp_ns();
    }
  }
  const geometry::FusedLeader fused =
      geometry::FuseLeader(vision, broadcast, config_.follow.fusion_tolerance_m);
  out.set_vision_broadcast_difference_m(fused.difference_m);
  switch (fused.source) {
    case geometry::LeaderSource::kVision:
      out.set_source(wingman::v1::LEADER_SOURCE_VISION);
      break;
    case geometry::LeaderSource::kBroadcast:
      out.set_source(wingman::v1::LEADER_SOURCE_BROADCAST);
      break;
    case geometry::LeaderSource::kNone:
      out.set_source(wingman::v1::LEADER_SOURCE_NONE);
      out.set_trajectory_size(trajectory_.size());
      return out;
  }
  int64_t t = pose.timestamp_ns();
  if (fused.source == geometry::LeaderSource::kVision) t = vision_ts;
  if (fused.source == geometry::LeaderSource::kBroadcast && request.leader_broadcast_timestamp_ns() != 0) {
    t = request.leader_broadcast_timestamp_ns();
  }
  trajectory_.Add(t, fused.position);
  const geometry::FollowPoint fp = trajectory_.Select(fused.position, world_from_body->translation);
  out.set_valid(true);
  auto vec = [](const Eigen::Vector3d& v, wingman::v1::Vector3* o) {
    o->set_x(v.x());
    o->set_y(v.y());
    o->set_z(v.z());
  };
  vec(fp.waypoint, out.mutable_waypoint());
  vec(fused.position, out.mutable_leader_position());
  switch (fp.selection) {
    case geometry::WaypointSelection::kTrajectory:
      out.set_selection(wingman::v1::WAYPOINT_SELECTION_TRAJECTORY);
      break;
    case geometry::WaypointSelection::kMotionFallback:
      out.set_selection(wingman::v1::WAYPOINT_SELECTION_MOTION_FALLBACK);
      break;
    case geometry::WaypointSelection::kHoldFallback:
      out.set_selection(wingman::v1::WAYPOINT_SELECTION_HOLD_FALLBACK);
      break;
  }
  out.set_trajectory_size(trajectory_.size());
  return out;
}

wingman::v1::SessionMetrics Session::Metrics() const {
  std::lock_guard<std::mutex> lock(mu_);
  wingman::v1::SessionMetrics m;
  m.set_session_id(id());
  m.set_frames_received(frames_received_);
  m.set_frames_processed(frames_processed_);
  m.set_frames_dropped(frames_dropped_);
  if (processed_times_.size() >= 2) {
    const double span =
        std::chrono::duration<double>(processed_times_.back() - processed_times_.front()).count();
    if (span > 0.0) m.set_fps(static_cast<double>(processed_times_.size() - 1) / span);
  }
  std::vector<double> lat(latencies_ms_.begin(), latencies_ms_.end());
  m.set_latency_p50_ms(Percentile(lat, 0.5));
  m.set_latency_p90_ms(Percentile(lat, 0.9));
  m.set_latency_p99_ms(Percentile(lat, 0.99));
  m.set_tracker_p50_ms(Percentile({tracker_ms_.begin(), tracker_ms_.end()}, 0.5));
  m.set_tracking(status_counts_[wingman::v1::TRACK_STATUS_TRACKING]);
  m.set_uncertain(status_counts_[wingman::v1::TRACK_STATUS_UNCERTAIN]);
  m.set_lost(status_counts_[wingman::v1::TRACK_STATUS_LOST]);
  m.set_no_target(status_counts_[wingman::v1::TRACK_STATUS_NO_TARGET]);
  m.set_initialized(status_counts_[wingman::v1::TRACK_STATUS_INITIALIZED]);
  m.set_redetecting(status_counts_[wingman::v1::TRACK_STATUS_REDETECTING]);
  m.set_absent(status_counts_[wingman::v1::TRACK_STATUS_ABSENT]);
  m.set_searching(status_counts_[wingman::v1::TRACK_STATUS_SEARCHING]);
  m.set_dropped(status_counts_[wingman::v1::TRACK_STATUS_DROPPED]);
  return m;
}

wingman::v1::SessionInfo Session::Info() const {
  wingman::v1::SessionInfo info;
  info.set_session_id(id());
  info.set_image_width(config_.camera.image_size.width);
  info.set_image_height(config_.camera.image_size.height);
  info.set_camera_type(config_.camera_type);
  FromCameraModel(config_.camera, info.mutable_intrinsics());
  info.set_target_size_m(config_.range_bearing.target_size_m);
  const auto& q = config_.camera_to_body.rotation;
  const auto& t = config_.camera_to_body.translation;
  auto* tf = info.mutable_camera_to_body();
  tf->set_qw(q.w());
  tf->set_qx(q.x());
  tf->set_qy(q.y());
  tf->set_qz(q.z());
  tf->set_tx(t.x());
  tf->set_ty(t.y());
  tf->set_tz(t.z());
  info.set_backend(std::string(tracker_->backend_name()));
  info.set_queue_capacity(config_.queue_capacity);
  info.set_opened_unix_ns(opened_unix_ns_);
  std::lock_guard<std::mutex> lock(mu_);
  info.set_target_set(target_set_);
  info.set_streaming(attached_);
  info.set_frames_processed(frames_processed_);
  return info;
}

std::shared_ptr<Watcher> Session::Subscribe() {
  auto w = std::make_shared<Watcher>();
  std::lock_guard<std::mutex> lock(mu_);
  if (closed_) {
    w->Close();
  } else {
    watchers_.push_back(w);
  }
  return w;
}

void Session::Unsubscribe(const std::shared_ptr<Watcher>& watcher) {
  std::lock_guard<std::mutex> lock(mu_);
  watchers_.erase(std::remove(watchers_.begin(), watchers_.end(), watcher), watchers_.end());
}

}  // namespace wingman::daemon
