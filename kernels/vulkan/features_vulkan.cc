#include "kernels/vulkan/features_vulkan.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "kernels/cpu/fhog_cpu.h"

namespace wingman::kernels::vulkan {
namespace {

// The SPIR-V compiled from shaders/*.comp at build time.
#include "shaders/crop_cells.h"
#include "shaders/fhog_features.h"
#include "shaders/fhog_gradient.h"
#include "shaders/fhog_histogram.h"
#include "shaders/sample.h"

constexpr std::uint32_t kTile = 8;       // local_size_x = local_size_y of the three shaders
constexpr std::uint32_t kChannels = 32;  // 31 fHOG + intensity
constexpr std::uint32_t kBins = 18;      // signed orientation bins per cell
constexpr int kOrientations = 9;
// Sizes beyond these cannot come from a tracker and would overflow the shaders' 32-bit indices.
constexpr std::uint32_t kMaxSide = 1u << 14;  // pixels or cells per side
constexpr std::uint32_t kMaxCellSize = 64;

// Push-constant blocks, matching the shaders.
struct SamplePush {
  std::uint32_t out_width, out_height, patches;
};
struct HistogramPush {
  std::uint32_t hb, wb, cell_size, patches;
  float inv_cell;
  float u[kOrientations];
  float v[kOrientations];
  float share_lo;  // cpu::VoteShare
  float share_k;
};
static_assert(sizeof(HistogramPush) == 100);
struct CropPush {
  std::uint32_t rows, cols, members, first;
};
struct FeaturesPush {
  std::uint32_t rows, cols, cell_size, patches, use_window, packed_pairs;
  float inv_area;
};

Status CheckBuffer(const char* kernel, const char* what, const Buffer* buffer,
                   std::size_t needed_bytes) {
  if (buffer == nullptr || buffer->handle() == VK_NULL_HANDLE) {
    return InvalidArgumentError(Concat(kernel, ": no ", what, " buffer"));
  }
  if (buffer->size() < needed_bytes) {
    return InvalidArgumentError(
        Concat(kernel, ": ", what, " buffer has ", buffer->size(), " bytes, needs ", needed_bytes));
  }
  return OkStatus();
}

// The written buffer must not alias one the same dispatch chain reads.
Status CheckDistinct(const char* kernel, const char* what, const Buffer* written,
                     const char* other_name, const Buffer* other) {
  if (other != nullptr && written->handle() == other->handle()) {
    return InvalidArgumentError(
        Concat(kernel, ": the ", what, " buffer is also the ", other_name, " buffer"));
  }
  return OkStatus();
}

std::uint32_t Groups(std::uint32_t n) { return (n + kTile - 1) / kTile; }

}  // namespace

SampleParams MakeSampleParams(const SampleGeometry& g, std::uint32_t region_offset,
                              std::uint32_t region_width, std::uint32_t region_height) {
  SampleParams p;
  p.region_offset = region_offset;
  p.region_width = region_width;
  p.region_height = region_height;
  p.center_x = g.center_x;
  p.center_y = g.center_y;
  p.step_x = g.step_x;
  p.step_y = g.step_y;
  p.origin_x = static_cast<float>(g.origin_x);
  p.origin_y = static_cast<float>(g.origin_y);
  p.decimation = static_cast<float>(g.decimation);
  return p;
}

Result<std::unique_ptr<FeatureKernels>> FeatureKernels::Create(const VulkanContext& context) {
  std::unique_ptr<FeatureKernels> k(new FeatureKernels());
  auto sample = ComputePipeline::Create(context, "sample", sample_spv,
                                        {Access::kRead, Access::kRead, Access::kWrite},
                                        sizeof(SamplePush));
  if (!sample.ok()) return sample.status();
  k->sample_ = *std::move(sample);
  auto gradient = ComputePipeline::Create(context, "fhog_gradient", fhog_gradient_spv,
                                          {Access::kRead, Access::kWrite}, sizeof(HistogramPush));
  if (!gradient.ok()) return gradient.status();
  k->fhog_gradient_ = *std::move(gradient);
  auto histogram = ComputePipeline::Create(context, "fhog_histogram", fhog_histogram_spv,
                                           {Access::kReadWrite}, sizeof(HistogramPush));
  if (!histogram.ok()) return histogram.status();
  k->fhog_histogram_ = *std::move(histogram);
  auto features = ComputePipeline::Create(
      context, "fhog_features", fhog_features_spv,
      {Access::kRead, Access::kRead, Access::kRead, Access::kWrite}, sizeof(FeaturesPush));
  if (!features.ok()) return features.status();
  k->fhog_features_ = *std::move(features);
  auto crop = ComputePipeline::Create(
      context, "crop_cells", crop_cells_spv,
      {Access::kRead, Access::kRead, Access::kRead, Access::kWrite}, sizeof(CropPush));
  if (!crop.ok()) return crop.status();
  k->crop_cells_ = *std::move(crop);
  return k;
}

std::size_t FeatureKernels::ScratchBytes(std::uint32_t rows, std::uint32_t cols,
                                         std::uint32_t cell_size, std::uint32_t patches) {
  // Per cell of the histogram grid (border ring included): 18 bins and one energy; then per
  // pixel of the patch, its two orientation votes (fhog_gradient.comp).
  const std::size_t cells = static_cast<std::size_t>(patches) * (std::size_t{rows} + 2) *
                            (std::size_t{cols} + 2);
  return (cells * (kBins + 1) + 3 * cells * cell_size * cell_size) * sizeof(float);
}

Status FeatureKernels::RecordSample(Recorder* recorder, const SampleArgs& a) const {
  if (recorder == nullptr) return InvalidArgumentError("sample: no recorder");
  if (a.out_width == 0 || a.out_height == 0) {
    return InvalidArgumentError(
        Concat("sample: output size ", a.out_width, "x", a.out_height, " must be positive"));
  }
  if (a.out_width > kMaxSide || a.out_height > kMaxSide) {
    return InvalidArgumentError(Concat("sample: output size ", a.out_width, "x", a.out_height,
                                       " exceeds ", kMaxSide, " pixels per side"));
  }
  if (a.patches == 0) return OkStatus();
  const std::size_t pixels = std::size_t{a.out_width} * a.out_height;
  for (Status s :
       {CheckBuffer("sample", "region", a.regions, sizeof(float)),
        CheckBuffer("sample", "parameter", a.params, a.patches * sizeof(SampleParams)),
        CheckBuffer("sample", "patch", a.patches_out, a.patches * pixels * sizeof(float))}) {
    if (!s.ok()) return s;
  }
  for (Status s : {CheckDistinct("sample", "patch", a.patches_out, "region", a.regions),
                   CheckDistinct("sample", "patch", a.patches_out, "parameter", a.params)}) {
    if (!s.ok()) return s;
  }
  const SamplePush push{a.out_width, a.out_height, a.patches};
  const Buffer* buffers[] = {a.regions, a.params, a.patches_out};
  return recorder->Dispatch(*sample_, buffers, Recorder::AsBytes(push), Groups(a.out_width),
                            Groups(a.out_height), a.patches, "sample");
}

Status FeatureKernels::RecordFhog(Recorder* recorder, const FhogArgs& a) const {
  if (recorder == nullptr) return InvalidArgumentError("fhog: no recorder");
  if (a.rows == 0 || a.cols == 0 || a.cell_size == 0) {
    return InvalidArgumentError(Concat("fhog: rows ", a.rows, ", cols ", a.cols, " and cell_size ",
                                       a.cell_size, " must be positive"));
  }
  if (a.cell_size > kMaxCellSize || (std::size_t{a.rows} + 2) * a.cell_size > kMaxSide ||
      (std::size_t{a.cols} + 2) * a.cell_size > kMaxSide) {
    return InvalidArgumentError(Concat("fhog: ", a.rows, "x", a.cols, " cells of ", a.cell_size,
                                       " px exceed ", kMaxSide, " px per patch side or ",
                                       kMaxCellSize, " px per cell"));
  }
  if (!(a.share_band_degrees > 0.f && a.share_band_degrees <= 10.f)) {
    return InvalidArgumentError(
        Concat("fhog: share_band_degrees ", a.share_band_degrees, " not in (0, 10]"));
  }
  if (a.patches == 0) return OkStatus();
  const std::uint32_t hb = a.rows + 2, wb = a.cols + 2;
  const std::size_t patch_floats = std::size_t{hb} * a.cell_size * wb * a.cell_size;
  const std::size_t out_floats = std::size_t{a.patches} * kChannels * a.rows * a.cols;
  for (Status s :
       {CheckBuffer("fhog", "patch", a.patches_in, a.patches * patch_floats * sizeof(float)),
        CheckBuffer("fhog", "output", a.out, out_floats * sizeof(float)),
        CheckBuffer("fhog", "scratch", a.scratch, ScratchBytes(a.rows, a.cols, a.cell_size, a.patches))}) {
    if (!s.ok()) return s;
  }
  if (a.window != nullptr) {
    Status s =
        CheckBuffer("fhog", "window", a.window, std::size_t{a.rows} * a.cols * sizeof(float));
    if (!s.ok()) return s;
  }
  for (Status s : {CheckDistinct("fhog", "output", a.out, "patch", a.patches_in),
                   CheckDistinct("fhog", "output", a.out, "scratch", a.scratch),
                   CheckDistinct("fhog", "output", a.out, "window", a.window),
                   CheckDistinct("fhog", "scratch", a.scratch, "patch", a.patches_in),
                   CheckDistinct("fhog", "scratch", a.scratch, "window", a.window)}) {
    if (!s.ok()) return s;
  }

  // The CPU's constants, computed with the same float operations.
  HistogramPush hist{};
  hist.hb = hb;
  hist.wb = wb;
  hist.cell_size = a.cell_size;
  hist.patches = a.patches;
  hist.inv_cell = 1.f / static_cast<int>(a.cell_size);
  for (int o = 0; o < kOrientations; ++o) {
    const double angle = o * M_PI / kOrientations;
    hist.u[o] = static_cast<float>(std::cos(angle));
    hist.v[o] = static_cast<float>(std::sin(angle));
  }
  const cpu::VoteShare share = cpu::VoteShareFor(a.share_band_degrees);
  hist.share_lo = share.lo;
  hist.share_k = share.k;
  const int cell = static_cast<int>(a.cell_size);
  const FeaturesPush features{a.rows,
                              a.cols,
                              a.cell_size,
                              a.patches,
                              a.window != nullptr ? 1u : 0u,
                              a.packed_pairs ? 1u : 0u,
                              1.f / (255.f * cell * cell)};

  // Each stage reads what the one before wrote into the scratch (the Recorder puts the barriers
  // between): the pixels' gradients, the cells' histograms and energies, the features.
  const Buffer* gradient_buffers[] = {a.patches_in, a.scratch};
  Status s = recorder->Dispatch(*fhog_gradient_, gradient_buffers, Recorder::AsBytes(hist),
                                Groups(wb * a.cell_size), Groups(hb * a.cell_size), a.patches,
                                "fhog_gradient");
  if (!s.ok()) return s;
  const Buffer* hist_buffers[] = {a.scratch};
  s = recorder->Dispatch(*fhog_histogram_, hist_buffers, Recorder::AsBytes(hist), Groups(wb),
                         Groups(hb), a.patches, "fhog_histogram");
  if (!s.ok()) return s;
  // Without a window, binding 2 gets a buffer the shader never reads.
  const Buffer* window = a.window != nullptr ? a.window : a.patches_in;
  const Buffer* feature_buffers[] = {a.patches_in, a.scratch, window, a.out};
  return recorder->Dispatch(*fhog_features_, feature_buffers, Recorder::AsBytes(features),
                            Groups(a.cols), Groups(a.rows), a.patches, "fhog_features");
}

Status FeatureKernels::RecordCropCells(Recorder* recorder, const CropArgs& a) const {
  if (recorder == nullptr) return InvalidArgumentError("crop_cells: no recorder");
  if (a.rows == 0 || a.cols == 0 || a.rows > kMaxSide || a.cols > kMaxSide) {
    return InvalidArgumentError(Concat("crop_cells: ", a.rows, "x", a.cols,
                                       " cells must be positive and at most ", kMaxSide,
                                       " a side"));
  }
  if (a.members == 0) return OkStatus();
  const std::size_t plane = std::size_t{a.rows} * a.cols;
  for (Status s : {CheckBuffer("crop_cells", "union", a.unions, sizeof(float)),
                   CheckBuffer("crop_cells", "parameter", a.params, a.members * sizeof(CropMember)),
                   CheckBuffer("crop_cells", "window", a.window, plane * sizeof(float)),
                   CheckBuffer("crop_cells", "output", a.out,
                               kChannels * plane * (std::size_t{a.first_output} + a.members) *
                                   sizeof(float))}) {
    if (!s.ok()) return s;
  }
  for (Status s : {CheckDistinct("crop_cells", "output", a.out, "union", a.unions),
                   CheckDistinct("crop_cells", "output", a.out, "parameter", a.params),
                   CheckDistinct("crop_cells", "output", a.out, "window", a.window)}) {
    if (!s.ok()) return s;
  }
  // Every member's cells must lie inside its union, and every union inside the buffer.
  const auto params = a.params->as<CropMember>();
  const std::size_t union_floats = a.unions->size() / sizeof(float);
  for (std::uint32_t m = 0; m < a.members; ++m) {
    const CropMember& p = params[m];
    if (std::size_t{p.first_x} + a.cols > p.union_cols ||
        std::size_t{p.first_y} + a.rows > p.union_rows ||
        std::size_t{p.union_offset} + kChannels * std::size_t{p.union_rows} * p.union_cols >
            union_floats) {
      return InvalidArgumentError(
          Concat("crop_cells: member ", m, " (", a.rows, "x", a.cols, " cells at ", p.first_x, ",",
                 p.first_y, ") does not lie inside its ", p.union_rows, "x", p.union_cols,
                 " union at float ", p.union_offset, " of ", union_floats));
    }
  }
  const CropPush push{a.rows, a.cols, a.members, a.first_output};
  const Buffer* buffers[] = {a.unions, a.params, a.window, a.out};
  return recorder->Dispatch(*crop_cells_, buffers, Recorder::AsBytes(push), Groups(a.cols),
                            Groups(a.rows), a.members, "crop_cells");
}

}  // namespace wingman::kernels::vulkan
