#pragma once
// The closed loop's driver class (internal to src/calib/): Loop plans the calibration and
// validation split (loop_plan.cpp) and runs the loop as its list of steps (closed_loop.cpp, one
// file per step) and --identify (identify.cpp); the truth file the synthesizer writes
// (synthesize.cpp) and --identify reads (truth_file.cpp).
#include <set>
#include <string>
#include <vector>

#include "dem/calib/closed_loop.hpp"
#include "dem/calib/calibrator.hpp"
#include "dem/calib/diagnosis.hpp"
#include "loop_core.hpp"
#include "loop_files.hpp"
#include "loop_result.hpp"

namespace dem::calib::loop {

/// The truth file of dem_calibrate --synthesize (what --identify reads back).
struct TruthFile {
  std::string path;
  Model model;              ///< the true parameters with the synthesized effect on (if any)
  std::vector<long> seeds;  ///< the lab specimens' sample seeds
  double sigma_ref_kPa = 0; ///< the reference stress the effect was applied with (0: not recorded)
};

/// Reads a truth file (dem_calibrate --synthesize); `base` checks its solver keys.
TruthFile read_truth_file(const std::string& path, const Config& base);

class Loop : public Core {
 public:
  Loop(const Comm& world, const LoopOptions& o, CalibConfig cc) : Core(world, std::move(cc), o.verbose), o_(o) {
    const Config& b = base_;
    ds_ = read_dataset(o_.data, o_.manifest, DensityPair{b.get_real("sample.density_sand"), b.get_real("sample.density_rubber")});
    plan();
    if (!o_.identify.empty()) {
      truth_ = read_truth_file(o_.identify, base_);
      for (long s : truth_.seeds)
        if (std::find(cc_.seeds.begin(), cc_.seeds.end(), s) != cc_.seeds.end() ||
            std::find(cc_.noise_seeds.begin(), cc_.noise_seeds.end(), s) != cc_.noise_seeds.end())
          throw InputError("--identify: sample seed " + std::to_string(s) + " is both a lab specimen's (" + truth_.path +
                           ") and one of calibration.seeds / diagnosis.noise_seeds");
    }
  }

  int run();

 private:
  void plan();
  std::vector<int> indices(bool cal) const {
    std::vector<int> v;
    for (std::size_t i = 0; i < tests_.size(); ++i)
      if (cal ? tests_[i].cal : tests_[i].val) v.push_back(static_cast<int>(i));
    return v;
  }
  /// Every test's preparation friction from `tables` (a model's own preparations, Model::mu_prep).
  std::shared_ptr<std::vector<double>> preparations(const std::map<TableKey, DensityTable>& tables) const {
    auto mu = std::make_shared<std::vector<double>>();
    for (const auto& t : tests_) {
      bool clamped = false;
      mu->push_back(mu_prep_for(tables, t, clamped));
    }
    return mu;
  }
  /// The starting point: every base parameter at its start value.
  Model start_model() const {
    Model m0;
    for (const auto& p : base_params_) m0.set(p.key, *p.x0);
    return m0;
  }
  /// Staged BOBYQA from `start`; each evaluation runs every stage test at `seeds` ({} = calibration.seeds).
  Model calibrate(SimRunner& run, const Model& start, const std::vector<Resolved>& stages, int maxeval, double rho_begin,
                  Json& trace, const std::vector<long>& seeds = {});
  /// The winner's recalibration by derivative-free Gauss-Newton on the stacked residual
  /// (minimize_gauss_newton): trust box `radius`, differences of diagnosis.fd_rel_step, down to
  /// calibration.rho_end. Its trace goes into `trace` in calibrate()'s format.
  Model refit_gauss_newton(SimRunner& run, const Model& start, const Resolved& stage, int maxeval, double radius,
                           Json& trace);
  /// The stage of an effect's joint refit: the base parameters and the effect's continuous ones on the tests `cal`.
  Resolved joint_stage(const Effect* e, const std::vector<int>& cal) const;
  /// Step 1: the density tables of `tkeys` measured at model `at`, and every test's preparation friction from them.
  void map_density(SimRunner& run, LoopResult& R, const std::set<TableKey>& tkeys, const Model& at);
  /// Step 1b (diagnosis.sizing = auto): the seed scatter at the start point `m0` and the samples
  /// per test it asks for; sets calibration.seeds and the noise seeds (loop_size.cpp). Throws
  /// InputError when the resolve is beyond diagnosis.max_samples or run.max_simulations.
  Sizing size(SimRunner& run, const Model& m0, const std::vector<int>& cal, const std::vector<int>& val);
  /// Before anything runs (diagnosis.sizing = auto): InputError when run.max_simulations cannot pay
  /// for the sizing samples and a loop at the configured calibration.seeds.
  void check_budget(const std::vector<int>& cal, const std::vector<int>& val) const;
  /// The resolving power at the calibrated point, from the screening's samples (loop_size.cpp).
  Sizing floor_at(const Screening& S) const;
  /// Per-test scatter of one sample over the seeds of `evs` (same tests in each).
  std::vector<TestScatter> scatter_of(const std::vector<const Eval*>& evs) const;
  /// The loop's simulations per sample of each test, and those that do not grow with the samples.
  void estimate_simulations(const std::vector<int>& cal, const std::vector<int>& val, long& per_sample,
                            long& fixed) const;
  /// Step 3a: the screening of every candidate at the calibrated point `base` (loop_screen.cpp).
  Screening screen(SimRunner& run, const Model& base, const std::vector<int>& cal) const;
  /// Step 3b: the confirming refits of the best screened candidates and the null refit (loop_confirm.cpp).
  Confirmation confirm(SimRunner& run, const Model& base, Screening& S, const std::vector<int>& cal,
                       const std::vector<int>& val, const std::set<TableKey>& tkeys);
  /// Step 4: the winner (none: the best base model) recalibrated, and the tables its final model prepares with.
  Recalibration recalibrate(SimRunner& run, const Candidate* winner, const Model& base_best, const std::vector<int>& cal,
                            const std::set<TableKey>& tkeys, const Model& tables_model);
  /// Step 5: the start, base and final models on the calibration and the held-out tests.
  void final_errors(SimRunner& run, LoopResult& R) const;
  /// Step 6: report.json, report.md, curves.csv, residuals.csv and the figures (rank 0).
  void write_outputs(const LoopResult& R) const;
  /// Create the (empty) output folder: the same rule for the loop and --identify. Collective.
  void open_output() const;
  /// dem_calibrate --identify: what a synthesized dataset lets the loop identify (closed_loop.hpp).
  int identify();

  LoopOptions o_;
  TruthFile truth_;  ///< --identify only
  Dataset ds_;
  std::vector<TestInfo> tests_;
  std::vector<std::string> notes_;
  std::vector<Resolved> stages_;
  std::vector<FreeParam> base_params_;
  std::vector<const Effect*> candidates_;
  std::vector<std::string> not_applicable_;
  double sigma_ref_ = 100;
};

}  // namespace dem::calib::loop
