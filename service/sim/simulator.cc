#include "service/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "service/sim/random.h"

namespace wingman::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSuper = 4;       // polygons are rasterized at kSuper x kSuper samples per pixel
constexpr int kFixedShift = 4;  // fractional bits of the vertices given to cv::fillPoly
constexpr double kNear = 0.05;  // m: points closer to the camera plane are not projected
constexpr int kGroundSize = 1024;       // ground texture side, texels (it tiles the plane)
constexpr double kGroundTexel = 0.4;    // m per ground texel
constexpr int kPanoWidth = 4096;        // sky panorama: 360 degrees of azimuth
constexpr int kPanoHeight = 1024;       // ... and 90 degrees of elevation:
constexpr double kPanoElevTop = 84 * kPi / 180;  // row 0
constexpr double kPanoPxPerRad = kPanoWidth / (2 * kPi);
constexpr double kHazeDistance = 350;   // m: ground fades to haze with exp(-distance / this)
constexpr double kDayNoiseSigma = 2.0;  // gray levels at noise_scale 1
constexpr double kThermalNoiseSigma = 30.0;  // counts at noise_scale 1
constexpr int kOccluderFacets = 8;      // facets of the visible half of a cylinder
constexpr int kLineSamples = 24;        // points along each projected occluder edge

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// How a surface looks in each look: BGR in the day, counts in the thermal image.
struct Paint {
  cv::Scalar bgr;
  double heat = 0;
};

cv::Scalar ValueOf(const Paint& paint, Look look) {
  return look == Look::kDay ? paint.bgr : cv::Scalar(paint.heat);
}

int FrameType(Look look) { return look == Look::kDay ? CV_8UC3 : CV_16UC1; }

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
double PanoRowElevation(int y) { return kPanoElevTop - (y + 0.5) / kPanoPxPerRad; }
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
        const double v = el < 0 ? haze[ch] : sky + (cloud[ch] * (0.92 + 0.08 * nrow[x]) - sky) * mix;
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
    const Paint wall{{gray + rng.Uniform(-8, 12), gray + rng.Uniform(-8, 8), gray + rng.Uniform(-12, 8)},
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

// One convex planar face of the leader's model (body frame) with its outward normal.
struct Face {
  std::vector<cv::Vec3d> points;
  cv::Vec3d normal;
  int paint = 0;
};

// A convex part of the model: its faces and its center (for the drawing order).
struct Part {
  std::vector<Face> faces;
  cv::Vec3d center;
};

// The leader's paints, by index (see the model below).
enum PaintIndex { kHub, kCanopy, kArm, kMotor, kRotor, kBlade, kGear, kPuck, kLedLeft, kLedRight,
                  kGimbal, kNumPaints };
const Paint kLeaderPaints[kNumPaints] = {
    {{205, 205, 210}, 9400}, {{50, 50, 190}, 10200},  {{50, 50, 54}, 8300},
    {{28, 28, 30}, 12500},   {{160, 164, 168}, 7200}, {{70, 70, 72}, 7600},
    {{60, 60, 62}, 7800},    {{235, 235, 235}, 8600}, {{40, 40, 235}, 11000},
    {{40, 220, 40}, 11000},  {{30, 30, 30}, 10500}};

// A convex prism: the convex polygon `base` extruded by `extrude`.
Part Prism(const std::vector<cv::Vec3d>& base, const cv::Vec3d& extrude, int paint) {
  Part part;
  cv::Vec3d center(0, 0, 0);
  for (const cv::Vec3d& p : base) center += p;
  center = center * (1.0 / base.size()) + 0.5 * extrude;
  part.center = center;
  auto add = [&](std::vector<cv::Vec3d> pts) {
    cv::Vec3d n = (pts[1] - pts[0]).cross(pts[2] - pts[0]);
    cv::Vec3d c(0, 0, 0);
    for (const cv::Vec3d& p : pts) c += p;
    c *= 1.0 / pts.size();
    if (n.dot(c - center) < 0) n = -n;
    part.faces.push_back({std::move(pts), n / cv::norm(n), paint});
  };
  std::vector<cv::Vec3d> top;
  for (const cv::Vec3d& p : base) top.push_back(p + extrude);
  add(base);
  add(top);
  for (size_t k = 0; k < base.size(); ++k) {
    const size_t j = (k + 1) % base.size();
    add({base[k], base[j], top[j], top[k]});
  }
  return part;
}

// An axis-aligned box [lo, hi] in the body frame.
Part Box(const cv::Vec3d& lo, const cv::Vec3d& hi, int paint) {
  return Prism({{lo[0], lo[1], lo[2]}, {hi[0], lo[1], lo[2]}, {hi[0], hi[1], lo[2]},
                {lo[0], hi[1], lo[2]}},
               {0, 0, hi[2] - lo[2]}, paint);
}

// A vertical cylinder (an n-gon with a vertex on each axis direction when n % 4 == 0).
Part Cylinder(const cv::Vec3d& bottom_center, double radius, double height, int n, int paint) {
  std::vector<cv::Vec3d> base;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * kPi * k / n;
    base.push_back(bottom_center + cv::Vec3d(radius * std::cos(a), radius * std::sin(a), 0));
  }
  return Prism(base, {0, 0, height}, paint);
}

