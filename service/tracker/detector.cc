// The trained detector H_d (detector.h): model checks, training over annotated sources, the
// full-frame search, and the model file (proto/wingman/v1/detector.proto).
#include "service/tracker/detector.h"

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "kernels/absl_interop.h"
#include "kernels/opencv_interop.h"
#include "wingman/v1/detector.pb.h"

namespace wingman {
namespace {

namespace fs = std::filesystem;

// The smallest box side (px) of a training sample or a searched box.
constexpr float kMinSidePx = 4.f;
// Non-maximum suppression of the search: a detection overlapping a better one by more than this
// IoU is the same target seen from another window or scale.
constexpr float kSuppressionIoU = 0.3f;
// The self-check's full-frame search counts a detection as the target above this IoU, and as
// background below kBackgroundIoU.
constexpr float kHitIoU = 0.5f;
constexpr float kBackgroundIoU = 0.1f;

float IoU(const cv::Rect2f& a, const cv::Rect2f& b) {
  const float inter = (a & b).area();
  const float uni = a.area() + b.area() - inter;
  return uni > 0.f ? inter / uni : 0.f;
}

cv::Rect2f BoxAt(cv::Point2f center, cv::Size2f size) {
  return {center.x - 0.5f * size.width, center.y - 0.5f * size.height, size.width, size.height};
}

cv::Point2f Center(const cv::Rect2f& b) { return {b.x + 0.5f * b.width, b.y + 0.5f * b.height}; }

bool AllFinite(const cv::Mat& m) { return cv::checkRange(m, true, nullptr, -FLT_MAX, FLT_MAX); }

// 64-bit FNV-1a over the little-endian bytes of the floats of `a`, then `b`.
std::uint64_t Checksum(const google::protobuf::RepeatedField<float>& a,
                       const google::protobuf::RepeatedField<float>& b) {
  std::uint64_t h = 14695981039346656037ull;
  for (const auto* field : {&a, &b}) {
    for (float v : *field) {
      std::uint32_t bits;
      std::memcpy(&bits, &v, sizeof(bits));
      for (int i = 0; i < 4; ++i) {
        h ^= (bits >> (8 * i)) & 0xffu;
        h *= 1099511628211ull;
      }
    }
  }
  return h;
}

absl::Status BadModel(const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("detector model: ", what));
}

}  // namespace

// ------------------------------------------------------------------------- model

kernels::TranslationSpec DetectorModel::Spec() const {
  kernels::TranslationSpec spec;
  spec.cells = cells;
  spec.cell_size = cell_size;
  spec.label_sigma = label_sigma;
  spec.lambda = lambda;
  spec.psr_exclusion = psr_exclusion_cells;
  spec.histogram_weight = 0.f;
  spec.target_cells = target_cells;
  return spec;
}

cv::Size2f DetectorModel::WindowFor(cv::Size2f box) const {
  return {box.width * cells.width / target_cells.width,
          box.height * cells.height / target_cells.height};
}

