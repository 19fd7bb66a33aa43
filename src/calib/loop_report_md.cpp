// report.md of the closed loop (loop_report.hpp).
#include <cmath>
#include <sstream>

#include "loop_report.hpp"

namespace dem::calib::loop {

namespace {

/// The protocol and the lab state -> DEM state mapping of every test.
void md_mapping(std::ostream& md, const ReportContext& ctx, const LoopResult& R) {
  const CalibConfig& c = ctx.c;
  const Candidate* w = R.winner();
  md << "\n## Protocol and lab-state mapping\n\n";
  md << "Reduced samples (sample.scale = " << ctx.solver.get_real("sample.scale") << "), shearing at inertial number "
     << ctx.solver.get_real("shear.inertial_number") << ", seeds " << join([&] { std::vector<std::string> v; for (long s : c.seeds) v.push_back(std::to_string(s)); return v; }(), ", ")
     << ". Each test's relative density is mapped onto the DEM material's own void-ratio range (e_min from "
        "frictionless isotropic compression, e_max from compression at mu_prep = "
     << c.mu_prep.back() << "), measured per rubber content and preparation stress, and the preparation friction reaching it at the test's own stress is interpolated from that table:\n\n";
  for (const auto& [key, tb] : R.tables) {
    md << "RC " << num(key.rc, 3) << " % (at " << num(tb.sigma_kPa) << " kPa"
       << (key.hd > 0 ? ", H/D " + num(key.hd, 3) : std::string()) << "): e_min^DEM = " << fixed(tb.e_min(), 4)
       << ", e_max^DEM = " << fixed(tb.e_max(), 4) << "; table mu_prep -> e: ";
    for (std::size_t i = 0; i < tb.mu.size(); ++i) md << (i ? ", " : "") << num(tb.mu[i], 3) << " -> " << fixed(tb.e[i], 4);
    md << "\n\n";
  }
  if (c.remap) {
    md << "**Remapped** (mapping.remap): the tables above are measured with the calibrated base parameters; the "
          "staged calibration then continued for "
       << c.remap_maxeval << " evaluations per stage with the new preparations, and every later base-model run (the `start` "
          "model included) uses them. At the start parameters the range was: ";
    for (const auto& [key, tb] : R.tables_start)
      md << "RC " << num(key.rc, 3) << " % at " << num(tb.sigma_kPa) << " kPa: e " << fixed(tb.e_min(), 4) << "-"
         << fixed(tb.e_max(), 4) << "; ";
    md << "mu_prep per test (start -> remapped): ";
    for (std::size_t i = 0; i < ctx.tests.size(); ++i)
      md << (i ? ", " : "") << ctx.tests[i].lab->id << " " << num(R.mu_start[i], 3) << " -> " << num(ctx.tests[i].mu_prep, 3);
    md << ".\n\n";
  }
  auto table_ranges = [&](const std::map<TableKey, DensityTable>& tbs) {
    for (const auto& [key, tb] : tbs)
      md << "RC " << num(key.rc, 3) << " % at " << num(tb.sigma_kPa) << " kPa" << (key.hd > 0 ? " H/D " + num(key.hd, 3) : "")
         << ": e " << fixed(tb.e_min(), 4) << "-" << fixed(tb.e_max(), 4) << "; ";
  };
  if (w && w->point.mu_prep) {
    md << "**Remapped with the winner** (mapping.remap_effects): '" << w->e->name
       << "' makes another numerical material, so its refit and the `final` model prepare with tables measured with it on ("
          "at the best point of its Gauss-Newton line): ";
    table_ranges(w->tables);
    md << "mu_prep per test (base -> with " << w->e->name << (R.recal.final_tables.empty() ? "" : " -> recalibrated") << "): ";
    const std::vector<double>& mu_winner = *w->point.mu_prep;
    for (std::size_t i = 0; i < ctx.tests.size(); ++i) {
      md << (i ? ", " : "") << ctx.tests[i].lab->id << " " << num(ctx.tests[i].mu_prep, 3) << " -> " << num(mu_winner.at(i), 3);
      if (!R.recal.final_tables.empty()) md << " -> " << num(R.recal.final_model.mu_prep->at(i), 3);
    }
    md << ".\n\n";
    if (!R.recal.final_tables.empty()) {
      md << "The recalibration moved the parameters, so the `final` model prepares with tables measured at its own point: ";
      table_ranges(R.recal.final_tables);
      md << "its calibration and validation J below are with these preparations.\n\n";
    }
  }
  if (w && w->e->kind == EffectKind::State) {
    const Core::StateTables st = R.final_state;
    md << "**State effect** `" << w->e->name << "`: the `final` model (and every point that carries the "
       << "effect) prepares each test with density tables measured at its own point, effect on: ";
    table_ranges(st.tables);
    md << "\n\n";
    if (!st.clamped.empty())
      md << "**Outside the final model's density range** (prepared at the end of its table, not at the lab's "
            "relative density): " << join(st.clamped, ", ") << ".\n\n";
    md << "| test | Dr lab [%] | mu_prep (final) | e DEM (final) | Dr DEM (final) [%] |\n|---|---|---|---|---|\n";
    for (std::size_t k = 0; k < 2; ++k) {
      const std::vector<int>& ids = k == 0 ? R.cal : R.val;
      const std::vector<Eval>& ev = k == 0 ? R.ecal : R.evalv;
      for (std::size_t t = 0; t < ids.size() && !ev.empty(); ++t) {
        const TestInfo& ti = ctx.tests[ids[t]];
        const double e = ev.back().sim(t, 0).e_iso;
        bool cl = false;
        md << "| " << ti.lab->id << " | " << fixed(ti.Dr_lab, 1) << " | "
           << num(st.tables.count(ti.table_key()) ? Core::mu_prep_for(st.tables, ti, cl) : ti.mu_prep, 3) << " | " << fixed(e, 4) << " | "
           << (st.tables.count(ti.table_key()) ? fixed(st.tables.at(ti.table_key()).Dr_of(e), 1) : std::string("-"))
           << " |\n";
      }
    }
    md << "\nThe base model's mapping:\n\n";
  }
  md << "| test | set | type | sigma3 [kPa] | RC [%] | Dr lab [%] | mu_prep | e DEM | Dr DEM [%] |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < ctx.tests.size(); ++i) {
    const TestInfo& t = ctx.tests[i];
    const std::vector<Eval>& ev = t.cal ? R.ecal : R.evalv;
    const std::vector<int>& ids = t.cal ? R.cal : R.val;
    double e = NAN;
    for (std::size_t k = 0; k < ids.size(); ++k)
      if (ids[k] == static_cast<int>(i) && !ev.empty()) e = ev[1].sim(k, 0).e_iso;
    md << "| " << t.lab->id << " | " << (t.cal ? "calibration" : (t.val ? "validation" : "-")) << " | "
       << to_string(t.lab->type) << " | " << num(t.lab->sigma3_kPa) << " | " << num(t.lab->rubber_pct, 3) << " | "
       << fixed(t.Dr_lab, 1) << (t.Dr_default ? " (default)" : "") << " | " << num(t.mu_prep, 3)
       << (t.clamped ? " (end of table)" : "") << " | " << fixed(e, 4) << " | "
       << fixed(R.tables.at(t.table_key()).Dr_of(e), 1) << " |\n";
  }
}

/// The errors of the start, base and final models, overall and per test.
void md_errors(std::ostream& md, const ReportContext& ctx, const LoopResult& R) {
  const CalibConfig& c = ctx.c;
  const Candidate* w = R.winner();
  md << "\n## Errors\n\nJ = sqrt(mean over tests of E_t^2), E_t the weighted normalised RMSE of q/sigma3 and eps_v "
        "(isotropic tests: of eps_v(p)); scales: q/sigma3 "
     << fixed(ctx.scales.q, 3) << ", eps_v " << fixed(ctx.scales.v, 3) << " %, isotropic eps_v " << fixed(ctx.scales.e, 3)
     << " %. `start` = the starting parameters (Table 2 unless the config says otherwise), `base` = calibrated "
        "base model"
     << (c.confirm_null && !R.confirm.confirmed.empty() ? " (after the null refit: the base parameters alone with the candidates' confirmation budget)" : "")
     << ", `final` = with the winning effect, recalibrated"
     << (w && c.recalibrate_maxeval > 0
             ? " (its confirmed point, then " + c.recalibrate_method + " with at most " +
                   std::to_string(c.recalibrate_maxeval) + " evaluations: report.json `recalibration`)"
             : std::string(w ? " (its confirmed point)" : ""))
     << ".\n\n";
  md << "| model | calibration J | validation J |\n|---|---|---|\n";
  for (std::size_t k = 0; k < R.models.size(); ++k)
    md << "| " << kModelNames[k] << " | " << fixed(R.ecal[k].J, 4) << " | " << (R.val.empty() ? std::string("-") : fixed(R.evalv[k].J, 4)) << " |\n";
  md << "\nPer test (E_t):\n\n| test | set |";
  for (std::size_t k = 0; k < R.models.size(); ++k) md << " " << kModelNames[k] << " |";
  md << "\n|---|---|";
  for (std::size_t k = 0; k < R.models.size(); ++k) md << "---|";
  md << "\n";
  auto rows = [&](const std::vector<int>& ids, const std::vector<Eval>& ev, const char* set) {
    for (std::size_t t = 0; t < ids.size(); ++t) {
      md << "| " << ctx.tests[ids[t]].lab->id << " | " << set << " |";
      for (std::size_t k = 0; k < ev.size(); ++k) md << " " << fixed(ev[k].mean[t].err, 3) << (ev[k].mean[t].failed ? " (failed)" : "") << " |";
      md << "\n";
    }
  };
  rows(R.cal, R.ecal, "calibration");
  if (!R.val.empty()) rows(R.val, R.evalv, "validation");
}

/// The parameters of the three models.
void md_parameters(std::ostream& md, const ReportContext& ctx, const LoopResult& R) {
  const Candidate* w = R.winner();
  md << "\n## Parameters\n\n| parameter | start | base | final |\n|---|---|---|---|\n";
  for (const auto& p : ctx.base_params) {
    md << "| " << p.key << " | " << num(R.m0.get(p.key)) << " | " << num(R.confirm.null_model.get(p.key)) << " | "
       << (w ? num(R.recal.final_model.get(p.key)) : std::string("-")) << " |\n";
  }
  if (w)
    for (std::size_t i = 0; i < R.recal.final_model.ev.size(); ++i)
      md << "| " << w->e->params[i].name << " | off | off | " << num(R.recal.final_model.ev[i]) << " |\n";
}

/// The noise, the confirmation, the candidates and the verdict.
void md_diagnosis(std::ostream& md, const ReportContext& ctx, const LoopResult& R) {
  const CalibConfig& c = ctx.c;
  md << "\n## Diagnosis\n\n";
  if (R.sizing.done)
    md << "Budget (diagnosis.sizing = auto): at the start point " << R.sizing.why << "; calibration.seeds = 1.."
       << R.sizing.samples << ", noise seeds " << c.noise_seeds.front() << ".." << c.noise_seeds.back() << " (about "
       << R.sizing.simulations << " simulations estimated). Resolving power " << R.floor.why << ".\n\n";
  md << "Noise: " << R.screen.noise.n_seeds << " seeds at the calibrated point; noise-only J = " << fixed(std::sqrt(R.screen.noise.noise_ssr()), 4)
     << " (for the mean of " << c.seeds.size() << " seed(s)); " << R.screen.noise.n << " residual points, n_eff = " << fixed(R.screen.noise.n_eff, 1)
     << ". Base J = " << fixed(R.screen.base.J, 4) << ", whitened SSR = " << num(R.screen.ssr_base, 5) << ". Criterion " << c.criterion
     << " (penalty " << num(penalty(1, R.screen.noise, c.criterion), 3) << " per parameter). "
     << "A model without error scores about the noise-only J on these samples (more, since the lab curves carry "
        "their own scatter), so no effect can bring J below about "
     << (R.confirm.J_null > 0 ? fixed(std::sqrt(R.screen.noise.noise_ssr()) / R.confirm.J_null, 2) : std::string("-")) << " of the best base model's (noise-only J / J "
     << fixed(R.confirm.J_null, 4) << ").\n\n";
  md << "Confirmation: each of the best " << c.confirm_top << " screened candidates (and every switch, e.g. hertz, whatever its screen) is run along its Gauss-Newton line "
        "(0.5, 1, 2 x the step; a candidate whose screen shows no gain: 0.5, 1, 2 x its probe value from the base point) "
        "and refitted jointly with the base parameters from the best point of the line ("
     << c.confirm_maxeval << " BOBYQA evaluations). A refit that ends with its effect off is a base-model point: never the winner, "
        "and the null model when it fits better than the null refit. "
     << (R.confirm.confirmed.empty() ? std::string("No candidate was confirmed and no null refit was run.")
         : c.confirm_null ? "The base parameters alone get the same refit (null refit: J = " + fixed(R.confirm.J_null, 4) +
                              (std::isnan(R.confirm.J_null_heldout) ? std::string() : ", held-out J = " + fixed(R.confirm.J_null_heldout, 4)) +
                              "); confirmed scores are against it."
                        : std::string("Confirmed scores are against the calibrated base model."))
     << " The held-out J of each confirmed point is reported, not used for the selection.\n\n";
  md << "| rank | effect | screen: explained | screen: d chi2 - pen | GN step | line: best J (x step) | confirmed J | confirmed d chi2 - pen | held-out J |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t r = 0; r < R.screen.order.size(); ++r) {
    const Candidate& cd = R.screen.cands[R.screen.order[r]];
    md << "| " << r + 1 << " | " << cd.e->name << " | " << fixed(100 * cd.s.frac_explained, 1) << " %"
       << (cd.s.wrong_sign ? " (wrong sign)" : "") << " | " << num(cd.s.penalised, 4) << " | " << cd.e->params[0].name
       << " = " << num(cd.e->params[0].off + cd.s.delta_e, 3) << (cd.from_probe ? " (line at the probe)" : "") << " | "
       << (cd.confirmed ? fixed(cd.J_line, 4) + " (x" + num(cd.step_line, 2) + ")" : std::string("-")) << " | "
       << (cd.confirmed ? fixed(cd.J_conf, 4) + (cd.at_off ? " (effect off)" : " (" + fixed(100 * explained_share(cd.J_conf, R.confirm.J_null, R.verdict.J_noise), 0) + " % of the residual beyond the noise)") : std::string("-")) << " | "
       << (cd.confirmed ? num(cd.pen_conf, 4) : std::string("-")) << " | "
       << (cd.confirmed && !std::isnan(cd.J_heldout) ? fixed(cd.J_heldout, 4) : std::string("-")) << " |\n";
  }
  if (c.gate == "paired") {
    md << "\nPaired gate (diagnosis.gate = paired): the null model and each refitted candidate on the fresh samples of "
          "diagnosis.noise_seeds (" << c.noise_seeds.size() << " seeds, no parameter fitted at them), the same samples for both; "
          "dJ = J_null - J_candidate per seed, its mean, sd and one-sided " << fixed(100 * c.gate_confidence, 0)
       << " % lower bound. A candidate passes when the lower bound is above 0 and it lowers J on the calibration seeds.\n\n";
    md << "| effect | seeds | mean dJ | sd dJ | lower bound | passes |\n|---|---|---|---|---|---|\n";
    for (std::size_t r = 0; r < R.screen.order.size(); ++r) {
      const Candidate& cd = R.screen.cands[R.screen.order[r]];
      if (!cd.confirmed) continue;
      md << "| " << cd.e->name << " | " << cd.paired.n << " | " << fixed(cd.paired.mean, 4) << " | " << fixed(cd.paired.sd, 4)
         << " | " << (cd.paired.n >= 2 ? fixed(cd.paired.lower, 4) : std::string("-")) << " | "
         << (cd.at_off ? "no (effect off)" : (cd.paired.resolved() && cd.J_conf < R.confirm.J_null ? "yes" : "no")) << " |\n";
    }
  }
  md << "\nIdentifiability from these tests: each candidate at its probe size, the share of its whitened signature that "
        "no refit of the base parameters absorbs, and that part in noise units (d chi2 = probe^2 |P W s|^2 n_eff / n). "
        "Separable: d chi2 above the " << c.criterion << " penalty by " << num(kSeparableMargin) << "; weakly: above the penalty; "
        "not separable: the base parameters stand in for it.\n\n"
        "| effect | probe | share not absorbed | d chi2 at the probe | verdict |\n|---|---|---|---|---|\n";
  for (std::size_t r = 0; r < R.screen.order.size(); ++r) {
    const Candidate& cd = R.screen.cands[R.screen.order[r]];
    md << "| " << cd.e->name << " | " << cd.e->params[0].name << " = " << num(cd.e->params[0].probe, 3) << " | "
       << fixed(100 * cd.sep.share, 1) << " % | " << num(cd.sep.dchi2, 4) << " | " << cd.sep.verdict << " |\n";
  }
  if (!ctx.not_applicable.empty()) md << "\nNot applicable to this data: " << join(ctx.not_applicable, ", ") << ".\n";
  md << "\n**Verdict:** " << R.verdict.text << ".\n";
}

}  // namespace

