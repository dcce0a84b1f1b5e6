#include "kernels/vulkan/backend_vulkan.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <tuple>
#include <utility>
#include <vector>

#include "kernels/cpu/histogram_cpu.h"
#include "kernels/cpu/patch_cpu.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/features_vulkan.h"
#include "kernels/vulkan/fft_vulkan.h"
#include "kernels/vulkan/response_vulkan.h"
#include "kernels/vulkan/spectral_vulkan.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"
#include "kernels/window_groups.h"

namespace wingman::kernels {
namespace {

using vulkan::Buffer;
using vulkan::VulkanContext;

constexpr int kChannels = kFeatureChannels;

std::mutex& UnhealthyMutex() {
  static std::mutex m;
  return m;
}
std::string& UnhealthyReason() {
  static std::string reason;
  return reason;
}

std::string ColourName(int num_bins) { return num_bins > 64 ? "colour" : "gray"; }

// Models of one geometry share device buffers, one slot per model, so that one dispatch can
// serve requests on many models (the correlate and update kernels index models by slot). The
// models are device-resident (Residency::kDevice): the host touches them only through
// WriteDevice / ReadDevice / CopyDevice, when a model is created, copied, read or written.
struct ModelPool {
  int slot_floats_num = 0;  // complex values per slot in `num` (channels x n)
  int n = 0;                // frequencies per channel
  int capacity = 0;
  std::vector<int> free_slots;
  // Slots released while deferred work was pending, until it runs: that work may still touch
  // them, so a new model's label there waits for it (WriteLabel).
  std::vector<int> released_pending;
  Buffer num;     // capacity x channels x n complex (device)
  Buffer den;     // capacity x n real (device)
  Buffer labels;  // capacity x n complex: each model's label spectrum (device)
  Buffer window;  // the pool's window (cells for translation, S for scale), written once (host)

  // Bytes of one slot in num, den and labels.
  std::size_t num_bytes() const {
    return sizeof(float) * 2 * static_cast<std::size_t>(slot_floats_num);
  }
  std::size_t den_bytes() const { return sizeof(float) * static_cast<std::size_t>(n); }
  std::size_t label_bytes() const { return 2 * den_bytes(); }
};

struct TranslationModel {
  TranslationSpec spec;
  int pool = 0;
  int slot = 0;
  bool trained = false;
  std::optional<cpu::HistogramModelCpu> histogram;
};

struct ScaleModel {
  ScaleSpec spec;
  int dim = 0;  // feature values per scale sample
  int pool = 0;
  int slot = 0;
  bool trained = false;
};

// Scratch buffers of one group of requests recorded into a submission. What the host writes
// (parameters) or reads (results) every call is mapped host memory; what only shaders touch is
// device memory (Residency::kDevice, Ensure's argument).
// The buffers of one shared-feature union (kernels/window_groups.h): its sampling parameters,
// its patch, fHOG scratch and real 32-channel map, and its members' crop parameters.
struct UnionBuffers {
  Buffer sample_params;  // host
  Buffer patch;          // device
  Buffer scratch;        // device
  Buffer features;       // device
  Buffer crop_params;    // host
};

struct Workspace {
  std::vector<UnionBuffers> unions;
  Buffer sample_params;      // host
  Buffer patches;            // device
  Buffer fhog_scratch;       // device
  Buffer packed;             // device; translation: features as channel pairs, then their FFT
  Buffer features;           // device; translation: complex spectra; scale: real samples
  Buffer spectra;            // device; scale: R x d x S complex
  Buffer responses;          // device (downloaded for a want_response request)
  Buffer scale_responses;    // host
  Buffer request_params;     // host
  Buffer peak_params;        // host
  Buffer follow_requests;    // host; scale at a translation peak: vulkan::FollowRequest
  Buffer follow_candidates;  // host; and their vulkan::FollowCandidate
  Buffer results;            // host
};

// What one call recorded into the submission under way owns: its workspaces, the gray source
// regions it staged and its histogram responses. The host writes them before the submission
// runs, so each call recorded into it has its own set; a deferred update's set stays as it was
// written until the update runs with a later call (VulkanBackendOptions::defer_updates).
struct CallBuffers {
  std::vector<Workspace> workspaces;
  Buffer regions;     // host
  Buffer histograms;  // host
};

// Adds the time of its scope to *total_ms.
class ScopeTimer {
 public:
  explicit ScopeTimer(double* total_ms)
      : total_ms_(total_ms), start_(std::chrono::steady_clock::now()) {}
  ~ScopeTimer() {
    *total_ms_ +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }
  ScopeTimer(const ScopeTimer&) = delete;
  ScopeTimer& operator=(const ScopeTimer&) = delete;

 private:
  double* total_ms_;
  std::chrono::steady_clock::time_point start_;
};

class VulkanBackend final : public Backend, public VulkanBackendInfo {
 public:
  static Result<std::unique_ptr<VulkanBackend>> Create(const VulkanBackendOptions& options) {
    vulkan::VulkanContextOptions copts;
    copts.device_index = options.device_index;
    copts.validation = options.validation;
    copts.force_staging = options.force_staging;
    auto context = VulkanContext::Create(copts);
    if (!context.ok()) return context.status();
    std::unique_ptr<VulkanBackend> b(new VulkanBackend(*std::move(context)));
    if (auto s = b->Init(options); !s.ok()) return s;
    return b;
  }

  ~VulkanBackend() override {
    // Kernels, buffers and the recorder go before the context they were made from.
    pools_.clear();
    scale_pools_.clear();
    // Deferred work not yet submitted is dropped with the models it would have updated.
    calls_.clear();
    recorder_.reset();
    spectral_.reset();
    fft_.reset();
    features_.reset();
    response_.reset();
  }

  // ------------------------------------------------------------------ VulkanBackendInfo
  std::string device_name() const override { return context_->device_name(); }
  bool is_cpu_device() const override {
    return context_->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  }
  int validation_error_count() const override { return context_->validation_error_count(); }
  int last_dispatch_count() const override { return recorder_->last_dispatch_count(); }
  int last_translation_samples() const override { return last_translation_samples_; }
  int submission_count() const override { return submissions_; }
  int deferred_call_count() const override { return deferred_total_; }
  std::uint64_t descriptor_sets_allocated() const override { return recorder_->sets_allocated(); }
  std::string last_timings() const override {
    std::string out;
    for (const auto& t : recorder_->timings()) {
      out += Concat(out.empty() ? "" : "; ", t.label, " ", t.milliseconds);
    }
    return out;
  }
  VulkanHostTimes TakeHostTimes() override { return std::exchange(host_times_, {}); }
  BackendProfile TakeProfile() override {
    BackendProfile p;
    p.measured = profiling_;
    std::map<std::string, size_t> index;
    for (const vulkan::DispatchTiming& t : TakeDispatchTimings()) {
      auto [it, fresh] = index.try_emplace(t.label, p.kernels.size());
      if (fresh) p.kernels.push_back({t.label, 0, 0.0});
      BackendProfile::Kernel& k = p.kernels[it->second];
      ++k.dispatches;
      k.device_ms += t.milliseconds;
    }
    const VulkanHostTimes host = TakeHostTimes();
    p.calls = host.calls;
    p.host_prepare_ms = host.prepare_ms;
    p.host_submit_wait_ms = host.submit_wait_ms;
    return p;
  }
  std::vector<vulkan::DispatchTiming> TakeDispatchTimings() override {
    std::vector<vulkan::DispatchTiming> out;
    out.swap(kept_timings_);
    return out;
  }
  void InjectDeviceLossForTesting() override { inject_loss_ = true; }

  // ------------------------------------------------------------------ Backend
  std::string_view name() const override { return "vulkan"; }
  void FrameDone(std::uint64_t frame_id) override { regions_.Done(frame_id); }

  Result<ModelId> CreateTranslationModel(const TranslationSpec& spec) override {
    if (!broken_.ok()) return broken_;
    if (spec.cell_size < 1 || spec.cells.width < 4 || spec.cells.height < 4) {
      return InvalidArgumentError("translation model needs >= 4x4 cells and cell_size >= 1");
    }
    if (!fft_->Supports(spec.cells.width) || !fft_->Supports(spec.cells.height)) {
      return InvalidArgumentError(
          Concat("translation grid ", spec.cells.width, "x", spec.cells.height,
                 " is not 2,3,5-smooth or exceeds the device FFT length ", fft_->max_length()));
    }
    if (!(spec.label_sigma > 0.f) || !(spec.lambda > 0.f) || spec.psr_exclusion < 0) {
      return InvalidArgumentError("label_sigma and lambda must be > 0, psr_exclusion >= 0");
    }
    if (spec.histogram_weight < 0.f || spec.histogram_weight > 1.f) {
      return InvalidArgumentError("histogram_weight must be in [0, 1]");
    }
    TranslationModel model;
    model.spec = spec;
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
    const int n = spec.cells.area();
    const PoolKey key{spec.cells.width, spec.cells.height, spec.cell_size, 0};
    auto [it, inserted] = pool_index_.try_emplace(key, static_cast<int>(pools_.size()));
    if (inserted) {
      pools_.emplace_back();
      ModelPool& pool = pools_.back();
      pool.n = n;
      pool.slot_floats_num = kChannels * n;
      auto window = context_->CreateBuffer(sizeof(float) * n);
      if (!window.ok()) return Fail(window.status());
      pool.window = *std::move(window);
      const std::vector<float> wy = cpu::HannWindow(spec.cells.height);
      const std::vector<float> wx = cpu::HannWindow(spec.cells.width);
      float* w = pool.window.as<float>().data();
      for (int y = 0; y < spec.cells.height; ++y) {
        for (int x = 0; x < spec.cells.width; ++x) w[y * spec.cells.width + x] = wy[y] * wx[x];
      }
    }
    model.pool = it->second;
    auto slot = AcquireSlot(&pools_[model.pool]);
    if (!slot.ok()) return slot.status();
    model.slot = *slot;
    // The label spectrum of this model into its slot.
    const ComplexPlane label = cpu::GaussianLabelSpectrum2D(spec.cells, spec.label_sigma);
    if (auto s = WriteLabel(pools_[model.pool], model.slot, label); !s.ok()) return s;
    const ModelId id = next_id_++;
    translation_.emplace(id, std::move(model));
    return id;
  }

  Result<ModelId> CreateScaleModel(const ScaleSpec& spec) override {
    if (!broken_.ok()) return broken_;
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
    ScaleModel model;
    model.spec = spec;
    model.dim = (spec.patch_px.width / spec.cell_size) * (spec.patch_px.height / spec.cell_size) *
                kChannels;
    const int s = spec.num_scales;
    const PoolKey key{spec.patch_px.width, spec.patch_px.height, spec.cell_size, s};
    auto [it, inserted] = scale_pool_index_.try_emplace(key, static_cast<int>(scale_pools_.size()));
    if (inserted) {
      scale_pools_.emplace_back();
      ModelPool& pool = scale_pools_.back();
      pool.n = s;
      pool.slot_floats_num = model.dim * s;
      auto window = context_->CreateBuffer(sizeof(float) * s);
      if (!window.ok()) return Fail(window.status());
      pool.window = *std::move(window);
      const std::vector<float> w = cpu::ScaleHannWindow(s);
      std::copy(w.begin(), w.end(), pool.window.as<float>().data());
    }
    model.pool = it->second;
    auto slot = AcquireSlot(&scale_pools_[model.pool]);
    if (!slot.ok()) return slot.status();
    model.slot = *slot;
    const ComplexPlane label = cpu::GaussianLabelSpectrum1D(s, spec.label_sigma);
    if (auto st = WriteLabel(scale_pools_[model.pool], model.slot, label); !st.ok()) return st;
    const ModelId id = next_id_++;
    scale_.emplace(id, std::move(model));
    return id;
  }

