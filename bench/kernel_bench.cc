// wingman-kernel-bench: the compute kernels and the whole per-frame chain, CPU backend and
// Vulkan backend side by side in one run, at the feature-map sizes the tracker uses (32x32,
// 64x64, 128x128 cells) and batches of 1, 9, 25 and 64 patches. Prints one table (median and p95
// latency, patches/s, Vulkan/CPU ratio) and, with --csv FILE, one row per measurement:
//   backend,device,kernel,size,batch,median_us,p95_us,patches_per_s
//
// Kernels (each timed as one call: recording + one submission + wait on Vulkan):
//   features   sampling + fHOG + intensity + cosine window of `batch` patches
//   fft        forward 2-D FFT of 32 real channels per patch (Vulkan: as 16 complex pairs, then
//              unpack_pairs.comp, as the backend runs it)
//   correlate  eq. 7 over 32 channels + inverse 2-D FFT of the response
//   peak       peak, sub-cell shift, PSR and APCE of each response
//   detect     a block search: translation detection of `batch` blocks (n x n on a grid of
//              whole cells, as the tracker places them) in one call
//   scale      the 33-sample scale filter (sampling, fHOG, transform, correlation, reductions)
//   frame      a tracker frame for each of `batch` targets on one frame: translation
//              detection, then scale detection at its peak, through kernels::Backend (what the
//              tracker calls: DetectTranslationAndScale), in one call over the targets
//   cameras    the same for `batch` targets on `batch` frames of their own (several cameras or
//              sessions sharing one backend, DetectTranslationAndScaleFrames)
// plus an alternative to the CPU backend's own FFT (kernels/cpu/fft_cpu.h), the same transform:
// backend "cpu-eigen" (Eigen's FFT). OpenCV's cv::dft, the transform the CPU backend used before,
// is measured against the own one by wingman-cpu-bench (BM_Fft*): this binary needs nothing but
// the kernels library and the Vulkan loader, so that it runs on GPU machines without OpenCV.
//
// --dispatch-csv FILE also runs detect, scale, frame and cameras on a second Vulkan backend with
// timestamp queries and breaks each step's device time down by dispatch (median over the runs
// of each dispatch label's summed GPU time), printed after the table and written as
//   device,kernel,size,batch,dispatch,count,median_us,share
// with more rows per step: dispatch "gpu_total" (all dispatches), "wall" (the step's wall-clock
// time on that backend), and the host's part of it: "host_prepare" (source regions, sampling
// parameters, uploads), "host_submit_wait" (submission and the wait on the fence, the device's
// execution inside) and "host_other" (recording, reading results).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <unsupported/Eigen/FFT>
#include <utility>
#include <vector>

#include "bench/eigen_fft2d.h"
#include "kernels/backend.h"
#include "kernels/cpu/backend_cpu.h"
#include "kernels/cpu/fft_cpu.h"
#include "kernels/cpu/fhog_cpu.h"
#include "kernels/cpu/patch_cpu.h"
#include "kernels/cpu/spectral_cpu.h"
#include "kernels/types.h"
#include "kernels/vulkan/backend_vulkan.h"
#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/features_vulkan.h"
#include "kernels/vulkan/fft_vulkan.h"
#include "kernels/vulkan/response_vulkan.h"
#include "kernels/vulkan/spectral_vulkan.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::bench {
namespace {

using kernels::vulkan::Buffer;
using kernels::vulkan::VulkanContext;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string csv;
  std::string dispatch_csv;  // per-dispatch breakdown (timestamps) of the Vulkan steps
  bool quick = false;  // one small size, batches 1 and 25, few repetitions (CI smoke run)
  int device = -1;
  double budget_s = 0.4;  // time per measurement
  std::vector<int> sizes = {32, 64, 128};
  std::vector<int> batches = {1, 9, 25, 64};
};

struct Row {
  std::string backend, device, kernel;
  int size = 0, batch = 0;
  double median_us = 0, p95_us = 0, patches_per_s = 0;
};

// One dispatch label of one step on the timestamped Vulkan backend.
struct DispatchRow {
  std::string kernel, dispatch;
  int size = 0, batch = 0;
  int count = 0;         // dispatches with this label in one run of the step
  double median_us = 0;  // median over the runs of their summed GPU time
  double share = 0;      // of the median gpu_total
};

// Runs fn until the budget is spent (at least 3, at most 200 times, after one warm-up call).
std::vector<double> Time(const std::function<bool()>& fn, double budget_s, int min_reps = 3) {
  std::vector<double> us;
  if (!fn()) return us;  // warm-up; a failure yields no samples
  const auto start = Clock::now();
  while (static_cast<int>(us.size()) < min_reps ||
         (std::chrono::duration<double>(Clock::now() - start).count() < budget_s &&
          us.size() < 200)) {
    const auto t0 = Clock::now();
    if (!fn()) return {};
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  return us;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::string CpuName() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(colon + 2);
    }
  }
  return "unknown CPU";
}

