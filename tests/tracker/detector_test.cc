// The trained detector H_d (service/tracker/detector.h) and the tracker's automatic
// initialization with it (tracker.h: SetDetector, StartSearching, status kSearching):
//   - the model file: a round trip keeps every field and the filter bit for bit; a truncated,
//     corrupt, foreign or wrong-version file is INVALID_ARGUMENT naming the file, a missing one
//     NOT_FOUND;
//   - training on frames of a synthetic sequence (the generator's drone) finds the drone in
//     frames it was not trained on;
//   - a tracker with a detector and no target reports kSearching with no box while the target is
//     absent, starts by itself within a few frames of its appearance (appearing in place, or
//     entering the view from the side) and then tracks it;
//   - with a target, H_d's windows join the block search's batch while the target is lost.
// The generator's look-alike drone is switched off in these scenes: H_d, like any appearance
// model, cannot tell it from the target (it scores PSR 30-40 on the thermal look).
#include "service/tracker/detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "kernels/backend.h"
#include "kernels/opencv_interop.h"
#include "service/sequence/sequence.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"
#include "tests/tracker/recording_backend.h"
#include "wingman/v1/detector.pb.h"

namespace wingman {
namespace {

namespace fs = std::filesystem;
using sequence::SyntheticLook;

float IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0.f ? inter / uni : 0.f;
}

std::shared_ptr<kernels::Backend> CpuBackend() {
  kernels::BackendOptions options;
  options.kind = "cpu";
  return std::shared_ptr<kernels::Backend>(*kernels::CreateBackend(options));
}

// A sequence whose ground truth is kept only on frames [begin, end) (the training frames).
class FrameRangeSource : public sequence::SequenceSource {
 public:
  FrameRangeSource(const sequence::SequenceSource& inner, int begin, int end)
      : inner_(inner), begin_(begin), end_(end) {}
  const std::string& name() const override { return inner_.name(); }
  int size() const override { return inner_.size(); }
  absl::StatusOr<cv::Mat> Frame(int index) const override { return inner_.Frame(index); }
  sequence::GroundTruthBox GroundTruth(int index) const override {
    if (index < begin_ || index >= end_) return std::nullopt;
    return inner_.GroundTruth(index);
  }

