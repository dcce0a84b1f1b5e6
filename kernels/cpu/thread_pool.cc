#include "kernels/cpu/thread_pool.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#if defined(__linux__)
#include <pthread.h>
#endif

namespace wingman::kernels::cpu {
namespace {

thread_local int current_thread = 0;
thread_local bool inside_job = false;  // this thread runs a task of a pool job

// How long a worker checks for a new job before it sleeps, and the caller for the workers to
// finish before it sleeps: the parallel parts of a frame follow each other within a millisecond,
// and a sleeping thread takes tens of microseconds to wake (measured, README "CPU backend").
constexpr std::chrono::microseconds kSpin{1000};

// One wait of a spin: the first checks pause the core briefly, the later ones yield it, so that a
// waiting thread gives way to any runnable one (a Vulkan driver's threads on a CPU device, other
// sessions' tracking) instead of holding its core for the whole spin.
inline void SpinWait(int round) {
  if (round < 16) {
#if defined(__x86_64__) || defined(__i386__)
    for (int i = 0; i < 16; ++i) __builtin_ia32_pause();
#endif
  } else {
    std::this_thread::yield();
  }
}

}  // namespace

ThreadPool& ThreadPool::Shared() {
  static ThreadPool pool(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  return pool;
}

ThreadPool::ThreadPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { WorkerLoop(i); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    generation_.fetch_add(1);
  }
  cv_.notify_all();
  for (std::thread& t : workers_) t.join();
}

int ThreadPool::CurrentThread() { return current_thread; }

void ThreadPool::Drain() {
  const bool was_inside = inside_job;
  inside_job = true;
  for (int i = next_.fetch_add(1); i < tasks_; i = next_.fetch_add(1)) {
    (*task_)(i);
    pending_.fetch_sub(1);
  }
  inside_job = was_inside;
}

void ThreadPool::Run(int tasks, const std::function<void(int)>& task) {
  const auto inline_run = [&] {
    for (int i = 0; i < tasks; ++i) task(i);
  };
  if (tasks <= 0) return;
  if (tasks == 1 || workers_.empty() || inside_job) return inline_run();
  std::unique_lock<std::mutex> job(job_mutex_, std::try_to_lock);
  if (!job.owns_lock()) return inline_run();  // another thread's job is running
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    tasks_ = tasks;
    next_.store(0);
    pending_.store(tasks);
    generation_.fetch_add(1);
  }
  jobs_published_.fetch_add(1);
  cv_.notify_all();
  const int saved = current_thread;
  current_thread = 0;
  Drain();
  current_thread = saved;
  // Every task has been taken; wait until the workers have finished theirs and left the job.
  const auto finished = [&] { return pending_.load() == 0 && busy_workers_.load() == 0; };
  const auto spin_end = std::chrono::steady_clock::now() + kSpin;
  for (int round = 0; !finished() && std::chrono::steady_clock::now() < spin_end; ++round) {
    SpinWait(round);
  }
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, finished);
  task_ = nullptr;
  tasks_ = 0;
}

void ThreadPool::WorkerLoop(int index) {
  current_thread = index;
#if defined(__linux__)
  // A name of its own (threads inherit their creator's, e.g. a daemon session's "track:<id>").
  pthread_setname_np(pthread_self(),
                     ("wingman-pool-" + std::to_string(index)).substr(0, 15).c_str());
#endif
  std::uint64_t seen = 0;
  for (;;) {
    // Spin briefly for the next job, then sleep until one is published.
    const auto spin_end = std::chrono::steady_clock::now() + kSpin;
    for (int round = 0; generation_.load(std::memory_order_acquire) == seen &&
                        std::chrono::steady_clock::now() < spin_end;
         ++round) {
      SpinWait(round);
    }
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return generation_.load() != seen; });
    seen = generation_.load();
    if (stop_) return;
    if (task_ == nullptr) continue;  // the job finished before this worker saw it
    busy_workers_.fetch_add(1);
    lock.unlock();
    Drain();
    lock.lock();
    if (busy_workers_.fetch_sub(1) == 1 && pending_.load() == 0) done_cv_.notify_all();
  }
}

}  // namespace wingman::kernels::cpu
