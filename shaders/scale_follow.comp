#version 450
// The scale samples' window centers at the best translation peaks of the same submission: the
// device side of kernels/backend.cc ScaleCenterAtPeak, so that a tracker's frame (translation
// detection, then scale detection at the position found) is one chain of dispatches, for one
// frame or for several cameras' frames at once (Backend::DetectTranslationAndScale and its call
// over several frames). For each scale request, of its translation candidates the one with the
// highest PSR (the first of equals, in request order) gives
//   center = window_center + shift * px_per_cell,  clamped per axis into [center_min, center_max]
// (ShiftToFramePx; `precise`: each multiply and add rounded on its own, as on the host), written
// into center_x, center_y of the request's S sampling parameters; the host wrote their other
// fields. One invocation per scale sample (x) and scale request (y).

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

struct PeakResult {  // peak.comp's
  int peak_x, peak_y;
  float shift_x, shift_y;
  float value, psr, apce, pad;
};

struct PatchParams {  // sample.comp's
  uint region_offset;
  uint region_width;
  uint region_height;
  uint pad0;
  float center_x, center_y;
  float step_x, step_y;
  float origin_x, origin_y;
  float decimation;
  float pad1;
};

struct Request {  // one scale request
  float center_min_x, center_min_y, center_max_x, center_max_y;
  uint first_candidate, candidates;  // its translation requests in `candidate`
  uint first_param;                  // its S sampling parameters in `params`
  uint pad0;
};

struct Candidate {  // one translation request
  float center_x, center_y;            // its window center, frame pixels
  float px_per_cell_x, px_per_cell_y;  // its window size / cells
  uint slot;                           // its result in `peaks`
  uint pad0, pad1, pad2;
};

layout(std430, set = 0, binding = 0) readonly buffer Peaks { PeakResult peaks[]; };
layout(std430, set = 0, binding = 1) readonly buffer Requests { Request request[]; };
layout(std430, set = 0, binding = 2) readonly buffer Candidates { Candidate candidate[]; };
layout(std430, set = 0, binding = 3) buffer Params { PatchParams params[]; };

layout(push_constant) uniform PushConstants {
  uint num_scales;     // S
  uint first_request;  // request[first_request .. first_request + requests - 1] are served
  uint requests;
} pc;

float ClampTo(float v, float lo, float hi) { return v < lo ? lo : (hi < v ? hi : v); }

void main() {
  const uint n = gl_GlobalInvocationID.x;
  if (n >= pc.num_scales || gl_GlobalInvocationID.y >= pc.requests) return;
  const Request r = request[pc.first_request + gl_GlobalInvocationID.y];
  if (r.candidates == 0u) return;
  uint best = r.first_candidate;
  for (uint i = r.first_candidate + 1u; i < r.first_candidate + r.candidates; ++i) {
    if (peaks[candidate[i].slot].psr > peaks[candidate[best].slot].psr) best = i;
  }
  const Candidate c = candidate[best];
  const PeakResult p = peaks[c.slot];
  precise float dx = p.shift_x * c.px_per_cell_x;
  precise float dy = p.shift_y * c.px_per_cell_y;
  precise float x = c.center_x + dx;
  precise float y = c.center_y + dy;
  params[r.first_param + n].center_x = ClampTo(x, r.center_min_x, r.center_max_x);
  params[r.first_param + n].center_y = ClampTo(y, r.center_min_y, r.center_max_y);
}
