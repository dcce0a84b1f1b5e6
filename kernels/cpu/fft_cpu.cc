#include "kernels/cpu/fft_cpu.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <memory>
#include <utility>

namespace wingman::kernels::cpu {
namespace {

#define WINGMAN_FFT_INLINE inline __attribute__((always_inline))
// A stage reads one buffer and writes another: its inner loops carry no dependence, which GCC
// cannot prove for the 8-16 streams of a radix-4/5/8 butterfly (too many for its run-time alias
// checks, so it would not vectorize them at all).
#define WINGMAN_FFT_IVDEP _Pragma("GCC ivdep")

// One Stockham stage of radix P over a stage length len = P m. With L = the values that share a
// twiddle (the stride reached so far times the batch), input (a + r m) L + i and output
// (P a + r) L + i for a in [0, m), r in [0, P), i in [0, L): y_r = sum_j x_j w_P^(j r) times
// w_len^(a r). Every inner loop runs over i, contiguous.

WINGMAN_FFT_INLINE void Radix2(int m, int L, const float* __restrict xr, const float* __restrict xi,
                               float* __restrict yr, float* __restrict yi, const float* wr,
                               const float* wi) {
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const float* x0r = xr + static_cast<std::size_t>(a) * L;
    const float* x0i = xi + static_cast<std::size_t>(a) * L;
    const float* x1r = x0r + q;
    const float* x1i = x0i + q;
    float* y0r = yr + static_cast<std::size_t>(2 * a) * L;
    float* y0i = yi + static_cast<std::size_t>(2 * a) * L;
    float* y1r = y0r + L;
    float* y1i = y0i + L;
    if (a == 0) {
      WINGMAN_FFT_IVDEP
      for (int i = 0; i < L; ++i) {
        const float ar = x0r[i], ai = x0i[i], br = x1r[i], bi = x1i[i];
        y0r[i] = ar + br;
        y0i[i] = ai + bi;
        y1r[i] = ar - br;
        y1i[i] = ai - bi;
      }
    } else {
      const float w1r = wr[2 * a + 1], w1i = wi[2 * a + 1];
      WINGMAN_FFT_IVDEP
      for (int i = 0; i < L; ++i) {
        const float ar = x0r[i], ai = x0i[i], br = x1r[i], bi = x1i[i];
        y0r[i] = ar + br;
        y0i[i] = ai + bi;
        const float dr = ar - br, di = ai - bi;
        y1r[i] = dr * w1r - di * w1i;
        y1i[i] = dr * w1i + di * w1r;
      }
    }
  }
}

// Radix 8: a radix-2 step across distance 4 (the odd half times w_8^k), then a radix-4
// butterfly on each half: the even half gives outputs 0, 2, 4, 6, the odd half 1, 3, 5, 7.
WINGMAN_FFT_INLINE void Radix8(int m, int L, const float* __restrict xr, const float* __restrict xi,
                               float* __restrict yr, float* __restrict yi, const float* wr,
                               const float* wi) {
  constexpr float kH = 0.70710678118654752440f;  // cos(pi / 4)
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const std::size_t in = static_cast<std::size_t>(a) * L;
    const float* x0r = xr + in;
    const float* x0i = xi + in;
    const std::size_t out = static_cast<std::size_t>(8 * a) * L;
    float* y0r = yr + out;
    float* y0i = yi + out;
    const float* w_r = wr + 8 * a;
    const float* w_i = wi + 8 * a;
    WINGMAN_FFT_IVDEP
    for (int i = 0; i < L; ++i) {
      float ar[4], ai[4], br[4], bi[4];
      for (int k = 0; k < 4; ++k) {
        const float ur = x0r[k * q + i], ui = x0i[k * q + i];
        const float vr = x0r[(k + 4) * q + i], vi = x0i[(k + 4) * q + i];
        ar[k] = ur + vr;
        ai[k] = ui + vi;
        br[k] = ur - vr;
        bi[k] = ui - vi;
      }
      // b_k times w_8^k: 1, (1 - i) / sqrt 2, -i, -(1 + i) / sqrt 2.
      {
        const float r1 = br[1], i1 = bi[1];
        br[1] = kH * (r1 + i1);
        bi[1] = kH * (i1 - r1);
        const float r2 = br[2];
        br[2] = bi[2];
        bi[2] = -r2;
        const float r3 = br[3], i3 = bi[3];
        br[3] = kH * (i3 - r3);
        bi[3] = -kH * (r3 + i3);
      }
      float outr[8], outi[8];
      for (int h = 0; h < 2; ++h) {
        const float* cr = h == 0 ? ar : br;
        const float* ci = h == 0 ? ai : bi;
        const float s02r = cr[0] + cr[2], s02i = ci[0] + ci[2];
        const float d02r = cr[0] - cr[2], d02i = ci[0] - ci[2];
        const float s13r = cr[1] + cr[3], s13i = ci[1] + ci[3];
        const float d13r = cr[1] - cr[3], d13i = ci[1] - ci[3];
        outr[h] = s02r + s13r;
        outi[h] = s02i + s13i;
        outr[h + 2] = d02r + d13i;
        outi[h + 2] = d02i - d13r;
        outr[h + 4] = s02r - s13r;
        outi[h + 4] = s02i - s13i;
        outr[h + 6] = d02r - d13i;
        outi[h + 6] = d02i + d13r;
      }
      y0r[i] = outr[0];
      y0i[i] = outi[0];
      for (int r = 1; r < 8; ++r) {
        y0r[r * L + i] = outr[r] * w_r[r] - outi[r] * w_i[r];
        y0i[r * L + i] = outr[r] * w_i[r] + outi[r] * w_r[r];
      }
    }
  }
}

