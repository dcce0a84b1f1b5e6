#include "service/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "service/sim/internal/quadrotor.h"
#include "service/sim/internal/textures.h"
#include "service/sim/random.h"

namespace wingman::sim {
namespace {

using internal::Face;
using internal::FrameType;
using internal::kGroundSize;
using internal::kGroundTexel;
using internal::kLeaderPaints;
using internal::kPanoHeight;
using internal::kPanoPxPerRad;
using internal::kPanoWidth;
using internal::kPi;
using internal::MakeGround;
using internal::MakePanorama;
using internal::Paint;
using internal::PanoRow;
using internal::Part;
using internal::Quadrotor;
using internal::ValueOf;

constexpr int kSuper = 4;       // polygons are rasterized at kSuper x kSuper samples per pixel
constexpr int kFixedShift = 4;  // fractional bits of the vertices given to cv::fillPoly
constexpr double kNear = 0.05;  // m: points closer to the camera plane are not projected
constexpr double kHazeDistance = 350;        // m: ground fades to haze with exp(-distance / this)
constexpr double kDayNoiseSigma = 2.0;       // gray levels at noise_scale 1
constexpr double kThermalNoiseSigma = 30.0;  // counts at noise_scale 1
constexpr int kOccluderFacets = 8;           // facets of the visible half of a cylinder
constexpr int kLineSamples = 24;             // points along each projected occluder edge

// A polygon in frame pixels (OpenCV convention) with its fill value.
struct Polygon {
  std::vector<cv::Point2d> pixels;
  cv::Scalar value;
};

// The leader as the camera sees it.
struct LeaderView {
  bool projectable = false;               // in front of the camera and within MaxNormalizedRadius
  std::vector<Polygon> polygons;          // visible faces, farthest part first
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
  std::vector<cv::Vec3d> points;                 // every face's outline, camera frame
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
  const double s0 =
      first == 0 ? 0.0 : refine(first / (kSamples - 1.0), (first - 1) / (kSamples - 1.0));
  const double s1 =
      last == kSamples - 1 ? 1.0 : refine(last / (kSamples - 1.0), (last + 1) / (kSamples - 1.0));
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
      u0 = std::min(u0, p.x), u1 = std::max(u1, p.x), v0 = std::min(v0, p.y),
      v1 = std::max(v1, p.y);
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
  cv::Mat ground[3];                 // frame type: full, 1/4 and 1/16 resolution
  cv::Mat panorama;                  // frame type
  cv::Mat rays;                      // CV_32FC3: each pixel's undistorted unit ray, camera frame
  std::vector<float> column_offset;  // thermal fixed pattern, counts per column
  double drift_phase = 0;
};

// Renders the ground plane and the sky through every pixel's ray (frame type).
template <typename T, int kCn>
void RenderBackground(const WorldData& w, const Pose& camera, double focal, const cv::Scalar& haze,
                      cv::Mat* out) {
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
        const float footprint =
            tf * inv_focal_texel / std::sqrt(std::max(0.02f, static_cast<float>(-d[2])));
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
        float v = lod < 2.f
                      ? a0[i] + (a1[i] - static_cast<float>(a0[i])) * (lod / 2)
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
  if (!std::isfinite(fps) || fps <= 0 || fps > 1000)
    return bad("fps", "in (0, 1000]", absl::StrCat(fps));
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
                 absl::StrFormat("%g,%g,%g", camera_to_body.position[0], camera_to_body.position[1],
                                 camera_to_body.position[2]));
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
      return bad(
          "occluders", "finite, with radius in (0, 20] m and height > 0",
          absl::StrFormat("x=%g y=%g radius=%g height=%g", o.x_m, o.y_m, o.radius_m, o.height_m));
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
  name_ = options_.name.empty() ? absl::StrCat("sim_", FlightPathName(options_.path), "_",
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
    const Occluder::Kind kind =
        rng.Uniform(0, 1) < 0.5 ? Occluder::Kind::kPillar : Occluder::Kind::kTrunk;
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

  const LeaderView lv =
      ProjectLeader(cam, truth.camera, leader, options_.target_size_m, 1.3 * index, look);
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
          *truth.projected_box &
          cv::Rect2f(0, 0, static_cast<float>(size.width), static_cast<float>(size.height));
      if (clipped.area() > 0)
        truth.box = clipped;
      else
        truth.visible = false;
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
    const float drift =
        static_cast<float>(250 * std::sin(2 * kPi * timestamp_s / 23 + world_->drift_phase));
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
