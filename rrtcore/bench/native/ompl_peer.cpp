// The native OMPL peer of `sapling bench --vs ompl-native`: OMPL's C++ planners with a compiled point
// validity checker over the same inflated boxes and balls as rrtcore's ObstacleChecker (closed sets,
// the bounds of the space), so users see OMPL at its real speed rather than through Python callbacks.
//
// Reads one problem from stdin (whitespace-separated numbers and words; written by
// rrtcore/bench/ompl_native.py):
//   d  lo_0 hi_0 ... lo_{d-1} hi_{d-1}  start(d)  goal(d)  goal_tolerance
//   m  (box lo(d) hi(d)) x m          k  (ball centre(d) radius) x k
//   planner range goal_bias time_limit resolution max_nodes trials seed0 record_curve
// planner: RRT RRTConnect RRTstar InformedRRTstar BITstar; resolution: OMPL's state validity checking
// resolution as a fraction of the space's maximum extent; max_nodes 0: none; record_curve 0/1.
// Writes per trial:
//   trial <seed> <exact 0/1> <time to first exact solution or -1> <elapsed> <vertices> <n points> x...
//   curve <n> t c t c ...        (optimising planners with record_curve: each improvement of the best cost)
// Seeding: OMPL draws every RNG's seed from one global generator; ompl::RNG::setSeed(seed + 1) (OMPL
// ignores 0) is called before each trial is built, as the Python peer does.
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <ompl/base/PlannerData.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

struct World {
  int d = 0;
  std::vector<double> lo, hi;        // bounds of the space (d)
  std::vector<double> blo, bhi;      // boxes, m x d each
  std::vector<double> centre, r2;    // balls: k x d, k
  bool free(const double* p) const {
    for (int i = 0; i < d; ++i)
      if (p[i] < lo[i] || p[i] > hi[i]) return false;
    const std::size_t m = blo.size() / d;
    for (std::size_t b = 0; b < m; ++b) {
      bool inside = true;
      for (int i = 0; i < d && inside; ++i) inside = p[i] >= blo[b * d + i] && p[i] <= bhi[b * d + i];
      if (inside) return false;
    }
    for (std::size_t b = 0; b < r2.size(); ++b) {
      double s = 0.0;
      for (int i = 0; i < d; ++i) {
        const double f = p[i] - centre[b * d + i];
        s += f * f;
      }
      if (s <= r2[b]) return false;
    }
    return true;
  }
};

static ob::PlannerPtr make_planner(const std::string& name, const ob::SpaceInformationPtr& si, double range,
                                   double bias) {
  if (name == "RRT") {
    auto p = std::make_shared<og::RRT>(si);
    p->setRange(range);
    p->setGoalBias(bias);
    return p;
  }
  if (name == "RRTConnect") {
    auto p = std::make_shared<og::RRTConnect>(si);
    p->setRange(range);
    return p;
  }
  if (name == "RRTstar") {
    auto p = std::make_shared<og::RRTstar>(si);
    p->setRange(range);
    p->setGoalBias(bias);
    return p;
  }
  if (name == "InformedRRTstar") {
    auto p = std::make_shared<og::InformedRRTstar>(si);
    p->setRange(range);
    p->setGoalBias(bias);
    return p;
  }
  if (name == "BITstar") return std::make_shared<og::BITstar>(si);
  return nullptr;
}

