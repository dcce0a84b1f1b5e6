// The CPU backend's contract: model lifecycle and errors, batching, sub-cell translation and
// scale recovery on rendered frames.
#include "kernels/backend.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "kernels/cpu/thread_pool.h"
#include "tests/kernels/texture.h"

namespace wingman::kernels {
namespace {

using testing::Texture;

TranslationSpec Spec16() {
  TranslationSpec spec;
  spec.cells = {16, 16};
  spec.cell_size = 4;
  spec.label_sigma = 1.0f;
  spec.lambda = 1e-2f;
  return spec;
}

std::unique_ptr<Backend> Cpu() { return std::move(CreateBackend({"cpu"}).value()); }

// A textured 70x50 blob centred at (160, 120) on a flat 320x240 background, so that scale is
// visible in the features.
cv::Mat BlobFrame() {
  cv::Mat frame(240, 320, CV_8UC1, cv::Scalar(90));
  Texture(70, 50, 6).copyTo(frame(cv::Rect(125, 95, 70, 50)));
  return frame;
}

TEST(BackendFactoryTest, KindsAndErrors) {
  auto cpu = CreateBackend({"cpu"});
  ASSERT_TRUE(cpu.ok());
  EXPECT_EQ((*cpu)->name(), "cpu");
  auto automatic = CreateBackend({"auto"});
  ASSERT_TRUE(automatic.ok());
  auto bad = CreateBackend({"quantum"});
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("quantum"), std::string::npos);
}

// BackendOptions::threads = 1 keeps every step on the calling thread: one window and a batch,
// translation and scale, hand nothing to the worker pool; the default uses it.
TEST(BackendTest, OneThreadNeverUsesThePool) {
  if (cpu::ThreadPool::Shared().size() < 2) GTEST_SKIP() << "one hardware thread: no pool";
  for (int threads : {1, 0}) {
    SCOPED_TRACE(::testing::Message() << "threads " << threads);
    auto b = std::move(CreateBackend({"cpu", threads}).value());
    const Frame frame = FrameOf(Texture(640, 480, 3), 70 + threads);
    TranslationSpec spec = Spec16();
    spec.cells = {40, 40};  // fHOG in bands, 16 channel pairs: work the pool would take
    const ModelId t = b->CreateTranslationModel(spec).value();
    ScaleSpec sspec;
    sspec.patch_px = {32, 24};
    const ModelId sc = b->CreateScaleModel(sspec).value();
    const std::uint64_t before = cpu::ThreadPool::Shared().jobs_published();
    const Window w{{320.f, 240.f}, {160.f, 160.f}};
    ASSERT_TRUE(b->UpdateTranslation(frame, {{t, w, 1.f}}).ok());
    ASSERT_TRUE(b->UpdateScale(frame, {{sc, w.center, {64.f, 48.f}, 1.f}}).ok());
    std::vector<TranslationDetectResult> out;
    ASSERT_TRUE(b->DetectTranslation(frame, {{t, w, false}}, &out).ok());
    const TranslationDetectRequest two[] = {{t, w, false}, {t, {{300.f, 250.f}, w.size}, false}};
    ASSERT_TRUE(b->DetectTranslation(frame, two, &out).ok());
    std::vector<ScaleDetectResult> scale_out;
    ASSERT_TRUE(b->DetectScale(frame, {{sc, w.center, {64.f, 48.f}}}, &scale_out).ok());
    const std::uint64_t jobs = cpu::ThreadPool::Shared().jobs_published() - before;
    if (threads == 1) {
      EXPECT_EQ(jobs, 0u);
    } else {
      EXPECT_GT(jobs, 0u);
    }
  }
}

TEST(BackendTest, ModelLifecycleErrors) {
  auto b = Cpu();
  const Frame frame = FrameOf(Texture(128, 128, 1), 1);
  auto id = b->CreateTranslationModel(Spec16());
  ASSERT_TRUE(id.ok());
  std::vector<TranslationDetectResult> out;
  const TranslationDetectRequest req{*id, {{64.f, 64.f}, {64.f, 64.f}}, false};
  EXPECT_EQ(b->DetectTranslation(frame, {&req, 1}, &out).code(),
            StatusCode::kFailedPrecondition);  // untrained
  const TranslationDetectRequest unknown{*id + 100, req.window, false};
  EXPECT_EQ(b->DetectTranslation(frame, {&unknown, 1}, &out).code(), StatusCode::kNotFound);
  const TranslationUpdateRequest bad_window{*id, {{64.f, 64.f}, {0.f, 10.f}}, 1.f};
  EXPECT_EQ(b->UpdateTranslation(frame, {&bad_window, 1}).code(), StatusCode::kInvalidArgument);
  const TranslationUpdateRequest nan_window{*id, {{NAN, 64.f}, {10.f, 10.f}}, 1.f};
  EXPECT_EQ(b->UpdateTranslation(frame, {&nan_window, 1}).code(), StatusCode::kInvalidArgument);
  const Frame float_frame = FrameOf(cv::Mat(8, 8, CV_32FC1, cv::Scalar(0)), 2);
  const TranslationUpdateRequest ok_req{*id, req.window, 1.f};
  EXPECT_EQ(b->UpdateTranslation(float_frame, {&ok_req, 1}).code(), StatusCode::kInvalidArgument);
  TranslationSpec not_smooth = Spec16();
  not_smooth.cells = {14, 16};  // 14 = 2 * 7
  EXPECT_EQ(b->CreateTranslationModel(not_smooth).status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(b->ReleaseModel(*id).ok());
  EXPECT_EQ(b->ReleaseModel(*id).code(), StatusCode::kNotFound);
}

// Sub-cell accuracy: a model trained at the window centre, asked at a window moved by a
// fractional number of pixels, reports the target at minus that offset, to 0.65 px (the
// cosine window pulls the largest offset, 9 px = 2.25 cells, 0.60 px toward the centre).
TEST(BackendTest, RecoversSubCellTranslation) {
  auto b = Cpu();
  const Frame frame = FrameOf(Texture(256, 256, 3), 10);
  auto id = b->CreateTranslationModel(Spec16());
  ASSERT_TRUE(id.ok());
  const cv::Point2f c(128.f, 128.f);
  const TranslationUpdateRequest train{*id, {c, {64.f, 64.f}}, 1.f};
  ASSERT_TRUE(b->UpdateTranslation(frame, {&train, 1}).ok());
  for (const cv::Point2f d : {cv::Point2f(3.3f, -2.6f), cv::Point2f(-6.5f, 1.25f),
                              cv::Point2f(0.f, 0.f), cv::Point2f(9.f, 7.5f)}) {
    const TranslationDetectRequest req{*id, {c + d, {64.f, 64.f}}, true};
    std::vector<TranslationDetectResult> out;
    ASSERT_TRUE(b->DetectTranslation(frame, {&req, 1}, &out).ok());
    const float px_per_cell = 64.f / 16.f;
    EXPECT_NEAR(out[0].shift_cells.x * px_per_cell, -d.x, 0.65f) << d;
    EXPECT_NEAR(out[0].shift_cells.y * px_per_cell, -d.y, 0.65f) << d;
    EXPECT_GT(out[0].psr, 10.f);
    EXPECT_EQ(out[0].response.size(), cv::Size(16, 16));
  }
}

// A batch of requests gives the same results as the requests one by one.
TEST(BackendTest, BatchEqualsSingleCalls) {
  auto b = Cpu();
  const Frame frame = FrameOf(Texture(256, 256, 4), 20);
  std::vector<ModelId> ids;
  const cv::Point2f centers[] = {{60.f, 70.f}, {180.f, 150.f}, {128.f, 40.f}};
  for (const cv::Point2f& c : centers) {
    ids.push_back(b->CreateTranslationModel(Spec16()).value());
    const TranslationUpdateRequest train{ids.back(), {c, {48.f, 48.f}}, 1.f};
    ASSERT_TRUE(b->UpdateTranslation(frame, {&train, 1}).ok());
  }
  std::vector<TranslationDetectRequest> reqs;
  for (size_t i = 0; i < ids.size(); ++i) {
    reqs.push_back({ids[i], {centers[i] + cv::Point2f(2.f, -1.f), {48.f, 48.f}}, false});
  }
  std::vector<TranslationDetectResult> batch;
  ASSERT_TRUE(b->DetectTranslation(frame, reqs, &batch).ok());
  ASSERT_EQ(batch.size(), reqs.size());
  for (size_t i = 0; i < reqs.size(); ++i) {
    std::vector<TranslationDetectResult> one;
    ASSERT_TRUE(b->DetectTranslation(frame, {&reqs[i], 1}, &one).ok());
    EXPECT_EQ(batch[i].shift_cells, one[0].shift_cells);
    EXPECT_EQ(batch[i].psr, one[0].psr);
  }
}

// Models correlated on one window in one call (H_t with its memory templates, H_rd) share that
// window's spectra; each result is still exactly what the model gives alone, and a model with
// histograms beside one without keeps its own.
TEST(BackendTest, ModelsOnOneWindowGiveWhatTheyGiveAlone) {
  auto b = Cpu();
  const Frame frame = FrameOf(Texture(256, 256, 5), 21);
  std::vector<ModelId> ids;
  for (int k = 0; k < 4; ++k) {
    TranslationSpec spec = Spec16();
    if (k == 3) {
      spec.histogram_weight = 0.3f;
      spec.target_cells = {6.f, 6.f};
    }
    ids.push_back(b->CreateTranslationModel(spec).value());
    // Each model learns a different place.
    const TranslationUpdateRequest train{ids.back(), {{90.f + 20.f * k, 100.f}, {48.f, 48.f}}, 1.f};
    ASSERT_TRUE(b->UpdateTranslation(frame, {&train, 1}).ok());
  }
  const Window w{{105.f, 103.f}, {48.f, 48.f}};
  std::vector<TranslationDetectRequest> reqs;
  for (ModelId id : ids) reqs.push_back({id, w, false});
  reqs.push_back({ids[0], {{150.f, 130.f}, {48.f, 48.f}}, false});  // another window between
  reqs.push_back({ids[1], w, false});
  std::vector<TranslationDetectResult> batch;
  ASSERT_TRUE(b->DetectTranslation(frame, reqs, &batch).ok());
  for (size_t i = 0; i < reqs.size(); ++i) {
    std::vector<TranslationDetectResult> one;
    ASSERT_TRUE(b->DetectTranslation(frame, {&reqs[i], 1}, &one).ok());
    EXPECT_EQ(batch[i].shift_cells, one[0].shift_cells) << i;
    EXPECT_EQ(batch[i].psr, one[0].psr) << i;
    EXPECT_EQ(batch[i].apce, one[0].apce) << i;
  }
  EXPECT_NE(batch[0].shift_cells, batch[1].shift_cells);  // different models, different answers
  // Updates on one window: the same models as updating one at a time.
  auto c = Cpu();
  std::vector<ModelId> a_ids, c_ids;
  for (int k = 0; k < 2; ++k) {
    a_ids.push_back(b->CreateTranslationModel(Spec16()).value());
    c_ids.push_back(c->CreateTranslationModel(Spec16()).value());
  }
  const std::vector<TranslationUpdateRequest> both = {{a_ids[0], w, 1.f}, {a_ids[1], w, 1.f}};
  ASSERT_TRUE(b->UpdateTranslation(frame, both).ok());
  for (int k = 0; k < 2; ++k) {
    const TranslationUpdateRequest alone{c_ids[k], w, 1.f};
    ASSERT_TRUE(c->UpdateTranslation(frame, {&alone, 1}).ok());
  }
  for (int k = 0; k < 2; ++k) {
    TranslationFilterState sa, sc;
    ASSERT_TRUE(b->ReadTranslationFilter(a_ids[k], &sa).ok());
    ASSERT_TRUE(c->ReadTranslationFilter(c_ids[k], &sc).ok());
    ASSERT_EQ(sa.numerators.size(), sc.numerators.size());
    for (size_t ch = 0; ch < sa.numerators.size(); ++ch) {
      EXPECT_EQ(cv::norm(MatOf(sa.numerators[ch]), MatOf(sc.numerators[ch]), cv::NORM_INF), 0.0)
          << k << " " << ch;
    }
  }
}

TEST(BackendTest, CopyModelGivesIdenticalResponses) {
  auto b = Cpu();
  const Frame frame = FrameOf(Texture(200, 200, 5), 30);
  const ModelId a = b->CreateTranslationModel(Spec16()).value();
  const ModelId c = b->CreateTranslationModel(Spec16()).value();
  const TranslationUpdateRequest train{a, {{100.f, 100.f}, {64.f, 64.f}}, 1.f};
  ASSERT_TRUE(b->UpdateTranslation(frame, {&train, 1}).ok());
  ASSERT_TRUE(b->CopyModel(a, c).ok());
  const TranslationDetectRequest reqs[] = {{a, {{104.f, 98.f}, {64.f, 64.f}}, false},
                                           {c, {{104.f, 98.f}, {64.f, 64.f}}, false}};
  std::vector<TranslationDetectResult> out;
  ASSERT_TRUE(b->DetectTranslation(frame, reqs, &out).ok());
  EXPECT_EQ(out[0].shift_cells, out[1].shift_cells);
  EXPECT_EQ(out[0].psr, out[1].psr);
  TranslationSpec other = Spec16();
  other.cells = {20, 20};
  const ModelId d = b->CreateTranslationModel(other).value();
  EXPECT_EQ(b->CopyModel(a, d).code(), StatusCode::kInvalidArgument);
  // The copy is a snapshot: the source learning afterwards does not change it.
  const float copy_psr = out[1].psr;
  const Frame other_frame = FrameOf(Texture(200, 200, 6), 31);
  const TranslationUpdateRequest relearn{a, {{100.f, 100.f}, {64.f, 64.f}}, 0.5f};
  ASSERT_TRUE(b->UpdateTranslation(other_frame, {&relearn, 1}).ok());
  ASSERT_TRUE(b->DetectTranslation(frame, reqs, &out).ok());
  EXPECT_NE(out[0].psr, copy_psr);
  EXPECT_EQ(out[1].psr, copy_psr);
}

// A filter read from one model and written into another answers exactly as the original; the
// state is the mean of the samples when they were learned with rates 1, 1/2, 1/3 (how the
// detector trains); bad states are clear errors.
TEST(BackendTest, FilterStateRoundTripsAndAveragesSamples) {
  auto b = Cpu();
  const Frame f1 = FrameOf(Texture(200, 200, 7), 40);
  const Frame f2 = FrameOf(Texture(200, 200, 8), 41);
  const Frame f3 = FrameOf(Texture(200, 200, 9), 42);
  const Window w{{100.f, 100.f}, {64.f, 64.f}};
  const ModelId mean = b->CreateTranslationModel(Spec16()).value();
  const Frame* frames[] = {&f1, &f2, &f3};
  std::vector<TranslationFilterState> singles;
  for (int i = 0; i < 3; ++i) {
    const TranslationUpdateRequest add{mean, w, 1.f / (i + 1)};
    ASSERT_TRUE(b->UpdateTranslation(*frames[i], {&add, 1}).ok());
    const ModelId one = b->CreateTranslationModel(Spec16()).value();
    const TranslationUpdateRequest only{one, w, 1.f};
    ASSERT_TRUE(b->UpdateTranslation(*frames[i], {&only, 1}).ok());
    singles.emplace_back();
    ASSERT_TRUE(b->ReadTranslationFilter(one, &singles.back()).ok());
  }
  TranslationFilterState state;
  ASSERT_TRUE(b->ReadTranslationFilter(mean, &state).ok());
  ASSERT_EQ(static_cast<int>(state.numerators.size()), kFeatureChannels);
  for (int c = 0; c < kFeatureChannels; ++c) {
    const cv::Mat expected = (MatOf(singles[0].numerators[c]) + MatOf(singles[1].numerators[c]) +
                              MatOf(singles[2].numerators[c])) /
                             3.f;
    EXPECT_LT(cv::norm(MatOf(state.numerators[c]), expected, cv::NORM_INF),
              1e-4 * (1.0 + cv::norm(expected, cv::NORM_INF)))
        << "channel " << c;
  }
  const cv::Mat expected_b = (MatOf(singles[0].denominator) + MatOf(singles[1].denominator) +
                              MatOf(singles[2].denominator)) /
                             3.f;
  EXPECT_LT(cv::norm(MatOf(state.denominator), expected_b, cv::NORM_INF),
            1e-4 * (1.0 + cv::norm(expected_b, cv::NORM_INF)));

  const ModelId loaded = b->CreateTranslationModel(Spec16()).value();
  ASSERT_TRUE(b->WriteTranslationFilter(loaded, state).ok());
  const TranslationDetectRequest reqs[] = {{mean, {{103.f, 99.f}, {64.f, 64.f}}, true},
                                           {loaded, {{103.f, 99.f}, {64.f, 64.f}}, true}};
  std::vector<TranslationDetectResult> out;
  ASSERT_TRUE(b->DetectTranslation(f2, reqs, &out).ok());
  EXPECT_EQ(out[0].shift_cells, out[1].shift_cells);
  EXPECT_EQ(out[0].psr, out[1].psr);
  EXPECT_EQ(cv::norm(MatOf(out[0].response), MatOf(out[1].response), cv::NORM_INF), 0.0);

  const ModelId untrained = b->CreateTranslationModel(Spec16()).value();
  TranslationFilterState none;
  EXPECT_EQ(b->ReadTranslationFilter(untrained, &none).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(b->ReadTranslationFilter(9999, &none).code(), StatusCode::kNotFound);
  EXPECT_EQ(b->WriteTranslationFilter(9999, state).code(), StatusCode::kNotFound);
  TranslationSpec other = Spec16();
  other.cells = {20, 20};
  EXPECT_EQ(b->WriteTranslationFilter(b->CreateTranslationModel(other).value(), state).code(),
            StatusCode::kInvalidArgument);
  TranslationSpec with_histogram = Spec16();
  with_histogram.histogram_weight = 0.3f;
  with_histogram.target_cells = {6.f, 6.f};
  EXPECT_EQ(
      b->WriteTranslationFilter(b->CreateTranslationModel(with_histogram).value(), state).code(),
      StatusCode::kInvalidArgument);
  TranslationFilterState short_state = state;
  short_state.numerators.pop_back();
  EXPECT_EQ(b->WriteTranslationFilter(untrained, short_state).code(), StatusCode::kInvalidArgument);
}

// The scale filter recovers a known rescale: trained on a target of size s, asked with a
// current size 1.08 s, it answers a factor of about 1 / 1.08.
TEST(BackendTest, ScaleFilterRecoversKnownRescale) {
  auto b = Cpu();
  const Frame f = FrameOf(BlobFrame(), 40);
  ScaleSpec spec;
  spec.num_scales = 33;
  spec.scale_step = 1.02f;
  spec.patch_px = {28, 20};
  spec.label_sigma = 0.25f * std::sqrt(33.f);
  auto id = b->CreateScaleModel(spec);
  ASSERT_TRUE(id.ok());
  const cv::Point2f c(160.f, 120.f);
  const ScaleUpdateRequest train{*id, c, {70.f, 50.f}, 1.f};
  ASSERT_TRUE(b->UpdateScale(f, {&train, 1}).ok());
  for (float true_factor : {1.08f, 0.93f, 1.0f}) {
    const ScaleDetectRequest req{*id, c, {70.f * true_factor, 50.f * true_factor}};
    std::vector<ScaleDetectResult> out;
    ASSERT_TRUE(b->DetectScale(f, {&req, 1}, &out).ok());
    ASSERT_EQ(out[0].response.size(), 33u);
    EXPECT_NEAR(out[0].scale_factor * true_factor, 1.f, 0.025f) << true_factor;
  }
}

// ScaleCenterAtPeak and ScaleCenterReach against hand-computed cases: the best PSR wins (the
// first of equals), its window center plus shift_px, clamped; the reach is each window center
// +- half its window and one cell, the union clamped to the same bounds.
TEST(ScaleAtPeakTest, CenterAndReachByHand) {
  const std::vector<TranslationDetectRequest> reqs{{1, {{100.f, 50.f}, {40.f, 20.f}}, false},
                                                   {2, {{110.f, 60.f}, {40.f, 20.f}}, false},
                                                   {3, {{90.f, 40.f}, {40.f, 20.f}}, false}};
  std::vector<TranslationDetectResult> res(3);
  res[0].psr = 7.f;
  res[0].shift_px = {1.f, 1.f};
  res[1].psr = 9.f;
  res[1].shift_px = {-2.5f, 4.f};
  res[2].psr = 9.f;  // equal to the second: the second stays the best
  res[2].shift_px = {30.f, 30.f};
  const ScaleAtPeakRequest free{7, {10.f, 10.f}, {-1e4f, -1e4f}, {1e4f, 1e4f}};
  EXPECT_EQ(ScaleCenterAtPeak(reqs, res, free), cv::Point2f(107.5f, 64.f));
  const ScaleAtPeakRequest tight{7, {10.f, 10.f}, {0.f, 0.f}, {105.f, 62.f}};
  EXPECT_EQ(ScaleCenterAtPeak(reqs, res, tight), cv::Point2f(105.f, 62.f));
  // Reach, 8 x 4 cells of 5 x 5 px: half a window and a cell is 25 x 15 px, so x from
  // 90 - 25 = 65 to 110 + 25 = 135, y from 40 - 15 = 25 to 60 + 15 = 75.
  const std::vector<Size> cells(3, Size(8, 4));
  const Window reach = ScaleCenterReach(reqs, cells, free);
  EXPECT_EQ(reach.center, cv::Point2f(100.f, 50.f));
  EXPECT_EQ(reach.size, cv::Size2f(70.f, 50.f));
  const Window clamped = ScaleCenterReach(reqs, cells, tight);  // x 65..105, y 25..62
  EXPECT_EQ(clamped.center, cv::Point2f(85.f, 43.5f));
  EXPECT_EQ(clamped.size, cv::Size2f(40.f, 37.f));
  // The farthest shifts a window can give (the peak at a corner of the grid, refined by half a
  // cell outward) stay in: 4.5 x 2.5 cells of 5 px from the third window to the top left, from
  // the second to the bottom right.
  for (const auto& [best, shift] : {std::pair{2, cv::Point2f(-22.5f, -12.5f)},
                                    std::pair{1, cv::Point2f(22.5f, 12.5f)}}) {
    std::vector<TranslationDetectResult> far(3);
    far[best].psr = 10.f;
    far[best].shift_px = shift;
    const cv::Point2f c = ScaleCenterAtPeak(reqs, far, free);
    EXPECT_LE(std::abs(c.x - reach.center.x), 0.5f * reach.size.width) << best;
    EXPECT_LE(std::abs(c.y - reach.center.y), 0.5f * reach.size.height) << best;
  }
  // The request checks.
  EXPECT_TRUE(CheckScaleAtPeak(reqs, free).ok());
  EXPECT_EQ(CheckScaleAtPeak({}, free).code(), StatusCode::kInvalidArgument);
  const ScaleAtPeakRequest reversed{7, {10.f, 10.f}, {5.f, 0.f}, {4.f, 10.f}};
  EXPECT_EQ(CheckScaleAtPeak(reqs, reversed).code(), StatusCode::kInvalidArgument);
}

// The default DetectTranslationAndScale (the CPU's) is the two calls: translation, then scale at
// ScaleCenterAtPeak.
TEST(ScaleAtPeakTest, DefaultIsTheTwoCalls) {
  auto b = Cpu();
  const cv::Mat frame = BlobFrame();
  const Frame f = FrameOf(frame, 41);
  ScaleSpec sspec;
  sspec.patch_px = {28, 20};
  auto s = b->CreateScaleModel(sspec);
  auto t = b->CreateTranslationModel(Spec16());
  ASSERT_TRUE(s.ok() && t.ok());
  const Window w{{160.f, 120.f}, {96.f, 96.f}};
  ASSERT_TRUE(b->UpdateTranslation(f, {{*t, w, 1.f}}).ok());
  ASSERT_TRUE(b->UpdateScale(f, {{*s, w.center, {70.f, 50.f}, 1.f}}).ok());
  const Window moved{{163.f, 118.f}, w.size};
  const std::vector<TranslationDetectRequest> reqs{{*t, moved, false}};
  const ScaleAtPeakRequest q{*s, {70.f, 50.f}, {0.f, 0.f}, {320.f, 240.f}};
  std::vector<TranslationDetectResult> det;
  ScaleDetectResult scale;
  const Frame g = FrameOf(frame, 42);
  ASSERT_TRUE(b->DetectTranslationAndScale(g, reqs, q, &det, &scale).ok());
  ASSERT_EQ(det.size(), 1u);
  EXPECT_NEAR(det[0].shift_px.x, -3.f, 0.5f);
  EXPECT_NEAR(det[0].shift_px.y, 2.f, 0.5f);
  EXPECT_EQ(det[0].shift_px, ShiftToFramePx(det[0].shift_cells, moved, Spec16().cells));
  const ScaleDetectRequest at{*s, ScaleCenterAtPeak(reqs, det, q), {70.f, 50.f}};
  std::vector<ScaleDetectResult> two;
  const Frame h = FrameOf(frame, 43);  // a fresh frame id: nothing cached from the call above
  ASSERT_TRUE(b->DetectScale(h, {&at, 1}, &two).ok());
  EXPECT_EQ(scale.response, two[0].response);
  EXPECT_EQ(scale.scale_factor, two[0].scale_factor);
  EXPECT_EQ(b->DetectTranslationAndScale(g, {}, q, &det, &scale).code(),
            StatusCode::kInvalidArgument);
  const ScaleAtPeakRequest unknown{*s + 100, {70.f, 50.f}, {0.f, 0.f}, {320.f, 240.f}};
  EXPECT_EQ(b->DetectTranslationAndScale(g, reqs, unknown, &det, &scale).code(),
            StatusCode::kNotFound);
  // Over several frames: each frame as its own call; a bad frame fails alone, with no results.
  const std::vector<TranslationAndScaleRequests> batch{
      {g, reqs, q}, {g, reqs, unknown}, {h, reqs, q}};
  std::vector<TranslationAndScaleResults> out;
  b->DetectTranslationAndScaleFrames(batch, &out);
  ASSERT_EQ(out.size(), 3u);
  for (int i : {0, 2}) {
    ASSERT_TRUE(out[i].status.ok()) << out[i].status;
    ASSERT_EQ(out[i].translation.size(), 1u);
    EXPECT_EQ(out[i].translation[0].shift_px, det[0].shift_px);
    EXPECT_EQ(out[i].scale.response, scale.response);
  }
  EXPECT_EQ(out[1].status.code(), StatusCode::kNotFound);
  EXPECT_TRUE(out[1].translation.empty());
}

TEST(BackendTest, ScaleSpecValidation) {
  auto b = Cpu();
  ScaleSpec spec;
  spec.patch_px = {16, 16};
  spec.num_scales = 32;  // even
  EXPECT_EQ(b->CreateScaleModel(spec).status().code(), StatusCode::kInvalidArgument);
  spec.num_scales = 33;
  spec.patch_px = {18, 16};  // not a multiple of the cell
  EXPECT_EQ(b->CreateScaleModel(spec).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace wingman::kernels
