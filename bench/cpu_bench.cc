// wingman-cpu-bench: timings of the CPU backend's steps (fHOG, translation detect/update, scale
// detect/update) and of a whole Tracker::Update, on rendered frames, and of the CPU backend's FFT
// against OpenCV's cv::dft (the transform it replaced) and Eigen's FFT. Google Benchmark reports
// the mean; run with --benchmark_repetitions=10 --benchmark_report_aggregates_only=true for the
// median and spread. Threads: --threads=1 keeps the backend on one thread (default: its pool).
#include <benchmark/benchmark.h>

#include <cmath>
#include <complex>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "bench/eigen_fft2d.h"
#include "kernels/backend.h"
#include "kernels/cpu/fft_cpu.h"
#include "kernels/cpu/fhog_cpu.h"
#include "kernels/opencv_interop.h"
#include "service/tracker/tracker.h"

namespace {

using namespace wingman;

int g_threads = 0;  // BackendOptions::threads for every benchmark

// A 1280x720 BGR frame of smooth random texture (a UAV123-sized frame).
cv::Mat TextureFrame(std::uint64_t seed, int w = 1280, int h = 720) {
  cv::Mat f(h, w, CV_32FC3);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::NORMAL, 128.0, 60.0);
  cv::GaussianBlur(f, f, {0, 0}, 2.0);
  cv::Mat out;
  f.convertTo(out, CV_8UC3);
  return out;
}

