#include "kernels/cpu/backend_cpu.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <utility>

#include "kernels/cpu/fhog_cpu.h"
#include "kernels/cpu/histogram_cpu.h"
#include "kernels/cpu/parallel_cpu.h"
#include "kernels/cpu/patch_cpu.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/window_groups.h"

namespace wingman::kernels {
namespace {

using cpu::BinMap;
using cpu::FeatureMap;
using cpu::HistogramModelCpu;
using cpu::ScaleFilterCpu;
using cpu::SourceRegion;
using cpu::TranslationFilterCpu;

// A translation model: the correlation filter and, when enabled, its histogram model.
struct TranslationModel {
  TranslationFilterCpu filter;
  std::optional<HistogramModelCpu> histogram;
  const TranslationSpec& spec() const { return filter.spec(); }
};

// Buffers of one translation step, reused across calls.
struct Scratch {
  Plane patch;
  FeatureMap features;
  std::vector<ComplexPlane> spectra;
  BinMap bins;
};

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(bool parallel) : parallel_(parallel), regions_(parallel) {}

  std::string_view name() const override { return "cpu"; }
  void FrameDone(std::uint64_t frame_id) override { regions_.Done(frame_id); }
  // Measured (README, "Long-term"): the blocks of a 5x5 block search share their features
  // (kernels/window_groups.h), and the whole search in one call fits a 30 fps frame at 1280x720
  // on 2 cores (median 15.7 ms, worst 21.4 ms; one window at a time it took 60-80 ms).
  int preferred_windows_per_call() const override { return 25; }

  Result<ModelId> CreateTranslationModel(const TranslationSpec& spec) override {
    if (spec.cell_size < 1 || spec.cells.width < 4 || spec.cells.height < 4) {
      return InvalidArgumentError("translation model needs >= 4x4 cells and cell_size >= 1");
    }
    if (!IsFftFriendly(spec.cells.width) || !IsFftFriendly(spec.cells.height)) {
      return InvalidArgumentError(Concat("translation grid ", spec.cells.width, "x",
                                         spec.cells.height, " is not 2,3,5-smooth"));
    }
    if (!(spec.label_sigma > 0.f) || !(spec.lambda > 0.f) || spec.psr_exclusion < 0) {
      return InvalidArgumentError("label_sigma and lambda must be > 0, psr_exclusion >= 0");
    }
    if (spec.histogram_weight < 0.f || spec.histogram_weight > 1.f) {
      return InvalidArgumentError("histogram_weight must be in [0, 1]");
    }
    TranslationModel model{TranslationFilterCpu(spec), std::nullopt};
    if (spec.histogram_weight > 0.f) {
      if (!(spec.target_cells.width > 0.f && spec.target_cells.height > 0.f) ||
          spec.histogram_bins < 2 || spec.histogram_bins > 64 ||
          !(spec.histogram_learning_rate > 0.f && spec.histogram_learning_rate <= 1.f)) {
        return InvalidArgumentError(
            "histogram model needs target_cells > 0, 2..64 bins and a rate in (0, 1]");
      }
      model.histogram.emplace(spec.cells, spec.cell_size, spec.target_cells,
                              spec.histogram_learning_rate);
    }
    const ModelId id = next_id_++;
    translation_.emplace(id, std::move(model));
    return id;
  }

  Result<ModelId> CreateScaleModel(const ScaleSpec& spec) override {
    if (spec.num_scales < 3 || spec.num_scales % 2 == 0) {
      return InvalidArgumentError("num_scales must be odd and >= 3");
    }
    if (!(spec.scale_step > 1.f) || spec.cell_size < 1 || spec.patch_px.width < spec.cell_size ||
        spec.patch_px.height < spec.cell_size || spec.patch_px.width % spec.cell_size != 0 ||
        spec.patch_px.height % spec.cell_size != 0) {
      return InvalidArgumentError(
          "scale model needs scale_step > 1 and a patch that is a positive multiple of the cell");
    }
    if (!(spec.label_sigma > 0.f) || !(spec.lambda > 0.f)) {
      return InvalidArgumentError("scale label_sigma and lambda must be > 0");
    }
    const int dim = (spec.patch_px.width / spec.cell_size) *
                    (spec.patch_px.height / spec.cell_size) * kFeatureChannels;
    const ModelId id = next_id_++;
    scale_.emplace(id, ScaleFilterCpu(spec, dim));
    return id;
  }