 private:
  const sequence::SequenceSource& inner_;
  int begin_, end_;
};

// The generator's scenes without the look-alike drone: with the target, and the same scene
// without it (same background, same noise).
struct Scenes {
  std::unique_ptr<sequence::SyntheticSequence> with_target;
  std::unique_ptr<sequence::SyntheticSequence> without_target;
};

Scenes MakeScenes(SyntheticLook look) {
  sequence::SyntheticOptions options;
  options.look = look;
  options.distractors = false;
  Scenes scenes;
  scenes.with_target = *sequence::SyntheticSequence::Create(options);
  options.draw_target = false;
  scenes.without_target = *sequence::SyntheticSequence::Create(options);
  return scenes;
}

// The training set of these tests: every 3rd frame of 0-89 (before the pole's occlusion), 30
// samples of the drone at scales 1 to 1.5.
constexpr int kTrainEnd = 90;
constexpr int kTrainEvery = 3;

DetectorModel Train(const sequence::SequenceSource& seq,
                    std::shared_ptr<kernels::Backend> backend) {
  FrameRangeSource train(seq, 0, kTrainEnd);
  const sequence::SequenceSource* sources[] = {&train};
  DetectorTrainOptions options;
  options.every = kTrainEvery;
  absl::StatusOr<DetectorModel> model = TrainDetector(sources, options, std::move(backend));
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *std::move(model) : DetectorModel{};
}

// One model per look, trained once for the whole test program.
const DetectorModel& TrainedModel(SyntheticLook look) {
  static std::map<SyntheticLook, DetectorModel>* const models =
      new std::map<SyntheticLook, DetectorModel>;
  auto it = models->find(look);
  if (it == models->end()) {
    const Scenes scenes = MakeScenes(look);
    it = models->emplace(look, Train(*scenes.with_target, CpuBackend())).first;
  }
  return it->second;
}

std::string TempFile(const std::string& name) {
  return (fs::path(::testing::TempDir()) / ("wingman_detector_" + name)).string();
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::equal(a.datastart, a.dataend, b.datastart);
}

// ------------------------------------------------------------------------- the model file

TEST(DetectorModelFileTest, RoundTripKeepsEveryFieldAndTheFilter) {
  const DetectorModel& model = TrainedModel(SyntheticLook::kDay);
  const std::string path = TempFile("roundtrip.pb");
  ASSERT_TRUE(WriteDetectorModel(model, path).ok());
  absl::StatusOr<DetectorModel> read = ReadDetectorModel(path);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->cells, model.cells);
  EXPECT_EQ(read->cell_size, model.cell_size);
  EXPECT_EQ(read->padding, model.padding);
  EXPECT_EQ(read->target_cells, model.target_cells);
  EXPECT_EQ(read->label_sigma, model.label_sigma);
  EXPECT_EQ(read->lambda, model.lambda);
  EXPECT_EQ(read->psr_exclusion_cells, model.psr_exclusion_cells);
  EXPECT_EQ(read->mean_box, model.mean_box);
  EXPECT_EQ(read->mean_aspect, model.mean_aspect);
  ASSERT_EQ(read->filter.numerators.size(), model.filter.numerators.size());
  for (size_t c = 0; c < model.filter.numerators.size(); ++c) {
    EXPECT_TRUE(SameMat(kernels::MatOf(read->filter.numerators[c]),
                        kernels::MatOf(model.filter.numerators[c])))
        << "channel " << c;
  }
  EXPECT_TRUE(
      SameMat(kernels::MatOf(read->filter.denominator), kernels::MatOf(model.filter.denominator)));
  const DetectorTrainingStats& a = read->stats;
  const DetectorTrainingStats& b = model.stats;
  EXPECT_EQ(a.sequences, b.sequences);
  EXPECT_EQ(a.annotated_frames, b.annotated_frames);
  EXPECT_EQ(a.frames_used, b.frames_used);
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.skipped_samples, b.skipped_samples);
  EXPECT_EQ(a.every, b.every);
  EXPECT_EQ(a.scales, b.scales);
  EXPECT_EQ(a.mean_psr, b.mean_psr);
  EXPECT_EQ(a.min_psr, b.min_psr);
  EXPECT_EQ(a.mean_peak, b.mean_peak);
  EXPECT_EQ(a.search_frames, b.search_frames);
  EXPECT_EQ(a.search_hits, b.search_hits);
  EXPECT_EQ(a.search_mean_psr, b.search_mean_psr);
  EXPECT_EQ(a.search_background_psr, b.search_background_psr);
  // Writing what was read gives the same bytes.
  EXPECT_EQ(*SerializeDetectorModel(*read), ReadBytes(path));
}

TEST(DetectorModelFileTest, TruncatedFileIsInvalidArgumentNamingTheFile) {
  const std::string bytes = *SerializeDetectorModel(TrainedModel(SyntheticLook::kDay));
  const std::string path = TempFile("truncated.pb");
  // Cut inside the header, inside the spectra, just before the checksum (tag + 8 bytes) and
  // inside it.
  for (size_t keep : {size_t{5}, bytes.size() / 2, bytes.size() - 9, bytes.size() - 1}) {
    WriteBytes(path, bytes.substr(0, keep));
    absl::StatusOr<DetectorModel> read = ReadDetectorModel(path);
    ASSERT_FALSE(read.ok()) << "kept " << keep << " of " << bytes.size() << " bytes";
    EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument) << read.status();
    EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
  }
  WriteBytes(path, bytes.substr(0, bytes.size() - 9));
  EXPECT_NE(ReadDetectorModel(path).status().message().find("truncated"), absl::string_view::npos);
  WriteBytes(path, "");
  EXPECT_EQ(ReadDetectorModel(path).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(DetectorModelFileTest, CorruptFileIsInvalidArgumentNamingTheFile) {
  const std::string bytes = *SerializeDetectorModel(TrainedModel(SyntheticLook::kDay));
  const std::string path = TempFile("corrupt.pb");
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;  // one bit of a float in the spectra
  WriteBytes(path, flipped);
  absl::StatusOr<DetectorModel> read = ReadDetectorModel(path);
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
  EXPECT_NE(read.status().message().find("corrupt"), absl::string_view::npos) << read.status();

  // Not a model at all: text, and a protobuf of another kind (wingman.v1 DetectorFeatures).
  WriteBytes(path, "x,y,w,h\n1,2,3,4\n");
  read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
  v1::DetectorFeatures other;
  other.set_name("fhog31+intensity");
  WriteBytes(path, other.SerializeAsString());
  read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find("not a detector model"), absl::string_view::npos)
      << read.status();
}

