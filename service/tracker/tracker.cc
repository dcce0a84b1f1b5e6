// DSST tracker (SPEC section 2): geometry and Algorithm 1's control flow. The filters and the
// features live in the backend; the equations are implemented in kernels/cpu/spectral_cpu.cc
// (eqs. 4, 6, 7) and kernels/cpu/fhog_cpu.cc (fHOG).
#include "service/tracker/tracker.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace wingman {
namespace {

using kernels::Backend;
using kernels::Frame;
using kernels::ModelId;

// Frame ids unique across all trackers in the process (a backend may be shared).
std::uint64_t NextFrameId() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1);
}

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
      : options_(options), backend_(std::move(backend)) {}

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

    kernels::TranslationSpec tspec;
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
    if (!tmodel.ok()) return tmodel.status();
    translation_model_ = *tmodel;

    if (options_.num_scales > 1) {
      kernels::ScaleSpec sspec;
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
      if (!smodel.ok()) return smodel.status();
      scale_model_ = *smodel;
    }

    const Frame f{frame, NextFrameId()};
    const kernels::TranslationUpdateRequest treq{translation_model_, TranslationWindow(), 1.f};
    if (auto s = backend_->UpdateTranslation(f, {&treq, 1}); !s.ok()) return s;
    if (scale_model_ >= 0) {
      const kernels::ScaleUpdateRequest sreq{scale_model_, center_, base_size_, 1.f};
      if (auto s = backend_->UpdateScale(f, {&sreq, 1}); !s.ok()) return s;
    }
    last_box_ = box;
    apce_mean_ = 0.0;
    psr_mean_ = 0.0;
    num_updates_ = 0;
    initialized_ = true;
    return absl::OkStatus();
  }

  absl::StatusOr<TrackResult> Update(const cv::Mat& frame) override {
    if (!initialized_) return absl::FailedPreconditionError("Update before a successful Init");
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    if ((frame.type() == CV_8UC3) != color_) {
      // The histograms (and the features' meaning) were learned on the other kind of image.
      return absl::InvalidArgumentError(absl::StrCat(
          "frame is ", color_ ? "gray" : "BGR colour", " but the tracker was initialized on a ",
          color_ ? "BGR colour" : "gray", " frame; call Reinit to switch cameras"));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const Frame f{frame, NextFrameId()};
    TrackResult result;

    // Translation: correlate at the previous position (eq. 7), move to the sub-cell peak.
    const kernels::Window search = TranslationWindow();
    const kernels::TranslationDetectRequest dreq{translation_model_, search, false};
    std::vector<kernels::TranslationDetectResult> det;
    if (auto s = backend_->DetectTranslation(f, {&dreq, 1}, &det); !s.ok()) return s;
    result.psr = det[0].psr;
    result.apce = det[0].apce;

    const bool lost =
        det[0].psr <= options_.psr_lost ||
        det[0].psr < options_.psr_lost_ratio * static_cast<float>(psr_mean_);
    if (lost) {
      // Algorithm 1: PSR <= T_m is a tracking failure. Keep the state; the next frame searches
      // at the last position (the re-detector will take over here).
      result.status = TrackStatus::kLost;
    } else {
      const float px_per_cell_x = search.size.width / cells_.width;
      const float px_per_cell_y = search.size.height / cells_.height;
      center_.x += det[0].shift_cells.x * px_per_cell_x;
      center_.y += det[0].shift_cells.y * px_per_cell_y;
      ClampCenter(frame.size());

      // Scale: the 1-D filter around the new center; its output is applied only when its own
      // PSR clears T_o, and it learns only when it clears T_s.
      float scale_psr = 0.f;
      if (scale_model_ >= 0) {
        const kernels::ScaleDetectRequest sreq{scale_model_, center_, base_size_ * scale_};
        std::vector<kernels::ScaleDetectResult> sdet;
        if (auto s = backend_->DetectScale(f, {&sreq, 1}, &sdet); !s.ok()) return s;
        scale_psr = sdet[0].psr;
        if (scale_psr > options_.scale_apply_psr) {
          scale_ = std::clamp(scale_ * sdet[0].scale_factor, options_.min_scale, options_.max_scale);
        }
      }
      result.scale_psr = scale_psr;

      const bool confident =
          det[0].psr > options_.psr_update &&
          det[0].apce >= options_.apce_update_ratio * static_cast<float>(apce_mean_);
      result.status = confident ? TrackStatus::kTracking : TrackStatus::kUncertain;
      if (confident) {
        // Eq. 6 with rate eta, on a sample taken at the new position and scale.
        const kernels::TranslationUpdateRequest ureq{translation_model_, TranslationWindow(),
                                                     options_.learning_rate};
        if (auto s = backend_->UpdateTranslation(f, {&ureq, 1}); !s.ok()) return s;
        result.model_updated = true;
        ++num_updates_;
        apce_mean_ += (det[0].apce - apce_mean_) / num_updates_;
        psr_mean_ += (det[0].psr - psr_mean_) / num_updates_;
        if (scale_model_ >= 0 && scale_psr > options_.scale_update_psr) {
          const kernels::ScaleUpdateRequest su{scale_model_, center_, base_size_ * scale_,
                                               options_.scale_learning_rate};
          if (auto s = backend_->UpdateScale(f, {&su, 1}); !s.ok()) return s;
        }
      }
      result.redetector_candidate = det[0].psr > options_.psr_redetector;
      const cv::Size2f size = base_size_ * scale_;
      last_box_ = {center_.x - 0.5f * size.width, center_.y - 0.5f * size.height, size.width,
                   size.height};
    }
    result.box = last_box_;
    result.center = {last_box_.x + 0.5f * last_box_.width, last_box_.y + 0.5f * last_box_.height};
    result.scale = scale_;
    result.time_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }

 private:
  kernels::Window TranslationWindow() const { return {center_, window_base_ * scale_}; }

  // The center may leave the frame by at most half the target (the box keeps an overlap).
  void ClampCenter(const cv::Size& frame) {
    const cv::Size2f size = base_size_ * scale_;
    center_.x = std::clamp(center_.x, -0.5f * size.width + 1.f, frame.width + 0.5f * size.width - 1.f);
    center_.y =
        std::clamp(center_.y, -0.5f * size.height + 1.f, frame.height + 0.5f * size.height - 1.f);
  }

  void ReleaseModels() {
    if (translation_model_ >= 0) (void)backend_->ReleaseModel(translation_model_);
    if (scale_model_ >= 0) (void)backend_->ReleaseModel(scale_model_);
    translation_model_ = -1;
    scale_model_ = -1;
  }

  const TrackerOptions options_;
  std::shared_ptr<Backend> backend_;
  bool initialized_ = false;
  bool color_ = false;      // initialized on a BGR frame (else gray 8- or 16-bit)
  ModelId translation_model_ = -1;
  ModelId scale_model_ = -1;
  cv::Point2f center_;      // target center, frame px
  cv::Size2f base_size_;    // target size at scale 1 (the init box), frame px
  float scale_ = 1.f;       // current size / base size
  cv::Size cells_;          // translation grid
  cv::Size2f window_base_;  // search window at scale 1, frame px
  cv::Rect2f last_box_;
  double apce_mean_ = 0.0;  // running mean APCE of the frames the filter learned from
  double psr_mean_ = 0.0;   // running mean PSR of the same frames
  int num_updates_ = 0;
};

}  // namespace

absl::StatusOr<std::unique_ptr<Tracker>> Tracker::Create(const TrackerOptions& options,
                                                         std::shared_ptr<kernels::Backend> backend) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (!backend) {
    auto b = kernels::CreateBackend({});
    if (!b.ok()) return b.status();
    backend = std::move(*b);
  }
  return std::unique_ptr<Tracker>(new DsstTracker(options, std::move(backend)));
}

}  // namespace wingman