std::string report_markdown(const ReportContext& ctx, const LoopResult& R) {
  std::ostringstream md;
  md << "# Closed-loop calibration report\n\n";
  md << "Dataset `" << ctx.ds.folder << "` (manifest `" << ctx.ds.manifest << "`, " << ctx.ds.tests.size()
     << " tests, fingerprint `" << ctx.ds.fingerprint() << "`).  \nCommand: `" << ctx.o.command_line << "`\n\n";
  for (const auto& n : ctx.notes) md << "- " << n << "\n";
  md_mapping(md, ctx, R);
  md_errors(md, ctx, R);
  md_parameters(md, ctx, R);
  md_diagnosis(md, ctx, R);
  md << "\n## Residual structure (base model, calibration tests)\n\n```\n" << residual_structure(ctx.tests, R.cal, R.screen.base.mean).dump(1) << "```\n";
  md << "\n## Figures\n\n![curves](curves_base.png)\n\n![curves](curves_final.png)\n\n![residuals](residuals.png)\n\n"
        "![candidates](candidates.png)\n";
  md << "\n## Runtime\n\n" << R.runtime.n_run << " simulations run, " << R.runtime.n_cached << " read from the cache; "
     << fixed(R.runtime.sim_seconds, 0) << " s of simulation, " << fixed(R.runtime.wall_seconds, 0) << " s wall on "
     << R.runtime.groups << " group(s).\n";
  return md.str();
}

}  // namespace dem::calib::loop
