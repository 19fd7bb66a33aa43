// The loop's screening at the calibrated point (loop.hpp; the method in diagnosis.hpp): the base
// model's finite differences and every candidate's probe in one batch, the seed scatter from
// diagnosis.noise_seeds, and each candidate's linearised gain beyond what a base refit absorbs.
#include <algorithm>
#include <numeric>

#include "loop.hpp"

namespace dem::calib::loop {

Screening Loop::screen(SimRunner& run, const Model& base, const std::vector<int>& cal) const {
  const CalibConfig& c = cc_;
  Screening S;
  std::vector<long> all_seeds = c.seeds;
  all_seeds.insert(all_seeds.end(), c.noise_seeds.begin(), c.noise_seeds.end());
  S.sp.p = base_params_;
  const ParamSpace& sp = S.sp;
  std::vector<double> xb;
  for (const auto& p : base_params_) xb.push_back(base.get(p.key));
  S.ub = sp.to_u(xb);
  std::vector<Model> batch = {base};
  std::vector<double> fd_h;
  for (std::size_t j = 0; j < sp.size(); ++j) {
    std::vector<double> u = S.ub;
    const double h = (u[j] + c.fd_rel_step <= 1.0) ? c.fd_rel_step : -c.fd_rel_step;
    u[j] += h;
    fd_h.push_back(h);
    Model mj = base;
    const std::vector<double> xj = sp.to_x(u);
    for (std::size_t i = 0; i < xj.size(); ++i) mj.set(sp.p[i].key, xj[i]);
    batch.push_back(mj);
  }
  std::vector<double> probe;
  for (const Effect* e : candidates_) {
    Model me = base;
    me.effect = e;
    me.ev.clear();
    for (const auto& p : e->params) me.ev.push_back(p.probe);
    probe.push_back(e->params[0].probe - e->params[0].off);
    batch.push_back(me);
  }
  log("diagnosis: " + std::to_string(sp.size()) + " base finite differences, " + std::to_string(candidates_.size()) +
      " effect probes, noise from seeds " + std::to_string(all_seeds.size()));
  const std::vector<Eval> noise_ev = evaluate(run, tests_, {base}, cal, c.noise_seeds, "noise");
  const std::vector<Eval> diag = evaluate(run, tests_, batch, cal, c.seeds, "diag");
  S.base = diag[0];
  S.noise_eval = noise_ev[0];
  const std::vector<double> r0 = stacked(S.base.mean, c);
  std::vector<std::vector<double>> per_seed;
  for (const auto& ps : S.base.per_seed) per_seed.push_back(stacked(ps, c));
  for (const auto& ps : noise_ev[0].per_seed) per_seed.push_back(stacked(ps, c));
  S.noise = estimate_noise(per_seed, stacked_blocks(S.base.mean), static_cast<int>(c.seeds.size()));
  std::vector<std::vector<double>> Jb;
  for (std::size_t j = 0; j < sp.size(); ++j) {
    const std::vector<double> rj = stacked(diag[1 + j].mean, c);
    std::vector<double> col(rj.size());
    for (std::size_t i = 0; i < rj.size(); ++i) col[i] = (rj[i] - r0[i]) / fd_h[j];
    Jb.push_back(col);
  }
  S.ssr_base = whitened_ssr(r0, S.noise);
  for (std::size_t k = 0; k < candidates_.size(); ++k) {
    const Effect* e = candidates_[k];
    const std::vector<double> re = stacked(diag[1 + sp.size() + k].mean, c);
    std::vector<double> s(re.size());
    for (std::size_t i = 0; i < re.size(); ++i) s[i] = (re[i] - r0[i]) / probe[k];
    const EffectParam& p = e->params[0];
    Candidate cd;
    cd.e = e;
    cd.s = screen_effect(r0, Jb, s, p.lo - p.off, p.hi - p.off, p.discrete, S.noise, static_cast<int>(e->params.size()),
                         c.criterion);
    cd.sep = separability(cd.s, probe[k], S.noise, static_cast<int>(e->params.size()), c.criterion);
    S.cands.push_back(cd);
  }
  S.order.resize(S.cands.size());
  std::iota(S.order.begin(), S.order.end(), 0);
  std::stable_sort(S.order.begin(), S.order.end(),
                   [&](std::size_t a, std::size_t b) { return S.cands[a].s.penalised > S.cands[b].s.penalised; });
  return S;
}

}  // namespace dem::calib::loop
