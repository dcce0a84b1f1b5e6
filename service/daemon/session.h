// One tracking session of wingmand: a camera, its own wingman::Tracker and backend, a bounded
// newest-wins frame queue, and a worker thread that processes the session's frames in order.
// Sessions share nothing, so they run in parallel and one session's errors or slow client never
// reach another.
//
// Threads: the Track handler pushes frames (Push) and owns the stream; the worker pops them,
// tracks, computes range/bearing (service/geometry) and writes results to the attached sink and
// to the watchers' queues; query handlers read the latest results under the session's mutex.
#ifndef WINGMAN_SERVICE_DAEMON_SESSION_H_
#define WINGMAN_SERVICE_DAEMON_SESSION_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "kernels/batching.h"
#include "service/daemon/camera_select.h"
#include "service/daemon/frame_decode.h"
#include "service/daemon/frame_source.h"
#include "service/daemon/scheduling.h"
#include "service/geometry/camera.h"
#include "service/geometry/follow.h"
#include "service/geometry/range_bearing.h"
#include "service/tracker/detector.h"
#include "service/tracker/tracker.h"
#include "wingman/v1/wingman.pb.h"

namespace wingman::daemon {

using Clock = std::chrono::steady_clock;

// A session's second camera (day + thermal sessions).
struct CameraSetup {
  geometry::CameraModel camera;  // with image_size set
  geometry::RigidTransform camera_to_body;
  wingman::v1::CameraType type = wingman::v1::CAMERA_TYPE_THERMAL;
};

// Everything a session is made from, resolved and validated by the service.
struct SessionConfig {
  std::string id;
  geometry::CameraModel camera;  // with image_size set
  geometry::RangeBearingOptions range_bearing;
  geometry::RigidTransform camera_to_body;
  geometry::FollowOptions follow;
  TrackerOptions tracker;
  std::string backend = "auto";  // kernels::BackendOptions::kind
  // When set, the session's trackers run on a member of this shared backend (wingmand
  // --share_backend) instead of a backend of their own; `backend` is then not used.
  std::shared_ptr<kernels::BackendGroup> backend_group;
  wingman::v1::CameraType camera_type = wingman::v1::CAMERA_TYPE_DAY;
  // The other camera of a day + thermal session, and how the active one is chosen.
  std::optional<CameraSetup> second_camera;
  CameraSelectionOptions selection;
  // Frames the session reads itself (OpenSessionRequest.source), opened by the service; null
  // when frames come through Track.
  std::shared_ptr<FrameSource> source;
  double source_fps = 0.0;  // 0 = the source's native rate
  std::optional<cv::Rect2f> source_init;
  // The trained detector for automatic initialization (null: the target is given by a box).
  std::shared_ptr<const DetectorModel> detector;
  int queue_capacity = 2;
  // Nice value added to the worker thread (0 = as the daemon): > 0 lets query handlers preempt
  // tracking when the CPU is saturated.
  int worker_nice = 0;
  // Runs the tracking thread under SCHED_IDLE: any other thread that wants the CPU (a query, a
  // frame being received) preempts it at once. Only for a computer whose other work is light:
  // a busy process of normal priority starves the tracking.
  bool worker_idle = false;
};

// Where the worker writes a Track stream's results. Write returns false when the client is gone.
class ResultSink {
 public:
  virtual ~ResultSink() = default;
  virtual bool Write(const wingman::v1::TrackResponse& response) = 0;
  // Ends the stream from the daemon's side (the session is closing); must not block.
  virtual void Cancel() = 0;
};

// A frame waiting for the worker.
struct PendingFrame {
  DecodedFrame frame;
  uint64_t frame_index = 0;
  uint64_t sequence = 0;
  int64_t timestamp_ns = 0;
  Clock::time_point received;
  std::optional<cv::Rect2f> init_box;  // initialize on this frame
  int camera = 0;                      // 0 = the primary camera, 1 = the second camera
  bool dropped = false;                // evicted: answer DROPPED, do not process
};

// A watcher's queue of pushed RangeBearing messages (newest wins, at most 16).
class Watcher {
 public:
  // Waits up to `timeout` for the next message; nullopt on timeout or when closed.
  std::optional<wingman::v1::RangeBearing> Next(std::chrono::milliseconds timeout);
  void Push(const wingman::v1::RangeBearing& rb);
  void Close();
  bool closed() const;

 private:
  mutable PiMutex mu_;  // priority-inheriting (scheduling.h): the reader may be real-time
  std::condition_variable_any cv_;
  std::deque<wingman::v1::RangeBearing> queue_;
  bool closed_ = false;
};

// A backend of `kind` for sessions (kernels::CreateBackend), its error prefixed "backend: ".
absl::StatusOr<std::unique_ptr<kernels::Backend>> CreateSessionBackend(const std::string& kind);

class Session {
 public:
  // Creates the tracker (and its backend) and starts the worker. INVALID_ARGUMENT or
  // UNAVAILABLE (backend) from the tracker.
  static absl::StatusOr<std::shared_ptr<Session>> Create(SessionConfig config);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const SessionConfig& config() const { return config_; }
  const std::string& id() const { return config_.id; }

  // Attaches a Track stream; FAILED_PRECONDITION if one is attached or the session is closed.
  absl::Status Attach(ResultSink* sink);
  // Detaches it: queued frames are discarded, and once this returns the worker no longer
  // touches the sink.
  void Detach(ResultSink* sink);
  // Waits (at most `timeout`) until every queued frame has been processed or the session closed.
  void Drain(std::chrono::milliseconds timeout = std::chrono::hours(24));