  Status ReleaseModel(ModelId model) override {
    const auto release = [&](ModelPool* pool, int slot) {
      pool->free_slots.push_back(slot);
      if (deferred_calls_ > 0) pool->released_pending.push_back(slot);
    };
    if (auto it = translation_.find(model); it != translation_.end()) {
      release(&pools_[it->second.pool], it->second.slot);
      translation_.erase(it);
      return OkStatus();
    }
    if (auto it = scale_.find(model); it != scale_.end()) {
      release(&scale_pools_[it->second.pool], it->second.slot);
      scale_.erase(it);
      return OkStatus();
    }
    return NotFoundError(Concat("no model ", model));
  }

  Status CopyModel(ModelId from, ModelId to) override {
    if (!broken_.ok()) return broken_;
    if (auto f = translation_.find(from), t = translation_.find(to);
        f != translation_.end() && t != translation_.end()) {
      if (f->second.spec.cells != t->second.spec.cells) {
        return InvalidArgumentError("CopyModel: translation models differ in size");
      }
      if (auto s = CopySlot(pools_[f->second.pool], f->second.slot, t->second.slot); !s.ok()) {
        return s;
      }
      const int slot = t->second.slot;
      t->second = f->second;
      t->second.slot = slot;
      return OkStatus();
    }
    if (auto f = scale_.find(from), t = scale_.find(to); f != scale_.end() && t != scale_.end()) {
      if (f->second.dim != t->second.dim ||
          f->second.spec.num_scales != t->second.spec.num_scales) {
        return InvalidArgumentError("CopyModel: scale models differ in size");
      }
      if (auto s = CopySlot(scale_pools_[f->second.pool], f->second.slot, t->second.slot);
          !s.ok()) {
        return s;
      }
      const int slot = t->second.slot;
      t->second = f->second;
      t->second.slot = slot;
      return OkStatus();
    }
    return NotFoundError(Concat("CopyModel: no pair of models ", from, ", ", to));
  }

  // Every call waits for its submission, so a model's slot is read and written between calls: one
  // transfer of its numerators and one of its denominator (the CPU filter's layout: a slot holds
  // the channels' spectra one after the other, each row-major).
  Status ReadTranslationFilter(ModelId model, TranslationFilterState* state) override {
    if (!broken_.ok()) return broken_;
    auto it = translation_.find(model);
    if (it == translation_.end()) {
      return NotFoundError(Concat("no translation model ", model));
    }
    if (!it->second.trained) {
      return FailedPreconditionError(Concat("translation model ", model, " is untrained"));
    }
    const ModelPool& pool = pools_[it->second.pool];
    const Size cells = it->second.spec.cells;
    const std::size_t n = static_cast<std::size_t>(pool.n);
    const int slot = it->second.slot;
    std::vector<float> a(pool.num_bytes() / sizeof(float));
    if (auto s = ReadDevice(pool.num, pool.num_bytes() * slot, a.data(), pool.num_bytes());
        !s.ok()) {
      return s;
    }
    Plane b(cells);
    if (auto s = ReadDevice(pool.den, pool.den_bytes() * slot, b.data(), pool.den_bytes());
        !s.ok()) {
      return s;
    }
    state->numerators.assign(kChannels, ComplexPlane(cells));
    for (int c = 0; c < kChannels; ++c) {
      const auto* values = reinterpret_cast<const std::complex<float>*>(a.data() + 2 * n * c);
      std::copy(values, values + n, state->numerators[c].data());
    }
    state->denominator = std::move(b);
    return OkStatus();
  }

  Status WriteTranslationFilter(ModelId model, const TranslationFilterState& state) override {
    if (!broken_.ok()) return broken_;
    auto it = translation_.find(model);
    if (it == translation_.end()) {
      return NotFoundError(Concat("no translation model ", model));
    }
    if (auto s = CheckFilterState(it->second.spec, state); !s.ok()) return s;
    const ModelPool& pool = pools_[it->second.pool];
    const std::size_t n = static_cast<std::size_t>(pool.n);
    const int slot = it->second.slot;
    std::vector<float> a(pool.num_bytes() / sizeof(float));
    for (int c = 0; c < kChannels; ++c) {
      std::memcpy(a.data() + 2 * n * c, state.numerators[c].data(), sizeof(float) * 2 * n);
    }
    if (auto s = WriteDevice(pool.num, pool.num_bytes() * slot, a.data(), pool.num_bytes());
        !s.ok()) {
      return s;
    }
    if (auto s = WriteDevice(pool.den, pool.den_bytes() * slot, state.denominator.data(),
                             pool.den_bytes());
        !s.ok()) {
      return s;
    }
    it->second.trained = true;
    return OkStatus();
  }

  // One frame is a batch of one frame (DetectTranslationFrames and the others below).
  Status DetectTranslation(const Frame& frame, Span<const TranslationDetectRequest> requests,
                           std::vector<TranslationDetectResult>* out) override {
    const FrameRequests<TranslationDetectRequest> one{frame, requests};
    std::vector<FrameResults<TranslationDetectResult>> results;
    DetectTranslationFrames(Span<const decltype(one)>(&one, 1), &results);
    *out = std::move(results[0].results);
    return results[0].status;
  }
  Status UpdateTranslation(const Frame& frame,
                           Span<const TranslationUpdateRequest> requests) override {
    const FrameRequests<TranslationUpdateRequest> one{frame, requests};
    std::vector<Status> status;
    UpdateTranslationFrames(Span<const decltype(one)>(&one, 1), &status);
    return status[0];
  }
  Status DetectScale(const Frame& frame, Span<const ScaleDetectRequest> requests,
                     std::vector<ScaleDetectResult>* out) override {
    const FrameRequests<ScaleDetectRequest> one{frame, requests};
    std::vector<FrameResults<ScaleDetectResult>> results;
    DetectScaleFrames(Span<const decltype(one)>(&one, 1), &results);
    *out = std::move(results[0].results);
    return results[0].status;
  }
  Status UpdateScale(const Frame& frame, Span<const ScaleUpdateRequest> requests) override {
    const FrameRequests<ScaleUpdateRequest> one{frame, requests};
    std::vector<Status> status;
    UpdateScaleFrames(Span<const decltype(one)>(&one, 1), &status);
    return status[0];
  }

  // Translation, then scale at the peak found, in one submission: the device picks the best
  // translation result and centres the scale windows on it (shaders/scale_follow.comp), from a
  // source region that covers every center the translation can give. A frame whose translation
  // requests are on models of different pools (their results in separate buffers) takes the
  // default's two submissions.
  Status DetectTranslationAndScale(const Frame& frame,
                                   Span<const TranslationDetectRequest> translation,
                                   const ScaleAtPeakRequest& scale,
                                   std::vector<TranslationDetectResult>* translation_out,
                                   ScaleDetectResult* scale_out) override {
    const TranslationAndScaleRequests work{frame, translation, scale};
    std::vector<TranslationAndScaleResults> out;
    DetectTranslationAndScaleFrames({&work, 1}, &out);
    if (!out[0].status.ok()) return out[0].status;
    *translation_out = std::move(out[0].translation);
    *scale_out = std::move(out[0].scale);
    return OkStatus();
  }

  // Several frames (cameras sharing the backend): every valid frame's translation and scale at
  // its peak in one submission.
  void DetectTranslationAndScaleFrames(Span<const TranslationAndScaleRequests> batch,
                                       std::vector<TranslationAndScaleResults>* out) override {
    out->assign(batch.size(), {});
    std::vector<TranslationAndScaleRequests> joint;
    std::vector<size_t> joint_of;
    std::vector<Status> checked;  // of the joint frames, checked once
    for (size_t f = 0; f < batch.size(); ++f) {
      const TranslationAndScaleRequests& work = batch[f];
      Status check = CheckTranslationAndScale(work);
      if (broken_.ok() && check.ok() && !OnePool(work.translation)) {
        TranslationAndScaleResults& r = (*out)[f];
        r.status = Backend::DetectTranslationAndScale(work.frame, work.translation, work.scale,
                                                      &r.translation, &r.scale);
        if (!r.status.ok()) r = {r.status, {}, {}};
        continue;
      }
      joint.push_back(work);
      joint_of.push_back(f);
      checked.push_back(std::move(check));
    }
    std::vector<TranslationAndScaleResults> results(joint.size());
    const std::vector<Status> status = RunFrames(
        Span<const TranslationAndScaleRequests>(joint),
        [&](const TranslationAndScaleRequests& work) { return checked[&work - joint.data()]; },
        [&](const std::vector<int>& frames) {
          return RunDetectTranslationAndScale(joint, frames, &results);
        });
    for (size_t j = 0; j < joint.size(); ++j) {
      TranslationAndScaleResults& r = (*out)[joint_of[j]];
      r = std::move(results[j]);
      r.status = status[j];
      if (!r.status.ok()) r = {r.status, {}, {}};
    }
  }

  // Each frame's status into its results; a failed frame has none.
  template <typename Result>
  static void AttachStatuses(const std::vector<Status>& status,
                             std::vector<FrameResults<Result>>* out) {
    for (size_t f = 0; f < status.size(); ++f) {
      (*out)[f].status = status[f];
      if (!status[f].ok()) (*out)[f].results.clear();
    }
  }

  // Several frames: every valid frame's requests go into one submission.
  void DetectTranslationFrames(Span<const FrameRequests<TranslationDetectRequest>> batch,
                               std::vector<FrameResults<TranslationDetectResult>>* out) override {
    out->assign(batch.size(), {});
    const std::vector<Status> status = RunFrames(
        batch,
        [&](const FrameRequests<TranslationDetectRequest>& work) {
          return CheckTranslationRequests(work);
        },
        [&](const std::vector<int>& frames) { return RunDetectTranslation(batch, frames, out); });
    AttachStatuses(status, out);
  }
  void UpdateTranslationFrames(Span<const FrameRequests<TranslationUpdateRequest>> batch,
                               std::vector<Status>* out) override {
    *out = RunFrames(
        batch,
        [&](const FrameRequests<TranslationUpdateRequest>& work) {
          return CheckTranslationRequests(work);
        },
        [&](const std::vector<int>& frames) { return RunUpdateTranslation(batch, frames); });
  }
  void DetectScaleFrames(Span<const FrameRequests<ScaleDetectRequest>> batch,
                         std::vector<FrameResults<ScaleDetectResult>>* out) override {
    out->assign(batch.size(), {});
    const std::vector<Status> status = RunFrames(
        batch,
        [&](const FrameRequests<ScaleDetectRequest>& work) { return CheckScaleRequests(work); },
        [&](const std::vector<int>& frames) { return RunDetectScale(batch, frames, out); });
    AttachStatuses(status, out);
  }
  void UpdateScaleFrames(Span<const FrameRequests<ScaleUpdateRequest>> batch,
                         std::vector<Status>* out) override {
    *out = RunFrames(
        batch,
        [&](const FrameRequests<ScaleUpdateRequest>& work) {
          return CheckScaleRequests(work);
        },
        [&](const std::vector<int>& frames) { return RunUpdateScale(batch, frames); });
  }