// A frame of smooth random BGR texture: uniform noise blurred (a Gaussian of sigma 2.5 px, border
// replicated), stretched to the 8-bit range. It keeps its pixels; `view` shows them.
struct TextureFrame {
  std::vector<std::uint8_t> pixels;
  kernels::ImageView view;
  kernels::Frame frame(std::uint64_t id) const { return {view, id, nullptr}; }
};

TextureFrame RandomFrame(kernels::Size size, std::uint64_t seed) {
  const int w = size.width, h = size.height;
  std::mt19937 rng(static_cast<std::uint32_t>(seed));
  std::uniform_real_distribution<float> uniform(0.f, 255.f);
  std::vector<float> noise(static_cast<std::size_t>(w) * h * 3);
  for (float& v : noise) v = uniform(rng);
  constexpr int kRadius = 8;
  constexpr double kSigma = 2.5;
  float taps[2 * kRadius + 1];
  double sum = 0.0;
  for (int i = -kRadius; i <= kRadius; ++i) sum += std::exp(-0.5 * i * i / (kSigma * kSigma));
  for (int i = -kRadius; i <= kRadius; ++i) {
    taps[i + kRadius] = static_cast<float>(std::exp(-0.5 * i * i / (kSigma * kSigma)) / sum);
  }
  // Separable: along the rows into `tmp`, then down the columns back into `noise`. `step` is the
  // distance of neighbours along the pass (floats), `n` their count.
  const auto blur = [&](const std::vector<float>& in, std::vector<float>* out, bool rows) {
    const int n = rows ? w : h;
    const std::size_t step = rows ? 3 : static_cast<std::size_t>(w) * 3;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int at = rows ? x : y;
        for (int c = 0; c < 3; ++c) {
          const std::size_t here = (static_cast<std::size_t>(y) * w + x) * 3 + c;
          const float* base = in.data() + here - at * step;  // this line's first value
          float acc = 0.f;
          for (int i = -kRadius; i <= kRadius; ++i) {
            acc += taps[i + kRadius] * base[std::clamp(at + i, 0, n - 1) * step];
          }
          (*out)[here] = acc;
        }
      }
    }
  };
  std::vector<float> tmp(noise.size());
  blur(noise, &tmp, true);
  blur(tmp, &noise, false);
  const auto [lo, hi] = std::minmax_element(noise.begin(), noise.end());
  const float scale = *hi > *lo ? 255.f / (*hi - *lo) : 0.f, offset = *lo;
  TextureFrame out;
  out.pixels.resize(noise.size());
  for (std::size_t i = 0; i < noise.size(); ++i) {
    out.pixels[i] = static_cast<std::uint8_t>(std::lround((noise[i] - offset) * scale));
  }
  out.view = {out.pixels.data(), w, h, static_cast<std::size_t>(w) * 3,
              kernels::PixelFormat::kBgr8};
  return out;
}

class Bench {
 public:
  explicit Bench(Options options) : options_(std::move(options)) {}

  int Run() {
    cpu_device_ = CpuName();
    kernels::vulkan::VulkanContextOptions copts;
    copts.device_index = options_.device;
    auto context = VulkanContext::Create(copts);
    if (!context.ok()) {
      std::cerr << "wingman-kernel-bench: no Vulkan device (" << context.status().message()
                << "); measuring the CPU only\n";
    } else {
      context_ = *std::move(context);
      vk_device_ = context_->device_name();
      if (!SetUpVulkan()) return 1;
    }
    std::printf("CPU: %s\nVulkan: %s\n\n", cpu_device_.c_str(),
                context_ ? vk_device_.c_str() : "none");
    for (int size : options_.sizes) {
      for (int batch : options_.batches) {
        MeasureKernels(size, batch);
      }
    }
    PrintTable();
    if (!options_.dispatch_csv.empty()) PrintDispatches();
    if (!options_.csv.empty() && !WriteCsv()) return 1;
    if (!options_.dispatch_csv.empty() && !WriteDispatchCsv()) return 1;
    return 0;
  }

 private:
  bool SetUpVulkan() {
    auto recorder = kernels::vulkan::Recorder::Create(*context_);
    auto fft = kernels::vulkan::FftKernels::Create(*context_);
    auto features = kernels::vulkan::FeatureKernels::Create(*context_);
    auto spectral = kernels::vulkan::SpectralKernels::Create(*context_);
    auto response = kernels::vulkan::ResponseKernels::Create(*context_);
    for (const kernels::vulkan::Status& s : {recorder.status(), fft.status(), features.status(),
                                             spectral.status(), response.status()}) {
      if (!s.ok()) {
        std::cerr << "wingman-kernel-bench: Vulkan setup failed: " << s << "\n";
        return false;
      }
    }
    recorder_ = *std::move(recorder);
    fft_ = *std::move(fft);
    features_ = *std::move(features);
    spectral_ = *std::move(spectral);
    response_ = *std::move(response);
    return true;
  }