  Status ReleaseModel(ModelId model) override {
    if (translation_.erase(model) + scale_.erase(model) == 0) {
      return NotFoundError(Concat("no model ", model));
    }
    return OkStatus();
  }

  Status CopyModel(ModelId from, ModelId to) override {
    if (auto f = translation_.find(from), t = translation_.find(to);
        f != translation_.end() && t != translation_.end()) {
      if (f->second.spec().cells != t->second.spec().cells) {
        return InvalidArgumentError("CopyModel: translation models differ in size");
      }
      t->second = f->second;
      return OkStatus();
    }
    if (auto f = scale_.find(from), t = scale_.find(to); f != scale_.end() && t != scale_.end()) {
      if (f->second.feature_dim() != t->second.feature_dim() ||
          f->second.spec().num_scales != t->second.spec().num_scales) {
        return InvalidArgumentError("CopyModel: scale models differ in size");
      }
      t->second = f->second;
      return OkStatus();
    }
    return NotFoundError(Concat("CopyModel: no pair of models ", from, ", ", to));
  }

  Status ReadTranslationFilter(ModelId model, TranslationFilterState* state) override {
    auto it = translation_.find(model);
    if (it == translation_.end()) {
      return NotFoundError(Concat("no translation model ", model));
    }
    if (!it->second.filter.trained()) {
      return FailedPreconditionError(Concat("translation model ", model, " is untrained"));
    }
    *state = it->second.filter.State();
    return OkStatus();
  }

  Status WriteTranslationFilter(ModelId model, const TranslationFilterState& state) override {
    auto it = translation_.find(model);
    if (it == translation_.end()) {
      return NotFoundError(Concat("no translation model ", model));
    }
    if (auto s = CheckFilterState(it->second.spec(), state); !s.ok()) return s;
    it->second.filter.SetState(state);
    return OkStatus();
  }

