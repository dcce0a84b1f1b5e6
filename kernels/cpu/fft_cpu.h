// The CPU backend's FFT: batched mixed-radix Stockham transforms on split complex data, with no
// dependency beyond the C++ standard library.
//
// A 1-D plan transforms `batch` sequences at once, stored element-major: element j of sequence
// b at index j * batch + b. Every butterfly then runs over a contiguous run of values (the whole
// batch, times the stride the stage has reached), which the compiler vectorizes. Lengths whose
// factors are 2, 3 and 5 use radix-4/2/3/5 butterflies; other prime factors (the scale filter's
// S = 33 = 3 x 11) a direct radix-p butterfly.
//
// The 2-D transform runs the plan down the columns (batch = the row's values, contiguous) and
// along the rows (blocks of rows transposed into a small buffer), so neither pass strides
// through memory. Real input is transformed two maps at a time as one complex map (z = a + i b)
// and the two spectra are separated by their Hermitian symmetry.
//
// Forward transforms use exp(-2 pi i j k / n), inverse ones exp(+2 pi i j k / n) scaled by 1/n
// (per axis), the conventions of cv::dft with DFT_SCALE on the inverse: tests/kernels check
// both against it. Spectra handed in or out are full complex maps, interleaved (re, im),
// row-major, zero frequency at index 0: the layout of cv::dft's DFT_COMPLEX_OUTPUT.
//
// Objects are not thread-safe: each keeps scratch buffers. The functions at the bottom use one
// transform per thread and size, kept for reuse.
#ifndef WINGMAN_KERNELS_CPU_FFT_CPU_H_
#define WINGMAN_KERNELS_CPU_FFT_CPU_H_

#include <cstddef>
#include <vector>

namespace wingman::kernels::cpu {

// One stage of a plan (FftPlan): its radix p over a stage length len, the twiddles
// w_len^(a r) for a in [0, len / p), r in [0, p) as [a * p + r], and for a radix without a
// butterfly of its own (not 2, 3, 4, 5 or 8) the p-point DFT matrix w_p^(j r) as [r * p + j].
struct FftStage {
  int radix = 1;
  std::vector<float> tw_re, tw_im;
  std::vector<double> dft_re, dft_im;
};

class FftPlan {
 public:
  explicit FftPlan(int n);  // n >= 1
  int size() const { return n_; }
  std::vector<int> radices() const;

  // Forward transform of `batch` sequences in place (element-major, split re/im); `tmp_re` and
  // `tmp_im` hold n * batch values each.
  void Forward(float* re, float* im, int batch, float* tmp_re, float* tmp_im) const;

 private:
  int n_;
  std::vector<FftStage> stages_;
};

// 2-D transforms of rows x cols maps.
class Fft2d {
 public:
  Fft2d(int rows, int cols);
  int rows() const { return rows_; }
  int cols() const { return cols_; }

  // Forward complex transform in place, split re/im, row-major.
  void Forward(float* re, float* im);
  // The full spectra of two real maps (`b` may be null: one map). `spec_a`, `spec_b`: rows x
  // cols interleaved complex.
  void ForwardRealPair(const float* a, const float* b, float* spec_a, float* spec_b);
  // The real part of the inverse transform of a full interleaved spectrum, scaled by
  // 1 / (rows cols): for a Hermitian spectrum, the real map it came from.
  void InverseToReal(const float* spec, float* out);

 private:
  void RowPass(float* re, float* im);

  int rows_, cols_;
  FftPlan col_plan_, row_plan_;
  std::size_t n_, blk_n_;
  std::vector<float> storage_;
  float *re_, *im_, *tmp_re_, *tmp_im_, *blk_re_, *blk_im_;  // in storage_
};

// 1-D transforms of real rows: `count` rows of n values, contiguous, to their full spectra
// (count rows of n interleaved complex values); and the real part of the scaled inverse of
// complex rows.
class FftRows {
 public:
  explicit FftRows(int n);
  int size() const { return plan_.size(); }
  void ForwardReal(const float* in, int count, float* spec);
  void InverseToReal(const float* spec, int count, float* out);

 private:
  FftPlan plan_;
  std::vector<float> re_, im_, tmp_re_, tmp_im_;
};

// The kernels' instruction set: AVX2 where the CPU has it, else baseline x86-64; both give the
// same results bit for bit. SetFftAvx2(false) runs the baseline kernels anyway (tests,
// benchmarks); SetFftAvx2(true) returns to AVX2 where it is available.
bool FftAvx2Available();
bool FftUsesAvx2();
void SetFftAvx2(bool enabled);

// This thread's transform of the given size, made on first use and kept.
Fft2d& ThreadFft2d(int rows, int cols);
FftRows& ThreadFftRows(int n);

}  // namespace wingman::kernels::cpu

#endif  // WINGMAN_KERNELS_CPU_FFT_CPU_H_
