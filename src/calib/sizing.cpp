// The loop's budget from its own seed scatter (sizing.hpp).
#include "dem/calib/sizing.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace dem::calib {

namespace {
std::string fmt(double x, int prec = 3) {
  std::ostringstream o;
  o.precision(prec);
  o << x;
  return o.str();
}
}  // namespace

double sample_sd(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

double resolve_floor(double sd, int K) { return kResolveZ * sd / std::sqrt(static_cast<double>(std::max(K, 1))); }

int samples_for(double sd, double resolve) {
  if (!(sd > 0)) return 1;
  const double k = std::ceil(std::pow(kResolveZ * sd / resolve, 2) - 1e-9);
  return static_cast<int>(std::clamp(k, 1.0, 1e6));
}

Sizing pool_scatter(std::vector<TestScatter> tests, int seeds_measured) {
  Sizing s;
  s.seeds_measured = seeds_measured;
  double vq = 0, vv = 0;
  int nq = 0, nv = 0;
  for (const auto& t : tests) {
    if (t.shear) {
      vq += t.sd_q_pct * t.sd_q_pct;
      ++nq;
    }
    vv += t.sd_v_pct * t.sd_v_pct;
    ++nv;
  }
  s.sd_q_pct = nq ? std::sqrt(vq / nq) : 0.0;
  s.sd_v_pct = nv ? std::sqrt(vv / nv) : 0.0;
  s.tests = std::move(tests);
  return s;
}

Sizing choose_samples(std::vector<TestScatter> tests, int seeds_measured, double resolve_q_pct, double resolve_v_pct,
                      int k_configured, int k_max, long sims_per_sample, long sims_fixed, long max_simulations) {
  Sizing s = pool_scatter(std::move(tests), seeds_measured);
  s.done = true;
  s.resolve_q_pct = resolve_q_pct;
  s.resolve_v_pct = resolve_v_pct;
  const int kq = samples_for(s.sd_q_pct, resolve_q_pct), kv = samples_for(s.sd_v_pct, resolve_v_pct);
  s.samples_needed = std::max({kq, kv, k_configured});
  auto sims = [&](int K) { return sims_fixed + static_cast<long>(K) * sims_per_sample; };
  s.simulations_needed = sims(s.samples_needed);
  int cap = k_max;
  std::string capped_by = "diagnosis.max_samples = " + std::to_string(k_max);
  if (max_simulations > 0 && sims_per_sample > 0) {
    const long by_budget = (max_simulations - sims_fixed) / sims_per_sample;
    if (by_budget < cap) {
      cap = static_cast<int>(std::max(by_budget, 0L));
      capped_by = "run.max_simulations = " + std::to_string(max_simulations);
    }
  }
  s.resolvable = s.samples_needed <= cap;
  s.samples = s.resolvable ? s.samples_needed : std::max(cap, 1);
  s.simulations = sims(s.samples);
  s.floor_q_pct = resolve_floor(s.sd_q_pct, s.samples);
  s.floor_v_pct = resolve_floor(s.sd_v_pct, s.samples);
  const std::string measured = "one sample scatters by " + fmt(s.sd_q_pct) + " % in peak q/sigma3 and " +
                               fmt(s.sd_v_pct) + " % in eps_v (pooled over " + std::to_string(s.tests.size()) +
                               " tests, " + std::to_string(seeds_measured) + " samples each)";
  const std::string need = std::to_string(s.samples_needed) + " samples per test (about " +
                           std::to_string(s.simulations_needed) + " simulations) resolve " + fmt(resolve_q_pct) +
                           " % in peak q/sigma3 and " + fmt(resolve_v_pct) + " % in eps_v (" + fmt(kResolveZ) +
                           " sd of a mean: " + std::to_string(kq) + " for q, " + std::to_string(kv) + " for eps_v)";
  if (s.resolvable) {
    s.why = measured + "; " + need + "; floor at " + std::to_string(s.samples) + ": " + fmt(s.floor_q_pct) + " % and " +
            fmt(s.floor_v_pct) + " %";
  } else {
    s.why = measured + "; " + need + ", beyond " + capped_by + " (at most " + std::to_string(cap) +
            " samples per test): not resolvable at this budget";
  }
  return s;
}

}  // namespace dem::calib
