// The loop's recalibration with the winner (loop.hpp).
#include "loop.hpp"

namespace dem::calib::loop {

Recalibration Loop::recalibrate(SimRunner& run, const Candidate* winner, const Model& base_best, const std::vector<int>& cal,
                                const std::set<TableKey>& tkeys, const Model& tables_model) {
  const CalibConfig& c = cc_;
  Recalibration R;
  R.final_model = base_best;
  if (winner) {
    // the confirming recalibration, continued for diagnosis.recalibrate_maxeval evaluations from the
    // confirmed point: by default Gauss-Newton on the residual vector (diagnosis.recalibrate_method;
    // BOBYQA's axis-aligned first model does not see a valley between an effect and the base
    // parameters), or BOBYQA with a fresh trust region of a quarter of calibration.rho_begin
    R.final_model = winner->point;
    if (c.recalibrate_maxeval > 0) {
      if (c.recalibrate_method == "gauss-newton")
        R.final_model = refit_gauss_newton(run, winner->point, joint_stage(winner->e, cal), c.recalibrate_maxeval,
                                           c.rho_begin, R.traces);
      else
        R.final_model = calibrate(run, winner->point, {joint_stage(winner->e, cal)}, c.recalibrate_maxeval,
                                  0.25 * c.rho_begin, R.traces);
    }
    // (mapping.remap_effects) the winner's tables were measured at the best point of its line; a
    // recalibration that moved the parameters makes another numerical material again (softer
    // contacts pack denser at the same preparation friction, docs/physics.md §2): the final model prepares
    // with tables measured at its own point, as the base model does after mapping.remap
    const bool moved = R.final_model.x != winner->point.x || R.final_model.ev != winner->point.ev;
    if (c.remap && c.remap_effects && moved) {
      log("remapping the density at the recalibrated point (mapping.remap_effects)");
      R.final_tables = density_tables(run, tkeys, R.final_model);
      R.final_model.mu_prep = preparations(R.final_tables);
    }
  }
  // the point the final model's density tables are measured at (what --predict measures again): its
  // own with a state effect or after a final remap, the winner's line point with mapping.remap_effects,
  // else the base model's
  R.final_tables_model = tables_model;
  if (winner && (winner->e->kind == EffectKind::State || !R.final_tables.empty())) R.final_tables_model = R.final_model;
  else if (winner && winner->point.mu_prep) R.final_tables_model = winner->tables_model;
  R.final_tables_model.mu_prep.reset();
  return R;
}

}  // namespace dem::calib::loop