  // The camera index (0 primary, 1 second) of a Frame.camera value; INVALID_ARGUMENT when the
  // session has no such camera.
  absl::StatusOr<int> CameraIndex(wingman::v1::CameraType camera) const;
  int num_cameras() const { return config_.second_camera ? 2 : 1; }
  const geometry::CameraModel& camera_model(int camera) const {
    return camera == 0 ? config_.camera : config_.second_camera->camera;
  }
  wingman::v1::CameraType camera_type(int camera) const {
    return camera == 0 ? config_.camera_type : config_.second_camera->type;
  }
  // The camera whose frames are tracked now.
  int active_camera() const;

  // Checks a decoded frame against the session: the first frame of each camera fixes its pixel
  // type (INVALID_ARGUMENT for a later frame of another type).
  absl::Status CheckFrameType(const cv::Mat& image, int camera = 0);
  // Queues a frame (newest wins). Returns its frame index.
  uint64_t Push(PendingFrame frame);

  // Sets the box to initialize on the next processed frame.
  void InitTarget(const cv::Rect2f& box);
  // FAILED_PRECONDITION when no target is set or pending.
  absl::Status CancelTarget();

  // Latest (timestamp_ns == 0) or nearest processed frame's estimate; FAILED_PRECONDITION before
  // any frame was processed with a target.
  // With max_age_s > 0, an older answer is FAILED_PRECONDITION.
  absl::StatusOr<wingman::v1::RangeBearing> GetRangeBearing(int64_t timestamp_ns,
                                                            double max_age_s = 0.0) const;
  absl::StatusOr<wingman::v1::FollowWaypoint> GetFollowWaypoint(
      const wingman::v1::GetFollowWaypointRequest& request);
  wingman::v1::SessionMetrics Metrics() const;
  wingman::v1::SessionInfo Info() const;

  std::shared_ptr<Watcher> Subscribe();
  void Unsubscribe(const std::shared_ptr<Watcher>& watcher);

  // Stops the worker and closes every watcher; Push afterwards is ignored.
  void Close();
  bool closed() const;

 private:
  struct Processed {
    wingman::v1::RangeBearing rb;  // age_s filled at query time
    Clock::time_point processed;
  };

  // Per camera, worker thread only: its tracker, range estimator and last measurement.
  struct CameraState {
    std::unique_ptr<Tracker> tracker;
    geometry::RangeBearingEstimator estimator;
    bool tracking = false;  // its tracker holds a target
    // The last measured box and depth, and the frame's timestamp (for the hand-over).
    std::optional<cv::Rect2d> last_box;
    double last_depth_m = 0.0;
    int64_t last_timestamp_ns = 0;
  };

  Session(SessionConfig config, std::vector<std::unique_ptr<Tracker>> trackers);
  void Run();
  void Process(PendingFrame& item);
  // Day + thermal: measures a day frame's light; on a switch, hands the target over to the newly
  // active camera (its next frame initializes on the projected box). Returns the illumination.
  double SelectCamera(const PendingFrame& item);
  // The source thread: reads, paces and queues the source's frames; at its end, waits for the
  // queue to drain and ends the watch streams.
  void ReadSource();
  void Emit(const wingman::v1::TrackResponse& response);

  const SessionConfig config_;
  const int64_t opened_unix_ns_;
  std::vector<CameraState> cameras_;            // worker thread only
  std::optional<CameraSelector> selector_;      // worker thread only
  std::optional<cv::Rect2f> handover_init_;     // worker thread only: init of the active camera

  // Priority-inheriting (scheduling.h): query handlers may run at a real-time priority while
  // the worker that publishes under it does not.
  mutable PiMutex mu_;
  std::condition_variable_any cv_;   // queue changes, worker idle
  std::deque<PendingFrame> queue_;
  int queued_live_ = 0;              // queued frames not marked dropped
  bool busy_ = false;                // the worker holds an item
  bool closed_ = false;
  bool attached_ = false;            // a Track stream is attached (under mu_)
  ResultSink* attached_sink_ = nullptr;  // the same sink, under mu_ (for Close)
  ResultSink* sink_ = nullptr;       // under sink_mu_
  PiMutex sink_mu_;                  // held by the worker while writing to sink_
  std::optional<cv::Rect2f> pending_init_;
  bool restart_search_ = false;      // CancelTarget on a detector session (under mu_)
  bool target_set_ = false;
  int frame_type_[2] = {-1, -1};
  int active_ = 0;                   // the active camera (under mu_; written by the worker)
  uint64_t camera_switches_ = 0;
  uint64_t frames_received_ = 0;
  uint64_t frames_processed_ = 0;
  uint64_t frames_dropped_ = 0;
  uint64_t status_counts_[wingman::v1::TrackStatus_ARRAYSIZE] = {};
  std::deque<Processed> history_;    // last 256 processed frames
  std::deque<double> latencies_ms_;  // last 1024
  std::deque<double> tracker_ms_;    // last 1024
  std::deque<Clock::time_point> processed_times_;  // last 5 s
  std::vector<std::shared_ptr<Watcher>> watchers_;
  geometry::LeaderTrajectory trajectory_;
  std::string source_state_;         // under mu_
  bool source_ended_ = false;        // under mu_
  std::thread worker_;
  std::thread source_thread_;
};

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_SESSION_H_