// The leader: a "+" quadrotor of width w (body y) and height h (body z) centered on the body
// origin (see simulator.h); blades turned by `blade_angle`.
std::vector<Part> Quadrotor(double w, double h, double blade_angle) {
  std::vector<Part> parts;
  const double arm = 0.3 * w, rotor = 0.2 * w;  // side rotor tips at +-(arm + rotor) = +-w/2
  parts.push_back(Box({-0.17 * w, -0.11 * w, -0.14 * h}, {0.17 * w, 0.11 * w, 0.16 * h}, kHub));
  parts.push_back(Box({-0.12 * w, -0.08 * w, 0.16 * h}, {0.12 * w, 0.08 * w, 0.24 * h}, kCanopy));
  parts.push_back(Box({-0.012 * w, -0.012 * w, 0.24 * h}, {0.012 * w, 0.012 * w, 0.42 * h}, kGear));
  parts.push_back(Cylinder({0, 0, 0.42 * h}, 0.05 * w, 0.08 * h, 12, kPuck));  // top at h/2
  const cv::Vec3d rotors[4] = {{arm, 0, 0}, {-arm, 0, 0}, {0, arm, 0}, {0, -arm, 0}};
  for (int k = 0; k < 4; ++k) {
    const cv::Vec3d& p = rotors[k];
    const double t = 0.02 * w;
    const cv::Vec3d lo(std::min(0.0, p[0]) - t, std::min(0.0, p[1]) - t, 0.07 * h);
    const cv::Vec3d hi(std::max(0.0, p[0]) + t, std::max(0.0, p[1]) + t, 0.13 * h);
    parts.push_back(Box(lo, hi, kArm));
    parts.push_back(Cylinder(p + cv::Vec3d(0, 0, 0.07 * h), 0.045 * w, 0.11 * h, 12, kMotor));
    parts.push_back(Cylinder(p + cv::Vec3d(0, 0, 0.18 * h), rotor, 0.02 * h, 20, kRotor));
    const double a = blade_angle + k * 0.9;
    const cv::Vec3d d(std::cos(a) * 0.95 * rotor, std::sin(a) * 0.95 * rotor, 0);
    const cv::Vec3d s(-std::sin(a) * 0.018 * w, std::cos(a) * 0.018 * w, 0);
    const cv::Vec3d c = p + cv::Vec3d(0, 0, 0.20 * h);
    parts.push_back(Prism({c - d - s, c + d - s, c + d + s, c - d + s}, {0, 0, 0.012 * h}, kBlade));
  }
  for (double side : {1.0, -1.0}) {  // LEDs under the side arms, facing back
    parts.push_back(Box({-0.05 * w, side * arm - 0.02 * w, 0.03 * h},
                        {-0.01 * w, side * arm + 0.02 * w, 0.07 * h},
                        side > 0 ? kLedLeft : kLedRight));
  }
  parts.push_back(Box({0.08 * w, -0.05 * w, -0.26 * h}, {0.16 * w, 0.05 * w, -0.14 * h}, kGimbal));
  for (double sx : {1.0, -1.0}) {  // legs from the hub down to the cross bar
    for (double sy : {1.0, -1.0}) {
      const cv::Vec3d top(sx * 0.1 * w, sy * 0.07 * w, -0.14 * h);
      const cv::Vec3d bottom(0, sy * 0.22 * w, -0.45 * h);
      const double e = 0.0125 * w;
      parts.push_back(Prism({top + cv::Vec3d(-e, -e, 0), top + cv::Vec3d(e, -e, 0),
                             top + cv::Vec3d(e, e, 0), top + cv::Vec3d(-e, e, 0)},
                            bottom - top, kGear));
    }
  }
  parts.push_back(Box({-0.015 * w, -0.3 * w, -0.5 * h}, {0.015 * w, 0.3 * w, -0.44 * h}, kGear));
  return parts;
}

// A polygon in frame pixels (OpenCV convention) with its fill value.
struct Polygon {
  std::vector<cv::Point2d> pixels;
  cv::Scalar value;
};

// The leader as the camera sees it.
struct LeaderView {
  bool projectable = false;       // in front of the camera and within MaxNormalizedRadius
  std::vector<Polygon> polygons;  // visible faces, farthest part first
  double u0 = 0, v0 = 0, u1 = 0, v1 = 0;  // extent of all projected points, pixels
};

// Shading: day color scaled by the Lambert term of the sun, thermal almost flat.
cv::Scalar Shade(const Paint& paint, Look look, double lambert) {
  if (look == Look::kDay) return paint.bgr * (0.55 + 0.45 * lambert);
  return cv::Scalar(paint.heat * (0.97 + 0.03 * lambert));
}

const cv::Vec3d kSun = cv::normalize(cv::Vec3d(0.35, 0.25, 0.9));

bool Projectable(const cv::Vec3d& p, double r_max) {
  return p[2] > kNear && std::hypot(p[0], p[1]) <= r_max * p[2];
}

LeaderView ProjectLeader(const CameraModel& camera, const Pose& camera_pose, const Pose& leader,
                         const cv::Size2d& size_m, double blade_angle, Look look) {
  LeaderView view;
  const double r_max = camera.MaxNormalizedRadius();
  std::vector<Part> parts = Quadrotor(size_m.width, size_m.height, blade_angle);
  const Pose leader_in_camera{camera_pose.rotation.t() * leader.rotation,
                              camera_pose.ApplyInverse(leader.position)};
  // Farthest part first.
  std::sort(parts.begin(), parts.end(), [&](const Part& a, const Part& b) {
    return cv::norm(leader_in_camera.Apply(a.center)) > cv::norm(leader_in_camera.Apply(b.center));
  });
  std::vector<cv::Vec3d> points;             // every face's outline, camera frame
  std::vector<std::pair<size_t, size_t>> spans;  // [begin, end) of each drawn face in points
  std::vector<cv::Scalar> values;
  for (const Part& part : parts) {
    for (const Face& face : part.faces) {
      const size_t begin = points.size();
      cv::Vec3d center(0, 0, 0);
      for (size_t k = 0; k < face.points.size(); ++k) {
        const cv::Vec3d& a = face.points[k];
        const cv::Vec3d& b = face.points[(k + 1) % face.points.size()];
        for (int j = 0; j < 3; ++j) {  // edges subdivided: distortion bends them
          const cv::Vec3d p = leader_in_camera.Apply(a + (b - a) * (j / 3.0));
          if (!Projectable(p, r_max)) return view;
          points.push_back(p);
        }
        center += leader_in_camera.Apply(a);
      }
      center *= 1.0 / face.points.size();
      const cv::Vec3d normal = leader_in_camera.rotation * face.normal;
      if (normal.dot(center) >= 0) {  // facing away: its outline still bounds the silhouette
        spans.emplace_back(begin, begin);
      } else {
        spans.emplace_back(begin, points.size());
      }
      const double lambert = std::max(0.0, (leader.rotation * face.normal).dot(kSun));
      values.push_back(Shade(kLeaderPaints[face.paint], look, lambert));
    }
  }
  const std::vector<cv::Point2d> pixels = ProjectPoints(camera, points);
  view.projectable = true;
  view.u0 = view.v0 = 1e300;
  view.u1 = view.v1 = -1e300;
  for (const cv::Point2d& p : pixels) {
    view.u0 = std::min(view.u0, p.x), view.u1 = std::max(view.u1, p.x);
    view.v0 = std::min(view.v0, p.y), view.v1 = std::max(view.v1, p.y);
  }
  for (size_t f = 0; f < spans.size(); ++f) {
    if (spans[f].first == spans[f].second) continue;
    view.polygons.push_back({std::vector<cv::Point2d>(pixels.begin() + spans[f].first,
                                                      pixels.begin() + spans[f].second),
                             values[f]});
  }
  return view;
}

