#pragma once
// A synthetic multimodal "expert" for testing the CVAE pipeline without the planner: every task
// has a random mode m in {-1, +1} (its "behaviour") and yields a few records with
// x ~ U[-1, 1]^kXDim and tau = f(x) + m * kModeOffset * v. A regressor that ignores z predicts
// about f(x), halfway between the modes; only a model whose latent carries m gets tau right.

#include <array>
#include <cmath>
#include <cstdint>
#include <random>

namespace stride::lmtr_tools::synthetic {

inline constexpr int kXDim = 6;
inline constexpr int kTauDim = 24;
inline constexpr int kRecordsPerTask = 4;
inline constexpr double kModeOffset = 1.0;

// Mode direction v (unit norm) and the smooth part f(x).
inline double modeDirectionRaw(int j) { return (j % 2 == 0 ? 1.0 : -1.0) * (1.0 + 0.5 * ((j / 2) % 3)); }
inline double modeDirection(int j) {
  double n2 = 0.0;
  for (int i = 0; i < kTauDim; ++i) n2 += modeDirectionRaw(i) * modeDirectionRaw(i);
  return modeDirectionRaw(j) / std::sqrt(n2);
}

inline double smoothPart(const double* x, int j) {
  double a = 0.3 * j;
  for (int i = 0; i < kXDim; ++i) a += std::sin(0.7 * (i + 1) + 0.31 * j * (i + 2)) * x[i];
  return 0.5 * std::sin(a) + 0.1 * x[j % kXDim];
}

inline void tauFor(const double* x, int mode, double* tau) {
  for (int j = 0; j < kTauDim; ++j) tau[j] = smoothPart(x, j) + mode * kModeOffset * modeDirection(j);
}

// Uniform in [0, 1) from 53 random bits: the same on every standard library.
inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Record {
  std::array<double, kXDim> x;
  std::array<double, kTauDim> tau;
  int mode = 1;
};

inline std::array<Record, kRecordsPerTask> makeTask(std::uint64_t seed, std::int64_t task_index) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(task_index));
  std::array<Record, kRecordsPerTask> out;
  const int mode = uniform01(rng) < 0.5 ? -1 : 1;
  for (Record& r : out) {
    for (double& v : r.x) v = 2.0 * uniform01(rng) - 1.0;
    r.mode = mode;
    tauFor(r.x.data(), mode, r.tau.data());
  }
  return out;
}

}  // namespace stride::lmtr_tools::synthetic