 private:
  // One translation request's host-side preparation.
  struct TranslationSample {
    vulkan::SampleParams params;  // where its own patch is sampled (a window on its own)
    int shared = -1;              // else: its union (index into the call's SharedUnion list)
    Point first_cell;             // and its top-left cell there
    int follows = -1;             // or: the request on the same window whose spectra it takes
    cpu::BinMap bins;            // histogram bins (models with a histogram)
    Plane histogram_response;    // detect: the histogram response (cells), merged later
    std::uint32_t histogram_offset = 0;
  };
  struct ScaleWindowSet {
    Point2f center;
    Size2f base_size;
    // A center the device finds (ScaleFollow::reach): the region covers the windows at every
    // center in it.
    std::optional<Window> reach = std::nullopt;
  };
  // A scale detection whose center the device finds at the peak of a translation detection
  // recorded before it in the same submission (shaders/scale_follow.comp).
  struct ScaleFollow {
    vulkan::FollowRequest request;  // the clamp bounds (the indices are filled when recorded)
    std::vector<vulkan::FollowCandidate> candidates;  // its translation requests, in order
    const Buffer* peaks = nullptr;                    // their PeakResults
    std::uint32_t peak_slots = 0;
    Window reach;  // where the center can fall (ScaleCenterReach)
  };
  using ReadBack = std::function<Status()>;
  // Windows of one model on a common grid of cells (a block search), as on the CPU backend:
  // the union patch is sampled and its fHOG computed once; each member crops its cells.
  struct SharedUnion {
    const TranslationModel* model = nullptr;
    Window window;                // frame px
    Size cells;                   // the union's cells
    vulkan::SampleParams params;  // the union patch's sampling (PrepareTranslation)
    std::vector<int> members;     // request indices, ascending
    std::vector<Point> first_cell;  // per member: its top-left cell in the union
  };
  // Requests recorded together: same pool, in request order.
  struct Group {
    int pool = 0;
    std::vector<int> requests;
  };

  explicit VulkanBackend(std::unique_ptr<VulkanContext> context) : context_(std::move(context)) {}

  // The requests of a call over several frames, flattened in frame order: request i is on
  // frames[frame_of[i]]. Results map back through `slot` (frame, index in the frame).
  template <typename Request>
  struct Flat {
    std::vector<const Frame*> frames;
    std::vector<int> frame_of;
    std::vector<const Request*> requests;
    std::vector<std::pair<int, int>> slot;
  };
  template <typename Request>
  static Flat<Request> Flatten(Span<const FrameRequests<Request>> batch,
                               const std::vector<int>& frames) {
    Flat<Request> flat;
    for (int f : frames) {
      const int index = static_cast<int>(flat.frames.size());
      flat.frames.push_back(&batch[f].frame);
      for (size_t i = 0; i < batch[f].requests.size(); ++i) {
        flat.frame_of.push_back(index);
        flat.requests.push_back(&batch[f].requests[i]);
        flat.slot.push_back({f, static_cast<int>(i)});
      }
    }
    return flat;
  }

  // The frames of `batch` whose requests pass `check` run together (`run` over their indices:
  // one submission); the others get their check's error. If the joint run fails on the host
  // without breaking the backend (one frame's colour model on a gray frame), each frame runs
  // on its own, so that only its own frame fails.
  template <typename Work, typename Check, typename Run>
  std::vector<Status> RunFrames(Span<const Work> batch, Check check, Run run) {
    std::vector<Status> status(batch.size(), broken_);
    if (!broken_.ok()) return status;
    std::vector<int> valid;
    for (size_t f = 0; f < batch.size(); ++f) {
      status[f] = check(batch[f]);
      if (status[f].ok()) valid.push_back(static_cast<int>(f));
    }
    if (valid.empty()) return status;
    const Status joint = run(valid);
    if (joint.ok() || !broken_.ok() || valid.size() == 1) {
      for (int f : valid) status[f] = joint;
      return status;
    }
    for (int f : valid) status[f] = broken_.ok() ? run({f}) : broken_;
    return status;
  }

  Status CheckTranslationRequests(const FrameRequests<TranslationDetectRequest>& work) const {
    if (auto s = CheckFrame(work.frame); !s.ok()) return s;
    for (const auto& req : work.requests) {
      auto it = translation_.find(req.model);
      if (it == translation_.end()) {
        return NotFoundError(Concat("no translation model ", req.model));
      }
      if (!it->second.trained) {
        return FailedPreconditionError(Concat("translation model ", req.model, " is untrained"));
      }
      if (auto s = CheckWindow(req.window); !s.ok()) return s;
    }
    return OkStatus();
  }
  Status CheckTranslationRequests(const FrameRequests<TranslationUpdateRequest>& work) const {
    if (auto s = CheckFrame(work.frame); !s.ok()) return s;
    for (const auto& req : work.requests) {
      if (translation_.find(req.model) == translation_.end()) {
        return NotFoundError(Concat("no translation model ", req.model));
      }
      if (auto s = CheckWindow(req.window); !s.ok()) return s;
      if (auto s = CheckLearningRate(req.learning_rate); !s.ok()) return s;
      if (auto s = CheckRateScale(req.histogram_rate_scale); !s.ok()) return s;
    }
    return OkStatus();
  }
  Status CheckScaleRequests(const FrameRequests<ScaleDetectRequest>& work) const {
    if (auto s = CheckFrame(work.frame); !s.ok()) return s;
    for (const auto& req : work.requests) {
      auto it = scale_.find(req.model);
      if (it == scale_.end()) {
        return NotFoundError(Concat("no scale model ", req.model));
      }
      if (!it->second.trained) {
        return FailedPreconditionError(Concat("scale model ", req.model, " is untrained"));
      }
      if (auto s = CheckWindow({req.center, req.base_size}); !s.ok()) return s;
    }
    return OkStatus();
  }
  Status CheckScaleRequests(const FrameRequests<ScaleUpdateRequest>& work) const {
    if (auto s = CheckFrame(work.frame); !s.ok()) return s;
    for (const auto& req : work.requests) {
      if (scale_.find(req.model) == scale_.end()) {
        return NotFoundError(Concat("no scale model ", req.model));
      }
      if (auto s = CheckWindow({req.center, req.base_size}); !s.ok()) return s;
      if (auto s = CheckLearningRate(req.learning_rate); !s.ok()) return s;
    }
    return OkStatus();
  }

  // The steps over the checked frames `frames` of `batch`, recorded into one submission.
  Status RunDetectTranslation(Span<const FrameRequests<TranslationDetectRequest>> batch,
                              const std::vector<int>& frames,
                              std::vector<FrameResults<TranslationDetectResult>>* out) {
    ReadBack read;
    if (auto s = RecordDetectTranslation(batch, frames, out, &read); !s.ok()) return s;
    if (auto s = Submit(); !s.ok()) return s;
    return read();
  }

  // Where a translation request's PeakResult is written: its group's results buffer (the
  // workspace of that index in the call's buffers), at `slot`.
  struct PeakSlot {
    int group = 0;
    int slot = 0;
  };

  Status CheckTranslationAndScale(const TranslationAndScaleRequests& work) const {
    if (auto s = CheckScaleAtPeak(work.translation, work.scale); !s.ok()) return s;
    if (auto s = CheckTranslationRequests({work.frame, work.translation}); !s.ok()) return s;
    const ScaleDetectRequest at{work.scale.model, work.scale.center_min, work.scale.base_size};
    return CheckScaleRequests({work.frame, {&at, 1}});
  }
  // Whether the models of `translation` (valid ids) share one pool, so that their results are in
  // one buffer for scale_follow.comp.
  bool OnePool(Span<const TranslationDetectRequest> translation) const {
    const int pool = translation_.at(translation[0].model).pool;
    return std::all_of(translation.begin(), translation.end(),
                       [&](const auto& r) { return translation_.at(r.model).pool == pool; });
  }

  // The frames' translation detections, then their scale detections centred on the device at
  // the translation peaks, in one submission. The host prepares each frame's scale windows at
  // the middle of where they can be, from the region that covers them all (ScaleCenterReach);
  // sampling rounds the same in any covering region (cpu::SampleBilinear), so the results are
  // those of the two calls.
  Status RunDetectTranslationAndScale(Span<const TranslationAndScaleRequests> batch,
                                      const std::vector<int>& frames,
                                      std::vector<TranslationAndScaleResults>* out) {
    std::vector<FrameRequests<TranslationDetectRequest>> tbatch;
    std::vector<ScaleDetectRequest> sreqs(batch.size());
    std::vector<FrameRequests<ScaleDetectRequest>> sbatch;
    for (size_t f = 0; f < batch.size(); ++f) {
      tbatch.push_back({batch[f].frame, batch[f].translation});
      sbatch.push_back({batch[f].frame, {&sreqs[f], 1}});
    }
    std::vector<ScaleFollow> follows(batch.size());
    for (int f : frames) {
      const TranslationAndScaleRequests& work = batch[f];
      ScaleFollow& follow = follows[f];
      std::vector<Size> grids;
      for (const TranslationDetectRequest& r : work.translation) {
        const Size cells = translation_.at(r.model).spec.cells;
        grids.push_back(cells);
        vulkan::FollowCandidate c;
        c.center_x = r.window.center.x;
        c.center_y = r.window.center.y;
        c.px_per_cell_x = r.window.size.width / static_cast<float>(cells.width);
        c.px_per_cell_y = r.window.size.height / static_cast<float>(cells.height);
        follow.candidates.push_back(c);
      }
      follow.reach = ScaleCenterReach(work.translation, grids, work.scale);
      follow.request.center_min_x = work.scale.center_min.x;
      follow.request.center_min_y = work.scale.center_min.y;
      follow.request.center_max_x = work.scale.center_max.x;
      follow.request.center_max_y = work.scale.center_max.y;
      sreqs[f] = {work.scale.model, follow.reach.center, work.scale.base_size};
    }

    std::vector<FrameResults<TranslationDetectResult>> tres(batch.size());
    std::vector<FrameResults<ScaleDetectResult>> sres(batch.size());
    ReadBack read_translation, read_scale;
    std::vector<PeakSlot> slots;
    if (auto s = RecordDetectTranslation(tbatch, frames, &tres, &read_translation, &slots);
        !s.ok()) {
      return s;
    }
    // Each scale request (one per frame, in flat order) follows its frame's requests, whose
    // results are in one group's buffer (OnePool).
    std::vector<int> group_size;
    for (const PeakSlot& p : slots) {
      if (static_cast<int>(group_size.size()) <= p.group) group_size.resize(p.group + 1, 0);
      ++group_size[p.group];
    }
    std::vector<ScaleFollow> flat_follows;
    std::size_t t = 0;
    for (int f : frames) {
      ScaleFollow& follow = follows[f];
      const int group = slots[t].group;
      for (vulkan::FollowCandidate& c : follow.candidates) c.slot = slots[t++].slot;
      follow.peaks = &Call().workspaces[group].results;
      follow.peak_slots = static_cast<std::uint32_t>(group_size[group]);
      flat_follows.push_back(std::move(follow));
    }
    // The translation's buffers stay as written; the scale is recorded after it, on its own.
    ++deferred_calls_;
    if (auto s = RecordDetectScale(sbatch, frames, &sres, &flat_follows, &read_scale); !s.ok()) {
      return s;
    }
    if (auto s = Submit(); !s.ok()) return s;
    if (auto s = read_translation(); !s.ok()) return s;
    if (auto s = read_scale(); !s.ok()) return s;
    for (int f : frames) {
      (*out)[f].translation = std::move(tres[f].results);
      (*out)[f].scale = std::move(sres[f].results[0]);
    }
    return OkStatus();
  }

