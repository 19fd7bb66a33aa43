// The loop's confirmation (loop.hpp): the linearised screening ranks, the solver decides.
//
// Each of the best diagnosis.confirm_top candidates is refitted JOINTLY with the base parameters:
// its Gauss-Newton line (base step + effect step) is run at kGaussNewtonLine x the step, since the
// linearisation under- or overshoots a nonlinear effect (cohesion's pull-off, docs/physics.md §8.5,
// weighs sigma_ref/sigma3 more at low stress, so its response is far from linear in f), and a short
// BOBYQA (diagnosis.confirm_maxeval) continues from the best point of the line. With
// diagnosis.confirm_null the base parameters alone get the same BOBYQA budget from the calibrated
// point, and every candidate is scored against THAT refit: no effect is credited with what more
// evaluations of the base model alone would have given.
#include <algorithm>

#include "loop.hpp"

namespace dem::calib::loop {

Confirmation Loop::confirm(SimRunner& run, const Model& base, Screening& S, const std::vector<int>& cal,
                           const std::vector<int>& val, const std::set<TableKey>& tkeys) {
  const CalibConfig& c = cc_;
  const ParamSpace& sp = S.sp;
  std::vector<Candidate>& cands = S.cands;
  Confirmation C;
  std::vector<Model> line_models;
  int n_confirmed = 0;  // continuous candidates confirmed (at most diagnosis.confirm_top)
  for (std::size_t r = 0; r < S.order.size(); ++r) {
    Candidate& cd = cands[S.order[r]];
    // A switch (hertz) is screened as a finite jump from the base point, where the base refit may
    // already have absorbed it (Hertz into a 3-4x stiffer E*ss, so that its screen can be strongly
    // negative on data that carry it): its screen says little, and every switch is confirmed, with
    // its joint refit of the base parameters.
    // The best diagnosis.confirm_top continuous candidates are confirmed, in screen order. One whose
    // linearised screen shows no gain (a wrong sign: its projected sensitivity points away from the
    // residual at the base point) still fills a free place, with its line at 0.5/1/2 x the probe
    // value from the base point: a linearised screen can give an effect 0 % on data that carry it
    // (platen friction), while the candidate it ranks above can refit to its off value.
    const bool is_switch = cd.e->params[0].discrete;
    if (!is_switch && n_confirmed >= c.confirm_top) continue;
    if (!is_switch) ++n_confirmed;
    cd.from_probe = !is_switch && !(cd.s.gain > 0);
    const EffectParam& ep = cd.e->params[0];
    for (double a : kGaussNewtonLine) {
      std::vector<double> u = S.ub;
      if (!cd.from_probe)
        for (std::size_t j = 0; j < u.size(); ++j) u[j] = std::clamp(u[j] + a * cd.s.delta_b[j], 0.0, 1.0);
      Model mc = base;
      const std::vector<double> xc = sp.to_x(u);
      for (std::size_t i = 0; i < xc.size(); ++i) mc.set(sp.p[i].key, xc[i]);
      mc.effect = cd.e;
      mc.ev.clear();
      for (const auto& q : cd.e->params) mc.ev.push_back(q.discrete ? q.hi : q.off);
      const double step = cd.from_probe ? ep.probe - ep.off : cd.s.delta_e;
      mc.ev[0] = std::clamp(ep.off + (ep.discrete ? 1.0 : a) * step, ep.lo, ep.hi);
      line_models.push_back(mc);
    }
    C.confirmed.push_back(S.order[r]);
  }
  constexpr std::size_t kLine = sizeof(kGaussNewtonLine) / sizeof(kGaussNewtonLine[0]);
  C.null_model = base;
  C.J_null = S.base.J;
  C.ssr_null = S.ssr_base;
  if (C.confirmed.empty()) return C;
  log("confirming " + std::to_string(C.confirmed.size()) + " candidate(s): Gauss-Newton line at 0.5/1/2 x the step, then " +
      std::to_string(c.confirm_maxeval) + " BOBYQA evaluations each" + (c.confirm_null ? " (and the null refit)" : ""));
  const std::vector<Eval> le = evaluate(run, tests_, line_models, cal, c.seeds, "confirm-line");
  for (std::size_t k = 0; k < C.confirmed.size(); ++k) {
    Candidate& cd = cands[C.confirmed[k]];
    std::size_t best = kLine * k;
    for (std::size_t i = kLine * k; i < kLine * (k + 1); ++i)
      if (le[i].J < le[best].J) best = i;
    cd.J_line = le[best].J;
    cd.step_line = kGaussNewtonLine[best - kLine * k];
    if (c.remap && c.remap_effects) {
      // the candidate is another numerical material: its own void-ratio range and preparation
      // friction for each test's relative density, measured at the best point of its line
      log("remapping the density with '" + cd.e->name + "' on (mapping.remap_effects)");
      cd.tables = density_tables(run, tkeys, line_models[best]);
      cd.tables_model = line_models[best];
      line_models[best].mu_prep = preparations(cd.tables);
    }
    cd.point = calibrate(run, line_models[best], {joint_stage(cd.e, cal)}, c.confirm_maxeval, 0.5 * c.rho_begin, C.traces);
  }
  if (c.confirm_null)
    C.null_model = calibrate(run, base, {Resolved{"null-refit", cal, base_params_}}, c.confirm_maxeval, 0.5 * c.rho_begin,
                             C.traces);
  // the refitted points again in one batch (read from the cache) for their residual vectors, and on
  // the held-out tests for the report (not used for the selection: the validation error stays held out)
  std::vector<Model> pts = {C.null_model};
  for (std::size_t k : C.confirmed) pts.push_back(cands[k].point);
  const std::vector<Eval> pe = evaluate(run, tests_, pts, cal, c.seeds, "confirm");
  std::vector<Eval> ph;
  if (!val.empty()) ph = evaluate(run, tests_, pts, val, c.seeds, "confirm-heldout");
  C.J_null = pe[0].J;
  C.ssr_null = whitened_ssr(stacked(pe[0].mean, c), S.noise);
  if (!ph.empty()) C.J_null_heldout = ph[0].J;
  for (std::size_t k = 0; k < C.confirmed.size(); ++k) {
    Candidate& cd = cands[C.confirmed[k]];
    cd.confirmed = true;
    cd.J_conf = pe[1 + k].J;
    cd.ssr_conf = whitened_ssr(stacked(pe[1 + k].mean, c), S.noise);
    if (!ph.empty()) cd.J_heldout = ph[1 + k].J;
    // A refit that ends with the effect off is a point of the base model: it cannot be the winner,
    // and if it fits better than the null refit it IS the best null model (its gain would otherwise
    // be credited to an effect it does not use, e.g. a cohesion refit that ends at f = 0).
    cd.at_off = effect_is_off(cd.point.ev, cd.e->params);
    if (cd.at_off && c.confirm_null && cd.ssr_conf < C.ssr_null && cd.J_conf < C.J_null) {
      C.null_model = cd.point;  // with mapping.remap_effects it keeps the preparations it was refitted with
      C.null_model.effect = nullptr;
      C.null_model.ev.clear();
      C.J_null = cd.J_conf;
      C.ssr_null = cd.ssr_conf;
      C.J_null_heldout = cd.J_heldout;
      log("the " + cd.e->name + " refit ended with the effect off and fits better than the null refit: it is the "
          "null model (J " + fixed(C.J_null, 4) + ")");
    }
  }
  for (std::size_t k : C.confirmed) {
    Candidate& cd = cands[k];
    cd.dchi2_conf = (C.ssr_null - cd.ssr_conf) * S.noise.n_eff / S.noise.n;
    cd.pen_conf = cd.dchi2_conf - penalty(static_cast<int>(cd.e->params.size()), S.noise, c.criterion);
  }
  if (c.gate == "paired") {
    // the paired gate: the null model and every refitted candidate at the fresh samples of
    // diagnosis.noise_seeds (no parameter was fitted at them), the same samples for all
    std::vector<Model> fresh = {C.null_model};
    for (std::size_t k : C.confirmed) fresh.push_back(cands[k].point);
    const std::vector<Eval> pf = evaluate(run, tests_, fresh, cal, c.noise_seeds, "confirm-fresh");
    auto per_seed_J = [](const Eval& e) {
      std::vector<double> j;
      for (const auto& ps : e.per_seed) j.push_back(objective(ps));
      return j;
    };
    C.J_null_fresh = per_seed_J(pf[0]);
    for (std::size_t k = 0; k < C.confirmed.size(); ++k)
      cands[C.confirmed[k]].paired = paired_gain(C.J_null_fresh, per_seed_J(pf[1 + k]), c.gate_confidence);
  }
  return C;
}

}  // namespace dem::calib::loop