absl::Status DetectorModel::Validate() const {
  if (cells.width < 4 || cells.height < 4 || cells.width > 1024 || cells.height > 1024 ||
      !kernels::IsFftFriendly(cells.width) || !kernels::IsFftFriendly(cells.height)) {
    return BadModel(absl::StrCat("template grid ", cells.width, "x", cells.height,
                                 " cells: each side must be 2,3,5-smooth and in [4, 1024]"));
  }
  if (cell_size < 1 || cell_size > 16) {
    return BadModel(absl::StrCat("cell size ", cell_size, " not in [1, 16]"));
  }
  if (!(padding >= 0.f && padding <= 10.f)) {
    return BadModel(absl::StrCat("padding ", padding, " not in [0, 10]"));
  }
  if (!(target_cells.width > 0.f && target_cells.width <= cells.width &&
        target_cells.height > 0.f && target_cells.height <= cells.height)) {
    return BadModel(absl::StrCat("target ", target_cells.width, "x", target_cells.height,
                                 " cells does not fit the ", cells.width, "x", cells.height,
                                 " grid"));
  }
  if (!(label_sigma > 0.f) || !std::isfinite(label_sigma)) {
    return BadModel(absl::StrCat("label sigma ", label_sigma, " must be finite and > 0"));
  }
  if (!(lambda > 0.f) || !std::isfinite(lambda)) {
    return BadModel(absl::StrCat("lambda ", lambda, " must be finite and > 0"));
  }
  if (psr_exclusion_cells < 0 || psr_exclusion_cells > 8) {
    return BadModel(absl::StrCat("PSR exclusion ", psr_exclusion_cells, " not in [0, 8]"));
  }
  if (!(mean_box.width > 0.f && mean_box.height > 0.f) || !std::isfinite(mean_box.area())) {
    return BadModel(
        absl::StrCat("mean box ", mean_box.width, "x", mean_box.height, " must be finite and > 0"));
  }
  if (!(mean_aspect > 0.f) || !std::isfinite(mean_aspect)) {
    return BadModel(absl::StrCat("mean aspect ", mean_aspect, " must be finite and > 0"));
  }
  if (auto s = kernels::CheckFilterState(Spec(), filter); !s.ok()) {
    return BadModel(std::string(s.message()));
  }
  for (const kernels::ComplexPlane& a : filter.numerators) {
    if (!AllFinite(kernels::MatOf(a))) {
      return BadModel("a numerator spectrum has a non-finite value");
    }
  }
  const cv::Mat denominator = kernels::MatOf(filter.denominator);
  double min_b = 0.0;
  cv::minMaxLoc(denominator, &min_b);
  if (!AllFinite(denominator) || min_b < 0.0) {
    return BadModel("the denominator spectrum must be finite and >= 0");
  }
  return absl::OkStatus();
}

absl::Status DetectorSearchOptions::Validate() const {
  if (num_scales < 1 || num_scales > 15 || num_scales % 2 == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("detector search: num_scales ", num_scales, " must be odd, in [1, 15]"));
  }
  if (!(scale_step > 1.f && scale_step <= 4.f)) {
    return absl::InvalidArgumentError(
        absl::StrCat("detector search: scale_step ", scale_step, " not in (1, 4]"));
  }
  if (!(stride >= 0.1f && stride <= 1.f)) {
    return absl::InvalidArgumentError(
        absl::StrCat("detector search: stride ", stride, " not in [0.1, 1]"));
  }
  if (std::isnan(min_psr)) return absl::InvalidArgumentError("detector search: min_psr is NaN");
  if (max_detections < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("detector search: max_detections ", max_detections, " must be >= 1"));
  }
  return absl::OkStatus();
}

absl::Status DetectorTrainOptions::Validate() const {
  auto bad = [](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("detector training: ", what));
  };
  if (template_cells < 8 || template_cells > 256) {
    return bad(absl::StrCat("template_cells ", template_cells, " not in [8, 256]"));
  }
  if (cell_size < 1 || cell_size > 16) {
    return bad(absl::StrCat("cell_size ", cell_size, " not in [1, 16]"));
  }
  if (!(padding >= 0.f && padding <= 10.f)) {
    return bad(absl::StrCat("padding ", padding, " not in [0, 10]"));
  }
  if (!(output_sigma_factor > 0.f) || !std::isfinite(output_sigma_factor)) {
    return bad(absl::StrCat("output_sigma_factor ", output_sigma_factor, " must be > 0"));
  }
  if (!(lambda > 0.f) || !std::isfinite(lambda)) {
    return bad(absl::StrCat("lambda ", lambda, " must be > 0"));
  }
  if (psr_exclusion_cells < 0 || psr_exclusion_cells > 8) {
    return bad(absl::StrCat("psr_exclusion_cells ", psr_exclusion_cells, " not in [0, 8]"));
  }
  if (every < 1) return bad(absl::StrCat("every ", every, " must be >= 1"));
  if (scales.empty()) return bad("no training scale");
  for (float s : scales) {
    if (!(s >= 0.25f && s <= 4.f)) return bad(absl::StrCat("scale ", s, " not in [0.25, 4]"));
  }
  if (self_check_searches < 0) {
    return bad(absl::StrCat("self_check_searches ", self_check_searches, " must be >= 0"));
  }
  return search.Validate();
}

