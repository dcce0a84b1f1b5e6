// The Vulkan backend against the CPU backend (the reference), through the kernels::Backend
// interface the tracker uses: translation and scale detection/update on generated and real
// frames, batching (one submission per call whatever the batch), model pools, errors, the
// device-failure path, CreateBackend's choice, and whole-tracker parity on a synthetic sequence
// (per-frame boxes IoU > 0.95; the real sequences are in tracker_parity_test.cc, so that this
// binary needs no image codecs and travels light in bench/gpu_bundle.sh).
//
// Tolerances (float32 on both sides, different FFT algorithms and summation orders): response
// maps within 2e-3 of a peak of about 1 (absolute), sub-cell shifts within 0.02 cells, PSR and
// APCE within 1 % relative, integer peaks equal.
#include "kernels/vulkan/backend_vulkan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "kernels/backend.h"
#include "kernels/cpu/backend_cpu.h"
#include "kernels/opencv_interop.h"
#include "service/sequence/synthetic.h"
#include "service/tracker/tracker.h"
#include "tests/vulkan/tracker_parity.h"

namespace wingman::kernels {
namespace {

// A textured frame with a distinct blob, deterministic.
cv::Mat TexturedFrame(int type, std::uint64_t seed, cv::Size size = {640, 480}) {
  cv::RNG rng(seed);
  cv::Mat base(size, CV_32FC3);
  rng.fill(base, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::Mat smooth;
  cv::GaussianBlur(base, smooth, cv::Size(0, 0), 3.0);
  cv::normalize(smooth.reshape(1), smooth.reshape(1), 0, 255, cv::NORM_MINMAX);
  cv::rectangle(smooth, cv::Rect(300, 200, 40, 30), cv::Scalar(250, 30, 30), -1);
  cv::circle(smooth, cv::Point(320, 215), 8, cv::Scalar(10, 200, 240), -1);
  cv::Mat out;
  if (type == CV_8UC3) {
    smooth.convertTo(out, CV_8UC3);
  } else {
    cv::Mat gray;
    cv::cvtColor(smooth, gray, cv::COLOR_BGR2GRAY);
    if (type == CV_8UC1) gray.convertTo(out, CV_8UC1);
    else gray.convertTo(out, CV_16UC1, 200.0, 1000.0);
  }
  return out;
}

class VulkanBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    VulkanBackendOptions options;
    options.validation = true;
    auto vk = CreateVulkanBackend(options);
    if (vk.status().code() == StatusCode::kUnavailable)
      GTEST_SKIP() << "no Vulkan device: " << vk.status();
    ASSERT_TRUE(vk.ok()) << vk.status();
    vulkan_ = *std::move(vk);
    info_ = AsVulkanBackend(vulkan_.get());
    ASSERT_NE(info_, nullptr);
    cpu_ = CreateCpuBackend(1);
  }
  void TearDown() override {
    if (info_ != nullptr) {
      EXPECT_EQ(info_->validation_error_count(), 0);
    }
  }

  static TranslationSpec Spec(cv::Size cells, float hist_weight) {
    TranslationSpec spec;
    spec.cells = cells;
    spec.cell_size = 4;
    spec.label_sigma = 1.2f;
    spec.lambda = 1e-2f;
    spec.psr_exclusion = 2;
    spec.histogram_weight = hist_weight;
    spec.target_cells = {cells.width / 2.5f, cells.height / 2.5f};
    return spec;
  }

  // A second Vulkan backend that submits every update at once (defer_updates off), the
  // reference of the deferring one; nullptr (and a failure) if it cannot be made.
  static std::unique_ptr<Backend> ImmediateBackend() {
    VulkanBackendOptions options;
    options.validation = true;
    options.defer_updates = false;
    auto made = CreateVulkanBackend(options);
    EXPECT_TRUE(made.ok()) << made.status();
    return made.ok() ? *std::move(made) : nullptr;
  }

  // The same scale model (24x20 px samples) on both backends.
  std::pair<ModelId, ModelId> BothScale() {
    ScaleSpec sspec;
    sspec.patch_px = {24, 20};
    auto a = cpu_->CreateScaleModel(sspec);
    auto b = vulkan_->CreateScaleModel(sspec);
    EXPECT_TRUE(a.ok()) << a.status();
    EXPECT_TRUE(b.ok()) << b.status();
    return {a.value_or(-1), b.value_or(-1)};
  }

  // Creates the same model on both backends.
  std::pair<ModelId, ModelId> Both(const TranslationSpec& spec) {
    auto a = cpu_->CreateTranslationModel(spec);
    auto b = vulkan_->CreateTranslationModel(spec);
    EXPECT_TRUE(a.ok()) << a.status();
    EXPECT_TRUE(b.ok()) << b.status();
    return {a.value_or(-1), b.value_or(-1)};
  }

  static void ExpectSameDetection(const TranslationDetectResult& c, const TranslationDetectResult& v,
                                  const std::string& what) {
    EXPECT_NEAR(v.shift_cells.x, c.shift_cells.x, 0.02) << what;
    EXPECT_NEAR(v.shift_cells.y, c.shift_cells.y, 0.02) << what;
    EXPECT_NEAR(v.peak, c.peak, 2e-3 + 1e-3 * std::abs(c.peak)) << what;
    EXPECT_NEAR(v.psr, c.psr, 0.01 * std::abs(c.psr) + 1e-3) << what;
    EXPECT_NEAR(v.apce, c.apce, 0.01 * std::abs(c.apce) + 1e-3) << what;
    if (!c.response.empty()) {
      ASSERT_EQ(v.response.size(), c.response.size()) << what;
      EXPECT_LT(cv::norm(kernels::MatOf(v.response), kernels::MatOf(c.response), cv::NORM_INF),
                2e-3)
          << what;
    }
  }

  std::unique_ptr<Backend> vulkan_;
  VulkanBackendInfo* info_ = nullptr;
  std::unique_ptr<Backend> cpu_;
};

TEST_F(VulkanBackendTest, TranslationMatchesCpuOnEveryFrameType) {
  for (int type : {CV_8UC1, CV_8UC3, CV_16UC1}) {
    for (float hist : {0.f, 0.3f}) {
      const std::string what = "type " + std::to_string(type) + " hist " + std::to_string(hist);
      const TranslationSpec spec = Spec({36, 40}, hist);
      auto [mc, mv] = Both(spec);
      const Frame f0 = FrameOf(TexturedFrame(type, 1), 101);
      const Window w0{{320.f, 215.f}, {150.f, 165.f}};
      ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{mc, w0, 1.f}}).ok());
      ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{mv, w0, 1.f}}).ok()) << what;
      // A second frame shifted by a few pixels; a second update with a rate.
      cv::Mat shifted;
      const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 5.5, 0, 1, -3.25);
      cv::warpAffine(MatOf(f0.image), shifted, m, f0.image.size(), cv::INTER_LINEAR,
                     cv::BORDER_REPLICATE);
      const Frame f1 = FrameOf(shifted, 102);
      std::vector<TranslationDetectResult> rc, rv;
      const TranslationDetectRequest req{mc, w0, true};
      const TranslationDetectRequest reqv{mv, w0, true};
      ASSERT_TRUE(cpu_->DetectTranslation(f1, {&req, 1}, &rc).ok());
      const Status s = vulkan_->DetectTranslation(f1, {&reqv, 1}, &rv);
      ASSERT_TRUE(s.ok()) << what << ": " << s;
      ExpectSameDetection(rc[0], rv[0], what);
      EXPECT_GT(rc[0].shift_cells.x, 0.5f) << what;  // the target moved right: a real signal
      ASSERT_TRUE(cpu_->UpdateTranslation(f1, {{mc, w0, 0.1f}}).ok());
      ASSERT_TRUE(vulkan_->UpdateTranslation(f1, {{mv, w0, 0.1f}}).ok());
      ASSERT_TRUE(cpu_->DetectTranslation(f0, {&req, 1}, &rc).ok());
      ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&reqv, 1}, &rv).ok());
      ExpectSameDetection(rc[0], rv[0], what + " after blend");
    }
  }
}

