#version 450
// Reductions on 2-D correlation responses, one workgroup per patch: the integer peak (the first
// maximum in row-major order, like cv::minMaxLoc), the sub-cell shift (a parabola through the
// peak and its two circular neighbours per axis, wrapped to the signed shift), PSR over the
// sidelobe outside the (2r+1)^2 circular window around the peak, and APCE over the whole map
// (SPEC sections 2 and 4; cpu::AnalyzeResponse). With a histogram weight w > 0 the peak, shift
// and value are those of the merged map (1 - w) * correlation + w * histogram (Staple), PSR and
// APCE stay the correlation's (CpuBackend::DetectTranslation).
//
// Two passes over the map, each reduced through a shared-memory tree: (1) max with
// lowest-index tie-break, min, merged max, the map's mean; (2) energy sum of (v - min)^2 and,
// over the sidelobe, the count and the sums of (v - mean) and (v - mean)^2. The map's mean is
// within (window excess) / (rows cols) of the sidelobe's, so the variance formula does not
// cancel; with per-invocation partial sums and a tree the float results stay within ~1e-6 of
// the CPU's double-precision sums.

layout(local_size_x = 256, local_size_y = 1, local_size_z = 1) in;

struct PatchParams {
  uint exclusion;          // PSR exclusion radius r in cells
  float histogram_weight;  // w; 0: no merge
  uint histogram_offset;   // first float of this patch's rows x cols histogram map
  uint pad;
};

struct PeakResult {
  int peak_x;
  int peak_y;
  float shift_x;
  float shift_y;
  float value;
  float psr;
  float apce;
  float pad;
};

