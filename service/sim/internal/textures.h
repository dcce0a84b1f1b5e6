// The simulator's textures: the tiling ground texture and the sky panorama, and the paints
// surfaces are drawn with (day colour and thermal counts). Internal to service/sim.
#ifndef WINGMAN_SERVICE_SIM_INTERNAL_TEXTURES_H_
#define WINGMAN_SERVICE_SIM_INTERNAL_TEXTURES_H_

#include <opencv2/core.hpp>

#include "service/sequence/synthetic.h"
#include "service/sim/random.h"

namespace wingman::sim::internal {

using Look = sequence::SyntheticLook;

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr int kGroundSize = 1024;     // ground texture side, texels (it tiles the plane)
inline constexpr double kGroundTexel = 0.4;  // m per ground texel
inline constexpr int kPanoWidth = 4096;      // sky panorama: 360 degrees of azimuth
inline constexpr int kPanoHeight = 1024;     // ... and 90 degrees of elevation:
inline constexpr double kPanoElevTop = 84 * kPi / 180;  // row 0
inline constexpr double kPanoPxPerRad = kPanoWidth / (2 * kPi);

// x clamped to [0, 1], then 3x^2 - 2x^3.
double SmoothStep(double x);

// How a surface looks in each look: BGR in the day, counts in the thermal image.
struct Paint {
  cv::Scalar bgr;
  double heat = 0;
};

// The paint's value in the look's frame type.
cv::Scalar ValueOf(const Paint& paint, Look look);

// CV_8UC3 (day) or CV_16UC1 (thermal).
int FrameType(Look look);

// Panorama row (continuous, pixel-center convention) of an elevation (radians).
double PanoRow(double elevation);

// The ground texture (kGroundSize^2 texels of kGroundTexel m, tiling the plane in both axes):
// grass and soil, fields with furrows, roads with dashes, roofs, tree clusters. Frame type.
cv::Mat MakeGround(Look look, Rng& rng);

// The sky panorama (kPanoWidth columns = 360 degrees of azimuth, tiling; rows from kPanoElevTop
// down to about -6 degrees): a gradient with clouds, hills, distant buildings and trees on the
// horizon, haze below it. Frame type.
cv::Mat MakePanorama(Look look, Rng& rng);

}  // namespace wingman::sim::internal

#endif  // WINGMAN_SERVICE_SIM_INTERNAL_TEXTURES_H_