TEST(DetectorModelFileTest, WrongVersionOrFeaturesAreRejectedNamingTheFile) {
  v1::DetectorModel p;
  ASSERT_TRUE(p.ParseFromString(*SerializeDetectorModel(TrainedModel(SyntheticLook::kDay))));
  const std::string path = TempFile("version.pb");
  p.set_version(kDetectorModelVersion + 1);
  WriteBytes(path, p.SerializeAsString());
  absl::StatusOr<DetectorModel> read = ReadDetectorModel(path);
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
  EXPECT_NE(read.status().message().find("version 2"), absl::string_view::npos) << read.status();

  p.set_version(kDetectorModelVersion);
  p.mutable_features()->set_channels(31);
  WriteBytes(path, p.SerializeAsString());
  read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find("features"), absl::string_view::npos) << read.status();

  // A model trained before the orientation votes were shared (features "fhog31+intensity",
  // one orientation per pixel): its filter does not match this build's features.
  p.mutable_features()->set_channels(kernels::kFeatureChannels);
  p.mutable_features()->set_name("fhog31+intensity");
  WriteBytes(path, p.SerializeAsString());
  read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find("'fhog31+intensity'"), absl::string_view::npos)
      << read.status();
  EXPECT_NE(read.status().message().find(kDetectorFeatures), absl::string_view::npos)
      << read.status();
  p.mutable_features()->set_name(kDetectorFeatures);

  // Geometry that disagrees with the spectra (checksum intact): caught by the size checks.
  p.set_cells_width(p.cells_width() + 1);
  WriteBytes(path, p.SerializeAsString());
  read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
}

TEST(DetectorModelFileTest, MissingFileIsNotFoundNamingIt) {
  const std::string path = TempFile("does_not_exist.pb");
  fs::remove(path);
  absl::StatusOr<DetectorModel> read = ReadDetectorModel(path);
  EXPECT_EQ(read.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(read.status().message().find(path), absl::string_view::npos) << read.status();
  // A directory is not a model file either.
  EXPECT_EQ(ReadDetectorModel(::testing::TempDir()).status().code(), absl::StatusCode::kNotFound);
}

TEST(DetectorModelTest, ValidateAndSerializeRejectInconsistentModels) {
  const DetectorModel good = TrainedModel(SyntheticLook::kDay);
  ASSERT_TRUE(good.Validate().ok()) << good.Validate();
  DetectorModel m = good;
  m.filter.numerators.pop_back();
  EXPECT_EQ(m.Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SerializeDetectorModel(m).status().code(), absl::StatusCode::kInvalidArgument);
  m = good;
  m.filter.denominator.at(0, 0) = std::nanf("");
  EXPECT_EQ(m.Validate().code(), absl::StatusCode::kInvalidArgument);
  m = good;
  m.cells.width = 7;  // not 2,3,5-smooth
  EXPECT_EQ(m.Validate().code(), absl::StatusCode::kInvalidArgument);
  m = good;
  m.target_cells.width = m.cells.width + 1.f;
  EXPECT_EQ(m.Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      Detector::Create(std::make_shared<const DetectorModel>(m), CpuBackend()).status().code(),
      absl::StatusCode::kInvalidArgument);
}

// ------------------------------------------------------------------------- training, detection

TEST(DetectorTrainTest, ReportsItsSamplesAndASelfCheck) {
  const DetectorModel& model = TrainedModel(SyntheticLook::kDay);
  const DetectorTrainingStats& s = model.stats;
  EXPECT_EQ(s.sequences, 1);
  EXPECT_EQ(s.annotated_frames, kTrainEnd);  // the drone is in view on frames 0-89
  EXPECT_EQ(s.frames_used, kTrainEnd / kTrainEvery);
  EXPECT_EQ(s.samples + s.skipped_samples, s.frames_used);
  EXPECT_GE(s.samples, 25);
  EXPECT_EQ(s.every, kTrainEvery);
  EXPECT_EQ(s.scales, std::vector<float>{1.f});
  // The template: about 24 x 24 cells shaped like the mean window, FFT-friendly sides.
  EXPECT_TRUE(kernels::IsFftFriendly(model.cells.width) &&
              kernels::IsFftFriendly(model.cells.height));
  EXPECT_NEAR(std::sqrt(static_cast<float>(model.cells.area())), 24.f, 3.f);
  EXPECT_GT(model.mean_aspect, 1.f);  // the drone is wider than high
  // On its own training frames: sharp peaks at the boxes, and every search finds the box.
  EXPECT_GT(s.min_psr, 10.f);
  EXPECT_GT(s.mean_psr, 20.f);
  EXPECT_GT(s.mean_peak, 0.f);
  EXPECT_EQ(s.search_frames, 4);
  EXPECT_EQ(s.search_hits, s.search_frames);
  EXPECT_GT(s.search_mean_psr, s.search_background_psr);
  std::printf(
      "training: %d samples, %dx%d cells, self-check PSR mean %.2f min %.2f, search %d/%d "
      "PSR %.2f, background %.2f\n",
      s.samples, model.cells.width, model.cells.height, s.mean_psr, s.min_psr, s.search_hits,
      s.search_frames, s.search_mean_psr, s.search_background_psr);
}

TEST(DetectorTrainTest, ScalesAndEveryShapeTheSamples) {
  const Scenes scenes = MakeScenes(SyntheticLook::kDay);
  FrameRangeSource train(*scenes.with_target, 0, 40);
  const sequence::SequenceSource* sources[] = {&train};
  DetectorTrainOptions options;
  options.every = 4;
  options.scales = {0.9f, 1.f, 1.1f};
  options.self_check_searches = 0;
  absl::StatusOr<DetectorModel> model = TrainDetector(sources, options, CpuBackend());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->stats.frames_used, 10);
  EXPECT_EQ(model->stats.samples + model->stats.skipped_samples, 30);
  EXPECT_EQ(model->stats.search_frames, 0);
}