  void Add(const std::string& backend, const std::string& kernel, int size, int batch,
           const std::vector<double>& us) {
    if (us.empty()) return;
    Row r;
    r.backend = backend;
    r.device = backend == "vulkan" ? vk_device_ : cpu_device_;
    r.kernel = kernel;
    r.size = size;
    r.batch = batch;
    r.median_us = Quantile(us, 0.5);
    r.p95_us = Quantile(us, 0.95);
    r.patches_per_s = batch / (r.median_us * 1e-6);
    rows_.push_back(r);
    std::fprintf(stderr, "  %-9s %-10s %3dx%-3d batch %2d: median %9.1f us\n", backend.c_str(),
                 kernel.c_str(), size, size, batch, r.median_us);
  }

  kernels::vulkan::Result<Buffer> Make(std::size_t bytes) { return context_->CreateBuffer(bytes); }

  // Measures every kernel of one (size, batch) on both backends.
  void MeasureKernels(int size, int batch) {
    const int n = size * size;
    const int channels = kernels::kFeatureChannels;
    const int cell = 4;
    const int patch_side = (size + 2) * cell;
    // Vulkan buffers of this configuration; skipped where they exceed the device's limit.
    const std::size_t spectra_bytes = sizeof(float) * 2 * channels * n * batch;
    const bool vk = context_ && spectra_bytes <= context_->limits().maxStorageBufferRange;
    if (context_ && !vk) {
      std::fprintf(stderr, "  vulkan: %dx%d batch %d skipped (%zu MiB > maxStorageBufferRange)\n",
                   size, size, batch, spectra_bytes >> 20);
    }
    const double budget = options_.budget_s;

    // Source frame and windows (the batch's patches sit at different places).
    const kernels::Size frame_size(std::max(1280, patch_side * 3), std::max(720, patch_side * 3));
    const TextureFrame frame = RandomFrame(frame_size, 7 + size);
    std::vector<kernels::Window> windows;
    for (int i = 0; i < batch; ++i) {
      const float fx = 0.3f + 0.4f * ((i * 37) % 64) / 64.f;
      const float fy = 0.3f + 0.4f * ((i * 11) % 64) / 64.f;
      windows.push_back({{fx * frame_size.width, fy * frame_size.height},
                         {static_cast<float>(size * cell), static_cast<float>(size * cell)}});
    }
    kernels::cpu::SourceRegion region;
    kernels::cpu::ExtractRegion(frame.view, {0, 0, frame_size.width, frame_size.height}, 1, false,
                                &region);
    const kernels::Size window_px(size * cell, size * cell);
    const kernels::Size patch_px(patch_side, patch_side);

    // ---- features
    {
      kernels::Plane patch;
      kernels::cpu::FeatureMap fm;
      Add("cpu", "features", size, batch, Time([&] {
            for (int i = 0; i < batch; ++i) {
              kernels::cpu::SampleBilinear(region, windows[i], window_px, patch_px, &patch);
              kernels::cpu::ComputeFhog(patch, cell, &fm);
            }
            return true;
          }, budget));
    }
    std::unique_ptr<VkSet> set;
    if (vk) {
      set = MakeVkSet(size, batch, region, windows, window_px, patch_px);
      if (set == nullptr) return;
      Add("vulkan", "features", size, batch, Time([&] {
            return RecordFeatures(*set, size, batch) && Submit();
          }, budget));
    }

    // ---- fft (forward, 32 channels per patch)
    {
      std::mt19937 rng(static_cast<std::uint32_t>(size));
      std::uniform_real_distribution<float> uniform(-1.f, 1.f);
      std::vector<kernels::Plane> planes(channels, kernels::Plane(size, size));
      for (kernels::Plane& p : planes) {
        for (std::size_t i = 0; i < p.total(); ++i) p.data()[i] = uniform(rng);
      }
      // The CPU backend's transform (kernels/cpu/fft_cpu.h): channel pairs as one complex map.
      kernels::cpu::Fft2d own(size, size);
      std::vector<float> spec_a(2 * static_cast<std::size_t>(n)), spec_b(spec_a.size());
      Add("cpu", "fft", size, batch, Time([&] {
            for (int i = 0; i < batch; ++i) {
              for (int c = 0; c + 1 < channels; c += 2) {
                own.ForwardRealPair(planes[c].data(), planes[c + 1].data(), spec_a.data(),
                                    spec_b.data());
              }
            }
            return true;
          }, budget));
      // The alternative: Eigen's FFT (kissfft, MPL-2.0), rows then columns.
      EigenFft2d eigen_fft(size, size);
      Add("cpu-eigen", "fft", size, batch, Time([&] {
            for (int i = 0; i < batch; ++i) {
              for (int c = 0; c < channels; ++c) eigen_fft.Forward(planes[c].data());
            }
            return true;
          }, budget));
    }
    if (vk) {
      // As the backend runs it: the 32 real channels as 16 complex images (channel pairs),
      // then their spectra separated (unpack_pairs.comp) into the 32 channels' spectra.
      const std::uint32_t pairs = static_cast<std::uint32_t>(batch * channels / 2);
      Add("vulkan", "fft", size, batch, Time([&] {
            return fft_->Record2D(recorder_.get(), set->packed, size, size, pairs, false).ok() &&
                   fft_->RecordUnpackPairs(recorder_.get(), set->packed, set->features, size,
                                           size, pairs)
                       .ok() &&
                   Submit();
          }, budget));
    }

    // ---- correlate (+ inverse FFT) and peak
    {
      kernels::TranslationSpec spec;
      spec.cells = {size, size};
      spec.label_sigma = size / 16.f;
      kernels::cpu::TranslationFilterCpu filter(spec);
      kernels::cpu::FeatureMap fm;
      kernels::Plane patch;
      kernels::cpu::SampleBilinear(region, windows[0], window_px, patch_px, &patch);
      kernels::cpu::ComputeFhog(patch, cell, &fm);
      std::vector<kernels::ComplexPlane> spectra;
      filter.Transform(fm, &spectra);
      filter.Update(spectra, 1.f);
      kernels::Plane response;
      Add("cpu", "correlate", size, batch, Time([&] {
            for (int i = 0; i < batch; ++i) filter.Respond(spectra, &response);
            return true;
          }, budget));
      Add("cpu", "peak", size, batch, Time([&] {
            float sink = 0.f;
            for (int i = 0; i < batch; ++i) sink += kernels::cpu::AnalyzeResponse(response, 2).psr;
            return std::isfinite(sink);
          }, budget));
    }
    if (vk) {
      Add("vulkan", "correlate", size, batch, Time([&] {
            return RecordCorrelate(*set, size, batch) && Submit();
          }, budget));
      Add("vulkan", "peak", size, batch, Time([&] {
            return RecordPeak(*set, size, batch) && Submit();
          }, budget));
    }
    set.reset();

    // ---- scale and frame, through the Backend interface (what the tracker calls)
    MeasureBackend("cpu", size, batch, frame, windows);
    if (vk) MeasureBackend("vulkan", size, batch, frame, windows);
  }

