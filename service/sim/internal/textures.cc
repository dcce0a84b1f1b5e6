#include "service/sim/internal/textures.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace wingman::sim::internal {
namespace {

// Fractal value noise in about [-1, 1]: `octaves` random grids (the first `cells` cells across),
// each twice as fine and half as strong, upsampled bicubically (CV_32FC1).
cv::Mat FractalNoise(cv::Size size, int cells, int octaves, Rng& rng) {
  cv::Mat sum(size, CV_32FC1, cv::Scalar(0)), layer;
  // The finest octave has (cells << (octaves - 1)) cells across: no need for more than ~4 pixels
  // per cell, so large maps are made smaller and upsampled.
  const int finest = cells << (octaves - 1);
  if (size.width > 8 * finest) {
    const cv::Size small(4 * finest, std::max(4, size.height * 4 * finest / size.width));
    cv::Mat low = FractalNoise(small, cells, octaves, rng), out;
    cv::resize(low, out, size, 0, 0, cv::INTER_LINEAR);
    return out;
  }
  double amplitude = 1.0, total = 0.0;
  for (int o = 0; o < octaves; ++o, cells *= 2, amplitude *= 0.5) {
    const int gx = cells + 3, gy = std::max(2, cells * size.height / size.width) + 3;
    cv::Mat grid(gy, gx, CV_32FC1);
    for (int y = 0; y < gy; ++y) {
      for (int x = 0; x < gx; ++x) grid.at<float>(y, x) = static_cast<float>(rng.Uniform(-1, 1));
    }
    cv::resize(grid, layer, size, 0, 0, cv::INTER_CUBIC);
    cv::scaleAdd(layer, amplitude, sum, sum);
    total += amplitude;
  }
  return sum * (1.7 / total);
}

// a + (b - a) * t per pixel, t a CV_32FC1 map in [0, 1], in the look's frame type.
cv::Mat Blend(const cv::Scalar& a, const cv::Scalar& b, const cv::Mat& t, Look look) {
  const int cn = look == Look::kDay ? 3 : 1;
  std::vector<cv::Mat> planes(cn);
  for (int ch = 0; ch < cn; ++ch) planes[ch] = a[ch] + (b[ch] - a[ch]) * t;
  cv::Mat merged, out;
  cv::merge(planes, merged);
  merged.convertTo(out, FrameType(look));
  return out;
}

// Adds uniform grain in [-amp, amp] (a CV_16S copy of the canvas' layout) to `canvas`.
void AddGrain(cv::Mat* canvas, int amp, Rng& rng) {
  cv::Mat grain(canvas->size(), CV_16SC(canvas->channels()));
  cv::RNG grain_rng(static_cast<std::uint64_t>(rng.Uniform(1, 1e15)));
  grain_rng.fill(grain, cv::RNG::UNIFORM, -amp, amp + 1);
  cv::add(*canvas, grain, *canvas, cv::noArray(), canvas->type());
}

// Makes a texture of `size` tile seamlessly along x (and along y when `both`) from a canvas
// `margin` texels larger along the tiled axes: the first `margin` columns (rows) cross-fade from
// the canvas' copy beyond the end into the start, so the last texel meets the first.
cv::Mat MakeTileable(const cv::Mat& canvas, cv::Size size, int margin, bool both) {
  cv::Mat across = canvas(cv::Rect(0, 0, size.width, canvas.rows)).clone();
  for (int x = 0; x < margin; ++x) {
    const double w = (x + 0.5) / margin;
    cv::Mat dst = across.col(x);
    cv::addWeighted(canvas.col(x + size.width), 1 - w, canvas.col(x), w, 0, dst);
  }
  cv::Mat out = across(cv::Rect(cv::Point(0, 0), size)).clone();
  if (both) {
    for (int y = 0; y < margin; ++y) {
      const double w = (y + 0.5) / margin;
      cv::Mat dst = out.row(y);
      cv::addWeighted(across.row(y + size.height), 1 - w, across.row(y), w, 0, dst);
    }
  }
  return out;
}

constexpr int kTileMargin = 48;  // texels of cross-fade that make the textures tile

}  // namespace