  // Records a translation detection into the submission under way; `read` fills `out` once it
  // has run. `slots` (if given) gets each request's PeakSlot, in flat request order.
  Status RecordDetectTranslation(Span<const FrameRequests<TranslationDetectRequest>> batch,
                                 const std::vector<int>& frames,
                                 std::vector<FrameResults<TranslationDetectResult>>* out,
                                 ReadBack* read, std::vector<PeakSlot>* slots = nullptr) {
    if (auto s = BeginCall(); !s.ok()) return s;
    const Flat<TranslationDetectRequest> flat = Flatten(batch, frames);
    for (int f : frames) (*out)[f].results.assign(batch[f].requests.size(), {});
    std::vector<const TranslationModel*> models;
    std::vector<Window> windows;
    for (const TranslationDetectRequest* req : flat.requests) {
      models.push_back(&translation_.at(req->model));
      windows.push_back(req->window);
    }
    std::vector<SharedUnion> unions = FindSharedUnions(models, windows, flat.frame_of);
    std::vector<TranslationSample> samples;
    if (auto s = PrepareTranslation(flat.frames, flat.frame_of, models, windows,
                                    /*want_histogram_response=*/true, &samples, &unions);
        !s.ok()) {
      return s;
    }
    std::vector<Group> groups = GroupByPool(models, /*distinct_models=*/false);
    if (auto s = EnsureWorkspaces(groups.size()); !s.ok()) return s;
    for (size_t g = 0; g < groups.size(); ++g) {
      OrderGroup(models, windows, flat.frame_of, &groups[g], &samples);
      if (auto s = RecordTranslationFeatures(groups[g], models, samples, unions, &Ws(g));
          !s.ok()) {
        return s;
      }
      if (auto s = RecordDetect(groups[g], models, samples, &Ws(g)); !s.ok()) return s;
    }
    if (slots != nullptr) {
      slots->assign(flat.requests.size(), {});
      for (size_t g = 0; g < groups.size(); ++g) {
        for (size_t j = 0; j < groups[g].requests.size(); ++j) {
          (*slots)[groups[g].requests[j]] = {static_cast<int>(g), static_cast<int>(j)};
        }
      }
    }
    *read = [this, flat, models, samples = std::move(samples), groups = std::move(groups),
             buffers = &Call(), out]() -> Status {
      return ReadDetectTranslation(flat, models, samples, groups, *buffers, out);
    };
    return OkStatus();
  }

  Status ReadDetectTranslation(const Flat<TranslationDetectRequest>& flat,
                               const std::vector<const TranslationModel*>& models,
                               const std::vector<TranslationSample>& samples,
                               const std::vector<Group>& groups, const CallBuffers& buffers,
                               std::vector<FrameResults<TranslationDetectResult>>* out) {
    const auto result = [&](int i) -> TranslationDetectResult& {
      return (*out)[flat.slot[i].first].results[flat.slot[i].second];
    };
    for (size_t g = 0; g < groups.size(); ++g) {
      const Group& group = groups[g];
      const Workspace& ws = buffers.workspaces[g];
      const auto results = ws.results.as<vulkan::PeakResult>();
      std::vector<float> maps;  // the group's response maps, read when a request wants one
      for (size_t j = 0; j < group.requests.size(); ++j) {
        const int i = group.requests[j];
        const vulkan::PeakResult& p = results[j];
        TranslationDetectResult& r = result(i);
        r.shift_cells = {p.shift_x, p.shift_y};
        r.shift_px = ShiftToFramePx(r.shift_cells, flat.requests[i]->window, models[i]->spec.cells);
        r.peak = p.value;
        r.psr = p.psr;
        r.apce = p.apce;
        if (flat.requests[i]->want_response) {
          const TranslationSpec& spec = models[i]->spec;
          const int n = spec.cells.area();
          if (maps.empty()) {
            maps.resize(2 * static_cast<size_t>(n) * group.requests.size());
            if (auto s = ReadDevice(ws.responses, 0, maps.data(), sizeof(float) * maps.size());
                !s.ok()) {
              return s;
            }
          }
          Plane response(spec.cells);
          const float* g_data = maps.data() + 2 * static_cast<size_t>(n) * j;
          float* dst = response.data();
          for (int k = 0; k < n; ++k) dst[k] = g_data[2 * k];
          if (!samples[i].histogram_response.empty()) {
            cpu::MergeResponses(spec.histogram_weight, samples[i].histogram_response, &response);
          }
          r.response = CenterZeroShift(response);
        }
      }
    }
    return OkStatus();
  }

  Status RunUpdateTranslation(Span<const FrameRequests<TranslationUpdateRequest>> batch,
                              const std::vector<int>& frames) {
    if (auto s = BeginCall(); !s.ok()) return s;
    const Flat<TranslationUpdateRequest> flat = Flatten(batch, frames);
    std::vector<const TranslationModel*> models;
    std::vector<Window> windows;
    for (const TranslationUpdateRequest* req : flat.requests) {
      models.push_back(&translation_.at(req->model));
      windows.push_back(req->window);
    }
    std::vector<TranslationSample> samples;
    if (auto s = PrepareTranslation(flat.frames, flat.frame_of, models, windows,
                                    /*want_histogram_response=*/false, &samples);
        !s.ok()) {
      return s;
    }
    // The update kernel writes each model once per dispatch: a model named twice in one call
    // goes to a later group, recorded after (the recorder orders the two writes).
    std::vector<Group> groups = GroupByPool(models, /*distinct_models=*/true);
    if (auto s = EnsureWorkspaces(groups.size()); !s.ok()) return s;
    for (size_t g = 0; g < groups.size(); ++g) {
      Workspace& ws = Ws(g);
      OrderGroup(models, windows, flat.frame_of, &groups[g], &samples);
      const Group& group = groups[g];
      if (auto s = RecordTranslationFeatures(group, models, samples, {}, &ws); !s.ok()) return s;
      ModelPool& pool = pools_[group.pool];
      if (auto s = Ensure(&ws.request_params, sizeof(vulkan::UpdateRequest) * group.requests.size());
          !s.ok()) {
        return s;
      }
      auto params = ws.request_params.as<vulkan::UpdateRequest>();
      for (size_t j = 0; j < group.requests.size(); ++j) {
        const int i = group.requests[j];
        const TranslationUpdateRequest& req = *flat.requests[i];
        TranslationModel& model = translation_.at(req.model);
        params[j].model = static_cast<std::uint32_t>(model.slot);
        params[j].label = static_cast<std::uint32_t>(model.slot);
        // An untrained model is replaced (rate 1), as on the CPU.
        params[j].learning_rate = model.trained ? req.learning_rate : 1.f;
        params[j].sample = SampleOf(group, samples, j);
        model.trained = true;
      }
      vulkan::UpdateArgs args;
      args.n = static_cast<std::uint32_t>(pool.n);
      args.channels = kChannels;
      args.requests = static_cast<std::uint32_t>(group.requests.size());
      args.models = static_cast<std::uint32_t>(pool.capacity);
      args.labels = static_cast<std::uint32_t>(pool.capacity);
      args.samples = &ws.features;
      args.label_spectra = &pool.labels;
      args.request_params = &ws.request_params;
      args.numerators = &pool.num;
      args.denominators = &pool.den;
      if (auto s = spectral_->RecordUpdate(recorder_.get(), args); !s.ok()) return s;
    }
    // Histograms learn on the host, in request order (their bins were sampled in Prepare).
    for (size_t i = 0; i < flat.requests.size(); ++i) {
      TranslationModel& model = translation_.at(flat.requests[i]->model);
      if (model.histogram) {
        model.histogram->Update(samples[i].bins, flat.requests[i]->histogram_rate_scale);
      }
    }
    return EndUpdateCall();
  }

  Status RunDetectScale(Span<const FrameRequests<ScaleDetectRequest>> batch,
                        const std::vector<int>& frames,
                        std::vector<FrameResults<ScaleDetectResult>>* out) {
    ReadBack read;
    if (auto s = RecordDetectScale(batch, frames, out, /*follows=*/nullptr, &read); !s.ok()) {
      return s;
    }
    if (auto s = Submit(); !s.ok()) return s;
    return read();
  }

  // Records a scale detection into the submission under way; `read` fills `out` once it has run.
  // With `follows` (one per request, in flat order), each request's windows are centred where
  // the device finds its translation peak (ScaleFollow), anywhere in its reach.
  Status RecordDetectScale(Span<const FrameRequests<ScaleDetectRequest>> batch,
                           const std::vector<int>& frames,
                           std::vector<FrameResults<ScaleDetectResult>>* out,
                           const std::vector<ScaleFollow>* follows, ReadBack* read) {
    if (auto s = BeginCall(/*same_submission=*/follows != nullptr); !s.ok()) return s;
    const Flat<ScaleDetectRequest> flat = Flatten(batch, frames);
    for (int f : frames) (*out)[f].results.assign(batch[f].requests.size(), {});
    std::vector<const ScaleModel*> models;
    std::vector<ScaleWindowSet> sets;
    for (const ScaleDetectRequest* req : flat.requests) {
      models.push_back(&scale_.at(req->model));
      sets.push_back({req->center, req->base_size});
    }
    if (follows != nullptr) {
      for (size_t i = 0; i < sets.size(); ++i) sets[i].reach = (*follows)[i].reach;
    }
    std::vector<Group> groups = GroupScaleByPool(models, /*distinct_models=*/false);
    if (auto s = PrepareScale(flat.frames, flat.frame_of, models, sets); !s.ok()) return s;
    if (auto s = EnsureWorkspaces(groups.size()); !s.ok()) return s;
    for (size_t g = 0; g < groups.size(); ++g) {
      Workspace& ws = Ws(g);
      const Group& group = groups[g];
      if (auto s = RecordScaleFeatures(group, models, follows, &ws); !s.ok()) return s;
      ModelPool& pool = scale_pools_[group.pool];
      const ScaleModel& first = *models[group.requests[0]];
      const std::uint32_t s = static_cast<std::uint32_t>(first.spec.num_scales);
      const std::uint32_t r = static_cast<std::uint32_t>(group.requests.size());
      if (auto st = Ensure(&ws.request_params, sizeof(vulkan::CorrelatePatch) * r); !st.ok()) {
        return st;
      }
      if (auto st = Ensure(&ws.responses, sizeof(float) * 2 * s * r, vulkan::Residency::kDevice);
          !st.ok()) {
        return st;
      }
      if (auto st = Ensure(&ws.scale_responses, sizeof(float) * s * r); !st.ok()) return st;
      if (auto st = Ensure(&ws.results, sizeof(vulkan::ScalePeakResult) * r); !st.ok()) return st;
      auto params = ws.request_params.as<vulkan::CorrelatePatch>();
      for (std::uint32_t j = 0; j < r; ++j) {
        const ScaleModel& m = *models[group.requests[j]];
        params[j].model = static_cast<std::uint32_t>(m.slot);
        params[j].lambda = m.spec.lambda;
        params[j].sample = vulkan::kOwnSample;
      }
      vulkan::CorrelateArgs c;
      c.n = s;
      c.channels = static_cast<std::uint32_t>(first.dim);
      c.patches = r;
      c.models = static_cast<std::uint32_t>(pool.capacity);
      c.numerators = &pool.num;
      c.denominators = &pool.den;
      c.samples = &ws.spectra;
      c.patch_params = &ws.request_params;
      c.responses = &ws.responses;
      if (auto st = spectral_->RecordCorrelate(recorder_.get(), c); !st.ok()) return st;
      vulkan::ScalePeakArgs p;
      p.num_scales = s;
      p.requests = r;
      p.exclusion = static_cast<std::uint32_t>(first.spec.psr_exclusion);
      p.spectra = &ws.responses;
      p.responses = &ws.scale_responses;
      p.results = &ws.results;
      if (auto st = response_->RecordScalePeak(recorder_.get(), p); !st.ok()) return st;
    }
    *read = [this, flat, models, groups = std::move(groups), buffers = &Call(), out]() -> Status {
      return ReadDetectScale(flat, models, groups, *buffers, out);
    };
    return OkStatus();
  }