  // What a step of RunSteps is handed to: a wall-clock row (Add) or the per-dispatch breakdown
  // on a timestamped Vulkan backend (Profile).
  using Measure =
      std::function<void(const std::string& kernel, const std::function<bool()>& step)>;

  void MeasureBackend(const std::string& kind, int size, int batch, const TextureFrame& frame,
                      const std::vector<kernels::Window>& windows) {
    kernels::BackendOptions bopts;
    bopts.kind = kind;
    // Both backends use every core: the CPU backend its worker pool (the requests of a batch
    // in parallel), lavapipe its own threads.
    bopts.threads = 0;
    bopts.device_index = options_.device;
    auto backend = kernels::CreateBackend(bopts);
    if (!backend.ok()) {
      std::cerr << "  " << kind << ": " << backend.status() << "\n";
      return;
    }
    RunSteps(**backend, size, batch, frame, windows,
             [&](const std::string& kernel, const std::function<bool()>& step) {
               Add(kind, kernel, size, batch, Time(step, options_.budget_s));
             });
    if (kind != "vulkan" || options_.dispatch_csv.empty()) return;
    // The breakdown on a backend of its own, so that the queries cost the rows above nothing.
    kernels::VulkanBackendOptions vopts;
    vopts.device_index = options_.device;
    vopts.timestamps = true;
    auto timed = kernels::CreateVulkanBackend(vopts);
    kernels::VulkanBackendInfo* info = timed.ok() ? kernels::AsVulkanBackend(timed->get()) : nullptr;
    if (info == nullptr) {
      std::cerr << "  vulkan (timestamps): " << (timed.ok() ? "not a Vulkan backend" : timed.status().ToString()) << "\n";
      return;
    }
    RunSteps(**timed, size, batch, frame, windows,
             [&](const std::string& kernel, const std::function<bool()>& step) {
               Profile(info, kernel, size, batch, step);
             });
  }

