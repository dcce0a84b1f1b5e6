#version 450
// Batched in-place complex 1-D FFT along lines (kernels/vulkan/fft_vulkan.h). One workgroup
// transforms L lines of the same length n (L a power of two, 1..64, L n <= 1024) in workgroup
// shared memory: mixed-radix Stockham autosort stages of radix 8, 4, 2, 3 and 5 (the radix
// sequence planned by the host), results in natural order. Complex values are interleaved
// (re, im) floats.
//
// Addressing: line g (0 <= g < lines) of the dispatch is batch item b = g / lines_per_batch,
// line w = g % lines_per_batch of it, and starts at element
//   offset + b * batch_stride + w * line_step;
// its point e lies e * stride further. Row pass of a 2-D transform: stride 1, line_step = cols
// (flagged `contiguous`); column pass: stride = cols, line_step 1, batch_stride = rows * cols.
//
// Shared layout, element-major: point e of the group's line l lives at s[e L + l]. A stage of
// radix r over all L lines is then the single-line Stockham stage with every index scaled by L:
// butterfly G in [0, L n / r) has line l = G mod L, j = G / L, k = j mod ns, inputs
// G + q (L n / r) (q = 0..r-1), multiplied by w^(q k), w = exp(-+ 2 pi i / (ns r)), and outputs
// at point (j - k) r + k + q ns of line l; ns is the product of the earlier stages' radices.
// Stage 0 reads its inputs from `data` (ns = 1: no twiddles), the last stage writes its outputs
// to `data` (ns r = n: the point is k + q ns), scaled; the stages between ping-pong between the
// two halves of the shared array, with a barrier after every stage but the last. The host
// appends a radix-1 stage (a copy) to one-stage plans, so that there are always two.
//
// Twiddles come from a table the host computes in double precision: twiddles[twiddle_base + m]
// = exp(-2 pi i m / n) for m in [0, n); w^k is entry k n / (ns r), w^(q k) = (w^k)^q, and the
// inverse uses the conjugates.
//
// On CPU devices (lavapipe) invocations run as SIMD lanes: both sides of every if run under a
// mask, a loop body runs at least once, and each memory access is a loop over the lanes. Hence
// one generic butterfly loop per kind of stage (no per-radix code paths), data access fused
// into the first and last stages, neighbouring invocations on neighbouring elements of `data`,
// and a float-reciprocal division.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

const uint kWorkgroupSize = 64;
const uint kCapacity = 1024;  // points per half of the shared array: 2 x 8 KiB

layout(std430, set = 0, binding = 0) buffer Data { vec2 data[]; };
layout(std430, set = 0, binding = 1) readonly buffer Twiddles { vec2 twiddles[]; };

layout(push_constant) uniform PushConstants {
  uint n;             // points per line (a product of the radices), <= kCapacity
  uint stages;        // number of radix stages, 2..8
  uint radices;       // radix of stage i in bits 4i..4i+3 (8, 4, 2, 3, 5; the last may be 1)
  uint twiddle_base;  // first entry of this n's twiddle table
  uint stride;        // elements between consecutive points of a line
  uint line_step;     // elements between consecutive lines of one batch item
  uint lines_per_batch;
  uint batch_stride;  // elements between consecutive batch items
  uint offset;        // element of line 0's first point
  uint lines;         // lines in the dispatch
  uint group_shift;   // log2 of the lines per workgroup (L <= kWorkgroupSize)
  uint contiguous;    // 1: line g starts at offset + g n (stride 1, one batch item)
  float direction;    // 1: forward, exp(-2 pi i ...); -1: inverse, exp(+2 pi i ...)
  float scale;        // applied on write-back (1, or 1 / points of the whole inverse transform)
} pc;

shared vec2 s[2 * kCapacity];

// a * b, complex.
vec2 Mul(vec2 a, vec2 b) { return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }

// i * a * sign.
vec2 TimesI(vec2 a, float sign) { return vec2(-a.y, a.x) * sign; }

// The r-point DFTs, in place; dir = 1: exp(-2 pi i qk / r), -1: exp(+2 pi i qk / r).
void Dft2(inout vec2 a0, inout vec2 a1) {
  const vec2 d = a0 - a1;
  a0 += a1;
  a1 = d;
}