TEST_F(VulkanBackendTest, BlockSearchBatchIsOneSubmissionAndMatchesSingleCalls) {
  const TranslationSpec spec = Spec({32, 32}, 0.3f);
  auto [mc, mv] = Both(spec);
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, 7, {1280, 720}), 201);
  const Window w0{{320.f, 215.f}, {140.f, 140.f}};
  ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{mc, w0, 1.f}}).ok());
  ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{mv, w0, 1.f}}).ok());
  ASSERT_TRUE(vulkan_->Flush().ok());  // the deferred update: not counted with the search
  // A 5x5 block search over a 3x area, windows partly outside the frame.
  std::vector<TranslationDetectRequest> rq_c, rq_v;
  for (int by = 0; by < 5; ++by) {
    for (int bx = 0; bx < 5; ++bx) {
      const Window w{{320.f + (bx - 2) * 140.f, 215.f + (by - 2) * 140.f}, {140.f, 140.f}};
      rq_c.push_back({mc, w, false});
      rq_v.push_back({mv, w, false});
    }
  }
  std::vector<TranslationDetectResult> rc, rv;
  ASSERT_TRUE(cpu_->DetectTranslation(f0, rq_c, &rc).ok());
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, rq_v, &rv).ok());
  const int batch_dispatches = info_->last_dispatch_count();
  ASSERT_EQ(rv.size(), 25u);
  for (int i = 0; i < 25; ++i) ExpectSameDetection(rc[i], rv[i], "block " + std::to_string(i));
  // The block on the target wins, as on the CPU.
  int best = 0;
  for (int i = 1; i < 25; ++i) best = rv[i].psr > rv[best].psr ? i : best;
  EXPECT_EQ(best, 12);
  // One request: the same dispatches (a batch does not add dispatches, it widens them).
  std::vector<TranslationDetectResult> single;
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&rq_v[3], 1}, &single).ok());
  EXPECT_EQ(info_->last_dispatch_count(), batch_dispatches);
  ExpectSameDetection(rv[3], single[0], "single vs batched");
}

// Descriptor sets are made once: after the first frames of a stream (workspace buffers grown to
// their size), tracking steps on new frames allocate none, and their results are unchanged.
TEST_F(VulkanBackendTest, SteadyFramesAllocateNoDescriptorSets) {
  const TranslationSpec spec = Spec({32, 32}, 0.3f);
  auto [mc, mv] = Both(spec);
  const auto [sc, sv] = BothScale();
  const Window w{{320.f, 215.f}, {140.f, 140.f}};
  const cv::Size2f target(56.f, 56.f);
  std::uint64_t after_warm_up = 0;
  for (int i = 0; i < 6; ++i) {
    const Frame f = FrameOf(TexturedFrame(CV_8UC3, 40 + i), 4000 + static_cast<std::uint64_t>(i));
    // One tracker frame: detect, scale, update both (the first frame only updates).
    if (i > 0) {
      const TranslationDetectRequest rc{mc, w, false}, rv{mv, w, false};
      std::vector<TranslationDetectResult> dc, dv;
      ASSERT_TRUE(cpu_->DetectTranslation(f, {&rc, 1}, &dc).ok());
      ASSERT_TRUE(vulkan_->DetectTranslation(f, {&rv, 1}, &dv).ok());
      ExpectSameDetection(dc[0], dv[0], "frame " + std::to_string(i));
      const ScaleDetectRequest qc{sc, w.center, target}, qv{sv, w.center, target};
      std::vector<ScaleDetectResult> ec, ev;
      ASSERT_TRUE(cpu_->DetectScale(f, {&qc, 1}, &ec).ok());
      ASSERT_TRUE(vulkan_->DetectScale(f, {&qv, 1}, &ev).ok());
      EXPECT_NEAR(ev[0].scale_factor, ec[0].scale_factor, 1e-4f);
    }
    const float rate = i == 0 ? 1.f : 0.1f;
    ASSERT_TRUE(cpu_->UpdateTranslation(f, {{mc, w, rate}}).ok());
    ASSERT_TRUE(vulkan_->UpdateTranslation(f, {{mv, w, rate}}).ok());
    ASSERT_TRUE(cpu_->UpdateScale(f, {{sc, w.center, target, rate}}).ok());
    ASSERT_TRUE(vulkan_->UpdateScale(f, {{sv, w.center, target, rate}}).ok());
    cpu_->FrameDone(f.id);
    vulkan_->FrameDone(f.id);
    if (i == 2) after_warm_up = info_->descriptor_sets_allocated();
  }
  EXPECT_GT(after_warm_up, 0u);
  EXPECT_EQ(info_->descriptor_sets_allocated(), after_warm_up);
}

// Deferred updates (VulkanBackendOptions::defer_updates, the default) run with the next call's
// submission: a frame of separate calls (detect, scale, two updates) is two submissions, not four,
// and every result is bit for bit that of a backend that submits each update on its own, on
// the host-visible reads too (a filter read, a model copy, many updates in a row).
TEST_F(VulkanBackendTest, DeferredUpdatesRunWithTheNextCallAndChangeNoResult) {
  const std::unique_ptr<Backend> made = ImmediateBackend();
  ASSERT_NE(made, nullptr);
  Backend& immediate = *made;
  VulkanBackendInfo* iinfo = AsVulkanBackend(&immediate);
  Backend& deferred = *vulkan_;
  const TranslationSpec spec = Spec({32, 32}, 0.3f);  // the colour histograms learn on the host
  ScaleSpec sspec;
  sspec.patch_px = {24, 20};
  auto td = deferred.CreateTranslationModel(spec), ti = immediate.CreateTranslationModel(spec);
  auto sd = deferred.CreateScaleModel(sspec), si = immediate.CreateScaleModel(sspec);
  ASSERT_TRUE(td.ok() && ti.ok() && sd.ok() && si.ok());
  const cv::Size2f target(56.f, 56.f);
  Window w{{320.f, 215.f}, {140.f, 140.f}};
  for (int i = 0; i < 6; ++i) {
    const Frame f = FrameOf(TexturedFrame(CV_8UC3, 70 + i), 7000 + static_cast<std::uint64_t>(i));
    const int before_d = info_->submission_count(), before_i = iinfo->submission_count();
    if (i > 0) {
      const TranslationDetectRequest rd{*td, w, true}, ri{*ti, w, true};
      std::vector<TranslationDetectResult> dd, di;
      ASSERT_TRUE(deferred.DetectTranslation(f, {&rd, 1}, &dd).ok());
      ASSERT_TRUE(immediate.DetectTranslation(f, {&ri, 1}, &di).ok());
      const std::string what = "frame " + std::to_string(i);
      EXPECT_EQ(dd[0].shift_cells, di[0].shift_cells) << what;
      EXPECT_EQ(dd[0].peak, di[0].peak) << what;
      EXPECT_EQ(dd[0].psr, di[0].psr) << what;
      EXPECT_EQ(dd[0].apce, di[0].apce) << what;
      EXPECT_EQ(
          cv::norm(kernels::MatOf(dd[0].response), kernels::MatOf(di[0].response), cv::NORM_INF),
          0.0)
          << what;
      w.center += cv::Point2f(dd[0].shift_cells.x, dd[0].shift_cells.y) * 4.f;
      const ScaleDetectRequest qd{*sd, w.center, target}, qi{*si, w.center, target};
      std::vector<ScaleDetectResult> ed, ei;
      ASSERT_TRUE(deferred.DetectScale(f, {&qd, 1}, &ed).ok());
      ASSERT_TRUE(immediate.DetectScale(f, {&qi, 1}, &ei).ok());
      EXPECT_EQ(ed[0].scale_factor, ei[0].scale_factor) << what;
      EXPECT_EQ(ed[0].psr, ei[0].psr) << what;
      EXPECT_EQ(ed[0].response, ei[0].response) << what;
    }
    const float rate = i == 0 ? 1.f : 0.2f;
    ASSERT_TRUE(deferred.UpdateTranslation(f, {{*td, w, rate}}).ok());
    ASSERT_TRUE(immediate.UpdateTranslation(f, {{*ti, w, rate}}).ok());
    ASSERT_TRUE(deferred.UpdateScale(f, {{*sd, w.center, target, rate}}).ok());
    ASSERT_TRUE(immediate.UpdateScale(f, {{*si, w.center, target, rate}}).ok());
    deferred.FrameDone(f.id);  // the deferred updates' regions are already staged
    immediate.FrameDone(f.id);
    if (i > 0) {
      EXPECT_EQ(info_->submission_count() - before_d, 2) << "frame " << i;
      EXPECT_EQ(iinfo->submission_count() - before_i, 4) << "frame " << i;
    }
  }
  // A filter read sees the last frame's deferred update.
  TranslationFilterState fd, fi;
  ASSERT_TRUE(deferred.ReadTranslationFilter(*td, &fd).ok());
  ASSERT_TRUE(immediate.ReadTranslationFilter(*ti, &fi).ok());
  for (int c = 0; c < kFeatureChannels; ++c) {
    EXPECT_EQ(
        cv::norm(kernels::MatOf(fd.numerators[c]), kernels::MatOf(fi.numerators[c]), cv::NORM_INF),
        0.0)
        << "channel " << c;
  }
  EXPECT_EQ(cv::norm(kernels::MatOf(fd.denominator), kernels::MatOf(fi.denominator), cv::NORM_INF),
            0.0);

  // Many updates in a row (a detector's training) run a few at a time, then a copy of the model
  // takes them all.
  const Frame g = FrameOf(TexturedFrame(CV_8UC3, 90), 7100);
  const int before = info_->submission_count();
  for (int k = 0; k < 10; ++k) {
    const Window wk{{300.f + 3.f * k, 210.f + 2.f * k}, w.size};
    ASSERT_TRUE(deferred.UpdateTranslation(g, {{*td, wk, 0.1f}}).ok());
    ASSERT_TRUE(immediate.UpdateTranslation(g, {{*ti, wk, 0.1f}}).ok());
  }
  EXPECT_LE(info_->submission_count() - before, 3);
  auto cd = deferred.CreateTranslationModel(spec), ci = immediate.CreateTranslationModel(spec);
  ASSERT_TRUE(cd.ok() && ci.ok());
  ASSERT_TRUE(deferred.CopyModel(*td, *cd).ok());
  ASSERT_TRUE(immediate.CopyModel(*ti, *ci).ok());
  const TranslationDetectRequest rd{*cd, w, false}, ri{*ci, w, false};
  std::vector<TranslationDetectResult> dd, di;
  ASSERT_TRUE(deferred.DetectTranslation(g, {&rd, 1}, &dd).ok());
  ASSERT_TRUE(immediate.DetectTranslation(g, {&ri, 1}, &di).ok());
  EXPECT_EQ(dd[0].psr, di[0].psr);
  EXPECT_EQ(dd[0].shift_cells, di[0].shift_cells);
  // Nothing is deferred now; Flush is a no-op, as on a backend that defers nothing.
  const int settled = info_->submission_count();
  EXPECT_TRUE(deferred.Flush().ok());
  EXPECT_TRUE(immediate.Flush().ok());
  EXPECT_EQ(info_->submission_count(), settled);
  EXPECT_EQ(iinfo->deferred_call_count(), 0);
  EXPECT_EQ(iinfo->validation_error_count(), 0);
}

