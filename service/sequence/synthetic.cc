#include "service/sequence/synthetic.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace wingman::sequence {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSuper = 4;       // sprites are rendered at kSuper x kSuper samples per pixel
constexpr int kFixedShift = 4;  // fractional bits of the polygon vertices given to cv::fillPoly
constexpr int kMaxFrameSide = 4096;
constexpr int kHalfAlpha = 128;         // sprite alpha (0..255) of a pixel at least half covered
constexpr double kDayNoiseSigma = 2.5;  // gray levels at noise_scale 1
constexpr double kThermalNoiseSigma = 35.0;  // counts at noise_scale 1
constexpr double kBankUnit = 4096.0;         // the noise bank holds N(0,1) samples in Q12

// SplitMix64's finalizer: a bijective 64-bit mix, used to derive independent seeds.
std::uint64_t Mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// The seed of one random stream of the sequence ("stream" names its purpose).
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  return Mix(Mix(seed) ^ stream);
}

// Scene randomness on std::mt19937_64 with portable helpers (the std:: distributions are allowed
// to differ between standard libraries; these give the same numbers everywhere).
class SceneRng {
 public:
  explicit SceneRng(std::uint64_t seed) : engine_(seed) {}
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(engine_() >> 11) * 0x1.0p-53;
  }
  // Uniform integer in [lo, hi].
  int Int(int lo, int hi) { return lo + static_cast<int>(engine_() % (hi - lo + 1)); }
  // Standard normal (Box-Muller).
  double Normal() {
    const double u = Uniform(1e-12, 1.0);
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * Uniform(0.0, 1.0));
  }

 private:
  std::mt19937_64 engine_;
};

// A C1 cubic Hermite curve through keys (t_k, v_k); constant outside the keys. Catmull-Rom
// tangents follow the keys smoothly; monotone (Fritsch-Butland) tangents never overshoot, so the
// curve stays within the keys' range (used for scale, roll and yaw).
class Curve {
 public:
  enum class Tangents { kCatmullRom, kMonotone };

  Curve(std::vector<double> t, std::vector<double> v, Tangents tangents)
      : t_(std::move(t)), v_(std::move(v)), m_(t_.size(), 0.0) {
    const size_t n = t_.size();
    auto secant = [&](size_t k) { return (v_[k + 1] - v_[k]) / (t_[k + 1] - t_[k]); };
    m_[0] = secant(0);
    m_[n - 1] = secant(n - 2);
    for (size_t k = 1; k + 1 < n; ++k) {
      if (tangents == Tangents::kCatmullRom) {
        m_[k] = (v_[k + 1] - v_[k - 1]) / (t_[k + 1] - t_[k - 1]);
        continue;
      }
      const double d0 = secant(k - 1), d1 = secant(k);
      if (d0 * d1 <= 0) continue;  // a local extremum: flat
      const double h0 = t_[k] - t_[k - 1], h1 = t_[k + 1] - t_[k];
      const double w0 = 2 * h1 + h0, w1 = h1 + 2 * h0;
      m_[k] = (w0 + w1) / (w0 / d0 + w1 / d1);
    }
  }

  double operator()(double t) const {
    if (t <= t_.front()) return v_.front();
    if (t >= t_.back()) return v_.back();
    const size_t k = std::upper_bound(t_.begin(), t_.end(), t) - t_.begin() - 1;
    const double h = t_[k + 1] - t_[k], s = (t - t_[k]) / h;
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * v_[k] + (s3 - 2 * s2 + s) * h * m_[k] +
           (-2 * s3 + 3 * s2) * v_[k + 1] + (s3 - s2) * h * m_[k + 1];
  }

 private:
  std::vector<double> t_, v_, m_;
};

// How a surface looks in each look: BGR in the day, counts in the thermal image.
struct Paint {
  cv::Scalar bgr;
  double heat = 0;
};

cv::Scalar PaintValue(const Paint& paint, SyntheticLook look) {
  return look == SyntheticLook::kDay ? paint.bgr : cv::Scalar(paint.heat);
}

// One opaque polygon of a sprite model, in model pixels around the model's center.
struct Part {
  std::vector<cv::Point2f> points;
  Paint paint;
};

// Where and how a model is drawn: frame = center + R(roll) * scale * (squash * x, y).
struct Pose {
  cv::Point2f center;
  float scale = 1.f;
  float roll_deg = 0.f;
  float squash = 1.f;  // width factor (yaw)
};

// A rendered sprite: coverage alpha (CV_8UC1, 255 = covered) and color premultiplied by it (the
// frame type: CV_8UC3 day, CV_16UC1 thermal; empty when only alpha was asked for); `origin` is
// the frame pixel of the sprite's (0, 0).
struct Sprite {
  cv::Point origin;
  cv::Mat alpha;
  cv::Mat color;
};

std::vector<cv::Point2f> Ellipse(cv::Point2f c, float rx, float ry, int n = 20) {
  std::vector<cv::Point2f> points;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * kPi * k / n;
    points.emplace_back(c.x + rx * std::cos(a), c.y + ry * std::sin(a));
  }
  return points;
}

// A rectangle of the given width around the segment a-b (no end caps).
std::vector<cv::Point2f> Bar(cv::Point2f a, cv::Point2f b, float width) {
  cv::Point2f d = b - a;
  const float len = std::max(1e-6f, std::hypot(d.x, d.y));
  const cv::Point2f n(-d.y / len * width / 2, d.x / len * width / 2);
  return {a + n, b + n, b - n, a - n};
}

// Colors of a quadcopter model.
struct DronePalette {
  Paint body, stripe, cover, arm, rotor, blade, motor, gimbal, lens, led_left, led_right, leg;
};

DronePalette TargetPalette() {
  return {{{218, 222, 226}, 9600}, {{40, 50, 205}, 9300},   {{55, 55, 60}, 10800},
          {{70, 70, 72}, 8200},    {{172, 176, 180}, 6800}, {{80, 80, 84}, 7300},
          {{30, 30, 32}, 11800},   {{28, 28, 30}, 10200},   {{90, 50, 25}, 9000},
          {{60, 225, 60}, 11500},  {{60, 60, 235}, 11500},  {{200, 200, 205}, 7400}};
}

// The look-alike: same shape, darker shell and a blue stripe; a little cooler.
DronePalette DistractorPalette() {
  return {{{92, 92, 96}, 9000},   {{190, 120, 30}, 8800},  {{40, 40, 44}, 10000},
          {{50, 50, 52}, 7800},   {{150, 152, 156}, 6600}, {{70, 70, 72}, 7000},
          {{25, 25, 25}, 11000},  {{25, 25, 25}, 9600},    {{70, 40, 20}, 8600},
          {{60, 225, 60}, 10500}, {{60, 60, 235}, 10500},  {{60, 60, 62}, 7200}};
}

