#pragma once
// The heuristic initializer's naive guess for a stationary-horizon task (Sec. III-B): the base
// linearly interpolated to the goal, a periodic gait from the task's duty factor, cycle factor and
// offsets, first footholds where the feet are (or land), second footholds at the nominal stance
// under the interpolated base, vertical forces sharing the weight among the feet in contact.
//
// The guess is a plain variable vector for the problem's layout. Reuse of a previous plan (the
// MPC's shifted guess) reads a planner::Solution at t + shift: Solution::sample and
// Solution::schedule give everything needed to fill a new layout.

#include <stride/planner/problem.hpp>

#include <vector>

namespace stride::init {

struct NaiveGuessOptions {
  // kLinear: the paper's straight line at the mean velocity (velocity jumps at the ends).
  // kCubic: one cubic Hermite per coordinate from the start state to the goal (at rest when the
  // goal says stop), so the guess's accelerations are finite and the forces can match them.
  enum class BaseProfile { kLinear, kCubic } base_profile = BaseProfile::kLinear;
};

std::vector<double> naiveGuess(const planner::TrajectoryProblem& problem, const NaiveGuessOptions& options = {});

}  // namespace stride::init
