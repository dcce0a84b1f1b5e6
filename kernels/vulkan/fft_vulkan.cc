#include "kernels/vulkan/fft_vulkan.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace wingman::kernels::vulkan {
namespace {

// The SPIR-V compiled from shaders/fft.comp and unpack_pairs.comp at build time.
#include "shaders/fft.h"
#include "shaders/unpack_pairs.h"

// Constants of fft.comp.
constexpr std::uint32_t kWorkgroupSize = 64;  // local_size_x; also the most lines per group
constexpr std::uint32_t kCapacity = 1024;     // points per half of the shared array
constexpr std::uint32_t kSharedBytes = 2 * kCapacity * 2 * sizeof(float);
constexpr std::uint32_t kMaxStages = 8;  // 4-bit radix codes in one word

// fft.comp's push-constant block.
struct FftPush {
  std::uint32_t n, stages, radices, twiddle_base;
  std::uint32_t stride, line_step, lines_per_batch, batch_stride;
  std::uint32_t offset, lines, group_shift, contiguous;
  float direction, scale;
};
static_assert(sizeof(FftPush) == 56);

// unpack_pairs.comp's push-constant block and workgroup width.
struct UnpackPush {
  std::uint32_t rows, cols, pairs, pairs_per_row;
};
constexpr std::uint32_t kUnpackWorkgroupSize = 64;

// The radix sequence of n: its factor 2^a as radix 8s and at most two 4s or one 2 (as few
// stages as possible, preferring 4 to 2), then 3s, then 5s; empty if n has another prime factor.
std::vector<std::uint32_t> Plan(std::uint32_t n) {
  std::vector<std::uint32_t> radices;
  if (n == 0) return radices;
  int twos = 0;
  while (n % 2 == 0) {
    ++twos;
    n /= 2;
  }
  // 2^twos as 8s times nothing (twos % 3 == 0), 4 (twos % 3 == 2), 4 x 4 in place of 8 x 2
  // (twos % 3 == 1, twos >= 4) or 2 (twos == 1).
  int fours = twos % 3 == 2 ? 1 : (twos % 3 == 1 && twos > 1 ? 2 : 0);
  if (twos == 1) radices.push_back(2);
  twos -= 2 * fours;
  for (; fours > 0; --fours) radices.push_back(4);
  for (; twos >= 3; twos -= 3) radices.push_back(8);
  for (std::uint32_t r : {3u, 5u}) {
    while (n % r == 0) {
      radices.push_back(r);
      n /= r;
    }
  }
  if (n != 1) radices.clear();
  return radices;
}

bool IsSmooth(std::uint32_t n) { return n == 1 || !Plan(n).empty(); }

// Lines per workgroup, as log2: the most (a power of two, at most the workgroup size) whose
// points fit one half of the shared array.
std::uint32_t GroupShift(std::uint32_t n) {
  std::uint32_t shift = 0;
  while ((2u << shift) <= kWorkgroupSize && (n << (shift + 1)) <= kCapacity) ++shift;
  return shift;
}

}  // namespace

struct FftKernels::Pass {
  std::uint32_t n = 0;
  std::uint32_t stride = 1;
  std::uint32_t line_step = 0;
  std::uint32_t lines_per_batch = 1;
  std::uint32_t batch_stride = 0;
  std::uint32_t offset = 0;
  std::uint32_t lines = 0;
  float scale = 1.f;
};