// A new model (a session starting on a shared backend, a memory template) does not run the
// deferred updates early: its label goes into a slot no deferred work touches. Only a slot
// released while its old model's update is still deferred waits for that update. The filters
// are those of a backend that submits every update at once.
TEST_F(VulkanBackendTest, NewModelsLeaveDeferredUpdatesDeferred) {
  const std::unique_ptr<Backend> made = ImmediateBackend();
  ASSERT_NE(made, nullptr);
  Backend& immediate = *made;
  Backend& deferred = *vulkan_;
  const TranslationSpec spec = Spec({32, 32}, 0.f);
  const Frame f = FrameOf(TexturedFrame(CV_8UC3, 95), 9500);
  const Window w{{320.f, 215.f}, {140.f, 140.f}};
  auto ad = deferred.CreateTranslationModel(spec), ai = immediate.CreateTranslationModel(spec);
  auto cd = deferred.CreateTranslationModel(spec);
  ASSERT_TRUE(ad.ok() && ai.ok() && cd.ok());
  ASSERT_TRUE(deferred.UpdateTranslation(f, {{*ad, w, 1.f}, {*cd, w, 1.f}}).ok());
  ASSERT_TRUE(immediate.UpdateTranslation(f, {{*ai, w, 1.f}}).ok());
  ASSERT_TRUE(deferred.Flush().ok());
  const Window moved{{326.f, 211.f}, w.size};
  ASSERT_TRUE(deferred.UpdateTranslation(f, {{*ad, moved, 0.2f}}).ok());
  ASSERT_TRUE(immediate.UpdateTranslation(f, {{*ai, moved, 0.2f}}).ok());
  int before = info_->submission_count();
  auto bd = deferred.CreateTranslationModel(spec), bi = immediate.CreateTranslationModel(spec);
  ASSERT_TRUE(bd.ok() && bi.ok());
  EXPECT_EQ(info_->submission_count(), before) << "a new slot";
  // A model released with its update deferred: its slot's next model waits for the update.
  ASSERT_TRUE(deferred.UpdateTranslation(f, {{*cd, moved, 0.2f}}).ok());
  ASSERT_TRUE(deferred.ReleaseModel(*cd).ok());
  before = info_->submission_count();
  auto dd = deferred.CreateTranslationModel(spec);
  ASSERT_TRUE(dd.ok());
  EXPECT_EQ(info_->submission_count(), before + 1) << "a slot released with deferred work";
  // The new models learn and answer as on the immediate backend; A kept its deferred update.
  ASSERT_TRUE(deferred.UpdateTranslation(f, {{*bd, moved, 1.f}, {*dd, moved, 1.f}}).ok());
  ASSERT_TRUE(immediate.UpdateTranslation(f, {{*bi, moved, 1.f}}).ok());
  for (auto [d, i] : {std::pair{*ad, *ai}, std::pair{*bd, *bi}, std::pair{*dd, *bi}}) {
    TranslationFilterState sd, si;
    ASSERT_TRUE(deferred.ReadTranslationFilter(d, &sd).ok());
    ASSERT_TRUE(immediate.ReadTranslationFilter(i, &si).ok());
    for (int c = 0; c < kFeatureChannels; ++c) {
      EXPECT_EQ(cv::norm(kernels::MatOf(sd.numerators[c]), kernels::MatOf(si.numerators[c]),
                         cv::NORM_INF),
                0.0)
          << "model " << d << " channel " << c;
    }
    EXPECT_EQ(
        cv::norm(kernels::MatOf(sd.denominator), kernels::MatOf(si.denominator), cv::NORM_INF), 0.0)
        << "model " << d;
  }
  EXPECT_EQ(AsVulkanBackend(&immediate)->validation_error_count(), 0);
}

// Translation and scale at its peak in one call (Backend::DetectTranslationAndScale): on Vulkan
// one submission, the device choosing the best of several translation requests and centring the
// scale windows on its peak (clamped). Its results are those of the two separate calls at the
// host's ScaleCenterAtPeak, bit for bit, and within the usual tolerances of the CPU's.
TEST_F(VulkanBackendTest, ScaleAtTheTranslationPeakIsOneSubmission) {
  const TranslationSpec spec = Spec({32, 32}, 0.3f);
  auto [good_c, good_v] = Both(spec);
  auto [off_c, off_v] = Both(spec);
  const auto [sc, sv] = BothScale();
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, 21), 8001);
  const Window w{{320.f, 215.f}, {140.f, 140.f}};
  const Window elsewhere{{140.f, 380.f}, {140.f, 140.f}};
  const cv::Size2f target(56.f, 56.f);
  for (Backend* b : {cpu_.get(), vulkan_.get()}) {
    const bool v = b == vulkan_.get();
    ASSERT_TRUE(b->UpdateTranslation(f0, {{v ? good_v : good_c, w, 1.f}}).ok());
    ASSERT_TRUE(b->UpdateTranslation(f0, {{v ? off_v : off_c, elsewhere, 1.f}}).ok());
    ASSERT_TRUE(b->UpdateScale(f0, {{v ? sv : sc, w.center, target, 1.f}}).ok());
    ASSERT_TRUE(b->Flush().ok());
  }
  // The target moved by (6.5, -4) px; the better model is the second request.
  cv::Mat shifted;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 6.5, 0, 1, -4.0);
  cv::warpAffine(MatOf(f0.image), shifted, m, f0.image.size(), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  const Frame f1 = FrameOf(shifted, 8002);
  struct Case {
    std::string what;
    cv::Point2f lo, hi;  // center bounds
  };
  for (const Case& c : {Case{"free", {-1e4f, -1e4f}, {1e4f, 1e4f}},
                        Case{"clamped", {0.f, 0.f}, {322.f, 205.f}}}) {
    const ScaleAtPeakRequest qc{sc, target, c.lo, c.hi}, qv{sv, target, c.lo, c.hi};
    const std::vector<TranslationDetectRequest> rc{{off_c, w, false}, {good_c, w, false}};
    const std::vector<TranslationDetectRequest> rv{{off_v, w, false}, {good_v, w, false}};
    std::vector<TranslationDetectResult> tc, tv;
    ScaleDetectResult ec, ev;
    ASSERT_TRUE(cpu_->DetectTranslationAndScale(f1, rc, qc, &tc, &ec).ok());
    const int before = info_->submission_count();
    ASSERT_TRUE(vulkan_->DetectTranslationAndScale(f1, rv, qv, &tv, &ev).ok());
    EXPECT_EQ(info_->submission_count(), before + 1) << c.what;
    ASSERT_EQ(tv.size(), 2u);
    for (int i = 0; i < 2; ++i) ExpectSameDetection(tc[i], tv[i], c.what);
    EXPECT_GT(tv[1].psr, tv[0].psr) << c.what;
    EXPECT_NEAR(tv[1].shift_px.x, 6.5f, 1.f) << c.what;
    EXPECT_NEAR(tv[1].shift_px.y, -4.f, 1.f) << c.what;
    EXPECT_NEAR(ev.scale_factor, ec.scale_factor, 1e-4f) << c.what;
    EXPECT_NEAR(ev.psr, ec.psr, 0.01f * std::abs(ec.psr)) << c.what;
    // The same as the two calls at the host's center.
    const cv::Point2f center = ScaleCenterAtPeak(rv, tv, qv);
    if (c.what == "clamped") {
      EXPECT_EQ(center.x, 322.f);
      EXPECT_EQ(center.y, 205.f);
    }
    const ScaleDetectRequest at{sv, center, target};
    std::vector<ScaleDetectResult> two;
    ASSERT_TRUE(vulkan_->DetectScale(f1, {&at, 1}, &two).ok());
    EXPECT_EQ(ev.response, two[0].response) << c.what;
    EXPECT_EQ(ev.scale_factor, two[0].scale_factor) << c.what;
    EXPECT_EQ(ev.psr, two[0].psr) << c.what;
  }
  // Requests on models of two sizes (two pools) still answer, in two submissions.
  auto other = vulkan_->CreateTranslationModel(Spec({40, 32}, 0.f));
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{*other, w, 1.f}}).ok());
  const std::vector<TranslationDetectRequest> mixed{{good_v, w, false}, {*other, w, false}};
  const ScaleAtPeakRequest q{sv, target, {-1e4f, -1e4f}, {1e4f, 1e4f}};
  std::vector<TranslationDetectResult> t;
  ScaleDetectResult e;
  ASSERT_TRUE(vulkan_->DetectTranslationAndScale(f1, mixed, q, &t, &e).ok());
  ASSERT_EQ(t.size(), 2u);
  const ScaleDetectRequest at{sv, ScaleCenterAtPeak(mixed, t, q), target};
  std::vector<ScaleDetectResult> two;
  ASSERT_TRUE(vulkan_->DetectScale(f1, {&at, 1}, &two).ok());
  EXPECT_EQ(e.response, two[0].response);
  // Errors name the problem; nothing is left half done.
  EXPECT_EQ(vulkan_->DetectTranslationAndScale(f1, {}, q, &t, &e).code(),
            StatusCode::kInvalidArgument);
  const ScaleAtPeakRequest reversed{sv, target, {10.f, 10.f}, {5.f, 50.f}};
  const Status bad = vulkan_->DetectTranslationAndScale(f1, mixed, reversed, &t, &e);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(bad.message()).find("center bounds"), std::string::npos) << bad;
  const ScaleAtPeakRequest unknown{9999, target, {-1e4f, -1e4f}, {1e4f, 1e4f}};
  EXPECT_EQ(vulkan_->DetectTranslationAndScale(f1, mixed, unknown, &t, &e).code(),
            StatusCode::kNotFound);
  EXPECT_EQ(cpu_->DetectTranslationAndScale(f1, {}, q, &t, &e).code(),
            StatusCode::kInvalidArgument);
}

