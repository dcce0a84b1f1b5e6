// Writes a simulated flight to a directory, the contract of wingman-sim:
//
//   DIR/img/NNNNNN.jpg     day frames (JPEG), or NNNNNN.png for thermal (16-bit PNG); NNNNNN is
//                          the 0-based frame index, 6 digits (000000, 000001, ...)
//   DIR/groundtruth.txt    SPEC section 5 (OTB): one 1-based "x,y,w,h" per frame,
//                          "NaN,NaN,NaN,NaN" where the leader is not visible
//   DIR/truth.csv          frame,timestamp,range_m,azimuth_rad,elevation_rad,visible
//                          (frame 0-based; timestamp in s; range, azimuth, elevation of the
//                          leader's center in the camera frame as in geometry.h, written for
//                          every frame, also when it is not visible; visible 1 or 0)
//   DIR/poses.csv          frame,timestamp, then for the follower and the leader (prefixes
//                          follower_ and leader_): x,y,z (world, m), qw,qx,qy,qz (body -> world
//                          quaternion), yaw,pitch,roll (ZYX, rad; geometry.h)
//   DIR/calibration.yaml   cv::FileStorage: camera_matrix (3x3), distortion_coefficients (1x5,
//                          k1 k2 p1 p2 k3), image_width, image_height, target_size_m ([width,
//                          height] in m), target_width_m, target_height_m, camera_type
//                          (day|thermal), fps, camera_to_body (4x4: p_body = R p_camera + t)
#ifndef WINGMAN_SERVICE_SIM_WRITER_H_
#define WINGMAN_SERVICE_SIM_WRITER_H_

#include <string>

#include "absl/status/status.h"
#include "service/sim/simulator.h"

namespace wingman::sim {

// The header lines of truth.csv and poses.csv (no newline).
inline constexpr char kTruthCsvHeader[] =
    "frame,timestamp,range_m,azimuth_rad,elevation_rad,visible";
extern const char kPosesCsvHeader[];

// The file name of frame `index` in img/ ("000042.jpg" or "000042.png").
std::string FrameFileName(int index, Look look);

// Writes calibration.yaml for `options` to `path`. INTERNAL when it cannot be written.
absl::Status WriteCalibration(const SimOptions& options, const std::string& path);

// Writes the whole flight to `dir` (created as needed). INVALID_ARGUMENT if DIR/img already holds
// frame files (no silent mixing of flights); INTERNAL when a file cannot be written. Frames are
// rendered one at a time.
absl::Status WriteFlight(const FlightSimulator& sim, const std::string& dir);

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_WRITER_H_