  Status ReadDetectScale(const Flat<ScaleDetectRequest>& flat,
                         const std::vector<const ScaleModel*>& models,
                         const std::vector<Group>& groups, const CallBuffers& buffers,
                         std::vector<FrameResults<ScaleDetectResult>>* out) const {
    for (size_t g = 0; g < groups.size(); ++g) {
      const Workspace& ws = buffers.workspaces[g];
      const Group& group = groups[g];
      const auto results = ws.results.as<vulkan::ScalePeakResult>();
      for (size_t j = 0; j < group.requests.size(); ++j) {
        const int i = group.requests[j];
        const ScaleSpec& spec = models[i]->spec;
        const int s = spec.num_scales;
        ScaleDetectResult& r = (*out)[flat.slot[i].first].results[flat.slot[i].second];
        r.peak = results[j].peak;
        r.psr = results[j].psr;
        r.peak_offset = results[j].peak_offset;
        r.scale_factor = std::pow(spec.scale_step, r.peak_offset);
        const float* v = ws.scale_responses.as<float>().data() + static_cast<size_t>(s) * j;
        r.response.assign(v, v + s);
      }
    }
    return OkStatus();
  }

  Status RunUpdateScale(Span<const FrameRequests<ScaleUpdateRequest>> batch,
                        const std::vector<int>& frames) {
    if (auto s = BeginCall(); !s.ok()) return s;
    const Flat<ScaleUpdateRequest> flat = Flatten(batch, frames);
    std::vector<const ScaleModel*> models;
    std::vector<ScaleWindowSet> sets;
    for (const ScaleUpdateRequest* req : flat.requests) {
      models.push_back(&scale_.at(req->model));
      sets.push_back({req->center, req->base_size});
    }
    std::vector<Group> groups = GroupScaleByPool(models, /*distinct_models=*/true);
    if (auto s = PrepareScale(flat.frames, flat.frame_of, models, sets); !s.ok()) return s;
    if (auto s = EnsureWorkspaces(groups.size()); !s.ok()) return s;
    for (size_t g = 0; g < groups.size(); ++g) {
      Workspace& ws = Ws(g);
      const Group& group = groups[g];
      if (auto s = RecordScaleFeatures(group, models, /*follow=*/nullptr, &ws); !s.ok()) return s;
      ModelPool& pool = scale_pools_[group.pool];
      const ScaleModel& first = *models[group.requests[0]];
      if (auto s = Ensure(&ws.request_params, sizeof(vulkan::UpdateRequest) * group.requests.size());
          !s.ok()) {
        return s;
      }
      auto params = ws.request_params.as<vulkan::UpdateRequest>();
      for (size_t j = 0; j < group.requests.size(); ++j) {
        const ScaleUpdateRequest& req = *flat.requests[group.requests[j]];
        ScaleModel& model = scale_.at(req.model);
        params[j].model = static_cast<std::uint32_t>(model.slot);
        params[j].label = static_cast<std::uint32_t>(model.slot);
        params[j].learning_rate = model.trained ? req.learning_rate : 1.f;
        params[j].sample = vulkan::kOwnSample;
        model.trained = true;
      }
      vulkan::UpdateArgs args;
      args.n = static_cast<std::uint32_t>(first.spec.num_scales);
      args.channels = static_cast<std::uint32_t>(first.dim);
      args.requests = static_cast<std::uint32_t>(group.requests.size());
      args.models = static_cast<std::uint32_t>(pool.capacity);
      args.labels = static_cast<std::uint32_t>(pool.capacity);
      args.samples = &ws.spectra;
      args.label_spectra = &pool.labels;
      args.request_params = &ws.request_params;
      args.numerators = &pool.num;
      args.denominators = &pool.den;
      if (auto s = spectral_->RecordUpdate(recorder_.get(), args); !s.ok()) return s;
    }
    return EndUpdateCall();
  }

  vulkan::Status Init(const VulkanBackendOptions& options) {
    vulkan::RecorderOptions ropts;
    ropts.timestamps = options.timestamps;
    profiling_ = options.timestamps;
    // WINGMAN_VK_DEFER_UPDATES=0 turns deferral off in any program (A/B runs).
    const char* defer = std::getenv("WINGMAN_VK_DEFER_UPDATES");
    defer_updates_ = options.defer_updates && !(defer != nullptr && std::strcmp(defer, "0") == 0);
    // A batch of 64 windows at 128x128 cells records a few hundred dispatches.
    ropts.max_timed_dispatches = 4096;
    auto recorder = vulkan::Recorder::Create(*context_, ropts);
    if (!recorder.ok()) return recorder.status();
    recorder_ = *std::move(recorder);
    auto spectral = vulkan::SpectralKernels::Create(*context_);
    if (!spectral.ok()) return spectral.status();
    spectral_ = *std::move(spectral);
    auto fft = vulkan::FftKernels::Create(*context_);
    if (!fft.ok()) return fft.status();
    fft_ = *std::move(fft);
    auto features = vulkan::FeatureKernels::Create(*context_);
    if (!features.ok()) return features.status();
    features_ = *std::move(features);
    auto response = vulkan::ResponseKernels::Create(*context_);
    if (!response.ok()) return response.status();
    response_ = *std::move(response);
    return vulkan::OkStatus();
  }

  // A device failure ends this backend: the call and every later one fail with UNAVAILABLE,
  // and CreateBackend("auto") chooses the CPU for new backends.
  Status Fail(const vulkan::Status& cause) {
    broken_ = UnavailableError(
        Concat("Vulkan backend on '", context_->device_name(), "' failed: ", cause.message(),
               "; this backend cannot continue (new sessions with backend auto use the CPU)"));
    MarkVulkanUnhealthy(cause.message());
    return broken_;
  }

  // Submits what the recorder holds (this call's dispatches after the deferred calls') and waits.
  Status Submit() {
    const ScopeTimer timer(&host_times_.submit_wait_ms);
    ++host_times_.calls;
    deferred_calls_ = 0;
    if (inject_loss_) {
      inject_loss_ = false;
      // Discard the recording the way a failed submission does.
      (void)recorder_->Submit();
      return Fail(vulkan::InternalError("vkQueueSubmit failed: VK_ERROR_DEVICE_LOST (injected)"));
    }
    vulkan::Status s = recorder_->Submit();
    if (!s.ok()) return Fail(s);
    ++submissions_;
    for (ModelPool& pool : pools_) pool.released_pending.clear();
    for (ModelPool& pool : scale_pools_) pool.released_pending.clear();
    for (const vulkan::DispatchTiming& t : recorder_->timings()) {
      if (kept_timings_.size() >= kMaxKeptTimings) break;
      kept_timings_.push_back(t);
    }
    return OkStatus();
  }

  // Grows a scratch buffer to at least `bytes` (contents are not kept), in `residency` memory
  // (each Workspace buffer always asks for the same).
  Status Ensure(Buffer* buffer, std::size_t bytes,
                vulkan::Residency residency = vulkan::Residency::kHost) {
    bytes = std::max<std::size_t>(bytes, 64);
    if (buffer->handle() != VK_NULL_HANDLE && buffer->size() >= bytes) return OkStatus();
    const std::size_t want = std::max(bytes, buffer->size() + buffer->size() / 2);
    auto b = context_->CreateBuffer(want, residency);
    if (!b.ok()) return Fail(b.status());
    *buffer = *std::move(b);
    return OkStatus();
  }

  // The host's only ways into a device buffer (ModelPool, the device scratch of a Workspace):
  // a memcpy where it is mapped, else a staged transfer (VulkanContext::Upload, Download, Copy).
  // A failing transfer is a device failure and ends the backend, as a failing submission does.
  // Each first runs the deferred updates, so that a transfer sees (and never overwrites before
  // they run) what they read and write.
  Status WriteDevice(const Buffer& dst, std::size_t offset, const void* src, std::size_t bytes) {
    if (auto f = Flush(); !f.ok()) return f;
    const vulkan::Status s = context_->Upload(dst, offset, src, bytes);
    return s.ok() ? OkStatus() : Fail(s);
  }
  // A new model's label spectrum into its slot. Deferred work touches only the slots of the
  // models it was recorded for, so the label goes in at once, without running that work first,
  // unless the slot was released while the work was pending (its old model's update may still
  // read the label there): a session that starts on a shared backend does not submit the other
  // sessions' deferred updates early.
  Status WriteLabel(ModelPool& pool, int slot, const ComplexPlane& label) {
    const auto& pending = pool.released_pending;
    if (std::find(pending.begin(), pending.end(), slot) != pending.end()) {
      if (auto f = Flush(); !f.ok()) return f;
    }
    const vulkan::Status s =
        context_->Upload(pool.labels, pool.label_bytes() * slot, label.data(), pool.label_bytes());
    return s.ok() ? OkStatus() : Fail(s);
  }
  Status ReadDevice(const Buffer& src, std::size_t offset, void* dst, std::size_t bytes) {
    if (auto f = Flush(); !f.ok()) return f;
    const vulkan::Status s = context_->Download(src, offset, dst, bytes);
    return s.ok() ? OkStatus() : Fail(s);
  }
  Status CopyDevice(const Buffer& src, std::size_t src_offset, const Buffer& dst,
                    std::size_t dst_offset, std::size_t bytes) {
    if (auto f = Flush(); !f.ok()) return f;
    const vulkan::Status s = context_->Copy(src, src_offset, dst, dst_offset, bytes);
    return s.ok() ? OkStatus() : Fail(s);
  }

  Status EnsureWorkspaces(std::size_t groups) {
    std::vector<Workspace>& workspaces = Call().workspaces;
    while (workspaces.size() < groups) workspaces.emplace_back();
    return OkStatus();
  }

  // This call's buffers (CallBuffers), and its g-th group's workspace.
  CallBuffers& Call() { return calls_[call_]; }
  Workspace& Ws(std::size_t g) { return Call().workspaces[g]; }

  // Starts a call's recording on buffers of its own: after the deferred calls' (if there are
  // kMaxDeferredCalls already, they run first, unless the call must share the submission with
  // the one recorded just before it: a scale detection at a translation peak).
  Status BeginCall(bool same_submission = false) {
    if (!same_submission && deferred_calls_ >= kMaxDeferredCalls) {
      if (auto s = Flush(); !s.ok()) return s;
    }
    call_ = deferred_calls_;
    while (calls_.size() <= static_cast<std::size_t>(call_)) calls_.emplace_back();
    return OkStatus();
  }
  // Ends an update's call: deferred to the next submission, or submitted now.
  Status EndUpdateCall() {
    if (!defer_updates_) return Submit();
    ++deferred_calls_;
    ++deferred_total_;
    return OkStatus();
  }
  // Runs the deferred updates, if any (Backend::Flush).
  Status Flush() override {
    if (!broken_.ok()) return broken_;
    if (deferred_calls_ == 0) return OkStatus();
    return Submit();
  }

  Result<int> AcquireSlot(ModelPool* pool) {
    if (pool->free_slots.empty()) {
      // Double the pool; the models' contents move to the new buffers, on the device.
      const int old_cap = pool->capacity;
      const int cap = std::max(4, 2 * old_cap);
      auto num = context_->CreateBuffer(pool->num_bytes() * cap, vulkan::Residency::kDevice);
      auto den = context_->CreateBuffer(pool->den_bytes() * cap, vulkan::Residency::kDevice);
      auto labels = context_->CreateBuffer(pool->label_bytes() * cap, vulkan::Residency::kDevice);
      if (!num.ok()) return Fail(num.status());
      if (!den.ok()) return Fail(den.status());
      if (!labels.ok()) return Fail(labels.status());
      if (old_cap > 0) {
        for (Status s : {CopyDevice(pool->num, 0, *num, 0, pool->num.size()),
                         CopyDevice(pool->den, 0, *den, 0, pool->den.size()),
                         CopyDevice(pool->labels, 0, *labels, 0, pool->labels.size())}) {
          if (!s.ok()) return s;
        }
      }
      pool->num = *std::move(num);
      pool->den = *std::move(den);
      pool->labels = *std::move(labels);
      for (int s = cap - 1; s >= old_cap; --s) pool->free_slots.push_back(s);
      pool->capacity = cap;
    }
    const int slot = pool->free_slots.back();
    pool->free_slots.pop_back();
    return slot;
  }

