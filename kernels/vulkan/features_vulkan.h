// Patch sampling and fHOG + intensity features on a Vulkan device, batched over patches; each
// matches its CPU reference (kernels/cpu/patch_cpu.h SampleBilinear, kernels/cpu/fhog_cpu.h
// ComputeFhog) to float rounding.
//
// The host prepares gray source regions exactly like the CPU backend (cpu::ExtractRegion: only
// the needed rectangle, BT.601 gray, integer area decimation) and uploads them; everything after
// that runs on the device: one dispatch resamples every patch of a batch (translation patches,
// the S scale samples, the blocks of a block search, from one or several regions), the fHOG
// dispatches compute the 31 + 1 channels of every patch, optionally multiply them by a cosine
// window and write them as real floats or as packed complex images ready for the FFT.
#ifndef WINGMAN_KERNELS_VULKAN_FEATURES_VULKAN_H_
#define WINGMAN_KERNELS_VULKAN_FEATURES_VULKAN_H_

#include <cstdint>
#include <memory>

#include "kernels/vulkan/compute.h"
#include "kernels/vulkan/status.h"
#include "kernels/vulkan/vulkan_context.h"

namespace wingman::kernels::vulkan {

// Where one output patch samples its region (std430 layout of sample.comp's PatchParams).
// Output pixel (u, v) of the patch reads the region at continuous region-pixel coordinates
//   X = center_x + (u + 0.5 - 0.5 * out_width) * step_x,   t_x = (X - origin_x) / k - 0.5
// (the same for y; integer t = that pixel's center) bilinearly, with the region's border
// replicated (indices clamped): cpu::SampleBilinear's arithmetic operation for operation, so
// the two agree bit for bit wherever the device rounds +, -, *, / like the CPU.
struct SampleParams {
  std::uint32_t region_offset = 0;  // first float of the region in the regions buffer
  std::uint32_t region_width = 0;   // region pixels per row (row stride)
  std::uint32_t region_height = 0;
  std::uint32_t pad0 = 0;
  float center_x = 0.f, center_y = 0.f;  // window center, frame pixels
  float step_x = 1.f, step_y = 1.f;      // frame pixels per output pixel
  float origin_x = 0.f, origin_y = 0.f;  // frame pixel of the region's top-left corner
  float decimation = 1.f;                // k: frame pixels per region pixel
  float pad1 = 0.f;
};
static_assert(sizeof(SampleParams) == 48);

// Where a window lies in the frame and in its region, as cpu::SampleBilinear sees it.
struct SampleGeometry {
  float center_x = 0.f, center_y = 0.f;  // window center, frame pixels
  float step_x = 1.f, step_y = 1.f;      // frame pixels per output pixel (window / window_px)
  int origin_x = 0, origin_y = 0;        // frame pixel of the region's top-left corner
  int decimation = 1;                    // frame pixels per region pixel (k >= 1)
  std::uint32_t out_width = 0;           // output patch size (window_px plus any margin)
  std::uint32_t out_height = 0;
};

// The SampleParams of `geometry` for a region of region_width x region_height pixels starting at
// float `region_offset` of the regions buffer.
SampleParams MakeSampleParams(const SampleGeometry& geometry, std::uint32_t region_offset,
                              std::uint32_t region_width, std::uint32_t region_height);

struct SampleArgs {
  std::uint32_t out_width = 0;     // every patch of the batch has this size
  std::uint32_t out_height = 0;
  std::uint32_t patches = 0;       // P
  const Buffer* regions = nullptr; // gray floats in [0, 255], regions concatenated
  const Buffer* params = nullptr;  // P x SampleParams (a patch whose region is empty or does
                                   // not lie inside the regions buffer is written as zeros)
  const Buffer* patches_out = nullptr;  // P x out_height x out_width floats (written)
};

// fHOG of P patches of (rows + 2) * cell x (cols + 2) * cell pixels (cpu::ComputeFhog's layout:
// the outer ring of cells only normalizes), 32 channels per cell, channel-major per patch:
// out[p][c][y][x], c = 0..30 fHOG, 31 intensity.
struct FhogArgs {
  std::uint32_t rows = 0;       // output cells
  std::uint32_t cols = 0;
  std::uint32_t cell_size = 4;
  std::uint32_t patches = 0;
  const Buffer* patches_in = nullptr;  // P x (rows+2)*cell x (cols+2)*cell floats
  // Optional rows x cols window multiplied into every channel (nullptr: none).
  const Buffer* window = nullptr;
  // false: out is P x 32 x rows x cols floats; true: P x 16 x rows x cols complex values,
  // channels 2c and 2c + 1 as the real and imaginary parts of image c (FftKernels::
  // RecordUnpackPairs separates their spectra after the FFT). The same bytes either way.
  bool packed_pairs = false;
  const Buffer* out = nullptr;
  // Scratch: at least ScratchBytes(rows, cols, cell_size, patches) bytes (per-pixel gradients,
  // per-cell histograms and norms).
  const Buffer* scratch = nullptr;
  // How near a bin boundary a pixel's orientation vote is shared, degrees in (0, 10]
  // (cpu::VoteShare: kTranslationShareBand, 10, for the translation filter; kScaleShareBand,
  // 0.5, for the scale filter's samples).
  float share_band_degrees = 10.f;
};

// Shared block-search features (kernels/window_groups.h): where member m of a group takes its
// cells in the real, unwindowed fHOG map of its union patch (std430 layout of crop_cells.comp's
// Member).
struct CropMember {
  std::uint32_t union_offset = 0;  // first float of the union's map in the unions buffer
  std::uint32_t union_rows = 0;    // cells of the union map
  std::uint32_t union_cols = 0;
  std::uint32_t first_x = 0;       // the member's top-left cell in the union
  std::uint32_t first_y = 0;
  std::uint32_t pad[3] = {0, 0, 0};
};
static_assert(sizeof(CropMember) == 32);

// Crops `members` windows of rows x cols cells out of their unions' 32-channel maps, multiplies
// them by the window and writes them packed as FhogArgs::packed_pairs: out[first_output + m]
// [c][y][x] = (channel 2c, channel 2c + 1).
struct CropArgs {
  std::uint32_t rows = 0;
  std::uint32_t cols = 0;
  std::uint32_t members = 0;
  std::uint32_t first_output = 0;   // member m is written as output patch first_output + m
  const Buffer* unions = nullptr;   // union maps, each 32 x union_rows x union_cols floats
  const Buffer* params = nullptr;   // members x CropMember (host-visible: checked on recording)
  const Buffer* window = nullptr;   // rows x cols
  const Buffer* out = nullptr;      // (first_output + members) x 16 x rows x cols complex
};

class FeatureKernels {
 public:
  static Result<std::unique_ptr<FeatureKernels>> Create(const VulkanContext& context);

  static std::size_t ScratchBytes(std::uint32_t rows, std::uint32_t cols, std::uint32_t cell_size,
                                  std::uint32_t patches);

  Status RecordSample(Recorder* recorder, const SampleArgs& args) const;
  // Records the fHOG dispatches (a few, with barriers between dependent ones).
  Status RecordFhog(Recorder* recorder, const FhogArgs& args) const;
  Status RecordCropCells(Recorder* recorder, const CropArgs& args) const;

 private:
  FeatureKernels() = default;
  std::unique_ptr<ComputePipeline> sample_;
  // fHOG stages; the implementation decides how many dispatches it needs.
  std::unique_ptr<ComputePipeline> fhog_gradient_;
  std::unique_ptr<ComputePipeline> fhog_histogram_;
  std::unique_ptr<ComputePipeline> fhog_features_;
  std::unique_ptr<ComputePipeline> crop_cells_;
};

}  // namespace wingman::kernels::vulkan

#endif  // WINGMAN_KERNELS_VULKAN_FEATURES_VULKAN_H_
