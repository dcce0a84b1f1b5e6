#version 450
// Reductions of DSST's 1-D scale filter (SPEC section 2; cpu::ScaleFilterCpu::Respond and
// cpu::AnalyzeScaleResponse), one workgroup per request: the response is the real part of the
// direct inverse S-point DFT of the filtered spectrum (correlate.comp's output), scaled by 1/S,
//   v[n] = Re(sum_k G[k] e^{+2 pi i k n / S}) / S,
// then its first maximum, the parabolic offset through its neighbours (none at the ends,
// clamped to [-0.5, 0.5], 0 where the parabola does not open downwards) and PSR over the samples
// with |n - best| > exclusion (population variance of the deviations from the sidelobe mean,
// summed as offsets from the peak to keep the float error small).

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

struct ScaleResult {
  int best;           // argmax sample index
  float peak_offset;  // best - (S - 1) / 2 (integer division) + parabolic offset
  float peak;         // response at best
  float psr;          // 0 with fewer than 2 sidelobe samples
};

layout(std430, set = 0, binding = 0) readonly buffer Spectra { vec2 spectra[]; };  // R x S
layout(std430, set = 0, binding = 1) writeonly buffer Responses { float responses[]; };  // R x S
layout(std430, set = 0, binding = 2) writeonly buffer Results { ScaleResult results[]; };  // R

layout(push_constant) uniform PushConstants {
  uint num_scales;  // S, at most kMaxScales
  uint requests;    // R
  uint exclusion;   // PSR excludes |n - best| <= exclusion
} pc;

const uint kThreads = 64;      // local_size_x
const uint kMaxScales = 1024;  // ResponseKernels::kMaxScales

shared vec2 twiddle[kMaxScales];  // e^{+2 pi i m / S}, m = 0..S-1
shared float response[kMaxScales];
shared float s_max[kThreads];
shared uint s_arg[kThreads];
shared float s_sum[kThreads];
shared uint s_count[kThreads];

// (cos, sin) of 2 pi m / s for m < s, as in scale_transform.comp.
vec2 CosSin(uint m, uint s) {
  const uint quarter = (4u * m) / s;
  const uint rem = 4u * m - quarter * s;
  const bool upper = 2u * rem > s;
  const float t = 1.5707963267948966 * float(upper ? s - rem : rem) / float(s);
  const float t2 = t * t;
  const float sn =
      t * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))));
  const float cs =
      1.0 - t2 / 2.0 *
                (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))));
  vec2 c = upper ? vec2(sn, cs) : vec2(cs, sn);
  if (quarter == 1u) {
    c = vec2(-c.y, c.x);
  } else if (quarter == 2u) {
    c = -c;
  } else if (quarter == 3u) {
    c = vec2(c.y, -c.x);
  }
  return c;
}

void main() {
  const uint r = gl_WorkGroupID.x;
  const uint tid = gl_LocalInvocationID.x;
  const uint s = pc.num_scales;
  if (r >= pc.requests) return;
  for (uint m = tid; m < s; m += kThreads) twiddle[m] = CosSin(m, s);
  barrier();

  // Inverse transform and per-thread first maximum.
  const uint base = r * s;
  float best = -uintBitsToFloat(0x7f800000u);
  uint arg = 0xffffffffu;
  for (uint n = tid; n < s; n += kThreads) {
    float acc = 0.0;
    uint m = 0;  // k * n mod S
    for (uint k = 0; k < s; ++k) {
      const vec2 gk = spectra[base + k];
      const vec2 w = twiddle[m];
      acc += gk.x * w.x - gk.y * w.y;
      m += n;
      if (m >= s) m -= s;
    }
    const float v = acc / float(s);
    response[n] = v;
    responses[base + n] = v;
    if (v > best) {
      best = v;
      arg = n;
    }
  }
  s_max[tid] = best;
  s_arg[tid] = arg;
  barrier();
  for (uint stride = kThreads / 2; stride > 0; stride >>= 1) {
    if (tid < stride) {
      const uint o = tid + stride;
      if (s_max[o] > s_max[tid] || (s_max[o] == s_max[tid] && s_arg[o] < s_arg[tid])) {
        s_max[tid] = s_max[o];
        s_arg[tid] = s_arg[o];
      }
    }
    barrier();
  }
  const uint peak_index = s_arg[0] < s ? s_arg[0] : 0u;  // all-NaN responses: index 0
  const float peak = response[peak_index];
  const int ex = int(min(pc.exclusion, 0x7fffffffu));
  barrier();

  // Sidelobe mean, as an offset from the peak.
  float sum = 0.0;
  uint count = 0;
  for (uint n = tid; n < s; n += kThreads) {
    if (abs(int(n) - int(peak_index)) <= ex) continue;
    sum += response[n] - peak;
    ++count;
  }
  s_sum[tid] = sum;
  s_count[tid] = count;
  barrier();
  for (uint stride = kThreads / 2; stride > 0; stride >>= 1) {
    if (tid < stride) {
      s_sum[tid] += s_sum[tid + stride];
      s_count[tid] += s_count[tid + stride];
    }
    barrier();
  }
  const uint sidelobe = s_count[0];
  const float mean_offset = sidelobe > 0 ? s_sum[0] / float(sidelobe) : 0.0;  // mean - peak
  barrier();

  // Sidelobe squared deviations.
  float sq = 0.0;
  for (uint n = tid; n < s; n += kThreads) {
    if (abs(int(n) - int(peak_index)) <= ex) continue;
    const float d = (response[n] - peak) - mean_offset;
    sq += d * d;
  }
  s_sum[tid] = sq;
  barrier();
  for (uint stride = kThreads / 2; stride > 0; stride >>= 1) {
    if (tid < stride) s_sum[tid] += s_sum[tid + stride];
    barrier();
  }

  if (tid != 0) return;
  float offset = 0.0;
  if (peak_index > 0 && peak_index + 1 < s) {
    const float l = response[peak_index - 1], rv = response[peak_index + 1];
    const float denom = l - 2.0 * peak + rv;
    if (denom < 0.0) offset = clamp(0.5 * (l - rv) / denom, -0.5, 0.5);
  }
  float psr = 0.0;
  if (sidelobe >= 2) {
    const float sd = sqrt(max(0.0, s_sum[0] / float(sidelobe)));
    psr = sd > 1e-12 ? -mean_offset / sd : 0.0;
  }
  results[r] = ScaleResult(int(peak_index),
                           float(int(peak_index) - int((s - 1u) / 2u)) + offset, peak, psr);
}
