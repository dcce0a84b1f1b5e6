#include "kernels/cpu/spectral_cpu.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>

#include "kernels/cpu/fft_cpu.h"
#include "kernels/cpu/parallel_cpu.h"

namespace wingman::kernels::cpu {
namespace {

using Complex = std::complex<float>;

// A spectrum's values as interleaved (re, im) floats, the transforms' layout.
inline float* Floats(ComplexPlane& m) { return reinterpret_cast<float*>(m.data()); }
inline const float* Floats(const ComplexPlane& m) {
  return reinterpret_cast<const float*>(m.data());
}
inline float* Floats(ComplexPlane& m, int row) { return reinterpret_cast<float*>(m.row(row)); }
inline const float* Floats(const ComplexPlane& m, int row) {
  return reinterpret_cast<const float*>(m.row(row));
}

// The spectral inner loops, written on interleaved (re, im) floats so that they vectorize
// (std::complex multiplication carries NaN/inf recovery branches that block the vectorizer).

// g += conj(a) . z over n complex values (the channel sum of eq. 7).
void AccumulateConjProduct(const float* __restrict a, const float* __restrict z,
                           float* __restrict g, int n) {
  for (int i = 0; i < 2 * n; i += 2) {
    g[i] += a[i] * z[i] + a[i + 1] * z[i + 1];
    g[i + 1] += a[i] * z[i + 1] - a[i + 1] * z[i];
  }
}

// a = (1 - eta) a + eta conj(y) . f and b += |f|^2 over n values (eqs. 4 and 6, numerator).
void BlendNumerator(const float* __restrict y, const float* __restrict f, float eta,
                    float* __restrict a, float* __restrict b, int n) {
  const float keep = 1.f - eta;
  for (int i = 0; i < n; ++i) {
    const float fr = f[2 * i], fi = f[2 * i + 1];
    const float yr = y[2 * i], yi = y[2 * i + 1];
    a[2 * i] = keep * a[2 * i] + eta * (yr * fr + yi * fi);
    a[2 * i + 1] = keep * a[2 * i + 1] + eta * (yr * fi - yi * fr);
    b[i] += fr * fr + fi * fi;
  }
}

// Circular distance of index i from 0 on a ring of n.
inline int Wrap(int i, int n) { return i <= n / 2 ? i : i - n; }

// Vertex offset of the parabola through (-1, l), (0, c), (1, r), clamped to [-0.5, 0.5].
inline float ParabolaOffset(float l, float c, float r) {
  const float denom = l - 2.f * c + r;
  if (denom >= 0.f) return 0.f;  // not a maximum
  return std::clamp(0.5f * (l - r) / denom, -0.5f, 0.5f);
}

}  // namespace

std::vector<float> HannWindow(int n) {
  std::vector<float> w(n);
  for (int i = 0; i < n; ++i) {
    w[i] = static_cast<float>(0.5 * (1.0 - std::cos(2.0 * M_PI * (i + 1) / (n + 1))));
  }
  return w;
}

std::vector<float> ScaleHannWindow(int n) {
  std::vector<float> w(n, 1.f);
  for (int i = 0; n > 1 && i < n; ++i) {
    w[i] = static_cast<float>(0.5 * (1.0 - std::cos(2.0 * M_PI * i / (n - 1))));
  }
  return w;
}

ComplexPlane GaussianLabelSpectrum2D(const Size& size, float sigma) {
  Plane label(size);
  const float inv = -0.5f / (sigma * sigma);
  for (int y = 0; y < size.height; ++y) {
    const int dy = Wrap(y, size.height);
    for (int x = 0; x < size.width; ++x) {
      const int dx = Wrap(x, size.width);
      label.at(y, x) = std::exp(inv * static_cast<float>(dx * dx + dy * dy));
    }
  }
  ComplexPlane spectrum(size);
  ThreadFft2d(size.height, size.width)
      .ForwardRealPair(label.data(), nullptr, Floats(spectrum), nullptr);
  return spectrum;
}

ComplexPlane GaussianLabelSpectrum1D(int n, float sigma) {
  Plane label(1, n);
  const float mid = 0.5f * static_cast<float>(n - 1);
  for (int i = 0; i < n; ++i) {
    const float d = static_cast<float>(i) - mid;
    label.at(0, i) = std::exp(-0.5f * d * d / (sigma * sigma));
  }
  ComplexPlane spectrum(1, n);
  ThreadFftRows(n).ForwardReal(label.data(), 1, Floats(spectrum));
  return spectrum;
}

PeakStats AnalyzeResponse(const PlaneView& response, int exclusion_radius) {
  const int rows = response.rows;
  const int cols = response.cols;
  assert(rows >= 1 && cols >= 1);
  PeakStats s;
  // The extremes, and the first maximum in row-major order.
  float lo = response.row(0)[0], hi = lo;
  for (int y = 0; y < rows; ++y) {
    const float* row = response.row(y);
    for (int x = 0; x < cols; ++x) {
      if (row[x] > hi) {
        hi = row[x];
        s.peak = {x, y};
      }
      lo = std::min(lo, row[x]);
    }
  }
  const double min_v = lo, max_v = hi;
  s.value = hi;

  // Sub-cell refinement (circular neighbours).
  auto at = [&](int y, int x) { return response.row((y + rows) % rows)[(x + cols) % cols]; };
  const int px = s.peak.x;
  const int py = s.peak.y;
  const float ox = cols >= 3 ? ParabolaOffset(at(py, px - 1), s.value, at(py, px + 1)) : 0.f;
  const float oy = rows >= 3 ? ParabolaOffset(at(py - 1, px), s.value, at(py + 1, px)) : 0.f;
  s.shift = {static_cast<float>(Wrap(px, cols)) + ox, static_cast<float>(Wrap(py, rows)) + oy};

  // PSR over the sidelobe; APCE over the whole map.
  double sum = 0.0, sum_sq = 0.0, energy = 0.0;
  int count = 0;
  for (int y = 0; y < rows; ++y) {
    const float* row = response.row(y);
    int dy = std::abs(y - py);
    dy = std::min(dy, rows - dy);
    for (int x = 0; x < cols; ++x) {
      const double v = row[x];
      const double d = v - min_v;
      energy += d * d;
      int dx = std::abs(x - px);
      dx = std::min(dx, cols - dx);
      if (dx <= exclusion_radius && dy <= exclusion_radius) continue;
      sum += v;
      sum_sq += v * v;
      ++count;
    }
  }
  if (count >= 2) {
    const double mean = sum / count;
    const double var = std::max(0.0, sum_sq / count - mean * mean);
    const double sd = std::sqrt(var);
    s.psr = sd > 1e-12 ? static_cast<float>((max_v - mean) / sd) : 0.f;
  }
  const double mean_energy = energy / (static_cast<double>(rows) * cols);
  s.apce = mean_energy > 1e-20
               ? static_cast<float>((max_v - min_v) * (max_v - min_v) / mean_energy)
               : 0.f;
  return s;
}

ScalePeakStats AnalyzeScaleResponse(const float* v, int n, int exclusion_radius) {
  ScalePeakStats s;
  if (n <= 0) return s;
  const int best = static_cast<int>(std::max_element(v, v + n) - v);
  float offset = 0.f;
  if (best > 0 && best < n - 1) {
    const float denom = v[best - 1] - 2.f * v[best] + v[best + 1];
    if (denom < 0.f) offset = std::clamp(0.5f * (v[best - 1] - v[best + 1]) / denom, -.5f, .5f);
  }
  double sum = 0.0, sum_sq = 0.0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    if (std::abs(i - best) <= exclusion_radius) continue;
    sum += v[i];
    sum_sq += static_cast<double>(v[i]) * v[i];
    ++count;
  }
  if (count >= 2) {
    const double mean = sum / count;
    const double sd = std::sqrt(std::max(0.0, sum_sq / count - mean * mean));
    s.psr = sd > 1e-12 ? static_cast<float>((v[best] - mean) / sd) : 0.f;
  }
  s.best = best;
  s.peak = v[best];
  s.peak_offset = static_cast<float>(best - (n - 1) / 2) + offset;
  return s;
}