Result<std::unique_ptr<FftKernels>> FftKernels::Create(const VulkanContext& context) {
  const VkPhysicalDeviceLimits& limits = context.limits();
  if (limits.maxComputeSharedMemorySize < kSharedBytes ||
      limits.maxComputeWorkGroupInvocations < kWorkgroupSize) {
    return FailedPreconditionError(Concat(
        "fft: the device offers ", limits.maxComputeSharedMemorySize,
        " bytes of shared memory and ", limits.maxComputeWorkGroupInvocations,
        " invocations per workgroup; fft.comp needs ", kSharedBytes, " and ", kWorkgroupSize));
  }
  std::unique_ptr<FftKernels> k(new FftKernels());
  k->max_length_ = std::min<std::uint32_t>(
      kCapacity, limits.maxComputeSharedMemorySize / (2 * 2 * sizeof(float)));
  k->max_groups_x_ = limits.maxComputeWorkGroupCount[0];
  k->max_groups_y_ = limits.maxComputeWorkGroupCount[1];
  k->max_groups_z_ = limits.maxComputeWorkGroupCount[2];

  auto pipeline = ComputePipeline::Create(context, "fft", fft_spv,
                                          {Access::kReadWrite, Access::kRead}, sizeof(FftPush));
  if (!pipeline.ok()) return pipeline.status();
  k->fft_ = *std::move(pipeline);
  auto unpack = ComputePipeline::Create(context, "unpack_pairs", unpack_pairs_spv,
                                        {Access::kRead, Access::kWrite}, sizeof(UnpackPush));
  if (!unpack.ok()) return unpack.status();
  k->unpack_ = *std::move(unpack);

  // The twiddle tables, in double precision rounded once to float.
  k->twiddle_base_.assign(k->max_length_ + 1, 0);
  std::uint32_t entries = 0;
  for (std::uint32_t n = 2; n <= k->max_length_; ++n) {
    if (!IsSmooth(n)) continue;
    k->twiddle_base_[n] = entries;
    entries += n;
  }
  auto twiddles = context.CreateBuffer(std::size_t{entries} * 2 * sizeof(float));
  if (!twiddles.ok()) return twiddles.status();
  k->twiddles_ = *std::move(twiddles);
  float* w = static_cast<float*>(k->twiddles_.data());
  for (std::uint32_t n = 2; n <= k->max_length_; ++n) {
    if (!IsSmooth(n)) continue;
    float* table = w + 2 * std::size_t{k->twiddle_base_[n]};
    for (std::uint32_t m = 0; m < n; ++m) {
      const double angle = -2.0 * M_PI * static_cast<double>(m) / static_cast<double>(n);
      table[2 * m] = static_cast<float>(std::cos(angle));
      table[2 * m + 1] = static_cast<float>(std::sin(angle));
    }
  }
  return k;
}

bool FftKernels::Supports(std::uint32_t n) const {
  return n >= 1 && n <= max_length_ && IsSmooth(n);
}

Status FftKernels::CheckPass(const Pass& pass) const {
  const std::uint32_t per_group = 1u << GroupShift(pass.n);
  const std::uint64_t groups = (std::uint64_t{pass.lines} + per_group - 1) / per_group;
  const std::uint64_t x = std::min<std::uint64_t>(groups, max_groups_x_);
  if ((groups + x - 1) / x > max_groups_y_) {
    return InvalidArgumentError(Concat("fft: ", pass.lines, " lines of ", pass.n,
                                       " points need more workgroups than the "
                                       "device's maxComputeWorkGroupCount allows"));
  }
  return OkStatus();
}