// A quadcopter seen from slightly above and behind; its silhouette spans exactly `size`
// (front rotors reach x = +-w/2, back rotors the top, the skids the bottom). The blade streaks
// turn with `rotor_phase` (radians) and stay inside the rotor discs.
std::vector<Part> Quadcopter(cv::Size2f size, const DronePalette& p, float rotor_phase) {
  const float w = size.width, h = size.height;
  auto at = [&](float u, float v) { return cv::Point2f(u * w, v * h); };
  std::vector<Part> parts;
  auto rotor = [&](float u, float v, float ru, float rv, float phase) {
    parts.push_back({Ellipse(at(u, v), ru * w, rv * h), p.rotor});
    parts.push_back({Ellipse(at(u, v), ru * w * 0.62f, rv * h * 0.62f, 16), p.rotor});
    const cv::Point2f d(std::cos(phase) * ru * w * 0.85f, std::sin(phase) * rv * h * 0.85f);
    parts.push_back({Bar(at(u, v) - d, at(u, v) + d, 0.035f * h), p.blade});
  };
  auto disc = [&](float u, float v, float r, const Paint& paint) {
    parts.push_back({Ellipse(at(u, v), r * h, r * h, 12), paint});
  };
  // Back pair (farther, higher on screen), legs, body, then the front pair over the body.
  rotor(-0.24f, -0.41f, 0.13f, 0.09f, rotor_phase + 1.f);
  rotor(0.24f, -0.41f, 0.13f, 0.09f, -rotor_phase + 2.f);
  parts.push_back({Bar(at(-0.08f, -0.16f), at(-0.24f, -0.38f), 0.05f * h), p.arm});
  parts.push_back({Bar(at(0.08f, -0.16f), at(0.24f, -0.38f), 0.05f * h), p.arm});
  parts.push_back({Bar(at(-0.12f, 0.04f), at(-0.2f, 0.475f), 0.045f * h), p.leg});
  parts.push_back({Bar(at(0.12f, 0.04f), at(0.2f, 0.475f), 0.045f * h), p.leg});
  parts.push_back({Bar(at(-0.31f, 0.475f), at(-0.09f, 0.475f), 0.05f * h), p.leg});
  parts.push_back({Bar(at(0.09f, 0.475f), at(0.31f, 0.475f), 0.05f * h), p.leg});
  parts.push_back({{at(-0.2f, -0.2f), at(0.2f, -0.2f), at(0.245f, -0.08f), at(0.18f, 0.08f),
                    at(-0.18f, 0.08f), at(-0.245f, -0.08f)},
                   p.body});
  parts.push_back(
      {{at(-0.235f, -0.1f), at(0.235f, -0.1f), at(0.222f, -0.045f), at(-0.222f, -0.045f)},
       p.stripe});
  parts.push_back(
      {{at(-0.12f, -0.245f), at(0.12f, -0.245f), at(0.15f, -0.16f), at(-0.15f, -0.16f)}, p.cover});
  parts.push_back({Bar(at(-0.14f, -0.1f), at(-0.33f, -0.26f), 0.07f * h), p.arm});
  parts.push_back({Bar(at(0.14f, -0.1f), at(0.33f, -0.26f), 0.07f * h), p.arm});
  disc(-0.33f, -0.26f, 0.07f, p.motor);
  disc(0.33f, -0.26f, 0.07f, p.motor);
  rotor(-0.33f, -0.30f, 0.17f, 0.085f, -rotor_phase);
  rotor(0.33f, -0.30f, 0.17f, 0.085f, rotor_phase + 0.5f);
  disc(0.f, 0.16f, 0.1f, p.gimbal);
  disc(0.f, 0.175f, 0.05f, p.lens);
  disc(-0.2f, -0.02f, 0.035f, p.led_left);
  disc(0.2f, -0.02f, 0.035f, p.led_right);
  return parts;
}

// A bird seen head-on, wingspan `span` pixels; `flap` in [-1, 1] raises (+) or lowers the tips.
std::vector<Part> Bird(float span, float flap, const Paint& paint) {
  const float s = span;
  const float tip_y = -flap * 0.3f * s, mid_y = -flap * 0.12f * s;
  std::vector<Part> parts;
  for (float side : {-1.f, 1.f}) {
    parts.push_back({{{side * 0.03f * s, -0.03f * s},
                      {side * 0.24f * s, mid_y - 0.05f * s},
                      {side * 0.5f * s, tip_y},
                      {side * 0.26f * s, mid_y + 0.03f * s},
                      {side * 0.03f * s, 0.05f * s}},
                     paint});
  }
  parts.push_back({Ellipse({0.f, 0.f}, 0.06f * s, 0.1f * s, 12), paint});
  return parts;
}

// Renders `parts` (drawn in order, each opaque) at `pose` by supersampling: alpha is the covered
// share of each pixel (k/16 of the samples, rounded to 1/255: alpha >= 128 exactly when at least
// half the samples are covered), color is premultiplied by it.
Sprite RenderSprite(const std::vector<Part>& parts, const Pose& pose, SyntheticLook look,
                    bool with_color) {
  const double roll = pose.roll_deg * kPi / 180.0;
  const float c = static_cast<float>(std::cos(roll)), s = static_cast<float>(std::sin(roll));
  std::vector<std::vector<cv::Point2f>> frame_points;
  float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
  for (const Part& part : parts) {
    std::vector<cv::Point2f>& out = frame_points.emplace_back();
    for (const cv::Point2f& p : part.points) {
      const float qx = p.x * pose.scale * pose.squash, qy = p.y * pose.scale;
      out.emplace_back(pose.center.x + c * qx - s * qy, pose.center.y + s * qx + c * qy);
      x0 = std::min(x0, out.back().x), x1 = std::max(x1, out.back().x);
      y0 = std::min(y0, out.back().y), y1 = std::max(y1, out.back().y);
    }
  }
  Sprite sprite;
  sprite.origin =
      cv::Point(static_cast<int>(std::floor(x0)) - 1, static_cast<int>(std::floor(y0)) - 1);
  const cv::Size size(static_cast<int>(std::ceil(x1)) + 2 - sprite.origin.x,
                      static_cast<int>(std::ceil(y1)) + 2 - sprite.origin.y);
  const cv::Size hi_size(size.width * kSuper, size.height * kSuper);
  cv::Mat alpha_hi(hi_size, CV_8UC1, cv::Scalar(0));
  cv::Mat color_hi;
  if (with_color) {
    color_hi =
        cv::Mat(hi_size, look == SyntheticLook::kDay ? CV_8UC3 : CV_16UC1, cv::Scalar::all(0));
  }
  std::vector<cv::Point> fixed;
  for (size_t k = 0; k < parts.size(); ++k) {
    // Frame pixel x (pixel-center convention) covers samples kSuper*(x - origin + 0.5) - 0.5.
    fixed.clear();
    for (const cv::Point2f& p : frame_points[k]) {
      const float sx = kSuper * (p.x - sprite.origin.x + 0.5f) - 0.5f;
      const float sy = kSuper * (p.y - sprite.origin.y + 0.5f) - 0.5f;
      fixed.emplace_back(cvRound(sx * (1 << kFixedShift)), cvRound(sy * (1 << kFixedShift)));
    }
    const cv::Point* pts = fixed.data();
    const int n = static_cast<int>(fixed.size());
    cv::fillPoly(alpha_hi, &pts, &n, 1, cv::Scalar(255), cv::LINE_8, kFixedShift);
    if (with_color) {
      cv::fillPoly(color_hi, &pts, &n, 1, PaintValue(parts[k].paint, look), cv::LINE_8,
                   kFixedShift);
    }
  }
  cv::resize(alpha_hi, sprite.alpha, size, 0, 0, cv::INTER_AREA);
  if (with_color) cv::resize(color_hi, sprite.color, size, 0, 0, cv::INTER_AREA);
  return sprite;
}

