// wingman-sim's core: a flight-scene simulator with true 3-D geometry. A follower UAV's pinhole
// camera (intrinsics, OpenCV distortion, a camera-to-body transform) films a leader quadrotor of
// known physical size flying a known 3-D path ahead of it in the tandem formation (flight.h),
// over a cluttered world, past vertical occluders (pillars, tree trunks), optionally leaving the
// field of view and coming back. Everything is seeded and deterministic: the same options give
// the same pixels and the same truth.
//
// The scene:
//   - the leader: a "+" quadrotor (hub with canopy, GPS mast and puck, four arms with motors and
//     rotor discs with turning blades, LEDs, a gimbal, landing legs on a cross bar) whose extent
//     is exactly target_size_m: width W along its body y (the side rotors' tips, in the plane
//     through its center perpendicular to its x axis) and height H along body z (puck top to
//     cross bar bottom, both on the body z axis within 0.05 W). Seen from behind at range d on
//     the optical axis its image is f W / d by f H / d pixels (to a fraction of a pixel). Faces
//     are lit by a sun from above (day) or carry their temperature (thermal: motors hottest,
//     then hub, arms, rotor discs).
//   - the world: a textured ground plane (z = 0: fields with furrows, roads, roofs, tree
//     clusters; filtered with distance and hazed toward the horizon) below a panoramic sky
//     (gradient, clouds, a skyline of distant buildings, trees and hills), both looked up through
//     every pixel's undistorted ray, so the background moves with the follower's rotation and
//     the ground with its translation too.
//   - occluders: vertical cylinders from the ground up (concrete pillars, tree trunks), drawn in
//     depth order with the leader, so a nearer one hides it. `num_occluders` are placed by the
//     seed on the line of sight at moments spread over the flight (away from the exit window),
//     where the follower steps sideways so that the occluder stands clear of both UAVs' paths;
//     none covers the leader in the first 8% of the flight or for more than 2.5 s. A moment where
//     no such spot exists is skipped (occluders() tells how many were placed; nearly always
//     all). More can be given at explicit positions.
//   - the sensor: mild blur and per-frame Gaussian noise (seeded by seed and frame index); day:
//     CV_8UC3 BGR; thermal: CV_16UC1 counts (sky ~2500-3600, ground ~4800-8000, leader
//     7200-12500) with a fixed column pattern and a slow offset drift.
//
// Ground truth of a frame:
//   - range, azimuth, elevation: of the leader's center in the camera frame (geometry.h:
//     range from the projection center, azimuth positive right, elevation positive up).
//   - visible_fraction: the share of the leader's silhouette (its 4x4-supersampled coverage in
//     the image plane, the frame extended without limit) that lies inside the frame and is not
//     behind a nearer occluder. The leader is *visible* when visible_fraction >= 0.5
//     (kMinVisibleFraction); it is 0 when the leader is behind the camera or any of its points
//     lies beyond the camera's MaxNormalizedRadius (far outside the image).
//   - box: when visible, the tight axis-aligned box of the projected silhouette (the projections
//     of all of the model's vertices, with distortion), clipped to the frame; partial occlusion
//     keeps the whole box (as OTB annotates). Box coordinates are the project's (0-based, pixel
//     (i, j) covers [i, i+1) x [j, j+1)): a point projected by cv::projectPoints to (u, v)
//     (pixel centers at integers) is at (u + 0.5, v + 0.5) in box coordinates. Not visible:
//     no box (NaN in groundtruth.txt).
#ifndef WINGMAN_SERVICE_SIM_SIMULATOR_H_
#define WINGMAN_SERVICE_SIM_SIMULATOR_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/sim/flight.h"
#include "service/sim/geometry.h"