// ------------------------------------------------------------------------- detection

Detector::Detector(std::shared_ptr<const DetectorModel> model,
                   std::shared_ptr<kernels::Backend> backend, kernels::ModelId id)
    : model_(std::move(model)), backend_(std::move(backend)), id_(id) {}

Detector::~Detector() { (void)backend_->ReleaseModel(id_); }

absl::StatusOr<std::unique_ptr<Detector>> Detector::Create(
    std::shared_ptr<const DetectorModel> model, std::shared_ptr<kernels::Backend> backend) {
  if (model == nullptr) return absl::InvalidArgumentError("no detector model");
  if (backend == nullptr) return absl::InvalidArgumentError("no backend for the detector");
  if (auto s = model->Validate(); !s.ok()) return s;
  absl::StatusOr<kernels::ModelId> id =
      kernels::ToAbsl(backend->CreateTranslationModel(model->Spec()));
  if (!id.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "detector model on backend ", std::string(backend->name()), ": ", id.status().message()));
  }
  if (auto s = backend->WriteTranslationFilter(*id, model->filter); !s.ok()) {
    (void)backend->ReleaseModel(*id);
    return kernels::ToAbsl(s);
  }
  return std::unique_ptr<Detector>(new Detector(std::move(model), std::move(backend), *id));
}

std::vector<DetectorWindow> Detector::SearchWindows(cv::Size frame,
                                                    const DetectorSearchOptions& options) const {
  std::vector<DetectorWindow> windows;
  const int mid = (options.num_scales - 1) / 2;
  for (int k = -mid; k <= mid; ++k) {
    const cv::Size2f box = model_->mean_box * std::pow(options.scale_step, static_cast<float>(k));
    if (box.width < kMinSidePx || box.height < kMinSidePx || box.width > frame.width ||
        box.height > frame.height) {
      continue;
    }
    const cv::Size2f window = model_->WindowFor(box);
    // An even grid whose spacing is at most stride x the window along each axis.
    const int nx =
        std::max(1, static_cast<int>(std::ceil(frame.width / (options.stride * window.width))));
    const int ny =
        std::max(1, static_cast<int>(std::ceil(frame.height / (options.stride * window.height))));
    for (int r = 0; r < ny; ++r) {
      for (int c = 0; c < nx; ++c) {
        windows.push_back({{(c + 0.5f) * frame.width / nx, (r + 0.5f) * frame.height / ny}, box});
      }
    }
  }
  return windows;
}

kernels::TranslationDetectRequest Detector::Request(const DetectorWindow& window) const {
  return {id_, {window.center, model_->WindowFor(window.box)}, false};
}

Detection Detector::ToDetection(const DetectorWindow& window,
                                const kernels::TranslationDetectResult& result) const {
  const cv::Size2f size = model_->WindowFor(window.box);
  const cv::Point2f px_per_cell(size.width / model_->cells.width,
                                size.height / model_->cells.height);
  const cv::Point2f center = window.center + cv::Point2f(result.shift_cells.x * px_per_cell.x,
                                                         result.shift_cells.y * px_per_cell.y);
  return {BoxAt(center, window.box), result.psr, result.apce, result.peak};
}

absl::Status Detector::Detect(const kernels::Frame& frame, absl::Span<const DetectorWindow> windows,
                              std::vector<Detection>* out) {
  std::vector<kernels::TranslationDetectRequest> reqs;
  reqs.reserve(windows.size());
  for (const DetectorWindow& w : windows) reqs.push_back(Request(w));
  std::vector<kernels::TranslationDetectResult> det;
  if (auto s = backend_->DetectTranslation(frame, reqs, &det); !s.ok()) return kernels::ToAbsl(s);
  out->clear();
  for (size_t i = 0; i < windows.size(); ++i) out->push_back(ToDetection(windows[i], det[i]));
  return absl::OkStatus();
}