// Blends a sprite over `frame` (T = uchar with kCn = 3, or ushort with kCn = 1).
template <typename T, int kCn>
void Composite(const Sprite& sprite, cv::Mat* frame) {
  const cv::Rect roi =
      cv::Rect(sprite.origin, sprite.alpha.size()) & cv::Rect(0, 0, frame->cols, frame->rows);
  for (int y = roi.y; y < roi.br().y; ++y) {
    const int sy = y - sprite.origin.y, sx = roi.x - sprite.origin.x;
    const uchar* a = sprite.alpha.ptr<uchar>(sy) + sx;
    const T* color = sprite.color.ptr<T>(sy) + sx * kCn;
    T* dst = frame->ptr<T>(y) + roi.x * kCn;
    for (int x = 0; x < roi.width; ++x, dst += kCn, color += kCn) {
      if (a[x] == 0) continue;
      const float keep = 1.f - a[x] * (1.f / 255);
      for (int ch = 0; ch < kCn; ++ch) dst[ch] = cv::saturate_cast<T>(dst[ch] * keep + color[ch]);
    }
  }
}

// The share of frame column `col` (pixel-center convention) covered by the span [left, right).
double ColumnCoverage(double left, double right, int col) {
  return std::clamp(std::min(col + 0.5, right) - std::max(col - 0.5, left), 0.0, 1.0);
}

// Fractal value noise in about [-1, 1] over `size`, returned at a quarter of the resolution
// (CV_32FC1; it is smooth, read it with SampleRow): `octaves` layers of random grids (the first
// `cells` cells across), each twice as fine and half as strong, upsampled bicubically.
cv::Mat FractalNoise(cv::Size size, int cells, int octaves, SceneRng& rng) {
  const cv::Size small((size.width + 3) / 4, (size.height + 3) / 4);
  cv::Mat sum(small, CV_32FC1, cv::Scalar(0)), layer;
  double amplitude = 1.0, total = 0.0;
  for (int o = 0; o < octaves; ++o, cells *= 2, amplitude *= 0.5) {
    const int gx = cells + 3, gy = std::max(2, cells * size.height / size.width) + 3;
    cv::Mat grid(gy, gx, CV_32FC1);
    for (int y = 0; y < gy; ++y) {
      for (int x = 0; x < gx; ++x) grid.at<float>(y, x) = static_cast<float>(rng.Uniform(-1, 1));
    }
    cv::resize(grid, layer, small, 0, 0, cv::INTER_CUBIC);
    cv::scaleAdd(layer, amplitude, sum, sum);
    total += amplitude;
  }
  return sum * (1.7 / total);  // the sum of layers rarely reaches its bound: stretch it
}

// Row y of a quarter-resolution map upsampled bilinearly to `out.size()` columns (the full image
// is never materialized: big temporaries cost more in page faults than the arithmetic).
void SampleRow(const cv::Mat& quarter, int y, std::vector<float>& out) {
  const float fy = std::clamp((y + 0.5f) / 4 - 0.5f, 0.f, quarter.rows - 1.f);
  const int y0 = static_cast<int>(fy), y1 = std::min(y0 + 1, quarter.rows - 1);
  const float wy = fy - y0;
  const float* r0 = quarter.ptr<float>(y0);
  const float* r1 = quarter.ptr<float>(y1);
  for (size_t x = 0; x < out.size(); ++x) {
    const float fx = std::clamp((x + 0.5f) / 4 - 0.5f, 0.f, quarter.cols - 1.f);
    const int x0 = static_cast<int>(fx), x1 = std::min(x0 + 1, quarter.cols - 1);
    const float wx = fx - x0;
    const float top = r0[x0] + (r0[x1] - r0[x0]) * wx, bottom = r1[x0] + (r1[x1] - r1[x0]) * wx;
    out[x] = top + (bottom - top) * wy;
  }
}