// The ground texture (kGroundSize^2 texels of kGroundTexel m, tiling the plane): grass and soil,
// fields with furrows, roads with dashes, roofs, tree clusters.
cv::Mat MakeGround(Look look, Rng& rng) {
  const int n = kGroundSize + kTileMargin;
  auto value = [&](const Paint& p) { return ValueOf(p, look); };
  const cv::Mat noise = FractalNoise({n, n}, 8, 6, rng);
  cv::Mat t = 0.5f + 0.5f * noise;
  t = cv::max(t, 0.0);
  t = cv::min(t, 1.0);
  cv::Mat canvas = Blend(value({{70, 132, 92}, 5200}), value({{88, 122, 146}, 6100}), t, look);

  const Paint field_paints[] = {{{60, 150, 90}, 5000},
                                {{50, 100, 60}, 4700},
                                {{90, 190, 205}, 6400},
                                {{60, 95, 125}, 6000},
                                {{95, 160, 150}, 5600}};
  for (int k = 0; k < 60; ++k) {
    const cv::Point2f c(rng.Uniform(0, n), rng.Uniform(0, n));
    const cv::RotatedRect rect(c, cv::Size2f(rng.Uniform(75, 190), rng.Uniform(50, 150)),
                               static_cast<float>(rng.Uniform(0, 180)));
    cv::Point2f corners[4];
    rect.points(corners);
    std::vector<cv::Point> pts;
    for (const cv::Point2f& p : corners) pts.emplace_back(cvRound(p.x), cvRound(p.y));
    const cv::Rect roi = cv::boundingRect(pts) & cv::Rect(0, 0, n, n);
    if (roi.empty()) continue;
    for (cv::Point& p : pts) p -= roi.tl();
    cv::Mat mask(roi.size(), CV_8UC1, cv::Scalar(0)), furrows = mask.clone();
    cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
    const double angle = rng.Uniform(0, kPi), spacing = rng.Uniform(4, 6);
    const cv::Point2f dir(std::cos(angle), std::sin(angle)), nrm(-dir.y, dir.x);
    const double reach = std::hypot(roi.width, roi.height);
    const cv::Point2f mid(roi.width / 2.f, roi.height / 2.f);
    for (double o = -reach / 2; o < reach / 2; o += spacing) {
      const cv::Point2f base = mid + nrm * static_cast<float>(o);
      cv::line(furrows, base - dir * static_cast<float>(reach),
               base + dir * static_cast<float>(reach), cv::Scalar(255), 1);
    }
    furrows &= mask;
    const Paint& paint = field_paints[rng.Int(0, 4)];
    canvas(roi).setTo(value(paint), mask);
    canvas(roi).setTo(value({paint.bgr * 0.78, paint.heat - 300}), furrows);
  }
  for (int k = 0; k < 6; ++k) {  // roads: random walks across the tile
    std::vector<cv::Point> road;
    cv::Point2d p(rng.Uniform(0, n), rng.Uniform(0, n));
    double heading = rng.Uniform(0, 2 * kPi);
    for (int j = 0; j < 12; ++j) {
      road.emplace_back(cvRound(p.x), cvRound(p.y));
      heading += rng.Uniform(-0.5, 0.5);
      p += 125.0 * cv::Point2d(std::cos(heading), std::sin(heading));
    }
    cv::polylines(canvas, road, false, value({{100, 100, 106}, 7200}), rng.Int(10, 16));
    cv::polylines(canvas, road, false, value({{200, 205, 210}, 6900}), 1);
  }
  for (int k = 0; k < 60; ++k) {  // roofs
    const cv::RotatedRect rect(cv::Point2f(rng.Uniform(0, n), rng.Uniform(0, n)),
                               cv::Size2f(rng.Uniform(19, 44), rng.Uniform(15, 31)),
                               static_cast<float>(rng.Uniform(0, 180)));
    cv::Point2f corners[4];
    rect.points(corners);
    std::vector<cv::Point> pts;
    for (const cv::Point2f& p : corners) pts.emplace_back(cvRound(p.x), cvRound(p.y));
    const Paint roof{{rng.Uniform(40, 120), rng.Uniform(50, 110), rng.Uniform(90, 190)},
                     rng.Uniform(6500, 8200)};
    cv::fillPoly(canvas, std::vector<std::vector<cv::Point>>{pts}, value(roof));
    cv::line(canvas, (pts[0] + pts[1]) / 2, (pts[2] + pts[3]) / 2,
             value({roof.bgr * 0.6, roof.heat + 400}), 2);
  }
  for (int k = 0; k < 320; ++k) {  // tree clusters
    const cv::Point2f c(rng.Uniform(0, n), rng.Uniform(0, n));
    for (int j = rng.Int(2, 6); j > 0; --j) {
      const cv::Point2f q = c + cv::Point2f(rng.Uniform(-12, 12), rng.Uniform(-12, 12));
      const double r = rng.Uniform(4, 9);
      cv::circle(canvas, q, cvRound(r), value({{36, 74, 40}, 4700}), cv::FILLED);
      cv::circle(canvas, q - cv::Point2f(r / 3, r / 3), cvRound(r / 2),
                 value({{55, 110, 62}, 4900}), cv::FILLED);
    }
  }
  AddGrain(&canvas, look == Look::kDay ? 8 : 120, rng);
  return MakeTileable(canvas, {kGroundSize, kGroundSize}, kTileMargin, true);
}