  Status DetectTranslation(const Frame& frame, Span<const TranslationDetectRequest> requests,
                           std::vector<TranslationDetectResult>* out) override {
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    out->assign(requests.size(), TranslationDetectResult{});
    // Serial part: checks and the source regions (the region cache is not thread-safe).
    std::vector<const TranslationModel*> models(requests.size());
    std::vector<std::shared_ptr<const SourceRegion>> regions(requests.size());
    for (size_t i = 0; i < requests.size(); ++i) {
      const auto& req = requests[i];
      auto it = translation_.find(req.model);
      if (it == translation_.end()) {
        return NotFoundError(Concat("no translation model ", req.model));
      }
      if (!it->second.filter.trained()) {
        return FailedPreconditionError(Concat("translation model ", req.model, " is untrained"));
      }
      if (auto s = CheckWindow(req.window); !s.ok()) return s;
      models[i] = &it->second;
    }
    // Windows of one model on a common grid of cells (a block search) share one feature map
    // (kernels/window_groups.h): its union patch is sampled and its fHOG computed once, here,
    // with the pool inside; each window then cuts its cells from it.
    std::vector<Window> windows;
    std::vector<int> keys;
    std::vector<Size> cells;
    for (size_t i = 0; i < requests.size(); ++i) {
      windows.push_back(requests[i].window);
      keys.push_back(requests[i].model);
      cells.push_back(models[i]->spec().cells);
    }
    std::vector<const FeatureMap*> shared(requests.size(), nullptr);
    std::vector<Point> first_cell(requests.size());
    // The groups' feature maps live in union_features_, kept across calls (their buffers keep
    // their capacity): no element moves while `shared` points into it.
    const std::vector<WindowGroup> groups = GroupAlignedWindowsPerModel(windows, keys, cells);
    size_t unions = 0;
    for (const WindowGroup& g : groups) unions += g.members.size() > 1 ? 1 : 0;
    if (union_features_.size() < unions) union_features_.resize(unions);
    unions = 0;
    // A block search's windows together may cover much of the frame: one region for them all.
    std::vector<cpu::RegionCache::Need> needs;
    for (const WindowGroup& g : groups) {
      const TranslationModel& model = *models[g.members[0]];
      const int k = DecimationOf(model, windows[g.members[0]]);
      needs.push_back({cpu::CellMarginFootprint(g.union_window, g.union_cells, k), k,
                       model.histogram.has_value()});
    }
    regions_.For(frame).Prepare(frame, needs);
    for (size_t gi = 0; gi < groups.size(); ++gi) {
      const WindowGroup& g = groups[gi];
      const TranslationModel& model = *models[g.members[0]];
      const std::shared_ptr<const SourceRegion> region =
          Region(frame, needs[gi].rect, needs[gi].k, needs[gi].with_color);
      for (int m : g.members) regions[m] = region;
      if (g.members.size() < 2) continue;
      FeatureMap& features = union_features_[unions++];
      const int cell = model.spec().cell_size;
      union_patch_.Create((g.union_cells.height + 2) * cell, (g.union_cells.width + 2) * cell);
      SampleFeatures(*region, model, g.union_window, g.union_cells, parallel_, &union_patch_,
                     &features);
      for (size_t m = 0; m < g.members.size(); ++m) {
        shared[g.members[m]] = &features;
        first_cell[g.members[m]] = g.first_cell[m];
      }
    }
    // Requests whose window and feature geometry equal an earlier one's (the memory templates
    // and H_rd beside H_t) take its spectra: only their correlation and peak are their own.
    const int n = static_cast<int>(requests.size());
    std::vector<int> source(n, -1);  // the earlier request whose spectra it takes
    std::map<int, Scratch> kept;      // the spectra of requests that others take
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < i && shared[i] == nullptr; ++j) {
        if (source[j] < 0 && shared[j] == nullptr &&
            SameSpectra(*models[i], requests[i].window, *models[j], requests[j].window)) {
          source[i] = j;
          kept[j];
          break;
        }
      }
    }
    const auto prepare = [&](int i, bool inner_parallel, Scratch* scratch) {
      if (shared[i] != nullptr) {
        CropCells(*shared[i], first_cell[i], models[i]->spec().cells, &scratch->features);
      } else {
        SampleFeatures(*regions[i], *models[i], requests[i].window, models[i]->spec().cells,
                       inner_parallel, &scratch->patch, &scratch->features);
      }
      Spectra(*regions[i], *models[i], requests[i].window, inner_parallel, scratch);
    };
    for (auto& [i, scratch] : kept) prepare(i, parallel_, &scratch);
    // The requests of a batch (the blocks of a block search, several targets) are independent:
    // spread over the worker pool, each chunk with its own scratch. One request alone uses the
    // pool inside its steps instead.
    const bool across = parallel_ && requests.size() > 1;
    if (across && static_cast<int>(worker_scratch_.size()) < cpu::ParallelThreads()) {
      worker_scratch_.resize(cpu::ParallelThreads());
    }
    std::vector<Status> status(requests.size());
    cpu::ParallelFor(n, across, [&](int begin, int end) {
      // The worker's own buffers, kept across calls (no fresh memory on the per-frame path).
      const int worker = cpu::ParallelThreadIndex();
      Scratch local;
      Scratch& scratch = !across ? scratch_
                         : worker >= 0 && worker < static_cast<int>(worker_scratch_.size())
                             ? worker_scratch_[worker]
                             : local;
      for (int i = begin; i < end; ++i) {
        const Scratch* from = &scratch;
        if (source[i] >= 0) {
          from = &kept.at(source[i]);
        } else if (auto it = kept.find(i); it != kept.end()) {
          from = &it->second;
        } else {
          prepare(i, parallel_ && !across, &scratch);  // one request: the pool inside its steps
        }
        status[i] = DetectOne(*models[i], requests[i], *from, &(*out)[i]);
      }
    });
    for (const Status& s : status) {
      if (!s.ok()) return s;
    }
    return OkStatus();
  }

  // Whether two requests see the same spectra and histogram bins: the same window, cells and
  // cell size (hence the same cosine window), and the same histogram sampling.
  static bool SameSpectra(const TranslationModel& a, const Window& wa, const TranslationModel& b,
                          const Window& wb) {
    const TranslationSpec& sa = a.spec();
    const TranslationSpec& sb = b.spec();
    return SameSample(wa, sa.cells, sa.cell_size, wb, sb.cells, sb.cell_size) &&
           a.histogram.has_value() == b.histogram.has_value() &&
           (!a.histogram || sa.histogram_bins == sb.histogram_bins);
  }

  // One translation detection from the window's spectra (and bins) in `scratch`.
  Status DetectOne(const TranslationModel& model, const TranslationDetectRequest& req,
                   const Scratch& scratch, TranslationDetectResult* r) const {
    Plane response;
    model.filter.Respond(scratch.spectra, &response);
    const cpu::PeakStats stats = cpu::AnalyzeResponse(response, model.spec().psr_exclusion);
    r->shift_cells = stats.shift;
    r->peak = stats.value;
    r->psr = stats.psr;
    r->apce = stats.apce;
    if (model.histogram) {
      if (model.histogram->num_bins() != scratch.bins.num_bins) {
        return InvalidArgumentError(
            Concat("translation model ", req.model, " learned its histograms on ",
                   model.histogram->num_bins() > 64 ? "colour" : "gray", " frames; this frame is ",
                   scratch.bins.num_bins > 64 ? "colour" : "gray"));
      }
      // Staple's merge: the peak of (1 - w) cf + w hist; confidence stays the filter's.
      Plane hist_response;
      model.histogram->Respond(scratch.bins, &hist_response);
      cpu::MergeResponses(model.spec().histogram_weight, hist_response, &response);
      const cpu::PeakStats merged = cpu::AnalyzeResponse(response, model.spec().psr_exclusion);
      r->shift_cells = merged.shift;
      r->peak = merged.value;
    }
    r->shift_px = ShiftToFramePx(r->shift_cells, req.window, model.spec().cells);
    if (req.want_response) r->response = CenterZeroShift(response);
    return OkStatus();
  }

  Status UpdateTranslation(const Frame& frame,
                           Span<const TranslationUpdateRequest> requests) override {
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    // A request on the window of the one before (H_rd learning beside H_t) reuses its spectra.
    const TranslationModel* last = nullptr;
    Window last_window;
    for (const auto& req : requests) {
      auto it = translation_.find(req.model);
      if (it == translation_.end()) {
        return NotFoundError(Concat("no translation model ", req.model));
      }
      if (auto s = CheckWindow(req.window); !s.ok()) return s;
      if (auto s = CheckLearningRate(req.learning_rate); !s.ok()) return s;
      if (auto s = CheckRateScale(req.histogram_rate_scale); !s.ok()) return s;
      TranslationModel& model = it->second;
      if (last == nullptr || !SameSpectra(model, req.window, *last, last_window)) {
        const std::shared_ptr<const SourceRegion> region =
            TranslationRegion(frame, model, req.window);
        SampleFeatures(*region, model, req.window, model.spec().cells, parallel_, &scratch_.patch,
                       &scratch_.features);
        Spectra(*region, model, req.window, parallel_, &scratch_);
        last = &model;
        last_window = req.window;
      }
      const BinMap& bins_ = scratch_.bins;
      if (model.histogram && model.histogram->trained() &&
          model.histogram->num_bins() != bins_.num_bins) {
        return InvalidArgumentError(
            Concat("translation model ", req.model, " learned its histograms on ",
                   model.histogram->num_bins() > 64 ? "colour" : "gray", " frames; this frame is ",
                   bins_.num_bins > 64 ? "colour" : "gray"));
      }
      model.filter.Update(scratch_.spectra, req.learning_rate);
      if (model.histogram) model.histogram->Update(bins_, req.histogram_rate_scale);
    }
    return OkStatus();
  }

  Status DetectScale(const Frame& frame, Span<const ScaleDetectRequest> requests,
                     std::vector<ScaleDetectResult>* out) override {
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    out->assign(requests.size(), ScaleDetectResult{});
    for (size_t i = 0; i < requests.size(); ++i) {
      const auto& req = requests[i];
      auto it = scale_.find(req.model);
      if (it == scale_.end()) return NotFoundError(Concat("no scale model ", req.model));
      if (!it->second.trained()) {
        return FailedPreconditionError(Concat("scale model ", req.model, " is untrained"));
      }
      if (auto s = CheckWindow({req.center, req.base_size}); !s.ok()) return s;
      ComplexPlane spectrum;
      Plane response;
      ScaleSpectrum(frame, it->second, req.center, req.base_size, &spectrum);
      it->second.Respond(spectrum, &response);
      const ScaleSpec& spec = it->second.spec();
      // 1-D reductions: argmax, parabolic refinement, PSR with a +-r exclusion.
      const float* v = response.data();
      const int s = spec.num_scales;
      const cpu::ScalePeakStats stats = cpu::AnalyzeScaleResponse(v, s, spec.psr_exclusion);
      auto& r = (*out)[i];
      r.psr = stats.psr;
      r.peak = stats.peak;
      r.peak_offset = stats.peak_offset;
      r.scale_factor = std::pow(spec.scale_step, r.peak_offset);
      r.response.assign(v, v + s);
    }
    return OkStatus();
  }

  Status UpdateScale(const Frame& frame, Span<const ScaleUpdateRequest> requests) override {
    if (auto s = CheckFrame(frame); !s.ok()) return s;
    for (const auto& req : requests) {
      auto it = scale_.find(req.model);
      if (it == scale_.end()) return NotFoundError(Concat("no scale model ", req.model));
      if (auto s = CheckWindow({req.center, req.base_size}); !s.ok()) return s;
      if (auto s = CheckLearningRate(req.learning_rate); !s.ok()) return s;
      ComplexPlane spectrum;
      ScaleSpectrum(frame, it->second, req.center, req.base_size, &spectrum);
      it->second.Update(spectrum, req.learning_rate);
    }
    return OkStatus();
  }

 private:
  std::shared_ptr<const SourceRegion> Region(const Frame& frame, const Rect& need, int k,
                                             bool with_color) {
    return regions_.For(frame).Get(frame, need, k, with_color);
  }

  // The decimation a model's window is sampled at.
  static int DecimationOf(const TranslationModel& model, const Window& window) {
    const TranslationSpec& spec = model.spec();
    return cpu::DecimationFor(window.size, spec.cells * spec.cell_size);
  }

  // The source region a window (plus one cell of normalization margin) of `model` samples, at
  // the window's decimation (DecimationOf).
  std::shared_ptr<const SourceRegion> TranslationRegion(const Frame& frame,
                                                        const TranslationModel& model,
                                                        const Window& window) {
    const int k = DecimationOf(model, window);
    return Region(frame, cpu::CellMarginFootprint(window, model.spec().cells, k), k,
                  model.histogram.has_value());
  }

  // Samples `window`, which maps to a grid of `cells` of the model's cell size, plus one cell of
  // normalization margin, from its region into `patch`, and computes its features.
  // `parallel`: fHOG may use the worker pool.
  static void SampleFeatures(const SourceRegion& region, const TranslationModel& model,
                             const Window& window, Size cells, bool parallel, Plane* patch,
                             FeatureMap* features) {
    const int cell = model.spec().cell_size;
    const Size window_px(cells.width * cell, cells.height * cell);
    const Size patch_px = window_px + Size(2 * cell, 2 * cell);
    cpu::SampleBilinear(region, window, window_px, patch_px, patch);
    if (parallel) {
      cpu::ComputeFhogBands(*patch, cell, cpu::ParallelThreads(), features);
    } else {
      cpu::ComputeFhog(*patch, cell, features);
    }
  }

  // The `cells` grid of `from` whose top-left cell is `first`, into `out`.
  static void CropCells(const FeatureMap& from, Point first, Size cells, FeatureMap* out) {
    out->rows = cells.height;
    out->cols = cells.width;
    out->channels = from.channels;
    out->data.resize(static_cast<size_t>(out->channels) * cells.area());
    for (int c = 0; c < from.channels; ++c) {
      for (int y = 0; y < cells.height; ++y) {
        const float* src = from.channel(c) + static_cast<size_t>(first.y + y) * from.cols + first.x;
        std::copy(src, src + cells.width, out->channel(c) + static_cast<size_t>(y) * cells.width);
      }
    }
  }

  // From the window's features (scratch->features): their per-channel spectra into
  // scratch->spectra, and with a histogram model the bins into scratch->bins.
  // `parallel`: the steps may use the worker pool.
  void Spectra(const SourceRegion& region, const TranslationModel& model, const Window& window,
               bool parallel, Scratch* scratch) const {
    const TranslationSpec& spec = model.spec();
    model.filter.Transform(scratch->features, &scratch->spectra, parallel);
    if (model.histogram) {
      // Two histogram samples per cell and axis: fine enough for the box sums, 4x cheaper than
      // sampling every working pixel.
      const int per_cell = std::max(1, spec.cell_size / 2);
      cpu::SampleBins(region, window, spec.cells * per_cell, spec.histogram_bins,
                      &scratch->bins.bins, &scratch->bins.num_bins);
    }
  }

  // Samples the S scale windows, one feature column each, and transforms along scales.
  void ScaleSpectrum(const Frame& frame, const ScaleFilterCpu& filter, const Point2f& center,
                     const Size2f& base_size, ComplexPlane* spectrum) {
    const ScaleSpec& spec = filter.spec();
    const int s = spec.num_scales;
    const int mid = (s - 1) / 2;
    const Size patch_px = spec.patch_px + Size(2 * spec.cell_size, 2 * spec.cell_size);
    const float smallest = std::pow(spec.scale_step, static_cast<float>(-mid));
    const float largest = std::pow(spec.scale_step, static_cast<float>(mid));
    const int k = cpu::DecimationFor(base_size * smallest, spec.patch_px);
    const float grow_x = static_cast<float>(patch_px.width) / spec.patch_px.width;
    const float grow_y = static_cast<float>(patch_px.height) / spec.patch_px.height;
    const Window outer{center,
                       {base_size.width * largest * grow_x, base_size.height * largest * grow_y}};
    const std::shared_ptr<const SourceRegion> region_ptr =
        Region(frame, cpu::WindowFootprint(outer, k), k, false);
    const SourceRegion& region = *region_ptr;
    // One row per sample (contiguous writes), transposed to the filter's d x S layout below.
    // The S samples are independent: spread them over the worker threads (each writes only its
    // own rows).
    sample_rows_.Create(s, filter.feature_dim());
    cpu::ParallelFor(s, parallel_, [&](int begin, int end) {
      // Each thread's own buffers, kept across chunks and calls (a step hands out several
      // chunks per thread): no allocation on the per-frame path.
      thread_local Plane patch;
      thread_local FeatureMap features;
      for (int n = begin; n < end; ++n) {
        const float f = std::pow(spec.scale_step, static_cast<float>(n - mid));
        const Window w{center, {base_size.width * f, base_size.height * f}};
        cpu::SampleBilinear(region, w, spec.patch_px, patch_px, &patch);
        cpu::ComputeFhog(patch, spec.cell_size, &features, cpu::kScaleShareBand);
        assert(static_cast<int>(features.data.size()) == filter.feature_dim());
        std::copy(features.data.begin(), features.data.end(), sample_rows_.row(n));
      }
    });
    samples_.Create(filter.feature_dim(), s);
    for (int d = 0; d < filter.feature_dim(); ++d) {
      float* dst = samples_.row(d);
      for (int n = 0; n < s; ++n) dst[n] = sample_rows_.at(n, d);
    }
    filter.Transform(samples_, spectrum);
  }

  const bool parallel_;  // spread independent work over the worker pool
  ModelId next_id_ = 1;
  std::map<ModelId, TranslationModel> translation_;
  std::map<ModelId, ScaleFilterCpu> scale_;
  cpu::RegionCaches regions_;
  // Scratch buffers reused across calls.
  Plane samples_;
  Plane sample_rows_;
  Scratch scratch_;  // the translation steps' buffers when not spread over the pool
  std::vector<Scratch> worker_scratch_;     // per pool thread (ParallelThreadIndex) of a batch
  std::vector<FeatureMap> union_features_;  // the shared features of a batch's window groups
  Plane union_patch_;                       // their sampled patch
};

}  // namespace

std::unique_ptr<Backend> CreateCpuBackend(int threads) {
  return std::make_unique<CpuBackend>(threads != 1);
}

}  // namespace wingman::kernels