Status FftKernels::RecordPass(Recorder* recorder, const Buffer& data, const Pass& pass,
                              bool inverse) const {
  std::vector<std::uint32_t> stages = Plan(pass.n);
  // fft.comp's first stage reads `data` and its last writes it: one radix alone gets a copy.
  if (stages.size() == 1) stages.push_back(1);
  if (stages.empty() || stages.size() > kMaxStages) {
    return InternalError(Concat("fft: no plan for ", pass.n, " points"));
  }
  FftPush push{};
  push.n = pass.n;
  push.stages = static_cast<std::uint32_t>(stages.size());
  for (std::size_t i = 0; i < stages.size(); ++i) push.radices |= stages[i] << (4 * i);
  push.twiddle_base = twiddle_base_[pass.n];
  push.stride = pass.stride;
  push.line_step = pass.line_step;
  push.lines_per_batch = pass.lines_per_batch;
  push.batch_stride = pass.batch_stride;
  push.offset = pass.offset;
  push.lines = pass.lines;
  push.group_shift = GroupShift(pass.n);
  push.contiguous = pass.stride == 1 && pass.line_step == pass.n && pass.batch_stride == 0 &&
                    pass.lines_per_batch == pass.lines;
  push.direction = inverse ? -1.f : 1.f;
  push.scale = pass.scale;

  const std::uint32_t per_group = 1u << push.group_shift;
  const std::uint32_t groups =
      static_cast<std::uint32_t>((std::uint64_t{pass.lines} + per_group - 1) / per_group);
  const std::uint32_t x = std::min(groups, max_groups_x_);
  const std::uint32_t y = (groups + x - 1) / x;
  const Buffer* buffers[] = {&data, &twiddles_};
  return recorder->Dispatch(*fft_, buffers, Recorder::AsBytes(push), x, y, 1,
                            Concat("fft", pass.n, pass.stride == 1 ? "" : "_strided"));
}

namespace {

// OK if `data` holds complex values [offset, offset + count).
Status CheckData(const Buffer& data, std::uint64_t offset, std::uint64_t count) {
  if (data.handle() == VK_NULL_HANDLE) return InvalidArgumentError("fft: no data buffer");
  constexpr std::uint64_t kComplex = 2 * sizeof(float);
  const std::uint64_t available = data.size() / kComplex;
  if (offset > available || count > available - offset) {
    return InvalidArgumentError(
        Concat("fft: data buffer has ", data.size(), " bytes, the transform needs complex values ",
               offset, "..", offset + count, " (", (offset + count) * kComplex, " bytes)"));
  }
  if (offset + count > std::numeric_limits<std::uint32_t>::max()) {
    return InvalidArgumentError("fft: data beyond 2^32 complex values");
  }
  return OkStatus();
}

Status Unsupported(const char* what, std::uint32_t n, std::uint32_t max_length) {
  return InvalidArgumentError(Concat("fft: ", what, " of ", n,
                                     " points is not supported (lengths 1..", max_length,
                                     " whose only prime factors are 2, 3 and 5)"));
}

}  // namespace

Status FftKernels::Record2D(Recorder* recorder, const Buffer& data, std::uint32_t rows,
                            std::uint32_t cols, std::uint32_t batch, bool inverse,
                            std::uint64_t offset) const {
  if (recorder == nullptr) return InvalidArgumentError("fft: no recorder");
  if (rows == 0 || cols == 0 || batch == 0) {
    return InvalidArgumentError(
        Concat("fft: empty 2-D transform (", rows, " x ", cols, " x batch ", batch, ")"));
  }
  if (!Supports(cols)) return Unsupported("a row", cols, max_length_);
  if (!Supports(rows)) return Unsupported("a column", rows, max_length_);
  const std::uint64_t area = std::uint64_t{rows} * cols;
  Status status = CheckData(data, offset, area * batch);
  if (!status.ok()) return status;

  std::vector<Pass> passes;
  if (cols > 1) {  // along rows: every row of every image is one contiguous line
    Pass rows_pass;
    rows_pass.n = cols;
    rows_pass.stride = 1;
    rows_pass.line_step = cols;
    rows_pass.lines = rows * batch;
    rows_pass.lines_per_batch = rows_pass.lines;
    rows_pass.offset = static_cast<std::uint32_t>(offset);
    passes.push_back(rows_pass);
  }
  if (rows > 1) {  // along columns: cols lines per image, `cols` apart point to point
    Pass columns_pass;
    columns_pass.n = rows;
    columns_pass.stride = cols;
    columns_pass.line_step = 1;
    columns_pass.lines = cols * batch;
    columns_pass.lines_per_batch = cols;
    columns_pass.batch_stride = static_cast<std::uint32_t>(area);
    columns_pass.offset = static_cast<std::uint32_t>(offset);
    passes.push_back(columns_pass);
  }
  // A 1 x 1 transform is the identity, inverse included (its scale is 1).
  if (inverse && !passes.empty()) passes.back().scale = static_cast<float>(1.0 / area);
  for (const Pass& pass : passes) {
    status = CheckPass(pass);
    if (!status.ok()) return status;
  }
  for (const Pass& pass : passes) {
    status = RecordPass(recorder, data, pass, inverse);
    if (!status.ok()) return status;
  }
  return OkStatus();
}

