// The kernels library's own vocabulary types: Status (OK or an error code with a message),
// Result<T> (a value or the error that prevented it), Span<T> (a view of contiguous elements;
// std::span is C++20) and Concat (builds error messages). They stand in for abseil's
// absl::Status, absl::StatusOr, absl::Span and absl::StrCat so that the library (the backend
// interface, the CPU backend, the Vulkan layer and backend) needs nothing but the C++ library and
// the Vulkan loader. Callers that use abseil convert at their boundary, code for code and
// message unchanged (kernels/absl_interop.h).
#ifndef WINGMAN_KERNELS_STATUS_H_
#define WINGMAN_KERNELS_STATUS_H_

#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <locale>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>

namespace wingman::kernels {

// The error codes the library reports: a subset of the canonical codes, with abseil's and gRPC's
// numbers.
enum class StatusCode : int {
  kOk = 0,
  kInvalidArgument = 3,     // a bad request: size, index, buffer, window, rate, frame
  kDeadlineExceeded = 4,    // a submission that did not finish in time
  kNotFound = 5,            // an unknown model
  kFailedPrecondition = 9,  // an untrained model; a device that lacks what a kernel needs
  kInternal = 13,           // a failing Vulkan call
  kUnavailable = 14,        // no driver, no usable device, or a device that cannot run a kernel
};

// "OK", "INVALID_ARGUMENT", ...: the names absl::StatusCodeToString gives.
inline const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "OK";
    case StatusCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case StatusCode::kDeadlineExceeded:
      return "DEADLINE_EXCEEDED";
    case StatusCode::kNotFound:
      return "NOT_FOUND";
    case StatusCode::kFailedPrecondition:
      return "FAILED_PRECONDITION";
    case StatusCode::kInternal:
      return "INTERNAL";
    case StatusCode::kUnavailable:
      return "UNAVAILABLE";
  }
  return "UNKNOWN";
}

inline std::ostream& operator<<(std::ostream& os, StatusCode code) {
  return os << StatusCodeName(code);
}

// OK, or an error code with a message. Cheap to copy when OK (no message is kept).
class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  // An OK code drops the message, as in absl.
  Status(StatusCode code, std::string message)
      : code_(code), message_(code == StatusCode::kOk ? std::string() : std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "OK" or "<CODE>: <message>", as absl::Status::ToString writes it.
  std::string ToString() const {
    return ok() ? "OK" : std::string(StatusCodeName(code_)) + ": " + message_;
  }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline std::ostream& operator<<(std::ostream& os, const Status& status) {
  return os << status.ToString();
}

inline Status OkStatus() { return Status(); }
inline Status InvalidArgumentError(std::string message) {
  return Status(StatusCode::kInvalidArgument, std::move(message));
}
inline Status DeadlineExceededError(std::string message) {
  return Status(StatusCode::kDeadlineExceeded, std::move(message));
}
inline Status NotFoundError(std::string message) {
  return Status(StatusCode::kNotFound, std::move(message));
}
inline Status FailedPreconditionError(std::string message) {
  return Status(StatusCode::kFailedPrecondition, std::move(message));
}
inline Status InternalError(std::string message) {
  return Status(StatusCode::kInternal, std::move(message));
}
inline Status UnavailableError(std::string message) {
  return Status(StatusCode::kUnavailable, std::move(message));
}

namespace status_internal {

[[noreturn]] inline void AbortOnValueOfError(const Status& status) {
  std::fprintf(stderr, "wingman::kernels::Result: value() of an error: %s\n",
               status.ToString().c_str());
  std::abort();
}

}  // namespace status_internal

// A T or the error that prevented it. Implicitly constructible from either (like
// absl::StatusOr), so that a function returns its value or its error directly. Test ok() before
// taking the value: value(), operator* and operator-> of an error abort, naming the error.
template <class T>
class [[nodiscard]] Result {
 public:
  static_assert(!std::is_same_v<std::decay_t<T>, Status>, "a Result<Status> is a Status");

  Result(const T& value) : value_(value) {}
  Result(T&& value) : value_(std::move(value)) {}
  // An error. An OK status carries no value, so it becomes INTERNAL (absl's rule).
  Result(Status status) : status_(std::move(status)) {
    if (status_.ok()) status_ = InternalError("Result made from an OK Status without a value");
  }

  bool ok() const { return value_.has_value(); }
  // OK when there is a value.
  const Status& status() const { return status_; }

  T& value() & {
    CheckValue();
    return *value_;
  }
  const T& value() const& {
    CheckValue();
    return *value_;
  }
  T&& value() && {
    CheckValue();
    return std::move(*value_);
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  // The value, or `fallback` for an error.
  template <class U>
  T value_or(U&& fallback) const& {
    return ok() ? *value_ : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  void CheckValue() const {
    if (!ok()) status_internal::AbortOnValueOfError(status_);
  }

  Status status_;
  std::optional<T> value_;
};

// A non-owning view of size() contiguous T at data(); the elements must outlive it. Implicitly
// constructible, as absl::Span, from a C array and from a container with data() and size()
// (std::vector, std::array, another Span); a Span<const T> also from a temporary container or a
// braced list, which then lives only until the end of the full expression (a call's argument).
template <class T>
class Span {
  // C provides data() pointing to elements that a T* may point to (no derived-to-base
  // conversion: element sizes must match) and size(); C is not a Span of the same type (the
  // copy constructor's job).
  template <class C>
  using EnableIfContainer = std::enable_if_t<
      !std::is_same_v<std::remove_cv_t<std::remove_reference_t<C>>, Span> &&
      std::is_convertible_v<std::remove_pointer_t<decltype(std::declval<C>().data())> (*)[],
                            T (*)[]> &&
      std::is_integral_v<decltype(std::declval<C>().size())>>;
  template <class U>
  using EnableIfConst = std::enable_if_t<std::is_const_v<U>>;

 public:
  using element_type = T;
  using value_type = std::remove_cv_t<T>;
  using iterator = T*;

  constexpr Span() noexcept = default;
  constexpr Span(T* data, std::size_t size) noexcept : data_(data), size_(size) {}
  template <std::size_t N>
  constexpr Span(T (&array)[N]) noexcept : data_(array), size_(N) {}
  template <class C, class = EnableIfContainer<C&>>
  constexpr Span(C& container) noexcept : Span(container.data(), container.size()) {}
  template <class C, class U = T, class = EnableIfConst<U>, class = EnableIfContainer<const C&>>
  constexpr Span(const C& container) noexcept : Span(container.data(), container.size()) {}
  template <class U = T, class = EnableIfConst<U>>
  constexpr Span(std::initializer_list<value_type> list) noexcept
      : Span(list.begin(), list.size()) {}

  constexpr T* data() const noexcept { return data_; }
  constexpr std::size_t size() const noexcept { return size_; }
  constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr T& operator[](std::size_t i) const noexcept { return data_[i]; }
  constexpr iterator begin() const noexcept { return data_; }
  constexpr iterator end() const noexcept { return data_ + size_; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
};

// The arguments written one after the other as an ostream writes them, in the classic locale:
// integers in decimal, floating point with 6 significant digits (the text absl::StrCat gives).
template <class... Args>
std::string Concat(const Args&... args) {
  std::ostringstream out;
  out.imbue(std::locale::classic());
  (out << ... << args);
  return out.str();
}

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_STATUS_H_
