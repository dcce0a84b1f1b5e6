// The CPU backend: the reference implementation of kernels::Backend (its own FFT, fHOG of
// voc-release5, bilinear patch sampling). Single-threaded by design: on two cores a second
// thread for patches of this size costs more in hand-over than it saves (FACTS.md).
#ifndef WINGMAN_KERNELS_CPU_BACKEND_CPU_H_
#define WINGMAN_KERNELS_CPU_BACKEND_CPU_H_

#include <memory>

#include "kernels/backend.h"

namespace wingman::kernels {

// threads: 1 runs every step on the calling thread; any other value lets independent work of a
// step (scale samples, feature channels) use the shared worker pool (kernels/cpu/thread_pool.h).
std::unique_ptr<Backend> CreateCpuBackend(int threads);

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_CPU_BACKEND_CPU_H_