// ---------------------------------------------------------------- translation filter

TranslationFilterCpu::TranslationFilterCpu(const TranslationSpec& spec) : spec_(spec) {
  const std::vector<float> wy = HannWindow(spec.cells.height);
  const std::vector<float> wx = HannWindow(spec.cells.width);
  window_.Create(spec.cells);
  for (int y = 0; y < spec.cells.height; ++y) {
    for (int x = 0; x < spec.cells.width; ++x) window_.at(y, x) = wy[y] * wx[x];
  }
  label_spectrum_ = GaussianLabelSpectrum2D(spec.cells, spec.label_sigma);
}

void TranslationFilterCpu::Transform(const FeatureMap& features, std::vector<ComplexPlane>* spectra,
                                     bool parallel) const {
  assert(features.rows == spec_.cells.height && features.cols == spec_.cells.width);
  spectra->resize(features.channels);
  for (ComplexPlane& s : *spectra) s.Create(spec_.cells);
  // Channels 2p and 2p + 1 as one complex transform (kernels/cpu/fft_cpu.h).
  const int n = spec_.cells.area();
  const int pairs = (features.channels + 1) / 2;
  ParallelFor(pairs, parallel, [&](int begin, int end) {
    Fft2d& fft = ThreadFft2d(spec_.cells.height, spec_.cells.width);
    std::vector<float> windowed(2 * static_cast<std::size_t>(n));
    const float* w = window_.data();
    for (int p = begin; p < end; ++p) {
      const int c = 2 * p;
      const bool second = c + 1 < features.channels;
      for (int k = 0; k < (second ? 2 : 1); ++k) {
        const float* plane = features.channel(c + k);
        float* out = windowed.data() + static_cast<std::size_t>(k) * n;
        for (int i = 0; i < n; ++i) out[i] = plane[i] * w[i];
      }
      fft.ForwardRealPair(windowed.data(), second ? windowed.data() + n : nullptr,
                          Floats((*spectra)[c]), second ? Floats((*spectra)[c + 1]) : nullptr);
    }
  });
}

