// Seeded random streams. No global RNG: every stream is derived from (run seed, name, index).
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace mira::core {

// SplitMix64 step: a good 64-bit mixer, used to expand seeds.
uint64_t SplitMix64(uint64_t& state);

// Stable 64-bit hash of a stream name (FNV-1a), independent of platform and build.
uint64_t HashName(std::string_view name);

// The seed of stream `name` number `index` of a run seeded with `seed`.
uint64_t DeriveSeed(uint64_t seed, std::string_view name, uint64_t index = 0);

// xoshiro256** generator: small state (saved in checkpoints), fast, statistically strong.
class Rng {
 public:
  using State = std::array<uint64_t, 4>;

  explicit Rng(uint64_t seed = 0) { Seed(seed); }
  void Seed(uint64_t seed);

  uint64_t NextU64();
  // Uniform integer in [lo, hi), unbiased (Lemire's multiply-and-reject). Requires lo < hi.
  int64_t UniformInt(int64_t lo, int64_t hi);
  // Uniform double in [0, 1) with 53 random bits.
  double UniformDouble();
  // Uniform float in [0, 1) with 24 random bits.
  float UniformFloat();

  const State& GetState() const { return s_; }
  void SetState(const State& s) { s_ = s; }
  bool operator==(const Rng& other) const { return s_ == other.s_; }

 private:
  State s_{};
};

}  // namespace mira::core