WINGMAN_FFT_INLINE void Radix4(int m, int L, const float* __restrict xr, const float* __restrict xi,
                               float* __restrict yr, float* __restrict yi, const float* wr,
                               const float* wi) {
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const std::size_t in = static_cast<std::size_t>(a) * L;
    const float* x0r = xr + in;
    const float* x0i = xi + in;
    const float* x1r = x0r + q;
    const float* x1i = x0i + q;
    const float* x2r = x1r + q;
    const float* x2i = x1i + q;
    const float* x3r = x2r + q;
    const float* x3i = x2i + q;
    const std::size_t out = static_cast<std::size_t>(4 * a) * L;
    float* y0r = yr + out;
    float* y0i = yi + out;
    float* y1r = y0r + L;
    float* y1i = y0i + L;
    float* y2r = y1r + L;
    float* y2i = y1i + L;
    float* y3r = y2r + L;
    float* y3i = y2i + L;
    const float w1r = wr[4 * a + 1], w1i = wi[4 * a + 1];
    const float w2r = wr[4 * a + 2], w2i = wi[4 * a + 2];
    const float w3r = wr[4 * a + 3], w3i = wi[4 * a + 3];
    WINGMAN_FFT_IVDEP
    for (int i = 0; i < L; ++i) {
      const float s02r = x0r[i] + x2r[i], s02i = x0i[i] + x2i[i];
      const float d02r = x0r[i] - x2r[i], d02i = x0i[i] - x2i[i];
      const float s13r = x1r[i] + x3r[i], s13i = x1i[i] + x3i[i];
      const float d13r = x1r[i] - x3r[i], d13i = x1i[i] - x3i[i];
      // y1 = d02 - i d13, y2 = s02 - s13, y3 = d02 + i d13, each times its twiddle.
      const float t1r = d02r + d13i, t1i = d02i - d13r;
      const float t2r = s02r - s13r, t2i = s02i - s13i;
      const float t3r = d02r - d13i, t3i = d02i + d13r;
      y0r[i] = s02r + s13r;
      y0i[i] = s02i + s13i;
      y1r[i] = t1r * w1r - t1i * w1i;
      y1i[i] = t1r * w1i + t1i * w1r;
      y2r[i] = t2r * w2r - t2i * w2i;
      y2i[i] = t2r * w2i + t2i * w2r;
      y3r[i] = t3r * w3r - t3i * w3i;
      y3i[i] = t3r * w3i + t3i * w3r;
    }
  }
}