void TranslationFilterCpu::Update(const std::vector<ComplexPlane>& spectra, float learning_rate) {
  const int n = spec_.cells.area();
  const float eta = trained_ ? learning_rate : 1.f;
  if (!trained_) {
    num_.assign(spectra.size(), ComplexPlane(spec_.cells));
    den_.Assign(spec_.cells.height, spec_.cells.width, 0.f);
  }
  std::vector<float> b_new(n, 0.f);
  for (size_t c = 0; c < spectra.size(); ++c) {
    // Eq. 4 (A^l = conj(Y) F^l, B += |F^l|^2) blended by eq. 6.
    BlendNumerator(Floats(label_spectrum_), Floats(spectra[c]), eta, Floats(num_[c]), b_new.data(),
                   n);
  }
  float* b = den_.data();
  for (int i = 0; i < n; ++i) b[i] = (1.f - eta) * b[i] + eta * b_new[i];
  trained_ = true;
}

void TranslationFilterCpu::Respond(const std::vector<ComplexPlane>& spectra,
                                   Plane* response) const {
  assert(trained_ && spectra.size() == num_.size());
  const int n = spec_.cells.area();
  ComplexPlane acc(spec_.cells);
  Complex* g = acc.data();
  for (size_t c = 0; c < spectra.size(); ++c) {
    AccumulateConjProduct(Floats(num_[c]), Floats(spectra[c]), Floats(acc), n);
  }
  const float* b = den_.data();
  for (int i = 0; i < n; ++i) g[i] /= (b[i] + spec_.lambda);  // eq. 7
  response->Create(spec_.cells);
  ThreadFft2d(spec_.cells.height, spec_.cells.width).InverseToReal(Floats(acc), response->data());
}

TranslationFilterState TranslationFilterCpu::State() const {
  assert(trained_);
  return {num_, den_};
}

void TranslationFilterCpu::SetState(const TranslationFilterState& state) {
  num_ = state.numerators;
  den_ = state.denominator;
  trained_ = true;
}

// ---------------------------------------------------------------- scale filter

ScaleFilterCpu::ScaleFilterCpu(const ScaleSpec& spec, int feature_dim)
    : spec_(spec), dim_(feature_dim) {
  window_ = ScaleHannWindow(spec.num_scales);
  label_spectrum_ = GaussianLabelSpectrum1D(spec.num_scales, spec.label_sigma);
}

void ScaleFilterCpu::Transform(const Plane& samples, ComplexPlane* spectrum) const {
  assert(samples.rows() == dim_ && samples.cols() == spec_.num_scales);
  Plane windowed = samples;
  for (int r = 0; r < dim_; ++r) {
    float* row = windowed.row(r);
    for (int n = 0; n < spec_.num_scales; ++n) row[n] *= window_[n];
  }
  spectrum->Create(dim_, spec_.num_scales);
  ThreadFftRows(spec_.num_scales).ForwardReal(windowed.data(), dim_, Floats(*spectrum));
}

void ScaleFilterCpu::Update(const ComplexPlane& spectrum, float learning_rate) {
  const int s = spec_.num_scales;
  const float eta = trained_ ? learning_rate : 1.f;
  if (!trained_) {
    num_.Assign(dim_, s);
    den_.Assign(1, s, 0.f);
  }
  std::vector<float> b_new(s, 0.f);
  for (int r = 0; r < dim_; ++r) {
    BlendNumerator(Floats(label_spectrum_), Floats(spectrum, r), eta, Floats(num_, r), b_new.data(),
                   s);
  }
  float* b = den_.data();
  for (int n = 0; n < s; ++n) b[n] = (1.f - eta) * b[n] + eta * b_new[n];
  trained_ = true;
}

void ScaleFilterCpu::Respond(const ComplexPlane& spectrum, Plane* response) const {
  assert(trained_);
  const int s = spec_.num_scales;
  ComplexPlane acc(1, s);
  Complex* g = acc.data();
  for (int r = 0; r < dim_; ++r) {
    AccumulateConjProduct(Floats(num_, r), Floats(spectrum, r), Floats(acc), s);
  }
  const float* b = den_.data();
  for (int n = 0; n < s; ++n) g[n] /= (b[n] + spec_.lambda);
  response->Create(1, s);
  ThreadFftRows(s).InverseToReal(Floats(acc), 1, response->data());
}

}  // namespace wingman::kernels::cpu