// The part of the camera-frame segment a-b that is projectable, as normalized image points;
// false when none is. The projectable set of a segment is an interval (a convex cone cut by a
// half-space), found by sampling and refined by bisection at both ends.
bool ClipSegment(const cv::Vec3d& a, const cv::Vec3d& b, double r_max, cv::Point2d* n0,
                 cv::Point2d* n1) {
  constexpr int kSamples = 64;
  auto at = [&](double s) { return a + (b - a) * s; };
  int first = -1, last = -1;
  for (int i = 0; i < kSamples; ++i) {
    if (Projectable(at(i / (kSamples - 1.0)), r_max)) {
      if (first < 0) first = i;
      last = i;
    }
  }
  if (first < 0) return false;
  auto refine = [&](double valid, double invalid) {
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (valid + invalid);
      (Projectable(at(mid), r_max) ? valid : invalid) = mid;
    }
    return valid;
  };
  const double s0 = first == 0 ? 0.0 : refine(first / (kSamples - 1.0), (first - 1) / (kSamples - 1.0));
  const double s1 = last == kSamples - 1 ? 1.0
                                         : refine(last / (kSamples - 1.0), (last + 1) / (kSamples - 1.0));
  const cv::Vec3d p0 = at(s0), p1 = at(s1);
  *n0 = {p0[0] / p0[2], p0[1] / p0[2]};
  *n1 = {p1[0] / p1[2], p1[1] / p1[2]};
  return true;
}

// An occluder as the camera sees it: shaded facets of its visible half, and its horizontal
// distance from the camera (for the drawing order).
struct OccluderView {
  double distance = 0;
  std::vector<Polygon> facets;
};

OccluderView ProjectOccluder(const CameraModel& camera, const Pose& camera_pose,
                             const Occluder& occ, Look look) {
  OccluderView view;
  const cv::Vec3d c = camera_pose.position;
  const double dx = c[0] - occ.x_m, dy = c[1] - occ.y_m;
  view.distance = std::hypot(dx, dy);
  if (view.distance <= occ.radius_m + 0.02) return view;
  const double r_max = camera.MaxNormalizedRadius();
  const double toward = std::atan2(dy, dx), half = std::acos(occ.radius_m / view.distance);
  const Paint paint = occ.kind == Occluder::Kind::kPillar ? Paint{{150, 152, 150}, 5200}
                                                          : Paint{{38, 58, 84}, 5700};
  // One projected generator line per facet edge: pixels from bottom to top, or empty.
  std::vector<std::vector<cv::Point2d>> lines;
  for (int j = 0; j <= kOccluderFacets; ++j) {
    const double theta = toward - half + 2 * half * j / kOccluderFacets;
    const cv::Vec3d foot(occ.x_m + occ.radius_m * std::cos(theta),
                         occ.y_m + occ.radius_m * std::sin(theta), 0);
    const cv::Vec3d a = camera_pose.ApplyInverse(foot);
    const cv::Vec3d b = camera_pose.ApplyInverse(foot + cv::Vec3d(0, 0, occ.height_m));
    cv::Point2d n0, n1;
    std::vector<cv::Vec3d> samples;
    if (ClipSegment(a, b, r_max, &n0, &n1)) {
      for (int k = 0; k < kLineSamples; ++k) {
        const cv::Point2d n = n0 + (n1 - n0) * (k / (kLineSamples - 1.0));
        samples.emplace_back(n.x, n.y, 1.0);
      }
    }
    lines.push_back(ProjectPoints(camera, samples));
  }
  for (int j = 0; j < kOccluderFacets; ++j) {
    if (lines[j].empty() || lines[j + 1].empty()) continue;
    const double mid = toward - half + 2 * half * (j + 0.5) / kOccluderFacets;
    const double lambert = std::max(0.0, cv::Vec3d(std::cos(mid), std::sin(mid), 0).dot(kSun));
    Polygon facet;
    facet.pixels = lines[j];
    facet.pixels.insert(facet.pixels.end(), lines[j + 1].rbegin(), lines[j + 1].rend());
    // Rim darkening toward the silhouette edges; trunks a little warmer at their core.
    const double rim = std::sin(kPi * (j + 0.5) / kOccluderFacets);
    facet.value = look == Look::kDay ? paint.bgr * ((0.5 + 0.6 * lambert) * (0.75 + 0.25 * rim))
                                     : cv::Scalar(paint.heat * (0.96 + 0.06 * rim));
    view.facets.push_back(std::move(facet));
  }
  return view;
}

// Polygons rasterized at kSuper x kSuper samples per pixel over `roi` (frame pixels): coverage
// (255 = covered) and, when `type` >= 0, the fill values (0 where nothing was drawn).
struct HiRes {
  HiRes(const cv::Rect& region, int type) : roi(region) {
    const cv::Size hi(roi.width * kSuper, roi.height * kSuper);
    alpha = cv::Mat(hi, CV_8UC1, cv::Scalar(0));
    if (type >= 0) color = cv::Mat(hi, type, cv::Scalar::all(0));
  }

