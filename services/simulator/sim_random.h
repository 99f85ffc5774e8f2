#ifndef RACKSCAN_SERVICES_SIMULATOR_SIM_RANDOM_H_
#define RACKSCAN_SERVICES_SIMULATOR_SIM_RANDOM_H_

// A small, fast, platform-independent random source for sensor noise (SplitMix64 with Box-Muller), so the
// same seed gives the same frames on every standard library.

#include <cmath>
#include <cstdint>

namespace rackscan::sim {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}

  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double NextUniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  // Approximately standard normal, fast: the Irwin-Hall sum of four 16-bit uniforms, scaled to unit
  // variance (bounded to +-3.46; fine for sensor noise, one draw per call).
  double NextApproxGaussian() {
    const uint64_t bits = Next();
    const double sum = static_cast<double>((bits & 0xFFFF) + ((bits >> 16) & 0xFFFF) + ((bits >> 32) & 0xFFFF) +
                                           ((bits >> 48) & 0xFFFF)) *
                       (1.0 / 65536.0);
    return (sum - 2.0) * 1.7320508075688772;  // sqrt(12 / 4)
  }
  // Standard normal (Box-Muller).
  double NextGaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - NextUniform();  // (0, 1]
    const double u2 = NextUniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    spare_ = radius * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return radius * std::cos(2.0 * M_PI * u2);
  }

 private:
  uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// Mixes several integers into one seed (for per-frame, per-vehicle, per-sensor streams).
inline uint64_t MixSeed(uint64_t a, uint64_t b, uint64_t c = 0) {
  SplitMix64 mixer(a ^ (b * 0xD1B54A32D192ED03ULL) ^ (c * 0x8CB92BA72F3D8DD7ULL));
  return mixer.Next();
}

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_SIM_RANDOM_H_
