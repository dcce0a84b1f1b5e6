// The CPU backend's worker pool: independent items of one step (the S scale samples, the
// feature channels' transforms, the requests of a batch, the bands of a region) spread over the
// machine's cores. One pool per process, shared by every CPU backend; standard C++ only.
//
// A job runs its tasks on the pool's workers and on the calling thread. The pool takes one job at
// a time: a job started while another runs (another thread's backend), or from inside a task
// (nested parallelism), runs its tasks on its own calling thread instead, in order. Workers wait
// for the next job spinning for a millisecond (yielding the core after a few pauses), then sleep;
// the caller waits for the workers the same way.
//
// The workers are started by the first Shared() call and inherit that thread's scheduling (nice
// value, policy): a daemon that changes its own policy starts the pool before it does
// (service/daemon/scheduling.cc).
#ifndef WINGMAN_KERNELS_CPU_THREAD_POOL_H_
#define WINGMAN_KERNELS_CPU_THREAD_POOL_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace wingman::kernels::cpu {

class ThreadPool {
 public:
  // The process's pool: one thread per hardware thread, the caller included.
  static ThreadPool& Shared();

  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Threads that run a job's tasks, the calling thread included (>= 1).
  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Runs task(i) for every i in [0, tasks), each once, and returns when all have run. Tasks must
  // write only to their own items and must not throw.
  void Run(int tasks, const std::function<void(int)>& task);

  // Jobs handed to the workers so far (not those run inline): how a test tells whether a step
  // used the pool.
  std::uint64_t jobs_published() const { return jobs_published_.load(); }

  // The index of the thread running the current task in [0, size()): 0 on a job's calling
  // thread (and on any thread outside the pool), k >= 1 on worker k.
  static int CurrentThread();

 private:
  void WorkerLoop(int index);
  // Takes tasks of the current job until none are left.
  void Drain();

  std::vector<std::thread> workers_;
  std::mutex job_mutex_;  // held by the thread whose job runs

  std::mutex mutex_;  // guards the fields below with cv_
  std::condition_variable cv_;
  std::condition_variable done_cv_;
  bool stop_ = false;
  std::atomic<std::uint64_t> generation_{0};  // a new job was published
  const std::function<void(int)>* task_ = nullptr;
  int tasks_ = 0;
  std::atomic<int> next_{0};          // the next task to take
  std::atomic<int> pending_{0};       // tasks not yet finished
  std::atomic<int> busy_workers_{0};  // workers inside Drain for the current job
  std::atomic<std::uint64_t> jobs_published_{0};
};

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_THREAD_POOL_H_