WINGMAN_FFT_INLINE void Radix3(int m, int L, const float* __restrict xr, const float* __restrict xi,
                               float* __restrict yr, float* __restrict yi, const float* wr,
                               const float* wi) {
  constexpr float kC = -0.5f;                    // cos(2 pi / 3)
  constexpr float kS = 0.86602540378443864676f;  // sin(2 pi / 3)
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const std::size_t in = static_cast<std::size_t>(a) * L;
    const float* x0r = xr + in;
    const float* x0i = xi + in;
    const float* x1r = x0r + q;
    const float* x1i = x0i + q;
    const float* x2r = x1r + q;
    const float* x2i = x1i + q;
    const std::size_t out = static_cast<std::size_t>(3 * a) * L;
    float* y0r = yr + out;
    float* y0i = yi + out;
    float* y1r = y0r + L;
    float* y1i = y0i + L;
    float* y2r = y1r + L;
    float* y2i = y1i + L;
    const float w1r = wr[3 * a + 1], w1i = wi[3 * a + 1];
    const float w2r = wr[3 * a + 2], w2i = wi[3 * a + 2];
    WINGMAN_FFT_IVDEP
    for (int i = 0; i < L; ++i) {
      const float tr = x1r[i] + x2r[i], ti = x1i[i] + x2i[i];
      const float dr = x1r[i] - x2r[i], di = x1i[i] - x2i[i];
      const float ar = x0r[i] + kC * tr, ai = x0i[i] + kC * ti;
      // y1 = a - i s d, y2 = a + i s d.
      const float u1r = ar + kS * di, u1i = ai - kS * dr;
      const float u2r = ar - kS * di, u2i = ai + kS * dr;
      y0r[i] = x0r[i] + tr;
      y0i[i] = x0i[i] + ti;
      y1r[i] = u1r * w1r - u1i * w1i;
      y1i[i] = u1r * w1i + u1i * w1r;
      y2r[i] = u2r * w2r - u2i * w2i;
      y2i[i] = u2r * w2i + u2i * w2r;
    }
  }
}

