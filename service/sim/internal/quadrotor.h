// The leader's 3-D model: a "+" quadrotor built from convex prisms in its body frame (FLU),
// with its paints. Its extent is exactly width x height: the side rotors' tips at body
// y = +-width/2 in the plane x = 0, the GPS puck's top and the landing cross bar's bottom at
// z = +-height/2 within 0.05 width of the z axis (see simulator.h). Internal to service/sim.
#ifndef WINGMAN_SERVICE_SIM_INTERNAL_QUADROTOR_H_
#define WINGMAN_SERVICE_SIM_INTERNAL_QUADROTOR_H_

#include <vector>

#include <opencv2/core.hpp>

#include "service/sim/internal/textures.h"

namespace wingman::sim::internal {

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

// The leader's paints, by index (kLeaderPaints).
enum PaintIndex {
  kHub,
  kCanopy,
  kArm,
  kMotor,
  kRotor,
  kBlade,
  kGear,
  kPuck,
  kLedLeft,
  kLedRight,
  kGimbal,
  kNumPaints
};
extern const Paint kLeaderPaints[kNumPaints];

// The leader of width w (body y) and height h (body z), metres, centered on the body origin;
// rotor blades turned by `blade_angle` (radians).
std::vector<Part> Quadrotor(double w, double h, double blade_angle);

}  // namespace wingman::sim::internal

#endif  // WINGMAN_SERVICE_SIM_INTERNAL_QUADROTOR_H_
