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

std::vector<double> naiveGuess(const planner::TrajectoryProblem& problem);

}  // namespace stride::init