TEST(DetectorTrainTest, BadInputIsInvalidArgument) {
  const Scenes scenes = MakeScenes(SyntheticLook::kDay);
  const sequence::SequenceSource* sources[] = {scenes.with_target.get()};
  auto backend = CpuBackend();
  EXPECT_EQ(TrainDetector({}, DetectorTrainOptions{}, backend).status().code(),
            absl::StatusCode::kInvalidArgument);
  FrameRangeSource none(*scenes.with_target, 0, 0);  // no annotated frame
  const sequence::SequenceSource* empty[] = {&none};
  absl::StatusOr<DetectorModel> model = TrainDetector(empty, DetectorTrainOptions{}, backend);
  EXPECT_EQ(model.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(model.status().message().find(scenes.with_target->name()), absl::string_view::npos)
      << model.status();
  for (auto bad : std::vector<void (*)(DetectorTrainOptions&)>{
           [](DetectorTrainOptions& o) { o.every = 0; },
           [](DetectorTrainOptions& o) { o.scales.clear(); },
           [](DetectorTrainOptions& o) { o.scales = {0.f}; },
           [](DetectorTrainOptions& o) { o.template_cells = 2; },
           [](DetectorTrainOptions& o) { o.lambda = 0.f; },
           [](DetectorTrainOptions& o) { o.search.num_scales = 4; },
       }) {
    DetectorTrainOptions options;
    bad(options);
    EXPECT_EQ(TrainDetector(sources, options, backend).status().code(),
              absl::StatusCode::kInvalidArgument);
  }
}

TEST(DetectorSearchTest, WindowsCoverTheFrameAtEveryScale) {
  auto detector = Detector::Create(
      std::make_shared<const DetectorModel>(TrainedModel(SyntheticLook::kDay)), CpuBackend());
  ASSERT_TRUE(detector.ok()) << detector.status();
  const cv::Size frame(640, 480);
  DetectorSearchOptions options;  // 5 scales, step 1.25, stride 0.5
  const std::vector<DetectorWindow> windows = (*detector)->SearchWindows(frame, options);
  std::map<float, std::vector<DetectorWindow>> by_size;
  for (const DetectorWindow& w : windows) by_size[w.box.width].push_back(w);
  EXPECT_EQ(by_size.size(), 5u);
  for (const auto& [width, group] : by_size) {
    const cv::Size2f window = (*detector)->model().WindowFor(group.front().box);
    // Every point of the frame lies within stride / 2 windows of some window's center.
    for (int y = 0; y < frame.height; y += 7) {
      for (int x = 0; x < frame.width; x += 7) {
        bool covered = false;
        for (const DetectorWindow& w : group) {
          covered |= std::abs(w.center.x - x) <= 0.5f * options.stride * window.width + 0.5f &&
                     std::abs(w.center.y - y) <= 0.5f * options.stride * window.height + 0.5f;
        }
        ASSERT_TRUE(covered) << "box width " << width << " point " << x << "," << y;
      }
    }
  }
  // A box larger than the frame is not searched.
  EXPECT_TRUE((*detector)->SearchWindows({40, 30}, options).empty());
}

// Frames the detector was not trained on: after the pole's occlusion (frames 113-186, the drone
// at 0.6x to 1.4x of its first size) and after its return (226-299).
TEST(DetectorSearchTest, FindsTheTargetInFramesItWasNotTrainedOn) {
  for (SyntheticLook look : {SyntheticLook::kDay, SyntheticLook::kThermal}) {
    SCOPED_TRACE(sequence::SyntheticLookName(look));
    const Scenes scenes = MakeScenes(look);
    auto backend = CpuBackend();
    auto detector =
        Detector::Create(std::make_shared<const DetectorModel>(TrainedModel(look)), backend);
    ASSERT_TRUE(detector.ok()) << detector.status();
    int found = 0, frames = 0;
    for (int i : {120, 135, 150, 165, 240, 255, 270, 285}) {
      const sequence::GroundTruthBox gt = scenes.with_target->GroundTruth(i);
      ASSERT_TRUE(gt.has_value()) << i;
      const kernels::Frame frame =
          kernels::FrameOf(*scenes.with_target->Frame(i), kernels::NewFrameId());
      int windows = 0;
      absl::StatusOr<std::vector<Detection>> d =
          (*detector)->Search(frame, DetectorSearchOptions{}, &windows);
      ASSERT_TRUE(d.ok()) << d.status();
      ASSERT_FALSE(d->empty());
      const float iou = IoU(d->front().box, *gt);
      std::printf("%s frame %d: %d windows, best PSR %.2f IoU %.2f\n",
                  sequence::SyntheticLookName(look), i, windows, d->front().psr, iou);
      ++frames;
      found += iou > 0.5f;
    }
    EXPECT_GE(found, frames - 1);
  }
}

// ------------------------------------------------------------------------- automatic init

struct AutoInitRun {
  int detected_at = -1;  // frame index of the result with detected = true
  int searching_frames = 0;
  int false_starts = 0;  // a measurement while the target is absent
  int tracked = 0;       // frames after the detection with IoU > 0.5
  int scored = 0;        // frames after the detection with ground truth
};

// Runs a fresh tracker with the detector over frames [begin, end) of `scenes`; the target is
// drawn from frame `appear` on (the frames before come from the scene without it).
AutoInitRun RunAutoInit(const Scenes& scenes, const DetectorModel& model, int begin, int appear,
                        int end) {
  AutoInitRun run;
  auto tracker = Tracker::Create(TrackerOptions{}, CpuBackend());
  EXPECT_TRUE(tracker.ok()) << tracker.status();
  if (!tracker.ok()) return run;
  EXPECT_TRUE((*tracker)->SetDetector(std::make_shared<const DetectorModel>(model)).ok());
  EXPECT_TRUE((*tracker)->searching());
  for (int i = begin; i < end; ++i) {
    const bool drawn = i >= appear;
    absl::StatusOr<cv::Mat> frame = (drawn ? scenes.with_target : scenes.without_target)->Frame(i);
    EXPECT_TRUE(frame.ok()) << frame.status();
    absl::StatusOr<TrackResult> r = (*tracker)->Update(*frame);
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) return run;
    const sequence::GroundTruthBox gt =
        drawn ? scenes.with_target->GroundTruth(i) : sequence::GroundTruthBox{};
    if (r->status == TrackStatus::kSearching) {
      ++run.searching_frames;
      EXPECT_FALSE(HasMeasurement(r->status));
      EXPECT_TRUE(r->box.empty()) << "frame " << i;
      EXPECT_EQ(run.detected_at, -1) << "searching again at frame " << i;
    }
    if (!gt.has_value() && HasMeasurement(r->status)) ++run.false_starts;
    if (r->detected) {
      EXPECT_EQ(run.detected_at, -1);
      EXPECT_EQ(r->status, TrackStatus::kTracking);
      EXPECT_FALSE((*tracker)->searching());
      run.detected_at = i;
      std::printf("  detected on frame %d (target drawn from %d): PSR %.2f, IoU %.2f\n", i, appear,
                  r->psr, gt ? IoU(r->box, *gt) : 0.f);
    }
    if (run.detected_at >= 0 && gt.has_value()) {
      ++run.scored;
      run.tracked += HasMeasurement(r->status) && IoU(r->box, *gt) > 0.5f;
    }
  }
  return run;
}

