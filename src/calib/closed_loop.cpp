// The closed loop with measured data, as its list of steps (loop.hpp): the plan (loop_plan.cpp),
// lab state -> DEM state, the staged calibration (loop_calibrate.cpp), screening at the calibrated
// point (loop_screen.cpp), confirmation with the null refit (loop_confirm.cpp), the verdict
// (loop_verdict.cpp), the winner's recalibration (loop_recalibrate.cpp), the errors before and
// after, and the report (loop_report_*.cpp).
#include "dem/calib/closed_loop.hpp"

#include <cstdlib>
#include <fstream>

#include "loop.hpp"
#include "loop_report.hpp"
#include "loop_verdict.hpp"

namespace dem::calib {

namespace loop {

void Loop::open_output() const { open_output_folder(world_, o_.out, o_.overwrite); }

void Loop::map_density(SimRunner& run, LoopResult& R, const std::set<TableKey>& tkeys, const Model& at) {
  R.tables = density_tables(run, tkeys, at);
  R.tables_model = at;
  for (auto& t : tests_) t.mu_prep = mu_prep_for(R.tables, t, t.clamped);
}

void Loop::final_errors(SimRunner& run, LoopResult& R) const {
  R.models = {R.m0, R.confirm.null_model};
  if (R.winner()) R.models.push_back(R.recal.final_model);
  R.ecal = evaluate(run, tests_, R.models, R.cal, cc_.seeds, "final-cal");
  if (!R.val.empty()) R.evalv = evaluate(run, tests_, R.models, R.val, cc_.seeds, "final-val");
  if (R.winner() && R.winner()->e->kind == EffectKind::State) R.final_state = state_tables_of(R.recal.final_model);
}

void Loop::write_outputs(const LoopResult& R) const {
  if (!world_.is_master()) return;
  const ReportContext ctx{o_, cc_, base_, ds_, tests_, notes_, scales_, ectx_, base_params_, not_applicable_};
  const Json rep = report_json(ctx, R);
  write_report_csv(ctx, R, o_.out);
  const std::string md = report_markdown(ctx, R);
  std::ofstream(o_.out + "/report.json") << rep.dump(1);
  std::ofstream(o_.out + "/report.md") << md;
  log("report written to " + o_.out + "/report.md");
  if (o_.plot) {
    const std::string script = o_.plot_script.empty() ? std::string(DEM_SOURCE_DIR) + "/tools/calib_report.py" : o_.plot_script;
    const std::string cmd = o_.python + " " + script + " " + o_.out + " > " + o_.out + "/plot.log 2>&1";
    if (std::system(cmd.c_str()) != 0) log("warning: plotting failed (see " + o_.out + "/plot.log)");
  }
}

int Loop::run() {
  const double t0 = now_s();
  const CalibConfig& c = cc_;
  if (!o_.identify.empty()) return identify();
  const bool sizing = c.sizing == "auto";
  if (sizing) check_budget(indices(true), indices(false));
  // a loop that sizes itself opens its output once the budget is known to be within its caps
  if (!sizing) open_output();  // everything has been read and checked by now
  SimRunner run(world_, c.ranks_per_sim, c.resolved_cache_dir(), verbose_);
  log("dataset " + ds_.folder + " (" + std::to_string(ds_.tests.size()) + " tests, fingerprint " + ds_.fingerprint() +
      "); " + std::to_string(run.n_groups()) + " simulation group(s); cache " + run.cache_dir());
  for (const auto& n : notes_) log("note: " + n);

  LoopResult R;
  R.cal = indices(true);
  R.val = indices(false);
  R.m0 = start_model();
  std::set<TableKey> tkeys;
  for (const auto& t : tests_) tkeys.insert(t.table_key());

  // 1. lab state -> DEM state: each test's preparation friction from the density tables
  map_density(run, R, tkeys, R.m0);
  // 1b. (diagnosis.sizing = auto) the samples per test that resolve diagnosis.resolve_*
  if (sizing) {
    R.sizing = size(run, R.m0, R.cal, R.val);
    open_output();
  }
  // 2. the staged calibration of the base model
  R.base = calibrate(run, R.m0, stages_, c.maxeval, c.rho_begin, R.traces);
  // 2b. (mapping.remap) the DEM void-ratio range moves with the calibrated stiffness (softer
  // contacts overlap more, docs/physics.md §2): measure the tables again at the calibrated point,
  // map every test again, and continue the staged calibration with the new preparations
  if (c.remap) {
    R.tables_start = R.tables;
    for (const auto& t : tests_) R.mu_start.push_back(t.mu_prep);
    log("remapping the density at the calibrated point (mapping.remap)");
    map_density(run, R, tkeys, R.base);
    if (c.remap_maxeval > 0) R.base = calibrate(run, R.base, stages_, c.remap_maxeval, 0.5 * c.rho_begin, R.traces);
  }
  // 3. diagnosis: screening at the calibrated point, confirmation of the best, the verdict
  R.screen = screen(run, R.base, R.cal);
  R.confirm = confirm(run, R.base, R.screen, R.cal, R.val, tkeys);
  if (R.sizing.done) R.floor = floor_at(R.screen);
  R.verdict = decide_verdict(R.screen.cands, R.confirm.J_null, std::sqrt(R.screen.noise.noise_ssr()), c,
                             R.sizing.done ? &R.floor : nullptr);
  log("diagnosis: " + R.verdict.text);
  // 4. the winner added and recalibrated
  R.recal = recalibrate(run, R.winner(), R.confirm.null_model, R.cal, tkeys, R.tables_model);
  // 5. errors before and after, on the calibration and the held-out tests
  final_errors(run, R);
  // 6. the report (rank 0)
  R.runtime = {run.n_run(), run.n_cached(), run.sim_seconds(), now_s() - t0, run.n_groups()};
  write_outputs(R);
  world_.barrier();
  return 0;
}

}  // namespace loop

int run_closed_loop(const Comm& world, const LoopOptions& o) {
  CalibConfig cc = o.config.empty() ? CalibConfig() : CalibConfig::from_file(o.config);
  loop::Loop loop(world, o, std::move(cc));  // reads and checks everything; writes nothing
  return loop.run();
}

}  // namespace dem::calib