Status FftKernels::Record1D(Recorder* recorder, const Buffer& data, std::uint32_t n,
                            std::uint32_t lines, bool inverse, std::uint64_t offset) const {
  if (recorder == nullptr) return InvalidArgumentError("fft: no recorder");
  if (n == 0 || lines == 0) {
    return InvalidArgumentError(
        Concat("fft: empty 1-D transform (", lines, " lines of ", n, " points)"));
  }
  if (!Supports(n)) return Unsupported("a line", n, max_length_);
  Status status = CheckData(data, offset, std::uint64_t{n} * lines);
  if (!status.ok()) return status;
  if (n == 1) return OkStatus();  // the identity

  Pass pass;
  pass.n = n;
  pass.stride = 1;
  pass.line_step = n;
  pass.lines = lines;
  pass.lines_per_batch = lines;
  pass.offset = static_cast<std::uint32_t>(offset);
  if (inverse) pass.scale = static_cast<float>(1.0 / n);
  status = CheckPass(pass);
  if (!status.ok()) return status;
  return RecordPass(recorder, data, pass, inverse);
}

Status FftKernels::RecordUnpackPairs(Recorder* recorder, const Buffer& packed,
                                     const Buffer& spectra, std::uint32_t rows, std::uint32_t cols,
                                     std::uint32_t pairs) const {
  if (recorder == nullptr) return InvalidArgumentError("unpack_pairs: no recorder");
  if (rows == 0 || cols == 0 || pairs == 0) {
    return InvalidArgumentError(
        Concat("unpack_pairs: empty (", rows, " x ", cols, " x ", pairs, " pairs)"));
  }
  if (packed.handle() == spectra.handle()) {
    return InvalidArgumentError("unpack_pairs: packed and spectra must be different buffers");
  }
  const std::uint64_t plane = std::uint64_t{rows} * cols;
  constexpr std::uint64_t kComplex = 2 * sizeof(float);
  if (packed.size() < plane * pairs * kComplex || spectra.size() < 2 * plane * pairs * kComplex) {
    return InvalidArgumentError(Concat("unpack_pairs: buffers of ", packed.size(), " and ",
                                       spectra.size(), " bytes, ", pairs, " pairs of ", rows, " x ",
                                       cols, " need ", plane * pairs * kComplex, " and ",
                                       2 * plane * pairs * kComplex));
  }
  if (2 * plane * pairs > std::numeric_limits<std::uint32_t>::max()) {
    return InvalidArgumentError("unpack_pairs: spectra beyond 2^32 complex values");
  }
  const std::uint64_t groups_x = (plane + kUnpackWorkgroupSize - 1) / kUnpackWorkgroupSize;
  const std::uint32_t per_row = std::min(pairs, max_groups_y_);
  const std::uint32_t layers = (pairs + per_row - 1) / per_row;
  if (groups_x > max_groups_x_ || layers > max_groups_z_) {
    return InvalidArgumentError(Concat("unpack_pairs: ", pairs, " pairs of ", rows, " x ", cols,
                                       " need more workgroups than the device allows"));
  }
  const UnpackPush push{rows, cols, pairs, per_row};
  const Buffer* buffers[] = {&packed, &spectra};
  return recorder->Dispatch(*unpack_, buffers, Recorder::AsBytes(push),
                            static_cast<std::uint32_t>(groups_x), per_row, layers, "unpack_pairs");
}

}  // namespace wingman::kernels::vulkan
