// The kernels' own vocabulary types, so that the compute library needs no image library: points,
// sizes and rectangles in pixels or cells, a view of a frame's pixels, and owning 2-D arrays of
// floats or complex values (responses, spectra, filter states).
//
// The geometry types take their value from any type with the same public members (an OpenCV
// cv::Point2f, cv::Size, cv::Rect, ...) and convert to any type constructible from their
// coordinates, so that code on both sides of the interface passes them as it passes its own. The
// pixel containers convert explicitly (kernels/opencv_interop.h, for callers that use OpenCV).
#ifndef WINGMAN_KERNELS_TYPES_H_
#define WINGMAN_KERNELS_TYPES_H_

#include <algorithm>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <utility>
#include <vector>

namespace wingman::kernels {
namespace types_internal {

template <typename T, typename = void>
struct HasXY : std::false_type {};
template <typename T>
struct HasXY<
    T, std::void_t<decltype(std::declval<const T&>().x), decltype(std::declval<const T&>().y)>>
    : std::true_type {};
template <typename T, typename = void>
struct HasWH : std::false_type {};
template <typename T>
struct HasWH<T, std::void_t<decltype(std::declval<const T&>().width),
                            decltype(std::declval<const T&>().height)>> : std::true_type {};

}  // namespace types_internal

template <typename T>
struct Point_;
template <typename T>
struct Size_;

namespace types_internal {
template <typename T>
struct IsOwn : std::false_type {};
template <typename T>
struct IsOwn<Point_<T>> : std::true_type {};
template <typename T>
struct IsOwn<Size_<T>> : std::true_type {};
// Another library's point: x and y, no width (not a rectangle), not one of ours.
template <typename P>
inline constexpr bool kForeignPoint = HasXY<P>::value && !HasWH<P>::value && !IsOwn<P>::value;
template <typename S>
inline constexpr bool kForeignSize = HasWH<S>::value && !HasXY<S>::value && !IsOwn<S>::value;
}  // namespace types_internal

// A 2-D point or vector (x right, y down).
template <typename T>
struct Point_ {
  T x{};
  T y{};

  constexpr Point_() = default;
  constexpr Point_(T x_, T y_) : x(x_), y(y_) {}
  template <typename U>
  constexpr Point_(const Point_<U>& p) : x(static_cast<T>(p.x)), y(static_cast<T>(p.y)) {}
  // From another library's point: anything with x and y and no width (not a rectangle).
  template <typename P, typename = std::enable_if_t<types_internal::kForeignPoint<P>>>
  constexpr Point_(const P& p) : x(static_cast<T>(p.x)), y(static_cast<T>(p.y)) {}
  // To another library's point (constructible from two coordinates, with x and y).
  template <typename P, typename = std::enable_if_t<types_internal::kForeignPoint<P> &&
                                                    std::is_constructible_v<P, T, T>>>
  constexpr operator P() const {
    return P(x, y);
  }

  constexpr Point_& operator+=(const Point_& d) {
    x += d.x;
    y += d.y;
    return *this;
  }
  constexpr Point_& operator-=(const Point_& d) {
    x -= d.x;
    y -= d.y;
    return *this;
  }
  friend constexpr Point_ operator+(const Point_& a, const Point_& b) {
    return {a.x + b.x, a.y + b.y};
  }
  friend constexpr Point_ operator-(const Point_& a, const Point_& b) {
    return {a.x - b.x, a.y - b.y};
  }
  friend constexpr Point_ operator*(const Point_& a, T f) { return {a.x * f, a.y * f}; }
  friend constexpr Point_ operator*(T f, const Point_& a) { return {a.x * f, a.y * f}; }
  friend constexpr bool operator==(const Point_& a, const Point_& b) {
    return a.x == b.x && a.y == b.y;
  }
  friend constexpr bool operator!=(const Point_& a, const Point_& b) { return !(a == b); }
};
using Point = Point_<int>;
using Point2f = Point_<float>;

// A 2-D extent.
template <typename T>
struct Size_ {
  T width{};
  T height{};

  constexpr Size_() = default;
  constexpr Size_(T w, T h) : width(w), height(h) {}
  template <typename U>
  constexpr Size_(const Size_<U>& s)
      : width(static_cast<T>(s.width)), height(static_cast<T>(s.height)) {}
  // From another library's size: anything with width and height and no x (not a rectangle).
  template <typename S, typename = std::enable_if_t<types_internal::kForeignSize<S>>>
  constexpr Size_(const S& s) : width(static_cast<T>(s.width)), height(static_cast<T>(s.height)) {}
  template <typename S, typename = std::enable_if_t<types_internal::kForeignSize<S> &&
                                                    std::is_constructible_v<S, T, T>>>
  constexpr operator S() const {
    return S(width, height);
  }

  constexpr T area() const { return width * height; }
  constexpr bool empty() const { return width <= 0 || height <= 0; }

  friend constexpr Size_ operator+(const Size_& a, const Size_& b) {
    return {a.width + b.width, a.height + b.height};
  }
  friend constexpr Size_ operator*(const Size_& a, T f) { return {a.width * f, a.height * f}; }
  friend constexpr bool operator==(const Size_& a, const Size_& b) {
    return a.width == b.width && a.height == b.height;
  }
  friend constexpr bool operator!=(const Size_& a, const Size_& b) { return !(a == b); }
};
using Size = Size_<int>;
using Size2f = Size_<float>;

// An integer rectangle [x, x + width) x [y, y + height).
struct Rect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;