WINGMAN_FFT_INLINE void Radix5(int m, int L, const float* __restrict xr, const float* __restrict xi,
                               float* __restrict yr, float* __restrict yi, const float* wr,
                               const float* wi) {
  constexpr float kC1 = 0.30901699437494742410f;   // cos(2 pi / 5)
  constexpr float kC2 = -0.80901699437494742410f;  // cos(4 pi / 5)
  constexpr float kS1 = 0.95105651629515357212f;   // sin(2 pi / 5)
  constexpr float kS2 = 0.58778525229247312917f;   // sin(4 pi / 5)
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const std::size_t in = static_cast<std::size_t>(a) * L;
    const float* x0r = xr + in;
    const float* x0i = xi + in;
    const float* x1r = x0r + q;
    const float* x1i = x0i + q;
    const float* x2r = x1r + q;
    const float* x2i = x1i + q;
    const float* x3r = x2r + q;
    const float* x3i = x2i + q;
    const float* x4r = x3r + q;
    const float* x4i = x3i + q;
    const std::size_t out = static_cast<std::size_t>(5 * a) * L;
    float* y0r = yr + out;
    float* y0i = yi + out;
    float* y1r = y0r + L;
    float* y1i = y0i + L;
    float* y2r = y1r + L;
    float* y2i = y1i + L;
    float* y3r = y2r + L;
    float* y3i = y2i + L;
    float* y4r = y3r + L;
    float* y4i = y3i + L;
    const float w1r = wr[5 * a + 1], w1i = wi[5 * a + 1];
    const float w2r = wr[5 * a + 2], w2i = wi[5 * a + 2];
    const float w3r = wr[5 * a + 3], w3i = wi[5 * a + 3];
    const float w4r = wr[5 * a + 4], w4i = wi[5 * a + 4];
    WINGMAN_FFT_IVDEP
    for (int i = 0; i < L; ++i) {
      const float t1r = x1r[i] + x4r[i], t1i = x1i[i] + x4i[i];
      const float t2r = x2r[i] + x3r[i], t2i = x2i[i] + x3i[i];
      const float d1r = x1r[i] - x4r[i], d1i = x1i[i] - x4i[i];
      const float d2r = x2r[i] - x3r[i], d2i = x2i[i] - x3i[i];
      const float a1r = x0r[i] + kC1 * t1r + kC2 * t2r, a1i = x0i[i] + kC1 * t1i + kC2 * t2i;
      const float a2r = x0r[i] + kC2 * t1r + kC1 * t2r, a2i = x0i[i] + kC2 * t1i + kC1 * t2i;
      const float b1r = kS1 * d1r + kS2 * d2r, b1i = kS1 * d1i + kS2 * d2i;
      const float b2r = kS2 * d1r - kS1 * d2r, b2i = kS2 * d1i - kS1 * d2i;
      // y1 = a1 - i b1, y4 = a1 + i b1, y2 = a2 - i b2, y3 = a2 + i b2.
      const float u1r = a1r + b1i, u1i = a1i - b1r;
      const float u4r = a1r - b1i, u4i = a1i + b1r;
      const float u2r = a2r + b2i, u2i = a2i - b2r;
      const float u3r = a2r - b2i, u3i = a2i + b2r;
      y0r[i] = x0r[i] + t1r + t2r;
      y0i[i] = x0i[i] + t1i + t2i;
      y1r[i] = u1r * w1r - u1i * w1i;
      y1i[i] = u1r * w1i + u1i * w1r;
      y2r[i] = u2r * w2r - u2i * w2i;
      y2i[i] = u2r * w2i + u2i * w2r;
      y3r[i] = u3r * w3r - u3i * w3i;
      y3i[i] = u3r * w3i + u3i * w3r;
      y4r[i] = u4r * w4r - u4i * w4i;
      y4i[i] = u4r * w4i + u4i * w4r;
    }
  }
}

// Any radix p: the direct p-point DFT (the plan's matrix `cr`/`ci`, [r * p + j]), summed in
// double precision (the scale filter's S = 33 = 3 x 11 runs its radix-11 stage here; float sums
// of 11 terms were twice as far from an exact DFT as cv::dft), then the twiddles.
void RadixGeneric(int p, int m, int L, const float* __restrict xr, const float* __restrict xi,
                  float* __restrict yr, float* __restrict yi, const float* wr, const float* wi,
                  const double* cr, const double* ci) {
  std::vector<double> accr(static_cast<std::size_t>(L)), acci(accr.size());
  const std::size_t q = static_cast<std::size_t>(m) * L;
  for (int a = 0; a < m; ++a) {
    const float* x0r = xr + static_cast<std::size_t>(a) * L;
    const float* x0i = xi + static_cast<std::size_t>(a) * L;
    for (int r = 0; r < p; ++r) {
      std::fill(accr.begin(), accr.end(), 0.0);
      std::fill(acci.begin(), acci.end(), 0.0);
      for (int j = 0; j < p; ++j) {
        const double c = cr[r * p + j], s = ci[r * p + j];
        const float* jr = x0r + j * q;
        const float* ji = x0i + j * q;
        WINGMAN_FFT_IVDEP
        for (int i = 0; i < L; ++i) {
          accr[i] += jr[i] * c - ji[i] * s;
          acci[i] += jr[i] * s + ji[i] * c;
        }
      }
      float* outr = yr + static_cast<std::size_t>(p * a + r) * L;
      float* outi = yi + static_cast<std::size_t>(p * a + r) * L;
      if (a > 0 && r > 0) {
        const double w_r = wr[p * a + r], w_i = wi[p * a + r];
        WINGMAN_FFT_IVDEP
        for (int i = 0; i < L; ++i) {
          outr[i] = static_cast<float>(accr[i] * w_r - acci[i] * w_i);
          outi[i] = static_cast<float>(accr[i] * w_i + acci[i] * w_r);
        }
      } else {
        WINGMAN_FFT_IVDEP
        for (int i = 0; i < L; ++i) {
          outr[i] = static_cast<float>(accr[i]);
          outi[i] = static_cast<float>(acci[i]);
        }
      }
    }
  }
}

