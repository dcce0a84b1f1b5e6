// PiMutex (service/daemon/scheduling.h): a real-time thread waiting for it lends its priority to
// the holder; a plain std::mutex does not (the control that shows the check can fail).
// The priority the kernel runs a thread at is field 18 of /proc/self/task/<tid>/stat: 20 + nice
// for SCHED_OTHER, -1 - rt_priority for SCHED_FIFO (and while boosted by a PI waiter).
#include "service/daemon/scheduling.h"

#include <pthread.h>
#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <iterator>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace wingman::daemon {
namespace {

int KernelPriority(pid_t tid) {
  std::ifstream in("/proc/self/task/" + std::to_string(tid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = stat.rfind(')');
  if (close == std::string::npos) return 1000;
  std::istringstream fields(stat.substr(close + 2));  // from field 3 (state) on
  std::vector<std::string> f((std::istream_iterator<std::string>(fields)),
                             std::istream_iterator<std::string>());
  return f.size() > 15 ? std::stoi(f[15]) : 1000;  // field 18
}

bool CanUseFifo() {
  std::atomic<bool> ok{false};
  std::thread([&] {
    sched_param p{};
    p.sched_priority = 1;
    ok = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  }).join();
  return ok;
}

// A SCHED_OTHER thread holds `m`; a SCHED_FIFO 10 thread then blocks on it. Returns the
// holder's kernel priority as seen while the waiter waits (the lowest value within 2 s, i.e.
// the most urgent), after which the holder unlocks and the waiter gets the lock.
template <typename Mutex>
int HolderPriorityWhileRealtimeWaits(Mutex& m) {
  std::atomic<pid_t> holder{0};
  std::atomic<bool> release{false}, waiter_started{false}, waiter_locked{false};
  std::thread h([&] {
    std::lock_guard<Mutex> lock(m);
    holder = static_cast<pid_t>(syscall(SYS_gettid));
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  while (holder == 0) std::this_thread::yield();
  std::thread w([&] {
    sched_param p{};
    p.sched_priority = 10;
    pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
    waiter_started = true;
    std::lock_guard<Mutex> lock(m);
    waiter_locked = true;
  });
  while (!waiter_started) std::this_thread::yield();
  int most_urgent = KernelPriority(holder);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < until && most_urgent >= 0) {
    most_urgent = std::min(most_urgent, KernelPriority(holder));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_FALSE(waiter_locked);
  release = true;
  h.join();
  w.join();
  EXPECT_TRUE(waiter_locked);
  return most_urgent;
}

TEST(PiMutexTest, LockableAndExclusive) {
  PiMutex m;
  EXPECT_TRUE(m.try_lock());
  std::atomic<bool> other{true};
  std::thread([&] { other = m.try_lock(); }).join();
  EXPECT_FALSE(other);  // held by this thread
  m.unlock();
  int counter = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) {
        std::lock_guard<PiMutex> lock(m);
        ++counter;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(counter, 40000);
}

TEST(PiMutexTest, RealtimeWaiterBoostsTheHolder) {
  if (!CanUseFifo()) GTEST_SKIP() << "no permission for SCHED_FIFO here (needs CAP_SYS_NICE)";
  PiMutex pi;
  // Boosted to the waiter's priority: -1 - 10.
  EXPECT_EQ(HolderPriorityWhileRealtimeWaits(pi), -11);
  std::mutex plain;
  // The control: a plain mutex leaves the holder at its own priority (20 + nice).
  EXPECT_GE(HolderPriorityWhileRealtimeWaits(plain), 0);
}

}  // namespace
}  // namespace wingman::daemon