class AutoInitTest : public ::testing::TestWithParam<SyntheticLook> {};

INSTANTIATE_TEST_SUITE_P(Looks, AutoInitTest,
                         ::testing::Values(SyntheticLook::kDay, SyntheticLook::kThermal),
                         [](const ::testing::TestParamInfo<SyntheticLook>& param_info) {
                           return std::string(sequence::SyntheticLookName(param_info.param));
                         });

// The drone appears in place on frame 123 (frames 113-122 show the scene without it): searching
// until then, started within detector_interval + 1 frames, tracked for the next 60 frames.
TEST_P(AutoInitTest, SearchesWhileAbsentThenStartsAndTracks) {
  const Scenes scenes = MakeScenes(GetParam());
  const int begin = 113, appear = 123, end = 183;
  const AutoInitRun run = RunAutoInit(scenes, TrainedModel(GetParam()), begin, appear, end);
  EXPECT_EQ(run.false_starts, 0);
  ASSERT_GE(run.detected_at, appear);
  EXPECT_LE(run.detected_at, appear + TrackerOptions{}.detector_interval + 1);
  EXPECT_EQ(run.searching_frames, run.detected_at - begin);
  EXPECT_GE(run.tracked, 0.9 * run.scored) << run.tracked << " of " << run.scored;
}