// The stages of a plan over `batch` sequences; the result ends in (re, im).
WINGMAN_FFT_INLINE void RunStagesImpl(int n, const std::vector<FftStage>& stages, float* re,
                                      float* im, int batch, float* tmp_re, float* tmp_im) {
  float* xr = re;
  float* xi = im;
  float* yr = tmp_re;
  float* yi = tmp_im;
  int len = n;
  int L = batch;
  for (const FftStage& stage : stages) {
    const int p = stage.radix;
    const int m = len / p;
    const float* wr = stage.tw_re.data();
    const float* wi = stage.tw_im.data();
    switch (p) {
      case 2:
        Radix2(m, L, xr, xi, yr, yi, wr, wi);
        break;
      case 3:
        Radix3(m, L, xr, xi, yr, yi, wr, wi);
        break;
      case 4:
        Radix4(m, L, xr, xi, yr, yi, wr, wi);
        break;
      case 5:
        Radix5(m, L, xr, xi, yr, yi, wr, wi);
        break;
      case 8:
        Radix8(m, L, xr, xi, yr, yi, wr, wi);
        break;
      default:
        RadixGeneric(p, m, L, xr, xi, yr, yi, wr, wi, stage.dft_re.data(), stage.dft_im.data());
        break;
    }
    std::swap(xr, yr);
    std::swap(xi, yi);
    len = m;
    L *= p;
  }
  if (xr != re) {
    const std::size_t total = static_cast<std::size_t>(n) * batch;
    std::copy(xr, xr + total, re);
    std::copy(xi, xi + total, im);
  }
}

// out[c][r] = in[r][c] for an r x c block of a matrix with row stride `in_stride`, into a
// matrix with row stride `out_stride`.
WINGMAN_FFT_INLINE void TransposeImpl(const float* in, int rows, int cols, int in_stride,
                                      float* out, int out_stride) {
  constexpr int kTile = 8;
  for (int r0 = 0; r0 < rows; r0 += kTile) {
    const int r1 = std::min(rows, r0 + kTile);
    for (int c0 = 0; c0 < cols; c0 += kTile) {
      const int c1 = std::min(cols, c0 + kTile);
      for (int r = r0; r < r1; ++r) {
        for (int c = c0; c < c1; ++c) out[c * out_stride + r] = in[r * in_stride + c];
      }
    }
  }
}

// Each kernel twice: for any x86-64 (SSE2, 4 lanes) and for AVX2 (8 lanes), chosen once by the
// CPU the process runs on. GCC inlines the bodies above into both. FMA is left out on purpose:
// the butterflies are element-wise, so without fused multiply-adds the two give the same floats
// bit for bit (FftTest.Avx2AndBaselineAgreeBitForBit), and a track does not depend on the
// machine's instruction set. With FMA the transforms were no faster (the butterflies are bound
// by memory) and 77 % of a 45x50 spectrum's values differed from the baseline's in their last
// bits, which the tracker's bifurcations turn into different tracks.
#if defined(__x86_64__) && defined(__GNUC__)
#define WINGMAN_FFT_AVX2 1
#define WINGMAN_FFT_VARIANTS(name, params, args) \
  void name##Base params { name##Impl args; }    \
  __attribute__((target("avx2"))) void name##Avx2 params { name##Impl args; }
#else
#define WINGMAN_FFT_AVX2 0
#define WINGMAN_FFT_VARIANTS(name, params, args) \
  void name##Base params { name##Impl args; }
#endif

WINGMAN_FFT_VARIANTS(RunStages,
                     (int n, const std::vector<FftStage>& stages, float* re, float* im, int batch,
                      float* tmp_re, float* tmp_im),
                     (n, stages, re, im, batch, tmp_re, tmp_im))
