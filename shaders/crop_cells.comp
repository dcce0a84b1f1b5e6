#version 450
// Shared block-search features (kernels/window_groups.h): each member window of a group takes its
// rows x cols cells from the fHOG map of the group's union patch, times the model's window, as
// packed complex images ready for the FFT (channels 2c and 2c + 1 as the real and imaginary parts
// of image c, as fhog_features.comp's packed output): the device side of the CPU backend's
// CropCells followed by the window multiply of its transform.
//   v_c(y, x) = union_m[c][first_y + y][first_x + x] * window[y][x]
//   out[first + m][c][y][x] = (v_2c(y, x), v_2c+1(y, x)),  c = 0..15
// where union_m is the real, unwindowed 32-channel map (channel-major) of member m's union,
// starting at float union_offset of the union buffer, union_cols cells wide and union_rows high.
// One invocation per output cell and member: x, y, z = member; the 32 channels in a loop.

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

struct Member {
  uint union_offset;  // first float of the member's union map
  uint union_rows;
  uint union_cols;
  uint first_x;       // the member's top-left cell in its union
  uint first_y;
  uint pad0;
  uint pad1;
  uint pad2;
};

layout(std430, set = 0, binding = 0) readonly buffer Unions { float unions[]; };
layout(std430, set = 0, binding = 1) readonly buffer Members { Member members[]; };
layout(std430, set = 0, binding = 2) readonly buffer Window { float window[]; };  // rows x cols
layout(std430, set = 0, binding = 3) writeonly buffer Features { float features[]; };

layout(push_constant) uniform PushConstants {
  uint rows;     // cells of each member
  uint cols;
  uint count;    // members
  uint first;    // output patch of member 0 (members m go to patch first + m)
} pc;

void main() {
  const uint x = gl_GlobalInvocationID.x;
  const uint y = gl_GlobalInvocationID.y;
  const uint m = gl_GlobalInvocationID.z;
  if (x >= pc.cols || y >= pc.rows || m >= pc.count) return;
  const Member mb = members[m];
  const uint union_plane = mb.union_rows * mb.union_cols;
  const uint from = mb.union_offset + (mb.first_y + y) * mb.union_cols + mb.first_x + x;
  const uint plane = pc.rows * pc.cols;
  const uint at = y * pc.cols + x;
  const float w = window[at];
  for (uint c = 0u; c < 32u; ++c) {
    precise float v = unions[from + c * union_plane] * w;
    const uint i = ((pc.first + m) * 16u + (c >> 1u)) * plane + at;
    features[2u * i + (c & 1u)] = v;
  }
}