namespace {

// The best `max` of `detections` by PSR, none overlapping a better one by IoU > kSuppressionIoU.
std::vector<Detection> Suppressed(std::vector<Detection> detections, int max) {
  std::stable_sort(detections.begin(), detections.end(),
                   [](const Detection& a, const Detection& b) { return a.psr > b.psr; });
  std::vector<Detection> kept;
  for (const Detection& d : detections) {
    if (static_cast<int>(kept.size()) >= max) break;
    const bool suppressed = std::any_of(kept.begin(), kept.end(), [&](const Detection& k) {
      return IoU(k.box, d.box) > kSuppressionIoU;
    });
    if (!suppressed) kept.push_back(d);
  }
  return kept;
}

}  // namespace

absl::StatusOr<std::vector<Detection>> Detector::Search(const kernels::Frame& frame,
                                                        const DetectorSearchOptions& options,
                                                        int* windows_searched) {
  const std::vector<DetectorWindow> windows = SearchWindows(frame.image.size(), options);
  std::vector<Detection> tiled;
  if (windows_searched != nullptr) *windows_searched = 0;
  if (windows.empty()) return tiled;
  if (auto s = Detect(frame, windows, &tiled); !s.ok()) return s;
  const cv::Rect2f image(0.f, 0.f, static_cast<float>(frame.image.width),
                         static_cast<float>(frame.image.height));
  // A peak whose center left the frame is a wrap-around of the circular correlation (or a
  // target that is mostly outside): never the target.
  tiled.erase(std::remove_if(tiled.begin(), tiled.end(),
                             [&](const Detection& d) { return !image.contains(Center(d.box)); }),
              tiled.end());
  const std::vector<Detection> candidates = Suppressed(std::move(tiled), options.max_detections);

  // Refinement: a target between tile centers is attenuated by the windows' cosine window, so
  // the tiled PSR ranks the scales of one target poorly. Windows centred on each candidate at
  // its size x step^{-1, -1/2, 0, 1/2, 1}, in one more batch, give its best size and a sharper
  // position; each candidate becomes its best refinement.
  const float half = std::sqrt(options.scale_step);
  std::vector<DetectorWindow> centred;
  for (const Detection& c : candidates) {
    for (float k : {1.f / options.scale_step, 1.f / half, 1.f, half, options.scale_step}) {
      centred.push_back({Center(c.box), c.box.size() * k});
    }
  }
  std::vector<Detection> refined;
  if (auto s = Detect(frame, centred, &refined); !s.ok()) return s;
  if (windows_searched != nullptr) {
    *windows_searched = static_cast<int>(windows.size() + centred.size());
  }
  constexpr int kSizes = 5;
  std::vector<Detection> best;
  for (size_t c = 0; c < candidates.size(); ++c) {
    const auto first = refined.begin() + static_cast<std::ptrdiff_t>(c * kSizes);
    const Detection& b =
        *std::max_element(first, first + kSizes,
                          [](const Detection& x, const Detection& y) { return x.psr < y.psr; });
    if (b.psr > options.min_psr && image.contains(Center(b.box))) best.push_back(b);
  }
  return Suppressed(std::move(best), options.max_detections);
}

// ------------------------------------------------------------------------- training

namespace {

// One annotated frame chosen for training.
struct TrainingFrame {
  const sequence::SequenceSource* source = nullptr;
  int index = 0;
  cv::Rect2f box;
};

absl::StatusOr<cv::Mat> ReadTrainingFrame(const sequence::SequenceSource& source, int index) {
  absl::StatusOr<cv::Mat> frame = source.Frame(index);
  if (!frame.ok()) {
    return absl::Status(frame.status().code(), absl::StrCat(source.name(), " frame ", index, ": ",
                                                            frame.status().message()));
  }
  return frame;
}

// A box fit to be a sample: inside its frame without touching the border (toolkits clip boxes
// to the frame, so a box at the border may hold a cut target) and each side >= kMinSidePx.
bool UsableBox(const cv::Rect2f& box, cv::Size frame) {
  return box.width >= kMinSidePx && box.height >= kMinSidePx && box.x >= 1.f && box.y >= 1.f &&
         box.x + box.width <= frame.width - 1.f && box.y + box.height <= frame.height - 1.f;
}

}  // namespace