// The panned background: sky with clouds above a tree line, then fields, roads with cars,
// buildings and trees. Returned in the look's frame type (CV_8UC3 or CV_16UC1).
cv::Mat MakeBackground(cv::Size size, int horizon, SyntheticLook look, SceneRng& rng) {
  const bool day = look == SyntheticLook::kDay;
  const int cn = day ? 3 : 1;
  cv::Mat canvas(size, day ? CV_8UC3 : CV_16UC1);
  auto value = [&](const Paint& p) { return PaintValue(p, look); };
  auto lerp = [](const cv::Scalar& a, const cv::Scalar& b, double t) { return a + (b - a) * t; };

  // Sky gradient and clouds; ground base color from large-scale noise (one noise field serves
  // both: clouds above the horizon, soil below).
  const cv::Mat noise = FractalNoise(size, 5, 5, rng);
  std::vector<float> nrow(size.width), mix(size.width), shade(size.width);
  const cv::Scalar sky_top = value({{205, 150, 95}, 2600}),
                   sky_low = value({{238, 220, 200}, 3500});
  const cv::Scalar cloud = value({{246, 246, 244}, 4100});
  const cv::Scalar ground_a = value({{70, 128, 96}, 5400}),
                   ground_b = value({{80, 118, 134}, 6100});
  for (int y = 0; y < size.height; ++y) {
    const bool sky_row = y < horizon;
    SampleRow(noise, y, nrow);
    // Sky: clouds where the noise is high (shaded by it); ground: a mix of two soils. Per pixel,
    // value = a + (b * shade - a) * mix.
    for (int x = 0; x < size.width; ++x) {
      const float n = nrow[x];
      if (sky_row) {
        const float t = std::clamp((n - 0.05f) / 0.45f, 0.f, 1.f);
        mix[x] = 0.92f * t * t * (3 - 2 * t);
        shade[x] = 0.9f + 0.1f * n;
      } else {
        mix[x] = 0.5f + 0.5f * n;
        shade[x] = 1.f;
      }
    }
    uchar* row8 = canvas.ptr<uchar>(y);
    ushort* row16 = canvas.ptr<ushort>(y);
    const cv::Scalar sky = lerp(sky_top, sky_low, std::pow(y / static_cast<double>(horizon), 0.8));
    for (int ch = 0; ch < cn; ++ch) {
      const float a = static_cast<float>(sky_row ? sky[ch] : ground_a[ch]);
      const float b = static_cast<float>(sky_row ? cloud[ch] : ground_b[ch]);
      for (int x = 0; x < size.width; ++x) {
        const float v = a + (b * shade[x] - a) * mix[x];
        if (day) {
          row8[x * cn + ch] = cv::saturate_cast<uchar>(v);
        } else {
          row16[x] = cv::saturate_cast<ushort>(v);
        }
      }
    }
  }
  auto ground_point = [&](double margin) {
    return cv::Point2f(rng.Uniform(0, size.width), rng.Uniform(horizon + margin, size.height));
  };
  auto fill = [&](const std::vector<cv::Point2f>& poly, const Paint& paint) {
    std::vector<cv::Point> pts;
    for (const cv::Point2f& p : poly) pts.emplace_back(cvRound(p.x), cvRound(p.y));
    cv::fillPoly(canvas, std::vector<std::vector<cv::Point>>{pts}, value(paint));
  };

  // Fields: skewed quadrilaterals with furrows.
  const Paint field_paints[] = {{{60, 150, 90}, 5000},
                                {{50, 100, 60}, 4700},
                                {{90, 190, 205}, 6400},
                                {{60, 95, 125}, 6000},
                                {{95, 160, 150}, 5600}};
  for (int k = 0; k < 28; ++k) {
    const cv::Point2f c = ground_point(10);
    const double a = rng.Uniform(40, 170), b = rng.Uniform(20, 80);
    std::vector<cv::Point2f> quad;
    for (const cv::Point2f corner : {cv::Point2f(-1, -1), {1, -1}, {1, 1}, {-1, 1}}) {
      quad.emplace_back(c.x + corner.x * a + rng.Uniform(-0.3, 0.3) * a,
                        c.y + corner.y * b + rng.Uniform(-0.3, 0.3) * b);
    }
    std::vector<cv::Point> pts;
    for (const cv::Point2f& p : quad) pts.emplace_back(cvRound(p.x), cvRound(p.y));
    const cv::Rect roi =
        cv::boundingRect(pts) & cv::Rect(0, horizon, size.width, size.height - horizon);
    if (roi.empty()) continue;
    for (cv::Point& p : pts) p -= roi.tl();
    cv::Mat mask(roi.size(), CV_8UC1, cv::Scalar(0)), furrows = mask.clone();
    cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
    const double angle = rng.Uniform(0, kPi), spacing = rng.Uniform(5, 11);
    const cv::Point2f dir(std::cos(angle), std::sin(angle)), nrm(-dir.y, dir.x);
    const double reach = std::hypot(roi.width, roi.height);
    const cv::Point2f mid(roi.width / 2.f, roi.height / 2.f);
    for (double o = -reach / 2; o < reach / 2; o += spacing) {
      const cv::Point2f base = mid + nrm * static_cast<float>(o);
      cv::line(furrows, base - dir * static_cast<float>(reach),
               base + dir * static_cast<float>(reach), cv::Scalar(255), 2);
    }
    furrows &= mask;
    const Paint& paint = field_paints[rng.Int(0, 4)];
    canvas(roi).setTo(value(paint), mask);
    canvas(roi).setTo(value({paint.bgr * 0.8, paint.heat - 250}), furrows);
  }

  // Roads (polylines across the ground) with dashed center lines and cars.
  for (int k = 0; k < 4; ++k) {
    std::vector<cv::Point> road;
    const bool across = k < 2;
    for (int j = 0; j <= 4; ++j) {
      const double f = j / 4.0;
      road.emplace_back(across ? cvRound(f * size.width) : cvRound(rng.Uniform(0, size.width)),
                        across ? cvRound(rng.Uniform(horizon + 20, size.height))
                               : cvRound(horizon + f * (size.height - horizon)));
    }
    if (!across) std::sort(road.begin(), road.end(), [](auto& a, auto& b) { return a.y < b.y; });
    const int width = rng.Int(9, 17);
    cv::polylines(canvas, road, false, value({{105, 105, 110}, 7000}), width);
    for (size_t j = 0; j + 1 < road.size(); ++j) {
      const cv::Point2f a = road[j], d = cv::Point2f(road[j + 1]) - a;
      const float len = std::hypot(d.x, d.y);
      for (float t = 0; t + 10 < len; t += 24) {
        cv::line(canvas, a + d * (t / len), a + d * ((t + 10) / len),
                 value({{215, 215, 215}, 6800}), 1);
      }
      for (int car = 0; car < 2; ++car) {
        const float t = static_cast<float>(rng.Uniform(0.1, 0.9));
        const cv::RotatedRect body(a + d * t, cv::Size2f(rng.Uniform(13, 20), rng.Uniform(7, 10)),
                                   static_cast<float>(std::atan2(d.y, d.x) * 180 / kPi));
        cv::Point2f corners[4];
        body.points(corners);
        fill(std::vector<cv::Point2f>(corners, corners + 4),
             {{rng.Uniform(20, 230), rng.Uniform(20, 230), rng.Uniform(20, 230)},
              rng.Uniform(8400, 9500)});
      }
    }
  }

  // Buildings with roofs, windows and (in thermal) hot vents.
  for (int k = 0; k < 14; ++k) {
    const int w = rng.Int(30, 90), h = rng.Int(25, 70);
    const int x = rng.Int(0, size.width - w), base = rng.Int(horizon + 8, horizon + 8 + 2 * h);
    const Paint wall{{rng.Uniform(120, 180), rng.Uniform(130, 180), rng.Uniform(140, 190)},
                     rng.Uniform(6000, 7200)};
    cv::rectangle(canvas, cv::Rect(x, base - h, w, h), value(wall), cv::FILLED);
    fill({{x - 3.f, base - h + 1.f},
          {x + w / 2.f, base - h - h * 0.35f},
          {x + w + 3.f, base - h + 1.f}},
         {{50, 60, rng.Uniform(90, 150)}, 6400});
    for (int wy = base - h + 5; wy + 6 < base; wy += 11) {
      for (int wx = x + 4; wx + 5 < x + w; wx += 10) {
        const bool lit = rng.Uniform(0, 1) < 0.3;
        cv::rectangle(canvas, cv::Rect(wx, wy, 5, 6),
                      value({lit ? cv::Scalar(120, 210, 235) : cv::Scalar(60, 55, 50),
                             lit ? 7800.0 : 6500.0}),
                      cv::FILLED);
      }
    }
    cv::circle(canvas, cv::Point(x + w / 3, base - h - 2), 3, value({{90, 90, 95}, 9500}),
               cv::FILLED);
  }

  // Tree clusters on the ground and a tree line along the horizon.
  auto tree = [&](cv::Point2f c, double r) {
    cv::circle(canvas, c, cvRound(r), value({{38, 78, 42}, 4700}), cv::FILLED);
    cv::circle(canvas, c - cv::Point2f(r / 3, r / 3), cvRound(r / 2), value({{55, 112, 62}, 4900}),
               cv::FILLED);
  };
  for (int k = 0; k < 70; ++k) {
    const cv::Point2f c = ground_point(15);
    for (int j = rng.Int(2, 6); j > 0; --j) {
      tree(c + cv::Point2f(rng.Uniform(-16, 16), rng.Uniform(-10, 10)), rng.Uniform(5, 13));
    }
  }
  for (double x = 0; x < size.width; x += rng.Uniform(6, 15)) {
    tree({static_cast<float>(x), static_cast<float>(horizon - rng.Uniform(0, 9))},
         rng.Uniform(8, 19));
  }

  // Fine grain: uniform noise per channel, one row at a time (no big temporaries), stronger on
  // the ground.
  cv::Mat grain(1, size.width, CV_16SC(cn));
  cv::RNG grain_rng(static_cast<std::uint64_t>(rng.Uniform(1, 1e15)));
  for (int y = 0; y < size.height; ++y) {
    const int amp = (day ? 10 : 160) * (y < horizon ? 3 : 10) / 10;
    grain_rng.fill(grain, cv::RNG::UNIFORM, -amp, amp + 1);
    cv::Mat row = canvas.row(y);
    cv::add(row, grain, row, cv::noArray(), canvas.type());
  }
  return canvas;
}

