#version 450
// Multichannel spectral correlation, SPEC eq. 7 in the frequency domain, batched over patches:
//   G_p[k] = sum_l conj(A_{m,l}[k]) Z_{s,l}[k] / (B_m[k] + lambda_p),  m = model of patch p,
//   s = its sample (p itself, or another patch's when several models share one window).
// Complex values are interleaved (re, im) floats; spectra are full complex N-point spectra.
// One invocation per (frequency k, patch p): x = k, y = p. Channels are summed in order l = 0..L-1
// like the CPU reference.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

struct PatchParams {
  uint model;    // index of the model (A, B) this patch is correlated with
  float lambda;  // regularizer of eq. 7
  uint sample_index;  // the sample Z_s it correlates: 0xFFFFFFFF = its own (s = p)
  uint pad;
};

layout(std430, set = 0, binding = 0) readonly buffer Numerators { vec2 a[]; };   // M x L x N
layout(std430, set = 0, binding = 1) readonly buffer Denominators { float b[]; };  // M x N
layout(std430, set = 0, binding = 2) readonly buffer Samples { vec2 z[]; };      // P x L x N
layout(std430, set = 0, binding = 3) readonly buffer Patches { PatchParams patch_params[]; };
layout(std430, set = 0, binding = 4) writeonly buffer Responses { vec2 g[]; };   // P x N

layout(push_constant) uniform PushConstants {
  uint n;         // frequencies per channel
  uint channels;  // L
  uint patches;   // P
  uint models;    // M; params naming a model >= M are skipped
} pc;

void main() {
  const uint k = gl_GlobalInvocationID.x;
  const uint p = gl_GlobalInvocationID.y;
  if (k >= pc.n || p >= pc.patches) return;
  const PatchParams params = patch_params[p];
  if (params.model >= pc.models) return;
  const uint a_base = params.model * pc.channels * pc.n + k;
  const uint s = params.sample_index == 0xFFFFFFFFu ? p : params.sample_index;
  const uint z_base = s * pc.channels * pc.n + k;
  vec2 acc = vec2(0.0);
  for (uint l = 0; l < pc.channels; ++l) {
    const vec2 av = a[a_base + l * pc.n];
    const vec2 zv = z[z_base + l * pc.n];
    // conj(a) * z
    acc.x += av.x * zv.x + av.y * zv.y;
    acc.y += av.x * zv.y - av.y * zv.x;
  }
  g[p * pc.n + k] = acc / (b[params.model * pc.n + k] + params.lambda);
}