absl::StatusOr<DetectorModel> TrainDetector(
    absl::Span<const sequence::SequenceSource* const> sources, const DetectorTrainOptions& options,
    std::shared_ptr<kernels::Backend> backend) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (sources.empty()) return absl::InvalidArgumentError("detector training: no source");
  if (backend == nullptr) return absl::InvalidArgumentError("detector training: no backend");

  // Pass 1: every k-th annotated frame of each source whose box is usable (ground truth and one
  // frame per source for its size).
  DetectorModel model;
  DetectorTrainingStats& stats = model.stats;
  stats.sequences = static_cast<int>(sources.size());
  stats.every = options.every;
  stats.scales = options.scales;
  std::vector<TrainingFrame> frames;
  std::vector<std::string> names;
  for (const sequence::SequenceSource* source : sources) {
    names.push_back(source->name());
    int annotated = 0;
    cv::Size frame_size;  // of the source's first used frame (a sequence keeps its size)
    for (int i = 0; i < source->size(); ++i) {
      const sequence::GroundTruthBox box = source->GroundTruth(i);
      if (!box.has_value()) continue;
      if (annotated++ % options.every != 0) continue;
      ++stats.frames_used;
      if (frame_size.empty()) {
        absl::StatusOr<cv::Mat> first = ReadTrainingFrame(*source, i);
        if (!first.ok()) return first.status();
        frame_size = first->size();
      }
      if (UsableBox(*box, frame_size)) {
        frames.push_back({source, i, *box});
      } else {
        stats.skipped_samples += static_cast<int>(options.scales.size());
      }
    }
    stats.annotated_frames += annotated;
  }
  if (frames.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "detector training: of the ", stats.frames_used, " annotated frames used in ",
        absl::StrJoin(names, ", "), " none has a box clear of the frame border with sides >= ",
        kMinSidePx, " px"));
  }

  // The template, from the mean box: the mean window brought to about template_cells^2 cells.
  cv::Size2f sum(0.f, 0.f);
  double aspect_sum = 0.0;
  for (const TrainingFrame& t : frames) {
    sum += t.box.size();
    aspect_sum += t.box.width / t.box.height;
  }
  const float n_frames = static_cast<float>(frames.size());
  model.mean_box = {sum.width / n_frames, sum.height / n_frames};
  model.mean_aspect = static_cast<float>(aspect_sum / frames.size());
  model.padding = options.padding;
  model.cell_size = options.cell_size;
  model.lambda = options.lambda;
  model.psr_exclusion_cells = options.psr_exclusion_cells;
  const float margin = options.padding * 0.5f * (model.mean_box.width + model.mean_box.height);
  const cv::Size2f window(model.mean_box.width + margin, model.mean_box.height + margin);
  const int cs = options.cell_size;
  const float resize =  // template px per training px
      static_cast<float>(options.template_cells * cs) / std::sqrt(window.area());
  auto cells_of = [&](float px) {
    return kernels::NextFftFriendly(std::max(4, static_cast<int>(std::lround(px * resize / cs))));
  };
  model.cells = {cells_of(window.width), cells_of(window.height)};
  model.target_cells = model.mean_box * (resize / cs);
  model.label_sigma = options.output_sigma_factor * std::sqrt(model.target_cells.area());

  // Pass 2: the samples; the n-th with learning rate 1/n keeps the filter the mean of eq. 4
  // over all of them.
  absl::StatusOr<kernels::ModelId> id =
      kernels::ToAbsl(backend->CreateTranslationModel(model.Spec()));
  if (!id.ok()) return id.status();
  struct ReleaseModel {  // the training model goes with this function, whatever its exit
    kernels::Backend* backend;
    kernels::ModelId id;
    ~ReleaseModel() { (void)backend->ReleaseModel(id); }
  } release{backend.get(), *id};
  for (const TrainingFrame& t : frames) {
    absl::StatusOr<cv::Mat> image = ReadTrainingFrame(*t.source, t.index);
    if (!image.ok()) return image.status();
    const kernels::Frame frame = kernels::FrameOf(*image, kernels::NewFrameId());
    const kernels::FrameDoneOnExit frame_done(backend.get(), frame.id);
    for (float s : options.scales) {
      const cv::Size2f box = t.box.size() * s;
      if (box.width < kMinSidePx || box.height < kMinSidePx) {
        ++stats.skipped_samples;
        continue;
      }
      ++stats.samples;
      const kernels::TranslationUpdateRequest req{
          *id, {Center(t.box), model.WindowFor(box)}, 1.f / static_cast<float>(stats.samples)};
      if (auto st = backend->UpdateTranslation(frame, {&req, 1}); !st.ok())
        return kernels::ToAbsl(st);
    }
  }
  if (stats.samples == 0) {
    return absl::InvalidArgumentError(absl::StrCat("detector training: every sample of ",
                                                   absl::StrJoin(names, ", "), " has a side < ",
                                                   kMinSidePx, " px at its scale"));
  }
  if (auto s = backend->ReadTranslationFilter(*id, &model.filter); !s.ok())
    return kernels::ToAbsl(s);
  if (auto s = model.Validate(); !s.ok()) return s;

  // Pass 3, the self-check: PSR at every used box, and full-frame searches on a few frames.
  absl::StatusOr<std::unique_ptr<Detector>> detector =
      Detector::Create(std::make_shared<const DetectorModel>(model), backend);
  if (!detector.ok()) return detector.status();
  const int searches = std::min(options.self_check_searches, static_cast<int>(frames.size()));
  std::vector<size_t> search_at;
  for (int k = 0; k < searches; ++k) {
    search_at.push_back(static_cast<size_t>((k + 0.5) * frames.size() / searches));
  }
  DetectorSearchOptions self_search = options.search;
  self_search.min_psr = -std::numeric_limits<float>::infinity();
  double psr_sum = 0.0;
  double peak_sum = 0.0;
  float psr_min = std::numeric_limits<float>::infinity();
  double search_psr_sum = 0.0;
  float background = -std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < frames.size(); ++i) {
    const TrainingFrame& t = frames[i];
    absl::StatusOr<cv::Mat> image = ReadTrainingFrame(*t.source, t.index);
    if (!image.ok()) return image.status();
    const kernels::Frame frame = kernels::FrameOf(*image, kernels::NewFrameId());
    const kernels::FrameDoneOnExit frame_done(backend.get(), frame.id);
    const DetectorWindow at{Center(t.box), t.box.size()};
    std::vector<Detection> det;
    if (auto s = (*detector)->Detect(frame, {&at, 1}, &det); !s.ok()) return s;
    psr_sum += det[0].psr;
    peak_sum += det[0].peak;
    psr_min = std::min(psr_min, det[0].psr);
    if (std::find(search_at.begin(), search_at.end(), i) == search_at.end()) continue;
    absl::StatusOr<std::vector<Detection>> found = (*detector)->Search(frame, self_search);
    if (!found.ok()) return found.status();
    ++stats.search_frames;
    if (found->empty()) continue;
    search_psr_sum += found->front().psr;
    if (IoU(found->front().box, t.box) > kHitIoU) ++stats.search_hits;
    for (const Detection& d : *found) {
      if (IoU(d.box, t.box) < kBackgroundIoU) background = std::max(background, d.psr);
    }
  }
  stats.mean_psr = static_cast<float>(psr_sum / frames.size());
  stats.mean_peak = static_cast<float>(peak_sum / frames.size());
  stats.min_psr = psr_min;
  if (stats.search_frames > 0) {
    stats.search_mean_psr = static_cast<float>(search_psr_sum / stats.search_frames);
    stats.search_background_psr = std::isfinite(background) ? background : 0.f;
  }
  return model;
}