// Longest run of consecutive frames for which `pred(i)` holds; empty when none.
template <typename Pred>
FrameRange LongestRun(int n, Pred pred) {
  FrameRange best;
  for (int i = 0; i < n;) {
    if (!pred(i)) {
      ++i;
      continue;
    }
    int j = i;
    while (j < n && pred(j)) ++j;
    if (j - i > best.size()) best = {i, j};
    i = j;
  }
  return best;
}

// Everything a frame is rendered from, fixed at Create (per-frame state precomputed per index).
struct SceneData {
  SyntheticLook look = SyntheticLook::kDay;
  cv::Size frame_size;
  cv::Size2f target_size;
  bool distractors = true;
  cv::Mat background;            // CV_8UC3 / CV_16UC1, 2x the frame; frames are crops of it
  std::vector<cv::Point> pan;    // crop top-left in the background, per frame
  std::vector<Pose> target;      // per frame
  std::vector<Pose> drone;       // the look-alike, per frame
  std::vector<Pose> bird;        // per frame; scale 0 while the bird is not around
  std::vector<float> bird_flap;  // per frame, in [-1, 1]
  // The pole: a vertical band of `pole_width` pixels centered at pole_x[i]; none if empty.
  std::vector<double> pole_x;
  double pole_width = 0;
  cv::Mat pole_texture;  // CV_32FC(cn), frame height x ceil(pole_width) + 2
  // Sensor: a bank of N(0,1) noise in Q12 (CV_16SC1, 1.5x the frame) read at a per-frame offset,
  // its sigma, the per-frame blur, day gains (BGR) and thermal column pattern and drift.
  cv::Mat noise_bank;
  double noise_sigma = 0;
  std::vector<double> blur_sigma;
  std::vector<cv::Vec3f> gain;
  std::vector<float> column_offset;
  std::vector<float> drift;

  std::vector<Part> TargetParts(int i) const {
    return Quadcopter(target_size, TargetPalette(), 0.9f * i);
  }
  // Pole's left and right edge in frame pixels for frame i.
  std::pair<double, double> PoleSpan(int i) const {
    return {pole_x[i] - pole_width / 2, pole_x[i] + pole_width / 2};
  }
};

// Draws the pole over `frame` with antialiased edges (T, kCn as in Composite).
template <typename T, int kCn>
void DrawPole(const cv::Mat& texture, double left, double right, cv::Mat* frame) {
  const int c0 = std::max(0, static_cast<int>(std::floor(left))),
            c1 = std::min(frame->cols - 1, static_cast<int>(std::ceil(right)));
  for (int col = c0; col <= c1; ++col) {
    const float cover = static_cast<float>(ColumnCoverage(left, right, col));
    if (cover <= 0.f) continue;
    const int u = std::clamp(static_cast<int>(col - left), 0, texture.cols - 1);
    for (int y = 0; y < frame->rows; ++y) {
      T* dst = frame->ptr<T>(y) + col * kCn;
      const float* src = texture.ptr<float>(y) + u * kCn;
      for (int ch = 0; ch < kCn; ++ch) {
        dst[ch] = cv::saturate_cast<T>(dst[ch] * (1.f - cover) + src[ch] * cover);
      }
    }
  }
}

// The sensor: gain (day) or column pattern plus drift (thermal), then temporal noise from the
// bank at (bank_x, bank_y). T, kCn as in Composite.
template <typename T, int kCn>
void ApplySensor(const SceneData& scene, int i, double noise_scale, int bank_x, int bank_y,
                 cv::Mat* frame) {
  const float k = static_cast<float>(scene.noise_sigma * noise_scale / kBankUnit);
  const bool day = scene.look == SyntheticLook::kDay;
  const cv::Vec3f gain = day ? scene.gain[i] : cv::Vec3f(1, 1, 1);
  const float drift = day ? 0.f : scene.drift[i];
  for (int y = 0; y < frame->rows; ++y) {
    T* px = frame->ptr<T>(y);
    const short* noise = scene.noise_bank.ptr<short>(bank_y + y) + bank_x * kCn;
    for (int x = 0; x < frame->cols; ++x) {
      const float offset = day ? 0.f : scene.column_offset[x] + drift;
      for (int ch = 0; ch < kCn; ++ch, ++px, ++noise) {
        *px = cv::saturate_cast<T>(*px * gain[ch] + offset + k * *noise);
      }
    }
  }
}

