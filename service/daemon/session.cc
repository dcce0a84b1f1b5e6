// A tracking session: queue, worker, results, metrics, follow trajectory (session.h).
#include "service/daemon/session.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "kernels/absl_interop.h"
#include "kernels/backend.h"
#include "service/daemon/convert.h"
#include "service/daemon/log.h"
#include "service/daemon/scheduling.h"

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
  std::unique_lock<PiMutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || !queue_.empty(); });
  if (queue_.empty()) return std::nullopt;
  wingman::v1::RangeBearing rb = std::move(queue_.front());
  queue_.pop_front();
  return rb;
}

void Watcher::Push(const wingman::v1::RangeBearing& rb) {
  {
    std::lock_guard<PiMutex> lock(mu_);
    if (closed_) return;
    queue_.push_back(rb);
    while (queue_.size() > kWatcherQueue) queue_.pop_front();
  }
  cv_.notify_one();
}

void Watcher::Close() {
  {
    std::lock_guard<PiMutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool Watcher::closed() const {
  std::lock_guard<PiMutex> lock(mu_);
  return closed_;
}

// ---------------------------------------------------------------------------------------------
// Session

absl::StatusOr<std::unique_ptr<kernels::Backend>> CreateSessionBackend(const std::string& kind) {
  kernels::BackendOptions bo;
  bo.kind = kind;
  auto backend = kernels::CreateBackend(bo);
  if (!backend.ok()) {
    return absl::Status(kernels::ToAbslCode(backend.status().code()),
                        absl::StrCat("backend: ", backend.status().message()));
  }
  return kernels::ToAbsl(std::move(backend));
}

absl::StatusOr<std::shared_ptr<Session>> Session::Create(SessionConfig config) {
  // The cameras' trackers share the session's backend: its own (one device context per
  // session), or its member of the daemon's shared backend.
  std::shared_ptr<kernels::Backend> shared;
  if (config.backend_group != nullptr) {
    shared = config.backend_group->NewMember();
  } else {
    auto backend = CreateSessionBackend(config.backend);
    if (!backend.ok()) return backend.status();
    shared = *std::move(backend);
  }
  std::vector<std::unique_ptr<Tracker>> trackers;
  for (int c = 0; c < (config.second_camera ? 2 : 1); ++c) {
    auto tracker = Tracker::Create(config.tracker, shared);
    if (!tracker.ok()) return tracker.status();
    if (config.detector) {
      if (absl::Status s = (*tracker)->SetDetector(config.detector); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("detector model: ", s.message()));
      }
    }
    trackers.push_back(*std::move(tracker));
  }
  return std::shared_ptr<Session>(new Session(std::move(config), std::move(trackers)));
}

Session::Session(SessionConfig config, std::vector<std::unique_ptr<Tracker>> trackers)
    : config_(std::move(config)), opened_unix_ns_(UnixNs()), trajectory_(config_.follow) {
  for (size_t c = 0; c < trackers.size(); ++c) {
    const bool primary = c == 0;
    cameras_.push_back(CameraState{
        std::move(trackers[c]),
        geometry::RangeBearingEstimator(
            primary ? config_.camera : config_.second_camera->camera, config_.range_bearing,
            primary ? config_.camera_to_body : config_.second_camera->camera_to_body),
        false, std::nullopt, 0.0, 0});
  }
  if (config_.second_camera) {
    selector_.emplace(config_.selection);
    // The day camera is active first (the selector starts on day).
    active_ = config_.camera_type == wingman::v1::CAMERA_TYPE_DAY ? 0 : 1;
  }
  if (config_.source) source_state_ = "reading";
  if (config_.detector) {
    // The trackers search for the target themselves (status SEARCHING until found).
    target_set_ = true;
    for (CameraState& c : cameras_) c.tracking = true;
  }
  worker_ = std::thread([this] { Run(); });
  if (config_.source) source_thread_ = std::thread([this] { ReadSource(); });
}

Session::~Session() { Close(); }

void Session::Close() {
  std::vector<std::shared_ptr<Watcher>> watchers;
  {
    std::lock_guard<PiMutex> lock(mu_);
    closed_ = true;
    queue_.clear();
    queued_live_ = 0;
    watchers = watchers_;
    if (attached_sink_ != nullptr) attached_sink_->Cancel();
  }
  cv_.notify_all();
  for (auto& w : watchers) w->Close();
  if (worker_.joinable() && worker_.get_id() != std::this_thread::get_id()) worker_.join();
  if (source_thread_.joinable() && source_thread_.get_id() != std::this_thread::get_id()) {
    source_thread_.join();
  }
}

void Session::ReadSource() {
  NameThread("source:" + id());
  LeaveRealtime();
  FrameSource& source = *config_.source;
  const double fps = config_.source_fps > 0.0 ? config_.source_fps : source.native_fps();
  const Clock::time_point start = Clock::now();
  std::string state = "ended";
  for (uint64_t n = 0;; ++n) {
    {
      // Files play at `fps`; live sources deliver at their own rate. Close() wakes the wait.
      std::unique_lock<PiMutex> lock(mu_);
      const auto due = start + std::chrono::nanoseconds(
                                   static_cast<int64_t>(1e9 * static_cast<double>(n) / fps));
      if (!source.live() && cv_.wait_until(lock, due, [&] { return closed_; })) return;
      if (closed_) return;
    }
    absl::StatusOr<cv::Mat> image = source.Next();
    if (!image.ok()) {
      state = absl::StrCat("failed: ", image.status().message());
      break;
    }
    if (image->empty()) break;
    if (image->size() != config_.camera.image_size) {
      state = absl::StrCat("failed: frame ", n, " is ", image->cols, "x", image->rows,
                           ", the session's frames are ", config_.camera.image_size.width, "x",
                           config_.camera.image_size.height);
      break;
    }
    if (absl::Status s = CheckFrameType(*image); !s.ok()) {
      state = absl::StrCat("failed: frame ", n, ": ", s.message());
      break;
    }
    PendingFrame pf;
    pf.frame.image = *std::move(image);
    pf.timestamp_ns = UnixNs();
    pf.received = Clock::now();
    if (n == 0 && config_.source_init) pf.init_box = config_.source_init;
    Push(std::move(pf));
  }
  Drain();
  std::vector<std::shared_ptr<Watcher>> watchers;
  {
    std::lock_guard<PiMutex> lock(mu_);
    if (closed_) return;
    source_state_ = state;
    source_ended_ = true;
    watchers = watchers_;
  }
  // The watch streams end (with OK: the session is still open for queries).
  for (auto& w : watchers) w->Close();
  Log(state == "ended" ? LogLevel::kInfo : LogLevel::kWarn, "source_end",
      {{"session", id()}, {"source", source.spec()}, {"state", state}});
}

bool Session::closed() const {
  std::lock_guard<PiMutex> lock(mu_);
  return closed_;
}

absl::Status Session::Attach(ResultSink* sink) {
  std::lock_guard<PiMutex> lock(mu_);
  if (closed_) return absl::FailedPreconditionError(absl::StrCat("session '", id(), "' is closed"));
  if (config_.source) {
    return absl::FailedPreconditionError(absl::StrCat(
        "session '", id(), "' reads its own source '", config_.source->spec(),
        "'; watch it with WatchRangeBearing instead of sending frames"));
  }
  if (attached_) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' already has a Track stream"));
  }
  attached_ = true;
  attached_sink_ = sink;
  std::lock_guard<PiMutex> sink_lock(sink_mu_);
  sink_ = sink;
  return absl::OkStatus();
}

