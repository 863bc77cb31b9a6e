#pragma once
// A small, fully specified random generator (SplitMix64). std::uniform_*_distribution differ
// between standard libraries; this one gives the same numbers everywhere for the same seed.
#include <cstdint>

namespace protofind {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}

  std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double Uniform() { return double(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n); n > 0.
  std::uint64_t Below(std::uint64_t n) { return Next() % n; }
  // A child generator for stream k (for parallel work that must not depend on scheduling).
  Rng Fork(std::uint64_t k) const { return Rng(state_ ^ (0xd1b54a32d192ed03ull * (k + 1))); }

 private:
  std::uint64_t state_;
};

}  // namespace protofind
