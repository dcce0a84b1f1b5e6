// DSST tracker (SPEC section 2) with MPBTrack's long-term additions (SPEC section 4): geometry,
// Algorithm 1's control flow, the status recognizer, re-detection and block search, and the search
// with a trained detector H_d before the target is found (detector.h). The filters and the
// features live in the backend; the equations are implemented in kernels/cpu/spectral_cpu.cc
// (eqs. 4, 6, 7) and kernels/cpu/fhog_cpu.cc (fHOG).
#include "service/tracker/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "kernels/absl_interop.h"
#include "kernels/opencv_interop.h"
#include "service/tracker/detector.h"
#include "service/tracker/kalman.h"
#include "service/tracker/longterm.h"
#include "service/tracker/motion.h"

namespace wingman {
namespace {

using kernels::Backend;
using kernels::Frame;
using kernels::ModelId;

// Blocks per frame of a block search when TrackerOptions::max_blocks_per_frame is 0: what the
// backend prefers per call (Backend::preferred_windows_per_call: 25 on the CPU backend, a 5x5
// search within a 30 fps frame interval at 1280x720), else the whole search (every size's
// grid) as one batch, one submission.
constexpr int kWholeSearch = 1024;

absl::Status CheckFrame(const cv::Mat& frame) {
  if (frame.empty()) return absl::InvalidArgumentError("frame is empty");
  const int t = frame.type();
  if (t != CV_8UC1 && t != CV_8UC3 && t != CV_16UC1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frame type ", t, " unsupported: use 8-bit gray, 8-bit BGR or 16-bit gray"));
  }
  return absl::OkStatus();
}

class DsstTracker final : public Tracker {
 public:
  DsstTracker(const TrackerOptions& options, std::shared_ptr<Backend> backend)
      : options_(options), backend_(std::move(backend)), motion_(MotionOptionsOf(options)) {}

  ~DsstTracker() override { ReleaseModels(); }

  const TrackerOptions& options() const override { return options_; }
  std::string_view backend_name() const override { return backend_->name(); }

  absl::Status Init(const cv::Mat& frame, const cv::Rect2f& box) override {
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    if (!std::isfinite(box.x) || !std::isfinite(box.y) || !std::isfinite(box.width) ||
        !std::isfinite(box.height)) {
      return absl::InvalidArgumentError("init box has a non-finite coordinate");
    }
    if (box.width < 1.f || box.height < 1.f) {
      return absl::InvalidArgumentError(
          absl::StrCat("init box ", box.width, "x", box.height, " px: each side must be >= 1 px"));
    }
    const cv::Rect2f image(0.f, 0.f, static_cast<float>(frame.cols), static_cast<float>(frame.rows));
    if ((box & image).area() <= 0.f) {
      return absl::InvalidArgumentError(absl::StrCat("init box (", box.x, ",", box.y, " ",
                                                     box.width, "x", box.height,
                                                     ") does not overlap the ", frame.cols, "x",
                                                     frame.rows, " frame"));
    }
    ReleaseModels();
    initialized_ = false;
    color_ = frame.type() == CV_8UC3;

    center_ = {box.x + 0.5f * box.width, box.y + 0.5f * box.height};
    base_size_ = {box.width, box.height};
    scale_ = 1.f;

    // Translation geometry: the search window is the target plus padding x (w + h) / 2 on each
    // axis (isotropic, as Staple's: an elongated target still gets room to move sideways),
    // brought to a working resolution where sqrt(area) lies in [min_window_px, max_window_px].
    const float margin = options_.padding * 0.5f * (base_size_.width + base_size_.height);
    const cv::Size2f window(base_size_.width + margin, base_size_.height + margin);
    const float side = std::sqrt(window.area());
    const float working_side = std::clamp(side, options_.min_window_px, options_.max_window_px);
    const float resize = working_side / side;  // working px per frame px
    const int cs = options_.cell_size;
    cells_ = {kernels::NextFftFriendly(std::max(4, static_cast<int>(std::lround(window.width * resize / cs)))),
              kernels::NextFftFriendly(std::max(4, static_cast<int>(std::lround(window.height * resize / cs))))};
    // Frame px covered by the window at scale 1 (the grid rounding changes padding a little).
    window_base_ = {cells_.width * cs / resize, cells_.height * cs / resize};

    kernels::TranslationSpec& tspec = tspec_;
    tspec.cells = cells_;
    tspec.cell_size = cs;
    tspec.label_sigma = options_.output_sigma_factor * std::sqrt(base_size_.area()) * resize / cs;
    tspec.lambda = options_.lambda;
    tspec.psr_exclusion = options_.psr_exclusion_cells;
    tspec.histogram_weight = options_.histogram_weight;
    tspec.histogram_learning_rate = options_.histogram_learning_rate;
    tspec.histogram_bins = options_.histogram_bins;
    tspec.target_cells = base_size_ * (resize / cs);
    auto tmodel = backend_->CreateTranslationModel(tspec);
    if (!tmodel.ok()) return kernels::ToAbsl(tmodel.status());
    translation_model_ = *tmodel;

    if (options_.num_scales > 1) {
      kernels::ScaleSpec& sspec = sspec_;
      sspec.num_scales = options_.num_scales;
      sspec.scale_step = options_.scale_step;
      sspec.cell_size = cs;
      // DSST resamples every scale sample to a fixed model size of at most scale_model_max_area
      // px; we also upsample small targets to it so that they span a few cells.
      const float f = std::sqrt(options_.scale_model_max_area / base_size_.area());
      auto cells_of = [&](float px) { return std::max(1, static_cast<int>(std::lround(px * f / cs))); };
      sspec.patch_px = {cells_of(base_size_.width) * cs, cells_of(base_size_.height) * cs};
      sspec.label_sigma = options_.scale_sigma_factor * std::sqrt(static_cast<float>(options_.num_scales));
      sspec.lambda = options_.scale_lambda;
      sspec.psr_exclusion = 3;
      auto smodel = backend_->CreateScaleModel(sspec);
      if (!smodel.ok()) return kernels::ToAbsl(smodel.status());
      scale_model_ = *smodel;
    }

    const Frame f = kernels::FrameOf(frame, kernels::NewFrameId());
    const kernels::FrameDoneOnExit frame_done(backend_.get(), f.id);
    std::vector<kernels::TranslationUpdateRequest> treqs{
        {translation_model_, TranslationWindow(), 1.f}};
    if (options_.long_term) {
      // H_rd starts from the first frame, then learns only on frames with PSR > T_d.
      auto rd = backend_->CreateTranslationModel(tspec);
      if (!rd.ok()) return kernels::ToAbsl(rd.status());
      redetector_model_ = *rd;
      treqs.push_back({redetector_model_, TranslationWindow(), 1.f});
      // The initial template of the memory: a filter of the first frame's sample, kept as is.
      auto init_template = backend_->CreateTranslationModel(tspec);
      if (!init_template.ok()) return kernels::ToAbsl(init_template.status());
      templates_.push_back({*init_template, 1.f});
      treqs.push_back({*init_template, TranslationWindow(), 1.f});
    }
    if (auto s = backend_->UpdateTranslation(f, treqs); !s.ok()) return kernels::ToAbsl(s);
    if (scale_model_ >= 0) {
      const kernels::ScaleUpdateRequest sreq{scale_model_, center_, base_size_, 1.f};
      if (auto s = backend_->UpdateScale(f, {&sreq, 1}); !s.ok()) return kernels::ToAbsl(s);
    }
    last_box_ = box;
    apce_mean_ = 0.0;
    psr_mean_ = 0.0;
    peak_mean_ = 0.0;
    peak_count_ = 0;
    num_updates_ = 0;
    kalman_ = BoxKalmanFilter(
        KalmanOptions{options_.kalman_process_noise, options_.kalman_measurement_noise, 1.0});
    kalman_.Init(box);
    motion_.Reset();  // a frame of the previous target's loss is not this one's
    moving_tracks_.Reset();
    lost_ = false;
    out_of_view_ = false;
    frames_lost_ = 0;
    size_sigma_ = 0.f;
    pending_blocks_.clear();
    sizes_.assign(1, std::sqrt(box.area()));
    trajectory_.assign(1, center_);
    prev_apce_ratio_ = 1.f;
    confident_box_ = box;
    confident_velocity_ = {0.f, 0.f};
    frames_since_confident_ = 0;
    weak_streak_ = 0;
    frames_since_templates_ = 0;
    probation_ = 0;
    redetector_eligible_ = 0;
    frames_since_template_ = 0;
    searching_ = false;
    search_frames_ = 0;
    search_candidates_.clear();
    initialized_ = true;
    return absl::OkStatus();
  }