void Session::Detach(ResultSink* sink) {
  {
    std::lock_guard<PiMutex> lock(mu_);
    if (attached_sink_ == sink) {
      attached_ = false;
      attached_sink_ = nullptr;
      queue_.clear();
      queued_live_ = 0;
    }
  }
  cv_.notify_all();
  std::lock_guard<PiMutex> sink_lock(sink_mu_);
  if (sink_ == sink) sink_ = nullptr;
}

void Session::Drain(std::chrono::milliseconds timeout) {
  std::unique_lock<PiMutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || (queue_.empty() && !busy_); });
}

absl::StatusOr<int> Session::CameraIndex(wingman::v1::CameraType camera) const {
  if (camera == wingman::v1::CAMERA_TYPE_UNSPECIFIED || camera == config_.camera_type) return 0;
  if (config_.second_camera && camera == config_.second_camera->type) return 1;
  return absl::InvalidArgumentError(absl::StrCat(
      "frame.camera = ", wingman::v1::CameraType_Name(camera), ": session '", id(),
      "' has no such camera (its camera_type is ", wingman::v1::CameraType_Name(config_.camera_type),
      config_.second_camera ? absl::StrCat(", second_camera ",
                                           wingman::v1::CameraType_Name(config_.second_camera->type))
                            : std::string(), ")"));
}