void Dft3(float dir, inout vec2 a0, inout vec2 a1, inout vec2 a2) {
  // X1,2 = a0 - (a1 + a2) / 2 -+ i dir sin(pi / 3) (a1 - a2)
  const vec2 sum = a1 + a2;
  const vec2 m = a0 - 0.5 * sum;
  const vec2 v = TimesI(a1 - a2, -0.86602540378443865 * dir);
  a0 += sum;
  a1 = m + v;
  a2 = m - v;
}

void Dft4(float dir, inout vec2 a0, inout vec2 a1, inout vec2 a2, inout vec2 a3) {
  const vec2 t0 = a0 + a2;
  const vec2 t1 = a0 - a2;
  const vec2 t2 = a1 + a3;
  const vec2 t3 = TimesI(a1 - a3, -dir);  // (a1 - a3) (-+ i)
  a0 = t0 + t2;
  a1 = t1 + t3;
  a2 = t0 - t2;
  a3 = t1 - t3;
}

void Dft5(float dir, inout vec2 a0, inout vec2 a1, inout vec2 a2, inout vec2 a3, inout vec2 a4) {
  const float c1 = 0.30901699437494742;   // cos(2 pi / 5)
  const float c2 = -0.80901699437494742;  // cos(4 pi / 5)
  const float s1 = 0.95105651629515357;   // sin(2 pi / 5)
  const float s2 = 0.58778525229247313;   // sin(4 pi / 5)
  const vec2 t1 = a1 + a4;
  const vec2 t2 = a2 + a3;
  const vec2 d1 = a1 - a4;
  const vec2 d2 = a2 - a3;
  const vec2 m1 = a0 + c1 * t1 + c2 * t2;
  const vec2 m2 = a0 + c2 * t1 + c1 * t2;
  const vec2 v1 = TimesI(s1 * d1 + s2 * d2, -dir);
  const vec2 v2 = TimesI(s2 * d1 - s1 * d2, -dir);
  a0 += t1 + t2;
  a1 = m1 + v1;
  a2 = m2 + v2;
  a3 = m2 - v2;
  a4 = m1 - v1;
}

void Dft8(float dir, inout vec2 a0, inout vec2 a1, inout vec2 a2, inout vec2 a3, inout vec2 a4,
          inout vec2 a5, inout vec2 a6, inout vec2 a7) {
  // Even and odd halves, then X_k = E_k + w8^k O_k, X_(k+4) = E_k - w8^k O_k.
  Dft4(dir, a0, a2, a4, a6);
  Dft4(dir, a1, a3, a5, a7);
  const float h = 0.70710678118654752;  // sqrt(1/2)
  const vec2 o0 = a1;
  const vec2 o1 = Mul(a3, vec2(h, -h * dir));
  const vec2 o2 = TimesI(a5, -dir);
  const vec2 o3 = Mul(a7, vec2(-h, -h * dir));
  const vec2 e0 = a0, e1 = a2, e2 = a4, e3 = a6;
  a0 = e0 + o0;
  a4 = e0 - o0;
  a1 = e1 + o1;
  a5 = e1 - o1;
  a2 = e2 + o2;
  a6 = e2 - o2;
  a3 = e3 + o3;
  a7 = e3 - o3;
}

// The r-point DFT of a0..a(r-1) in place, r = 1..5 or 8.
void Dft(uint r, float dir, inout vec2 a0, inout vec2 a1, inout vec2 a2, inout vec2 a3,
         inout vec2 a4, inout vec2 a5, inout vec2 a6, inout vec2 a7) {
  if (r == 8u) {
    Dft8(dir, a0, a1, a2, a3, a4, a5, a6, a7);
  } else if (r == 2u) {
    Dft2(a0, a1);
  } else if (r == 3u) {
    Dft3(dir, a0, a1, a2);
  } else if (r == 4u) {
    Dft4(dir, a0, a1, a2, a3);
  } else if (r == 5u) {
    Dft5(dir, a0, a1, a2, a3, a4);
  }
}

// a / b for a < 2^22, b >= 1, with b_inverse = 1.0 / float(b): the float quotient is off by at
// most one and corrected (an integer division is far slower on CPU devices).
uint FastDivide(uint a, uint b, float b_inverse) {
  uint q = uint(float(a) * b_inverse);
  if (q * b > a) {
    q -= 1u;
  } else if ((q + 1u) * b <= a) {
    q += 1u;
  }
  return q;
}

