// The CPU backend's worker pool: every task runs once, on a thread of the pool or the caller;
// nested jobs and jobs from several threads at once run inline rather than wait for each other;
// ParallelFor covers its range in contiguous chunks.
#include "kernels/cpu/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>
#include <vector>

#include "kernels/cpu/parallel_cpu.h"

namespace wingman::kernels::cpu {
namespace {

TEST(ThreadPoolTest, RunsEveryTaskOnce) {
  ThreadPool pool(4);
  EXPECT_EQ(pool.size(), 4);
  for (int tasks : {0, 1, 2, 3, 4, 7, 100}) {
    std::vector<std::atomic<int>> runs(tasks);
    pool.Run(tasks, [&](int i) { runs[i].fetch_add(1); });
    for (int i = 0; i < tasks; ++i) EXPECT_EQ(runs[i].load(), 1) << tasks << " tasks, task " << i;
  }
}

TEST(ThreadPoolTest, TasksRunOnThePoolsThreadsWithTheirIndices) {
  ThreadPool pool(3);
  std::vector<int> index(64, -1);
  std::vector<std::thread::id> thread(64);
  // Tasks long enough that the workers, spinning or asleep, take some of them.
  pool.Run(64, [&](int i) {
    index[i] = ThreadPool::CurrentThread();
    thread[i] = std::this_thread::get_id();
    volatile double x = 0;
    for (int k = 0; k < 200000; ++k) x = x + k;
  });
  std::set<std::thread::id> threads(thread.begin(), thread.end());
  EXPECT_LE(threads.size(), 3u);
  for (int i = 0; i < 64; ++i) {
    EXPECT_GE(index[i], 0);
    EXPECT_LT(index[i], 3);
    // Index 0 is the calling thread; a worker has an index of its own.
    EXPECT_EQ(index[i] == 0, thread[i] == std::this_thread::get_id()) << i;
  }
  EXPECT_EQ(ThreadPool::CurrentThread(), 0);  // outside a task
}

TEST(ThreadPoolTest, NestedJobsRunInlineOnTheirTask) {
  ThreadPool& pool = ThreadPool::Shared();
  std::vector<std::atomic<int>> runs(8 * 8);
  pool.Run(8, [&](int outer) {
    const std::thread::id self = std::this_thread::get_id();
    pool.Run(8, [&](int inner) {
      EXPECT_EQ(std::this_thread::get_id(), self);  // the nested job stays on the outer task
      runs[outer * 8 + inner].fetch_add(1);
    });
  });
  for (const auto& r : runs) EXPECT_EQ(r.load(), 1);
}

TEST(ThreadPoolTest, JobsFromSeveralThreadsAllComplete) {
  ThreadPool pool(2);
  constexpr int kCallers = 4, kJobs = 200, kTasks = 5;
  std::atomic<int> total{0};
  std::vector<std::thread> callers;
  for (int c = 0; c < kCallers; ++c) {
    callers.emplace_back([&] {
      for (int j = 0; j < kJobs; ++j) pool.Run(kTasks, [&](int) { total.fetch_add(1); });
    });
  }
  for (std::thread& t : callers) t.join();
  EXPECT_EQ(total.load(), kCallers * kJobs * kTasks);
}

TEST(ParallelForTest, CoversTheRangeInContiguousChunks) {
  for (bool parallel : {false, true}) {
    for (int n : {0, 1, 2, 5, 33, 1000}) {
      std::vector<std::atomic<int>> hits(n);
      std::atomic<int> chunks{0};
      ParallelFor(n, parallel, [&](int begin, int end) {
        EXPECT_LE(begin, end);
        chunks.fetch_add(1);
        for (int i = begin; i < end; ++i) hits[i].fetch_add(1);
      });
      for (int i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << n << " " << i;
      EXPECT_LE(chunks.load(), std::max(1, parallel ? std::min(n, 4 * ParallelThreads()) : 1));
    }
  }
}

}  // namespace
}  // namespace wingman::kernels::cpu