int Session::active_camera() const {
  std::lock_guard<PiMutex> lock(mu_);
  return active_;
}

absl::Status Session::CheckFrameType(const cv::Mat& image, int camera) {
  std::lock_guard<PiMutex> lock(mu_);
  int& type = frame_type_[camera];
  if (type < 0) {
    type = image.type();
    return absl::OkStatus();
  }
  if (image.type() != type) {
    auto name = [](int t) {
      return t == CV_8UC1 ? "8-bit gray" : t == CV_8UC3 ? "8-bit BGR" : t == CV_16UC1 ? "16-bit gray" : "?";
    };
    return absl::InvalidArgumentError(absl::StrCat("frame: ", name(image.type()), " differs from ",
                                                   num_cameras() > 1 ? "this camera's " : "the session's ",
                                                   name(type), " frames"));
  }
  return absl::OkStatus();
}

uint64_t Session::Push(PendingFrame frame) {
  uint64_t index = 0;
  {
    std::lock_guard<PiMutex> lock(mu_);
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
  std::lock_guard<PiMutex> lock(mu_);
  pending_init_ = box;
  target_set_ = true;
}

absl::Status Session::CancelTarget() {
  std::lock_guard<PiMutex> lock(mu_);
  if (!target_set_) {
    return absl::FailedPreconditionError(
        absl::StrCat("session '", id(), "' has no target to cancel (call InitTarget first)"));
  }
  pending_init_.reset();
  if (config_.detector) {
    restart_search_ = true;  // the worker drops the target and searches again
  } else {
    target_set_ = false;
  }
  return absl::OkStatus();
}

void Session::Run() {
  NameThread("track:" + id());
  LeaveRealtime();
  if (config_.worker_idle) {
    sched_param param{};
    if (sched_setscheduler(0, SCHED_IDLE, &param) != 0) {
      Log(LogLevel::kWarn, "worker_idle_failed", {{"session", id()}});
    }
  }
  if (config_.worker_nice > 0) {
    const auto tid = static_cast<id_t>(syscall(SYS_gettid));
    if (setpriority(PRIO_PROCESS, tid, getpriority(PRIO_PROCESS, tid) + config_.worker_nice) != 0) {
      Log(LogLevel::kWarn, "worker_nice_failed", {{"session", id()}});
    }
  }
  for (;;) {
    PendingFrame item;
    {
      std::unique_lock<PiMutex> lock(mu_);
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
        std::lock_guard<PiMutex> lock(mu_);
        r.set_dropped_frames(frames_dropped_);
        ++status_counts_[wingman::v1::TRACK_STATUS_DROPPED];
      }
      Emit(r);
    } else {
      Process(item);
    }
    {
      std::lock_guard<PiMutex> lock(mu_);
      busy_ = false;
    }
    cv_.notify_all();
  }
}