  Status CopySlot(const ModelPool& pool, int from, int to) {
    if (from == to) return OkStatus();
    for (const auto& [buffer, bytes] :
         {std::pair{&pool.num, pool.num_bytes()}, std::pair{&pool.den, pool.den_bytes()},
          std::pair{&pool.labels, pool.label_bytes()}}) {
      if (auto s = CopyDevice(*buffer, bytes * from, *buffer, bytes * to, bytes); !s.ok()) return s;
    }
    return OkStatus();
  }

  template <typename Model>
  static std::vector<Group> Grouped(const std::vector<const Model*>& models, bool distinct_models) {
    std::vector<Group> groups;
    for (size_t i = 0; i < models.size(); ++i) {
      Group* target = nullptr;
      for (Group& g : groups) {
        if (g.pool != models[i]->pool) continue;
        if (distinct_models &&
            std::any_of(g.requests.begin(), g.requests.end(),
                        [&](int j) { return models[j]->slot == models[i]->slot; })) {
          continue;
        }
        target = &g;
        break;
      }
      if (target == nullptr) {
        groups.push_back({models[i]->pool, {}});
        target = &groups.back();
      }
      target->requests.push_back(static_cast<int>(i));
    }
    return groups;
  }
  std::vector<Group> GroupByPool(const std::vector<const TranslationModel*>& models,
                                 bool distinct) const {
    return Grouped(models, distinct);
  }
  std::vector<Group> GroupScaleByPool(const std::vector<const ScaleModel*>& models,
                                      bool distinct) const {
    return Grouped(models, distinct);
  }

  // Appends a region's gray pixels to the upload (once per region per call); returns its offset.
  // The offset (floats) of `region` in the regions buffer of this call: a region already staged
  // for the frame is not staged again. The copy itself waits for UploadStaged, which writes each
  // staged region once, straight into the mapped buffer.
  std::uint32_t StageRegion(const std::shared_ptr<const cpu::SourceRegion>& region) {
    for (const StagedRegion& s : staged_) {
      if (s.origin == region->origin && s.decimation == region->decimation &&
          s.size == region->gray.size()) {
        return s.offset;
      }
    }
    const std::uint32_t offset = static_cast<std::uint32_t>(staged_floats_);
    staged_floats_ += region->gray.total();
    staged_.push_back({region->origin, region->decimation, region->gray.size(), offset});
    uploads_.push_back({region, offset});
    return offset;
  }

  // The same window -> region mapping as cpu::SampleBilinear.
  static vulkan::SampleParams MapWindow(const cpu::SourceRegion& region, const Window& window,
                                        const Size& window_px, const Size& out_size,
                                        std::uint32_t offset) {
    vulkan::SampleGeometry g;
    g.center_x = window.center.x;
    g.center_y = window.center.y;
    g.step_x = window.size.width / window_px.width;
    g.step_y = window.size.height / window_px.height;
    g.origin_x = region.origin.x;
    g.origin_y = region.origin.y;
    g.decimation = region.decimation;
    g.out_width = static_cast<std::uint32_t>(out_size.width);
    g.out_height = static_cast<std::uint32_t>(out_size.height);
    return vulkan::MakeSampleParams(g, offset, static_cast<std::uint32_t>(region.gray.cols()),
                                    static_cast<std::uint32_t>(region.gray.rows()));
  }

  Status UploadStaged() {
    const std::vector<Upload> uploads = std::move(uploads_);
    uploads_.clear();
    if (auto s = Ensure(&Call().regions, sizeof(float) * staged_floats_); !s.ok()) return s;
    float* dst = Call().regions.as<float>().data();
    for (const Upload& u : uploads) {
      const Plane& gray = u.region->gray;
      std::memcpy(dst + u.offset, gray.data(), sizeof(float) * gray.total());
    }
    if (!histogram_data_.empty()) {
      if (auto s = Ensure(&Call().histograms, sizeof(float) * histogram_data_.size()); !s.ok()) {
        return s;
      }
      std::copy(histogram_data_.begin(), histogram_data_.end(),
                Call().histograms.as<float>().data());
    }
    return OkStatus();
  }

  // Host side of translation requests: regions, sampling parameters, histogram bins and (for
  // detection) the histogram responses; then uploads the regions. Request i is on
  // frames[frame_of[i]]; a union's members share a frame.
  Status PrepareTranslation(const std::vector<const Frame*>& frames,
                            const std::vector<int>& frame_of,
                            const std::vector<const TranslationModel*>& models,
                            const std::vector<Window>& windows, bool want_histogram_response,
                            std::vector<TranslationSample>* samples,
                            std::vector<SharedUnion>* unions = nullptr) {
    const ScopeTimer timer(&host_times_.prepare_ms);
    staged_floats_ = 0;
    uploads_.clear();
    histogram_data_.clear();
    last_translation_samples_ = 0;
    samples->assign(models.size(), TranslationSample{});
    const size_t num_unions = unions != nullptr ? unions->size() : 0;
    std::vector<int> union_of(models.size(), -1);    // a request's union, if any
    std::vector<size_t> member_of(models.size(), 0);  // and its place among the members
    for (size_t u = 0; u < num_unions; ++u) {
      const std::vector<int>& members = (*unions)[u].members;
      for (size_t m = 0; m < members.size(); ++m) {
        if (union_of[members[m]] >= 0) continue;
        union_of[members[m]] = static_cast<int>(u);
        member_of[members[m]] = m;
      }
    }
    // A union's region serves its members too (their histogram bins are sampled from it).
    std::vector<std::shared_ptr<const cpu::SourceRegion>> union_regions(num_unions);
    for (size_t f = 0; f < frames.size(); ++f) {
      const Frame& frame = *frames[f];
      cpu::RegionCache& cache = regions_.For(frame);
      staged_.clear();  // regions are staged once per frame
      const auto on_frame = [&](int request) { return frame_of[request] == static_cast<int>(f); };
      {
        // A block search's windows together may cover much of the frame: one region for them
        // all (cpu::RegionCache::Prepare, as on the CPU backend).
        std::vector<cpu::RegionCache::Need> needs;
        const auto add = [&](const TranslationModel& model, const Window& member,
                             const Window& window, Size cells) {
          const TranslationSpec& spec = model.spec;
          const int k = cpu::DecimationFor(member.size, spec.cells * spec.cell_size);
          needs.push_back(
              {cpu::CellMarginFootprint(window, cells, k), k, model.histogram.has_value()});
        };
        for (size_t u = 0; u < num_unions; ++u) {
          const SharedUnion& shared = (*unions)[u];
          if (on_frame(shared.members[0])) {
            add(*shared.model, windows[shared.members[0]], shared.window, shared.cells);
          }
        }
        for (size_t i = 0; i < models.size(); ++i) {
          if (on_frame(static_cast<int>(i)) && union_of[i] < 0) {
            add(*models[i], windows[i], windows[i], models[i]->spec.cells);
          }
        }
        cache.Prepare(frame, needs);
      }
      for (size_t u = 0; u < num_unions; ++u) {
        SharedUnion& shared = (*unions)[u];
        if (!on_frame(shared.members[0])) continue;
        const TranslationSpec& spec = shared.model->spec;
        const int k = cpu::DecimationFor(windows[shared.members[0]].size,
                                         spec.cells * spec.cell_size);
        union_regions[u] = TranslationRegion(&cache, frame, *shared.model, shared.window,
                                             shared.cells, k);
        const Size window_px = shared.cells * spec.cell_size;
        shared.params = MapWindow(*union_regions[u], shared.window, window_px,
                                  window_px + Size(2 * spec.cell_size, 2 * spec.cell_size),
                                  StageRegion(union_regions[u]));
      }
      for (size_t i = 0; i < models.size(); ++i) {
        if (!on_frame(static_cast<int>(i))) continue;
        const TranslationModel& model = *models[i];
        const TranslationSpec& spec = model.spec;
        const bool hist = model.histogram.has_value();
        const Size window_px(spec.cells.width * spec.cell_size, spec.cells.height * spec.cell_size);
        const Size patch_px = window_px + Size(2 * spec.cell_size, 2 * spec.cell_size);
        TranslationSample& s = (*samples)[i];
        std::shared_ptr<const cpu::SourceRegion> region_ptr;
        if (union_of[i] >= 0) {
          s.shared = union_of[i];
          s.first_cell = (*unions)[static_cast<size_t>(s.shared)].first_cell[member_of[i]];
          region_ptr = union_regions[static_cast<size_t>(s.shared)];
        } else {
          region_ptr = TranslationRegion(&cache, frame, model, windows[i], spec.cells,
                                         cpu::DecimationFor(windows[i].size, window_px));
          s.params =
              MapWindow(*region_ptr, windows[i], window_px, patch_px, StageRegion(region_ptr));
        }
        const cpu::SourceRegion& region = *region_ptr;
        if (hist) {
          const int per_cell = std::max(1, spec.cell_size / 2);
          cpu::SampleBins(region, windows[i], spec.cells * per_cell, spec.histogram_bins,
                          &s.bins.bins, &s.bins.num_bins);
          const cpu::HistogramModelCpu& h = *model.histogram;
          if (h.trained() && h.num_bins() != s.bins.num_bins) {
            return InvalidArgumentError(Concat("translation model learned its histograms on ",
                                               ColourName(h.num_bins()), " frames; this frame is ",
                                               ColourName(s.bins.num_bins)));
          }
          if (want_histogram_response && h.trained()) {
            h.Respond(s.bins, &s.histogram_response);
            assert(s.histogram_response.size() == spec.cells);
            s.histogram_offset = static_cast<std::uint32_t>(histogram_data_.size());
            histogram_data_.insert(histogram_data_.end(), s.histogram_response.data(),
                                   s.histogram_response.data() + spec.cells.area());
          }
        }
      }
    }
    return UploadStaged();
  }

  // The source region of a window of `model` that maps to `cells` (plus one cell of margin), at
  // decimation k: the CPU backend's TranslationRegion.
  static std::shared_ptr<const cpu::SourceRegion> TranslationRegion(cpu::RegionCache* cache,
                                                                    const Frame& frame,
                                                                    const TranslationModel& model,
                                                                    const Window& window,
                                                                    Size cells, int k) {
    return cache->Get(frame, cpu::CellMarginFootprint(window, cells, k), k,
                      model.histogram.has_value());
  }

  // The shared-feature unions of a detection call: per model, GroupAlignedWindows' groups of two
  // or more windows (the CPU backend's rule).
  static std::vector<SharedUnion> FindSharedUnions(
      const std::vector<const TranslationModel*>& models, const std::vector<Window>& windows,
      const std::vector<int>& frame_of) {
    // Slots repeat across pools: key by model, and by frame (windows share only on one frame).
    std::map<std::pair<const TranslationModel*, int>, int> key_of;
    std::vector<int> keys;
    std::vector<Size> cells;
    for (size_t i = 0; i < models.size(); ++i) {
      const int next = static_cast<int>(key_of.size());
      keys.push_back(key_of.emplace(std::pair{models[i], frame_of[i]}, next).first->second);
      cells.push_back(models[i]->spec.cells);
    }
    std::vector<SharedUnion> unions;
    for (const WindowGroup& g : GroupAlignedWindowsPerModel(windows, keys, cells)) {
      if (g.members.size() < 2) continue;
      unions.push_back({models[g.members[0]], g.union_window, g.union_cells, {}, g.members,
                        g.first_cell});
    }
    return unions;
  }