  void Fill(const std::vector<cv::Point2d>& pixels, const cv::Scalar& value) {
    std::vector<cv::Point> fixed;
    for (const cv::Point2d& p : pixels) {
      // Frame pixel x (centers at integers) covers samples kSuper * (x - roi.x + 0.5) - 0.5 +- 2.
      const double sx = kSuper * (p.x - roi.x + 0.5) - 0.5;
      const double sy = kSuper * (p.y - roi.y + 0.5) - 0.5;
      fixed.emplace_back(cvRound(std::clamp(sx, -1e6, 1e6) * (1 << kFixedShift)),
                         cvRound(std::clamp(sy, -1e6, 1e6) * (1 << kFixedShift)));
    }
    const cv::Point* pts = fixed.data();
    const int n = static_cast<int>(fixed.size());
    cv::fillPoly(alpha, &pts, &n, 1, cv::Scalar(255), cv::LINE_8, kFixedShift);
    if (!color.empty()) cv::fillPoly(color, &pts, &n, 1, value, cv::LINE_8, kFixedShift);
  }

  cv::Rect roi;
  cv::Mat alpha;
  cv::Mat color;
};

// The frame-pixel region covering pixel coordinates [u0, u1] x [v0, v1] with a margin.
cv::Rect RegionOf(double u0, double v0, double u1, double v1) {
  const int x0 = static_cast<int>(std::floor(std::max(u0, -1e6))) - 2;
  const int y0 = static_cast<int>(std::floor(std::max(v0, -1e6))) - 2;
  const int x1 = static_cast<int>(std::ceil(std::min(u1, 1e6))) + 3;
  const int y1 = static_cast<int>(std::ceil(std::min(v1, 1e6))) + 3;
  return {x0, y0, x1 - x0, y1 - y0};
}

// Draws polygons over `frame` with antialiased edges (T = uchar with kCn = 3, ushort with 1).
template <typename T, int kCn>
void DrawPolygons(const std::vector<Polygon>& polygons, cv::Mat* frame) {
  if (polygons.empty()) return;
  double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
  for (const Polygon& poly : polygons) {
    for (const cv::Point2d& p : poly.pixels) {
      u0 = std::min(u0, p.x), u1 = std::max(u1, p.x), v0 = std::min(v0, p.y), v1 = std::max(v1, p.y);
    }
  }
  const cv::Rect roi = RegionOf(u0, v0, u1, v1) & cv::Rect(0, 0, frame->cols, frame->rows);
  if (roi.empty()) return;
  HiRes hi(roi, frame->type());
  for (const Polygon& poly : polygons) hi.Fill(poly.pixels, poly.value);
  cv::Mat alpha, color;
  cv::resize(hi.alpha, alpha, roi.size(), 0, 0, cv::INTER_AREA);
  cv::resize(hi.color, color, roi.size(), 0, 0, cv::INTER_AREA);
  for (int y = 0; y < roi.height; ++y) {
    const uchar* a = alpha.ptr<uchar>(y);
    const T* c = color.ptr<T>(y);
    T* dst = frame->ptr<T>(roi.y + y) + roi.x * kCn;
    for (int x = 0; x < roi.width; ++x, dst += kCn, c += kCn) {
      if (a[x] == 0) continue;
      const float keep = 1.f - a[x] * (1.f / 255);
      for (int ch = 0; ch < kCn; ++ch) dst[ch] = cv::saturate_cast<T>(dst[ch] * keep + c[ch]);
    }
  }
}

// Textures, per-pixel rays and sensor patterns, fixed at Create.
struct WorldData {
  Look look = Look::kDay;
  cv::Mat ground[3];  // frame type: full, 1/4 and 1/16 resolution
  cv::Mat panorama;   // frame type
  cv::Mat rays;       // CV_32FC3: each pixel's undistorted unit ray, camera frame
  std::vector<float> column_offset;  // thermal fixed pattern, counts per column
  double drift_phase = 0;
};

