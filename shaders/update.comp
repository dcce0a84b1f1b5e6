#version 450
// Filter update, SPEC eqs. 4 and 6, batched over requests (each on a distinct model):
//   A_{m,l}[k] = (1 - eta) A_{m,l}[k] + eta conj(Y[k]) F_{r,l}[k]
//   B_m[k]     = (1 - eta) B_m[k]     + eta sum_l |F_{r,l}[k]|^2
// m = model of request r. eta = 1 replaces the model: its old contents are not read (they may
// be uninitialized). Complex values are interleaved (re, im) floats, full complex spectra.
// One invocation per (frequency k, request r): x = k, y = r.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

struct RequestParams {
  uint model;  // index of the model (A, B) to update; distinct across one dispatch
  uint label;  // index of the label spectrum Y
  float eta;   // learning rate
  uint sample_index;  // the sample F_s it learns from: 0xFFFFFFFF = its own (s = r)
};

layout(std430, set = 0, binding = 0) readonly buffer Samples { vec2 f[]; };      // R x L x N
layout(std430, set = 0, binding = 1) readonly buffer Labels { vec2 y[]; };       // K x N
layout(std430, set = 0, binding = 2) readonly buffer Requests { RequestParams request_params[]; };
layout(std430, set = 0, binding = 3) buffer Numerators { vec2 a[]; };            // M x L x N
layout(std430, set = 0, binding = 4) buffer Denominators { float b[]; };         // M x N

layout(push_constant) uniform PushConstants {
  uint n;         // frequencies per channel
  uint channels;  // L
  uint requests;  // R
  uint models;    // M; requests naming a model >= M are skipped
  uint labels;    // K; requests naming a label >= K are skipped
} pc;

void main() {
  const uint k = gl_GlobalInvocationID.x;
  const uint r = gl_GlobalInvocationID.y;
  if (k >= pc.n || r >= pc.requests) return;
  const RequestParams params = request_params[r];
  if (params.model >= pc.models || params.label >= pc.labels) return;
  const float eta = params.eta;
  const float keep = 1.0 - eta;
  const bool replace = eta == 1.0;
  const vec2 yv = y[params.label * pc.n + k];
  const uint a_base = params.model * pc.channels * pc.n + k;
  const uint s = params.sample_index == 0xFFFFFFFFu ? r : params.sample_index;
  const uint f_base = s * pc.channels * pc.n + k;
  float energy = 0.0;
  for (uint l = 0; l < pc.channels; ++l) {
    const vec2 fv = f[f_base + l * pc.n];
    // conj(y) * f
    const vec2 sample_num = vec2(yv.x * fv.x + yv.y * fv.y, yv.x * fv.y - yv.y * fv.x);
    const uint ai = a_base + l * pc.n;
    a[ai] = replace ? sample_num : keep * a[ai] + eta * sample_num;
    energy += fv.x * fv.x + fv.y * fv.y;
  }
  const uint bi = params.model * pc.n + k;
  b[bi] = replace ? energy : keep * b[bi] + eta * energy;
}