int main() {
  std::ios::sync_with_stdio(false);
  World w;
  std::cin >> w.d;
  const int d = w.d;
  if (!std::cin || d < 1) {
    std::cerr << "ompl_peer: bad input (dimension)\n";
    return 2;
  }
  w.lo.resize(d);
  w.hi.resize(d);
  for (int i = 0; i < d; ++i) std::cin >> w.lo[i] >> w.hi[i];
  std::vector<double> start(d), goal(d);
  for (auto& v : start) std::cin >> v;
  for (auto& v : goal) std::cin >> v;
  double tol;
  std::size_t m, k;
  std::cin >> tol >> m;
  w.blo.resize(m * d);
  w.bhi.resize(m * d);
  for (std::size_t b = 0; b < m; ++b) {
    for (int i = 0; i < d; ++i) std::cin >> w.blo[b * d + i];
    for (int i = 0; i < d; ++i) std::cin >> w.bhi[b * d + i];
  }
  std::cin >> k;
  w.centre.resize(k * d);
  w.r2.resize(k);
  for (std::size_t b = 0; b < k; ++b) {
    for (int i = 0; i < d; ++i) std::cin >> w.centre[b * d + i];
    double r;
    std::cin >> r;
    w.r2[b] = r * r;
  }
  std::string planner;
  double range, bias, time_limit, resolution;
  long max_nodes, trials, seed0;
  int record;
  std::cin >> planner >> range >> bias >> time_limit >> resolution >> max_nodes >> trials >> seed0 >> record;
  if (!std::cin) {
    std::cerr << "ompl_peer: bad input (truncated)\n";
    return 2;
  }
  const bool optimising = planner == "RRTstar" || planner == "InformedRRTstar" || planner == "BITstar";
  std::cout.precision(17);
  for (long t = 0; t < trials; ++t) {
    const long seed = seed0 + t;
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);  // setSeed complains once generation has started
    ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed + 1));
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    auto space = std::make_shared<ob::RealVectorStateSpace>(d);
    ob::RealVectorBounds bounds(d);
    for (int i = 0; i < d; ++i) {
      bounds.setLow(i, w.lo[i]);
      bounds.setHigh(i, w.hi[i]);
    }
    space->setBounds(bounds);
    og::SimpleSetup ss(space);
    ss.setStateValidityChecker([&w](const ob::State* s) {
      return w.free(s->as<ob::RealVectorStateSpace::StateType>()->values);
    });
    ob::ScopedState<ob::RealVectorStateSpace> s0(space), g0(space);
    for (int i = 0; i < d; ++i) {
      s0[i] = start[i];
      g0[i] = goal[i];
    }
    ss.setStartAndGoalStates(s0, g0, tol);
    auto si = ss.getSpaceInformation();
    si->setStateValidityCheckingResolution(resolution);
    auto pl = make_planner(planner, si, range, bias);
    if (!pl) {
      std::cerr << "ompl_peer: unknown planner " << planner << "\n";
      return 2;
    }
    ss.setPlanner(pl);
    ss.setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
    ss.setup();
    std::vector<std::pair<double, double>> curve;
    double best = std::numeric_limits<double>::infinity();
    double first = -1.0;
    auto progress = optimising ? pl->getPlannerProgressProperties() : ob::Planner::PlannerProgressProperties();
    auto cost_of = progress.find("best cost DOUBLE");
    const auto t0 = Clock::now();
    auto since = [&t0]() { return std::chrono::duration<double>(Clock::now() - t0).count(); };
    ob::PlannerStatus status;
    if (optimising || max_nodes > 0) {
      long calls = 0;
      status = ss.solve(ob::PlannerTerminationCondition([&]() {
        const double now = since();
        if (optimising && cost_of != progress.end()) {
          const double c = std::stod(cost_of->second());
          if (c < best) {
            best = c;
            if (first < 0) first = now;
            if (record) curve.emplace_back(now, c);
          }
        }
        if (now >= time_limit) return true;
        if (max_nodes > 0 && (++calls & 63) == 0) {
          ob::PlannerData data(si);
          pl->getPlannerData(data);
          if (static_cast<long>(data.numVertices()) >= max_nodes) return true;
        }
        return false;
      }));
    } else {
      status = ss.solve(ob::timedPlannerTerminationCondition(time_limit));
    }
    const double elapsed = since();
    const bool exact = status == ob::PlannerStatus::EXACT_SOLUTION;
    if (exact && optimising && cost_of != progress.end()) {
      const double c = std::stod(cost_of->second());
      if (c < best) {
        best = c;
        if (first < 0) first = elapsed;
        if (record) curve.emplace_back(elapsed, c);
      }
    }
    const double time_s = !exact ? -1.0 : (optimising ? (first >= 0 ? first : elapsed) : elapsed);
    ob::PlannerData data(si);
    pl->getPlannerData(data);
    std::cout << "trial " << seed << ' ' << exact << ' ' << time_s << ' ' << elapsed << ' ' << data.numVertices();
    if (ss.haveSolutionPath()) {
      const auto& path = ss.getSolutionPath();
      std::cout << ' ' << path.getStateCount();
      for (std::size_t i = 0; i < path.getStateCount(); ++i) {
        const double* v = path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
        for (int j = 0; j < d; ++j) std::cout << ' ' << v[j];
      }
    } else {
      std::cout << " 0";
    }
    std::cout << '\n' << "curve " << curve.size();
    for (const auto& [ct, cc] : curve) std::cout << ' ' << ct << ' ' << cc;
    std::cout << '\n';
    std::cout.flush();
  }
  return 0;
}