// w^k (conjugated for the inverse) from the table.
vec2 Twiddle(uint index, float dir) {
  const vec2 w = twiddles[pc.twiddle_base + index];
  return vec2(w.x, w.y * dir);
}

void main() {
  const uint t = gl_LocalInvocationID.x;
  const uint group = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  const uint shift = pc.group_shift;
  const uint lines_here = 1u << shift;
  const uint first_line = group << shift;
  if (first_line >= pc.lines) return;  // a padding group of the 2-D grid (uniform)
  const uint n = pc.n;
  const uint points = n << shift;
  const float dir = pc.direction;
  const uint last = pc.stages - 1u;  // >= 1: the host appends a radix-1 stage to one-stage plans

  // The first and last stages assign their butterflies so that neighbouring invocations touch
  // neighbouring elements of `data`: line-major when the group's lines are one contiguous block
  // (a row pass), else element-major, where invocation t always works on line t mod L (L divides
  // the workgroup size), and neighbouring lines are neighbouring columns.
  const bool contiguous = pc.contiguous != 0u;
  const uint block = pc.offset + first_line * n;
  const uint own_line = t & (lines_here - 1u);
  const uint own_batch = (first_line + own_line) / pc.lines_per_batch;
  const uint own_start = pc.offset + own_batch * pc.batch_stride +
                         (first_line + own_line - own_batch * pc.lines_per_batch) * pc.line_step;

  // Stage 0: ns = 1, so k = 0 (no twiddles) and output q is point j r + q.
  {
    const uint r = pc.radices & 15u;
    const uint m = n / r;  // butterflies per line
    const float m_inverse = 1.0 / float(m);
    const uint step = m * pc.stride;
    for (uint g = t; g < points / r; g += kWorkgroupSize) {
      const uint cl = FastDivide(g, m, m_inverse);
      const uint l = contiguous ? cl : own_line;
      const uint j = contiguous ? g - cl * m : g >> shift;
      const uint at = (contiguous ? block + l * n : own_start) + j * pc.stride;
      vec2 a0 = vec2(0.0), a1 = vec2(0.0), a2 = vec2(0.0), a3 = vec2(0.0), a4 = vec2(0.0);
      vec2 a5 = vec2(0.0), a6 = vec2(0.0), a7 = vec2(0.0);
      if (first_line + l < pc.lines) {
        a0 = data[at];
        a1 = data[at + step];
        if (r >= 3u) a2 = data[at + 2u * step];
        if (r >= 4u) a3 = data[at + 3u * step];
        if (r >= 5u) a4 = data[at + 4u * step];
        if (r == 8u) {
          a5 = data[at + 5u * step];
          a6 = data[at + 6u * step];
          a7 = data[at + 7u * step];
        }
      }
      Dft(r, dir, a0, a1, a2, a3, a4, a5, a6, a7);
      const uint o = kCapacity + ((j * r) << shift) + l;
      s[o] = a0;
      s[o + lines_here] = a1;
      if (r >= 3u) s[o + 2u * lines_here] = a2;
      if (r >= 4u) s[o + 3u * lines_here] = a3;
      if (r >= 5u) s[o + 4u * lines_here] = a4;
      if (r == 8u) {
        s[o + 5u * lines_here] = a5;
        s[o + 6u * lines_here] = a6;
        s[o + 7u * lines_here] = a7;
      }
    }
    barrier();
  }

  // The stages between, shared memory to shared memory; halves alternate.
  uint in_base = kCapacity;
  uint ns = pc.radices & 15u;
  for (uint stage = 1u; stage < last; ++stage) {
    const uint r = (pc.radices >> (4u * stage)) & 15u;
    const uint out_base = kCapacity - in_base;
    const uint butterflies = points / r;     // L n / r
    const uint twiddle_step = n / (ns * r);  // table entries of w^1
    const uint out_step = ns << shift;
    const float ns_inverse = 1.0 / float(ns);
    for (uint g = t; g < butterflies; g += kWorkgroupSize) {
      const uint j = g >> shift;
      const uint jq = FastDivide(j, ns, ns_inverse);
      const uint k = j - jq * ns;
      const uint o = out_base + (((jq * ns * r + k) << shift) | (g & (lines_here - 1u)));
      const uint i = in_base + g;
      // w^(q k) = (w^k)^q from one table entry
      const vec2 w1 = Twiddle(k * twiddle_step, dir);
      const vec2 w2 = Mul(w1, w1);
      vec2 a0 = s[i];
      vec2 a1 = Mul(s[i + butterflies], w1);
      vec2 a2 = vec2(0.0), a3 = vec2(0.0), a4 = vec2(0.0);
      vec2 a5 = vec2(0.0), a6 = vec2(0.0), a7 = vec2(0.0);
      if (r >= 3u) a2 = Mul(s[i + 2u * butterflies], w2);
      const vec2 w3 = Mul(w2, w1);
      const vec2 w4 = Mul(w2, w2);
      if (r >= 4u) a3 = Mul(s[i + 3u * butterflies], w3);
      if (r >= 5u) a4 = Mul(s[i + 4u * butterflies], w4);
      if (r == 8u) {
        a5 = Mul(s[i + 5u * butterflies], Mul(w4, w1));
        a6 = Mul(s[i + 6u * butterflies], Mul(w4, w2));
        a7 = Mul(s[i + 7u * butterflies], Mul(w4, w3));
      }
      Dft(r, dir, a0, a1, a2, a3, a4, a5, a6, a7);
      s[o] = a0;
      s[o + out_step] = a1;
      if (r >= 3u) s[o + 2u * out_step] = a2;
      if (r >= 4u) s[o + 3u * out_step] = a3;
      if (r >= 5u) s[o + 4u * out_step] = a4;
      if (r == 8u) {
        s[o + 5u * out_step] = a5;
        s[o + 6u * out_step] = a6;
        s[o + 7u * out_step] = a7;
      }
    }
    barrier();
    in_base = out_base;
    ns *= r;
  }

  // The last stage: ns r = n, so jq = 0, k = j, and output q is point k + q ns, written to
  // `data` scaled. Radix 1 (after a one-stage plan) is a copy.
  {
    const uint r = (pc.radices >> (4u * last)) & 15u;
    const uint m = ns;  // butterflies per line: n / r
    const float m_inverse = 1.0 / float(m);
    const uint twiddle_step = n / (ns * r);
    const uint in_step = m << shift;
    const uint step = ns * pc.stride;
    for (uint g = t; g < points / r; g += kWorkgroupSize) {
      const uint cl = FastDivide(g, m, m_inverse);
      const uint l = contiguous ? cl : own_line;
      const uint k = contiguous ? g - cl * m : g >> shift;
      const uint i = in_base + (k << shift) + l;
      const vec2 w1 = Twiddle(k * twiddle_step, dir);
      const vec2 w2 = Mul(w1, w1);
      vec2 a0 = s[i];
      vec2 a1 = vec2(0.0), a2 = vec2(0.0), a3 = vec2(0.0), a4 = vec2(0.0);
      vec2 a5 = vec2(0.0), a6 = vec2(0.0), a7 = vec2(0.0);
      if (r >= 2u) a1 = Mul(s[i + in_step], w1);
      if (r >= 3u) a2 = Mul(s[i + 2u * in_step], w2);
      const vec2 w3 = Mul(w2, w1);
      const vec2 w4 = Mul(w2, w2);
      if (r >= 4u) a3 = Mul(s[i + 3u * in_step], w3);
      if (r >= 5u) a4 = Mul(s[i + 4u * in_step], w4);
      if (r == 8u) {
        a5 = Mul(s[i + 5u * in_step], Mul(w4, w1));
        a6 = Mul(s[i + 6u * in_step], Mul(w4, w2));
        a7 = Mul(s[i + 7u * in_step], Mul(w4, w3));
      }
      Dft(r, dir, a0, a1, a2, a3, a4, a5, a6, a7);
      if (first_line + l < pc.lines) {
        const uint at = (contiguous ? block + l * n : own_start) + k * pc.stride;
        data[at] = a0 * pc.scale;
        if (r >= 2u) data[at + step] = a1 * pc.scale;
        if (r >= 3u) data[at + 2u * step] = a2 * pc.scale;
        if (r >= 4u) data[at + 3u * step] = a3 * pc.scale;
        if (r >= 5u) data[at + 4u * step] = a4 * pc.scale;
        if (r == 8u) {
          data[at + 5u * step] = a5 * pc.scale;
          data[at + 6u * step] = a6 * pc.scale;
          data[at + 7u * step] = a7 * pc.scale;
        }
      }
    }
  }
}