void BM_Fhog(benchmark::State& state) {
  const int cells = static_cast<int>(state.range(0));
  cv::Mat patch((cells + 2) * 4, (cells + 2) * 4, CV_32FC1);
  cv::RNG(1).fill(patch, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(patch, patch, {0, 0}, 1.0);
  kernels::cpu::FeatureMap features;
  for (auto _ : state) {
    kernels::cpu::ComputeFhog(kernels::PlaneViewOf(patch), 4, &features);
    benchmark::DoNotOptimize(features.data.data());
  }
  state.SetItemsProcessed(state.iterations() * patch.total());  // pixels
}
// 40x40 cells: a translation window; 6 cells: a scale sample.
BENCHMARK(BM_Fhog)->Arg(6)->Arg(40);

// One backend step on a 40x40-cell translation model with histograms.
struct TranslationFixture {
  std::unique_ptr<kernels::Backend> backend;
  kernels::ModelId model = -1;
  kernels::Frame frame;
  kernels::Window window{{640.f, 360.f}, {160.f, 160.f}};

  TranslationFixture() {
    backend = std::move(kernels::CreateBackend({"cpu", g_threads}).value());
    kernels::TranslationSpec spec;
    spec.cells = {40, 40};
    spec.histogram_weight = 0.3f;
    spec.target_cells = {20.f, 20.f};
    model = backend->CreateTranslationModel(spec).value();
    frame = kernels::FrameOf(TextureFrame(2), 1);
    const kernels::TranslationUpdateRequest init{model, window, 1.f};
    if (!backend->UpdateTranslation(frame, {&init, 1}).ok()) std::abort();
  }
};

void BM_DetectTranslation(benchmark::State& state) {
  TranslationFixture fx;
  const kernels::TranslationDetectRequest req{fx.model, fx.window, false};
  std::vector<kernels::TranslationDetectResult> out;
  std::uint64_t id = 10;
  for (auto _ : state) {
    fx.frame.id = ++id;  // a new frame every time: no cached region
    if (!fx.backend->DetectTranslation(fx.frame, {&req, 1}, &out).ok()) std::abort();
  }
}
BENCHMARK(BM_DetectTranslation)->Unit(benchmark::kMicrosecond);

void BM_UpdateTranslation(benchmark::State& state) {
  TranslationFixture fx;
  const kernels::TranslationUpdateRequest req{fx.model, fx.window, 0.025f};
  std::uint64_t id = 10;
  for (auto _ : state) {
    fx.frame.id = ++id;
    if (!fx.backend->UpdateTranslation(fx.frame, {&req, 1}).ok()) std::abort();
  }
}
BENCHMARK(BM_UpdateTranslation)->Unit(benchmark::kMicrosecond);

// The 33-sample scale filter for a 56x36 target (scale samples of 512 px area).
void BM_DetectScale(benchmark::State& state) {
  auto backend = std::move(kernels::CreateBackend({"cpu", g_threads}).value());
  kernels::ScaleSpec spec;
  spec.patch_px = {28, 16};
  const kernels::ModelId model = backend->CreateScaleModel(spec).value();
  kernels::Frame frame = kernels::FrameOf(TextureFrame(3), 1);
  const kernels::ScaleUpdateRequest init{model, {640.f, 360.f}, {56.f, 36.f}, 1.f};
  if (!backend->UpdateScale(frame, {&init, 1}).ok()) std::abort();
  const kernels::ScaleDetectRequest req{model, {640.f, 360.f}, {56.f, 36.f}};
  std::vector<kernels::ScaleDetectResult> out;
  std::uint64_t id = 10;
  for (auto _ : state) {
    frame.id = ++id;
    if (!backend->DetectScale(frame, {&req, 1}, &out).ok()) std::abort();
  }
}
BENCHMARK(BM_DetectScale)->Unit(benchmark::kMicrosecond);

// A whole Tracker::Update (translation, scale, updates) on a target moving over texture.
void BM_TrackerUpdate(benchmark::State& state) {
  const cv::Mat background = TextureFrame(4);
  const cv::Mat target = TextureFrame(5, 56, 36);
  auto render = [&](int i) {
    cv::Mat f = background.clone();
    const int x = 600 + static_cast<int>(20 * std::sin(0.1 * i));
    const int y = 340 + static_cast<int>(10 * std::cos(0.13 * i));
    target.copyTo(f(cv::Rect(x, y, 56, 36)));
    return f;
  };
  std::vector<cv::Mat> frames;
  for (int i = 0; i < 64; ++i) frames.push_back(render(i));
  auto tracker = std::move(Tracker::Create(TrackerOptions{}, std::shared_ptr<kernels::Backend>(
      std::move(kernels::CreateBackend({"cpu", g_threads}).value()))).value());
  if (!tracker->Init(frames[0], {600.f, 340.f, 56.f, 36.f}).ok()) std::abort();
  int i = 1;
  for (auto _ : state) {
    auto r = tracker->Update(frames[i]);
    if (!r.ok()) std::abort();
    i = i % 63 + 1;
  }
  state.SetItemsProcessed(state.iterations());  // frames
}
BENCHMARK(BM_TrackerUpdate)->Unit(benchmark::kMicrosecond);

// The forward 2-D FFT of 32 real feature channels of n x n cells (one patch), three ways: the CPU
// backend's own transform (channel pairs as one complex transform, kernels/cpu/fft_cpu.h),
// OpenCV's cv::dft per channel, and Eigen's FFT (kissfft) rows then columns. Arg: n.
constexpr int kFftChannels = 32;

std::vector<cv::Mat> FftPlanes(int n) {
  std::vector<cv::Mat> planes(kFftChannels);
  cv::RNG rng(n);
  for (cv::Mat& p : planes) {
    p.create(n, n, CV_32FC1);
    rng.fill(p, cv::RNG::UNIFORM, -1.0, 1.0);
  }
  return planes;
}

void BM_FftOwn(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<cv::Mat> planes = FftPlanes(n);
  kernels::cpu::Fft2d fft(n, n);
  std::vector<float> a(2 * n * n), b(2 * n * n);
  for (auto _ : state) {
    for (int c = 0; c < kFftChannels; c += 2) {
      fft.ForwardRealPair(planes[c].ptr<float>(), planes[c + 1].ptr<float>(), a.data(), b.data());
    }
    benchmark::DoNotOptimize(a.data());
  }
}
BENCHMARK(BM_FftOwn)->Arg(32)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

void BM_FftOpenCv(benchmark::State& state) {
  const std::vector<cv::Mat> planes = FftPlanes(static_cast<int>(state.range(0)));
  cv::Mat spectrum;
  for (auto _ : state) {
    for (const cv::Mat& p : planes) cv::dft(p, spectrum, cv::DFT_COMPLEX_OUTPUT);
    benchmark::DoNotOptimize(spectrum.data);
  }
}
BENCHMARK(BM_FftOpenCv)->Arg(32)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

void BM_FftEigen(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<cv::Mat> planes = FftPlanes(n);
  bench::EigenFft2d fft(n, n);
  for (auto _ : state) {
    for (const cv::Mat& p : planes) benchmark::DoNotOptimize(fft.Forward(p.ptr<float>()).data());
  }
}
BENCHMARK(BM_FftEigen)->Arg(32)->Arg(64)->Arg(128)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  // Our own flag first: --threads=N (BackendOptions::threads).
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--threads=", 10) == 0) {
      g_threads = std::atoi(argv[i] + 10);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("backend", "cpu");
  benchmark::AddCustomContext("threads", g_threads == 1 ? "1" : "the backend's pool");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