namespace wingman::sim {

// The camera's look: day (CV_8UC3 BGR) or thermal (CV_16UC1).
using Look = sequence::SyntheticLook;

// A leader that shows less than this share of its silhouette is not visible (no box).
inline constexpr double kMinVisibleFraction = 0.5;

// A vertical cylinder standing on the ground plane.
struct Occluder {
  enum class Kind { kPillar, kTrunk };
  double x_m = 0, y_m = 0;  // its axis, world frame
  double radius_m = 0.3;
  double height_m = 30;  // top above the ground
  Kind kind = Kind::kPillar;
};

// Options of a simulated flight. Defaults: 300 frames of the tandem path at 30 fps, 640x480 day
// camera with f = 500 px and no distortion, a 0.6 x 0.25 m leader 3-8 m ahead, no occluder, no
// exit.
struct SimOptions {
  std::uint64_t seed = 1;  // seeds the path phases, the textures, the occluders and the noise
  int num_frames = 300;    // 1..100000
  double fps = 30;         // frame rate, (0, 1000]; frame i is at i / fps seconds
  Look look = Look::kDay;
  cv::Size2d target_size_m{0.6, 0.25};  // leader width x height, metres (each 0.05..5)
  CameraModel camera;                   // see geometry.h (Validate()d)
  // Camera -> follower body (geometry.h): the forward camera 10 cm ahead of the body center.
  Pose camera_to_body = CameraToBody(0, {0.1, 0, 0});
  FlightPath path = FlightPath::kTandem;
  double speed_mps = 3;    // leader's mean speed, (0, 30]
  double altitude_m = 12;  // leader's starting altitude, 2..500
  double range_min_m = 3;  // follower-leader distance limits, 1 <= min <= max <= 200
  double range_max_m = 8;
  int num_occluders = 0;            // seeded occluders on the line of sight, 0..50 (see above)
  std::vector<Occluder> occluders;  // more occluders at explicit positions
  bool exit_and_reentry = false;    // the follower looks away mid-flight (38%-62%) and back
  float noise_scale = 1.f;  // sensor noise multiplier (1: day sigma 2 levels, thermal 30 counts)
  std::string name;         // sequence name; empty gives "sim_<path>_<look>"

  // INVALID_ARGUMENT naming the bad field.
  absl::Status Validate() const;
};

// The truth of one frame (see the file comment).
struct FrameTruth {
  int index = 0;
  double timestamp_s = 0;
  Pose follower;                        // body -> world
  Pose leader;                          // body -> world
  Pose camera;                          // camera -> world (follower composed with camera_to_body)
  cv::Vec3d leader_in_camera{0, 0, 0};  // the leader's center, camera frame, metres
  RangeBearing range_bearing;           // of leader_in_camera
  double in_view_fraction = 0;          // share of the silhouette inside the frame
  double visible_fraction = 0;          // ... and not behind a nearer occluder
  bool visible = false;                 // visible_fraction >= kMinVisibleFraction
  sequence::GroundTruthBox box;         // the box when visible, else nullopt
  // The unclipped box of the projected silhouette whenever the leader is projectable (also when
  // it is occluded or partly outside the frame); nullopt when it is not.
  sequence::GroundTruthBox projected_box;
};

// One rendered frame and its truth.
struct SimFrame {
  cv::Mat image;  // CV_8UC3 (day) or CV_16UC1 (thermal)
  FrameTruth truth;
};

// A simulated flight: a SequenceSource (frames rendered on demand, ground truth = the boxes) with
// the 3-D truth of every frame. Thread-compatible: const methods may run concurrently.
class FlightSimulator : public sequence::SequenceSource {
 public:
  // Builds the world and the truth of every frame (no frame is rendered yet). INVALID_ARGUMENT
  // for bad options.
  static absl::StatusOr<std::unique_ptr<FlightSimulator>> Create(const SimOptions& options);

  ~FlightSimulator() override;

  const std::string& name() const override { return name_; }
  int size() const override { return options_.num_frames; }
  absl::StatusOr<cv::Mat> Frame(int index) const override;
  sequence::GroundTruthBox GroundTruth(int index) const override;

  // Renders frame `index` with its truth. OUT_OF_RANGE for a bad index.
  absl::StatusOr<SimFrame> Render(int index) const;

  // The truth of frame `index` (0 <= index < size()).
  const FrameTruth& truth(int index) const { return truth_.at(index); }

  // Renders the world with the UAVs at the given poses (body -> world) instead of the flight's;
  // `index` seeds the sensor noise and turns the rotors, `timestamp_s` is copied into the truth.
  // For tests and custom trajectories.
  absl::StatusOr<SimFrame> RenderPoses(const Pose& follower, const Pose& leader, int index,
                                       double timestamp_s) const;
  // The truth RenderPoses would give, without rendering the frame.
  FrameTruth TruthForPoses(const Pose& follower, const Pose& leader, int index,
                           double timestamp_s) const;

  // All occluders: the seeded ones, then options().occluders.
  const std::vector<Occluder>& occluders() const { return occluders_; }
  // The flight the frames follow.
  const Flight& flight() const { return *flight_; }
  const SimOptions& options() const { return options_; }

 private:
  struct World;  // textures and per-pixel rays; defined in simulator.cc

  FlightSimulator(SimOptions options, std::unique_ptr<Flight> flight, std::unique_ptr<World> world);
  void PlaceOccluders();
  absl::StatusOr<SimFrame> RenderInternal(const Pose& follower, const Pose& leader, int index,
                                          double timestamp_s, bool with_image) const;

  SimOptions options_;
  std::string name_;
  std::unique_ptr<Flight> flight_;
  std::unique_ptr<World> world_;
  std::vector<Occluder> occluders_;
  std::vector<FrameTruth> truth_;
};

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_SIMULATOR_H_
