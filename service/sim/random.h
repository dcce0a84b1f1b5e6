// Portable seeded randomness of the simulator: the same seed gives the same numbers with every
// standard library (std:: distributions may differ between them; these helpers do not).
#ifndef WINGMAN_SERVICE_SIM_RANDOM_H_
#define WINGMAN_SERVICE_SIM_RANDOM_H_

#include <cmath>
#include <cstdint>
#include <random>

namespace wingman::sim {

// SplitMix64's finalizer: a bijective 64-bit mix.
inline std::uint64_t MixBits(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// The seed of one independent random stream ("stream" names its purpose).
inline std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  return MixBits(MixBits(seed) ^ MixBits(stream + 0x51a7));
}

// Uniform numbers from std::mt19937_64 with portable conversions.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(engine_() >> 11) * 0x1.0p-53;
  }
  // Uniform integer in [lo, hi].
  int Int(int lo, int hi) { return lo + static_cast<int>(engine_() % (hi - lo + 1)); }
  // -1 or +1.
  double Sign() { return (engine_() >> 63) ? 1.0 : -1.0; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace wingman::sim

#endif  // WINGMAN_SERVICE_SIM_RANDOM_H_
