#include "service/sim/internal/quadrotor.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace wingman::sim::internal {
namespace {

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
  return Prism(
      {{lo[0], lo[1], lo[2]}, {hi[0], lo[1], lo[2]}, {hi[0], hi[1], lo[2]}, {lo[0], hi[1], lo[2]}},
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

}  // namespace

const Paint kLeaderPaints[kNumPaints] = {
    {{205, 205, 210}, 9400}, {{50, 50, 190}, 10200}, {{50, 50, 54}, 8300}, {{28, 28, 30}, 12500},
    {{160, 164, 168}, 7200}, {{70, 70, 72}, 7600},   {{60, 60, 62}, 7800}, {{235, 235, 235}, 8600},
    {{40, 40, 235}, 11000},  {{40, 220, 40}, 11000}, {{30, 30, 30}, 10500}};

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
}  // namespace wingman::sim::internal
