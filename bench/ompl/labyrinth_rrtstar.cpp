// OMPL's RRT* on the labyrinth anchor scene (../../../shared/bench/labyrinth_scene.json), for a
// side-by-side with amc's planner (runtime/benches/planning.rs). A sphere of radius r among axis-aligned
// boxes; bounds constrain the sphere centre; a state is valid when its centre is at least r from every
// box. Settings: OMPL defaults except range 0.5 m and a 2 mm collision-check step; goal tolerance 1 cm.
//
// Input (stdin, written by run.sh from the JSON): "radius range step tol", "lx ly lz hx hy hz",
// "sx sy sz", "gx gy gz", "n", then n lines "cx cy cz hx hy hz".
// Output: first-solution time and length, and the path length after each budget, over 20 seeds
// (median / min / max).

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

struct Scene {
  double radius, range, step, tol;
  std::array<double, 3> lo, hi, start, goal;
  std::vector<std::array<double, 6>> boxes;
};

static bool valid(const Scene &s, const ob::State *state) {
  const auto *v = state->as<ob::RealVectorStateSpace::StateType>()->values;
  for (const auto &b : s.boxes) {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      double e = std::max(0.0, std::abs(v[k] - b[k]) - b[3 + k]);
      d2 += e * e;
    }
    if (d2 < s.radius * s.radius) return false;
  }
  return true;
}

struct Result {
  bool solved;
  double seconds, length;
};

static Result run(const Scene &s, unsigned seed, double budget, bool first_only) {
  ompl::RNG::setSeed(seed);
  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  ob::RealVectorBounds bounds(3);
  for (int k = 0; k < 3; ++k) {
    bounds.setLow(k, s.lo[k]);
    bounds.setHigh(k, s.hi[k]);
  }
  space->setBounds(bounds);
  og::SimpleSetup ss(space);
  ss.setStateValidityChecker([&s](const ob::State *st) { return valid(s, st); });
  ss.getSpaceInformation()->setStateValidityCheckingResolution(s.step / space->getMaximumExtent());
  ob::ScopedState<> start(space), goal(space);
  for (int k = 0; k < 3; ++k) {
    start[k] = s.start[k];
    goal[k] = s.goal[k];
  }
  ss.setStartAndGoalStates(start, goal, s.tol);
  auto planner = std::make_shared<og::RRTstar>(ss.getSpaceInformation());
  planner->setRange(s.range);
  ss.setPlanner(planner);
  ss.setup();
  auto pdef = ss.getProblemDefinition();
  auto t0 = std::chrono::steady_clock::now();
  ob::PlannerTerminationCondition ptc =
      first_only ? ob::plannerOrTerminationCondition(ob::timedPlannerTerminationCondition(budget),
                                                     ob::exactSolnPlannerTerminationCondition(pdef))
                 : ob::timedPlannerTerminationCondition(budget);
  ob::PlannerStatus status = ss.solve(ptc);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bool solved = status == ob::PlannerStatus::EXACT_SOLUTION;
  double length = solved ? ss.getSolutionPath().length() : NAN;
  return {solved, seconds, length};
}

static void report(const char *what, std::vector<double> v, double scale, const char *unit) {
  if (v.empty()) {
    std::printf("%s: no solutions\n", what);
    return;
  }
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  double median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  std::printf("%s: median %.3f %s, min %.3f %s, max %.3f %s (%zu seeds)\n", what, median * scale, unit,
              v.front() * scale, unit, v.back() * scale, unit, n);
}

int main() {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  Scene s;
  size_t n = 0;
  std::cin >> s.radius >> s.range >> s.step >> s.tol;
  for (auto *a : {&s.lo, &s.hi, &s.start, &s.goal})
    for (double &x : *a) std::cin >> x;
  std::cin >> n;
  s.boxes.resize(n);
  for (auto &b : s.boxes)
    for (double &x : b) std::cin >> x;
  if (!std::cin) {
    std::fprintf(stderr, "bad scene input\n");
    return 2;
  }
  std::vector<double> first_ms, first_len;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    Result r = run(s, seed, 10.0, true);
    if (r.solved) {
      first_ms.push_back(r.seconds);
      first_len.push_back(r.length);
    }
  }
  report("OMPL RRT* first solution", first_ms, 1e3, "ms");
  report("OMPL RRT* first path length", first_len, 1.0, "m");
  for (double budget : {0.1, 1.0}) {
    std::vector<double> len;
    for (unsigned seed = 1; seed <= 20; ++seed) {
      Result r = run(s, seed, budget, false);
      if (r.solved) len.push_back(r.length);
    }
    char what[64];
    std::snprintf(what, sizeof what, "OMPL RRT* path length after %.1f s", budget);
    report(what, len, 1.0, "m");
  }
  return 0;
}