// ------------------------------------------------------------------------- file

absl::StatusOr<std::string> SerializeDetectorModel(const DetectorModel& model) {
  if (auto s = model.Validate(); !s.ok()) return s;
  v1::DetectorModel p;
  p.set_format(kDetectorFormat);
  p.set_version(kDetectorModelVersion);
  p.set_cells_width(model.cells.width);
  p.set_cells_height(model.cells.height);
  p.set_padding(model.padding);
  p.set_target_cells_width(model.target_cells.width);
  p.set_target_cells_height(model.target_cells.height);
  p.mutable_features()->set_name(kDetectorFeatures);
  p.mutable_features()->set_channels(kernels::kFeatureChannels);
  p.mutable_features()->set_cell_size(model.cell_size);
  p.set_label_sigma(model.label_sigma);
  p.set_lambda(model.lambda);
  p.set_psr_exclusion_cells(model.psr_exclusion_cells);
  p.set_mean_box_width(model.mean_box.width);
  p.set_mean_box_height(model.mean_box.height);
  p.set_mean_aspect(model.mean_aspect);
  const DetectorTrainingStats& s = model.stats;
  v1::DetectorTrainingStats* ps = p.mutable_stats();
  ps->set_sequences(s.sequences);
  ps->set_annotated_frames(s.annotated_frames);
  ps->set_frames_used(s.frames_used);
  ps->set_samples(s.samples);
  ps->set_skipped_samples(s.skipped_samples);
  ps->set_every(s.every);
  for (float f : s.scales) ps->add_scales(f);
  ps->set_mean_psr(s.mean_psr);
  ps->set_min_psr(s.min_psr);
  ps->set_mean_peak(s.mean_peak);
  ps->set_search_frames(s.search_frames);
  ps->set_search_hits(s.search_hits);
  ps->set_search_mean_psr(s.search_mean_psr);
  ps->set_search_background_psr(s.search_background_psr);
  const int n = model.cells.area();
  p.mutable_numerator()->Reserve(2 * n * kernels::kFeatureChannels);
  for (const kernels::ComplexPlane& a : model.filter.numerators) {
    const float* v = reinterpret_cast<const float*>(a.data());
    p.mutable_numerator()->Add(v, v + 2 * n);
  }
  const float* b = model.filter.denominator.data();
  p.mutable_denominator()->Add(b, b + n);
  p.set_checksum(Checksum(p.numerator(), p.denominator()));
  std::string bytes;
  if (!p.SerializeToString(&bytes)) {
    return absl::InternalError("detector model: serialization failed");
  }
  return bytes;
}

