// A deterministic, seeded generator of synthetic tracking sequences with exact ground truth.
//
// The scene: a textured quadcopter (body panels, arms, rotor discs, legs, gimbal) flies a curved,
// accelerating path (a C1 cubic Hermite spline through jittered waypoints plus a small wobble)
// over a panning, cluttered background (sky with clouds above a horizon; fields, roads, trees and
// buildings below). Along the way it changes scale (0.6x..1.6x of the initial size), rolls
// (about +-10 degrees) and yaws (its width shrinks by up to 12%); a foreground pole sweeps over
// it (full occlusion); it leaves the frame on the right and comes back; a look-alike drone and a
// bird move nearby as distractors. Frames get mild Gaussian blur and per-frame sensor noise.
//
// Two looks: kDay (CV_8UC3 BGR, slowly varying illumination) and kThermal (CV_16UC1, counts in
// about 2000..12000: a hot target over a cooler scene, fixed-pattern column noise, temporal noise,
// a slow offset drift).
//
// Ground truth is exact: the box is the tight bounding box of the target pixels whose alpha is
// >= 0.5 in the rendered frame, clipped to the frame; a frame is marked absent (OTB: NaN) when
// less than kMinVisibleFraction of the target's silhouette is visible (outside the frame or
// behind the pole). Partial occlusion keeps the full (unoccluded) box, as OTB annotates it.
//
// Every frame is rendered on demand from the options alone (per-frame noise is seeded by
// (seed, frame index)), so Frame(i) is random-access and the same options give the same pixels.
#ifndef WINGMAN_SERVICE_SEQUENCE_SYNTHETIC_H_
#define WINGMAN_SERVICE_SEQUENCE_SYNTHETIC_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "service/sequence/sequence.h"

namespace wingman::sequence {

// How the synthetic camera renders the scene.
enum class SyntheticLook {
  kDay,      // CV_8UC3 BGR color
  kThermal,  // CV_16UC1, hot target on a cooler background
};

// "day" or "thermal".
const char* SyntheticLookName(SyntheticLook look);

// Parses "day" or "thermal"; INVALID_ARGUMENT naming the valid values otherwise.
absl::StatusOr<SyntheticLook> ParseSyntheticLook(std::string_view name);

// A target that is less visible than this fraction of its silhouette is marked absent.
inline constexpr float kMinVisibleFraction = 0.25f;

// Options of the generator. Defaults give the built-in 300-frame 640x480 sequences.
struct SyntheticOptions {
  // Seeds every random choice (waypoint jitter, textures, noise). Same seed, same pixels.
  std::uint64_t seed = 1;
  SyntheticLook look = SyntheticLook::kDay;
  // Number of frames (>= 10). Events are placed at fixed fractions of the sequence.
  int num_frames = 300;
  // Frame size in pixels (each side 160..4096).
  cv::Size frame_size{640, 480};
  // Target silhouette width x height at scale 1 (the first frame), pixels; each side >= 8 and
  // the larger side at most a quarter of the smaller frame side.
  cv::Size2f target_size{56.f, 36.f};
  // Whether a foreground pole sweeps over the target around 35% of the sequence.
  bool occlusion = true;
  // Whether the target leaves the frame (right edge) around 62% and re-enters around 76%.
  bool exit_and_reentry = true;
  // Whether the look-alike drone and the bird are drawn.
  bool distractors = true;
  // Multiplier of the sensor noise sigma (1 = day 2.5 gray levels, thermal 35 counts; 0 = none).
  float noise_scale = 1.f;
  // False renders the scene without the target (ground truth unchanged); for tests that check
  // where the target's pixels are.
  bool draw_target = true;
  // Name of the sequence; empty gives "synthetic_day" / "synthetic_thermal".
  std::string name;

  // INVALID_ARGUMENT naming the bad field.
  absl::Status Validate() const;
};

// A half-open range of frame indices [begin, end); empty when begin == end.
struct FrameRange {
  int begin = 0;
  int end = 0;

  // Number of frames in the range.
  int size() const { return end - begin; }
  // True when the range holds no frame.
  bool empty() const { return end <= begin; }
  // True when `frame` lies in [begin, end).
  bool Contains(int frame) const { return frame >= begin && frame < end; }
};

// The exact state of the target in one frame.
struct SyntheticFrameInfo {
  cv::Point2f center;             // silhouette center, frame pixels (pixel-center convention)
  float scale = 1.f;              // size relative to frame 0's silhouette
  float roll_deg = 0.f;           // in-plane rotation, degrees, positive = clockwise on screen
  float in_frame_fraction = 1.f;  // share of the silhouette's pixels inside the frame
  float visible_fraction = 1.f;   // share inside the frame and not behind the pole
  bool present = true;            // visible_fraction >= kMinVisibleFraction
};

// One rendered frame with the target's masks, for tests and visualisation.
struct SyntheticFrame {
  cv::Mat image;         // CV_8UC3 (day) or CV_16UC1 (thermal)
  cv::Mat target_mask;   // CV_8UC1, 255 where the target's alpha >= 0.5 (ignoring the pole)
  cv::Mat visible_mask;  // CV_8UC1, target_mask minus the pixels behind the pole
};

// A synthetic sequence (see the file comment). Thread-compatible: const methods may be called
// from several threads at once.
class SyntheticSequence : public SequenceSource {
 public:
  // Builds the scene and the exact ground truth of every frame (no frame is rendered yet).
  // INVALID_ARGUMENT for bad options.
  static absl::StatusOr<std::unique_ptr<SyntheticSequence>> Create(
      const SyntheticOptions& options);

  ~SyntheticSequence() override;

  const std::string& name() const override { return name_; }
  int size() const override { return options_.num_frames; }
  absl::StatusOr<cv::Mat> Frame(int index) const override;
  GroundTruthBox GroundTruth(int index) const override;

  // Renders frame `index` with its target masks. OUT_OF_RANGE for a bad index.
  absl::StatusOr<SyntheticFrame> Render(int index) const;

  // The exact target state of frame `index` (0 <= index < size()).
  const SyntheticFrameInfo& info(int index) const { return info_.at(index); }

  // The frames marked absent because the pole covers the target (the longest such run; empty
  // when options().occlusion is false).
  FrameRange occlusion() const { return occlusion_; }

  // The frames marked absent because the target is outside the frame (the longest such run;
  // empty when options().exit_and_reentry is false).
  FrameRange out_of_view() const { return out_of_view_; }

  // The options the sequence was made with.
  const SyntheticOptions& options() const { return options_; }

 private:
  struct Scene;  // textures, sprites and paths; defined in synthetic.cc

  SyntheticSequence(SyntheticOptions options, std::unique_ptr<Scene> scene);
  void ComputeGroundTruth();

  SyntheticOptions options_;
  std::string name_;
  std::unique_ptr<Scene> scene_;
  std::vector<SyntheticFrameInfo> info_;
  std::vector<GroundTruthBox> ground_truth_;
  FrameRange occlusion_;
  FrameRange out_of_view_;
};

// The built-in synthetic sequence of a look: default options with that look (300 frames,
// 640x480, seed 1), named "synthetic_day" or "synthetic_thermal".
absl::StatusOr<std::unique_ptr<SyntheticSequence>> MakeBuiltinSynthetic(SyntheticLook look);

}  // namespace wingman::sequence

#endif  // WINGMAN_SERVICE_SEQUENCE_SYNTHETIC_H_