// Renders the ground plane and the sky through every pixel's ray (frame type).
template <typename T, int kCn>
void RenderBackground(const WorldData& w, const Pose& camera, double focal,
                      const cv::Scalar& haze, cv::Mat* out) {
  const cv::Size size = w.rays.size();
  cv::Mat map0(size, CV_32FC2), map1(size, CV_32FC2), map2(size, CV_32FC2), sky(size, CV_32FC2);
  cv::Mat weights(size, CV_32FC3);  // ground (0/1), level of detail, fog
  const cv::Matx33d& r = camera.rotation;
  const cv::Vec3d c = camera.position;
  const double n0 = kGroundSize, n1 = kGroundSize / 4.0, n2 = kGroundSize / 16.0;
  auto wrap = [](double v, double n) { return static_cast<float>(v - n * std::floor(v / n)); };
  const float inv_focal_texel = static_cast<float>(1 / (focal * kGroundTexel));
  const float inv_haze = static_cast<float>(1 / kHazeDistance);
  for (int y = 0; y < size.height; ++y) {
    const cv::Vec3f* ray = w.rays.ptr<cv::Vec3f>(y);
    cv::Vec2f* m0 = map0.ptr<cv::Vec2f>(y);
    cv::Vec2f* m1 = map1.ptr<cv::Vec2f>(y);
    cv::Vec2f* m2 = map2.ptr<cv::Vec2f>(y);
    cv::Vec2f* ms = sky.ptr<cv::Vec2f>(y);
    cv::Vec3f* wt = weights.ptr<cv::Vec3f>(y);
    for (int x = 0; x < size.width; ++x) {
      const cv::Vec3d d = r * cv::Vec3d(ray[x][0], ray[x][1], ray[x][2]);
      if (d[2] < -1e-5 && c[2] > 0) {
        const double t = -c[2] / d[2];
        const double u = (c[0] + t * d[0]) / kGroundTexel, v = (c[1] + t * d[1]) / kGroundTexel;
        m0[x] = {wrap(u, n0), wrap(v, n0)};
        m1[x] = {wrap((u + 0.5) / 4 - 0.5, n1), wrap((v + 0.5) / 4 - 0.5, n1)};
        m2[x] = {wrap((u + 0.5) / 16 - 0.5, n2), wrap((v + 0.5) / 16 - 0.5, n2)};
        // Single precision where it is enough (the texture coordinates above need double).
        const float tf = static_cast<float>(t);
        const float footprint = tf * inv_focal_texel / std::sqrt(std::max(0.02f, static_cast<float>(-d[2])));
        wt[x] = {1.f, footprint > 1.f ? std::log2(footprint) : 0.f,
                 tf > 12 * kHazeDistance ? 1.f : 1.f - std::exp(tf * -inv_haze)};
        ms[x] = {0, 0};
      } else {
        const float az = std::atan2(static_cast<float>(d[1]), static_cast<float>(d[0]));
        const float el = std::asin(std::clamp(static_cast<float>(d[2]), -1.f, 1.f));
        ms[x] = {wrap((az + kPi) * kPanoPxPerRad - 0.5, kPanoWidth),
                 static_cast<float>(std::clamp(PanoRow(el), 0.0, kPanoHeight - 1.0))};
        m0[x] = m1[x] = m2[x] = {0, 0};
        wt[x] = {0.f, 0.f, 0.f};
      }
    }
  }
  cv::Mat g0, g1, g2, s;
  cv::remap(w.ground[0], g0, map0, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_WRAP);
  cv::remap(w.ground[1], g1, map1, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_WRAP);
  cv::remap(w.ground[2], g2, map2, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_WRAP);
  cv::remap(w.panorama, s, sky, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_WRAP);
  *out = cv::Mat(size, w.ground[0].type());
  for (int y = 0; y < size.height; ++y) {
    const T* a0 = g0.ptr<T>(y);
    const T* a1 = g1.ptr<T>(y);
    const T* a2 = g2.ptr<T>(y);
    const T* as = s.ptr<T>(y);
    const cv::Vec3f* wt = weights.ptr<cv::Vec3f>(y);
    T* dst = out->ptr<T>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int ch = 0; ch < kCn; ++ch) {
        const int i = x * kCn + ch;
        if (wt[x][0] == 0.f) {
          dst[i] = as[i];
          continue;
        }
        const float lod = wt[x][1];
        float v = lod < 2.f ? a0[i] + (a1[i] - static_cast<float>(a0[i])) * (lod / 2)
                            : a1[i] + (a2[i] - static_cast<float>(a1[i])) * std::min(1.f, lod / 2 - 1);
        v += (static_cast<float>(haze[ch]) - v) * wt[x][2];
        dst[i] = cv::saturate_cast<T>(v);
      }
    }
  }
}

// The moments (fractions of the flight) at which seeded occluders cross the line of sight: spread
// over the flight, half before and half after the exit window when there is one.
std::vector<double> OcclusionFractions(int n, bool exit_and_reentry) {
  std::vector<double> fractions;
  for (int k = 0; k < n; ++k) {
    const double u = (k + 0.5) / n;
    if (!exit_and_reentry) {
      fractions.push_back(0.12 + 0.8 * u);
    } else {
      fractions.push_back(u < 0.5 ? 0.12 + 0.2 * (u / 0.5) : 0.7 + 0.22 * ((u - 0.5) / 0.5));
    }
  }
  return fractions;
}

// Every pixel's undistorted unit ray in the camera frame (CV_32FC3). With distortion the rays are
// undistorted on a grid every kRayStep pixels and interpolated (they vary smoothly).
cv::Mat PixelRays(const CameraModel& camera) {
  constexpr int kRayStep = 4;
  const cv::Size size = camera.image_size;
  const bool distorted = std::any_of(camera.distortion.begin(), camera.distortion.end(),
                                     [](double k) { return k != 0; });
  const cv::Size grid = distorted ? cv::Size((size.width + kRayStep - 1) / kRayStep + 1,
                                             (size.height + kRayStep - 1) / kRayStep + 1)
                                  : size;
  const int step = distorted ? kRayStep : 1;
  std::vector<cv::Point2d> pixels;
  pixels.reserve(static_cast<size_t>(grid.area()));
  for (int y = 0; y < grid.height; ++y) {
    for (int x = 0; x < grid.width; ++x) pixels.emplace_back(x * step, y * step);
  }
  std::vector<cv::Point2d> normalized;
  if (distorted) {
    normalized = UndistortToNormalized(camera, pixels);
  } else {
    for (const cv::Point2d& p : pixels) {
      normalized.emplace_back((p.x - camera.cx) / camera.fx, (p.y - camera.cy) / camera.fy);
    }
  }
  cv::Mat rays(grid, CV_32FC3);
  for (int y = 0; y < grid.height; ++y) {
    cv::Vec3f* row = rays.ptr<cv::Vec3f>(y);
    for (int x = 0; x < grid.width; ++x) {
      const cv::Point2d& n = normalized[static_cast<size_t>(y) * grid.width + x];
      row[x] = cv::Vec3f(static_cast<float>(n.x), static_cast<float>(n.y), 1.f);
    }
  }
  if (distorted) {
    // Grid node (i, j) is pixel (i, j) * step: map every pixel to its place on the grid.
    cv::Mat map(size, CV_32FC2);
    for (int y = 0; y < size.height; ++y) {
      cv::Vec2f* m = map.ptr<cv::Vec2f>(y);
      for (int x = 0; x < size.width; ++x) {
        m[x] = {static_cast<float>(x) / step, static_cast<float>(y) / step};
      }
    }
    cv::Mat full;
    cv::remap(rays, full, map, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    rays = full;
  }
  for (int y = 0; y < size.height; ++y) {
    cv::Vec3f* row = rays.ptr<cv::Vec3f>(y);
    for (int x = 0; x < size.width; ++x) row[x] = cv::normalize(row[x]);
  }
  return rays;
}

}  // namespace

// The world proper; WorldData lives in the anonymous namespace so that the helpers above can
// take it (World is private to FlightSimulator).
struct FlightSimulator::World : WorldData {};