WINGMAN_FFT_VARIANTS(Transpose,
                     (const float* in, int rows, int cols, int in_stride, float* out,
                      int out_stride),
                     (in, rows, cols, in_stride, out, out_stride))

std::atomic<bool>& Avx2Enabled() {
#if WINGMAN_FFT_AVX2
  static std::atomic<bool> enabled{__builtin_cpu_supports("avx2") != 0};
#else
  static std::atomic<bool> enabled{false};
#endif
  return enabled;
}

bool UseAvx2() { return Avx2Enabled().load(std::memory_order_relaxed); }

void RunStages(int n, const std::vector<FftStage>& stages, float* re, float* im, int batch,
               float* tmp_re, float* tmp_im) {
#if WINGMAN_FFT_AVX2
  if (UseAvx2()) return RunStagesAvx2(n, stages, re, im, batch, tmp_re, tmp_im);
#endif
  RunStagesBase(n, stages, re, im, batch, tmp_re, tmp_im);
}

void TransposeAny(const float* in, int rows, int cols, int in_stride, float* out, int out_stride) {
#if WINGMAN_FFT_AVX2
  if (UseAvx2()) return TransposeAvx2(in, rows, cols, in_stride, out, out_stride);
#endif
  TransposeBase(in, rows, cols, in_stride, out, out_stride);
}

// Rows transposed per block of the 2-D row pass: a block's values and scratch stay in L1.
constexpr int kRowBlock = 32;
// Floats between arrays (5 cache lines).
constexpr std::size_t kPad = 80;

}  // namespace

FftPlan::FftPlan(int n) : n_(n) {
  // The factors of 2 as radix-8 stages where they can be, the rest as one 4 or 2; an 8 and a 2
  // become two 4s (one pass less: 128 as 8 x 4 x 4 is 1.1x faster than 8 x 8 x 2).
  std::vector<int> radices;
  int r = n;
  int twos = 0;
  while (r % 2 == 0) {
    ++twos;
    r /= 2;
  }
  int eights = twos / 3;
  const int rest = twos % 3;
  if (rest == 1 && eights > 0) --eights;
  radices.assign(eights, 8);
  if (rest == 2) radices.push_back(4);
  if (rest == 1) {
    if (twos >= 4) {
      radices.push_back(4);
      radices.push_back(4);
    } else {
      radices.push_back(2);
    }
  }
  while (r % 3 == 0) {
    radices.push_back(3);
    r /= 3;
  }
  while (r % 5 == 0) {
    radices.push_back(5);
    r /= 5;
  }
  for (int p = 7; r > 1; p += 2) {
    while (r % p == 0) {
      radices.push_back(p);
      r /= p;
    }
  }
  int len = n;
  for (const int p : radices) {
    const int m = len / p;
    FftStage stage;
    stage.radix = p;
    stage.tw_re.resize(static_cast<std::size_t>(m) * p);
    stage.tw_im.resize(stage.tw_re.size());
    for (int a = 0; a < m; ++a) {
      for (int b = 0; b < p; ++b) {
        const double t = -2.0 * M_PI * static_cast<double>(a) * b / len;
        stage.tw_re[a * p + b] = static_cast<float>(std::cos(t));
        stage.tw_im[a * p + b] = static_cast<float>(std::sin(t));
      }
    }
    if (p != 2 && p != 3 && p != 4 && p != 5 && p != 8) {
      stage.dft_re.resize(static_cast<std::size_t>(p) * p);
      stage.dft_im.resize(stage.dft_re.size());
      for (int q = 0; q < p; ++q) {
        for (int j = 0; j < p; ++j) {
          const double t = -2.0 * M_PI * static_cast<double>((static_cast<long>(j) * q) % p) / p;
          stage.dft_re[q * p + j] = std::cos(t);
          stage.dft_im[q * p + j] = std::sin(t);
        }
      }
    }
    stages_.push_back(std::move(stage));
    len = m;
  }
}

std::vector<int> FftPlan::radices() const {
  std::vector<int> r;
  for (const FftStage& stage : stages_) r.push_back(stage.radix);
  return r;
}