// The same over several frames (cameras sharing the backend, kernels/batching.h): one submission
// for every valid frame, whatever pools their models are in, each frame's results bit for bit
// those of its own call; a frame with a bad request gets its error alone, and a frame whose
// translation models are of two pools is still answered (in submissions of its own).
TEST_F(VulkanBackendTest, ScaleAtPeakOverSeveralFramesIsOneSubmission) {
  struct Camera {
    Frame frame;
    std::vector<TranslationDetectRequest> translation;
    ScaleAtPeakRequest scale;
  };
  const cv::Size2f target(56.f, 48.f);
  const auto train = [&](cv::Size cells, cv::Size scale_px, std::uint64_t seed, cv::Point2f at,
                         cv::Point2f moved) {
    Camera c;
    const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, seed), 9000 + seed);
    const Window w{at, {140.f, 140.f}};
    auto t = vulkan_->CreateTranslationModel(Spec(cells, 0.f));
    ScaleSpec sspec;
    sspec.patch_px = scale_px;
    auto s = vulkan_->CreateScaleModel(sspec);
    EXPECT_TRUE(t.ok() && s.ok());
    EXPECT_TRUE(vulkan_->UpdateTranslation(f0, {{*t, w, 1.f}}).ok());
    EXPECT_TRUE(vulkan_->UpdateScale(f0, {{*s, at, target, 1.f}}).ok());
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, moved.x, 0, 1, moved.y);
    cv::Mat shifted;
    cv::warpAffine(MatOf(f0.image), shifted, m, f0.image.size(), cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    c.frame = FrameOf(shifted, 9100 + seed);
    c.translation = {{*t, w, false}};
    c.scale = {*s, target, {0.f, 0.f}, {639.f, 479.f}};
    return c;
  };
  // Two translation pools (32x32 and 40x32 cells) and two scale pools (24x20 and 28x20 px).
  // Camera 2's target moved by a third of its window: the scale windows' center is far from
  // where the host prepared them (the middle of ScaleCenterReach).
  std::vector<Camera> cams{train({32, 32}, {24, 20}, 31, {320.f, 215.f}, {6.5f, -4.f}),
                           train({40, 32}, {24, 20}, 32, {200.f, 300.f}, {-3.f, 5.5f}),
                           train({32, 32}, {28, 20}, 33, {420.f, 180.f}, {-45.f, 40.f})};
  // A second request on each camera's frame: another window of its own model.
  for (Camera& c : cams) {
    TranslationDetectRequest r = c.translation[0];
    r.window.center += cv::Point2f(30.f, -20.f);
    c.translation.push_back(r);
  }
  Camera bad_scale = cams[0], bad_translation = cams[1];
  bad_scale.scale.model = 9999;
  bad_translation.translation[1].model = 9998;
  std::vector<TranslationAndScaleRequests> batch;
  for (const Camera* c : {&cams[0], &cams[1], &bad_scale, &bad_translation, &cams[2]}) {
    batch.push_back({c->frame, c->translation, c->scale});
  }
  ASSERT_TRUE(vulkan_->Flush().ok());
  const int before = info_->submission_count();
  std::vector<TranslationAndScaleResults> out;
  vulkan_->DetectTranslationAndScaleFrames(batch, &out);
  EXPECT_EQ(info_->submission_count(), before + 1);
  ASSERT_EQ(out.size(), 5u);
  for (int bad : {2, 3}) {
    EXPECT_EQ(out[bad].status.code(), StatusCode::kNotFound) << out[bad].status;
    EXPECT_TRUE(out[bad].translation.empty());
  }
  const auto expect_own_call = [&](const TranslationAndScaleResults& r, const Camera& c,
                                   const std::string& what) {
    ASSERT_TRUE(r.status.ok()) << what << ": " << r.status;
    std::vector<TranslationDetectResult> t;
    ScaleDetectResult s;
    ASSERT_TRUE(vulkan_->DetectTranslationAndScale(c.frame, c.translation, c.scale, &t, &s).ok());
    ASSERT_EQ(r.translation.size(), t.size()) << what;
    for (size_t i = 0; i < t.size(); ++i) {
      EXPECT_EQ(r.translation[i].shift_px, t[i].shift_px) << what;
      EXPECT_EQ(r.translation[i].psr, t[i].psr) << what;
    }
    EXPECT_EQ(r.scale.response, s.response) << what;
    EXPECT_EQ(r.scale.scale_factor, s.scale_factor) << what;
    // And those of the two calls: scale detection at the host's center.
    const ScaleDetectRequest at{c.scale.model, ScaleCenterAtPeak(c.translation, t, c.scale),
                                c.scale.base_size};
    std::vector<ScaleDetectResult> two;
    ASSERT_TRUE(vulkan_->DetectScale(c.frame, {&at, 1}, &two).ok()) << what;
    EXPECT_EQ(r.scale.response, two[0].response) << what;
  };
  expect_own_call(out[0], cams[0], "camera 0");
  expect_own_call(out[1], cams[1], "camera 1");
  expect_own_call(out[4], cams[2], "camera 2");
  EXPECT_NEAR(out[0].translation[0].shift_px.x, 6.5f, 1.f);
  EXPECT_NEAR(out[1].translation[0].shift_px.y, 5.5f, 1.f);
  EXPECT_NEAR(out[4].translation[0].shift_px.x, -45.f, 1.f);
  EXPECT_NEAR(out[4].translation[0].shift_px.y, 40.f, 1.f);

  // One frame's requests on models of two pools: answered, as its own call answers it.
  Camera mixed = cams[0];
  mixed.translation.push_back(cams[1].translation[0]);
  const std::vector<TranslationAndScaleRequests> two{
      {cams[2].frame, cams[2].translation, cams[2].scale},
      {mixed.frame, mixed.translation, mixed.scale}};
  vulkan_->DetectTranslationAndScaleFrames(two, &out);
  ASSERT_EQ(out.size(), 2u);
  expect_own_call(out[0], cams[2], "camera 2 beside a mixed frame");
  expect_own_call(out[1], mixed, "mixed pools");
}