// Builds the whole scene (see the file comment of synthetic.h) from validated options.
void BuildScene(const SyntheticOptions& o, SceneData* scene) {
  SceneData& s = *scene;
  const bool day = o.look == SyntheticLook::kDay;
  const int cn = day ? 3 : 1;
  const int n = o.num_frames, width = o.frame_size.width, height = o.frame_size.height;
  const double last = n - 1;
  s.look = o.look;
  s.frame_size = o.frame_size;
  s.target_size = o.target_size;
  s.distractors = o.distractors;

  SceneRng rng(StreamSeed(o.seed, 1));
  const cv::Size bg_size(2 * width, 2 * height);
  const int horizon = height + static_cast<int>(rng.Uniform(-0.1, 0.1) * height);
  s.background = MakeBackground(bg_size, horizon, o.look, rng);

  // Camera pan: right across the texture, the horizon drifting between 25% and 75% of the frame.
  const double pan_phase = rng.Uniform(0, 2 * kPi);
  for (int i = 0; i < n; ++i) {
    const double f = i / std::max(1.0, last);
    const double x = width * (0.1 + 0.8 * (0.5 - 0.5 * std::cos(kPi * f)) +
                              0.06 * std::sin(2 * kPi * 1.7 * f + pan_phase));
    const double y = horizon - height * (0.5 + 0.2 * std::sin(2 * kPi * 1.1 * f + pan_phase));
    s.pan.emplace_back(std::clamp(cvRound(x), 0, width), std::clamp(cvRound(y), 0, height));
  }

  // Target scale, roll and yaw: monotone curves through fixed keys (scale spans 0.6..1.6).
  auto keys_t = [&](std::vector<double> f) {
    for (double& t : f) t *= last;
    return f;
  };
  using Tangents = Curve::Tangents;
  const Curve scale(keys_t({0, .12, .27, .35, .46, .56, .66, .78, .88, 1}),
                    {1.0, 1.25, 1.6, 1.5, 1.05, 0.75, 0.6, 0.7, 1.2, 1.0}, Tangents::kMonotone);
  std::vector<double> roll_keys = {0, -6, 8, 3, -10, 9, 0, -7, 10, 2};
  for (size_t k = 1; k < roll_keys.size(); ++k) {
    roll_keys[k] = std::clamp(roll_keys[k] + rng.Uniform(-2, 2), -10.0, 10.0);
  }
  const Curve roll(keys_t({0, .1, .22, .35, .48, .58, .7, .8, .9, 1}), roll_keys,
                   Tangents::kMonotone);
  const Curve squash(keys_t({0, .2, .4, .55, .8, 1}), {1, .92, 1, .88, .95, 1},
                     Tangents::kMonotone);

  // Target path: waypoints (frame fractions) with jitter, except the edge crossings, which sit on
  // the right edge at 62% and 76% with the farthest point outside at 69%.
  struct Waypoint {
    double t, x, y, jitter;
  };
  const double edge = (width - 0.5) / width;
  const double outside = edge + (0.75 * scale(0.69 * last) * o.target_size.width + 12) / width;
  const bool exits = o.exit_and_reentry;
  std::vector<Waypoint> path = {{0, .30, .45, .02},
                                {.10, .42, .36, .04},
                                {.20, .56, .42, .04},
                                {.28, .62, .55, .04},
                                {.35, .52, .52, .02},
                                {.45, .45, .46, .04},
                                {.54, .72, .38, .03},
                                {.62, exits ? edge : .76, .42, 0},
                                {.69, exits ? outside : .80, .46, 0},
                                {.76, exits ? edge : .74, .50, 0},
                                {.86, .68, .56, .04},
                                {.94, .50, .48, .04},
                                {1, .40, .42, .04}};
  for (Waypoint& w : path) {
    w.x += rng.Uniform(-w.jitter, w.jitter);
    w.y += rng.Uniform(-w.jitter, w.jitter) + (w.jitter == 0 ? rng.Uniform(-0.03, 0.03) : 0);
  }
  std::vector<double> pt, px, py;
  for (const Waypoint& w : path) {
    pt.push_back(w.t * last), px.push_back(w.x * width), py.push_back(w.y * height);
  }
  const Curve path_x(pt, px, Tangents::kCatmullRom), path_y(pt, py, Tangents::kCatmullRom);
  const double wobble_phase = rng.Uniform(0, 2 * kPi);
  auto target_center = [&](double t) {
    const double a = 2 * kPi * t / 41.0 + wobble_phase;
    return cv::Point2f(path_x(t) + 2.5 * std::sin(a), path_y(t) + 2.0 * std::sin(1.37 * a));
  };
  for (int i = 0; i < n; ++i) {
    s.target.push_back({target_center(i), static_cast<float>(scale(i)), static_cast<float>(roll(i)),
                        static_cast<float>(squash(i))});
  }

  // The look-alike drone: its own path, near the target around 20% and 86% and in view while
  // the target is out of it.
  const Curve drone_x(keys_t({0, .10, .20, .30, .42, .55, .64, .74, .86, 1}),
                      {1.15 * width, .85 * width, .47 * width, .2 * width, -.15 * width,
                       -.15 * width, .25 * width, .7 * width, .55 * width, .25 * width},
                      Tangents::kCatmullRom);
  const Curve drone_y(keys_t({0, .10, .20, .30, .42, .55, .64, .74, .86, 1}),
                      {.25 * height, .25 * height, .25 * height, .2 * height, .25 * height,
                       .6 * height, .62 * height, .55 * height, .71 * height, .8 * height},
                      Tangents::kCatmullRom);
  for (int i = 0; i < n; ++i) {
    s.drone.push_back({cv::Point2f(drone_x(i), drone_y(i)),
                       static_cast<float>(0.8 + 0.1 * std::sin(i * 0.05)),
                       static_cast<float>(6 * std::sin(i * 0.07 + 1)), 1.f});
  }
  // The bird: crosses left to right between 36% and 60%, flapping, past the target near 45%.
  const double bird_y = rng.Uniform(0.3, 0.36) * height;
  for (int i = 0; i < n; ++i) {
    const double f = (i / std::max(1.0, last) - 0.36) / 0.24;
    const bool flying = f >= 0 && f <= 1;
    const cv::Point2f c(static_cast<float>((-0.05 + 1.1 * f) * width),
                        static_cast<float>(bird_y + 0.06 * height * std::sin(kPi * f)));
    s.bird.push_back({c, flying ? 1.f : 0.f, static_cast<float>(8 * std::sin(i * 0.3)), 1.f});
    s.bird_flap.push_back(static_cast<float>(std::sin(2 * kPi * i / 8.0)));
  }

  // The pole sweeps right to left over the target: it is in line with the target at 35% and
  // covers it fully for about 4% of the sequence (at least 4 frames).
  if (o.occlusion) {
    const double t_occ = 0.35 * last;
    const double target_width = scale(t_occ) * o.target_size.width;
    s.pole_width = 1.3 * target_width + 6;
    // The pole hides >75% of the silhouette over about half of the 1-D estimate
    // pole_width + target_width / 2 of relative travel (the silhouette's mass is near its middle).
    const double rel_speed = 0.5 * (s.pole_width + 0.5 * target_width) / std::max(4.0, 0.04 * n);
    const double x_occ = target_center(t_occ).x;
    const double target_vx = target_center(t_occ + 0.5).x - target_center(t_occ - 0.5).x;
    for (int i = 0; i < n; ++i) s.pole_x.push_back(x_occ + (target_vx - rel_speed) * (i - t_occ));
    // Texture: a rough cylinder, lit from the left, with a few clamps.
    const int tex_w = static_cast<int>(std::ceil(s.pole_width)) + 2;
    s.pole_texture = cv::Mat(height, tex_w, CV_32FC(cn));
    std::vector<double> bark(tex_w);
    for (double& b : bark) b = rng.Uniform(-1, 1);
    for (int y = 0; y < height; ++y) {
      const bool band = (y + horizon) % 97 < 5;
      const double row_noise = rng.Uniform(-1, 1);
      float* row = s.pole_texture.ptr<float>(y);
      for (int u = 0; u < tex_w; ++u) {
        const double q = std::clamp(2 * (u + 0.5) / s.pole_width - 1, -1.0, 1.0);
        const double shade = 0.45 + 0.55 * std::sqrt(1 - q * q) * (1 - 0.25 * q);
        const double tex = 1 + 0.08 * bark[u] + 0.04 * row_noise;
        const cv::Scalar v = band ? PaintValue({{150, 150, 155}, 5900}, o.look) * shade
                                  : PaintValue({{62, 80, 98}, 5000}, o.look) * (shade * tex);
        const double heat_bonus = day ? 0 : 400 * shade;
        for (int ch = 0; ch < cn; ++ch) row[u * cn + ch] = static_cast<float>(v[ch] + heat_bonus);
      }
    }
  }

  // Sensor.
  cv::RNG bank_rng(StreamSeed(o.seed, 2));
  s.noise_bank = cv::Mat(height * 3 / 2, (width * 3 / 2) * cn, CV_16SC1);
  bank_rng.fill(s.noise_bank, cv::RNG::NORMAL, 0, kBankUnit);
  s.noise_sigma = day ? kDayNoiseSigma : kThermalNoiseSigma;
  const double p1 = rng.Uniform(0, 2 * kPi), p2 = rng.Uniform(0, 2 * kPi);
  for (int i = 0; i < n; ++i) {
    const double f = i / std::max(1.0, last);
    s.blur_sigma.push_back((day ? 0.55 : 0.8) + 0.6 * std::exp(-std::pow((f - 0.5) / 0.05, 2)));
    const double g = 1 + 0.09 * std::sin(2 * kPi * f / 0.7 + p1);
    const double tint = 0.03 * std::sin(2 * kPi * f / 1.3 + p2);
    s.gain.emplace_back(g * (1 + tint), g, g * (1 - tint));
    s.drift.push_back(static_cast<float>(300 * std::sin(2 * kPi * f / 0.9 + p1) + 250 * (f - 0.5)));
  }
  if (!day) {
    for (int x = 0; x < width; ++x) {
      s.column_offset.push_back(
          static_cast<float>(30 * rng.Normal() + 20 * std::sin(2 * kPi * x / 97.0 + p2)));
    }
  }
}

}  // namespace

