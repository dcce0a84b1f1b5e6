// Data parallelism of the CPU backend: independent items of one step (the S scale samples, the
// feature channels of a spectrum, the requests of a batch) spread over the worker pool
// (kernels/cpu/thread_pool.h).
#ifndef WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_
#define WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_

#include <algorithm>
#include <functional>

#include "kernels/cpu/thread_pool.h"

namespace wingman::kernels::cpu {

// Threads a parallel step can use (the pool's, the caller included).
inline int ParallelThreads() { return ThreadPool::Shared().size(); }

// The index in [0, ParallelThreads()) of the thread running the current item.
inline int ParallelThreadIndex() { return ThreadPool::CurrentThread(); }

// Calls fn(begin, end) over [0, n) in contiguous chunks, on the pool when `parallel`, else
// inline. fn must write only to its own items. Up to four chunks per thread, taken in turn as
// threads come free: a thread that starts late (a worker waking up) leaves its share to the
// others instead of holding the step up.
template <typename Fn>
void ParallelFor(int n, bool parallel, Fn&& fn) {
  if (!parallel || n < 2) {
    fn(0, n);
    return;
  }
  ThreadPool& pool = ThreadPool::Shared();
  const int chunks = std::min(n, 4 * pool.size());
  pool.Run(chunks, [&](int c) {
    fn(static_cast<int>(static_cast<long>(n) * c / chunks),
       static_cast<int>(static_cast<long>(n) * (c + 1) / chunks));
  });
}

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_
