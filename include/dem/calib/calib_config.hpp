#pragma once
/// The calibration configuration (issue 7): ONE TOML file, every key with its default and meaning
/// in one table (src/calib/calib_config.cpp; `dem_calibrate --print-config` prints it, and
/// docs/config_reference.md lists it). Unknown keys and out-of-range values are rejected naming the key.
///
///   [solver]        solver keys applied to every DEM run of the loop (reduced samples, rates, ...),
///                   written as in a dem_triaxial config ([solver.sample] scale = 0.3, ...)
///   [data]          which tests calibrate and which validate
///   [objective]     weights and grids of the error measure
///   [mapping]       the lab-state -> DEM-state mapping (preparation friction table)
///   [calibration]   seeds, optimiser budget, free parameters and stages
///   [diagnosis]     candidate effects, noise seeds, confirmation budget, criterion
///   [synthesize]    the undeclared-effect generator (`dem_calibrate --synthesize`)
///   [run]           ranks per simulation, cache folder
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dem/config/config.hpp"

namespace dem::calib {

/// One free parameter of a calibration: a solver config key (or an effect's), its bounds and scale.
struct FreeParam {
  std::string key;
  double lo = 0, hi = 1;
  bool log = false;              ///< optimise log(x) (moduli)
  std::optional<double> x0;      ///< start (default: the base config's value)
};

/// One stage of a staged calibration (the paper's strategy for mixtures): its tests and parameters.
struct CalibStage {
  std::string name;
  std::vector<std::string> tests;        ///< test ids; empty: by rubber content
  std::vector<double> rubber_pct;        ///< select calibration tests with these rubber contents (by mass, +-0.5)
  std::vector<std::string> params;       ///< keys of [calibration.param] entries (or defaults for known keys)
};

struct Dataset;

struct CalibConfig {
  // [solver]
  std::string solver_toml;   ///< the [solver] table as TOML text (applied on top of the solver defaults)
  // [data]
  std::vector<std::string> calibrate_tests, validate_tests, skip_tests;
  std::vector<double> calibrate_sigma3_kPa;
  // [objective]
  double w_q = 1.0, w_v = 1.0, w_e = 1.0;
  double eps1_min_pct = 0.25, eps1_max_pct = 12.0, eps1_step_pct = 0.25;
  int iso_points = 12;
  // [mapping]
  std::vector<double> mu_prep = {0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 1.0};
  std::vector<long> mapping_seeds = {1};
  double mu_r_prep = 0.35;
  double default_Dr_pct = 70.0;
  double rate_ref_pct_per_min = 0; ///< rate of the config's shear.inertial_number (0: the dataset's slowest)
  bool remap = false;              ///< measure the tables again at the calibrated point and continue
  int remap_maxeval = 6;           ///< evaluations per stage after the remap
  bool remap_effects = true;       ///< (with remap) each confirmed candidate prepares with its own tables
  // [calibration]
  std::vector<long> seeds = {1};
  int maxeval = 20;
  double rho_begin = 0.15, rho_end = 0.01;
  bool restart = true;             ///< a BOBYQA that converges early starts again from its best point
  std::vector<FreeParam> params;   ///< explicit [[calibration.param]] entries
  std::vector<CalibStage> stages;  ///< explicit [[calibration.stage]] entries (default: automatic)
  // [diagnosis]
  std::vector<std::string> candidates = {"hertz", "platen", "viscous", "stiffening", "cohesion", "assembly"};
  std::vector<long> noise_seeds = {2, 3};
  int confirm_top = 2;
  int confirm_maxeval = 12;        ///< BOBYQA evaluations of each confirming joint recalibration
  bool confirm_null = true;        ///< the base model alone gets the same refit; candidates are scored against it
  int recalibrate_maxeval = 16;    ///< further evaluations continuing the winner's confirmation (0: none)
  std::string recalibrate_method = "gauss-newton";  ///< the winner's recalibration: gauss-newton | bobyqa
  std::string criterion = "aic";
  /// A winner must explain at least this share of the systematic residual, (J_null^2 - J^2) /
  /// (J_null^2 - J_noise^2): an effect that buys a few per cent of a misfit it does not explain is
  /// not "the effect the model lacks".
  double min_explained = 0.25;
  /// The gate a candidate must pass to be added: "noise" (the null model's J above the noise-only J,
  /// then the whitened, penalised gain over the null refit, diagnosis.min_explained) or "paired"
  /// (its improvement in J over the null model at the fresh diagnosis.noise_seeds, with common
  /// random numbers, beyond the scatter of that improvement across those seeds).
  std::string gate = "noise";
  double gate_confidence = 0.95;   ///< one-sided confidence of the paired gate's lower bound
  double fd_rel_step = 0.05;       ///< relative step of the base-parameter finite differences (normalised coords)
  /// "fixed": calibration.seeds as given; "auto": the loop measures its seed scatter at the start
  /// point and chooses the samples per test that resolve diagnosis.resolve_* (sizing.hpp).
  std::string sizing = "fixed";
  double resolve_q_pct = 5.0;      ///< smallest change of the peak q/sigma3 to resolve [% of it]
  double resolve_v_pct = 0.2;      ///< smallest change of eps_v at the end of the range to resolve [%]
  int sizing_seeds = 3;            ///< samples per calibration test that measure the scatter
  int max_samples = 16;            ///< most samples per test the sizing may choose
  // [synthesize]
  std::string syn_effect;                       ///< effect switched on in the synthetic data
  std::map<std::string, double> syn_values;     ///< its parameter values (default: the registry's probe x 2)
  std::vector<std::vector<double>> syn_tests;   ///< rows [sigma3_kPa, Dr_pct, rate_pct_per_min, H_over_D] (TC; 0 = not given)
  std::vector<std::vector<double>> syn_iso_tests;  ///< rows [Dr_pct, p1_kPa, p2_kPa, ...] (ISO tests, after the TC ones)
  double syn_noise_q = 0.02;     ///< noise std of q/sigma3 (absolute)
  double syn_noise_v_pct = 0.05; ///< noise std of eps_v [%]
  long syn_seed = 7;             ///< noise seed (the DEM samples use [calibration] seeds)
  int syn_specimens = 1;         ///< each "lab" curve is the mean of this many DEM specimens (seeds 1000 + noise_seed + j)
  double syn_eps1_max_pct = 0;   ///< strain range of the synthetic tests (0: objective.eps1_max_pct)
  std::map<std::string, double> syn_truth;      ///< base parameters of the "truth" (default: base config)
  // [run]
  int ranks_per_sim = 1;
  long max_simulations = 0;  ///< cap on the loop's simulations for diagnosis.sizing = auto (0: none)
  std::string cache_dir;     ///< "" = $DEM_CALIB_CACHE, else $XDG_CACHE_HOME/dem_calibrate, else ~/.cache/dem_calibrate
  bool report_measured = true;  ///< measured curves in curves.csv / figures (false: DEM curves only, for unlicensed data)

  /// Read a file (every key optional). Throws InputError naming the key.
  static CalibConfig from_file(const std::string& path);
  static CalibConfig from_string(const std::string& text, const std::string& origin = "<string>");
  /// The base solver config: solver defaults + [solver] (validated).
  Config base_solver_config() const;
  /// The test ids this config names ([data] calibrate, validate, skip; [[calibration.stage]] tests)
  /// against a dataset: an id the dataset does not have, an id both calibrating and validating, or a
  /// [data] calibrate_sigma3_kPa that selects no test is an InputError naming the key, the id (with
  /// the nearest ids as "did you mean") and what the dataset has. dem_calibrate --check runs it.
  /// `origin` (the config file) begins the message.
  void check_test_ids(const Dataset& ds, const std::string& origin = "calibration config") const;
  /// The resolved cache folder.
  std::string resolved_cache_dir() const;
  /// Every key with its default and meaning, as commented TOML.
  static std::string documentation();
};

/// Default bounds for a solver key used as a free parameter (E_star: x0/30..x0*30 log; mu 0.05..1.5;
/// mu_r 0..1.2; beta 0..0.9; anything else: x0/10..x0*10 log for positive x0).
FreeParam default_param(const std::string& key, double x0);

}  // namespace dem::calib