// Elevation (radians) of panorama row y's center.
static double PanoRowElevation(int y) { return kPanoElevTop - (y + 0.5) / kPanoPxPerRad; }
// Panorama row (continuous, pixel-center convention) of an elevation.
double PanoRow(double elevation) { return (kPanoElevTop - elevation) * kPanoPxPerRad - 0.5; }

// The sky panorama (azimuth across, elevation kPanoElevTop at the top down to about -6 degrees):
// a gradient with clouds, hills, distant buildings and trees on the horizon, haze below it.
cv::Mat MakePanorama(Look look, Rng& rng) {
  const cv::Size size(kPanoWidth + kTileMargin, kPanoHeight);
  auto value = [&](const Paint& p) { return ValueOf(p, look); };
  const int cn = look == Look::kDay ? 3 : 1;
  const cv::Scalar zenith = value({{200, 140, 80}, 2400}), horizon = value({{236, 224, 208}, 3600});
  const cv::Scalar cloud = value({{246, 246, 244}, 4000}), haze = value({{196, 196, 188}, 4400});
  const cv::Mat noise = FractalNoise(size, 14, 5, rng);
  cv::Mat out(size, FrameType(look));
  for (int y = 0; y < size.height; ++y) {
    const double el = PanoRowElevation(y);
    const float* nrow = noise.ptr<float>(y);
    uchar* row8 = out.ptr<uchar>(y);
    ushort* row16 = out.ptr<ushort>(y);
    const double g = std::pow(std::clamp(el / kPanoElevTop, 0.0, 1.0), 0.6);
    const double near_horizon = SmoothStep(el / 0.05);
    for (int x = 0; x < size.width; ++x) {
      const double mix = SmoothStep((nrow[x] - 0.1) / 0.5) * 0.9 * near_horizon;
      for (int ch = 0; ch < cn; ++ch) {
        const double sky = horizon[ch] + (zenith[ch] - horizon[ch]) * g;
        const double v =
            el < 0 ? haze[ch] : sky + (cloud[ch] * (0.92 + 0.08 * nrow[x]) - sky) * mix;
        if (cn == 3) {
          row8[x * 3 + ch] = cv::saturate_cast<uchar>(v);
        } else {
          row16[x] = cv::saturate_cast<ushort>(v);
        }
      }
    }
  }
  const int row0 = cvRound(PanoRow(0));
  auto deg = [](double d) { return d * kPi / 180 * kPanoPxPerRad; };  // degrees -> pixels
  // Hills: a low ridge along the whole horizon.
  const cv::Mat ridge = FractalNoise({size.width, 4}, 10, 4, rng);
  for (int x = 0; x < size.width; ++x) {
    const int top = row0 - cvRound(deg(0.5 + 1.4 * (0.5 + 0.5 * ridge.at<float>(1, x))));
    cv::line(out, {x, top}, {x, row0 + 1}, value({{150, 166, 152}, 4600}), 1);
  }
  for (int k = 0; k < 140; ++k) {  // distant buildings with windows
    const int w = cvRound(deg(rng.Uniform(0.5, 4))), h = cvRound(deg(rng.Uniform(0.8, 6)));
    const int x = rng.Int(0, size.width - w - 1);
    const double gray = rng.Uniform(140, 190);
    const Paint wall{
        {gray + rng.Uniform(-8, 12), gray + rng.Uniform(-8, 8), gray + rng.Uniform(-12, 8)},
        rng.Uniform(4900, 5700)};
    cv::rectangle(out, cv::Rect(x, row0 - h, w, h + 1), value(wall), cv::FILLED);
    for (int wy = row0 - h + 3; wy + 3 < row0; wy += 6) {
      for (int wx = x + 2; wx + 3 < x + w; wx += 5) {
        const bool dark = rng.Uniform(0, 1) < 0.7;
        cv::rectangle(out, cv::Rect(wx, wy, 2, 3),
                      value({dark ? wall.bgr * 0.7 : cv::Scalar(150, 215, 235),
                             wall.heat + (dark ? -150 : 300)}),
                      cv::FILLED);
      }
    }
  }
  for (int k = 0; k < 260; ++k) {  // trees on the horizon
    const cv::Point c(rng.Int(0, size.width - 1), row0 - cvRound(deg(rng.Uniform(0.2, 1.4))));
    cv::circle(out, c, cvRound(deg(rng.Uniform(0.3, 1.0))), value({{84, 118, 92}, 4500}),
               cv::FILLED);
  }
  AddGrain(&out, look == Look::kDay ? 3 : 50, rng);
  return MakeTileable(out, {kPanoWidth, kPanoHeight}, kTileMargin, false);
}

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

cv::Scalar ValueOf(const Paint& paint, Look look) {
  return look == Look::kDay ? paint.bgr : cv::Scalar(paint.heat);
}

int FrameType(Look look) { return look == Look::kDay ? CV_8UC3 : CV_16UC1; }

}  // namespace wingman::sim::internal