// The scene proper; SceneData lives in the anonymous namespace so that the helpers above can
// take it (Scene is private to SyntheticSequence).
struct SyntheticSequence::Scene : SceneData {};

const char* SyntheticLookName(SyntheticLook look) {
  return look == SyntheticLook::kThermal ? "thermal" : "day";
}

absl::StatusOr<SyntheticLook> ParseSyntheticLook(std::string_view name) {
  if (name == "day") return SyntheticLook::kDay;
  if (name == "thermal") return SyntheticLook::kThermal;
  return absl::InvalidArgumentError(
      absl::StrFormat("unknown synthetic look \"%s\" (valid: day, thermal)", name));
}

absl::Status SyntheticOptions::Validate() const {
  auto bad = [](const char* field, const std::string& rule, const auto& value) {
    return absl::InvalidArgumentError(
        absl::StrCat("SyntheticOptions.", field, " must be ", rule, " (got ", value, ")"));
  };
  if (look != SyntheticLook::kDay && look != SyntheticLook::kThermal) {
    return bad("look", "kDay or kThermal", static_cast<int>(look));
  }
  if (num_frames < 10) return bad("num_frames", ">= 10", num_frames);
  for (int side : {frame_size.width, frame_size.height}) {
    if (side < 160 || side > kMaxFrameSide) {
      return bad("frame_size", absl::StrCat("160..", kMaxFrameSide, " on each side"),
                 absl::StrFormat("%dx%d", frame_size.width, frame_size.height));
    }
  }
  const std::string size_text = absl::StrFormat("%gx%g", target_size.width, target_size.height);
  const float max_side = std::min(frame_size.width, frame_size.height) / 4.f;
  for (float side : {target_size.width, target_size.height}) {
    if (!std::isfinite(side) || side < 8.f)
      return bad("target_size", ">= 8 on each side", size_text);
    if (side > max_side) {
      return bad("target_size",
                 absl::StrCat("at most a quarter of the smaller frame side (", max_side, ")"),
                 size_text);
    }
  }
  if (!std::isfinite(noise_scale) || noise_scale < 0.f) {
    return bad("noise_scale", "finite and >= 0", noise_scale);
  }
  return absl::OkStatus();
}

SyntheticSequence::SyntheticSequence(SyntheticOptions options, std::unique_ptr<Scene> scene)
    : options_(std::move(options)), scene_(std::move(scene)) {
  name_ = options_.name.empty() ? absl::StrCat("synthetic_", SyntheticLookName(options_.look))
                                : options_.name;
}

