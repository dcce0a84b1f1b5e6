// The kernels library's Status and Result (kernels/status.h) as abseil's, for the callers that
// speak abseil (the tracker, the service, the tools): the same code, the same message.
// Header-only: the kernels library itself does not include it and needs no abseil.
#ifndef WINGMAN_KERNELS_ABSL_INTEROP_H_
#define WINGMAN_KERNELS_ABSL_INTEROP_H_

#include <utility>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "kernels/status.h"

namespace wingman::kernels {

// kernels::StatusCode uses the canonical numbers, so the code converts by value.
inline absl::StatusCode ToAbslCode(StatusCode code) { return static_cast<absl::StatusCode>(code); }

inline absl::Status ToAbsl(const Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(ToAbslCode(status.code()), status.message());
}

template <class T>
absl::StatusOr<T> ToAbsl(Result<T> result) {
  if (!result.ok()) return ToAbsl(result.status());
  return std::move(result).value();
}

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_ABSL_INTEROP_H_
