// Data parallelism of the CPU backend: independent items of one step (the S scale samples, the
// feature channels of a spectrum, the requests of a batch) spread over OpenCV's worker pool.
#ifndef WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_
#define WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

namespace wingman::kernels::cpu {

// Calls fn(begin, end) over [0, n) in chunks, on OpenCV's pool when `parallel`, else inline.
// fn must write only to its own items.
template <typename Fn>
void ParallelFor(int n, bool parallel, Fn&& fn) {
  if (!parallel || n < 2) {
    fn(0, n);
    return;
  }
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) { fn(r.start, r.end); });
}

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_PARALLEL_CPU_H_