  // Breaks one step down by dispatch: runs it through Time (the same budget and repetitions)
  // and collects every run's timestamped dispatches and host phases.
  void Profile(kernels::VulkanBackendInfo* info, const std::string& kernel, int size, int batch,
               const std::function<bool()>& step) {
    info->TakeDispatchTimings();  // the setup's
    info->TakeHostTimes();
    std::map<std::string, std::vector<double>> per_label;
    std::map<std::string, int> counts;
    std::vector<double> gpu, prepare, submit_wait;
    bool warm_up = true, no_timestamps = false;
    const std::vector<double> wall = Time([&] {
      if (!step()) return false;
      const kernels::VulkanHostTimes host = info->TakeHostTimes();
      const std::vector<kernels::vulkan::DispatchTiming> timings = info->TakeDispatchTimings();
      if (std::exchange(warm_up, false)) return true;  // Time's warm-up call: not a sample
      if (timings.empty()) {
        no_timestamps = true;
        return false;
      }
      std::map<std::string, double> run;
      counts.clear();
      double total = 0;
      for (const kernels::vulkan::DispatchTiming& t : timings) {
        run[t.label] += 1e3 * t.milliseconds;
        ++counts[t.label];
        total += 1e3 * t.milliseconds;
      }
      for (const auto& [label, us] : run) per_label[label].push_back(us);
      gpu.push_back(total);
      prepare.push_back(1e3 * host.prepare_ms);
      submit_wait.push_back(1e3 * host.submit_wait_ms);
      return true;
    }, options_.budget_s);
    if (no_timestamps && !warned_no_timestamps_) {
      std::cerr << "  vulkan: the device reports no timestamps; no dispatch breakdown\n";
      warned_no_timestamps_ = true;
    }
    if (wall.empty()) return;
    std::vector<double> other(wall.size());
    for (size_t i = 0; i < wall.size(); ++i) other[i] = wall[i] - prepare[i] - submit_wait[i];
    const double gpu_median = Quantile(gpu, 0.5);
    auto add = [&](const std::string& dispatch, int count, double us) {
      dispatch_rows_.push_back({kernel, dispatch, size, batch, count, us,
                                gpu_median > 0 ? us / gpu_median : 0});
    };
    int all = 0;
    for (const auto& [label, us] : per_label) {
      add(label, counts[label], Quantile(us, 0.5));
      all += counts[label];
    }
    add("gpu_total", all, gpu_median);
    add("wall", all, Quantile(wall, 0.5));
    // The host's phases (VulkanHostTimes); "other" is recording the dispatches and reading the
    // results back. Shares are of the device total, like every row.
    add("host_prepare", 0, Quantile(prepare, 0.5));
    add("host_submit_wait", 0, Quantile(submit_wait, 0.5));
    add("host_other", 0, Quantile(other, 0.5));
  }

  // The steps the tracker calls, through kernels::Backend: detect, scale, frame, cameras.
  void RunSteps(kernels::Backend& b, int size, int batch, const TextureFrame& frame,
                const std::vector<kernels::Window>& windows, const Measure& measure) {
    kernels::TranslationSpec tspec;
    tspec.cells = {size, size};
    tspec.label_sigma = size / 16.f;
    tspec.histogram_weight = 0.f;
    kernels::ScaleSpec sspec;
    sspec.patch_px = {24, 20};
    auto t = b.CreateTranslationModel(tspec);
    auto s = b.CreateScaleModel(sspec);
    if (!t.ok() || !s.ok()) return;
    const kernels::Frame f = frame.frame(1);
    const kernels::Size2f target(size * 4 / 2.f, size * 4 / 2.f);
    if (!b.UpdateTranslation(f, {{*t, windows[0], 1.f}}).ok()) return;
    if (!b.UpdateScale(f, {{*s, windows[0].center, target, 1.f}}).ok()) return;
    std::vector<kernels::TranslationDetectRequest> treq;
    std::vector<kernels::ScaleDetectRequest> sreq;
    for (const auto& w : windows) {
      treq.push_back({*t, w, false});
      sreq.push_back({*s, w.center, target});
    }
    std::vector<kernels::TranslationDetectResult> tout;
    std::vector<kernels::ScaleDetectResult> sout;
    // detect: a block search, translation only: n x n blocks (batch = n^2, else a row of
    // `batch`) of one target's model over an area of (n + 1) / 2 windows a side (the tracker's
    // 3x3 over 2x and 5x5 over 3x), spaced by whole cells as the tracker places them, so the
    // backend computes their features once from one union patch.
    std::vector<kernels::TranslationDetectRequest> blocks(batch, treq[0]);
    const int n = static_cast<int>(std::lround(std::sqrt(static_cast<double>(batch))));
    const int cols = n * n == batch ? n : batch;
    const int rows = n * n == batch ? n : 1;
    const float cell_px = windows[0].size.width / static_cast<float>(size);
    const float spacing =
        std::max(1.f, std::round(0.5f * static_cast<float>(cols + 1) / cols * size)) * cell_px;
    const kernels::Point2f mid(0.5f * frame.view.width, 0.5f * frame.view.height);
    for (int i = 0; i < batch; ++i) {
      blocks[i].window = {{mid.x + (static_cast<float>(i % cols) - 0.5f * (cols - 1)) * spacing,
                           mid.y + (static_cast<float>(i / cols) - 0.5f * (rows - 1)) * spacing},
                          windows[0].size};
    }
    measure("detect", [&] { return b.DetectTranslation(f, blocks, &tout).ok(); });
    measure("scale", [&] { return b.DetectScale(f, sreq, &sout).ok(); });
    // frame: `batch` targets on one frame, each a tracker's frame (translation, then scale at
    // its peak: Backend::DetectTranslationAndScale), in one call (one submission on Vulkan).
    const kernels::Point2f lo(0.f, 0.f), hi(frame.view.width - 1.f, frame.view.height - 1.f);
    std::vector<kernels::TranslationAndScaleRequests> targets;
    for (int i = 0; i < batch; ++i) {
      targets.push_back({f, {&treq[i], 1}, {*s, target, lo, hi}});
    }
    std::vector<kernels::TranslationAndScaleResults> tsout;
    const auto all_ok = [&] {
      return std::all_of(tsout.begin(), tsout.end(), [](const auto& r) { return r.status.ok(); });
    };
    measure("frame", [&] {
      b.DetectTranslationAndScaleFrames(targets, &tsout);
      return all_ok();
    });

    // cameras: `batch` targets, each with models of its own on a frame of its own (the cameras
    // or sessions of a shared backend, kernels/batching.h), a tracker frame each, one call per
    // step over all the frames. Every repetition brings new frames (new ids: nothing cached).
    std::vector<kernels::TranslationDetectRequest> cam_t(batch);
    std::vector<kernels::ScaleAtPeakRequest> cam_s(batch);
    for (int i = 0; i < batch; ++i) {
      auto ti = b.CreateTranslationModel(tspec);
      auto si = b.CreateScaleModel(sspec);
      if (!ti.ok() || !si.ok()) return;
      if (!b.UpdateTranslation(f, {{*ti, windows[i], 1.f}}).ok()) return;
      if (!b.UpdateScale(f, {{*si, windows[i].center, target, 1.f}}).ok()) return;
      cam_t[i] = {*ti, windows[i], false};
      cam_s[i] = {*si, target, lo, hi};
    }
    std::vector<kernels::Frame> cam_frames(batch);
    measure("cameras", [&] {
      targets.clear();
      for (int i = 0; i < batch; ++i) {
        cam_frames[i] = frame.frame(kernels::NewFrameId());
        targets.push_back({cam_frames[i], {&cam_t[i], 1}, cam_s[i]});
      }
      b.DetectTranslationAndScaleFrames(targets, &tsout);
      for (int i = 0; i < batch; ++i) b.FrameDone(cam_frames[i].id);
      return all_ok();
    });
  }

