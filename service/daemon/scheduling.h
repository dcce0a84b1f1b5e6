// CPU scheduling of wingmand's threads. On a saturated CPU a planner's GetRangeBearing waits for
// a core behind frame reception and tracking; the query path can be put ahead of both:
// - EnterRealtime: the calling thread (wingmand's main thread, before the server starts) moves to
//   SCHED_FIFO, and every thread it starts later (gRPC's pollers and handlers: frame reception
//   and queries) inherits it;
// - LeaveRealtime: the threads that compute (each session's tracking worker, a daemon-read
//   source) drop back to SCHED_OTHER at their start, before their own worker_nice/worker_idle,
//   so that tracking never runs at a real-time priority.
#ifndef WINGMAN_SERVICE_DAEMON_SCHEDULING_H_
#define WINGMAN_SERVICE_DAEMON_SCHEDULING_H_

#include <string>

#include "absl/status/status.h"

namespace wingman::daemon {

inline constexpr int kMaxRealtimePriority = 99;

// SCHED_FIFO at `priority` (1..99) for the calling thread. OpenCV's worker pool is started first
// so that its threads (which run parts of the tracking) stay at SCHED_OTHER. INVALID_ARGUMENT for
// a priority out of range; PERMISSION_DENIED without root or CAP_SYS_NICE.
absl::Status EnterRealtime(int priority);

// SCHED_OTHER (nice unchanged) for the calling thread if it runs under SCHED_FIFO or SCHED_RR;
// nothing otherwise.
void LeaveRealtime();

// Names the calling thread (top -H, /proc/<pid>/task/*/comm); at most 15 characters are kept.
void NameThread(const std::string& name);

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_SCHEDULING_H_
