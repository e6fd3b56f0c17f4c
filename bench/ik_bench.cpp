// IK solver benchmarks: TwoBoneIK per solve, FABRIK per iteration and per solve, and the FABRIK
// paper's Table 1 comparison (FABRIK vs CCD vs damped least squares on a 10-joint chain).
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "ikg/ik/ccd.h"
#include "ikg/ik/dls.h"
#include "ikg/ik/fabrik.h"
#include "ikg/ik/two_bone_ik.h"

namespace {

using namespace ikg;
using namespace ikg::ik;

Quat random_rotation(std::mt19937& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

Vec3 random_unit(std::mt19937& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  return Vec3(n(rng), n(rng), n(rng)).normalized();
}

float uniform(std::mt19937& rng, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }

Mat4 random_parent(std::mt19937& rng) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = random_rotation(rng).toRotationMatrix() * uniform(rng, 0.5f, 2.0f);
  m.topRightCorner<3, 1>() = random_unit(rng);
  return m;
}

Vec3 transform_point(const Mat4& m, const Vec3& p) { return m.topLeftCorner<3, 3>() * p + m.topRightCorner<3, 1>(); }

// Random reachable three-joint limbs with a pole, under random rotated and scaled parents.
std::vector<TwoBoneIK> two_bone_jobs(int count) {
  std::mt19937 rng(42);
  std::vector<TwoBoneIK> jobs(count);
  for (TwoBoneIK& job : jobs) {
    job.root_parent_ms = random_parent(rng);
    job.root_local.translation = random_unit(rng) * 0.1f;
    job.root_local.rotation = random_rotation(rng);
    const float l1 = uniform(rng, 0.3f, 0.6f);
    const float l2 = uniform(rng, 0.3f, 0.6f);
    job.mid_in_root.translation = random_unit(rng) * l1;
    job.mid_in_root.rotation = random_rotation(rng);
    job.tip_in_mid.translation = random_unit(rng) * l2;
    job.tip_in_mid.rotation = random_rotation(rng);
    const float d = uniform(rng, std::abs(l1 - l2) + 0.05f, 0.95f * (l1 + l2));
    job.target_ms = transform_point(job.root_parent_ms, job.root_local.translation + random_unit(rng) * d);
    job.bend_source = BendSource::pole_vector;
    job.pole_ms = random_unit(rng);
    job.soften = 0.97f;
  }
  return jobs;
}

// One solve per job, cycling through 1024 jobs. On the shared test machine the same binary has
// two speeds, about 1.3x apart, that follow the virtual CPU it runs on at the time, not the stack
// or the data: while one is slow, a loop of stores on it runs ~1.5x slower and loops of loads or
// arithmetic do not (a host effect). Pin runs with `taskset -c 0` / `-c 1` to see both.
void BM_IK_TwoBone(benchmark::State& state) {
  const std::vector<TwoBoneIK> jobs = two_bone_jobs(1024);
  TwoBoneIKOutput out;
  size_t i = 0;
  for (auto _ : state) {
    jobs[i].run(out);
    benchmark::DoNotOptimize(out);
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["ns_per_solve"] = benchmark::Counter(static_cast<double>(state.iterations()) * 1e-9,
                                                      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_IK_TwoBone);

// A chain of `joints` joints with bone lengths in [0.5, 1.5] (mean 1) and random bends; reach ~
// joints - 1.
std::vector<LocalTransform> random_chain(std::mt19937& rng, int joints) {
  std::vector<LocalTransform> locals(joints);
  locals[0].rotation = random_rotation(rng);
  for (int i = 1; i < joints; ++i) {
    locals[i].translation = Vec3(0.0f, uniform(rng, 0.5f, 1.5f), 0.0f);
    locals[i].rotation = Quat(Eigen::AngleAxisf(uniform(rng, 0.0f, 0.6f), random_unit(rng)));
  }
  return locals;
}

float reach_of(const std::vector<LocalTransform>& locals) {
  float r = 0.0f;
  for (size_t i = 1; i < locals.size(); ++i) r += locals[i].translation.norm();
  return r;
}

// The tip of the chain in another random pose: a reachable target.
Vec3 reachable_target(std::mt19937& rng, std::vector<LocalTransform> locals) {
  Quat frame = Quat::Identity();
  Vec3 p = Vec3::Zero();
  for (size_t i = 0; i < locals.size(); ++i) {
    p += frame * locals[i].translation;
    frame = frame * Quat(Eigen::AngleAxisf(uniform(rng, 0.0f, 3.0f), random_unit(rng)));
  }
  return p;
}

struct ChainCase {
  std::vector<LocalTransform> locals;
  Vec3 target;
};

std::vector<ChainCase> chain_cases(int count, int joints, bool reachable, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<ChainCase> cases(count);
  for (ChainCase& c : cases) {
    c.locals = random_chain(rng, joints);
    const float reach = reach_of(c.locals);
    c.target = reachable ? reachable_target(rng, c.locals) : Vec3(random_unit(rng) * reach * uniform(rng, 1.1f, 2.0f));
  }
  return cases;
}

// FABRIK on 10 joints, up to state.range(0) iterations (the tolerance is never met; a run ends
// early only when a target is met exactly or lies out of reach). ns_per_iteration_with_setup
// divides the whole run (validation, FK, rotations) by the iterations; the cost of one iteration
// alone is the difference between the /40 and /10 runs over the difference in iterations_per_run.
void BM_IK_Fabrik10_PerIteration(benchmark::State& state) {
  const int iterations = static_cast<int>(state.range(0));
  const std::vector<ChainCase> cases = chain_cases(256, 10, true, 7);
  ChainWorkspace ws;
  ws.prepare(10);
  std::vector<Quat> corr(10);
  ChainResult result;
  size_t i = 0;
  long long total = 0;
  for (auto _ : state) {
    Fabrik job;
    job.chain.locals = cases[i].locals;
    job.goal.target_ms = cases[i].target;
    job.settings.tolerance_ms = 1e-30f;
    job.settings.max_iterations = iterations;
    job.workspace = &ws;
    job.corrections = corr;
    job.run(result);
    benchmark::DoNotOptimize(corr.data());
    total += result.iterations;
    i = (i + 1) & 255;
  }
  state.counters["iterations_per_run"] = static_cast<double>(total) / static_cast<double>(state.iterations());
  state.counters["ns_per_iteration_with_setup"] = benchmark::Counter(static_cast<double>(total) * 1e-9,
                                                          benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_IK_Fabrik10_PerIteration)->Arg(10)->Arg(40);

// FABRIK on 10 joints to tolerance 1e-4 x reach, random reachable targets.
void BM_IK_Fabrik10_Solve(benchmark::State& state) {
  const std::vector<ChainCase> cases = chain_cases(256, 10, true, 9);
  ChainWorkspace ws;
  ws.prepare(10);
  std::vector<Quat> corr(10);
  ChainResult result;
  size_t i = 0;
  long long total = 0, reached = 0;
  for (auto _ : state) {
    Fabrik job;
    job.chain.locals = cases[i].locals;
    job.goal.target_ms = cases[i].target;
    job.settings.tolerance_ms = 1e-4f * reach_of(cases[i].locals);
    job.settings.max_iterations = 100;
    job.workspace = &ws;
    job.corrections = corr;
    job.run(result);
    benchmark::DoNotOptimize(corr.data());
    total += result.iterations;
    reached += result.reached;
    i = (i + 1) & 255;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["mean_iterations"] = static_cast<double>(total) / n;
  state.counters["reached_fraction"] = static_cast<double>(reached) / n;
  state.counters["ns_per_solve"] = benchmark::Counter(n * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_IK_Fabrik10_Solve);

// The paper's Table 1 setting: a 10-joint unconstrained chain, one tolerance for every solver
// (1e-3 x reach, about 0.01 for a reach of 9), the same iteration cap (1000) and the same early
// stop for unreachable targets (an iteration improving by less than 1e-6 x reach).
enum class Method { fabrik, ccd, dls };

template <Method method>
void BM_IK_Table1(benchmark::State& state) {
  const bool reachable = state.range(0) != 0;
  const std::vector<ChainCase> cases = chain_cases(256, 10, reachable, reachable ? 11 : 13);
  ChainWorkspace ws;
  ws.prepare(10);
  std::vector<Quat> corr(10);
  ChainResult result;
  size_t i = 0;
  long long total = 0, reached = 0;
  for (auto _ : state) {
    const float reach = reach_of(cases[i].locals);
    IterationSettings settings;
    settings.tolerance_ms = 1e-3f * reach;
    settings.max_iterations = 1000;
    settings.min_improvement_ms = 1e-6f * reach;
    ChainInput chain;
    chain.locals = cases[i].locals;
    ChainGoal goal;
    goal.target_ms = cases[i].target;
    if constexpr (method == Method::fabrik) {
      Fabrik job{chain, {}, {}, goal, settings, &ws, corr};
      job.run(result);
    } else if constexpr (method == Method::ccd) {
      Ccd job{chain, goal, settings, &ws, corr};
      job.run(result);
    } else {
      Dls job{chain, goal, settings, 0.1f, 0.2f, &ws, corr};
      job.run(result);
    }
    benchmark::DoNotOptimize(corr.data());
    total += result.iterations;
    reached += result.reached;
    i = (i + 1) & 255;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["mean_iterations"] = static_cast<double>(total) / n;
  state.counters["reached_fraction"] = static_cast<double>(reached) / n;
  state.counters["us_per_solve"] = benchmark::Counter(n * 1e-6, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  // Aristidou & Lasenby 2011, Table 1, reachable targets: FABRIK 15.5 iterations, CCD 26.3.
  if (reachable && method == Method::fabrik) state.counters["paper_iterations"] = 15.5;
  if (reachable && method == Method::ccd) state.counters["paper_iterations"] = 26.3;
}
BENCHMARK_TEMPLATE(BM_IK_Table1, Method::fabrik)->ArgName("reachable")->Arg(1)->Arg(0);
BENCHMARK_TEMPLATE(BM_IK_Table1, Method::ccd)->ArgName("reachable")->Arg(1)->Arg(0);
BENCHMARK_TEMPLATE(BM_IK_Table1, Method::dls)->ArgName("reachable")->Arg(1)->Arg(0);

}  // namespace