layout(std430, set = 0, binding = 0) readonly buffer Responses { vec2 g[]; };  // P x rows x cols
layout(std430, set = 0, binding = 1) readonly buffer Histograms { float h[]; };
layout(std430, set = 0, binding = 2) readonly buffer Patches { PatchParams patch_params[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Results { PeakResult results[]; };

layout(push_constant) uniform PushConstants {
  uint rows;
  uint cols;
  uint patches;
  uint has_histograms;  // 0: binding 1 is a stand-in; a patch with w > 0 is then invalid
} pc;

const uint kThreads = 256;  // local_size_x

shared float s_max[kThreads];
shared uint s_arg[kThreads];
shared float s_min[kThreads];
shared float s_mmax[kThreads];
shared uint s_marg[kThreads];
shared float s_sum[kThreads];
shared float s_sq[kThreads];
shared float s_energy[kThreads];
shared uint s_count[kThreads];

// True if (v, i) beats (best, arg): larger, or equal at a lower index (first in row-major order).
bool Better(float v, uint i, float best, uint arg) {
  return v > best || (v == best && i < arg);
}

uint g_base;     // first element of this patch's response
uint h_base;     // first element of this patch's histogram map
float g_weight;  // histogram weight of this patch

float Merged(uint i) {
  return (1.0 - g_weight) * g[g_base + i].x + g_weight * h[h_base + i];
}

// Merged (or plain) response at (y, x) with circular wrap.
float At(int y, int x, bool merge) {
  const int rows = int(pc.rows), cols = int(pc.cols);
  const uint i = uint(((y + rows) % rows) * cols + (x + cols) % cols);
  return merge ? Merged(i) : g[g_base + i].x;
}

// Vertex offset of the parabola through (-1, l), (0, c), (1, r), clamped to [-0.5, 0.5]; 0 where
// it does not open downwards.
float ParabolaOffset(float l, float c, float r) {
  const float denom = l - 2.0 * c + r;
  if (denom >= 0.0) return 0.0;
  return clamp(0.5 * (l - r) / denom, -0.5, 0.5);
}

// Circular distance of index i from 0 on a ring of n, signed (i <= n / 2 stays positive).
int Wrap(int i, int n) { return i <= n / 2 ? i : i - n; }

void main() {
  const uint p = gl_WorkGroupID.x;
  const uint tid = gl_LocalInvocationID.x;
  if (p >= pc.patches) return;
  const uint n = pc.rows * pc.cols;
  const PatchParams params = patch_params[p];
  g_base = p * n;
  h_base = params.histogram_offset;
  g_weight = params.histogram_weight;
  const bool merge = g_weight > 0.0;
  if (merge) {
    // The histogram map must lie inside the histogram buffer (uniform over the workgroup).
    const uint h_len = uint(h.length());
    if (pc.has_histograms == 0 || h_base > h_len || n > h_len - h_base) {
      if (tid == 0) {
        results[p] = PeakResult(-1, -1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
      }
      return;
    }
  }
  const float kInf = uintBitsToFloat(0x7f800000u);
  const float v0 = g[g_base].x;  // reference for the map's sum

  // Pass 1: max (first in row-major order), min, merged max, sum of (v - v0).
  float best = -kInf, lo = kInf, mbest = -kInf, sum = 0.0;
  uint arg = 0xffffffffu, marg = 0xffffffffu;
  for (uint i = tid; i < n; i += kThreads) {
    const float v = g[g_base + i].x;
    if (v > best) {
      best = v;
      arg = i;
    }
    lo = min(lo, v);
    sum += v - v0;
    if (merge) {
      const float m = Merged(i);
      if (m > mbest) {
        mbest = m;
        marg = i;
      }
    }
  }
  s_max[tid] = best;
  s_arg[tid] = arg;
  s_min[tid] = lo;
  s_mmax[tid] = mbest;
  s_marg[tid] = marg;
  s_sum[tid] = sum;
  barrier();
  for (uint stride = kThreads / 2; stride > 0; stride >>= 1) {
    if (tid < stride) {
      const uint o = tid + stride;
      if (Better(s_max[o], s_arg[o], s_max[tid], s_arg[tid])) {
        s_max[tid] = s_max[o];
        s_arg[tid] = s_arg[o];
      }
      s_min[tid] = min(s_min[tid], s_min[o]);
      if (Better(s_mmax[o], s_marg[o], s_mmax[tid], s_marg[tid])) {
        s_mmax[tid] = s_mmax[o];
        s_marg[tid] = s_marg[o];
      }
      s_sum[tid] += s_sum[tid + stride];
    }
    barrier();
  }
  const float max_v = s_max[0];
  const float min_v = s_min[0];
  const uint peak = s_arg[0] < n ? s_arg[0] : 0u;  // all-NaN maps: index 0
  // The whole map's mean: close to the sidelobe's, so deviations from it do not cancel.
  const float mean_offset = s_sum[0] / float(n);  // mean - v0
  const float ref = v0 + mean_offset;
  const int py = int(peak / pc.cols), px = int(peak % pc.cols);
  const int rows = int(pc.rows), cols = int(pc.cols);
  const int r = int(min(params.exclusion, 0x7fffffffu));
  barrier();  // everyone has read the pass-1 results before the arrays are reused

  // Pass 2: energy about the min; sidelobe count, sums of (v - ref) and (v - ref)^2. Each
  // invocation walks its cells i = tid + j * kThreads keeping (y, x) of i up to date without
  // a division per cell.
  const int step_y = int(kThreads / pc.cols), step_x = int(kThreads % pc.cols);
  int y = int(tid / pc.cols), x = int(tid % pc.cols);
  float energy = 0.0, s1 = 0.0, s2 = 0.0;
  uint count = 0;
  for (uint i = tid; i < n; i += kThreads) {
    const float v = g[g_base + i].x;
    const float e = v - min_v;
    energy += e * e;
    int dy = abs(y - py);
    dy = min(dy, rows - dy);
    int dx = abs(x - px);
    dx = min(dx, cols - dx);
    if (dx > r || dy > r) {
      const float d = v - ref;
      s1 += d;
      s2 += d * d;
      ++count;
    }
    x += step_x;
    y += step_y;
    if (x >= cols) {
      x -= cols;
      ++y;
    }
  }
  s_sum[tid] = s1;
  s_sq[tid] = s2;
  s_energy[tid] = energy;
  s_count[tid] = count;
  barrier();
  for (uint stride = kThreads / 2; stride > 0; stride >>= 1) {
    if (tid < stride) {
      s_sum[tid] += s_sum[tid + stride];
      s_sq[tid] += s_sq[tid + stride];
      s_energy[tid] += s_energy[tid + stride];
      s_count[tid] += s_count[tid + stride];
    }
    barrier();
  }
  const uint sidelobe = s_count[0];
  const float total_energy = s_energy[0];

  if (tid != 0) return;
  PeakResult result;
  result.pad = 0.0;
  // Peak and sub-cell shift of the merged (or plain) response.
  const uint mpeak = merge ? (s_marg[0] < n ? s_marg[0] : 0u) : peak;
  const float value = merge ? s_mmax[0] : max_v;
  const int my = int(mpeak / pc.cols), mx = int(mpeak % pc.cols);
  const float ox =
      cols >= 3 ? ParabolaOffset(At(my, mx - 1, merge), value, At(my, mx + 1, merge)) : 0.0;
  const float oy =
      rows >= 3 ? ParabolaOffset(At(my - 1, mx, merge), value, At(my + 1, mx, merge)) : 0.0;
  result.peak_x = mx;
  result.peak_y = my;
  result.shift_x = float(Wrap(mx, cols)) + ox;
  result.shift_y = float(Wrap(my, rows)) + oy;
  result.value = value;
  // PSR = (max - mean) / sd of the sidelobe, population variance.
  result.psr = 0.0;
  if (sidelobe >= 2) {
    const float mean_d = s_sum[0] / float(sidelobe);  // sidelobe mean - ref
    const float sd = sqrt(max(0.0, s_sq[0] / float(sidelobe) - mean_d * mean_d));
    result.psr = sd > 1e-12 ? ((max_v - ref) - mean_d) / sd : 0.0;
  }
  // APCE = |max - min|^2 / mean((v - min)^2).
  const float mean_energy = total_energy / float(n);
  const float span = max_v - min_v;
  result.apce = mean_energy > 1e-20 ? span * span / mean_energy : 0.0;
  results[p] = result;
}