  absl::Status SetDetector(std::shared_ptr<const DetectorModel> model) override {
    search_candidates_.clear();
    if (model == nullptr) {
      detector_.reset();
      searching_ = false;
      return absl::OkStatus();
    }
    absl::StatusOr<std::unique_ptr<Detector>> detector =
        Detector::Create(std::move(model), backend_);
    if (!detector.ok()) return detector.status();
    detector_ = *std::move(detector);
    if (!initialized_) {
      searching_ = true;
      search_frames_ = 0;
    }
    return absl::OkStatus();
  }

  absl::Status StartSearching() override {
    if (detector_ == nullptr) {
      return absl::FailedPreconditionError("StartSearching needs a detector (SetDetector)");
    }
    ReleaseModels();
    initialized_ = false;
    searching_ = true;
    search_frames_ = 0;
    search_candidates_.clear();
    return absl::OkStatus();
  }

  bool searching() const override { return searching_; }

  absl::StatusOr<TrackResult> Update(const cv::Mat& frame) override {
    if (!initialized_ && !searching_) {
      return absl::FailedPreconditionError(
          "Update before a successful Init (or SetDetector, which searches for the target)");
    }
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    if (searching_) {
      const auto t0 = std::chrono::steady_clock::now();
      TrackResult result;
      if (auto s = SearchStep(frame, &result); !s.ok()) return s;
      result.center = {result.box.x + 0.5f * result.box.width,
                       result.box.y + 0.5f * result.box.height};
      result.scale = scale_;
      result.time_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      return result;
    }
    if ((frame.type() == CV_8UC3) != color_) {
      // The histograms (and the features' meaning) were learned on the other kind of image.
      return absl::InvalidArgumentError(absl::StrCat(
          "frame is ", color_ ? "gray" : "BGR colour", " but the tracker was initialized on a ",
          color_ ? "BGR colour" : "gray", " frame; call Reinit to switch cameras"));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const Frame f = kernels::FrameOf(frame, kernels::NewFrameId());
    const kernels::FrameDoneOnExit frame_done(backend_.get(), f.id);
    TrackResult result;
    if (options_.long_term) kalman_.Predict();
    absl::Status step = lost_ ? LostStep(f, &result) : TrackStep(f, &result);
    if (!step.ok()) return step;
    if (options_.long_term && options_.motion_redetect) {
      // The moving-object cue compares consecutive frames of a loss: the frame a loss starts on
      // is the first one kept.
      if (!lost_ && probation_ == 0) {
        motion_.Reset();
        moving_tracks_.Reset();
      } else if (lost_ && !motion_.has_previous()) {
        motion_.Remember(frame);
      }
    }
    result.center = {result.box.x + 0.5f * result.box.width, result.box.y + 0.5f * result.box.height};
    result.scale = scale_;
    result.size_sigma = size_sigma_;
    result.frames_lost = lost_ ? frames_lost_ : 0;
    result.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }

 private:
  struct Template {
    ModelId model = -1;
    float ts = 0.f;  // tracking score of the frame it was taken on (the initial one: 1)
  };

  kernels::Window TranslationWindow() const { return {center_, window_base_ * scale_}; }
  kernels::Window WindowAt(cv::Point2f c) const { return {c, window_base_ * scale_}; }
  cv::Size2f TargetSize() const { return base_size_ * scale_; }
  cv::Rect2f BoxAt(cv::Point2f c) const {
    const cv::Size2f size = TargetSize();
    return {c.x - 0.5f * size.width, c.y - 0.5f * size.height, size.width, size.height};
  }
  // Frame px per response cell of a window of the current size.
  cv::Point2f PxPerCell() const {
    const cv::Size2f w = window_base_ * scale_;
    return {w.width / cells_.width, w.height / cells_.height};
  }

  // One frame without a target, searching with H_d: first the second look at the previous
  // full-frame search's candidates (windows centred on them at three sizes), whose best one that
  // passes detector_psr and detector_peak_ratio initializes the tracker; otherwise, on every
  // detector_interval-th frame, a full-frame search for new candidates.
  absl::Status SearchStep(const cv::Mat& image, TrackResult* result) {
    const Frame f = kernels::FrameOf(image, kernels::NewFrameId());
    const kernels::FrameDoneOnExit frame_done(backend_.get(), f.id);
    result->status = TrackStatus::kSearching;
    if (!search_candidates_.empty()) {
      const float half_step = std::sqrt(options_.detector_scale_step);
      std::vector<DetectorWindow> windows;
      for (const Detection& c : search_candidates_) {
        const cv::Point2f center(c.box.x + 0.5f * c.box.width, c.box.y + 0.5f * c.box.height);
        for (float k : {1.f / half_step, 1.f, half_step}) {
          windows.push_back({center, c.box.size() * k});
        }
      }
      search_candidates_.clear();
      std::vector<Detection> looks;
      if (auto s = detector_->Detect(f, windows, &looks); !s.ok()) return s;
      result->blocks_searched += static_cast<int>(windows.size());
      const float min_peak = options_.detector_peak_ratio * detector_->model().stats.mean_peak;
      int best = -1;
      for (size_t i = 0; i < looks.size(); ++i) {
        if (looks[i].psr > options_.detector_psr && looks[i].peak >= min_peak &&
            (best < 0 || looks[i].psr > looks[best].psr)) {
          best = static_cast<int>(i);
        }
      }
      if (best >= 0) {
        const Detection d = looks[best];
        if (auto s = Init(image, d.box); !s.ok()) return s;
        result->status = TrackStatus::kTracking;
        result->detected = true;
        result->model_updated = true;
        result->box = d.box;
        result->psr = d.psr;
        result->apce = d.apce;
        return absl::OkStatus();
      }
    }
    if (search_frames_++ % options_.detector_interval == 0) {
      DetectorSearchOptions search;
      search.num_scales = options_.detector_num_scales;
      search.scale_step = options_.detector_scale_step;
      search.stride = options_.detector_stride;
      search.min_psr = -std::numeric_limits<float>::infinity();  // the second look decides
      search.max_detections = options_.detector_candidates;
      int windows = 0;
      absl::StatusOr<std::vector<Detection>> found = detector_->Search(f, search, &windows);
      if (!found.ok()) return found.status();
      result->blocks_searched += windows;
      search_candidates_ = *std::move(found);
      if (!search_candidates_.empty()) {
        result->psr = search_candidates_.front().psr;
        result->apce = search_candidates_.front().apce;
      }
    }
    return absl::OkStatus();
  }

  // One frame while the target is held: Algorithm 1 with the status recognizer.
  absl::Status TrackStep(const Frame& f, TrackResult* result) {
    cv::Point2f search_center = center_;
    if (options_.long_term && options_.motion_search_factor > 0.f) {
      search_center += options_.motion_search_factor * kalman_.velocity();
      const auto [lo, hi] = CenterBounds(f.image.size());
      search_center.x = std::clamp(search_center.x, lo.x, hi.x);
      search_center.y = std::clamp(search_center.y, lo.y, hi.y);
    }
    const kernels::Window search = WindowAt(search_center);
    std::vector<kernels::TranslationDetectRequest> reqs{{translation_model_, search, false}};
    // Dynamic templates: the previous frame's APCE decides how many memory templates join H_t.
    ++frames_since_templates_;
    if (options_.long_term && options_.template_max_used > 1 && !templates_.empty() &&
        frames_since_templates_ >= options_.template_stride) {
      const int count =
          longterm::TemplateCount(prev_apce_ratio_, options_.template_max_used,
                                  options_.template_sigmoid_center, options_.template_sigmoid_slope);
      if (count > 1) {
        std::vector<float> scores;
        for (const Template& t : templates_) scores.push_back(t.ts);
        for (int i : longterm::SelectTemplates(scores, count - 1)) {
          reqs.push_back({templates_[i].model, search, false});
        }
        frames_since_templates_ = 0;
      }
    }
    // Translation, and scale around the translation's answer (the center ClampCenter gives
    // below), in one call: on Vulkan, one submission for the frame.
    std::vector<kernels::TranslationDetectResult> det;
    kernels::ScaleDetectResult scale_det;
    if (scale_model_ >= 0) {
      const auto [lo, hi] = CenterBounds(f.image.size());
      const kernels::ScaleAtPeakRequest sreq{scale_model_, TargetSize(), lo, hi};
      if (auto s = backend_->DetectTranslationAndScale(f, reqs, sreq, &det, &scale_det); !s.ok()) {
        return kernels::ToAbsl(s);
      }
    } else if (auto s = backend_->DetectTranslation(f, reqs, &det); !s.ok()) {
      return kernels::ToAbsl(s);
    }
    size_t best = 0;
    for (size_t i = 1; i < det.size(); ++i) {
      if (det[i].psr > det[best].psr) best = i;
    }
    const kernels::TranslationDetectResult& d = det[best];
    result->templates_used = static_cast<int>(reqs.size()) - 1;
    result->psr = d.psr;
    result->apce = d.apce;
    const float apce_ratio = apce_mean_ > 0.0 ? d.apce / static_cast<float>(apce_mean_) : 1.f;
    prev_apce_ratio_ = apce_ratio;

    const bool lost = d.psr <= options_.psr_lost ||
                      d.psr < options_.psr_lost_ratio * static_cast<float>(psr_mean_);
    if (lost) {
      // Algorithm 1: PSR <= T_m is a tracking failure. Short-term: keep the state and search at
      // the last position; long-term: the loss machinery takes over from the next frame.
      if (!options_.long_term) {
        result->status = TrackStatus::kLost;
        result->box = last_box_;
        return absl::OkStatus();
      }
      // A re-found target lost on its probation: the re-detection was false.
      if (!ResumeLossAfterFalseRedetection(f.image.size(), result)) EnterLoss(f.image.size(), result);
      return absl::OkStatus();
    }

    const cv::Point2f displacement = d.shift_px;
    const cv::Point2f old_center = center_;
    const float old_scale = scale_;
    const cv::Size2f old_size = TargetSize();
    center_ = search_center + displacement;
    ClampCenter(f.image.size());

    // Scale: the 1-D filter around the new center (detected with the translation, at the
    // best result's peak clamped as here); its output is applied only when its own PSR clears
    // T_o, and it learns only when it clears T_s.
    float scale_psr = 0.f;
    if (scale_model_ >= 0) {
      scale_psr = scale_det.psr;
      if (scale_psr > options_.scale_apply_psr) {
        scale_ =
            std::clamp(scale_ * scale_det.scale_factor, options_.min_scale, options_.max_scale);
      }
    }
    result->scale_psr = scale_psr;

    // Status recognizer (MPBTrack): TS and SCR beside PSR and APCE.
    const cv::Size2f size = TargetSize();
    result->ts = longterm::TrackingScore(d.peak, peak_count_ > 0 ? static_cast<float>(peak_mean_) : d.peak,
                                         size, old_size, displacement, search.size,
                                         options_.ts_penalty_k, options_.ts_window_weight);
    result->scr = longterm::SizeChangeRatio(sizes_, std::sqrt(size.area()));
    const bool confident =
        d.psr > options_.psr_update &&
        d.apce >= options_.apce_update_ratio * static_cast<float>(apce_mean_);
    const bool weak = !confident && d.psr < options_.weak_psr;
    weak_streak_ = weak ? weak_streak_ + 1 : 0;
    const bool joint_drift =
        apce_ratio < options_.apce_drift_ratio && result->ts < options_.ts_quality &&
        (!options_.drift_needs_scr || longterm::ScrOutsideBand(result->scr, options_.scr_band));
    const bool weak_too_long =
        options_.uncertain_lost_frames > 0 && weak_streak_ > options_.uncertain_lost_frames;
    // A re-found target on probation fails it with a weak peak: PSR below weak_psr x the share
    // of its box inside the frame (a target coming back over the frame's edge responds with the
    // part of it in view: a leader re-found half in view reached PSR 7.65 on its probation
    // frame). One found by its motion fails when it stops being seen moving where the box is
    // (its new filter is still learning its look) unless the look the target had before the
    // loss confirms the box (OldLookConfirms).
    bool failed_probation =
        probation_ > 0 &&
        (acquired_from_.has_value()
             ? !AcquiredTrackMovesOn(kernels::MatOf(f.image))
             : d.psr < options_.weak_psr * InViewShare(BoxAt(center_), f.image.size()));
    if (failed_probation && acquired_from_.has_value()) {
      absl::StatusOr<bool> confirmed = OldLookConfirms(f);
      if (!confirmed.ok()) return confirmed.status();
      failed_probation = !*confirmed;
    }
    if (options_.long_term && (joint_drift || weak_too_long || failed_probation)) {
      // Drift: this frame's box is not the target's; undo the step and handle it as a loss.
      center_ = old_center;
      scale_ = old_scale;
      weak_streak_ = 0;
      // A re-found target that failed its probation was a false re-detection.
      if (!(failed_probation && ResumeLossAfterFalseRedetection(f.image.size(), result))) {
        probation_ = 0;
        EnterLoss(f.image.size(), result);
      }
      result->drift = true;
      return absl::OkStatus();
    }
    if (probation_ > 0 && !acquired_from_.has_value()) {
      // A re-found target on probation: followed, not yet reported nor learned from; its scale is
      // kept (the scale filter's output is not applied). (One found by its motion, whose look is
      // new, learns and scales as it goes; only its report waits, below.)
      --probation_;
      scale_ = old_scale;
      result->scale_psr = 0.f;
      last_box_ = BoxAt(center_);
      kalman_.Correct(last_box_);
      result->status = TrackStatus::kRedetecting;
      result->predicted = true;
      result->box = last_box_;
      return absl::OkStatus();
    }

    result->status = confident ? TrackStatus::kTracking : TrackStatus::kUncertain;
    result->redetector_candidate = d.psr > options_.psr_redetector;
    if (confident) {
      // Eq. 6 with rate eta, on a sample taken at the new position and scale; the re-detector
      // (much more conservative) learns from the same sample on some of the frames with PSR > T_d.
      std::vector<kernels::TranslationUpdateRequest> ureqs{
          {translation_model_, TranslationWindow(), options_.learning_rate}};
      // (Not on a motion acquisition's probation: neither H_rd nor the memory learns a look
      // that may not be the target's.)
      const bool on_probation = probation_ > 0;
      if (options_.long_term && result->redetector_candidate && !on_probation &&
          ++redetector_eligible_ % options_.redetector_update_interval == 0) {
        ureqs.push_back({redetector_model_, TranslationWindow(), options_.redetector_learning_rate});
        result->redetector_updated = true;
      }
      // Template memory: a high-quality frame's sample becomes a template of its own (a filter
      // trained on that one sample, rate 1), at most every template_interval frames.
      ModelId new_template = -1;
      if (options_.long_term && result->ts > options_.ts_quality && !on_probation &&
          ++frames_since_template_ >= options_.template_interval) {
        auto slot = TemplateSlot();
        if (!slot.ok()) return slot.status();
        frames_since_template_ = 0;
        new_template = *slot;
        if (new_template >= 0) ureqs.push_back({new_template, TranslationWindow(), 1.f});
      }
      if (auto s = backend_->UpdateTranslation(f, ureqs); !s.ok()) return kernels::ToAbsl(s);
      if (new_template >= 0) {
        templates_.push_back({new_template, result->ts});
        result->template_stored = true;
      }
      result->model_updated = true;
      ++num_updates_;
      const int mean_frames = options_.apce_mean_frames > 0
                                  ? std::min(num_updates_, options_.apce_mean_frames)
                                  : num_updates_;
      apce_mean_ += (d.apce - apce_mean_) / mean_frames;
      psr_mean_ += (d.psr - psr_mean_) / mean_frames;
      ++peak_count_;
      peak_mean_ += (d.peak - peak_mean_) / peak_count_;
      if (scale_model_ >= 0 && scale_psr > options_.scale_update_psr) {
        const kernels::ScaleUpdateRequest su{scale_model_, center_, TargetSize(),
                                             options_.scale_learning_rate};
        if (auto s = backend_->UpdateScale(f, {&su, 1}); !s.ok()) return kernels::ToAbsl(s);
      }
      sizes_.push_back(std::sqrt(size.area()));
      if (static_cast<int>(sizes_.size()) > options_.scr_history) sizes_.erase(sizes_.begin());
    } else if (options_.gated_learning_factor > 0.f && d.psr > options_.psr_update &&
               d.psr > options_.gated_learning_psr) {
      // Only the APCE gate failed: the appearance may be changing (a turn, the light) or an
      // occluder may be arriving. Learn, but slowly, the filter and its histograms alike: a
      // slow change is followed, an occluder is barely learned before the loss is declared.
      const float k = options_.gated_learning_factor;
      const kernels::TranslationUpdateRequest u{translation_model_, TranslationWindow(),
                                                options_.learning_rate * k, k};
      if (auto s = backend_->UpdateTranslation(f, {&u, 1}); !s.ok()) return kernels::ToAbsl(s);
      if (scale_model_ >= 0 && scale_psr > options_.scale_update_psr) {
        const kernels::ScaleUpdateRequest su{scale_model_, center_, TargetSize(),
                                             options_.scale_learning_rate * k};
        if (auto s = backend_->UpdateScale(f, {&su, 1}); !s.ok()) return kernels::ToAbsl(s);
      }
      result->model_updated = true;
    }
    last_box_ = BoxAt(center_);
    result->box = last_box_;
    if (options_.long_term) {
      kalman_.Correct(last_box_);
      if (d.psr >= options_.weak_psr) {
        confident_box_ = last_box_;
        confident_velocity_ = kalman_.velocity();
        frames_since_confident_ = 0;
      } else {
        ++frames_since_confident_;
      }
      trajectory_.push_back(center_);
      if (static_cast<int>(trajectory_.size()) > options_.trajectory_history) {
        trajectory_.erase(trajectory_.begin());
      }
    }
    if (probation_ > 0) {
      // The probation of a motion acquisition: not reported until it is over.
      if (--probation_ == 0) AcquisitionFinal();
      result->status = TrackStatus::kRedetecting;
      result->predicted = true;
      result->motion_probation = true;
    }
    return absl::OkStatus();
  }

  // What a loss was when a re-detection ended it; restored when the re-found target fails its
  // probation.
  struct LossState {
    BoxKalmanFilter kalman;
    bool out_of_view = false;
    int frames_lost = 0;
    int block_searches = 0;
    float scale = 1.f;
    std::vector<cv::Point2f> trajectory;
    cv::Rect2f confident_box;
    cv::Point2f confident_velocity;
    int frames_since_confident = 0;
  };

  LossState CurrentLoss(float scale) const {
    return {kalman_,        out_of_view_,  frames_lost_,          block_searches_,
            scale,          trajectory_,   confident_box_,        confident_velocity_,
            frames_since_confident_};
  }

  // On probation after a re-detection: back to the loss the re-detection ended (its prediction,
  // search schedule and grown area, not a new loss at the false box; the result: lost or absent,
  // the predicted box) and true; otherwise false, nothing changed.
  bool ResumeLossAfterFalseRedetection(const cv::Size& frame, TrackResult* result) {
    if (probation_ <= 0 || !loss_before_redetect_.has_value()) return false;
    const int frames_since = probation_length_ - probation_ + 1;
    probation_ = 0;
    if (acquired_from_.has_value()) {
      // The filters learned at the moving object go; the target's look before it comes back.
      for (ModelId m : {translation_model_, scale_model_}) {
        if (m >= 0) (void)backend_->ReleaseModel(m);
      }
      const AcquiredFrom& a = *acquired_from_;
      translation_model_ = a.translation;
      scale_model_ = a.scale;
      apce_mean_ = a.apce_mean;
      psr_mean_ = a.psr_mean;
      peak_mean_ = a.peak_mean;
      peak_count_ = a.peak_count;
      num_updates_ = a.num_updates;
      sizes_ = a.sizes;
      acquired_from_.reset();
      failed_tracks_.push_back(acquired_track_);  // the moving object was not the target
      acquired_track_ = -1;
    }
    const LossState& l = *loss_before_redetect_;
    kalman_ = l.kalman;
    out_of_view_ = l.out_of_view;
    frames_lost_ = l.frames_lost + frames_since;
    block_searches_ = l.block_searches;
    scale_ = l.scale;
    trajectory_ = l.trajectory;
    confident_box_ = l.confident_box;
    confident_velocity_ = l.confident_velocity;
    frames_since_confident_ = l.frames_since_confident;
    loss_before_redetect_.reset();
    lost_ = true;
    pending_blocks_.clear();
    for (int i = 0; i < frames_since; ++i) kalman_.Predict();
    result->status = out_of_view_ ? TrackStatus::kAbsent : TrackStatus::kLost;
    result->predicted = true;
    result->box = BoxAt(ClampedToFrame(PredictedCenter(), frame));
    result->scale_psr = 0.f;
    return true;
  }

  // Switches to the loss handling on the current frame (its result: lost, predicted box).
  void EnterLoss(const cv::Size& frame, TrackResult* result) {
    loss_before_redetect_.reset();
    ReleaseAcquiredFrom();
    lost_ = true;
    frames_lost_ = 1;
    block_searches_ = 0;
    pending_blocks_.clear();
    // The target left the view when its last box touched the border (or its prediction leaves
    // the frame later, LostStep).
    const cv::Rect2f image(0.f, 0.f, static_cast<float>(frame.width), static_cast<float>(frame.height));
    const cv::Rect2f inner(2.f, 2.f, image.width - 4.f, image.height - 4.f);
    out_of_view_ = (last_box_ & inner).area() < 0.999f * last_box_.area();
    if (out_of_view_) {
      kalman_.Init(BoxAt(ClampedToFrame(center_, frame)));
    } else {
      // The weak frames before the loss may have followed the occluder or the background: the
      // prediction restarts from the last box measured with PSR >= weak_psr, carried on by the
      // velocity it had then.
      const int k = std::min(frames_since_confident_ + 1, options_.block_search_after);
      cv::Rect2f start = confident_box_;
      start.x += confident_velocity_.x * static_cast<float>(k);
      start.y += confident_velocity_.y * static_cast<float>(k);
      kalman_.Init(start);
      kalman_.SetVelocity(confident_velocity_);
    }
    result->status = out_of_view_ ? TrackStatus::kAbsent : TrackStatus::kLost;
    result->predicted = true;
    result->box = BoxAt(ClampedToFrame(PredictedCenter(), frame));
    result->scale_psr = 0.f;
  }

  // One frame while the target is lost: local search at the prediction with H_t, H_rd and the
  // initial template, the blocks of a block search when one is due, and H_t's confirmation of the
  // best candidate.
  absl::Status LostStep(const Frame& f, TrackResult* result) {
    ++frames_lost_;
    const cv::Size frame = f.image.size();
    if (!out_of_view_) {
      kalman_.DampVelocity(options_.loss_velocity_decay);
      const cv::Rect2f image(0.f, 0.f, static_cast<float>(frame.width), static_cast<float>(frame.height));
      const cv::Rect2f predicted = kalman_.box();
      if ((predicted & image).area() < 0.5f * predicted.area()) {
        // The prediction left the view: stop it at the border (MPBTrack uses no motion model
        // out of view).
        out_of_view_ = true;
        kalman_.Init(BoxAt(ClampedToFrame(PredictedCenter(), frame)));
      }
    }
    const cv::Point2f local = WindowInsideFrame(PredictedCenter(), frame);
    const kernels::Window window = WindowAt(local);
    // H_t and the initial template at the current size; H_rd at every re-detection size.
    const std::vector<float> factors =
        longterm::ScaleFactors(options_.redetect_num_scales, options_.redetect_scale_step);
    std::vector<kernels::TranslationDetectRequest> reqs{{translation_model_, window, false}};
    for (float k : factors) {
      reqs.push_back({redetector_model_, {longterm::InsideFrame(local, window.size * k, frame), window.size * k},
                      false});
    }
    if (!templates_.empty()) reqs.push_back({templates_[0].model, window, false});
    const size_t local_requests = reqs.size();

    // Block search: due block_search_after frames into the loss, then every interval, growing
    // (longterm::BlockSearch).
    const int since = frames_lost_ - options_.block_search_after;
    longterm::BlockSearchSpec spec;
    spec.center = local;
    spec.area = window.size * options_.block_area_factor;
    spec.grid = options_.block_grid;
    if (out_of_view_) {
      if (!trajectory_.empty()) {
        spec.center = {0.f, 0.f};
        for (const cv::Point2f& c : trajectory_) spec.center += c;
        spec.center *= 1.f / static_cast<float>(trajectory_.size());
      }
      spec.area = window.size * options_.oov_area_factor;
      spec.grid = options_.oov_block_grid;
    }
    spec.growth = options_.block_search_growth;
    spec.max_grid = options_.block_search_max_grid;
    spec.window = window.size;
    spec.cells = cells_;
    spec.factors = factors;
    if (since >= 0 && since % options_.block_search_interval == 0) {
      pending_blocks_ = longterm::BlockSearch(spec, block_searches_++, frame);
    }
    const bool with_detector = detector_ != nullptr && options_.detector_redetect;
    const int preferred = backend_->preferred_windows_per_call();
    const int max_blocks = options_.max_blocks_per_frame > 0 ? options_.max_blocks_per_frame
                           : preferred > 0                   ? preferred
                                                             : kWholeSearch;
    std::vector<longterm::Block> blocks;
    while (!pending_blocks_.empty() && static_cast<int>(blocks.size()) < max_blocks) {
      blocks.push_back(pending_blocks_.front());
      pending_blocks_.erase(pending_blocks_.begin());
    }
    for (const longterm::Block& b : blocks) reqs.push_back({redetector_model_, {b.center, b.window}, false});
    // H_d in the same batch: a window of its own geometry for the block's target size (the
    // current one x the block's re-detection size) at every block's center.
    const size_t detector_requests = reqs.size();
    std::vector<DetectorWindow> detector_windows;
    if (with_detector) {
      for (const longterm::Block& b : blocks) {
        detector_windows.push_back({b.center, TargetSize() * (b.window.width / window.size.width)});
        reqs.push_back(detector_->Request(detector_windows.back()));
      }
    }
    result->blocks_searched = static_cast<int>(blocks.size());

    std::vector<kernels::TranslationDetectResult> det;
    if (auto s = backend_->DetectTranslation(f, reqs, &det); !s.ok()) return kernels::ToAbsl(s);
    result->psr = det[0].psr;
    result->apce = det[0].apce;

    // Candidates over the local windows and the blocks, ranked by PSR and nearness to the
    // local search center; the best few are confirmed by H_t in one batch.
    struct Candidate {
      cv::Point2f center;
      float scale = 1.f;  // the size it was found at, relative to the current one
      float score = 0.f;
      bool moving = false;  // a moving blob's center, tried at this size
      bool interior = false;  // out of view, found deep inside (oov_interior_confirm_factor)
    };
    std::vector<Candidate> candidates;
    const float diag = std::hypot(window.size.width, window.size.height);
    // Out of view, the target comes back over the frame's edge: the frame less a window's
    // width and height on every side is where a returning target is not found first.
    const cv::Rect2f inner(window.size.width, window.size.height,
                           static_cast<float>(frame.width) - 2.f * window.size.width,
                           static_cast<float>(frame.height) - 2.f * window.size.height);
    for (size_t i = 0; i < det.size(); ++i) {
      if (det[i].psr <= options_.redetect_candidate_psr) continue;
      cv::Point2f c;
      float k = 1.f;
      if (i >= detector_requests) {
        // H_d's peaks must pass its own acceptance (its PSR scale is not H_rd's).
        if (det[i].psr <= options_.detector_psr ||
            det[i].peak < options_.detector_peak_ratio * detector_->model().stats.mean_peak) {
          continue;
        }
        const Detection d = detector_->ToDetection(detector_windows[i - detector_requests], det[i]);
        c = {d.box.x + 0.5f * d.box.width, d.box.y + 0.5f * d.box.height};
        k = std::sqrt(d.box.area() / std::max(1e-6f, TargetSize().area()));
      } else {
        const longterm::Block b = i < local_requests
                                      ? longterm::Block{reqs[i].window.center, reqs[i].window.size, 0, 0}
                                      : blocks[i - local_requests];
        c = longterm::BlockPeakToFrame(b, cells_, det[i].shift_cells);
        k = b.window.width / window.size.width;
      }
      const float d = static_cast<float>(cv::norm(c - local)) / (options_.redetect_distance_sigma * diag);
      candidates.push_back(
          {c, k, det[i].psr * std::exp(-0.5f * d * d), false, out_of_view_ && inner.contains(c)});
    }
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    if (static_cast<int>(candidates.size()) > options_.redetect_confirm_candidates) {
      candidates.resize(options_.redetect_confirm_candidates);
    }
    const size_t filter_candidates = candidates.size();
    std::optional<motion::MovingTrack> acquire;
    std::optional<float> acquire_scale;
    if (options_.motion_redetect && motion_.has_previous()) {
      // Moving blobs, each at every re-detection size.
      const std::vector<motion::MovingBlob> moving = motion_.Step(kernels::MatOf(f.image));
      result->moving_blobs = static_cast<int>(moving.size());
      // Only where the block search looks (or would look, before the first one): a moving
      // look-alike elsewhere must not end the loss sooner than the search would reach it.
      const cv::Rect2f area = longterm::SearchArea(spec, std::max(0, block_searches_ - 1), frame);
      // Out of view, the target comes back over the frame's edge: only blobs within a window
      // of it (one inside was in view all along, a look-alike rather than the target).
      int used = 0;
      for (const motion::MovingBlob& b : moving) {
        if (!area.contains(b.center)) continue;
        if (out_of_view_ && inner.contains(b.center)) continue;
        if (++used > options_.motion_candidates) break;
        for (float k : factors) candidates.push_back({b.center, k, 0.f, true});
      }
      if (options_.motion_acquire) acquire = AcquirableTrack(moving, window.size, inner);
    }
    if (!candidates.empty()) {
      // Confirmation by H_t, correlated on windows centred on the candidates, at the blended size.
      const cv::Size2f predicted_size = kalman_.box().size();
      const float predicted_scale =
          std::sqrt(std::max(1e-6f, predicted_size.area()) / base_size_.area());
      const float previous_scale = scale_;
      scale_ = std::clamp((1.f - options_.redetect_size_blend) * scale_ +
                              options_.redetect_size_blend * predicted_scale,
                          options_.min_scale, options_.max_scale);
      // Each candidate at its own size (relative to the blended one), within the scale limits.
      const float blended_scale = scale_;
      auto candidate_scale = [&](const Candidate& c) {
        return std::clamp(blended_scale * c.scale, options_.min_scale, options_.max_scale);
      };
      std::vector<kernels::TranslationDetectRequest> creqs;
      for (const Candidate& c : candidates) {
        creqs.push_back({translation_model_, {c.center, window_base_ * candidate_scale(c)}, false});
      }
      std::vector<kernels::TranslationDetectResult> conf;
      if (auto s = backend_->DetectTranslation(f, creqs, &conf); !s.ok()) return kernels::ToAbsl(s);
      int accepted = -1;
      float best_margin = 0.f;
      for (const auto& c : conf) result->confirm_psr = std::max(result->confirm_psr, c.psr);
      for (size_t i = 0; i < conf.size(); ++i) {
        if (accepted >= 0 && static_cast<size_t>(accepted) < filter_candidates) break;
        // A candidate found at another size needs a stronger confirmation: smaller windows
        // especially match patches of background (less context).
        const float base =
            candidates[i].moving ? options_.motion_confirm_psr : options_.redetect_confirm_psr;
        const float need = base *
                           (1.f + options_.redetect_size_psr_penalty *
                                      std::abs(std::log(std::max(1e-3f, candidates[i].scale)))) *
                           (candidates[i].interior ? options_.oov_interior_confirm_factor : 1.f);
        if (conf[i].psr > need &&
            conf[i].apce >= options_.redetect_confirm_apce_ratio * static_cast<float>(apce_mean_)) {
          // The filters' candidates in their order; among the moving blobs' the clearest.
          if (i < filter_candidates) {
            accepted = static_cast<int>(i);
          } else if (accepted < 0 || conf[i].psr / need > best_margin) {
            accepted = static_cast<int>(i);
            best_margin = conf[i].psr / need;
          }
        }
      }
      if (accepted >= 0) {
        const kernels::TranslationDetectResult& c = conf[accepted];
        loss_before_redetect_ = CurrentLoss(previous_scale);
        scale_ = candidate_scale(candidates[accepted]);
        const cv::Point2f ppc = PxPerCell();
        center_ = candidates[accepted].center +
                  cv::Point2f(c.shift_cells.x * ppc.x, c.shift_cells.y * ppc.y);
        ResumeAt(frame, options_.redetect_probation, result);
        result->psr = c.psr;
        result->apce = c.apce;
        result->scr = longterm::SizeChangeRatio(sizes_, std::sqrt(TargetSize().area()));
        result->ts = longterm::TrackingScore(
            c.peak, peak_count_ > 0 ? static_cast<float>(peak_mean_) : c.peak, TargetSize(),
            TargetSize(), {0.f, 0.f}, window.size, options_.ts_penalty_k,
            options_.ts_window_weight);
        result->box = last_box_;
        return absl::OkStatus();
      }
      scale_ = previous_scale;
      if (acquire.has_value()) {
        // The size for a motion acquisition: the one at which H_t, at the moving blob nearest
        // the track, still responds best, when it responds at all (the look may have changed
        // less than the size).
        float best_psr = options_.motion_acquire_size_psr;
        for (size_t i = filter_candidates; i < conf.size(); ++i) {
          if (cv::norm(candidates[i].center - acquire->center) <= 0.5f * acquired_gate_ &&
              conf[i].psr > best_psr) {
            best_psr = conf[i].psr;
            acquire_scale = candidate_scale(candidates[i]);
          }
        }
      }
    }
    if (acquire.has_value()) return AcquireMovingTrack(f, *acquire, acquire_scale, result);
    result->status = !blocks.empty() ? TrackStatus::kRedetecting
                     : out_of_view_  ? TrackStatus::kAbsent
                                     : TrackStatus::kLost;
    result->predicted = true;
    result->box = BoxAt(local);
    return absl::OkStatus();
  }

  // Ends the loss at center_ (at the current scale): the state a re-detection resumes from, on
  // probation for `probation` frames (none: the box is reported at once, nothing learned on
  // this frame). The result's status and box; the caller fills its confidence values.
  void ResumeAt(const cv::Size& frame, int probation, TrackResult* result) {
    ClampCenter(frame);
    lost_ = false;
    out_of_view_ = false;
    frames_lost_ = 0;
    pending_blocks_.clear();
    last_box_ = BoxAt(center_);
    kalman_.Init(last_box_);
    confident_box_ = last_box_;
    confident_velocity_ = {0.f, 0.f};
    frames_since_confident_ = 0;
    trajectory_.push_back(center_);
    if (static_cast<int>(trajectory_.size()) > options_.trajectory_history) {
      trajectory_.erase(trajectory_.begin());
    }
    prev_apce_ratio_ = 1.f;
    probation_ = probation;
    probation_length_ = probation;
    result->status = probation_ > 0 ? TrackStatus::kRedetecting : TrackStatus::kUncertain;
    result->predicted = probation_ > 0;
    result->redetected = true;
  }

  // Follows this frame's moving blobs as tracks and returns the one that is to become the target
  // (TrackerOptions::motion_acquire), if any. `window`: the search window's size; `inner`: the
  // frame less a window's width and height at each edge.
  std::optional<motion::MovingTrack> AcquirableTrack(const std::vector<motion::MovingBlob>& moving,
                                                     const cv::Size2f& window,
                                                     const cv::Rect2f& inner) {
    const float gate = 0.5f * std::hypot(window.width, window.height);
    acquired_gate_ = gate;
    // Where the target was predicted when the loss began, carried along with the background.
    loss_origin_ = moving_tracks_.steps() == 0
                       ? PredictedCenter()
                       : motion::Transform(motion_.homography(), loss_origin_);
    if (moving_tracks_.steps() == 0) {
      loss_track_ids_.clear();
      failed_tracks_.clear();
    }
    moving_tracks_.Step(moving, motion_.homography(), gate);
    const int step = moving_tracks_.steps();
    std::optional<motion::MovingTrack> best;
    const float target_area = std::max(1e-6f, TargetSize().area());
    const float band = options_.motion_acquire_size_band;
    for (const motion::MovingTrack& t : moving_tracks_.tracks()) {
      if (t.first_step == step && step <= 2 && cv::norm(t.first_center - loss_origin_) <= gate) {
        loss_track_ids_.push_back(t.id);
      }
    }
    for (const motion::MovingTrack& t : moving_tracks_.tracks()) {  // seen ones, strongest first
      if (t.misses > 0) break;
      if (t.hits < options_.motion_acquire_frames) continue;
      if (std::find(failed_tracks_.begin(), failed_tracks_.end(), t.id) != failed_tracks_.end()) {
        continue;
      }
      const cv::Size2f own = OwnSize(t);
      const float r = std::sqrt(own.area() / target_area);
      if (r > band || r * band < 1.f) continue;
      // An aspect unlike the target's: the edge of a near occluder (a pillar's parallax), not it.
      const cv::Size2f size = TargetSize();
      const float aspect = (t.box.width / std::max(1e-6f, t.box.height)) /
                           (size.width / std::max(1e-6f, size.height));
      const float aspect_band = options_.motion_acquire_aspect_band;
      if (aspect > aspect_band || aspect * aspect_band < 1.f) continue;
      // Part of a longer moving structure (a pillar or a trunk in parallax, cut into pieces by
      // its bands or the horizon): not a compact object.
      if (InMovingStructure(t.box, moving, size, band)) continue;
      const bool from_loss =
          std::find(loss_track_ids_.begin(), loss_track_ids_.end(), t.id) != loss_track_ids_.end();
      const bool entered = out_of_view_ && t.first_step > 2 && !inner.contains(t.first_center);
      if (from_loss || entered) {
        best = t;
        break;
      }
    }
    return best;
  }

  // Whether `box` is part of a column (or a row) of moving blobs, each overlapping the chain's
  // extent across it by half and within the target's size along it of the next, that spans more
  // than `band` x the target's size (height for a column, width for a row).
  static bool InMovingStructure(const cv::Rect2f& box,
                                const std::vector<motion::MovingBlob>& moving,
                                const cv::Size2f& target, float band) {
    for (int axis = 0; axis < 2; ++axis) {
      // Along: y for a column, x for a row; across: the other.
      auto lo = [axis](const cv::Rect2f& r) { return axis == 0 ? r.y : r.x; };
      auto len = [axis](const cv::Rect2f& r) { return axis == 0 ? r.height : r.width; };
      auto across_lo = [axis](const cv::Rect2f& r) { return axis == 0 ? r.x : r.y; };
      auto across_len = [axis](const cv::Rect2f& r) { return axis == 0 ? r.width : r.height; };
      const float target_len = axis == 0 ? target.height : target.width;
      float a = lo(box), b = lo(box) + len(box);
      bool grown = true;
      std::vector<bool> used(moving.size(), false);
      while (grown) {
        grown = false;
        for (size_t i = 0; i < moving.size(); ++i) {
          if (used[i]) continue;
          const cv::Rect2f& r = moving[i].box;
          const float overlap =
              std::min(across_lo(box) + across_len(box), across_lo(r) + across_len(r)) -
              std::max(across_lo(box), across_lo(r));
          if (overlap < 0.5f * std::min(across_len(box), across_len(r))) continue;
          const float gap = std::max(lo(r) - b, a - (lo(r) + len(r)));
          if (gap > target_len) continue;
          used[i] = true;
          a = std::min(a, lo(r));
          b = std::max(b, lo(r) + len(r));
          grown = true;
        }
      }
      if (b - a > band * target_len) return true;
    }
    return false;
  }

  // On the probation of a motion acquisition: whether the moving object it took is still seen
  // moving, within the gate of the box (the motion analysis goes on through the probation).
  // True for any other probation.
  bool AcquiredTrackMovesOn(const cv::Mat& image) {
    if (!acquired_from_.has_value() || acquired_track_ < 0) return true;
    const std::vector<motion::MovingBlob> moving = motion_.Step(image);
    moving_tracks_.Step(moving, motion_.homography(), acquired_gate_);
    for (const motion::MovingTrack& t : moving_tracks_.tracks()) {
      if (t.id == acquired_track_) {
        return t.misses <= 1 && cv::norm(t.center - center_) <= acquired_gate_;
      }
    }
    return false;
  }

  // On the probation of a motion acquisition whose moving track ended or left the box: whether
  // H_t as it was before the loss (kept through the probation) confirms the box at this frame,
  // with PSR > redetect_confirm_psr. A leader that flies away from the follower while the camera
  // turns with it hardly moves against the background, so its track ends, but it is still the
  // target the old look knew (PSR 9-10.5 there, 8.5 needed); a background patch that a track
  // left the acquisition on is not.
  absl::StatusOr<bool> OldLookConfirms(const Frame& f) {
    const kernels::TranslationDetectRequest request{acquired_from_->translation,
                                                    TranslationWindow(), false};
    std::vector<kernels::TranslationDetectResult> result;
    if (auto s = backend_->DetectTranslation(f, {&request, 1}, &result); !s.ok()) {
      return kernels::ToAbsl(s);
    }
    return result.front().psr > options_.redetect_confirm_psr;
  }

  // Ends the loss at a moving track: H_t and the scale filter learn the object's look anew (the
  // old ones are kept until the probation is over), at the target's aspect and the track's area.
  absl::Status AcquireMovingTrack(const Frame& f, const motion::MovingTrack& t,
                                  std::optional<float> size_scale, TrackResult* result) {
    auto translation = backend_->CreateTranslationModel(tspec_);
    if (!translation.ok()) return kernels::ToAbsl(translation.status());
    ModelId scale = -1;
    if (scale_model_ >= 0) {
      auto s = backend_->CreateScaleModel(sspec_);
      if (!s.ok()) {
        (void)backend_->ReleaseModel(*translation);
        return kernels::ToAbsl(s.status());
      }
      scale = *s;
    }
    loss_before_redetect_ = CurrentLoss(scale_);
    acquired_from_ = AcquiredFrom{translation_model_, scale_model_, apce_mean_,   psr_mean_,
                                  peak_mean_,         peak_count_,  num_updates_, sizes_};
    translation_model_ = *translation;
    scale_model_ = scale;
    if (size_scale.has_value()) {
      scale_ = *size_scale;
    } else {
      const float track_scale =
          std::sqrt(OwnSize(t).area() * options_.motion_acquire_area_factor / base_size_.area());
      const float ratio = track_scale / scale_;
      if (ratio > options_.motion_acquire_resize_ratio ||
          ratio * options_.motion_acquire_resize_ratio < 1.f) {
        scale_ = std::clamp(track_scale, options_.min_scale, options_.max_scale);
      }
    }
    center_ = t.center;
    ClampCenter(f.image.size());
    // Learned anew (rate 1), or the old look blended with the new one.
    const float rate = options_.motion_acquire_learning_rate;
    if (rate < 1.f) {
      if (auto s = backend_->CopyModel(acquired_from_->translation, translation_model_); !s.ok()) {
        return kernels::ToAbsl(s);
      }
      if (scale_model_ >= 0) {
        if (auto s = backend_->CopyModel(acquired_from_->scale, scale_model_); !s.ok())
          return kernels::ToAbsl(s);
      }
    }
    const kernels::TranslationUpdateRequest u{translation_model_, TranslationWindow(), rate};
    if (auto s = backend_->UpdateTranslation(f, {&u, 1}); !s.ok()) return kernels::ToAbsl(s);
    if (scale_model_ >= 0) {
      const kernels::ScaleUpdateRequest su{scale_model_, center_, TargetSize(), rate};
      if (auto s = backend_->UpdateScale(f, {&su, 1}); !s.ok()) return kernels::ToAbsl(s);
    }
    apce_mean_ = psr_mean_ = peak_mean_ = 0.0;
    peak_count_ = num_updates_ = 0;
    sizes_.assign(1, std::sqrt(TargetSize().area()));
    ResumeAt(f.image.size(), options_.motion_acquire_probation, result);
    acquired_track_ = t.id;
    if (probation_ == 0) AcquisitionFinal();
    result->motion_acquired = true;
    result->model_updated = true;
    result->box = last_box_;
    return absl::OkStatus();
  }

  // The share of `box`'s area inside a frame of `frame`'s size (1 for an empty box).
  static float InViewShare(const cv::Rect2f& box, const cv::Size& frame) {
    if (!(box.area() > 0.f)) return 1.f;
    const cv::Rect2f view(0.f, 0.f, static_cast<float>(frame.width),
                          static_cast<float>(frame.height));
    return (box & view).area() / box.area();
  }

  // A moving track's box less its own motion: the blob spans where it was and where it is.
  static cv::Size2f OwnSize(const motion::MovingTrack& t) {
    return {std::max(1.f, t.box.width - std::abs(t.velocity.x)),
            std::max(1.f, t.box.height - std::abs(t.velocity.y))};
  }

  // A motion acquisition passed its probation: the filters it replaced go, and the size it took
  // (never seen by the old scale filter, which the new one does not correct) adds its
  // uncertainty to the box's.
  void AcquisitionFinal() {
    size_sigma_ = std::hypot(size_sigma_, options_.motion_acquire_size_sigma);
    ReleaseAcquiredFrom();
  }

  // The filters a motion acquisition replaced, once it is final.
  void ReleaseAcquiredFrom() {
    if (!acquired_from_.has_value()) return;
    for (ModelId m : {acquired_from_->translation, acquired_from_->scale}) {
      if (m >= 0) (void)backend_->ReleaseModel(m);
    }
    acquired_from_.reset();
    acquired_track_ = -1;
  }

  // A slot of the template memory for a new template (the oldest stored one is reused when the
  // memory is full); -1 when the memory is off.
  absl::StatusOr<ModelId> TemplateSlot() {
    if (options_.template_memory_size <= 0 || options_.template_max_used <= 1) return -1;
    if (static_cast<int>(templates_.size()) - 1 >= options_.template_memory_size) {
      const ModelId slot = templates_[1].model;
      templates_.erase(templates_.begin() + 1);
      return slot;
    }
    return kernels::ToAbsl(backend_->CreateTranslationModel(tspec_));
  }

  cv::Point2f PredictedCenter() const {
    const cv::Rect2f b = kalman_.box();
    return {b.x + 0.5f * b.width, b.y + 0.5f * b.height};
  }

  static cv::Point2f ClampedToFrame(cv::Point2f c, const cv::Size& frame) {
    return {std::clamp(c.x, 0.f, static_cast<float>(frame.width - 1)),
            std::clamp(c.y, 0.f, static_cast<float>(frame.height - 1))};
  }

  // A search center moved so that the current search window lies inside the frame (centred on
  // the frame along an axis where the window is larger than the frame).
  cv::Point2f WindowInsideFrame(cv::Point2f c, const cv::Size& frame) const {
    return longterm::InsideFrame(c, window_base_ * scale_, frame);
  }

  // The center may leave the frame by at most half the target (the box keeps an overlap).
  // Where the target's center may be: at least a pixel of the box inside the frame.
  std::pair<cv::Point2f, cv::Point2f> CenterBounds(const cv::Size& frame) const {
    const cv::Size2f size = TargetSize();
    return {{-0.5f * size.width + 1.f, -0.5f * size.height + 1.f},
            {frame.width + 0.5f * size.width - 1.f, frame.height + 0.5f * size.height - 1.f}};
  }
  void ClampCenter(const cv::Size& frame) {
    const auto [lo, hi] = CenterBounds(frame);
    center_.x = std::clamp(center_.x, lo.x, hi.x);
    center_.y = std::clamp(center_.y, lo.y, hi.y);
  }

  void ReleaseModels() {
    for (ModelId* m : {&translation_model_, &scale_model_, &redetector_model_}) {
      if (*m >= 0) (void)backend_->ReleaseModel(*m);
      *m = -1;
    }
    for (const Template& t : templates_) (void)backend_->ReleaseModel(t.model);
    templates_.clear();
    ReleaseAcquiredFrom();
  }

  static motion::MotionOptions MotionOptionsOf(const TrackerOptions& o) {
    motion::MotionOptions m;
    m.scale = o.motion_scale;
    m.diff_threshold = o.motion_diff_threshold;
    return m;
  }

  const TrackerOptions options_;
  std::shared_ptr<Backend> backend_;
  bool initialized_ = false;
  bool color_ = false;      // initialized on a BGR frame (else gray 8- or 16-bit)
  ModelId translation_model_ = -1;  // H_t
  ModelId scale_model_ = -1;
  ModelId redetector_model_ = -1;   // H_rd
  kernels::TranslationSpec tspec_;
  cv::Point2f center_;      // target center, frame px
  cv::Size2f base_size_;    // target size at scale 1 (the init box), frame px
  float scale_ = 1.f;       // current size / base size
  float size_sigma_ = 0.f;  // TrackResult::size_sigma
  cv::Size cells_;          // translation grid
  cv::Size2f window_base_;  // search window at scale 1, frame px
  cv::Rect2f last_box_;
  double apce_mean_ = 0.0;  // running mean APCE of the frames the filter learned from
  double psr_mean_ = 0.0;   // running mean PSR of the same frames
  double peak_mean_ = 0.0;  // running mean response peak of the same frames (TS)
  int peak_count_ = 0;
  int num_updates_ = 0;
  int block_searches_ = 0;          // block searches so far in this loss
  // Long-term state.
  BoxKalmanFilter kalman_;
  motion::MotionDetector motion_;
  // Re-acquisition by motion (AcquirableTrack): the loss's moving tracks, the ids of those that
  // began where the target was, that place carried along with the background, and the filters
  // an acquisition replaced while it is on probation.
  motion::MovingTracks moving_tracks_;
  std::vector<int> loss_track_ids_;
  cv::Point2f loss_origin_;
  std::vector<int> failed_tracks_;  // tracks whose acquisition failed its probation
  struct AcquiredFrom {
    ModelId translation = -1;
    ModelId scale = -1;
    double apce_mean = 0.0, psr_mean = 0.0, peak_mean = 0.0;
    int peak_count = 0, num_updates = 0;
    std::vector<float> sizes;
  };
  std::optional<AcquiredFrom> acquired_from_;
  int acquired_track_ = -1;    // the moving track it took
  float acquired_gate_ = 0.f;  // the tracks' gate, frame px
  kernels::ScaleSpec sspec_;
  std::optional<LossState> loss_before_redetect_;  // while a re-found target is on probation
  bool lost_ = false;
  bool out_of_view_ = false;
  int frames_lost_ = 0;
  std::vector<longterm::Block> pending_blocks_;  // blocks of the running search not yet done
  std::vector<float> sizes_;                     // sqrt(area) of the last good frames (SCR)
  std::vector<cv::Point2f> trajectory_;          // last measured centers
  std::vector<Template> templates_;              // [0] = the initial model, then the memory
  float prev_apce_ratio_ = 1.f;
  cv::Rect2f confident_box_;        // the last box measured with PSR >= weak_psr
  cv::Point2f confident_velocity_;  // the motion model's velocity then, px per frame
  int frames_since_confident_ = 0;
  int weak_streak_ = 0;  // consecutive uncertain frames with PSR < weak_psr
  int frames_since_templates_ = 0;  // frames since the memory templates were last correlated
  int probation_ = 0;               // frames of probation left after a re-detection
  int probation_length_ = 0;        // ... of how many
  int redetector_eligible_ = 0;
  int frames_since_template_ = 0;
  // Detector H_d (SetDetector) and the search without a target.
  std::unique_ptr<Detector> detector_;
  bool searching_ = false;
  int search_frames_ = 0;                     // frames searched since the search began
  std::vector<Detection> search_candidates_;  // last full search's, confirmed on the next frame
};

}  // namespace

absl::StatusOr<std::unique_ptr<Tracker>> Tracker::Create(const TrackerOptions& options,
                                                         std::shared_ptr<kernels::Backend> backend) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (!backend) {
    auto b = kernels::CreateBackend({});
    if (!b.ok()) return kernels::ToAbsl(b.status());
    backend = std::move(*b);
  }
  return std::unique_ptr<Tracker>(new DsstTracker(options, std::move(backend)));
}

}  // namespace wingman