// A tracker on the Vulkan backend: one submission per frame once it is tracking (translation,
// scale at its peak and the previous frame's updates), against four before (tools: profile);
// a long-term tracker too, which makes memory templates along the way.
TEST_F(VulkanBackendTest, TrackerFrameIsOneSubmission) {
  auto seq = sequence::MakeBuiltinSynthetic(sequence::SyntheticLook::kDay);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const int frames = 40;
  std::shared_ptr<Backend> shared = std::move(vulkan_);
  for (bool long_term : {false, true}) {
    const std::string what = long_term ? "long-term" : "short-term";
    TrackerOptions topts;
    topts.long_term = long_term;
    auto tracker = Tracker::Create(topts, shared);
    ASSERT_TRUE(tracker.ok()) << tracker.status();
    auto first = (*seq)->Frame(0);
    ASSERT_TRUE(first.ok());
    ASSERT_TRUE((*tracker)->Init(*first, *(*seq)->GroundTruth(0)).ok());
    const int before = info_->submission_count();
    int tracked = 0, templates = 0;
    for (int i = 1; i < frames; ++i) {
      auto frame = (*seq)->Frame(i);
      ASSERT_TRUE(frame.ok());
      auto r = (*tracker)->Update(*frame);
      ASSERT_TRUE(r.ok()) << r.status();
      tracked += r->status == TrackStatus::kTracking ? 1 : 0;
      templates += r->template_stored ? 1 : 0;
    }
    EXPECT_EQ(tracked, frames - 1) << what;
    EXPECT_EQ(info_->submission_count() - before, frames - 1) << what;
    if (long_term) {
      EXPECT_GE(templates, 2) << what;
    }
  }
  vulkan_ = nullptr;
  info_ = nullptr;  // the trackers' backend: TearDown does not look at it after them
  EXPECT_EQ(AsVulkanBackend(shared.get())->validation_error_count(), 0);
}

// With timestamps on, every submission's dispatches are kept until TakeDispatchTimings: a step of
// two submissions (translation, then scale) is broken down dispatch by dispatch, and results are
// those of a backend without timestamps. Without timestamps nothing is kept.
TEST_F(VulkanBackendTest, DispatchTimingsCoverEverySubmissionUntilTaken) {
  EXPECT_TRUE(info_->TakeDispatchTimings().empty());  // this fixture's backend has none
  VulkanBackendOptions options;
  options.validation = true;
  options.timestamps = true;
  auto timed = CreateVulkanBackend(options);
  ASSERT_TRUE(timed.ok()) << timed.status();
  VulkanBackendInfo* tinfo = AsVulkanBackend(timed->get());
  ASSERT_NE(tinfo, nullptr);
  const TranslationSpec spec = Spec({32, 32}, 0.f);
  auto mt = (*timed)->CreateTranslationModel(spec);
  auto mv = vulkan_->CreateTranslationModel(spec);
  ScaleSpec sspec;
  sspec.patch_px = {24, 20};
  auto st = (*timed)->CreateScaleModel(sspec);
  ASSERT_TRUE(mt.ok() && mv.ok() && st.ok());
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC1, 5), 301);
  const Window w{{320.f, 215.f}, {140.f, 140.f}};
  ASSERT_TRUE((*timed)->UpdateTranslation(f0, {{*mt, w, 1.f}}).ok());
  ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{*mv, w, 1.f}}).ok());
  ASSERT_TRUE((*timed)->UpdateScale(f0, {{*st, w.center, {56.f, 56.f}, 1.f}}).ok());
  ASSERT_TRUE((*timed)->Flush().ok());  // the deferred updates run (and are timed) now
  const bool supported = !tinfo->TakeDispatchTimings().empty();
  if (!supported) GTEST_SKIP() << "the device reports no timestamps";

  const TranslationDetectRequest rt{*mt, w, false}, rv{*mv, w, false};
  std::vector<TranslationDetectResult> dt, dv;
  ASSERT_TRUE((*timed)->DetectTranslation(f0, {&rt, 1}, &dt).ok());
  const int translation_dispatches = tinfo->last_dispatch_count();
  const ScaleDetectRequest sr{*st, w.center, {56.f, 56.f}};
  std::vector<ScaleDetectResult> ds;
  ASSERT_TRUE((*timed)->DetectScale(f0, {&sr, 1}, &ds).ok());
  const int scale_dispatches = tinfo->last_dispatch_count();
  const std::vector<vulkan::DispatchTiming> timings = tinfo->TakeDispatchTimings();
  EXPECT_EQ(static_cast<int>(timings.size()), translation_dispatches + scale_dispatches);
  std::set<std::string> labels;
  for (const vulkan::DispatchTiming& t : timings) {
    EXPECT_GE(t.milliseconds, 0.0) << t.label;
    labels.insert(t.label);
  }
  for (const char* want : {"sample", "fhog_histogram", "fhog_features", "correlate", "peak",
                           "scale_transform", "scale_peak"}) {
    EXPECT_EQ(labels.count(want), 1u) << want;
  }
  EXPECT_EQ(timings.back().label, "scale_peak");  // in submission order
  EXPECT_TRUE(tinfo->TakeDispatchTimings().empty());
  // The queries change nothing of the results.
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&rv, 1}, &dv).ok());
  EXPECT_NEAR(dt[0].psr, dv[0].psr, 1e-5f * std::abs(dv[0].psr));
  EXPECT_NEAR(dt[0].shift_cells.x, dv[0].shift_cells.x, 1e-5f);
  EXPECT_NEAR(dt[0].shift_cells.y, dv[0].shift_cells.y, 1e-5f);
  EXPECT_EQ(tinfo->validation_error_count(), 0);
}

// Overlapping blocks on one cell grid (the tracker's block search) share their features on both
// backends (kernels/window_groups.h): the union patch is sampled and fHOG'd once and every block
// cropped from it. Mixed with windows on their own and another model's windows in the same
// call, so that the results must come back in request order.
TEST_F(VulkanBackendTest, SharedFeatureBlocksMatchCpuInAMixedBatch) {
  for (float hist : {0.f, 0.3f}) {
    const std::string what = "hist " + std::to_string(hist);
    const TranslationSpec spec = Spec({32, 32}, hist);
    auto [mc, mv] = Both(spec);
    auto [oc, ov] = Both(Spec({24, 20}, 0.f));
    const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, 11, {1280, 720}), hist > 0.f ? 302u : 301u);
    const Window w0{{320.f, 215.f}, {140.f, 140.f}};
    const Window o0{{700.f, 400.f}, {96.f, 80.f}};
    for (auto [b, m, o] : {std::tuple{cpu_.get(), mc, oc}, std::tuple{vulkan_.get(), mv, ov}}) {
      ASSERT_TRUE(b->UpdateTranslation(f0, {{m, w0, 1.f}}).ok());
      ASSERT_TRUE(b->UpdateTranslation(f0, {{o, o0, 1.f}}).ok());
    }
    // 5x5 blocks 19 cells apart (4.375 px a cell) around (330, 220), an unaligned window of the
    // same model, and two windows of the other model on one grid.
    const float step = 19.f * 140.f / 32.f;
    std::vector<std::pair<int, Window>> order;  // (model 0 = spec, 1 = other), window
    order.push_back({1, {{690.f, 410.f}, {96.f, 80.f}}});
    for (int by = -2; by <= 2; ++by) {
      for (int bx = -2; bx <= 2; ++bx) {
        order.push_back({0, {{330.f + bx * step, 220.f + by * step}, {140.f, 140.f}}});
        if (by == 0 && bx == 0) order.push_back({0, {{333.3f, 217.1f}, {140.f, 140.f}}});
      }
    }
    order.push_back({1, {{690.f + 4 * 4.f, 410.f}, {96.f, 80.f}}});
    std::vector<TranslationDetectRequest> rq_c, rq_v;
    for (const auto& [which, w] : order) {
      rq_c.push_back({which == 0 ? mc : oc, w, false});
      rq_v.push_back({which == 0 ? mv : ov, w, false});
    }
    std::vector<TranslationDetectResult> rc, rv;
    ASSERT_TRUE(cpu_->DetectTranslation(f0, rq_c, &rc).ok());
    const Status sv = vulkan_->DetectTranslation(f0, rq_v, &rv);
    ASSERT_TRUE(sv.ok()) << sv;
    ASSERT_EQ(rv.size(), order.size());
    for (size_t i = 0; i < order.size(); ++i) {
      ExpectSameDetection(rc[i], rv[i], what + " request " + std::to_string(i));
    }
    // The middle block (request 13) and the unaligned window next to it (14) see the target.
    EXPECT_NEAR(rv[13].shift_cells.x, -10.f * 32.f / 140.f, 0.3) << what;
    EXPECT_NEAR(rv[13].shift_cells.y, -5.f * 32.f / 140.f, 0.3) << what;
    EXPECT_NEAR(rv[14].shift_cells.x, -13.3f * 32.f / 140.f, 0.3) << what;
    // The 25 blocks alone are one union: the dispatches of one window (sample, fHOG, FFT,
    // correlation, inverse FFT, peak) plus the crop, whatever the number of blocks.
    std::vector<TranslationDetectRequest> blocks;
    for (size_t i = 0; i < order.size(); ++i) {
      if (order[i].first == 0 && i != 14) blocks.push_back(rq_v[i]);
    }
    ASSERT_EQ(blocks.size(), 25u);
    ASSERT_TRUE(vulkan_->DetectTranslation(f0, blocks, &rv).ok());
    const int union_dispatches = info_->last_dispatch_count();
    ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&blocks[0], 1}, &rv).ok());
    EXPECT_EQ(union_dispatches, info_->last_dispatch_count() + 1) << what;
    // Each block, alone, gives what it gave in the shared batch, to the tolerance of fHOG's edge
    // cells (see kernels/window_groups.h).
    ASSERT_TRUE(vulkan_->DetectTranslation(f0, rq_v, &rv).ok());
    for (size_t i : {size_t{1}, size_t{13}, size_t{25}}) {
      std::vector<TranslationDetectResult> one;
      ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&rq_v[i], 1}, &one).ok());
      EXPECT_NEAR(one[0].shift_cells.x, rv[i].shift_cells.x, 0.02) << what << " " << i;
      EXPECT_NEAR(one[0].psr, rv[i].psr, 0.02 * std::abs(rv[i].psr)) << what << " " << i;
    }
  }
}

