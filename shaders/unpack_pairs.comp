#version 450
// Two real images' spectra from the spectrum of one complex image (FftKernels::RecordUnpackPairs):
// the 32 feature channels of a translation patch are transformed as 16 complex images
// z = a + i b (channel 2c in the real part, 2c + 1 in the imaginary part; fhog_features.comp and
// crop_cells.comp write them so), which halves the forward FFTs. With Z the 2-D DFT of z and
// Z*(-k) the conjugate of Z at the mirrored frequency (-ky mod rows, -kx mod cols),
//   A(k) = (Z(k) + Z*(-k)) / 2,    B(k) = (Z(k) - Z*(-k)) / (2i),
// the spectra of a and b, written as images 2p and 2p + 1 of `spectra`, the layout of 32
// separately transformed channels. One invocation per frequency (x) and pair (y, z).

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Packed { vec2 packed_spectra[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Spectra { vec2 spectra[]; };

layout(push_constant) uniform PushConstants {
  uint rows;
  uint cols;
  uint pairs;          // complex images in `packed_spectra`
  uint pairs_per_row;  // pairs along y of the dispatch (pair = z * pairs_per_row + y)
} pc;

void main() {
  const uint plane = pc.rows * pc.cols;
  const uint k = gl_GlobalInvocationID.x;
  const uint pair = gl_GlobalInvocationID.z * pc.pairs_per_row + gl_GlobalInvocationID.y;
  if (k >= plane || gl_GlobalInvocationID.y >= pc.pairs_per_row || pair >= pc.pairs) return;
  const uint ky = k / pc.cols;
  const uint kx = k - ky * pc.cols;
  const uint my = ky == 0u ? 0u : pc.rows - ky;
  const uint mx = kx == 0u ? 0u : pc.cols - kx;
  const vec2 z = packed_spectra[pair * plane + k];
  const vec2 m = packed_spectra[pair * plane + my * pc.cols + mx];
  // Z(k) + conj(M) and Z(k) - conj(M); dividing the second by 2i swaps its parts.
  precise vec2 a = 0.5 * vec2(z.x + m.x, z.y - m.y);
  precise vec2 d = vec2(z.x - m.x, z.y + m.y);
  spectra[(2u * pair) * plane + k] = a;
  spectra[(2u * pair + 1u) * plane + k] = 0.5 * vec2(d.y, -d.x);
}