SyntheticSequence::~SyntheticSequence() = default;

absl::StatusOr<std::unique_ptr<SyntheticSequence>> SyntheticSequence::Create(
    const SyntheticOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  try {
    auto scene = std::make_unique<Scene>();
    BuildScene(options, scene.get());
    std::unique_ptr<SyntheticSequence> sequence(new SyntheticSequence(options, std::move(scene)));
    sequence->ComputeGroundTruth();
    return sequence;
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("building the synthetic sequence: ", e.what()));
  }
}

void SyntheticSequence::ComputeGroundTruth() {
  const Scene& s = *scene_;
  const cv::Rect frame(cv::Point(0, 0), s.frame_size);
  for (int i = 0; i < size(); ++i) {
    const Sprite sprite = RenderSprite(s.TargetParts(i), s.target[i], s.look, false);
    const auto [pole_left, pole_right] = s.pole_x.empty() ? std::pair{-1e9, -1e9} : s.PoleSpan(i);
    int total = 0, in_frame = 0, visible = 0;
    int x0 = s.frame_size.width, y0 = s.frame_size.height, x1 = -1, y1 = -1;
    for (int y = 0; y < sprite.alpha.rows; ++y) {
      const uchar* a = sprite.alpha.ptr<uchar>(y);
      for (int x = 0; x < sprite.alpha.cols; ++x) {
        if (a[x] < kHalfAlpha) continue;
        ++total;
        const cv::Point p = sprite.origin + cv::Point(x, y);
        if (!frame.contains(p)) continue;
        ++in_frame;
        if (ColumnCoverage(pole_left, pole_right, p.x) < 0.5) ++visible;
        x0 = std::min(x0, p.x), x1 = std::max(x1, p.x);
        y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
      }
    }
    SyntheticFrameInfo info;
    info.center = s.target[i].center;
    info.scale = s.target[i].scale;
    info.roll_deg = s.target[i].roll_deg;
    info.in_frame_fraction = total > 0 ? static_cast<float>(in_frame) / total : 0.f;
    info.visible_fraction = total > 0 ? static_cast<float>(visible) / total : 0.f;
    info.present = info.visible_fraction >= kMinVisibleFraction;
    info_.push_back(info);
    ground_truth_.push_back(
        info.present ? GroundTruthBox(cv::Rect2f(x0, y0, x1 - x0 + 1, y1 - y0 + 1)) : std::nullopt);
  }
  occlusion_ = LongestRun(size(), [&](int i) {
    return !info_[i].present && info_[i].in_frame_fraction >= kMinVisibleFraction;
  });
  out_of_view_ = LongestRun(size(), [&](int i) {
    return !info_[i].present && info_[i].in_frame_fraction < kMinVisibleFraction;
  });
}

absl::StatusOr<cv::Mat> SyntheticSequence::Frame(int index) const {
  absl::StatusOr<SyntheticFrame> frame = Render(index);
  if (!frame.ok()) return frame.status();
  return std::move(frame->image);
}

GroundTruthBox SyntheticSequence::GroundTruth(int index) const { return ground_truth_.at(index); }

absl::StatusOr<SyntheticFrame> SyntheticSequence::Render(int index) const {
  if (index < 0 || index >= size()) {
    return absl::OutOfRangeError(
        absl::StrFormat("%s: frame %d out of range [0, %d)", name_, index, size()));
  }
  const Scene& s = *scene_;
  const bool day = s.look == SyntheticLook::kDay;
  const int i = index;
  auto composite = [&](const Sprite& sprite, cv::Mat* image) {
    if (day) {
      Composite<uchar, 3>(sprite, image);
    } else {
      Composite<ushort, 1>(sprite, image);
    }
  };
  SyntheticFrame out;
  try {
    out.image = s.background(cv::Rect(s.pan[i], s.frame_size)).clone();
    if (s.distractors) {
      if (s.bird[i].scale > 0) {
        composite(
            RenderSprite(Bird(0.7f * s.target_size.width, s.bird_flap[i], {{40, 45, 50}, 8000}),
                         s.bird[i], s.look, true),
            &out.image);
      }
      composite(RenderSprite(Quadcopter(s.target_size, DistractorPalette(), -1.1f * i), s.drone[i],
                             s.look, true),
                &out.image);
    }
    const Sprite target = RenderSprite(s.TargetParts(i), s.target[i], s.look, true);
    if (options_.draw_target) composite(target, &out.image);

    // Masks: the target's alpha >= 0.5 inside the frame, then minus the pole's columns.
    out.target_mask = cv::Mat(s.frame_size, CV_8UC1, cv::Scalar(0));
    const cv::Rect roi =
        cv::Rect(target.origin, target.alpha.size()) & cv::Rect(cv::Point(0, 0), s.frame_size);
    if (!roi.empty()) {
      cv::Mat alpha = target.alpha(roi - target.origin);
      out.target_mask(roi).setTo(cv::Scalar(255), alpha >= kHalfAlpha);
    }
    out.visible_mask = out.target_mask.clone();
    if (!s.pole_x.empty()) {
      const auto [left, right] = s.PoleSpan(i);
      if (day) {
        DrawPole<uchar, 3>(s.pole_texture, left, right, &out.image);
      } else {
        DrawPole<ushort, 1>(s.pole_texture, left, right, &out.image);
      }
      for (int col = std::max(0, static_cast<int>(std::floor(left)));
           col <= std::min(s.frame_size.width - 1, static_cast<int>(std::ceil(right))); ++col) {
        if (ColumnCoverage(left, right, col) >= 0.5) out.visible_mask.col(col).setTo(0);
      }
    }

    cv::GaussianBlur(out.image, out.image, cv::Size(0, 0), s.blur_sigma[i]);
    cv::RNG rng(StreamSeed(options_.seed, 1000 + static_cast<std::uint64_t>(i)));
    const int bank_x = rng.uniform(0, s.frame_size.width / 2);
    const int bank_y = rng.uniform(0, s.frame_size.height / 2);
    if (day) {
      ApplySensor<uchar, 3>(s, i, options_.noise_scale, bank_x, bank_y, &out.image);
    } else {
      ApplySensor<ushort, 1>(s, i, options_.noise_scale, bank_x, bank_y, &out.image);
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat(name_, ": rendering frame ", i, ": ", e.what()));
  }
  return out;
}

absl::StatusOr<std::unique_ptr<SyntheticSequence>> MakeBuiltinSynthetic(SyntheticLook look) {
  SyntheticOptions options;
  options.look = look;
  return SyntheticSequence::Create(options);
}

}  // namespace wingman::sequence