double Session::SelectCamera(const PendingFrame& item) {
  const int cam = item.camera;
  if (camera_type(cam) != wingman::v1::CAMERA_TYPE_DAY) return -1.0;
  const double illumination = Illumination(item.frame.image);
  if (!selector_ || !selector_->ObserveDay(illumination)) return illumination;
  int from = 0;
  {
    std::lock_guard<PiMutex> lock(mu_);
    from = active_;
    active_ = 1 - active_;
    ++camera_switches_;
  }
  const int to = 1 - from;
  // Hand the target over through the 3-D estimate of the camera that was active, if it measured
  // the target within the last second.
  CameraState& old = cameras_[from];
  handover_init_.reset();
  std::string handover = "none (no recent measurement)";
  const int64_t gap_ns = item.timestamp_ns - old.last_timestamp_ns;
  if (old.tracking && old.last_box && gap_ns >= -1'000'000'000 && gap_ns <= 1'000'000'000) {
    auto box = geometry::HandOverBox(camera_model(from), cameras_[from].estimator.camera_to_body(),
                                     camera_model(to), cameras_[to].estimator.camera_to_body(),
                                     *old.last_box, old.last_depth_m);
    const cv::Size size = camera_model(to).image_size;
    if (box.ok()) {
      const cv::Rect2d inside = *box & cv::Rect2d(0, 0, size.width, size.height);
      if (inside.width >= 4 && inside.height >= 4) {
        handover_init_ = cv::Rect2f(inside);
        handover = "projected";
      } else {
        handover = "none (the target is at the other camera's border)";
      }
    } else {
      handover = absl::StrCat("none (", box.status().message(), ")");
    }
  }
  old.tracking = false;  // the now inactive camera's tracker is stale
  Log(LogLevel::kInfo, "camera_switch",
      {{"session", id()},
       {"from", wingman::v1::CameraType_Name(camera_type(from))},
       {"to", wingman::v1::CameraType_Name(camera_type(to))},
       {"illumination", absl::StrCat(illumination)},
       {"handover", handover}});
  return illumination;
}