void FftPlan::Forward(float* re, float* im, int batch, float* tmp_re, float* tmp_im) const {
  RunStages(n_, stages_, re, im, batch, tmp_re, tmp_im);
}

// ---------------------------------------------------------------- 2-D

Fft2d::Fft2d(int rows, int cols)
    : rows_(rows),
      cols_(cols),
      col_plan_(rows),
      row_plan_(cols),
      n_(static_cast<std::size_t>(rows) * cols),
      blk_n_(static_cast<std::size_t>(cols) * kRowBlock) {
  // The arrays start at different offsets modulo 4 KiB: on power-of-two sizes a stage's loads
  // and stores would otherwise alias in the cache (1.08x slower at 128 x 128).
  const std::size_t stride = n_ + kPad;
  const std::size_t blk_stride = blk_n_ + kPad;
  storage_.assign(4 * stride + 2 * blk_stride + kPad, 0.f);
  re_ = storage_.data();
  im_ = re_ + stride;
  tmp_re_ = im_ + stride;
  tmp_im_ = tmp_re_ + stride;
  blk_re_ = tmp_im_ + stride;
  blk_im_ = blk_re_ + blk_stride;
}

void Fft2d::RowPass(float* re, float* im) {
  // tmp_ is free here: the block's transform uses its first cols x block values.
  for (int y0 = 0; y0 < rows_; y0 += kRowBlock) {
    const int b = std::min(kRowBlock, rows_ - y0);
    float* row_re = re + static_cast<std::size_t>(y0) * cols_;
    float* row_im = im + static_cast<std::size_t>(y0) * cols_;
    TransposeAny(row_re, b, cols_, cols_, blk_re_, b);
    TransposeAny(row_im, b, cols_, cols_, blk_im_, b);
    row_plan_.Forward(blk_re_, blk_im_, b, tmp_re_, tmp_im_);
    TransposeAny(blk_re_, cols_, b, b, row_re, cols_);
    TransposeAny(blk_im_, cols_, b, b, row_im, cols_);
  }
}

void Fft2d::Forward(float* re, float* im) {
  col_plan_.Forward(re, im, cols_, tmp_re_, tmp_im_);
  RowPass(re, im);
}

void Fft2d::ForwardRealPair(const float* a, const float* b, float* spec_a, float* spec_b) {
  std::copy(a, a + n_, re_);
  if (b != nullptr) {
    std::copy(b, b + n_, im_);
  } else {
    std::fill(im_, im_ + n_, 0.f);
  }
  Forward(re_, im_);
  const float* zr = re_;
  const float* zi = im_;
  for (int y = 0; y < rows_; ++y) {
    const int my = y == 0 ? 0 : rows_ - y;
    for (int x = 0; x < cols_; ++x) {
      const int mx = x == 0 ? 0 : cols_ - x;
      const std::size_t k = static_cast<std::size_t>(y) * cols_ + x;
      const std::size_t km = static_cast<std::size_t>(my) * cols_ + mx;
      // A = (Z[k] + conj Z[-k]) / 2, B = (Z[k] - conj Z[-k]) / 2i: exactly Hermitian, as the
      // spectrum of a real map is (with b = 0 too: rounding leaves Z[k] and Z[-k] apart).
      spec_a[2 * k] = 0.5f * (zr[k] + zr[km]);
      spec_a[2 * k + 1] = 0.5f * (zi[k] - zi[km]);
      if (b == nullptr) continue;
      spec_b[2 * k] = 0.5f * (zi[k] + zi[km]);
      spec_b[2 * k + 1] = 0.5f * (zr[km] - zr[k]);
    }
  }
}

void Fft2d::InverseToReal(const float* spec, float* out) {
  // Re(IDFT(X)) = Re(DFT(conj X)) / N.
  for (std::size_t k = 0; k < n_; ++k) {
    re_[k] = spec[2 * k];
    im_[k] = -spec[2 * k + 1];
  }
  Forward(re_, im_);
  const float scale = 1.f / static_cast<float>(n_);
  for (std::size_t k = 0; k < n_; ++k) out[k] = re_[k] * scale;
}