// Models correlated on one window (H_t with its memory templates, H_rd) share its spectra on the
// device too: only the first computes sample, fHOG and FFT; each result still matches the CPU,
// and learning two models from one window matches learning them one at a time.
TEST_F(VulkanBackendTest, ModelsOnOneWindowShareItsSpectra) {
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, 13), 401);
  const Window w0{{320.f, 215.f}, {150.f, 120.f}};
  std::vector<std::pair<ModelId, ModelId>> ids;
  for (int k = 0; k < 3; ++k) {
    ids.push_back(Both(Spec({40, 32}, k == 2 ? 0.3f : 0.f)));
    // Each model learns a different place.
    const Window wk{{300.f + 15.f * k, 205.f + 5.f * k}, w0.size};
    ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{ids.back().first, wk, 1.f}}).ok());
    ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{ids.back().second, wk, 1.f}}).ok());
  }
  std::vector<TranslationDetectRequest> rc, rv;
  for (const auto& [c, v] : ids) {
    rc.push_back({c, w0, false});
    rv.push_back({v, w0, false});
  }
  std::vector<TranslationDetectResult> oc, ov;
  ASSERT_TRUE(cpu_->DetectTranslation(f0, rc, &oc).ok());
  ASSERT_TRUE(vulkan_->Flush().ok());  // the deferred updates: not counted with the detection
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, rv, &ov).ok());
  const int shared_dispatches = info_->last_dispatch_count();
  for (size_t i = 0; i < ids.size(); ++i) ExpectSameDetection(oc[i], ov[i], "model " + std::to_string(i));
  EXPECT_NE(ov[0].shift_cells, ov[1].shift_cells);  // different models, different answers
  EXPECT_EQ(info_->last_translation_samples(), 1);  // one window's spectra for three models
  // Three models on one window: the dispatches of one.
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&rv[0], 1}, &ov).ok());
  EXPECT_EQ(shared_dispatches, info_->last_dispatch_count());
  // Two fresh models learn from one window in one call, as the CPU does one at a time.
  auto [a, av] = Both(Spec({40, 32}, 0.f));
  auto [b, bv] = Both(Spec({40, 32}, 0.f));
  ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{av, w0, 1.f}, {bv, w0, 1.f}}).ok());
  EXPECT_EQ(info_->last_translation_samples(), 1);
  ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{a, w0, 1.f}}).ok());
  ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{b, w0, 1.f}}).ok());
  const Frame f1 = FrameOf(TexturedFrame(CV_8UC3, 14), 402);
  for (auto [c, v] : {std::pair{a, av}, std::pair{b, bv}}) {
    const TranslationDetectRequest qc{c, w0, true}, qv{v, w0, true};
    ASSERT_TRUE(cpu_->DetectTranslation(f1, {&qc, 1}, &oc).ok());
    ASSERT_TRUE(vulkan_->DetectTranslation(f1, {&qv, 1}, &ov).ok());
    ExpectSameDetection(oc[0], ov[0], "learned together");
  }
}

TEST_F(VulkanBackendTest, ManyModelsOfSeveralSizesInOneCall) {
  // Ten models (the pool grows past its first capacity), two grid sizes, one call.
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC1, 3), 301);
  std::vector<std::pair<ModelId, ModelId>> ids;
  std::vector<Window> windows;
  for (int i = 0; i < 10; ++i) {
    const TranslationSpec spec = Spec(i % 2 ? cv::Size(32, 32) : cv::Size(40, 36), 0.f);
    ids.push_back(Both(spec));
    windows.push_back({{200.f + 25.f * i, 150.f + 12.f * i}, {120.f, 110.f}});
    ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{ids.back().first, windows.back(), 1.f}}).ok());
    ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{ids.back().second, windows.back(), 1.f}}).ok());
  }
  std::vector<TranslationDetectRequest> rq_c, rq_v;
  for (int i = 0; i < 10; ++i) {
    const Window w{windows[i].center + cv::Point2f(3.f, -2.f), windows[i].size};
    rq_c.push_back({ids[i].first, w, false});
    rq_v.push_back({ids[i].second, w, false});
  }
  std::vector<TranslationDetectResult> rc, rv;
  ASSERT_TRUE(cpu_->DetectTranslation(f0, rq_c, &rc).ok());
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, rq_v, &rv).ok());
  for (int i = 0; i < 10; ++i) ExpectSameDetection(rc[i], rv[i], "model " + std::to_string(i));
  // A copy (re-detector snapshot) answers like its source; release frees the slot.
  auto copy = vulkan_->CreateTranslationModel(Spec({32, 32}, 0.f));
  ASSERT_TRUE(copy.ok());
  ASSERT_TRUE(vulkan_->CopyModel(ids[1].second, *copy).ok());
  std::vector<TranslationDetectResult> rcopy;
  const TranslationDetectRequest rq{*copy, rq_v[1].window, false};
  ASSERT_TRUE(vulkan_->DetectTranslation(f0, {&rq, 1}, &rcopy).ok());
  ExpectSameDetection(rv[1], rcopy[0], "copy");
  EXPECT_TRUE(vulkan_->ReleaseModel(*copy).ok());
  EXPECT_EQ(vulkan_->ReleaseModel(*copy).code(), StatusCode::kNotFound);
  EXPECT_EQ(vulkan_->CopyModel(ids[0].second, ids[1].second).code(),
            StatusCode::kInvalidArgument);  // different sizes
}

TEST_F(VulkanBackendTest, ScaleMatchesCpu) {
  ScaleSpec spec;
  spec.num_scales = 33;
  spec.scale_step = 1.02f;
  spec.patch_px = {24, 20};
  spec.cell_size = 4;
  auto mc = cpu_->CreateScaleModel(spec);
  auto mv = vulkan_->CreateScaleModel(spec);
  ASSERT_TRUE(mc.ok() && mv.ok());
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC3, 5), 401);
  const cv::Point2f c{320.f, 215.f};
  const cv::Size2f base{44.f, 34.f};
  ASSERT_TRUE(cpu_->UpdateScale(f0, {{*mc, c, base, 1.f}}).ok());
  ASSERT_TRUE(vulkan_->UpdateScale(f0, {{*mv, c, base, 1.f}}).ok());
  for (float zoom : {1.f, 1.06f, 0.95f}) {
    cv::Mat zoomed;
    const cv::Mat m = cv::getRotationMatrix2D(c, 0.0, zoom);
    cv::warpAffine(MatOf(f0.image), zoomed, m, f0.image.size(), cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    const Frame f = FrameOf(zoomed, 402 + static_cast<std::uint64_t>(zoom * 100));
    std::vector<ScaleDetectResult> rc, rv;
    const ScaleDetectRequest qc{*mc, c, base}, qv{*mv, c, base};
    ASSERT_TRUE(cpu_->DetectScale(f, {&qc, 1}, &rc).ok());
    ASSERT_TRUE(vulkan_->DetectScale(f, {&qv, 1}, &rv).ok());
    const std::string what = "zoom " + std::to_string(zoom);
    ASSERT_EQ(rv[0].response.size(), rc[0].response.size());
    for (size_t n = 0; n < rc[0].response.size(); ++n) {
      EXPECT_NEAR(rv[0].response[n], rc[0].response[n], 2e-3) << what << " n " << n;
    }
    EXPECT_NEAR(rv[0].peak_offset, rc[0].peak_offset, 0.02) << what;
    EXPECT_NEAR(rv[0].scale_factor, rc[0].scale_factor, 1e-3) << what;
    EXPECT_NEAR(rv[0].psr, rc[0].psr, 0.01 * std::abs(rc[0].psr) + 1e-3) << what;
    ASSERT_TRUE(cpu_->UpdateScale(f, {{*mc, c, base, 0.025f}}).ok());
    ASSERT_TRUE(vulkan_->UpdateScale(f, {{*mv, c, base, 0.025f}}).ok());
  }
}