absl::Status SimOptions::Validate() const {
  auto bad = [](const char* field, const std::string& rule, const std::string& value) {
    return absl::InvalidArgumentError(
        absl::StrCat("SimOptions.", field, " must be ", rule, " (got ", value, ")"));
  };
  if (num_frames < 1 || num_frames > 100000) {
    return bad("num_frames", "1..100000", absl::StrCat(num_frames));
  }
  if (!std::isfinite(fps) || fps <= 0 || fps > 1000) return bad("fps", "in (0, 1000]", absl::StrCat(fps));
  if (look != Look::kDay && look != Look::kThermal) {
    return bad("look", "day or thermal", absl::StrCat(static_cast<int>(look)));
  }
  for (double side : {target_size_m.width, target_size_m.height}) {
    if (!std::isfinite(side) || side < 0.05 || side > 5) {
      return bad("target_size_m", "0.05..5 m on each side",
                 absl::StrFormat("%gx%g", target_size_m.width, target_size_m.height));
    }
  }
  if (absl::Status s = camera.Validate(); !s.ok()) return s;
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(camera_to_body.position[i]) || std::abs(camera_to_body.position[i]) > 5) {
      return bad("camera_to_body.position", "finite, within 5 m of the body center",
                 absl::StrFormat("%g,%g,%g", camera_to_body.position[0],
                                 camera_to_body.position[1], camera_to_body.position[2]));
    }
  }
  const cv::Matx33d should_be_eye = camera_to_body.rotation.t() * camera_to_body.rotation;
  if (cv::norm(should_be_eye - cv::Matx33d::eye()) > 1e-6 ||
      cv::determinant(camera_to_body.rotation) < 0) {
    return bad("camera_to_body.rotation", "a rotation matrix", "another matrix");
  }
  if (!std::isfinite(speed_mps) || speed_mps <= 0 || speed_mps > 30) {
    return bad("speed_mps", "in (0, 30]", absl::StrCat(speed_mps));
  }
  if (!std::isfinite(altitude_m) || altitude_m < 2 || altitude_m > 500) {
    return bad("altitude_m", "2..500", absl::StrCat(altitude_m));
  }
  if (!std::isfinite(range_min_m) || !std::isfinite(range_max_m) || range_min_m < 1 ||
      range_max_m < range_min_m || range_max_m > 200) {
    return bad("range_min_m/range_max_m", "1 <= min <= max <= 200",
               absl::StrFormat("%g..%g", range_min_m, range_max_m));
  }
  if (path == FlightPath::kOrbit && range_max_m > 20) {
    return bad("range_max_m", "at most 20 m on the orbit path (its circle is 24 m across)",
               absl::StrCat(range_max_m));
  }
  if (range_min_m < 2 * std::max(target_size_m.width, target_size_m.height)) {
    return bad("range_min_m", "at least twice the target's larger side",
               absl::StrFormat("%g with a %gx%g m target", range_min_m, target_size_m.width,
                               target_size_m.height));
  }
  if (num_occluders < 0 || num_occluders > 50) {
    return bad("num_occluders", "0..50", absl::StrCat(num_occluders));
  }
  for (const Occluder& o : occluders) {
    if (!std::isfinite(o.x_m) || !std::isfinite(o.y_m) || !std::isfinite(o.radius_m) ||
        !std::isfinite(o.height_m) || o.radius_m <= 0 || o.radius_m > 20 || o.height_m <= 0) {
      return bad("occluders", "finite, with radius in (0, 20] m and height > 0",
                 absl::StrFormat("x=%g y=%g radius=%g height=%g", o.x_m, o.y_m, o.radius_m,
                                 o.height_m));
    }
  }
  if (!std::isfinite(noise_scale) || noise_scale < 0) {
    return bad("noise_scale", "finite and >= 0", absl::StrCat(noise_scale));
  }
  return absl::OkStatus();
}

FlightSimulator::FlightSimulator(SimOptions options, std::unique_ptr<Flight> flight,
                                 std::unique_ptr<World> world)
    : options_(std::move(options)), flight_(std::move(flight)), world_(std::move(world)) {
  name_ = options_.name.empty()
              ? absl::StrCat("sim_", FlightPathName(options_.path), "_",
                             sequence::SyntheticLookName(options_.look))
              : options_.name;
}

FlightSimulator::~FlightSimulator() = default;

absl::StatusOr<std::unique_ptr<FlightSimulator>> FlightSimulator::Create(
    const SimOptions& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  try {
    FlightParams params;
    params.seed = options.seed;
    params.path = options.path;
    params.duration_s = (options.num_frames - 1) / options.fps;
    params.speed_mps = options.speed_mps;
    params.altitude_m = options.altitude_m;
    params.range_min_m = options.range_min_m;
    params.range_max_m = options.range_max_m;
    params.exit_and_reentry = options.exit_and_reentry;
    // Enough yaw to put the whole leader beyond the farthest image corner, with a margin.
    const double corner = options.camera.MaxNormalizedRadius() / 1.3;
    params.exit_yaw_rad = std::atan(corner) +
                          std::atan(0.5 * options.target_size_m.width / options.range_min_m) +
                          12 * kPi / 180;
    for (double f : OcclusionFractions(options.num_occluders, options.exit_and_reentry)) {
      params.sidestep_times_s.push_back(f * params.duration_s);
    }
    auto flight = std::make_unique<Flight>(params);

    auto world = std::make_unique<World>();
    world->look = options.look;
    Rng rng(StreamSeed(options.seed, 21));
    world->ground[0] = MakeGround(options.look, rng);
    cv::Mat half;
    cv::pyrDown(world->ground[0], half);
    cv::pyrDown(half, world->ground[1]);
    cv::pyrDown(world->ground[1], half);
    cv::pyrDown(half, world->ground[2]);
    world->panorama = MakePanorama(options.look, rng);
    world->rays = PixelRays(options.camera);
    for (int x = 0; x < options.camera.image_size.width; ++x) {
      world->column_offset.push_back(static_cast<float>(
          25 * (rng.Uniform(-1, 1) + rng.Uniform(-1, 1)) + 15 * std::sin(2 * kPi * x / 97.0)));
    }
    world->drift_phase = rng.Uniform(0, 2 * kPi);

    std::unique_ptr<FlightSimulator> sim(
        new FlightSimulator(options, std::move(flight), std::move(world)));
    sim->truth_.reserve(options.num_frames);
    for (int i = 0; i < options.num_frames; ++i) {
      const FlightState state = sim->flight_->At(i / options.fps);
      FrameTruth truth;
      truth.follower = state.follower;
      truth.leader = state.leader;
      sim->truth_.push_back(truth);
    }
    sim->PlaceOccluders();
    for (int i = 0; i < options.num_frames; ++i) {
      FrameTruth& truth = sim->truth_[i];
      truth = sim->TruthForPoses(truth.follower, truth.leader, i, i / options.fps);
    }
    return sim;
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("building the simulated flight: ", e.what()));
  }
}