// The drone enters the view from the right edge after its exit (generator frames 187-225 out of
// view): searching while it is away, started within 12 frames of its re-entry, then tracked.
TEST_P(AutoInitTest, StartsWhenTheTargetEntersTheView) {
  const Scenes scenes = MakeScenes(GetParam());
  const sequence::FrameRange away = scenes.with_target->out_of_view();
  ASSERT_FALSE(away.empty());
  const int begin = away.begin + 5, end = std::min(away.end + 50, scenes.with_target->size());
  const AutoInitRun run = RunAutoInit(scenes, TrainedModel(GetParam()), begin, begin, end);
  EXPECT_EQ(run.false_starts, 0);
  ASSERT_GE(run.detected_at, away.end);
  EXPECT_LE(run.detected_at, away.end + 12);
  std::printf("  %s: re-entered on frame %d, detected %d frames later\n",
              sequence::SyntheticLookName(GetParam()), away.end, run.detected_at - away.end);
  EXPECT_GE(run.tracked, 0.8 * run.scored) << run.tracked << " of " << run.scored;
}

TEST(TrackerDetectorApiTest, SearchingFollowsSetDetectorInitAndStartSearching) {
  const Scenes scenes = MakeScenes(SyntheticLook::kDay);
  const cv::Mat frame = *scenes.with_target->Frame(0);
  auto tracker = Tracker::Create(TrackerOptions{}, CpuBackend());
  ASSERT_TRUE(tracker.ok());
  Tracker& t = **tracker;
  EXPECT_FALSE(t.searching());
  EXPECT_EQ(t.Update(frame).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(t.StartSearching().code(), absl::StatusCode::kFailedPrecondition);
  DetectorModel bad = TrainedModel(SyntheticLook::kDay);
  bad.filter.numerators.clear();
  EXPECT_EQ(t.SetDetector(std::make_shared<const DetectorModel>(bad)).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(t.searching());

  const auto model = std::make_shared<const DetectorModel>(TrainedModel(SyntheticLook::kDay));
  ASSERT_TRUE(t.SetDetector(model).ok());
  EXPECT_TRUE(t.searching());
  absl::StatusOr<TrackResult> r = t.Update(frame);  // the first Update searches the whole frame
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->status, TrackStatus::kSearching);
  EXPECT_GT(r->blocks_searched, 0);
  EXPECT_GT(r->psr, 0.f);  // its best candidate

  // Removing the detector stops the search; Update needs Init again.
  ASSERT_TRUE(t.SetDetector(nullptr).ok());
  EXPECT_FALSE(t.searching());
  EXPECT_EQ(t.Update(frame).status().code(), absl::StatusCode::kFailedPrecondition);

  // Init while searching tracks the given box; a detector set while tracking keeps the target.
  ASSERT_TRUE(t.SetDetector(model).ok());
  const cv::Rect2f box = *scenes.with_target->GroundTruth(0);
  ASSERT_TRUE(t.Init(frame, box).ok());
  EXPECT_FALSE(t.searching());
  ASSERT_TRUE(t.SetDetector(model).ok());
  EXPECT_FALSE(t.searching());
  r = t.Update(*scenes.with_target->Frame(1));
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(HasMeasurement(r->status));
  EXPECT_FALSE(r->detected);

  // StartSearching drops the target.
  ASSERT_TRUE(t.StartSearching().ok());
  EXPECT_TRUE(t.searching());
  r = t.Update(*scenes.with_target->Frame(2));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->status, TrackStatus::kSearching);
}