  // Device buffers of one (size, batch): regions, patches, features/spectra, model, responses.
  struct VkSet {
    Buffer regions, sample_params, patches, scratch, window, packed, features, num, den,
        patch_params, responses, peak_params, histograms, results;
  };

  std::unique_ptr<VkSet> MakeVkSet(int size, int batch, const kernels::cpu::SourceRegion& region,
                                   const std::vector<kernels::Window>& windows,
                                   const kernels::Size& window_px, const kernels::Size& patch_px) {
    auto set = std::make_unique<VkSet>();
    const int n = size * size;
    const int channels = kernels::kFeatureChannels;
    const std::size_t pix = static_cast<std::size_t>(patch_px.area());
    struct Want {
      Buffer* buffer;
      std::size_t bytes;
    };
    for (const Want& w : std::vector<Want>{
             {&set->regions, sizeof(float) * region.gray.total()},
             {&set->sample_params, sizeof(kernels::vulkan::SampleParams) * batch},
             {&set->patches, sizeof(float) * pix * batch},
             {&set->scratch, kernels::vulkan::FeatureKernels::ScratchBytes(size, size, 4, batch)},
             {&set->window, sizeof(float) * n},
             {&set->packed, sizeof(float) * channels * n * batch},
             {&set->features, sizeof(float) * 2 * channels * n * batch},
             {&set->num, sizeof(float) * 2 * channels * n},
             {&set->den, sizeof(float) * n},
             {&set->patch_params, sizeof(kernels::vulkan::CorrelatePatch) * batch},
             {&set->responses, sizeof(float) * 2 * n * batch},
             {&set->peak_params, sizeof(kernels::vulkan::PeakPatch) * batch},
             {&set->histograms, 256},
             {&set->results, sizeof(kernels::vulkan::PeakResult) * batch}}) {
      auto b = Make(w.bytes);
      if (!b.ok()) {
        std::cerr << "  vulkan: buffer of " << w.bytes << " bytes: " << b.status() << "\n";
        return nullptr;
      }
      *w.buffer = *std::move(b);
    }
    std::copy(region.gray.data(), region.gray.data() + region.gray.total(),
              set->regions.as<float>().data());
    auto params = set->sample_params.as<kernels::vulkan::SampleParams>();
    for (int i = 0; i < batch; ++i) {
      const float step = windows[i].size.width / window_px.width;
      auto& p = params[i];
      p.region_offset = 0;
      p.region_width = region.gray.cols();
      p.region_height = region.gray.rows();
      p.center_x = windows[i].center.x;
      p.center_y = windows[i].center.y;
      p.step_x = p.step_y = step;
    }
    std::fill_n(set->window.as<float>().data(), n, 1.f);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> signed_unit(-1.f, 1.f), one_to_two(1.f, 2.f);
    for (float& v : set->num.as<float>()) v = signed_unit(rng);
    for (float& v : set->den.as<float>()) v = one_to_two(rng);
    for (float& v : set->packed.as<float>()) v = signed_unit(rng);
    for (float& v : set->features.as<float>()) v = signed_unit(rng);
    for (auto& p : set->patch_params.as<kernels::vulkan::CorrelatePatch>()) p = {0, 1e-2f};
    for (auto& p : set->peak_params.as<kernels::vulkan::PeakPatch>()) p = {2, 0.f, 0, 0};
    return set;
  }