// Three cameras' trackers in one call over three frames (gray, BGR, thermal): each step is one
// submission for all of them, every frame's results match its own call on the CPU, and a frame
// with a bad request fails alone.
TEST_F(VulkanBackendTest, SeveralFramesInOneSubmissionMatchTheCpu) {
  const int types[3] = {CV_8UC1, CV_8UC3, CV_16UC1};
  std::vector<Frame> frames;
  std::vector<std::pair<ModelId, ModelId>> translation, scale;
  std::vector<Window> windows;
  ScaleSpec sspec;
  sspec.num_scales = 17;
  sspec.scale_step = 1.03f;
  sspec.patch_px = {24, 20};
  sspec.cell_size = 4;
  for (int c = 0; c < 3; ++c) {
    frames.push_back(
        FrameOf(TexturedFrame(types[c], 31 + c), 601u + static_cast<std::uint64_t>(c)));
    translation.push_back(Both(Spec({32, 30}, c == 1 ? 0.3f : 0.f)));
    auto sc = cpu_->CreateScaleModel(sspec);
    auto sv = vulkan_->CreateScaleModel(sspec);
    ASSERT_TRUE(sc.ok() && sv.ok());
    scale.push_back({*sc, *sv});
    windows.push_back({{250.f + 60.f * c, 200.f + 20.f * c}, {128.f, 112.f}});
  }
  // Learn: one call over the three frames on Vulkan, one call per frame on the CPU.
  std::vector<TranslationUpdateRequest> tu_v(3);
  std::vector<ScaleUpdateRequest> su_v(3);
  std::vector<FrameRequests<TranslationUpdateRequest>> tu;
  std::vector<FrameRequests<ScaleUpdateRequest>> su;
  for (int c = 0; c < 3; ++c) {
    tu_v[c] = {translation[c].second, windows[c], 1.f};
    su_v[c] = {scale[c].second, windows[c].center, {48.f, 40.f}, 1.f};
    Status s = cpu_->UpdateTranslation(frames[c], {{translation[c].first, windows[c], 1.f}});
    ASSERT_TRUE(s.ok()) << s;
    s = cpu_->UpdateScale(frames[c], {{scale[c].first, windows[c].center, {48.f, 40.f}, 1.f}});
    ASSERT_TRUE(s.ok()) << s;
    tu.push_back({frames[c], {&tu_v[c], 1}});
    su.push_back({frames[c], {&su_v[c], 1}});
  }
  std::vector<Status> status;
  // The updates are deferred (VulkanBackendOptions::defer_updates): one call each, recorded, no
  // submission of their own; they run in the detection's submission below.
  int before = info_->submission_count();
  const int deferred_before = info_->deferred_call_count();
  vulkan_->UpdateTranslationFrames(tu, &status);
  EXPECT_EQ(info_->submission_count(), before);
  EXPECT_EQ(info_->deferred_call_count(), deferred_before + 1);
  ASSERT_EQ(status.size(), 3u);
  for (const Status& s : status) ASSERT_TRUE(s.ok()) << s;
  vulkan_->UpdateScaleFrames(su, &status);
  for (const Status& s : status) ASSERT_TRUE(s.ok()) << s;
  EXPECT_EQ(info_->submission_count(), before);
  EXPECT_EQ(info_->deferred_call_count(), deferred_before + 2);

  // Detect on moved frames; frame 1 also asks for a model that does not exist.
  std::vector<Frame> moved;
  for (int c = 0; c < 3; ++c) {
    cv::Mat shifted;
    const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, 3.5 + c, 0, 1, -2.0);
    cv::warpAffine(MatOf(frames[c].image), shifted, m, frames[c].image.size(), cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    moved.push_back(FrameOf(shifted, 611u + static_cast<std::uint64_t>(c)));
  }
  // Two windows per frame (a local search and a neighbour) so that grouping across frames is
  // exercised; the same model sits in one pool for all three cameras.
  std::vector<std::vector<TranslationDetectRequest>> dv(3);
  std::vector<FrameRequests<TranslationDetectRequest>> dt;
  for (int c = 0; c < 3; ++c) {
    Window neighbour = windows[c];
    neighbour.center.x += 37.f;
    dv[c] = {{translation[c].second, windows[c], c == 2}, {translation[c].second, neighbour, false}};
    if (c == 1) dv[c].push_back({9999, windows[c], false});
  }
  for (int c = 0; c < 3; ++c) dt.push_back({moved[c], dv[c]});
  std::vector<FrameResults<TranslationDetectResult>> results;
  before = info_->submission_count();
  vulkan_->DetectTranslationFrames(dt, &results);
  EXPECT_EQ(info_->submission_count(), before + 1);
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[1].status.code(), StatusCode::kNotFound) << results[1].status;
  EXPECT_NE(results[1].status.message().find("9999"), std::string::npos);
  for (int c : {0, 2}) {
    ASSERT_TRUE(results[c].status.ok()) << results[c].status;
    ASSERT_EQ(results[c].results.size(), 2u);
    std::vector<TranslationDetectResult> rc;
    std::vector<TranslationDetectRequest> qc = dv[c];
    for (auto& q : qc) q.model = translation[c].first;
    ASSERT_TRUE(cpu_->DetectTranslation(moved[c], qc, &rc).ok());
    for (int i = 0; i < 2; ++i) {
      ExpectSameDetection(rc[i], results[c].results[i],
                          "camera " + std::to_string(c) + " window " + std::to_string(i));
    }
    EXPECT_GT(results[c].results[0].shift_cells.x, 0.5f);  // a real signal: the frame moved
  }
  EXPECT_FALSE(results[2].results[0].response.empty());
  // The bad frame changed nothing: alone and fixed, it answers as on the CPU.
  dv[1].pop_back();
  std::vector<TranslationDetectResult> alone, rc;
  ASSERT_TRUE(vulkan_->DetectTranslation(moved[1], dv[1], &alone).ok());
  std::vector<TranslationDetectRequest> qc = dv[1];
  for (auto& q : qc) q.model = translation[1].first;
  ASSERT_TRUE(cpu_->DetectTranslation(moved[1], qc, &rc).ok());
  ExpectSameDetection(rc[0], alone[0], "camera 1 alone");

  // A fault found only while preparing (camera 1's colour histograms on a gray frame) fails
  // that frame alone too.
  {
    const std::vector<FrameRequests<TranslationDetectRequest>> mixed = {
        {moved[0], {&dv[0][0], 1}}, {moved[0], {&dv[1][0], 1}}};
    vulkan_->DetectTranslationFrames(mixed, &results);
    ASSERT_EQ(results.size(), 2u);
    EXPECT_TRUE(results[0].status.ok()) << results[0].status;
    EXPECT_EQ(results[1].status.code(), StatusCode::kInvalidArgument) << results[1].status;
    EXPECT_NE(results[1].status.message().find("colour"), std::string::npos);
  }

  // Scale over the three frames.
  std::vector<ScaleDetectRequest> sd_v(3);
  std::vector<FrameRequests<ScaleDetectRequest>> sd;
  for (int c = 0; c < 3; ++c) {
    sd_v[c] = {scale[c].second, windows[c].center, {48.f, 40.f}};
    sd.push_back({moved[c], {&sd_v[c], 1}});
  }
  std::vector<FrameResults<ScaleDetectResult>> sresults;
  before = info_->submission_count();
  vulkan_->DetectScaleFrames(sd, &sresults);
  EXPECT_EQ(info_->submission_count(), before + 1);
  for (int c = 0; c < 3; ++c) {
    ASSERT_TRUE(sresults[c].status.ok()) << sresults[c].status;
    std::vector<ScaleDetectResult> r;
    const ScaleDetectRequest q{scale[c].first, windows[c].center, {48.f, 40.f}};
    ASSERT_TRUE(cpu_->DetectScale(moved[c], {&q, 1}, &r).ok());
    ASSERT_EQ(sresults[c].results.size(), 1u);
    for (size_t n = 0; n < r[0].response.size(); ++n) {
      EXPECT_NEAR(sresults[c].results[0].response[n], r[0].response[n], 2e-3)
          << "camera " << c << " n " << n;
    }
  }
}