TEST(TrackerDetectorApiTest, DetectorOptionsAreValidated) {
  for (auto bad : std::vector<void (*)(TrackerOptions&)>{
           [](TrackerOptions& o) { o.detector_interval = 0; },
           [](TrackerOptions& o) { o.detector_num_scales = 4; },
           [](TrackerOptions& o) { o.detector_scale_step = 1.f; },
           [](TrackerOptions& o) { o.detector_stride = 0.f; },
           [](TrackerOptions& o) { o.detector_candidates = 0; },
           [](TrackerOptions& o) { o.detector_psr = std::nanf(""); },
           [](TrackerOptions& o) { o.detector_peak_ratio = -1.f; },
       }) {
    TrackerOptions options;
    bad(options);
    const absl::Status s = options.Validate();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("detector_"), absl::string_view::npos) << s;
  }
}

// ------------------------------------------------------------------------- re-detection

// Tracks the day scene from 30 frames before the drone's exit to 40 after its return, with or
// without H_d; returns the frames from the return to the first measurement with IoU > 0.5 (-1:
// never). With H_d, checks that every block-search frame correlates H_rd and H_d on each block in
// one batch (3 local windows + 2 per block).
int ReacquisitionDelay(bool with_detector) {
  const Scenes scenes = MakeScenes(SyntheticLook::kDay);
  const sequence::FrameRange away = scenes.with_target->out_of_view();
  auto backend = std::make_shared<testing::RecordingBackend>();
  auto tracker = Tracker::Create(TrackerOptions{}, backend);
  EXPECT_TRUE(tracker.ok());
  const int begin = away.begin - 30;
  EXPECT_TRUE((*tracker)
                  ->Init(*scenes.with_target->Frame(begin), *scenes.with_target->GroundTruth(begin))
                  .ok());
  if (with_detector) {
    EXPECT_TRUE(
        (*tracker)
            ->SetDetector(std::make_shared<const DetectorModel>(TrainedModel(SyntheticLook::kDay)))
            .ok());
  }
  int block_frames = 0;
  for (int i = begin + 1; i < away.end + 40; ++i) {
    backend->detect_batches.clear();
    absl::StatusOr<TrackResult> r = (*tracker)->Update(*scenes.with_target->Frame(i));
    EXPECT_TRUE(r.ok()) << r.status();
    if (!r.ok()) return -1;
    if (r->blocks_searched > 0) {
      ++block_frames;
      EXPECT_FALSE(backend->detect_batches.empty());
      if (with_detector && !backend->detect_batches.empty()) {
        // The local search (H_t, H_rd at every re-detection size, the initial template), then
        // H_rd and H_d at every block.
        const TrackerOptions defaults;
        EXPECT_EQ(backend->detect_batches.front(),
                  2 + defaults.redetect_num_scales + 2 * r->blocks_searched)
            << "frame " << i;
      }
    }
    const sequence::GroundTruthBox gt = scenes.with_target->GroundTruth(i);
    if (i >= away.end && gt && HasMeasurement(r->status) && IoU(r->box, *gt) > 0.5f) {
      EXPECT_GT(block_frames, 0);
      return i - away.end;
    }
  }
  return -1;
}

// H_d joins the block search while the drone is out of view, in the same batch, and the drone
// is re-acquired no later than without it.
TEST(TrackerDetectorRedetectTest, DetectorJoinsTheBlockSearchBatch) {
  const int without = ReacquisitionDelay(false);
  const int with = ReacquisitionDelay(true);
  std::printf("re-acquired %d frames after the return with H_d, %d without\n", with, without);
  ASSERT_GE(without, 0);
  ASSERT_GE(with, 0);
  EXPECT_LE(with, without);
}

}  // namespace
}  // namespace wingman
