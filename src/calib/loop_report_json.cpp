// report.json of the closed loop (loop_report.hpp).
#include <cmath>

#include "loop_report.hpp"

namespace dem::calib::loop {

namespace {
Json scatter_json(const Sizing& s) {
  Json t = Json::array();
  for (const auto& x : s.tests) t.push_back({{"test_id", x.test_id}, {"sd_q_pct", x.sd_q_pct}, {"sd_epsv_pct", x.sd_v_pct}});
  return {{"seeds_measured", s.seeds_measured}, {"sd_q_pct", s.sd_q_pct},       {"sd_epsv_pct", s.sd_v_pct},
          {"samples_per_test", s.samples},     {"floor_q_pct", s.floor_q_pct}, {"floor_epsv_pct", s.floor_v_pct},
          {"resolvable", s.resolvable},        {"why", s.why},                 {"tests", t}};
}
}  // namespace

Json sizing_json(const Sizing& s, const Sizing& floor) {
  return {{"resolve_q_pct", s.resolve_q_pct}, {"resolve_epsv_pct", s.resolve_v_pct}, {"start", scatter_json(s)},
          {"samples_needed", s.samples_needed}, {"estimated_simulations", s.simulations},
          {"calibrated", scatter_json(floor)}};
}

Json report_json(const ReportContext& ctx, const LoopResult& R) {
  const CalibConfig& c = ctx.c;
  const Candidate* w = R.winner();
  Json rep = Json::object();
  rep["tool"] = "dem_calibrate";
  rep["command"] = ctx.o.command_line;
  rep["dataset"] = dataset_json(ctx.ds, ctx.notes);
  rep["calibration_config"] = ctx.o.config;
  rep["calibration_config_toml"] = config_text(ctx.o.config);
  rep["code"] = code_json();
  Json ec = Json::object();
  ec["sigma_ref_kPa"] = ctx.ectx.sigma_ref_kPa;
  ec["has_rubber"] = ctx.ectx.has_rubber;
  ec["has_shear"] = ctx.ectx.has_shear;
  rep["effect_context"] = ec;
  rep["solver_overrides"] = ctx.solver.non_defaults();
  Json pj = Json::object();
  pj["rearrangement"] = "generation + frictionless rearrangement once per seed with Table 2 stiffness (cached), "
                        "then every trial parameter set from that state (docs/physics.md §5.1-5.2)";
  pj["preparation"] = "isotropic compression to sigma3 with mu_prep (isotropic.mu_ss = mu_rs) and rolling friction "
                      "mapping.mu_r_prep = " + num(c.mu_r_prep);
  pj["shear_inertial_number"] = ctx.solver.get_real("shear.inertial_number");
  pj["sample_scale"] = ctx.solver.get_real("sample.scale");
  pj["seeds"] = std::vector<double>(c.seeds.begin(), c.seeds.end());
  pj["noise_seeds"] = std::vector<double>(c.noise_seeds.begin(), c.noise_seeds.end());
  rep["protocol"] = pj;
  Json sj = Json::object();
  sj["q_over_sigma3"] = ctx.scales.q;
  sj["epsv_pct"] = ctx.scales.v;
  sj["iso_epsv_pct"] = ctx.scales.e;
  rep["scales"] = sj;
  rep["density_tables"] = tables_json(R.tables);
  rep["mapping_model"] = R.recal.final_tables_model.json();  // where the final model's tables are measured
  if (c.remap) rep["density_tables_at_start_parameters"] = tables_json(R.tables_start);
  if (!R.recal.final_tables.empty()) rep["density_tables_final"] = tables_json(R.recal.final_tables);
  if (w && w->e->kind == EffectKind::State) {
    // a state effect prepares with tables measured at the final model's own point (Core::state_preparations)
    const Core::StateTables st = R.final_state;
    Json fs = Json::object();
    fs["density_tables"] = tables_json(st.tables);
    fs["outside_dem_range"] = st.clamped;
    Json per = Json::array();
    for (std::size_t k = 0; k < 2; ++k) {
      const std::vector<int>& ids = k == 0 ? R.cal : R.val;
      const std::vector<Eval>& ev = k == 0 ? R.ecal : R.evalv;
      for (std::size_t t = 0; t < ids.size() && !ev.empty(); ++t) {
        const TestInfo& ti = ctx.tests[ids[t]];
        const SimResult& sr = ev.back().sim(t, 0);
        Json x = Json::object();
        x["test_id"] = ti.lab->id;
        x["Dr_lab_pct"] = ti.Dr_lab;
        bool cl = false;
        x["mu_prep"] = st.tables.count(ti.table_key()) ? Core::mu_prep_for(st.tables, ti, cl) : ti.mu_prep;
        x["e_dem"] = sr.e_iso;
        if (st.tables.count(ti.table_key())) x["Dr_dem_pct"] = st.tables.at(ti.table_key()).Dr_of(sr.e_iso);
        per.push_back(x);
      }
    }
    fs["tests"] = per;
    rep["final_state"] = fs;
  }
  Json tj = Json::array();
  for (std::size_t i = 0; i < ctx.tests.size(); ++i) {
    const TestInfo& t = ctx.tests[i];
    Json x = Json::object();
    x["test_id"] = t.lab->id;
    x["type"] = to_string(t.lab->type);
    x["set"] = t.cal ? "calibration" : (t.val ? "validation" : "unused");
    x["sigma3_kPa"] = t.lab->sigma3_kPa;
    x["b"] = t.lab->b;
    x["rubber_pct"] = t.lab->rubber_pct;
    if (t.lab->rubber_volume_pct) x["rubber_volume_pct"] = *t.lab->rubber_volume_pct;
    x["e0_lab"] = t.lab->e0 ? Json(*t.lab->e0) : Json();
    x["Dr_lab_pct"] = t.Dr_lab;
    x["Dr_defaulted"] = t.Dr_default;
    x["mu_prep"] = t.mu_prep;
    if (c.remap) x["mu_prep_at_start_parameters"] = R.mu_start[i];
    x["Dr_outside_dem_range"] = t.clamped;
    if (t.lab->strain_rate_pct_per_min) x["strain_rate_pct_per_min"] = *t.lab->strain_rate_pct_per_min;
    if (t.rate_factor != 1.0) x["rate_factor"] = t.rate_factor;
    if (t.lab->h_over_d) {
      x["H_over_D"] = *t.lab->h_over_d;
      x["box_mm"] = box_for_slenderness(ctx.solver.get_list("sample.box_mm"), *t.lab->h_over_d);
    }
    // what the DEM reached (first calibration seed of the base model)
    const std::vector<Eval>& ev = t.cal ? R.ecal : R.evalv;
    const std::vector<int>& ids = t.cal ? R.cal : R.val;
    for (std::size_t k = 0; k < ids.size(); ++k)
      if (ids[k] == static_cast<int>(i) && !ev.empty()) {
        const SimResult* s = &ev[1].sim(k, 0);
        x["e_dem"] = s->e_iso;
        x["Dr_dem_pct"] = R.tables.at(t.table_key()).Dr_of(s->e_iso);
        x["n_particles"] = s->n_particles;
        x["inertial_number_mean"] = s->inertial_number;
      }
    tj.push_back(x);
  }
  rep["tests"] = tj;
  rep["calibration"] = R.traces;
  Json params = Json::object();
  for (std::size_t k = 0; k < R.models.size(); ++k) params[kModelNames[k]] = R.models[k].json();
  rep["parameters"] = params;
  Json errs = Json::object();
  for (std::size_t k = 0; k < R.models.size(); ++k) {
    Json e = Json::object();
    e["calibration_J"] = R.ecal[k].J;
    Json ct = Json::array();
    for (std::size_t t = 0; t < R.cal.size(); ++t) ct.push_back(residual_json(ctx.tests[R.cal[t]], R.ecal[k].mean[t]));
    e["calibration_tests"] = ct;
    e["calibration_structure"] = residual_structure(ctx.tests, R.cal, R.ecal[k].mean);
    if (!R.val.empty()) {
      e["validation_J"] = R.evalv[k].J;
      Json vt = Json::array();
      for (std::size_t t = 0; t < R.val.size(); ++t) vt.push_back(residual_json(ctx.tests[R.val[t]], R.evalv[k].mean[t]));
      e["validation_tests"] = vt;
      e["validation_structure"] = residual_structure(ctx.tests, R.val, R.evalv[k].mean);
    }
    errs[kModelNames[k]] = e;
  }
  rep["errors"] = errs;
  Json dg = Json::object();
  Json nz = Json::object();
  nz["n_elements"] = R.screen.noise.n;
  nz["n_eff"] = R.screen.noise.n_eff;
  nz["seeds"] = R.screen.noise.n_seeds;
  nz["noise_J"] = std::sqrt(R.screen.noise.noise_ssr());
  nz["block_sd"] = R.screen.noise.block_sd;
  nz["block_rho"] = R.screen.noise.block_rho;
  dg["noise"] = nz;
  dg["J_base"] = R.screen.base.J;
  // the lowest final / base ratio the seed scatter allows: a model without error scores ~ the noise-only J
  dg["floor_ratio"] = R.confirm.J_null > 0 ? Json(std::sqrt(R.screen.noise.noise_ssr()) / R.confirm.J_null) : Json();
  Json nr = Json::object();
  nr["enabled"] = c.confirm_null;
  nr["J"] = R.confirm.J_null;
  nr["whitened_ssr"] = R.confirm.ssr_null;
  if (!std::isnan(R.confirm.J_null_heldout)) nr["heldout_J"] = R.confirm.J_null_heldout;
  nr["point"] = R.confirm.null_model.json();
  dg["null_refit"] = nr;
  dg["confirmation"] = R.confirm.traces;
  dg["whitened_ssr_base"] = R.screen.ssr_base;
  dg["criterion"] = c.criterion;
  if (c.gate == "paired") {
    dg["gate"] = c.gate;
    dg["fresh_seeds"] = std::vector<double>(c.noise_seeds.begin(), c.noise_seeds.end());
    dg["null_fresh_J"] = R.confirm.J_null_fresh;
  }
  Json cj = Json::array();
  for (std::size_t r = 0; r < R.screen.order.size(); ++r) {
    const Candidate& cd = R.screen.cands[R.screen.order[r]];
    Json x = Json::object();
    x["rank_screen"] = static_cast<int>(r + 1);
    x["effect"] = cd.e->name;
    x["kind"] = effect_kind_name(cd.e->kind);
    x["title"] = cd.e->title;
    x["physics"] = cd.e->physics;
    x["parameter"] = cd.e->params[0].name;
    x["probe"] = cd.e->params[0].probe;
    x["screen_frac_explained"] = cd.s.frac_explained;
    x["screen_dchi2"] = cd.s.dchi2;
    x["screen_penalised"] = cd.s.penalised;
    x["screen_delta_e"] = cd.s.delta_e;
    x["wrong_sign"] = cd.s.wrong_sign;
    Json sj = Json::object();
    sj["share_not_absorbed"] = cd.sep.share;
    sj["dchi2_at_probe"] = cd.sep.dchi2;
    sj["verdict"] = cd.sep.verdict;
    x["separability"] = sj;
    x["confirmed"] = cd.confirmed;
    if (cd.confirmed) {
      x["confirm_J"] = cd.J_conf;
      x["confirm_dchi2"] = cd.dchi2_conf;
      x["confirm_penalised"] = cd.pen_conf;
      x["confirm_point"] = cd.point.json();
      x["confirm_line_J"] = cd.J_line;
      x["confirm_line_step"] = cd.step_line;
      x["confirm_line_from_probe"] = cd.from_probe;
      x["confirm_effect_off"] = cd.at_off;
      x["confirm_explained_share"] = explained_share(cd.J_conf, R.confirm.J_null, R.verdict.J_noise);
      if (!std::isnan(cd.J_heldout)) x["confirm_heldout_J"] = cd.J_heldout;
      if (c.gate == "paired") {
        Json pg = Json::object();
        pg["seeds"] = cd.paired.n;
        pg["mean_dJ"] = cd.paired.mean;
        pg["sd_dJ"] = cd.paired.sd;
        pg["lower_bound"] = cd.paired.n >= 2 ? Json(cd.paired.lower) : Json();
        pg["confidence"] = cd.paired.confidence;
        pg["resolved"] = cd.paired.resolved();
        x["paired_gain"] = pg;
      }
      if (cd.point.mu_prep) {  // mapping.remap_effects: its own tables and preparations
        x["density_tables"] = tables_json(cd.tables);
        x["mu_prep"] = *cd.point.mu_prep;
      }
    }
    cj.push_back(x);
  }
  dg["candidates"] = cj;
  dg["not_applicable"] = ctx.not_applicable;
  dg["winner"] = w ? Json(w->e->name) : Json();
  dg["verdict"] = R.verdict.text;
  dg["structure_base"] = residual_structure(ctx.tests, R.cal, R.screen.base.mean);
  rep["diagnosis"] = dg;
  if (R.sizing.done) rep["sizing"] = sizing_json(R.sizing, R.floor);
  rep["recalibration"] = R.recal.traces;
  Json rt = Json::object();
  rt["simulations_run"] = R.runtime.n_run;
  rt["simulations_cached"] = R.runtime.n_cached;
  rt["simulation_seconds"] = R.runtime.sim_seconds;
  rt["wall_seconds"] = R.runtime.wall_seconds;
  rt["groups"] = R.runtime.groups;
  rep["runtime"] = rt;
  return rep;
}

}  // namespace dem::calib::loop