void FlightSimulator::PlaceOccluders() {
  const int n = options_.num_occluders;
  const int frames = options_.num_frames;
  const double w = options_.target_size_m.width;
  Rng rng(StreamSeed(options_.seed, 31));
  std::vector<cv::Vec3d> cameras, leaders;
  for (const FrameTruth& t : truth_) {
    cameras.push_back(t.follower.Compose(options_.camera_to_body).position);
    leaders.push_back(t.leader.position);
  }
  // Nominal moments spread over the flight, away from the exit window.
  auto allowed = [&](double f) {
    return f >= 0.1 && f <= 0.95 && !(options_.exit_and_reentry && f > 0.33 && f < 0.67);
  };
  // An occluder may cover the leader (angularly, seen from above) for at most this many frames,
  // and never in the first 8% of the flight (so that a tracker can start on a visible leader).
  const int max_cover = std::max(3, static_cast<int>(std::min(2.5 * options_.fps, 0.15 * frames)));
  const int quiet_start = std::max(1, static_cast<int>(0.08 * frames));
  auto covered_frames = [&](const Occluder& o) {
    int count = 0;
    for (int j = 0; j < frames; ++j) {
      const cv::Vec3d c = cameras[j], l = leaders[j];
      const double d_occ = std::hypot(o.x_m - c[0], o.y_m - c[1]);
      const double d_leader = std::hypot(l[0] - c[0], l[1] - c[1]);
      if (d_occ >= d_leader || d_occ <= o.radius_m) continue;
      double gap = std::atan2(o.y_m - c[1], o.x_m - c[0]) - std::atan2(l[1] - c[1], l[0] - c[0]);
      gap = std::remainder(gap, 2 * kPi);
      if (std::abs(gap) < std::asin(o.radius_m / d_occ) + 0.5 * w / d_leader) {
        if (j < quiet_start) return frames;  // too early
        ++count;
      }
    }
    return count;
  };
  const std::vector<double> nominal = OcclusionFractions(n, options_.exit_and_reentry);
  std::vector<double> shifts = {0};  // seconds around the follower's sidestep
  for (double s = 0.25; s <= 1.01; s += 0.25) {
    shifts.push_back(s);
    shifts.push_back(-s);
  }
  const double fractions[] = {0.5, 0.42, 0.58, 0.35, 0.65, 0.28, 0.72};
  for (int k = 0; k < n; ++k) {
    const double jitter = rng.Uniform(-0.04, 0.04);
    const double size_factor = rng.Uniform(0.8, 1.1);
    const Occluder::Kind kind = rng.Uniform(0, 1) < 0.5 ? Occluder::Kind::kPillar
                                                        : Occluder::Kind::kTrunk;
    bool placed = false;
    for (double shift : shifts) {
      const double f = nominal[k] + shift * options_.fps / std::max(1, frames - 1);
      if (!allowed(f)) continue;
      const int i = std::clamp(static_cast<int>(std::lround(f * (frames - 1))), 0, frames - 1);
      for (double alpha : fractions) {
        alpha += jitter;
        const cv::Vec3d c = cameras[i], l = leaders[i];
        Occluder o;
        o.x_m = c[0] + alpha * (l[0] - c[0]);
        o.y_m = c[1] + alpha * (l[1] - c[1]);
        // Twice the leader's angular width or so, at least 8 cm.
        o.radius_m = std::max(0.08, alpha * w * size_factor);
        o.height_m = std::max(c[2], l[2]) + 10 + 10 * rng.Uniform(0, 1);
        o.kind = kind;
        auto clear = [&](const std::vector<cv::Vec3d>& path, double margin) {
          for (const cv::Vec3d& p : path) {
            if (std::hypot(p[0] - o.x_m, p[1] - o.y_m) < o.radius_m + margin) return false;
          }
          return true;
        };
        bool ok = clear(cameras, 0.45) && clear(leaders, 0.5 * w + 0.15) &&
                  covered_frames(o) <= max_cover;
        for (const Occluder& other : occluders_) {
          if (std::hypot(other.x_m - o.x_m, other.y_m - o.y_m) < other.radius_m + o.radius_m + 1) {
            ok = false;
          }
        }
        if (!ok) continue;
        occluders_.push_back(o);
        placed = true;
        break;
      }
      if (placed) break;
    }
  }
  occluders_.insert(occluders_.end(), options_.occluders.begin(), options_.occluders.end());
}

FrameTruth FlightSimulator::TruthForPoses(const Pose& follower, const Pose& leader, int index,
                                          double timestamp_s) const {
  return RenderInternal(follower, leader, index, timestamp_s, false)->truth;
}

absl::StatusOr<SimFrame> FlightSimulator::RenderPoses(const Pose& follower, const Pose& leader,
                                                      int index, double timestamp_s) const {
  try {
    return RenderInternal(follower, leader, index, timestamp_s, true);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat(name_, ": rendering frame ", index, ": ", e.what()));
  }
}

