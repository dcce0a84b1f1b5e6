// The Vulkan compute layer speaks the kernels library's vocabulary types (kernels/status.h):
// Status, StatusCode, Result, Span, Concat and the error constructors, here under
// kernels::vulkan as well.
#ifndef WINGMAN_KERNELS_VULKAN_STATUS_H_
#define WINGMAN_KERNELS_VULKAN_STATUS_H_

#include "kernels/status.h"

namespace wingman::kernels::vulkan {

using kernels::Concat;
using kernels::DeadlineExceededError;
using kernels::FailedPreconditionError;
using kernels::InternalError;
using kernels::InvalidArgumentError;
using kernels::NotFoundError;
using kernels::OkStatus;
using kernels::Result;
using kernels::Span;
using kernels::Status;
using kernels::StatusCode;
using kernels::StatusCodeName;
using kernels::UnavailableError;

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_STATUS_H_