void Session::Process(PendingFrame& item) {
  wingman::v1::TrackResponse resp;
  resp.set_session_id(id());
  resp.set_frame_index(item.frame_index);
  resp.set_sequence(item.sequence);
  resp.set_timestamp_ns(item.timestamp_ns);
  const int cam = item.camera;
  const double illumination = SelectCamera(item);
  std::optional<cv::Rect2f> init;
  bool target = false, from_handover = false;
  int active = 0;
  {
    std::lock_guard<PiMutex> lock(mu_);
    active = active_;
    if (item.init_box) {
      init = item.init_box;
      if (cam == active) pending_init_.reset();
    } else if (cam == active && pending_init_) {
      init = pending_init_;
      pending_init_.reset();
    }
    target = target_set_;
    if (restart_search_) {
      restart_search_ = false;
      for (CameraState& c : cameras_) c.tracker->StartSearching().IgnoreError();
      handover_init_.reset();
    }
  }
  if (cam == active && handover_init_) {
    if (!init && target) {
      init = handover_init_;
      from_handover = true;
    }
    handover_init_.reset();
  }
  resp.set_camera(camera_type(cam));
  resp.set_active_camera(camera_type(active));
  resp.set_illumination(static_cast<float>(illumination));
  if (cam != active && !init) {
    // The inactive camera's frame: measured for the selection above, not tracked, not an answer.
    resp.set_status(wingman::v1::TRACK_STATUS_STANDBY);
    resp.set_latency_ms(Ms(Clock::now() - item.received));
    {
      std::lock_guard<PiMutex> lock(mu_);
      ++frames_processed_;
      ++status_counts_[wingman::v1::TRACK_STATUS_STANDBY];
      resp.set_dropped_frames(frames_dropped_);
    }
    Emit(resp);
    return;
  }
  CameraState& state = cameras_[cam];
  const cv::Mat& image = item.frame.image;
  wingman::v1::RangeBearing* rb = resp.mutable_range_bearing();
  std::optional<cv::Rect2f> box;
  bool uncertain = false;
  float size_sigma = 0.f;
  if (init) {
    absl::Status s = state.tracker->Init(image, *init);
    if (s.ok()) {
      resp.set_status(wingman::v1::TRACK_STATUS_INITIALIZED);
      state.tracking = true;
      box = *init;
      state.estimator.Reset();
      FromBox(*init, resp.mutable_box());
      resp.set_scale(1.f);
    } else {
      Log(LogLevel::kWarn, from_handover ? "handover_init_failed" : "init_failed",
          {{"session", id()}, {"error", std::string(s.message())}});
      state.tracking = false;
      if (!from_handover) {
        std::lock_guard<PiMutex> lock(mu_);
        target_set_ = false;
      }
      resp.set_status(wingman::v1::TRACK_STATUS_NO_TARGET);
    }
  } else if (!target || !state.tracking) {
    resp.set_status(wingman::v1::TRACK_STATUS_NO_TARGET);
  } else {
    absl::StatusOr<TrackResult> r = state.tracker->Update(image);
    if (!r.ok()) {
      Log(LogLevel::kWarn, "update_failed",
          {{"session", id()}, {"error", std::string(r.status().message())}});
      resp.set_status(wingman::v1::TRACK_STATUS_LOST);
    } else {
      resp.set_status(FromTrackStatus(r->status));
      if (r->status != TrackStatus::kSearching) FromBox(r->box, resp.mutable_box());
      resp.set_psr(r->psr);
      resp.set_apce(r->apce);
      resp.set_scale(r->scale);
      resp.set_size_sigma(r->size_sigma);
      resp.set_tracker_ms(r->time_ms);
      // Only measured boxes become range/bearing answers; a predicted box (lost, re-detecting,
      // absent) is reported as such in the frame result but never as a fresh position.
      if (HasMeasurement(r->status)) {
        box = r->box;
        uncertain = r->status == TrackStatus::kUncertain;
        size_sigma = r->size_sigma;
      }
    }
  }
  rb->set_session_id(id());
  rb->set_status(resp.status());
  rb->set_frame_index(item.frame_index);
  rb->set_timestamp_ns(item.timestamp_ns);
  rb->set_camera(camera_type(cam));
  if (resp.has_box()) *rb->mutable_box() = resp.box();
  if (box) {
    const cv::Rect2d b(box->x, box->y, box->width, box->height);
    auto est = state.estimator.Update(b, uncertain, size_sigma);
    if (est.ok()) {
      rb->set_valid(true);
      FromRangeBearing(*est, rb);
      state.last_box = b;
      state.last_depth_m = est->depth_m;
      state.last_timestamp_ns = item.timestamp_ns;
    }
  }
  const Clock::time_point done = Clock::now();
  resp.set_latency_ms(Ms(done - item.received));
  std::vector<std::shared_ptr<Watcher>> watchers;
  {
    std::lock_guard<PiMutex> lock(mu_);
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
  std::lock_guard<PiMutex> lock(sink_mu_);
  if (sink_ != nullptr) sink_->Write(response);
}

absl::StatusOr<wingman::v1::RangeBearing> Session::GetRangeBearing(int64_t timestamp_ns,
                                                                   double max_age_s) const {
  std::lock_guard<PiMutex> lock(mu_);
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
  std::lock_guard<PiMutex> lock(mu_);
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
  std::lock_guard<PiMutex> lock(mu_);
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
  m.set_standby(status_counts_[wingman::v1::TRACK_STATUS_STANDBY]);
  m.set_camera_switches(camera_switches_);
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
  info.set_size_reference(FromSizeReference(config_.range_bearing.size_reference));
  FromTransform(config_.camera_to_body, info.mutable_camera_to_body());
  info.set_backend(std::string(cameras_[0].tracker->backend_name()));
  if (config_.second_camera) {
    const CameraSetup& second = *config_.second_camera;
    auto* sc = info.mutable_second_camera();
    sc->set_camera_type(second.type);
    sc->set_image_width(second.camera.image_size.width);
    sc->set_image_height(second.camera.image_size.height);
    FromCameraModel(second.camera, sc->mutable_intrinsics());
    FromTransform(second.camera_to_body, sc->mutable_camera_to_body());
  }
  info.set_queue_capacity(config_.queue_capacity);
  info.set_opened_unix_ns(opened_unix_ns_);
  std::lock_guard<PiMutex> lock(mu_);
  info.set_target_set(target_set_);
  info.set_streaming(attached_);
  info.set_frames_processed(frames_processed_);
  info.set_active_camera(camera_type(active_));
  if (config_.source) {
    info.set_source(config_.source->spec());
    info.set_source_state(source_state_);
  }
  return info;
}

std::shared_ptr<Watcher> Session::Subscribe() {
  auto w = std::make_shared<Watcher>();
  std::lock_guard<PiMutex> lock(mu_);
  if (closed_ || source_ended_) {
    w->Close();
  } else {
    watchers_.push_back(w);
  }
  return w;
}

void Session::Unsubscribe(const std::shared_ptr<Watcher>& watcher) {
  std::lock_guard<PiMutex> lock(mu_);
  watchers_.erase(std::remove(watchers_.begin(), watchers_.end(), watcher), watchers_.end());
}

}  // namespace wingman::daemon