  bool RecordFeatures(VkSet& s, int size, int batch) {
    kernels::vulkan::SampleArgs sa;
    sa.out_width = sa.out_height = static_cast<std::uint32_t>((size + 2) * 4);
    sa.patches = batch;
    sa.regions = &s.regions;
    sa.params = &s.sample_params;
    sa.patches_out = &s.patches;
    kernels::vulkan::FhogArgs fa;
    fa.rows = fa.cols = size;
    fa.cell_size = 4;
    fa.patches = batch;
    fa.patches_in = &s.patches;
    fa.window = &s.window;
    fa.packed_pairs = true;
    fa.out = &s.packed;
    fa.scratch = &s.scratch;
    return features_->RecordSample(recorder_.get(), sa).ok() &&
           features_->RecordFhog(recorder_.get(), fa).ok();
  }

  bool RecordCorrelate(VkSet& s, int size, int batch) {
    kernels::vulkan::CorrelateArgs c;
    c.n = size * size;
    c.channels = kernels::kFeatureChannels;
    c.patches = batch;
    c.models = 1;
    c.numerators = &s.num;
    c.denominators = &s.den;
    c.samples = &s.features;
    c.patch_params = &s.patch_params;
    c.responses = &s.responses;
    return spectral_->RecordCorrelate(recorder_.get(), c).ok() &&
           fft_->Record2D(recorder_.get(), s.responses, size, size, batch, true).ok();
  }

  bool RecordPeak(VkSet& s, int size, int batch) {
    kernels::vulkan::PeakArgs p;
    p.rows = p.cols = size;
    p.patches = batch;
    p.responses = &s.responses;
    p.histograms = nullptr;  // no histogram merge
    p.params = &s.peak_params;
    p.results = &s.results;
    return response_->RecordPeak(recorder_.get(), p).ok();
  }

  bool Submit() {
    const kernels::vulkan::Status s = recorder_->Submit();
    if (!s.ok()) std::cerr << "submit: " << s << "\n";
    return s.ok();
  }

  void PrintTable() const {
    std::printf("%-10s %-10s %-8s %5s %12s %12s %14s %10s\n", "backend", "kernel", "size", "batch",
                "median_us", "p95_us", "patches/s", "vk/cpu");
    for (const Row& r : rows_) {
      double ratio = 0.0;
      if (r.backend == "vulkan") {
        for (const Row& c : rows_) {
          if (c.backend == "cpu" && c.kernel == r.kernel && c.size == r.size &&
              c.batch == r.batch) {
            ratio = r.median_us / c.median_us;
          }
        }
      }
      const std::string size = std::to_string(r.size) + "x" + std::to_string(r.size);
      char ratio_text[32] = "";
      if (ratio > 0) std::snprintf(ratio_text, sizeof(ratio_text), "%.2f", ratio);
      std::printf("%-10s %-10s %-8s %5d %12.1f %12.1f %14.1f %10s\n", r.backend.c_str(),
                  r.kernel.c_str(), size.c_str(), r.batch, r.median_us, r.p95_us, r.patches_per_s,
                  ratio_text);
    }
  }

  // Per step, the device time by dispatch: the largest first, at most 6, the rest summed.
  void PrintDispatches() const {
    if (dispatch_rows_.empty()) return;
    std::printf("\nVulkan device time by dispatch (%s; timestamps, median over the runs):\n",
                vk_device_.c_str());
    for (size_t i = 0; i < dispatch_rows_.size();) {
      size_t end = i;
      while (end < dispatch_rows_.size() && dispatch_rows_[end].kernel == dispatch_rows_[i].kernel &&
             dispatch_rows_[end].size == dispatch_rows_[i].size &&
             dispatch_rows_[end].batch == dispatch_rows_[i].batch) {
        ++end;
      }
      std::vector<DispatchRow> labels;
      double gpu = 0, wall = 0, prepare = 0, submit_wait = 0, other = 0;
      for (size_t j = i; j < end; ++j) {
        const DispatchRow& r = dispatch_rows_[j];
        if (r.dispatch == "gpu_total") gpu = r.median_us;
        else if (r.dispatch == "wall") wall = r.median_us;
        else if (r.dispatch == "host_prepare") prepare = r.median_us;
        else if (r.dispatch == "host_submit_wait") submit_wait = r.median_us;
        else if (r.dispatch == "host_other") other = r.median_us;
        else labels.push_back(r);
      }
      std::sort(labels.begin(), labels.end(),
                [](const DispatchRow& a, const DispatchRow& b) { return a.median_us > b.median_us; });
      const DispatchRow& r = dispatch_rows_[i];
      std::ostringstream line;
      line << "  " << r.kernel << " " << r.size << "x" << r.size << " batch " << r.batch
           << ": wall " << static_cast<int>(wall) << " us (prepare " << static_cast<int>(prepare)
           << ", submit+wait " << static_cast<int>(submit_wait) << ", record+results "
           << static_cast<int>(other) << "), device " << static_cast<int>(gpu) << " us";
      double rest = 0;
      for (size_t j = 0; j < labels.size(); ++j) {
        if (j < 6) {
          line << (j == 0 ? ": " : ", ") << labels[j].dispatch << " x" << labels[j].count << " "
               << static_cast<int>(labels[j].median_us) << " ("
               << static_cast<int>(100 * labels[j].share + 0.5) << "%)";
        } else {
          rest += labels[j].median_us;
        }
      }
      if (rest > 0) line << ", others " << static_cast<int>(rest);
      std::printf("%s\n", line.str().c_str());
      i = end;
    }
  }