// A filter trained on one backend and loaded into the other answers the same (a detector is
// trained on the CPU and runs on the GPU), and each backend reads back what was written.
TEST_F(VulkanBackendTest, FilterStateMovesBetweenBackends) {
  const TranslationSpec spec = Spec({36, 30}, 0.f);
  auto [mc, mv] = Both(spec);
  const Frame f0 = FrameOf(TexturedFrame(CV_8UC1, 3), 301);
  const Window w0{{320.f, 215.f}, {150.f, 125.f}};
  ASSERT_TRUE(cpu_->UpdateTranslation(f0, {{mc, w0, 1.f}}).ok());
  TranslationFilterState state;
  ASSERT_TRUE(cpu_->ReadTranslationFilter(mc, &state).ok());
  ASSERT_TRUE(vulkan_->WriteTranslationFilter(mv, state).ok());
  TranslationFilterState back;
  ASSERT_TRUE(vulkan_->ReadTranslationFilter(mv, &back).ok());
  ASSERT_EQ(back.numerators.size(), state.numerators.size());
  for (size_t c = 0; c < state.numerators.size(); ++c) {
    EXPECT_EQ(cv::norm(kernels::MatOf(back.numerators[c]), kernels::MatOf(state.numerators[c]),
                       cv::NORM_INF),
              0.0)
        << c;
  }
  EXPECT_EQ(
      cv::norm(kernels::MatOf(back.denominator), kernels::MatOf(state.denominator), cv::NORM_INF),
      0.0);

  cv::Mat shifted;
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, -4.5, 0, 1, 2.75);
  cv::warpAffine(MatOf(f0.image), shifted, m, f0.image.size(), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  const Frame f1 = FrameOf(shifted, 302);
  const TranslationDetectRequest rc{mc, w0, true};
  const TranslationDetectRequest rv{mv, w0, true};
  std::vector<TranslationDetectResult> oc, ov;
  ASSERT_TRUE(cpu_->DetectTranslation(f1, {&rc, 1}, &oc).ok());
  ASSERT_TRUE(vulkan_->DetectTranslation(f1, {&rv, 1}, &ov).ok());
  ExpectSameDetection(oc[0], ov[0], "loaded filter");

  // Vulkan's own training reads back as the CPU's, within float tolerance.
  const ModelId trained_v = vulkan_->CreateTranslationModel(spec).value();
  ASSERT_TRUE(vulkan_->UpdateTranslation(f0, {{trained_v, w0, 1.f}}).ok());
  ASSERT_TRUE(vulkan_->ReadTranslationFilter(trained_v, &back).ok());
  for (size_t c = 0; c < state.numerators.size(); ++c) {
    EXPECT_LT(cv::norm(kernels::MatOf(back.numerators[c]), kernels::MatOf(state.numerators[c]),
                       cv::NORM_INF),
              1e-3 * (1.0 + cv::norm(kernels::MatOf(state.numerators[c]), cv::NORM_INF)))
        << c;
  }
  const ModelId untrained = vulkan_->CreateTranslationModel(spec).value();
  EXPECT_EQ(vulkan_->ReadTranslationFilter(untrained, &back).code(),
            StatusCode::kFailedPrecondition);
  state.numerators.pop_back();
  EXPECT_EQ(vulkan_->WriteTranslationFilter(untrained, state).code(), StatusCode::kInvalidArgument);
}

TEST_F(VulkanBackendTest, BadRequestsAreClearErrors) {
  const Frame f = FrameOf(TexturedFrame(CV_8UC1, 9), 501);
  auto m = vulkan_->CreateTranslationModel(Spec({32, 32}, 0.f));
  ASSERT_TRUE(m.ok());
  std::vector<TranslationDetectResult> r;
  const TranslationDetectRequest untrained{*m, {{100.f, 100.f}, {80.f, 80.f}}, false};
  EXPECT_EQ(vulkan_->DetectTranslation(f, {&untrained, 1}, &r).code(),
            StatusCode::kFailedPrecondition);
  const TranslationDetectRequest unknown{999, {{100.f, 100.f}, {80.f, 80.f}}, false};
  EXPECT_EQ(vulkan_->DetectTranslation(f, {&unknown, 1}, &r).code(), StatusCode::kNotFound);
  EXPECT_EQ(vulkan_->UpdateTranslation(f, {{*m, {{1.f, 1.f}, {0.f, 5.f}}, 1.f}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(vulkan_->UpdateTranslation(f, {{*m, {{1.f, 1.f}, {50.f, 50.f}}, 1.5f}}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(
      vulkan_->UpdateTranslation(FrameOf(cv::Mat(), 0), {{*m, {{1.f, 1.f}, {50.f, 50.f}}, 1.f}})
          .code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(vulkan_->CreateTranslationModel(Spec({7, 32}, 0.f)).status().code(),
            StatusCode::kInvalidArgument);
  // The backend still works after the errors.
  EXPECT_TRUE(vulkan_->UpdateTranslation(f, {{*m, {{100.f, 100.f}, {80.f, 80.f}}, 1.f}}).ok());
  EXPECT_TRUE(vulkan_->DetectTranslation(f, {&untrained, 1}, &r).ok());
}

TEST_F(VulkanBackendTest, DeviceFailureEndsTheBackendAndAutoFallsBack) {
  const Frame f = FrameOf(TexturedFrame(CV_8UC1, 11), 601);
  auto m = vulkan_->CreateTranslationModel(Spec({32, 32}, 0.f));
  ASSERT_TRUE(m.ok());
  const TranslationUpdateRequest u{*m, {{100.f, 100.f}, {80.f, 80.f}}, 1.f};
  ASSERT_TRUE(vulkan_->UpdateTranslation(f, {&u, 1}).ok());
  std::vector<TranslationDetectResult> r;
  const TranslationDetectRequest d{*m, u.window, false};
  ASSERT_TRUE(vulkan_->DetectTranslation(f, {&d, 1}, &r).ok());
  info_->InjectDeviceLossForTesting();
  // The update is deferred: accepted, then the device fails under the call it runs with.
  ASSERT_TRUE(vulkan_->UpdateTranslation(f, {&u, 1}).ok());
  const Status lost = vulkan_->DetectTranslation(f, {&d, 1}, &r);
  EXPECT_EQ(lost.code(), StatusCode::kUnavailable) << lost;
  EXPECT_NE(std::string(lost.message()).find("DEVICE_LOST"), std::string::npos) << lost;
  // Every later call reports the same failure instead of touching the device.
  EXPECT_EQ(vulkan_->UpdateTranslation(f, {&u, 1}).code(), StatusCode::kUnavailable);
  EXPECT_EQ(vulkan_->Flush().code(), StatusCode::kUnavailable);
  EXPECT_EQ(vulkan_->DetectTranslation(f, {&d, 1}, &r).code(), StatusCode::kUnavailable);
  EXPECT_FALSE(VulkanUnhealthyReason().empty());
  // New work under "auto" goes to the CPU; "vulkan" can still be asked for explicitly.
  auto fallback = CreateBackend({"auto"});
  ASSERT_TRUE(fallback.ok());
  EXPECT_EQ((*fallback)->name(), "cpu");
}

TEST(CreateBackendTest, KindsOnThisMachine) {
  auto vk = CreateBackend({"vulkan"});
  if (vk.status().code() == StatusCode::kUnavailable) GTEST_SKIP() << vk.status();
  ASSERT_TRUE(vk.ok()) << vk.status();
  EXPECT_EQ((*vk)->name(), "vulkan");
  auto cpu = CreateBackend({"cpu"});
  ASSERT_TRUE(cpu.ok());
  EXPECT_EQ((*cpu)->name(), "cpu");
  // auto takes a GPU, never a CPU Vulkan device.
  auto automatic = CreateBackend({"auto"});
  ASSERT_TRUE(automatic.ok());
  EXPECT_EQ((*automatic)->name(), AsVulkanBackend(vk->get())->is_cpu_device() ? "cpu" : "vulkan");
  EXPECT_EQ(CreateBackend({"cuda"}).status().code(), StatusCode::kInvalidArgument);
}

// ------------------------------------------------------------------ whole-tracker parity

// The synthetic flights without the pole and the exit (the occlusion is where two trackers that
// differ by float rounding may legitimately part; see RealDevSequences), thermal and day. The
// thermal look agreed on all 159 frames while both backends transformed each feature channel
// alone; while only the device paired two real channels per transform (unpack_pairs.comp) the
// boxes parted at frame 128 (IoU 0.949, PSR 47.5 vs 46.6); since the CPU's own FFT pairs them
// too (kernels/cpu/fft_cpu.h) they agree on all 159 again. The day look agreed for 32-48 frames
// only while fHOG gave each pixel's vote to one orientation (a 1e-6 change of a pixel could move
// its whole vote); with the votes shared (kernels/cpu/fhog_cpu.h) it agrees on all 159 too.
// Parity asks for 100.
class VulkanTrackerParityTest : public ::testing::TestWithParam<sequence::SyntheticLook> {};

TEST_P(VulkanTrackerParityTest, SyntheticSequence) {
  if (!CreateBackend({"vulkan"}).ok()) GTEST_SKIP() << "no Vulkan device";
  sequence::SyntheticOptions options;
  options.look = GetParam();
  options.num_frames = 160;
  options.occlusion = false;
  options.exit_and_reentry = false;
  auto seq = sequence::SyntheticSequence::Create(options);
  ASSERT_TRUE(seq.ok()) << seq.status();
  const int agree = AgreeingFrames(**seq, 160);
  std::printf("[ PARITY   ] %s: %d frames agree\n", (*seq)->name().c_str(), agree);
  EXPECT_GE(agree, 159);
}

INSTANTIATE_TEST_SUITE_P(Looks, VulkanTrackerParityTest,
                         ::testing::Values(sequence::SyntheticLook::kThermal,
                                           sequence::SyntheticLook::kDay),
                         [](const ::testing::TestParamInfo<sequence::SyntheticLook>& look) {
                           return std::string(
                               look.param == sequence::SyntheticLook::kDay ? "Day" : "Thermal");
                         });

}  // namespace
}  // namespace wingman::kernels
