// The loop's budget from its own seed scatter (loop.hpp; the rule in sizing.hpp): the scatter of
// one sample per test, the simulations a loop at K samples needs, and the samples it takes.
#include <algorithm>
#include <cmath>

#include "loop.hpp"

namespace dem::calib::loop {

namespace {

/// Peak q/sigma3 up to the end of the test's grid.
double peak_q(const SimResult& r, double x_end) {
  double m = -1e300;
  for (std::size_t i = 0; i < r.x.size(); ++i)
    if (r.x[i] <= x_end) m = std::max(m, r.y1[i]);
  return m;
}

/// eps_v at x_end (linear between the rows around it; the last row past the curve's end).
double epsv_at(const SimResult& r, double x_end) {
  for (std::size_t i = 1; i < r.x.size(); ++i)
    if (r.x[i] >= x_end) {
      const double f = (x_end - r.x[i - 1]) / (r.x[i] - r.x[i - 1]);
      return r.y2[i - 1] + f * (r.y2[i] - r.y2[i - 1]);
    }
  return r.y2.empty() ? 0.0 : r.y2.back();
}

}  // namespace

std::vector<TestScatter> Loop::scatter_of(const std::vector<const Eval*>& evs) const {
  std::vector<TestScatter> out;
  if (evs.empty()) return out;
  for (std::size_t t = 0; t < evs[0]->tests.size(); ++t) {
    const TestInfo& ti = tests_[static_cast<std::size_t>(evs[0]->tests[t])];
    TestScatter s;
    s.test_id = ti.lab->id;
    s.shear = ti.target.shear;
    std::vector<double> q, v;
    for (const Eval* e : evs)
      for (std::size_t k = 0; k < e->n_seeds; ++k) {
        const SimResult& r = e->sim(t, k);
        if (!r.ok || r.x.empty()) continue;
        const double x_end = ti.target.grid.back();
        if (s.shear) q.push_back(peak_q(r, x_end));
        v.push_back(s.shear ? epsv_at(r, x_end) : r.y2.back());
      }
    if (s.shear && q.size() >= 2) {
      double m = 0;
      for (double x : q) m += x;
      m /= static_cast<double>(q.size());
      s.sd_q_pct = m > 0 ? 100.0 * sample_sd(q) / m : 0.0;
    }
    s.sd_v_pct = sample_sd(v);
    out.push_back(s);
  }
  return out;
}

void Loop::estimate_simulations(const std::vector<int>& cal, const std::vector<int>& val, long& per_sample,
                                long& fixed) const {
  const CalibConfig& c = cc_;
  const long n_cal = static_cast<long>(cal.size()), n_val = static_cast<long>(val.size());
  long stage_tests = 0;
  for (const auto& s : stages_) stage_tests += static_cast<long>(s.tests.size());
  long n_conf = 0, n_cont = 0;
  for (const Effect* e : candidates_) {
    if (e->params[0].discrete) ++n_conf;
    else ++n_cont;
  }
  n_conf += std::min<long>(n_cont, c.confirm_top);
  per_sample = stage_tests * (c.maxeval + (c.remap ? c.remap_maxeval : 0))           // the staged calibration
               + n_cal * (1 + static_cast<long>(base_params_.size() + candidates_.size()))  // the screening
               + n_cal * (n_conf * (3 + c.confirm_maxeval) + c.confirm_maxeval)        // confirmation, null refit
               + n_val * (n_conf + 1)                                                // held-out of each
               + n_cal * c.recalibrate_maxeval                                       // the winner's recalibration
               + 3 * (n_cal + n_val);                                                // the final errors
  std::set<TableKey> tk;
  for (const auto& t : tests_) tk.insert(t.table_key());
  const long n_noise = static_cast<long>(c.noise_seeds.size());
  fixed = static_cast<long>(tk.size() * c.mu_prep.size() * c.mapping_seeds.size()) * (c.remap ? 2 : 1) +
          n_noise * n_cal * (c.gate == "paired" ? 1 + n_conf : 1);
}

void Loop::check_budget(const std::vector<int>& cal, const std::vector<int>& val) const {
  const CalibConfig& c = cc_;
  if (c.max_simulations <= 0) return;
  long per_sample = 0, fixed = 0;
  estimate_simulations(cal, val, per_sample, fixed);
  const long least = fixed + static_cast<long>(c.sizing_seeds) * static_cast<long>(cal.size()) +
                     static_cast<long>(c.seeds.size()) * per_sample;
  if (least > c.max_simulations)
    throw InputError("diagnosis.sizing = \"auto\": run.max_simulations = " + std::to_string(c.max_simulations) +
                     " cannot pay for the sizing (" + std::to_string(c.sizing_seeds) + " samples of " +
                     std::to_string(cal.size()) + " calibration test(s)) and a loop at " + std::to_string(c.seeds.size()) +
                     " sample(s) per test: about " + std::to_string(least) + " simulations (" + std::to_string(per_sample) +
                     " per sample of each test, " + std::to_string(fixed) +
                     " for the density tables and the noise seeds); no resolve is reachable within it");
}

Sizing Loop::size(SimRunner& run, const Model& m0, const std::vector<int>& cal, const std::vector<int>& val) {
  CalibConfig& c = cc_;
  std::vector<long> seeds;
  for (int k = 1; k <= c.sizing_seeds; ++k) seeds.push_back(k);
  log("sizing: " + std::to_string(seeds.size()) + " samples of each of the " + std::to_string(cal.size()) +
      " calibration tests at the start point");
  const std::vector<Eval> ev = evaluate(run, tests_, {m0}, cal, seeds, "sizing");
  long per_sample = 0, fixed = 0;
  estimate_simulations(cal, val, per_sample, fixed);
  Sizing s = choose_samples(scatter_of({&ev[0]}), c.sizing_seeds, c.resolve_q_pct, c.resolve_v_pct,
                            static_cast<int>(c.seeds.size()), c.max_samples, per_sample,
                            fixed + static_cast<long>(seeds.size() * cal.size()), c.max_simulations);
  log("sizing: " + s.why);
  if (!s.resolvable) throw InputError("diagnosis.sizing = \"auto\": " + s.why);
  // K samples per test, seeds 1..K (the sizing samples among them), and the noise seeds after them
  const std::size_t n_noise = c.noise_seeds.size();
  c.seeds.clear();
  for (int k = 1; k <= s.samples; ++k) c.seeds.push_back(k);
  c.noise_seeds.clear();
  for (std::size_t k = 0; k < n_noise; ++k) c.noise_seeds.push_back(s.samples + 1 + static_cast<long>(k));
  return s;
}

Sizing Loop::floor_at(const Screening& S) const {
  const CalibConfig& c = cc_;
  std::vector<const Eval*> evs = {&S.base};
  if (!S.noise_eval.store.empty()) evs.push_back(&S.noise_eval);
  const int k = static_cast<int>(c.seeds.size());
  Sizing s = pool_scatter(scatter_of(evs), static_cast<int>(c.seeds.size() + c.noise_seeds.size()));
  s.done = true;
  s.resolve_q_pct = c.resolve_q_pct;
  s.resolve_v_pct = c.resolve_v_pct;
  const int needed = std::max({samples_for(s.sd_q_pct, c.resolve_q_pct), samples_for(s.sd_v_pct, c.resolve_v_pct), k});
  s.samples = k;
  s.samples_needed = needed;
  s.floor_q_pct = resolve_floor(s.sd_q_pct, k);
  s.floor_v_pct = resolve_floor(s.sd_v_pct, k);
  s.resolvable = s.floor_q_pct <= c.resolve_q_pct && s.floor_v_pct <= c.resolve_v_pct;
  s.why = "at the calibrated point one sample scatters by " + num(s.sd_q_pct, 3) + " % in peak q/sigma3 and " +
          num(s.sd_v_pct, 3) + " % in eps_v; the mean of " + std::to_string(k) + " resolves " + num(s.floor_q_pct, 3) +
          " % and " + num(s.floor_v_pct, 3) + " % (diagnosis.resolve: " + num(c.resolve_q_pct, 3) + " %, " +
          num(c.resolve_v_pct, 3) + " %)" +
          (s.resolvable ? "" : "; " + std::to_string(needed) + " samples per test would resolve them");
  return s;
}

}  // namespace dem::calib::loop
