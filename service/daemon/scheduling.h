// CPU scheduling of wingmand's threads. On a saturated CPU a planner's GetRangeBearing waits for
// a core behind frame reception and tracking; the query path can be put ahead of both:
// - EnterRealtime: the calling thread (wingmand's main thread, before the server starts) moves to
//   SCHED_FIFO, and every thread it starts later (gRPC's pollers and handlers: frame reception
//   and queries) inherits it;
// - LeaveRealtime: the threads that compute (each session's tracking worker, a daemon-read
//   source) drop back to SCHED_OTHER at their start, before their own worker_nice/worker_idle,
//   so that tracking never runs at a real-time priority;
// - PiMutex: the state that both sides share (a session's results, a watch stream's queue) is
//   guarded by priority-inheriting mutexes, so that a query never waits behind a tracking worker
//   that was preempted while holding the lock (priority inversion).
#ifndef WINGMAN_SERVICE_DAEMON_SCHEDULING_H_
#define WINGMAN_SERVICE_DAEMON_SCHEDULING_H_

#include <pthread.h>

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

// A mutex with priority inheritance (PTHREAD_PRIO_INHERIT): while a thread of a higher priority
// (a SCHED_FIFO query handler) waits for it, its holder (a tracking worker at SCHED_OTHER or
// SCHED_IDLE, preempted on a busy CPU) runs at that priority until it unlocks. Meets the standard
// Lockable requirements (std::lock_guard, std::unique_lock, std::condition_variable_any).
class PiMutex {
 public:
  PiMutex();
  ~PiMutex();
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;

  void lock();
  bool try_lock();
  void unlock();

 private:
  pthread_mutex_t mutex_;
};

// Names the calling thread (top -H, /proc/<pid>/task/*/comm); at most 15 characters are kept.
void NameThread(const std::string& name);

}  // namespace wingman::daemon

#endif  // WINGMAN_SERVICE_DAEMON_SCHEDULING_H_
