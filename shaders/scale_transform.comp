#version 450
// Forward transform of DSST's 1-D scale filter (SPEC section 2; cpu::ScaleFilterCpu::Transform),
// batched over requests: each of the d feature values of the S scale samples is windowed and
// transformed along the scale axis by a direct S-point DFT (S need not be 2,3,5-smooth):
//   out[r][c][k] = sum_n window[n] * samples[r][n][c] * e^{-2 pi i k n / S}.
// Samples are R x S x d floats (one sample's features contiguous); the output is R x d x S
// complex (interleaved re, im), the channel-major layout of update.comp and correlate.comp.
// One invocation per (channel c, request r), x = c, y = r, computing all S frequencies: few
// workgroups, each of which computes the S twiddles once into shared memory (exactly reduced to
// [0, pi/4] and evaluated by polynomials accurate to float rounding; GLSL's sin/cos need not
// be).

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Samples { float x[]; };    // R x S x d
layout(std430, set = 0, binding = 1) readonly buffer Window { float window[]; };  // S
layout(std430, set = 0, binding = 2) writeonly buffer Spectra { vec2 spectra[]; };  // R x d x S

layout(push_constant) uniform PushConstants {
  uint num_scales;  // S, at most kMaxScales
  uint dim;         // d
  uint requests;    // R
} pc;

const uint kThreads = 64;      // local_size_x
const uint kMaxScales = 1024;  // ResponseKernels::kMaxScales
const uint kBlock = 8;         // frequencies per sweep over the samples

shared vec2 twiddle[kMaxScales];  // e^{-2 pi i m / S}, m = 0..S-1

// (cos, sin) of 2 pi m / s for m < s: the quadrant and the octant come from integers, the
// remaining angle in [0, pi/4] goes through Taylor polynomials (truncation below 2e-9).
vec2 CosSin(uint m, uint s) {
  const uint quarter = (4u * m) / s;
  const uint rem = 4u * m - quarter * s;  // angle in the quadrant: (pi / 2) rem / s
  const bool upper = 2u * rem > s;        // past pi / 4: use the complement
  const float t = 1.5707963267948966 * float(upper ? s - rem : rem) / float(s);
  const float t2 = t * t;
  const float sn =
      t * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))));
  const float cs =
      1.0 - t2 / 2.0 *
                (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))));
  vec2 c = upper ? vec2(sn, cs) : vec2(cs, sn);  // (cos, sin) within the quadrant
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
  const uint c = gl_GlobalInvocationID.x;
  const uint r = gl_WorkGroupID.y;
  const uint s = pc.num_scales;
  for (uint m = gl_LocalInvocationID.x; m < s; m += kThreads) {
    const vec2 cs = CosSin(m, s);
    twiddle[m] = vec2(cs.x, -cs.y);
  }
  barrier();
  if (c >= pc.dim || r >= pc.requests) return;
  const uint in_base = r * s * pc.dim + c;
  const uint out_base = (r * pc.dim + c) * s;
  // The input is real: only k = 0..S/2 are computed, the others are their conjugates (as
  // cv::dft's complex output of a real input is). Blocks of kBlock frequencies share each
  // sample load.
  const uint upper_k = s / 2 + 1;
  for (uint k0 = 0; k0 < upper_k; k0 += kBlock) {
    vec2 acc[kBlock];
    uint m[kBlock];     // (k0 + j) * n mod S
    uint step[kBlock];  // k0 + j, 0 past the end
    for (uint j = 0; j < kBlock; ++j) {
      acc[j] = vec2(0.0);
      m[j] = 0;
      step[j] = k0 + j < upper_k ? k0 + j : 0;
    }
    for (uint n = 0; n < s; ++n) {
      const float v = window[n] * x[in_base + n * pc.dim];
      for (uint j = 0; j < kBlock; ++j) {
        acc[j] += v * twiddle[m[j]];
        m[j] += step[j];
        if (m[j] >= s) m[j] -= s;
      }
    }
    for (uint j = 0; j < kBlock; ++j) {
      const uint k = k0 + j;
      if (k >= upper_k) break;
      spectra[out_base + k] = acc[j];
      if (k > 0 && s - k != k) spectra[out_base + s - k] = vec2(acc[j].x, -acc[j].y);
    }
  }
}
