#include "kernels/backend.h"

#include "absl/strings/str_cat.h"
#include "kernels/cpu/backend_cpu.h"

namespace wingman::kernels {

absl::StatusOr<std::unique_ptr<Backend>> CreateBackend(const BackendOptions& options) {
  // The one place that decides the backend; nothing else asks again.
  if (options.kind == "cpu" || options.kind == "auto") return CreateCpuBackend(options.threads);
  return absl::InvalidArgumentError(
      absl::StrCat("unknown backend '", options.kind, "': valid are auto, cpu"));
}

bool IsFftFriendly(int n) {
  if (n < 1) return false;
  for (int p : {2, 3, 5}) {
    while (n % p == 0) n /= p;
  }
  return n == 1;
}

int NextFftFriendly(int n) {
  int m = n < 1 ? 1 : n;
  while (!IsFftFriendly(m)) ++m;
  return m;
}

}  // namespace wingman::kernels