absl::StatusOr<DetectorModel> ParseDetectorModel(const std::string& bytes,
                                                 const std::string& name) {
  auto bad = [&name](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": ", what));
  };
  v1::DetectorModel p;
  if (!p.ParseFromString(bytes)) {
    return bad(
        "not a detector model: it does not parse as wingman.v1.DetectorModel (truncated "
        "or corrupt?)");
  }
  if (p.format() != kDetectorFormat) {
    return bad(absl::StrCat("not a detector model: format '", p.format(), "', expected '",
                            kDetectorFormat, "'"));
  }
  if (p.version() != static_cast<std::uint32_t>(kDetectorModelVersion)) {
    return bad(absl::StrCat("detector model version ", p.version(), "; this build reads version ",
                            kDetectorModelVersion));
  }
  if (p.features().name() != kDetectorFeatures ||
      p.features().channels() != static_cast<std::uint32_t>(kernels::kFeatureChannels)) {
    return bad(absl::StrCat("the model was trained on features '", p.features().name(), "' (",
                            p.features().channels(), " channels); this build computes '",
                            kDetectorFeatures, "' (", kernels::kFeatureChannels, " channels)"));
  }
  if (p.checksum() == 0) return bad("the file is truncated (no checksum at its end)");
  if (p.checksum() != Checksum(p.numerator(), p.denominator())) {
    return bad("the file is corrupt (checksum mismatch)");
  }
  DetectorModel model;
  model.cells = {static_cast<int>(std::min<std::uint32_t>(p.cells_width(), 1 << 16)),
                 static_cast<int>(std::min<std::uint32_t>(p.cells_height(), 1 << 16))};
  const std::int64_t n = static_cast<std::int64_t>(model.cells.width) * model.cells.height;
  const std::int64_t want_num = 2 * n * kernels::kFeatureChannels;
  if (n <= 0 || p.numerator_size() != want_num || p.denominator_size() != n) {
    return bad(absl::StrCat("the filter has ", p.numerator_size(), " numerator and ",
                            p.denominator_size(), " denominator values; a ", model.cells.width, "x",
                            model.cells.height, " grid needs ", want_num, " and ", n));
  }
  model.cell_size = static_cast<int>(std::min<std::uint32_t>(p.features().cell_size(), 1 << 16));
  model.padding = p.padding();
  model.target_cells = {p.target_cells_width(), p.target_cells_height()};
  model.label_sigma = p.label_sigma();
  model.lambda = p.lambda();
  model.psr_exclusion_cells =
      static_cast<int>(std::min<std::uint32_t>(p.psr_exclusion_cells(), 1 << 16));
  model.mean_box = {p.mean_box_width(), p.mean_box_height()};
  model.mean_aspect = p.mean_aspect();
  for (int c = 0; c < kernels::kFeatureChannels; ++c) {
    model.filter.numerators.push_back(kernels::ComplexPlaneOf(
        cv::Mat(model.cells, CV_32FC2, const_cast<float*>(p.numerator().data() + 2 * n * c))));
  }
  model.filter.denominator =
      kernels::PlaneOf(cv::Mat(model.cells, CV_32FC1, const_cast<float*>(p.denominator().data())));
  const v1::DetectorTrainingStats& ps = p.stats();
  DetectorTrainingStats& s = model.stats;
  s.sequences = static_cast<int>(ps.sequences());
  s.annotated_frames = static_cast<int>(ps.annotated_frames());
  s.frames_used = static_cast<int>(ps.frames_used());
  s.samples = static_cast<int>(ps.samples());
  s.skipped_samples = static_cast<int>(ps.skipped_samples());
  s.every = static_cast<int>(ps.every());
  s.scales.assign(ps.scales().begin(), ps.scales().end());
  s.mean_psr = ps.mean_psr();
  s.min_psr = ps.min_psr();
  s.mean_peak = ps.mean_peak();
  s.search_frames = static_cast<int>(ps.search_frames());
  s.search_hits = static_cast<int>(ps.search_hits());
  s.search_mean_psr = ps.search_mean_psr();
  s.search_background_psr = ps.search_background_psr();
  if (auto st = model.Validate(); !st.ok()) return bad(std::string(st.message()));
  return model;
}

absl::Status WriteDetectorModel(const DetectorModel& model, const std::string& path) {
  absl::StatusOr<std::string> bytes = SerializeDetectorModel(model);
  if (!bytes.ok()) return bytes.status();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (out) out.write(bytes->data(), static_cast<std::streamsize>(bytes->size()));
  out.close();
  if (!out) {
    return absl::InternalError(
        absl::StrCat(path, ": cannot write the detector model: ", std::strerror(errno)));
  }
  return absl::OkStatus();
}

absl::StatusOr<DetectorModel> ReadDetectorModel(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return absl::NotFoundError(absl::StrCat(path, ": no such file"));
  if (!fs::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path, ": not a regular file"));
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot be read: ", std::strerror(errno)));
  }
  return ParseDetectorModel(bytes, path);
}

}  // namespace wingman