  // Records the sampling of `patches` patches of (cols + 2) x (rows + 2) cells of `cell` px (their
  // SampleParams in `params`) into `patch_buffer`, and their fHOG into `out` (times `window`
  // when given; real or as packed channel pairs), with `scratch` for fHOG's first stage; the
  // orientation votes shared as the translation or the scale filter shares them (cpu::VoteShare).
  Status RecordSampleAndFhog(std::uint32_t rows, std::uint32_t cols, std::uint32_t cell,
                             std::uint32_t patches, const Buffer& params,
                             const Buffer& patch_buffer, const Buffer& scratch,
                             const Buffer* window, bool packed_pairs, const Buffer& out,
                             float share_band_degrees = cpu::kTranslationShareBand) {
    vulkan::SampleArgs sa;
    sa.out_width = (cols + 2) * cell;
    sa.out_height = (rows + 2) * cell;
    sa.patches = patches;
    sa.regions = &Call().regions;
    sa.params = &params;
    sa.patches_out = &patch_buffer;
    if (auto s = features_->RecordSample(recorder_.get(), sa); !s.ok()) return s;
    vulkan::FhogArgs fa;
    fa.rows = rows;
    fa.cols = cols;
    fa.cell_size = cell;
    fa.patches = patches;
    fa.patches_in = &patch_buffer;
    fa.window = window;
    fa.packed_pairs = packed_pairs;
    fa.out = &out;
    fa.scratch = &scratch;
    fa.share_band_degrees = share_band_degrees;
    return features_->RecordFhog(recorder_.get(), fa);
  }

  // Records sampling + fHOG (windowed, complex) + forward FFT of a translation group into
  // ws.features (P x 32 x n complex). The group lists its windows on their own first (sampled
  // and fHOG'd as a batch), then each union's members together: the union patch is sampled and
  // fHOG'd once (real, unwindowed) and its members cropped from it (crop_cells). The 32 real
  // channels go through the FFT as 16 complex images (ws.packed: channel pairs), whose spectra
  // unpack_pairs.comp separates into ws.features: half the forward transforms.
  Status RecordTranslationFeatures(const Group& group,
                                   const std::vector<const TranslationModel*>& models,
                                   const std::vector<TranslationSample>& samples,
                                   const std::vector<SharedUnion>& unions, Workspace* ws) {
    const TranslationSpec& spec = models[group.requests[0]]->spec;
    const std::uint32_t p = static_cast<std::uint32_t>(group.requests.size());
    const std::uint32_t rows = static_cast<std::uint32_t>(spec.cells.height);
    const std::uint32_t cols = static_cast<std::uint32_t>(spec.cells.width);
    const std::uint32_t cell = static_cast<std::uint32_t>(spec.cell_size);
    const std::uint32_t out_w = (cols + 2) * cell;
    const std::uint32_t out_h = (rows + 2) * cell;
    // Requests that take another's spectra come last and need no sample of their own.
    std::uint32_t own = p;
    while (own > 0 && samples[group.requests[own - 1]].follows >= 0) --own;
    std::uint32_t alone = 0;
    while (alone < own && samples[group.requests[alone]].shared < 0) ++alone;
    for (Status s : {Ensure(&ws->features, sizeof(float) * 2 * kChannels * rows * cols * p,
                            vulkan::Residency::kDevice),
                     Ensure(&ws->packed, sizeof(float) * kChannels * rows * cols * own,
                            vulkan::Residency::kDevice)}) {
      if (!s.ok()) return s;
    }
    if (alone > 0) {
      if (auto s = Ensure(&ws->sample_params, sizeof(vulkan::SampleParams) * alone); !s.ok()) {
        return s;
      }
      if (auto s = Ensure(&ws->patches, sizeof(float) * out_w * out_h * alone,
                          vulkan::Residency::kDevice);
          !s.ok()) {
        return s;
      }
      if (auto s =
              Ensure(&ws->fhog_scratch, vulkan::FeatureKernels::ScratchBytes(rows, cols, cell, alone),
                     vulkan::Residency::kDevice);
          !s.ok()) {
        return s;
      }
      auto params = ws->sample_params.as<vulkan::SampleParams>();
      for (std::uint32_t j = 0; j < alone; ++j) params[j] = samples[group.requests[j]].params;
      if (auto s = RecordSampleAndFhog(rows, cols, cell, alone, ws->sample_params, ws->patches,
                                       ws->fhog_scratch, &pools_[group.pool].window,
                                       /*packed_pairs=*/true, ws->packed);
          !s.ok()) {
        return s;
      }
    }
    // The unions, each a run of members.
    size_t used = 0;
    for (std::uint32_t j = alone; j < own;) {
      const int u = samples[group.requests[j]].shared;
      std::uint32_t end = j;
      while (end < own && samples[group.requests[end]].shared == u) ++end;
      if (ws->unions.size() <= used) ws->unions.emplace_back();
      UnionBuffers& ub = ws->unions[used++];
      const SharedUnion& shared = unions[static_cast<size_t>(u)];
      const std::uint32_t urows = static_cast<std::uint32_t>(shared.cells.height);
      const std::uint32_t ucols = static_cast<std::uint32_t>(shared.cells.width);
      for (Status s :
           {Ensure(&ub.sample_params, sizeof(vulkan::SampleParams)),
            Ensure(&ub.patch, sizeof(float) * (ucols + 2) * cell * (urows + 2) * cell,
                   vulkan::Residency::kDevice),
            Ensure(&ub.scratch, vulkan::FeatureKernels::ScratchBytes(urows, ucols, cell, 1),
                   vulkan::Residency::kDevice),
            Ensure(&ub.features, sizeof(float) * kChannels * urows * ucols,
                   vulkan::Residency::kDevice),
            Ensure(&ub.crop_params, sizeof(vulkan::CropMember) * (end - j))}) {
        if (!s.ok()) return s;
      }
      ub.sample_params.as<vulkan::SampleParams>()[0] = shared.params;
      if (auto s =
              RecordSampleAndFhog(urows, ucols, cell, 1, ub.sample_params, ub.patch, ub.scratch,
                                  /*window=*/nullptr, /*packed_pairs=*/false, ub.features);
          !s.ok()) {
        return s;
      }
      auto crop = ub.crop_params.as<vulkan::CropMember>();
      for (std::uint32_t m = j; m < end; ++m) {
        const Point first = samples[group.requests[m]].first_cell;
        vulkan::CropMember& c = crop[m - j];
        c = vulkan::CropMember{};
        c.union_rows = urows;
        c.union_cols = ucols;
        c.first_x = static_cast<std::uint32_t>(first.x);
        c.first_y = static_cast<std::uint32_t>(first.y);
      }
      vulkan::CropArgs ca;
      ca.rows = rows;
      ca.cols = cols;
      ca.members = end - j;
      ca.first_output = j;
      ca.unions = &ub.features;
      ca.params = &ub.crop_params;
      ca.window = &pools_[group.pool].window;
      ca.out = &ws->packed;
      if (auto s = features_->RecordCropCells(recorder_.get(), ca); !s.ok()) return s;
      j = end;
    }
    last_translation_samples_ += static_cast<int>(own);
    const std::uint32_t pairs = own * (kChannels / 2);
    if (auto s = fft_->Record2D(recorder_.get(), ws->packed, rows, cols, pairs,
                                /*inverse=*/false);
        !s.ok()) {
      return s;
    }
    return fft_->RecordUnpackPairs(recorder_.get(), ws->packed, ws->features, rows, cols, pairs);
  }

  // Orders a translation group for recording: windows on their own first, then each union's
  // members together, then the requests that take the spectra of an earlier one on the same
  // window of the same frame with the same cells (H_t's memory templates, H_rd learning beside
  // H_t: marked in samples[].follows). Results map back through group.requests.
  static void OrderGroup(const std::vector<const TranslationModel*>& models,
                         const std::vector<Window>& windows, const std::vector<int>& frame_of,
                         Group* group, std::vector<TranslationSample>* samples) {
    std::vector<TranslationSample>& s = *samples;
    for (size_t a = 0; a < group->requests.size(); ++a) {
      const int i = group->requests[a];
      s[i].follows = -1;
      if (s[i].shared >= 0) continue;
      for (size_t b = 0; b < a; ++b) {
        const int j = group->requests[b];
        if (s[j].shared >= 0 || s[j].follows >= 0 || frame_of[j] != frame_of[i]) continue;
        if (SameSample(windows[i], models[i]->spec.cells, models[i]->spec.cell_size, windows[j],
                       models[j]->spec.cells, models[j]->spec.cell_size)) {
          s[i].follows = j;
          break;
        }
      }
    }
    const auto rank = [&](int i) { return s[i].follows >= 0 ? 2 : s[i].shared >= 0 ? 1 : 0; };
    std::stable_sort(group->requests.begin(), group->requests.end(), [&](int a, int b) {
      return std::make_pair(rank(a), s[a].shared) < std::make_pair(rank(b), s[b].shared);
    });
  }

  // The sample index of position j of an ordered group: its own, or its leader's position.
  static std::uint32_t SampleOf(const Group& group, const std::vector<TranslationSample>& samples,
                                size_t j) {
    const int leader = samples[group.requests[j]].follows;
    if (leader < 0) return vulkan::kOwnSample;
    const auto it = std::find(group.requests.begin(), group.requests.end(), leader);
    return static_cast<std::uint32_t>(it - group.requests.begin());
  }

  // Records correlation, inverse FFT and the peak reductions of a detection group.
  Status RecordDetect(const Group& group, const std::vector<const TranslationModel*>& models,
                      const std::vector<TranslationSample>& samples, Workspace* ws) {
    const TranslationSpec& spec = models[group.requests[0]]->spec;
    ModelPool& pool = pools_[group.pool];
    const std::uint32_t p = static_cast<std::uint32_t>(group.requests.size());
    const std::uint32_t n = static_cast<std::uint32_t>(pool.n);
    if (auto s = Ensure(&ws->request_params, sizeof(vulkan::CorrelatePatch) * p); !s.ok()) return s;
    if (auto s = Ensure(&ws->responses, sizeof(float) * 2 * n * p, vulkan::Residency::kDevice);
        !s.ok()) {
      return s;
    }
    if (auto s = Ensure(&ws->peak_params, sizeof(vulkan::PeakPatch) * p); !s.ok()) return s;
    if (auto s = Ensure(&ws->results, sizeof(vulkan::PeakResult) * p); !s.ok()) return s;
    auto cparams = ws->request_params.as<vulkan::CorrelatePatch>();
    auto pparams = ws->peak_params.as<vulkan::PeakPatch>();
    bool any_histogram = false;
    for (std::uint32_t j = 0; j < p; ++j) {
      const int i = group.requests[j];
      const TranslationModel& m = *models[i];
      cparams[j].model = static_cast<std::uint32_t>(m.slot);
      cparams[j].lambda = m.spec.lambda;
      cparams[j].sample = SampleOf(group, samples, j);
      pparams[j].exclusion = static_cast<std::uint32_t>(m.spec.psr_exclusion);
      const bool merge = !samples[i].histogram_response.empty();
      pparams[j].histogram_weight = merge ? m.spec.histogram_weight : 0.f;
      pparams[j].histogram_offset = samples[i].histogram_offset;
      pparams[j].pad = 0;
      any_histogram = any_histogram || merge;
    }
    vulkan::CorrelateArgs c;
    c.n = n;
    c.channels = kChannels;
    c.patches = p;
    c.models = static_cast<std::uint32_t>(pool.capacity);
    c.numerators = &pool.num;
    c.denominators = &pool.den;
    c.samples = &ws->features;
    c.patch_params = &ws->request_params;
    c.responses = &ws->responses;
    if (auto s = spectral_->RecordCorrelate(recorder_.get(), c); !s.ok()) return s;
    const std::uint32_t rows = static_cast<std::uint32_t>(spec.cells.height);
    const std::uint32_t cols = static_cast<std::uint32_t>(spec.cells.width);
    if (auto s = fft_->Record2D(recorder_.get(), ws->responses, rows, cols, p,
                                /*inverse=*/true);
        !s.ok()) {
      return s;
    }
    vulkan::PeakArgs pa;
    pa.rows = rows;
    pa.cols = cols;
    pa.patches = p;
    pa.responses = &ws->responses;
    pa.histograms = any_histogram ? &Call().histograms : nullptr;
    pa.params = &ws->peak_params;
    pa.results = &ws->results;
    return response_->RecordPeak(recorder_.get(), pa);
  }