absl::StatusOr<SimFrame> FlightSimulator::RenderInternal(const Pose& follower, const Pose& leader,
                                                         int index, double timestamp_s,
                                                         bool with_image) const {
  const CameraModel& cam = options_.camera;
  const cv::Size size = cam.image_size;
  const Look look = options_.look;
  SimFrame out;
  FrameTruth& truth = out.truth;
  truth.index = index;
  truth.timestamp_s = timestamp_s;
  truth.follower = follower;
  truth.leader = leader;
  truth.camera = follower.Compose(options_.camera_to_body);
  truth.leader_in_camera = truth.camera.ApplyInverse(leader.position);
  truth.range_bearing = RangeBearingOf(truth.leader_in_camera);

  const LeaderView lv = ProjectLeader(cam, truth.camera, leader, options_.target_size_m,
                                      1.3 * index, look);
  std::vector<OccluderView> ov;
  for (const Occluder& o : occluders_) ov.push_back(ProjectOccluder(cam, truth.camera, o, look));
  const cv::Vec3d to_leader = leader.position - truth.camera.position;
  const double leader_distance = std::hypot(to_leader[0], to_leader[1]);

  if (lv.projectable) {
    truth.projected_box =
        cv::Rect2f(static_cast<float>(lv.u0 + 0.5), static_cast<float>(lv.v0 + 0.5),
                   static_cast<float>(lv.u1 - lv.u0), static_cast<float>(lv.v1 - lv.v0));
    // Coverage of the silhouette and of the nearer occluders over the leader's whole region.
    const cv::Rect roi = RegionOf(lv.u0, lv.v0, lv.u1, lv.v1);
    HiRes silhouette(roi, -1), hidden(roi, -1);
    for (const Polygon& p : lv.polygons) silhouette.Fill(p.pixels, {});
    for (const OccluderView& v : ov) {
      if (v.distance >= leader_distance) continue;
      for (const Polygon& p : v.facets) hidden.Fill(p.pixels, {});
    }
    long total = 0, in_view = 0, visible = 0;
    for (int sy = 0; sy < silhouette.alpha.rows; ++sy) {
      const int y = roi.y + sy / kSuper;
      const bool row_in = y >= 0 && y < size.height;
      const uchar* a = silhouette.alpha.ptr<uchar>(sy);
      const uchar* h = hidden.alpha.ptr<uchar>(sy);
      for (int sx = 0; sx < silhouette.alpha.cols; ++sx) {
        if (a[sx] == 0) continue;
        ++total;
        const int x = roi.x + sx / kSuper;
        if (!row_in || x < 0 || x >= size.width) continue;
        ++in_view;
        if (h[sx] == 0) ++visible;
      }
    }
    if (total > 0) {
      truth.in_view_fraction = static_cast<double>(in_view) / total;
      truth.visible_fraction = static_cast<double>(visible) / total;
    }
    truth.visible = truth.visible_fraction >= kMinVisibleFraction;
    if (truth.visible) {
      const cv::Rect2f clipped =
          *truth.projected_box & cv::Rect2f(0, 0, static_cast<float>(size.width),
                                            static_cast<float>(size.height));
      if (clipped.area() > 0) truth.box = clipped;
      else truth.visible = false;
    }
  }
  if (!with_image) return out;

  // The frame: background, then occluders and the leader from far to near, then the sensor.
  const bool day = look == Look::kDay;
  const cv::Scalar haze = ValueOf({{196, 196, 188}, 4400}, look);
  if (day) {
    RenderBackground<uchar, 3>(*world_, truth.camera, 0.5 * (cam.fx + cam.fy), haze, &out.image);
  } else {
    RenderBackground<ushort, 1>(*world_, truth.camera, 0.5 * (cam.fx + cam.fy), haze, &out.image);
  }
  std::vector<std::pair<double, const std::vector<Polygon>*>> layers;
  for (const OccluderView& v : ov) layers.emplace_back(v.distance, &v.facets);
  if (lv.projectable) layers.emplace_back(leader_distance, &lv.polygons);
  std::stable_sort(layers.begin(), layers.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& layer : layers) {
    if (day) {
      DrawPolygons<uchar, 3>(*layer.second, &out.image);
    } else {
      DrawPolygons<ushort, 1>(*layer.second, &out.image);
    }
  }
  cv::GaussianBlur(out.image, out.image, cv::Size(0, 0), day ? 0.6 : 0.8);
  cv::Mat f;
  out.image.convertTo(f, CV_32F);
  if (options_.noise_scale > 0) {
    cv::Mat noise(f.size(), f.type());
    cv::RNG rng(StreamSeed(options_.seed, 1000000 + static_cast<std::uint64_t>(index)));
    rng.fill(noise, cv::RNG::NORMAL, 0,
             (day ? kDayNoiseSigma : kThermalNoiseSigma) * options_.noise_scale);
    f += noise;
  }
  if (!day) {
    const float drift = static_cast<float>(
        250 * std::sin(2 * kPi * timestamp_s / 23 + world_->drift_phase));
    for (int y = 0; y < f.rows; ++y) {
      float* row = f.ptr<float>(y);
      for (int x = 0; x < f.cols; ++x) row[x] += world_->column_offset[x] + drift;
    }
  }
  f.convertTo(out.image, FrameType(look));
  return out;
}

absl::StatusOr<SimFrame> FlightSimulator::Render(int index) const {
  if (index < 0 || index >= size()) {
    return absl::OutOfRangeError(
        absl::StrFormat("%s: frame %d out of range [0, %d)", name_, index, size()));
  }
  const FrameTruth& t = truth_[index];
  return RenderPoses(t.follower, t.leader, index, t.timestamp_s);
}

absl::StatusOr<cv::Mat> FlightSimulator::Frame(int index) const {
  absl::StatusOr<SimFrame> frame = Render(index);
  if (!frame.ok()) return frame.status();
  return std::move(frame->image);
}

sequence::GroundTruthBox FlightSimulator::GroundTruth(int index) const {
  return truth_.at(index).box;
}

}  // namespace wingman::sim
