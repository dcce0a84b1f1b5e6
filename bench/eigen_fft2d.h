// The 2-D forward FFT with Eigen's FFT (kissfft, MPL-2.0), rows then columns: the alternative the
// benchmarks measure the CPU backend's own transform against (wingman-kernel-bench's `cpu-eigen`
// rows, wingman-cpu-bench's BM_FftEigen).
#ifndef WINGMAN_BENCH_EIGEN_FFT2D_H_
#define WINGMAN_BENCH_EIGEN_FFT2D_H_

#include <algorithm>
#include <complex>
#include <cstddef>
#include <vector>

#include <unsupported/Eigen/FFT>

namespace wingman::bench {

class EigenFft2d {
 public:
  EigenFft2d(int rows, int cols)
      : rows_(rows), cols_(cols), line_(std::max(rows, cols)), out_(line_.size()),
        image_(static_cast<std::size_t>(rows) * cols) {}

  // The full complex spectrum of a rows x cols real image (row-major), row-major.
  const std::vector<std::complex<float>>& Forward(const float* image) {
    line_.resize(cols_);
    for (int y = 0; y < rows_; ++y) {
      for (int x = 0; x < cols_; ++x) line_[x] = image[static_cast<std::size_t>(y) * cols_ + x];
      fft_.fwd(out_, line_);
      std::copy(out_.begin(), out_.end(), image_.begin() + static_cast<std::size_t>(y) * cols_);
    }
    line_.resize(rows_);
    for (int x = 0; x < cols_; ++x) {
      for (int y = 0; y < rows_; ++y) line_[y] = image_[static_cast<std::size_t>(y) * cols_ + x];
      fft_.fwd(out_, line_);
      for (int y = 0; y < rows_; ++y) image_[static_cast<std::size_t>(y) * cols_ + x] = out_[y];
    }
    return image_;
  }

 private:
  int rows_, cols_;
  Eigen::FFT<float> fft_;
  std::vector<std::complex<float>> line_, out_, image_;
};

}  // namespace wingman::bench

#endif  // WINGMAN_BENCH_EIGEN_FFT2D_H_
