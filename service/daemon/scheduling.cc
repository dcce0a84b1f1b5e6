// CPU scheduling of wingmand's threads (scheduling.h).
#include "service/daemon/scheduling.h"

#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "kernels/cpu/thread_pool.h"

namespace wingman::daemon {

absl::Status EnterRealtime(int priority) {
  if (priority < 1 || priority > kMaxRealtimePriority) {
    return absl::InvalidArgumentError(absl::StrCat("real-time priority ", priority,
                                                   " is outside 1..", kMaxRealtimePriority));
  }
  // OpenCV and the CPU backend create their pools on first use, from the thread that uses them;
  // started here, before the policy changes, their threads keep SCHED_OTHER.
  cv::parallel_for_(cv::Range(0, 4 * cv::getNumThreads()), [](const cv::Range&) {});
  kernels::cpu::ThreadPool::Shared();
  sched_param param{};
  param.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) {
    const int error = errno;
    const std::string why = absl::StrCat("SCHED_FIFO priority ", priority, ": ",
                                         std::strerror(error));
    if (error == EPERM) {
      return absl::PermissionDeniedError(absl::StrCat(why, " (needs root or CAP_SYS_NICE)"));
    }
    return absl::InternalError(why);
  }
  return absl::OkStatus();
}

void LeaveRealtime() {
  const int policy = sched_getscheduler(0);
  if (policy != SCHED_FIFO && policy != SCHED_RR) return;
  sched_param param{};
  sched_setscheduler(0, SCHED_OTHER, &param);  // lowering a policy needs no privilege
}

PiMutex::PiMutex() {
  pthread_mutexattr_t attr;
  pthread_mutexattr_init(&attr);
  // Supported wherever the kernel has PI futexes (Linux since 2.6.18); a failure leaves a plain
  // mutex, which is still correct.
  pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
  pthread_mutex_init(&mutex_, &attr);
  pthread_mutexattr_destroy(&attr);
}

PiMutex::~PiMutex() { pthread_mutex_destroy(&mutex_); }

void PiMutex::lock() {
  if (const int e = pthread_mutex_lock(&mutex_); e != 0) {
    throw std::system_error(e, std::generic_category(), "PiMutex::lock");
  }
}

bool PiMutex::try_lock() { return pthread_mutex_trylock(&mutex_) == 0; }

void PiMutex::unlock() { pthread_mutex_unlock(&mutex_); }

void NameThread(const std::string& name) {
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

}  // namespace wingman::daemon