  constexpr Rect() = default;
  constexpr Rect(int x_, int y_, int w, int h) : x(x_), y(y_), width(w), height(h) {}
  constexpr Rect(Point origin, Size size)
      : x(origin.x), y(origin.y), width(size.width), height(size.height) {}
  template <typename R, typename = std::enable_if_t<types_internal::HasXY<R>::value &&
                                                    types_internal::HasWH<R>::value &&
                                                    !std::is_same_v<R, Rect>>>
  constexpr Rect(const R& r) : x(r.x), y(r.y), width(r.width), height(r.height) {}
  template <typename R,
            typename = std::enable_if_t<
                types_internal::HasXY<R>::value && types_internal::HasWH<R>::value &&
                !std::is_same_v<R, Rect> && std::is_constructible_v<R, int, int, int, int>>>
  constexpr operator R() const {
    return R(x, y, width, height);
  }

  constexpr Point tl() const { return {x, y}; }
  constexpr Point br() const { return {x + width, y + height}; }
  constexpr Size size() const { return {width, height}; }
  constexpr int area() const { return width * height; }
  constexpr bool empty() const { return width <= 0 || height <= 0; }

  // The intersection (empty: all zero) and the bounding box of two rectangles.
  friend constexpr Rect operator&(const Rect& a, const Rect& b) {
    const int x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    const int x1 = std::min(a.x + a.width, b.x + b.width);
    const int y1 = std::min(a.y + a.height, b.y + b.height);
    if (x1 <= x0 || y1 <= y0) return {};
    return {x0, y0, x1 - x0, y1 - y0};
  }
  friend constexpr Rect operator|(const Rect& a, const Rect& b) {
    if (a.empty()) return b;
    if (b.empty()) return a;
    const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
    const int x1 = std::max(a.x + a.width, b.x + b.width);
    const int y1 = std::max(a.y + a.height, b.y + b.height);
    return {x0, y0, x1 - x0, y1 - y0};
  }
  friend constexpr bool operator==(const Rect& a, const Rect& b) {
    return a.x == b.x && a.y == b.y && a.width == b.width && a.height == b.height;
  }
  friend constexpr bool operator!=(const Rect& a, const Rect& b) { return !(a == b); }
};

// How a frame's pixels are stored: 8-bit gray, 8-bit BGR (three bytes per pixel), or 16-bit
// gray (thermal; scaled by 1/256 to the 8-bit range where sampled).
enum class PixelFormat { kGray8, kBgr8, kGray16 };

// Bytes per pixel of a format.
constexpr int BytesPerPixel(PixelFormat f) {
  return f == PixelFormat::kBgr8 ? 3 : f == PixelFormat::kGray16 ? 2 : 1;
}

// A view of a frame's pixels owned by the caller: rows `stride` bytes apart.
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  std::size_t stride = 0;  // bytes from one row to the next
  PixelFormat format = PixelFormat::kGray8;

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  Size size() const { return {width, height}; }
  template <typename T>
  const T* row(int y) const {
    return reinterpret_cast<const T*>(data + static_cast<std::size_t>(y) * stride);
  }
};

// A view of rows x cols values owned elsewhere, rows `stride` values apart.
template <typename T>
struct View2D {
  T* data = nullptr;
  int rows = 0;
  int cols = 0;
  std::size_t stride = 0;  // values from one row to the next

  T* row(int r) const { return data + static_cast<std::size_t>(r) * stride; }
  // Rows [r0, r1) of the view.
  View2D RowRange(int r0, int r1) const { return {row(r0), r1 - r0, cols, stride}; }
};
using PlaneView = View2D<const float>;  // a read-only plane of floats (a sampled patch)

// An owning rows x cols array, row-major and continuous. Create() keeps the storage where it is
// large enough, so a buffer whose shape changes from call to call touches no fresh memory.
template <typename T>
class Array2D {
 public:
  Array2D() = default;
  Array2D(int rows, int cols, T value = T()) { Assign(rows, cols, value); }
  Array2D(Size size, T value = T()) : Array2D(size.height, size.width, value) {}

  // Reshapes to rows x cols; the values are unspecified (those of the old storage).
  void Create(int rows, int cols) {
    rows_ = rows;
    cols_ = cols;
    const std::size_t n = static_cast<std::size_t>(rows) * cols;
    if (data_.size() < n) data_.resize(n);
  }
  void Create(Size size) { Create(size.height, size.width); }
  // Reshapes to rows x cols, every value `value`.
  void Assign(int rows, int cols, T value = T()) {
    Create(rows, cols);
    std::fill(data(), data() + total(), value);
  }

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  Size size() const { return {cols_, rows_}; }
  std::size_t total() const { return static_cast<std::size_t>(rows_) * cols_; }
  bool empty() const { return total() == 0; }
  // Values the storage holds (>= total()): what a reshape can use without growing.
  std::size_t capacity() const { return data_.size(); }
  // Gives the storage back (empty, capacity 0).
  void Release() {
    rows_ = cols_ = 0;
    std::vector<T>().swap(data_);
  }

  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T* row(int r) { return data() + static_cast<std::size_t>(r) * cols_; }
  const T* row(int r) const { return data() + static_cast<std::size_t>(r) * cols_; }
  T& at(int r, int c) { return row(r)[c]; }
  const T& at(int r, int c) const { return row(r)[c]; }
  // A read-only view of the whole array.
  operator View2D<const T>() const {
    return {data(), rows_, cols_, static_cast<std::size_t>(cols_)};
  }

 private:
  int rows_ = 0;
  int cols_ = 0;
  std::vector<T> data_;
};

using Plane = Array2D<float>;                       // a real map: responses, windows
using ComplexPlane = Array2D<std::complex<float>>;  // a spectrum, (re, im) interleaved

}  // namespace wingman::kernels

#endif  // WINGMAN_KERNELS_TYPES_H_