// ---------------------------------------------------------------- rows

FftRows::FftRows(int n) : plan_(n) {}

void FftRows::ForwardReal(const float* in, int count, float* spec) {
  const int n = plan_.size();
  const int pairs = (count + 1) / 2;
  const std::size_t total = static_cast<std::size_t>(n) * pairs;
  re_.resize(total);
  im_.resize(total);
  tmp_re_.resize(total);
  tmp_im_.resize(total);
  // Rows 2p and 2p + 1 as one complex sequence, element-major: [j * pairs + p].
  for (int p = 0; p < pairs; ++p) {
    const float* a = in + static_cast<std::size_t>(2 * p) * n;
    const bool has_b = 2 * p + 1 < count;
    for (int j = 0; j < n; ++j) {
      re_[static_cast<std::size_t>(j) * pairs + p] = a[j];
      im_[static_cast<std::size_t>(j) * pairs + p] = has_b ? a[n + j] : 0.f;
    }
  }
  plan_.Forward(re_.data(), im_.data(), pairs, tmp_re_.data(), tmp_im_.data());
  for (int p = 0; p < pairs; ++p) {
    float* sa = spec + static_cast<std::size_t>(2 * p) * n * 2;
    float* sb = sa + static_cast<std::size_t>(n) * 2;
    const bool has_b = 2 * p + 1 < count;
    for (int j = 0; j < n; ++j) {
      const std::size_t k = static_cast<std::size_t>(j) * pairs + p;
      const std::size_t km = static_cast<std::size_t>(j == 0 ? 0 : n - j) * pairs + p;
      sa[2 * j] = 0.5f * (re_[k] + re_[km]);
      sa[2 * j + 1] = 0.5f * (im_[k] - im_[km]);
      if (!has_b) continue;
      sb[2 * j] = 0.5f * (im_[k] + im_[km]);
      sb[2 * j + 1] = 0.5f * (re_[km] - re_[k]);
    }
  }
}

void FftRows::InverseToReal(const float* spec, int count, float* out) {
  const int n = plan_.size();
  const std::size_t total = static_cast<std::size_t>(n) * count;
  re_.resize(total);
  im_.resize(total);
  tmp_re_.resize(total);
  tmp_im_.resize(total);
  for (int r = 0; r < count; ++r) {
    for (int j = 0; j < n; ++j) {
      const std::size_t s = (static_cast<std::size_t>(r) * n + j) * 2;
      re_[static_cast<std::size_t>(j) * count + r] = spec[s];
      im_[static_cast<std::size_t>(j) * count + r] = -spec[s + 1];
    }
  }
  plan_.Forward(re_.data(), im_.data(), count, tmp_re_.data(), tmp_im_.data());
  const float scale = 1.f / static_cast<float>(n);
  for (int r = 0; r < count; ++r) {
    for (int j = 0; j < n; ++j) {
      out[static_cast<std::size_t>(r) * n + j] =
          re_[static_cast<std::size_t>(j) * count + r] * scale;
    }
  }
}

bool FftAvx2Available() {
#if WINGMAN_FFT_AVX2
  return __builtin_cpu_supports("avx2") != 0;
#else
  return false;
#endif
}

bool FftUsesAvx2() { return UseAvx2(); }

void SetFftAvx2(bool enabled) { Avx2Enabled().store(enabled && FftAvx2Available()); }

// ---------------------------------------------------------------- per-thread transforms

Fft2d& ThreadFft2d(int rows, int cols) {
  thread_local std::map<std::pair<int, int>, std::unique_ptr<Fft2d>> cache;
  std::unique_ptr<Fft2d>& f = cache[{rows, cols}];
  if (!f) f = std::make_unique<Fft2d>(rows, cols);
  return *f;
}

FftRows& ThreadFftRows(int n) {
  thread_local std::map<int, std::unique_ptr<FftRows>> cache;
  std::unique_ptr<FftRows>& f = cache[n];
  if (!f) f = std::make_unique<FftRows>(n);
  return *f;
}

}  // namespace wingman::kernels::cpu