  // Host side of scale requests: one region per request covering its S windows, S sampling
  // parameters each (request-major), uploaded. Request i is on frames[frame_of[i]].
  Status PrepareScale(const std::vector<const Frame*>& frames, const std::vector<int>& frame_of,
                      const std::vector<const ScaleModel*>& models,
                      const std::vector<ScaleWindowSet>& sets) {
    const ScopeTimer timer(&host_times_.prepare_ms);
    staged_floats_ = 0;
    uploads_.clear();
    histogram_data_.clear();
    scale_params_.clear();
    scale_param_offset_.clear();
    cpu::RegionCache* cache = nullptr;
    for (size_t i = 0; i < models.size(); ++i) {
      const Frame& frame = *frames[frame_of[i]];
      if (i == 0 || frame_of[i] != frame_of[i - 1]) {  // requests come frame after frame
        cache = &regions_.For(frame);
        staged_.clear();
      }
      const ScaleSpec& spec = models[i]->spec;
      const int s = spec.num_scales;
      const int mid = (s - 1) / 2;
      const Size patch_px = spec.patch_px + Size(2 * spec.cell_size, 2 * spec.cell_size);
      const float smallest = std::pow(spec.scale_step, static_cast<float>(-mid));
      const float largest = std::pow(spec.scale_step, static_cast<float>(mid));
      const int k = cpu::DecimationFor(sets[i].base_size * smallest, spec.patch_px);
      const float grow_x = static_cast<float>(patch_px.width) / spec.patch_px.width;
      const float grow_y = static_cast<float>(patch_px.height) / spec.patch_px.height;
      const Size2f outer_size(sets[i].base_size.width * largest * grow_x,
                              sets[i].base_size.height * largest * grow_y);
      const std::optional<Window>& reach = sets[i].reach;
      const Window outer = reach ? Window{reach->center, outer_size + reach->size}
                                 : Window{sets[i].center, outer_size};
      const std::shared_ptr<const cpu::SourceRegion> region_ptr =
          cache->Get(frame, cpu::WindowFootprint(outer, k), k, false);
      const cpu::SourceRegion& region = *region_ptr;
      const std::uint32_t offset = StageRegion(region_ptr);
      scale_param_offset_.push_back(scale_params_.size());
      for (int n = 0; n < s; ++n) {
        const float f = std::pow(spec.scale_step, static_cast<float>(n - mid));
        const Window w{sets[i].center, {sets[i].base_size.width * f, sets[i].base_size.height * f}};
        scale_params_.push_back(MapWindow(region, w, spec.patch_px, patch_px, offset));
      }
    }
    return UploadStaged();
  }

  // Records sampling + fHOG (real) + the scale transform of a scale group into ws.spectra
  // (R x d x S complex).
  Status RecordScaleFeatures(const Group& group, const std::vector<const ScaleModel*>& models,
                             const std::vector<ScaleFollow>* follows, Workspace* ws) {
    const ScaleModel& first = *models[group.requests[0]];
    const ScaleSpec& spec = first.spec;
    const std::uint32_t s = static_cast<std::uint32_t>(spec.num_scales);
    const std::uint32_t r = static_cast<std::uint32_t>(group.requests.size());
    const std::uint32_t p = r * s;
    const std::uint32_t cell = static_cast<std::uint32_t>(spec.cell_size);
    const std::uint32_t rows = static_cast<std::uint32_t>(spec.patch_px.height) / cell;
    const std::uint32_t cols = static_cast<std::uint32_t>(spec.patch_px.width) / cell;
    const std::uint32_t out_w = (cols + 2) * cell;
    const std::uint32_t out_h = (rows + 2) * cell;
    const std::uint32_t dim = static_cast<std::uint32_t>(first.dim);
    if (auto st = Ensure(&ws->sample_params, sizeof(vulkan::SampleParams) * p); !st.ok()) return st;
    for (Status st :
         {Ensure(&ws->patches, sizeof(float) * out_w * out_h * p, vulkan::Residency::kDevice),
          Ensure(&ws->fhog_scratch, vulkan::FeatureKernels::ScratchBytes(rows, cols, cell, p),
                 vulkan::Residency::kDevice),
          Ensure(&ws->features, sizeof(float) * dim * p, vulkan::Residency::kDevice),
          Ensure(&ws->spectra, sizeof(float) * 2 * dim * s * r, vulkan::Residency::kDevice)}) {
      if (!st.ok()) return st;
    }
    auto params = ws->sample_params.as<vulkan::SampleParams>();
    for (std::uint32_t j = 0; j < r; ++j) {
      const int i = group.requests[j];
      for (std::uint32_t n = 0; n < s; ++n) {
        params[j * s + n] = scale_params_[scale_param_offset_[i] + n];
      }
    }
    if (follows != nullptr) {
      // The centers come from the translation peaks found earlier in this submission: one
      // dispatch per run of requests whose peaks are in the same buffer (one, unless the
      // frames' translation models are of different pools).
      std::size_t candidates = 0;
      for (std::uint32_t j = 0; j < r; ++j) {
        candidates += (*follows)[group.requests[j]].candidates.size();
      }
      if (auto st = Ensure(&ws->follow_requests, sizeof(vulkan::FollowRequest) * r); !st.ok()) {
        return st;
      }
      if (auto st = Ensure(&ws->follow_candidates, sizeof(vulkan::FollowCandidate) * candidates);
          !st.ok()) {
        return st;
      }
      auto requests = ws->follow_requests.as<vulkan::FollowRequest>();
      auto all_candidates = ws->follow_candidates.as<vulkan::FollowCandidate>();
      std::uint32_t next = 0;
      for (std::uint32_t j = 0; j < r; ++j) {
        const ScaleFollow& f = (*follows)[group.requests[j]];
        requests[j] = f.request;
        requests[j].first_candidate = next;
        requests[j].candidates = static_cast<std::uint32_t>(f.candidates.size());
        requests[j].first_param = j * s;
        std::copy(f.candidates.begin(), f.candidates.end(), all_candidates.begin() + next);
        next += requests[j].candidates;
      }
      for (std::uint32_t j = 0; j < r;) {
        const ScaleFollow& f = (*follows)[group.requests[j]];
        std::uint32_t end = j + 1;
        while (end < r && (*follows)[group.requests[end]].peaks == f.peaks) ++end;
        vulkan::ScaleFollowArgs fa;
        fa.num_scales = s;
        fa.first_request = j;
        fa.requests = end - j;
        fa.candidates = static_cast<std::uint32_t>(candidates);
        fa.peak_slots = f.peak_slots;
        fa.params = p;
        fa.peaks = f.peaks;
        fa.request_buffer = &ws->follow_requests;
        fa.candidate_buffer = &ws->follow_candidates;
        fa.param_buffer = &ws->sample_params;
        if (auto st = response_->RecordScaleFollow(recorder_.get(), fa); !st.ok()) {
          return st;
        }
        j = end;
      }
    }
    if (auto st = RecordSampleAndFhog(rows, cols, cell, p, ws->sample_params, ws->patches,
                                      ws->fhog_scratch, /*window=*/nullptr,
                                      /*packed_pairs=*/false, ws->features, cpu::kScaleShareBand);
        !st.ok()) {
      return st;
    }
    vulkan::ScaleTransformArgs ta;
    ta.num_scales = s;
    ta.dim = dim;
    ta.requests = r;
    ta.samples = &ws->features;
    ta.window = &scale_pools_[group.pool].window;
    ta.spectra = &ws->spectra;
    return response_->RecordScaleTransform(recorder_.get(), ta);
  }

  struct StagedRegion {
    Point origin;
    int decimation;
    Size size;
    std::uint32_t offset;
  };

  std::unique_ptr<VulkanContext> context_;
  std::unique_ptr<vulkan::Recorder> recorder_;
  std::unique_ptr<vulkan::SpectralKernels> spectral_;
  std::unique_ptr<vulkan::FftKernels> fft_;
  std::unique_ptr<vulkan::FeatureKernels> features_;
  std::unique_ptr<vulkan::ResponseKernels> response_;

  ModelId next_id_ = 1;
  std::map<ModelId, TranslationModel> translation_;
  std::map<ModelId, ScaleModel> scale_;
  // Models share a pool when every size the kernels see is the same.
  using PoolKey = std::tuple<int, int, int, int>;  // width, height, cell size, S
  std::map<PoolKey, int> pool_index_;        // translation: (cells, cell size, 0) -> pools_
  std::map<PoolKey, int> scale_pool_index_;  // scale: (patch px, cell size, S) -> scale_pools_
  std::vector<ModelPool> pools_;
  std::vector<ModelPool> scale_pools_;
  // One CallBuffers per call recorded into the submission under way (a deque: they never move).
  std::deque<CallBuffers> calls_;
  int call_ = 0;  // the call being recorded: calls_[call_]
  // Updates recorded and not yet submitted; they run with the next call's submission.
  static constexpr int kMaxDeferredCalls = 4;
  bool defer_updates_ = true;
  int deferred_calls_ = 0;
  int deferred_total_ = 0;  // VulkanBackendInfo::deferred_call_count

  // One region cache per frame in flight (the frames of a call over several frames).
  cpu::RegionCaches regions_;
  std::vector<StagedRegion> staged_;
  int last_translation_samples_ = 0;  // VulkanBackendInfo::last_translation_samples
  // This call's staged regions (StageRegion), copied by UploadStaged.
  struct Upload {
    std::shared_ptr<const cpu::SourceRegion> region;
    std::uint32_t offset;  // floats into the call's regions buffer
  };
  std::vector<Upload> uploads_;
  std::size_t staged_floats_ = 0;
  std::vector<float> histogram_data_;
  std::vector<vulkan::SampleParams> scale_params_;  // S per scale request, request-major
  std::vector<std::size_t> scale_param_offset_;     // first of each request's S

  Status broken_;
  bool inject_loss_ = false;
  int submissions_ = 0;
  std::vector<vulkan::DispatchTiming> kept_timings_;  // TakeDispatchTimings
  VulkanHostTimes host_times_;                        // TakeHostTimes
  bool profiling_ = false;                            // made with timestamps (TakeProfile)
};

}  // namespace

void MarkVulkanUnhealthy(const std::string& reason) {
  std::lock_guard<std::mutex> lock(UnhealthyMutex());
  if (UnhealthyReason().empty()) UnhealthyReason() = reason.empty() ? "device failure" : reason;
}

std::string VulkanUnhealthyReason() {
  std::lock_guard<std::mutex> lock(UnhealthyMutex());
  return UnhealthyReason();
}

Result<std::unique_ptr<Backend>> CreateVulkanBackend(const VulkanBackendOptions& options) {
  auto b = VulkanBackend::Create(options);
  if (!b.ok()) return b.status();
  return std::unique_ptr<Backend>(*std::move(b));
}

VulkanBackendInfo* AsVulkanBackend(Backend* backend) {
  return dynamic_cast<VulkanBackendInfo*>(backend);
}

}  // namespace wingman::kernels