  bool WriteDispatchCsv() const {
    std::ofstream out(options_.dispatch_csv);
    if (!out) {
      std::cerr << "wingman-kernel-bench: cannot write " << options_.dispatch_csv << "\n";
      return false;
    }
    std::string device = vk_device_;
    std::replace(device.begin(), device.end(), ',', ' ');
    out << "device,kernel,size,batch,dispatch,count,median_us,share\n";
    for (const DispatchRow& r : dispatch_rows_) {
      out << device << "," << r.kernel << "," << r.size << "x" << r.size << "," << r.batch << ","
          << r.dispatch << "," << r.count << "," << r.median_us << "," << r.share << "\n";
    }
    return static_cast<bool>(out);
  }

  bool WriteCsv() const {
    std::ofstream out(options_.csv);
    if (!out) {
      std::cerr << "wingman-kernel-bench: cannot write " << options_.csv << "\n";
      return false;
    }
    out << "backend,device,kernel,size,batch,median_us,p95_us,patches_per_s\n";
    for (const Row& r : rows_) {
      std::string device = r.device;
      std::replace(device.begin(), device.end(), ',', ' ');
      out << r.backend << "," << device << "," << r.kernel << "," << r.size << "x" << r.size << ","
          << r.batch << "," << r.median_us << "," << r.p95_us << "," << r.patches_per_s << "\n";
    }
    return static_cast<bool>(out);
  }

  Options options_;
  std::string cpu_device_, vk_device_;
  std::unique_ptr<VulkanContext> context_;
  std::unique_ptr<kernels::vulkan::Recorder> recorder_;
  std::unique_ptr<kernels::vulkan::FftKernels> fft_;
  std::unique_ptr<kernels::vulkan::FeatureKernels> features_;
  std::unique_ptr<kernels::vulkan::SpectralKernels> spectral_;
  std::unique_ptr<kernels::vulkan::ResponseKernels> response_;
  std::vector<Row> rows_;
  std::vector<DispatchRow> dispatch_rows_;
  bool warned_no_timestamps_ = false;
};

std::vector<int> ParseList(const std::string& s, bool* ok) {
  std::vector<int> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t comma = s.find(',', start);
    const std::string item = s.substr(start, comma == std::string::npos ? std::string::npos
                                                                        : comma - start);
    try {
      size_t used = 0;
      const int v = std::stoi(item, &used);
      if (used != item.size() || v < 1) *ok = false;
      out.push_back(v);
    } catch (...) {
      *ok = false;
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

int Usage(const char* error) {
  if (error != nullptr) std::cerr << "wingman-kernel-bench: " << error << "\n";
  std::cerr << "usage: wingman-kernel-bench [--csv FILE] [--dispatch-csv FILE] [--sizes 32,64,128]\n"
               "                            [--batches 1,9,25,64] [--device N] [--budget SECONDS]\n"
               "                            [--quick]\n";
  return error != nullptr ? 2 : 0;
}

}  // namespace
}  // namespace wingman::bench

int main(int argc, char** argv) {
  using wingman::bench::Usage;
  wingman::bench::Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    bool ok = true;
    if (a == "--help" || a == "-h") return Usage(nullptr);
    if (a == "--quick") {
      options.quick = true;
      options.sizes = {32};
      options.batches = {1, 25};
      options.budget_s = 0.05;
    } else if (a == "--csv" || a == "--dispatch-csv" || a == "--sizes" || a == "--batches" || a == "--device" ||
               a == "--budget") {
      const char* v = value();
      if (v == nullptr) return Usage((a + " needs a value").c_str());
      if (a == "--csv") options.csv = v;
      if (a == "--dispatch-csv") options.dispatch_csv = v;
      if (a == "--sizes") options.sizes = wingman::bench::ParseList(v, &ok);
      if (a == "--batches") options.batches = wingman::bench::ParseList(v, &ok);
      if (a == "--device") options.device = std::atoi(v);
      if (a == "--budget") options.budget_s = std::atof(v);
      if (!ok) return Usage((a + ": expected positive integers separated by commas").c_str());
      if (a == "--budget" && !(options.budget_s > 0)) return Usage("--budget must be > 0");
    } else {
      return Usage(("unknown argument " + a).c_str());
    }
  }
  for (int s : options.sizes) {
    if (!wingman::kernels::IsFftFriendly(s)) {
      return Usage(("size " + std::to_string(s) + " is not 2,3,5-smooth").c_str());
    }
  }
  return wingman::bench::Bench(options).Run();
}
