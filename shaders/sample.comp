#version 450
// Bilinear patch sampling with replicated border, batched over patches (the device side of
// kernels/cpu/patch_cpu.h SampleBilinear). Every patch of the batch has the same output size and
// its own region (a gray float image inside the regions buffer) and window:
//   X = center_x + (u + 0.5 - 0.5 * W) * step_x,  t_x = X / k - 0.5
// (continuous coordinates on the frame's grid of k x k blocks; integer = block center),
// operation for operation as the CPU. The interpolation is SampleBilinear's: i = floor(t),
// a = t - i, region indices i - origin_x / k (the region is aligned to the grid: an exact
// integer, so the region's extent changes no rounding) and the next, clamped to the region,
// then top = r0[c0] + ax (r0[c1] - r0[c0]), the same for the bottom row, and top + ay (bottom -
// top). `precise` keeps every multiply and add separately rounded (no fused
// multiply-add), like the CPU's float code.
// One invocation per output pixel: x = u, y = v, z = patch.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

struct PatchParams {
  uint region_offset;  // first float of the region in the regions buffer
  uint region_width;   // pixels per row (row stride)
  uint region_height;
  uint pad0;
  float center_x, center_y;  // window center, frame pixels
  float step_x, step_y;      // frame pixels per output pixel
  float origin_x, origin_y;  // frame pixel of the region's top-left corner
  float decimation;          // k
  float pad1;
};

layout(std430, set = 0, binding = 0) readonly buffer Regions { float regions[]; };
layout(std430, set = 0, binding = 1) readonly buffer Params { PatchParams params[]; };  // P
layout(std430, set = 0, binding = 2) writeonly buffer Patches { float patches[]; };     // P x H x W

layout(push_constant) uniform PushConstants {
  uint out_width;
  uint out_height;
  uint patches;
} pc;

void main() {
  const uint u = gl_GlobalInvocationID.x;
  const uint v = gl_GlobalInvocationID.y;
  const uint p = gl_GlobalInvocationID.z;
  if (u >= pc.out_width || v >= pc.out_height || p >= pc.patches) return;
  const uint dst = (p * pc.out_height + v) * pc.out_width + u;
  const PatchParams q = params[p];
  // A region that is empty or does not lie inside the buffer gives zeros.
  if (q.region_width == 0 || q.region_height == 0 ||
      q.region_offset > uint(regions.length()) ||
      q.region_height > (uint(regions.length()) - q.region_offset) / q.region_width) {
    patches[dst] = 0.0;
    return;
  }
  const int max_c = int(q.region_width) - 1;
  const int max_r = int(q.region_height) - 1;

  precise float X = q.center_x + ((float(u) + 0.5) - 0.5 * float(pc.out_width)) * q.step_x;
  const int k = int(q.decimation);
  precise float tx = X / q.decimation - 0.5;
  precise float fx = floor(tx);
  precise float ax = tx - fx;
  const int ix = int(fx) - int(q.origin_x) / k;
  const uint c0 = uint(clamp(ix, 0, max_c));
  const uint c1 = uint(clamp(ix + 1, 0, max_c));

  precise float Y = q.center_y + ((float(v) + 0.5) - 0.5 * float(pc.out_height)) * q.step_y;
  precise float ty = Y / q.decimation - 0.5;
  precise float fy = floor(ty);
  precise float ay = ty - fy;
  const int iy = int(fy) - int(q.origin_y) / k;
  const uint r0 = q.region_offset + uint(clamp(iy, 0, max_r)) * q.region_width;
  const uint r1 = q.region_offset + uint(clamp(iy + 1, 0, max_r)) * q.region_width;

  precise float top = regions[r0 + c0] + ax * (regions[r0 + c1] - regions[r0 + c0]);
  precise float bot = regions[r1 + c0] + ax * (regions[r1 + c1] - regions[r1 + c0]);
  precise float value = top + ay * (bot - top);
  patches[dst] = value;
}
