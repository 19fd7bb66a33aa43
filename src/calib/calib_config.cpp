// The one table of calibration keys (issue 7): name, default, meaning, and how it is read.
#include "dem/calib/calib_config.hpp"

#include <toml.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "dem/calib/dataset.hpp"
#include "dem/config/key_hints.hpp"
#include "dem/config/toml_text.hpp"
#include "dem/core/error.hpp"

namespace dem::calib {

namespace {

std::string kind_of(const toml::value& v) { return toml::stringize(v.type()); }

double as_num(const toml::value& v, const std::string& key) {
  if (v.is_floating()) return v.as_floating();
  if (v.is_integer()) return static_cast<double>(v.as_integer());
  throw InputError("calibration config: '" + key + "' must be a number, got " + kind_of(v));
}
long as_int(const toml::value& v, const std::string& key) {
  if (v.is_integer()) return static_cast<long>(v.as_integer());
  if (v.is_floating()) {  // a whole number written as a float (2e4) is that integer
    const double x = v.as_floating();
    if (const auto n = integral_value(x)) return *n;
    if (std::isfinite(x) && std::floor(x) == x)
      throw InputError("calibration config: '" + key + "' = " + fmt_number(x) + " is out of range of an integer");
    throw InputError("calibration config: '" + key + "' must be an integer, got " + fmt_number(x) +
                     " (a TOML floating that is not a whole number)");
  }
  throw InputError("calibration config: '" + key + "' must be an integer, got " + kind_of(v));
}
bool as_bool(const toml::value& v, const std::string& key) {
  if (v.is_boolean()) return v.as_boolean();
  throw InputError("calibration config: '" + key + "' must be true or false, got " + kind_of(v));
}
std::string as_str(const toml::value& v, const std::string& key) {
  if (v.is_string()) return v.as_string().str;
  throw InputError("calibration config: '" + key + "' must be a string, got " + kind_of(v));
}
std::vector<double> as_nums(const toml::value& v, const std::string& key) {
  if (!v.is_array()) throw InputError("calibration config: '" + key + "' must be a list of numbers");
  std::vector<double> out;
  for (const auto& e : v.as_array()) out.push_back(as_num(e, key));
  return out;
}
/// A list of rows of numbers (synthesize.tests, synthesize.iso_tests); `shape` names a row in the message.
std::vector<std::vector<double>> as_num_rows(const toml::value& v, const std::string& key, const std::string& shape) {
  if (!v.is_array()) throw InputError("calibration config: '" + key + "' must be a list of " + shape);
  std::vector<std::vector<double>> out;
  for (const auto& r : v.as_array()) out.push_back(as_nums(r, key));
  return out;
}
std::vector<long> as_ints(const toml::value& v, const std::string& key) {
  if (!v.is_array()) throw InputError("calibration config: '" + key + "' must be a list of integers");
  std::vector<long> out;
  for (const auto& e : v.as_array()) out.push_back(as_int(e, key));
  return out;
}
std::vector<std::string> as_strs(const toml::value& v, const std::string& key) {
  if (!v.is_array()) throw InputError("calibration config: '" + key + "' must be a list of strings");
  std::vector<std::string> out;
  for (const auto& e : v.as_array()) out.push_back(as_str(e, key));
  return out;
}
void range(double x, double lo, double hi, const std::string& key, bool lo_ex = false) {
  if (!(lo_ex ? x > lo : x >= lo) || !(x <= hi))
    throw InputError("calibration config: '" + key + "' = " + fmt_number(x) + " is out of range " +
                     (lo_ex ? "(" : "[") + fmt_number(lo) + ", " + fmt_number(hi) + "]");
}
/// Physical range of a stress in kPa, as the solver's kPa keys: (0, 1e5) kPa, with the hint for a
/// value typed in Pa.
constexpr double kMaxStress_kPa = 1e5;
void stress_kPa(double x, const std::string& key) {
  if (!(x > 0) || !(x < kMaxStress_kPa))
    throw InputError("calibration config: '" + key + "' = " + fmt_number(x) + " is out of range (0, " +
                     fmt_number(kMaxStress_kPa) + ") kPa" + pa_in_kpa_hint(x, 0, kMaxStress_kPa));
}

/// One documented key.
struct Key {
  std::string name;  ///< section.key
  std::string def;   ///< default, as TOML
  std::string doc;
  std::function<void(CalibConfig&, const toml::value&)> read;
};

const std::vector<Key>& keys() {
  static const std::vector<Key> k = {
      // ---- data
      {"data.calibrate", "[]", "test ids that calibrate (default: the tests.csv 'role' column, else calibrate_sigma3_kPa, "
                               "else the tests at the median nominal sigma3)",
       [](CalibConfig& c, const toml::value& v) { c.calibrate_tests = as_strs(v, "data.calibrate"); }},
      {"data.validate", "[]", "test ids that validate (default: every other test)",
       [](CalibConfig& c, const toml::value& v) { c.validate_tests = as_strs(v, "data.validate"); }},
      {"data.skip", "[]", "test ids left out entirely",
       [](CalibConfig& c, const toml::value& v) { c.skip_tests = as_strs(v, "data.skip"); }},
      {"data.calibrate_sigma3_kPa", "[]", "calibrate on the tests at these nominal sigma3 [kPa] (+-2 %)",
       [](CalibConfig& c, const toml::value& v) {
         c.calibrate_sigma3_kPa = as_nums(v, "data.calibrate_sigma3_kPa");
         for (double s3 : c.calibrate_sigma3_kPa) stress_kPa(s3, "data.calibrate_sigma3_kPa");
       }},
      // ---- objective
      {"objective.w_q", "1.0", "weight of the normalised RMSE of q/sigma3 (shear tests)",
       [](CalibConfig& c, const toml::value& v) { c.w_q = as_num(v, "objective.w_q"); range(c.w_q, 0, 1e6, "objective.w_q"); }},
      {"objective.w_v", "1.0", "weight of the normalised RMSE of eps_v (shear tests)",
       [](CalibConfig& c, const toml::value& v) { c.w_v = as_num(v, "objective.w_v"); range(c.w_v, 0, 1e6, "objective.w_v"); }},
      {"objective.w_e", "1.0", "weight of the normalised RMSE of eps_v(p) (isotropic tests)",
       [](CalibConfig& c, const toml::value& v) { c.w_e = as_num(v, "objective.w_e"); range(c.w_e, 0, 1e6, "objective.w_e"); }},
      {"objective.eps1_min_pct", "0.25", "first point of the common axial-strain grid [%]",
       [](CalibConfig& c, const toml::value& v) { c.eps1_min_pct = as_num(v, "objective.eps1_min_pct"); range(c.eps1_min_pct, 0, 50, "objective.eps1_min_pct", true); }},
      {"objective.eps1_max_pct", "12.0", "last point of the grid [%] (also how far the DEM shears; capped by each test's data)",
       [](CalibConfig& c, const toml::value& v) { c.eps1_max_pct = as_num(v, "objective.eps1_max_pct"); range(c.eps1_max_pct, 0.5, 50, "objective.eps1_max_pct"); }},
      {"objective.eps1_step_pct", "0.25", "spacing of the axial-strain grid [%]",
       [](CalibConfig& c, const toml::value& v) { c.eps1_step_pct = as_num(v, "objective.eps1_step_pct"); range(c.eps1_step_pct, 0.01, 10, "objective.eps1_step_pct"); }},
      {"objective.iso_points", "12", "points of the log-spaced mean-stress grid of isotropic tests (also the DEM's load steps)",
       [](CalibConfig& c, const toml::value& v) { c.iso_points = static_cast<int>(as_int(v, "objective.iso_points")); range(c.iso_points, 2, 200, "objective.iso_points"); }},
      // ---- mapping
      {"mapping.mu_prep", "[0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 1.0]",
       "preparation friction values (isotropic.mu_ss = mu_rs) of the density table; the first gives the DEM e_min "
       "(frictionless), the last e_max (high friction)",
       [](CalibConfig& c, const toml::value& v) {
         c.mu_prep = as_nums(v, "mapping.mu_prep");
         if (c.mu_prep.size() < 2) throw InputError("calibration config: 'mapping.mu_prep' needs at least 2 values");
         for (std::size_t i = 0; i < c.mu_prep.size(); ++i) {
           range(c.mu_prep[i], 0, 10, "mapping.mu_prep");
           if (i && !(c.mu_prep[i] > c.mu_prep[i - 1])) throw InputError("calibration config: 'mapping.mu_prep' must increase");
         }
       }},
      {"mapping.seeds", "[1]", "sample seeds of the density table (averaged)",
       [](CalibConfig& c, const toml::value& v) { c.mapping_seeds = as_ints(v, "mapping.seeds"); if (c.mapping_seeds.empty()) throw InputError("calibration config: 'mapping.seeds' is empty"); }},
      {"mapping.mu_r_prep", "0.35", "rolling friction during preparation (isotropic.mu_r_*), fixed so the density does "
                                    "not move with a calibrated mu_r",
       [](CalibConfig& c, const toml::value& v) { c.mu_r_prep = as_num(v, "mapping.mu_r_prep"); range(c.mu_r_prep, 0, 10, "mapping.mu_r_prep"); }},
      {"mapping.default_Dr_pct", "70.0", "relative density used for a test whose density cannot be mapped (no Dr0, no "
                                         "e_max/e_min); the report names such tests",
       [](CalibConfig& c, const toml::value& v) { c.default_Dr_pct = as_num(v, "mapping.default_Dr_pct"); range(c.default_Dr_pct, 0, 100, "mapping.default_Dr_pct"); }},
      {"mapping.rate_ref_pct_per_min", "0", "rate mapping: a test with a strain rate (tests.csv strain_rate_*) shears at "
                                            "solver shear.inertial_number x rate / rate_ref; 0 = the slowest rate of the "
                                            "dataset (the DEM keeps the ratio between the tests' rates, not the lab rate)",
       [](CalibConfig& c, const toml::value& v) { c.rate_ref_pct_per_min = as_num(v, "mapping.rate_ref_pct_per_min"); range(c.rate_ref_pct_per_min, 0, 1e6, "mapping.rate_ref_pct_per_min"); }},
      {"mapping.remap", "false", "after the base calibration, measure the density tables again with the calibrated "
                                 "parameters, map every test again and continue the staged calibration "
                                 "(mapping.remap_maxeval evaluations per stage)",
       [](CalibConfig& c, const toml::value& v) { c.remap = as_bool(v, "mapping.remap"); }},
      {"mapping.remap_effects", "true",
       "with mapping.remap: each confirmed candidate effect is a different numerical material, so its joint refit "
       "prepares the samples with density tables measured with the effect on (at the best point of its "
       "Gauss-Newton line); false = every candidate uses the base model's tables",
       [](CalibConfig& c, const toml::value& v) { c.remap_effects = as_bool(v, "mapping.remap_effects"); }},
      {"mapping.remap_maxeval", "6", "BOBYQA evaluations per stage after the remap (0: remap and evaluate only)",
       [](CalibConfig& c, const toml::value& v) { c.remap_maxeval = static_cast<int>(as_int(v, "mapping.remap_maxeval")); range(c.remap_maxeval, 0, 100000, "mapping.remap_maxeval"); }},
      // ---- calibration
      {"calibration.seeds", "[1]", "sample seeds of every calibration evaluation (results averaged per test)",
       [](CalibConfig& c, const toml::value& v) { c.seeds = as_ints(v, "calibration.seeds"); if (c.seeds.empty()) throw InputError("calibration config: 'calibration.seeds' is empty"); }},
      {"calibration.maxeval", "20", "BOBYQA evaluations per stage",
       [](CalibConfig& c, const toml::value& v) { c.maxeval = static_cast<int>(as_int(v, "calibration.maxeval")); range(c.maxeval, 1, 100000, "calibration.maxeval"); }},
      {"calibration.rho_begin", "0.15", "BOBYQA initial trust radius in normalised coordinates (bounds -> [0, 1])",
       [](CalibConfig& c, const toml::value& v) { c.rho_begin = as_num(v, "calibration.rho_begin"); range(c.rho_begin, 0, 0.5, "calibration.rho_begin", true); }},
      {"calibration.rho_end", "0.01", "BOBYQA final trust radius (normalised)",
       [](CalibConfig& c, const toml::value& v) { c.rho_end = as_num(v, "calibration.rho_end"); range(c.rho_end, 0, 0.5, "calibration.rho_end", true); }},
      {"calibration.restart", "true", "a BOBYQA stage that converges (trust radius at rho_end) with 2n+1 or more "
                                       "evaluations of its budget left, after improving on its start, starts again from "
                                       "its best point with a fresh trust radius (every stage: calibration, confirmation, "
                                       "null refit, recalibration)",
       [](CalibConfig& c, const toml::value& v) { c.restart = as_bool(v, "calibration.restart"); }},
      {"calibration.param", "(list)", "[[calibration.param]] key = \"contact.ss.E_star\", lo, hi, log, x0: a free "
                                      "parameter (default for sand: contact.ss.E_star (log), contact.ss.mu, contact.ss.mu_r)",
       nullptr},
      {"calibration.stage", "(list)", "[[calibration.stage]] name, tests = [...] or rubber_pct = [...], params = [...]: "
                                      "staged calibration (default: sand-sand on RC 0, rubber-sand on the lowest and "
                                      "rubber-rubber on the highest rubber content of the calibration tests)",
       nullptr},
      // ---- diagnosis
      {"diagnosis.candidates", "[\"hertz\", \"platen\", \"viscous\", \"stiffening\", \"cohesion\", \"assembly\"]",
       "candidate effects scored by the diagnosis (src/calib/effects.cpp registry: contact, boundary and state effects)",
       [](CalibConfig& c, const toml::value& v) { c.candidates = as_strs(v, "diagnosis.candidates"); }},
      {"diagnosis.noise_seeds", "[2, 3]", "extra sample seeds at the calibrated point: the seed scatter is the noise",
       [](CalibConfig& c, const toml::value& v) { c.noise_seeds = as_ints(v, "diagnosis.noise_seeds"); if (c.noise_seeds.empty()) throw InputError("calibration config: 'diagnosis.noise_seeds' needs at least one seed"); }},
      {"diagnosis.confirm_top", "2", "best-screened candidates confirmed by a short joint recalibration with the solver (switches such as hertz are always confirmed)",
       [](CalibConfig& c, const toml::value& v) { c.confirm_top = static_cast<int>(as_int(v, "diagnosis.confirm_top")); range(c.confirm_top, 1, 20, "diagnosis.confirm_top"); }},
      {"diagnosis.confirm_maxeval", "12", "BOBYQA evaluations of each confirming recalibration (base parameters + the "
                                          "effect's, from the best point of its Gauss-Newton line); the null refit gets the same",
       [](CalibConfig& c, const toml::value& v) { c.confirm_maxeval = static_cast<int>(as_int(v, "diagnosis.confirm_maxeval")); range(c.confirm_maxeval, 1, 100000, "diagnosis.confirm_maxeval"); }},
      {"diagnosis.confirm_null", "true", "refit the base parameters alone with the same confirmation budget and score "
                                         "every candidate against that refit (no credit for extra evaluations alone)",
       [](CalibConfig& c, const toml::value& v) { c.confirm_null = as_bool(v, "diagnosis.confirm_null"); }},
      {"diagnosis.recalibrate_maxeval", "16", "further evaluations continuing the winner's confirming recalibration "
                                              "(0: the confirmed point is the final model)",
       [](CalibConfig& c, const toml::value& v) { c.recalibrate_maxeval = static_cast<int>(as_int(v, "diagnosis.recalibrate_maxeval")); range(c.recalibrate_maxeval, 0, 100000, "diagnosis.recalibrate_maxeval"); }},
      {"diagnosis.recalibrate_method", "\"gauss-newton\"",
       "the winner's recalibration: gauss-newton (derivative-free Gauss-Newton on the residual vector: differences of "
       "diagnosis.fd_rel_step, a line at 0.5/1/2 x the step, trust box calibration.rho_begin; follows a valley between "
       "parameters) or bobyqa (BOBYQA from the confirmed point, radius rho_begin / 4)",
       [](CalibConfig& c, const toml::value& v) {
         c.recalibrate_method = as_str(v, "diagnosis.recalibrate_method");
         if (c.recalibrate_method != "gauss-newton" && c.recalibrate_method != "bobyqa")
           throw InputError("calibration config: 'diagnosis.recalibrate_method' must be gauss-newton or bobyqa");
       }},
      {"diagnosis.criterion", "\"aic\"", "penalty for added parameters: aic (2 per parameter) or bic (ln n_eff per parameter)",
       [](CalibConfig& c, const toml::value& v) {
         c.criterion = as_str(v, "diagnosis.criterion");
         if (c.criterion != "aic" && c.criterion != "bic") throw InputError("calibration config: 'diagnosis.criterion' must be aic or bic");
       }},
      {"diagnosis.min_explained", "0.25", "share of the systematic residual (J_null^2 - J^2) / (J_null^2 - J_noise^2) a "
                                           "winner must explain (0: any gain that beats the noise)",
       [](CalibConfig& c, const toml::value& v) { c.min_explained = as_num(v, "diagnosis.min_explained"); range(c.min_explained, 0, 1, "diagnosis.min_explained"); }},
      {"diagnosis.gate", "\"noise\"",
       "how a candidate passes: noise (the null model's J above the noise-only J, then the whitened penalised gain "
       "over the null refit and diagnosis.min_explained) or paired (its improvement in J over the null model at "
       "the fresh diagnosis.noise_seeds, common random numbers, above its scatter across those seeds: a one-sided "
       "Student t lower bound at diagnosis.gate_confidence; needs two noise seeds or more)",
       [](CalibConfig& c, const toml::value& v) {
         c.gate = as_str(v, "diagnosis.gate");
         if (c.gate != "noise" && c.gate != "paired") throw InputError("calibration config: 'diagnosis.gate' must be noise or paired");
       }},
      {"diagnosis.sizing", "\"fixed\"",
       "\"fixed\": calibration.seeds as given; \"auto\": before calibrating, the loop runs diagnosis.sizing_seeds samples "
       "of every calibration test at the start point, measures the scatter of one sample's peak q/sigma3 and end eps_v, "
       "and sets calibration.seeds to the fewest samples per test whose mean resolves diagnosis.resolve_q_pct and "
       "diagnosis.resolve_epsv_pct (2 sd; the noise seeds follow them); beyond diagnosis.max_samples or "
       "run.max_simulations it stops (exit 2) with the budget that would; a verdict without a winner whose floor at the "
       "calibrated point is above the resolve is 'not resolvable at this budget'",
       [](CalibConfig& c, const toml::value& v) {
         c.sizing = as_str(v, "diagnosis.sizing");
         if (c.sizing != "fixed" && c.sizing != "auto")
           throw InputError("calibration config: 'diagnosis.sizing' = \"" + c.sizing + "\" (valid: \"fixed\", \"auto\")");
       }},
      {"diagnosis.resolve_q_pct", "5.0", "the smallest change of a test's peak q/sigma3 the loop must resolve [% of the peak]",
       [](CalibConfig& c, const toml::value& v) { c.resolve_q_pct = as_num(v, "diagnosis.resolve_q_pct"); range(c.resolve_q_pct, 0, 100, "diagnosis.resolve_q_pct", true); }},
      {"diagnosis.resolve_epsv_pct", "0.2", "the smallest change of a test's eps_v at the end of the strain range the loop must resolve [%]",
       [](CalibConfig& c, const toml::value& v) { c.resolve_v_pct = as_num(v, "diagnosis.resolve_epsv_pct"); range(c.resolve_v_pct, 0, 100, "diagnosis.resolve_epsv_pct", true); }},
      {"diagnosis.sizing_seeds", "3", "samples per calibration test that measure the seed scatter (diagnosis.sizing = \"auto\")",
       [](CalibConfig& c, const toml::value& v) { c.sizing_seeds = static_cast<int>(as_int(v, "diagnosis.sizing_seeds")); range(c.sizing_seeds, 2, 64, "diagnosis.sizing_seeds"); }},
      {"diagnosis.max_samples", "16", "most samples per test diagnosis.sizing = \"auto\" may choose",
       [](CalibConfig& c, const toml::value& v) { c.max_samples = static_cast<int>(as_int(v, "diagnosis.max_samples")); range(c.max_samples, 1, 1024, "diagnosis.max_samples"); }},
      {"diagnosis.gate_confidence", "0.95", "one-sided confidence of the paired gate's lower bound on the improvement",
       [](CalibConfig& c, const toml::value& v) { c.gate_confidence = as_num(v, "diagnosis.gate_confidence"); range(c.gate_confidence, 0.5, 1, "diagnosis.gate_confidence", true); }},
      {"diagnosis.fd_rel_step", "0.05", "finite-difference step of the base parameters (normalised coordinates)",
       [](CalibConfig& c, const toml::value& v) { c.fd_rel_step = as_num(v, "diagnosis.fd_rel_step"); range(c.fd_rel_step, 0, 0.5, "diagnosis.fd_rel_step", true); }},
      // ---- synthesize
      {"synthesize.effect", "\"\"", "effect switched on in the synthetic dataset (registry name; \"\" = none)",
       [](CalibConfig& c, const toml::value& v) { c.syn_effect = as_str(v, "synthesize.effect"); }},
      {"synthesize.values", "{}", "the effect's parameter values, e.g. { \"platen.mu\" = 0.5 } (registry parameter names; default: its probe value x 2)",
       [](CalibConfig& c, const toml::value& v) {
         if (!v.is_table()) throw InputError("calibration config: 'synthesize.values' must be a table");
         for (const auto& [k, x] : v.as_table()) c.syn_values[k] = as_num(x, "synthesize.values." + k);
       }},
      {"synthesize.truth", "{}", "base parameters of the truth, e.g. { \"contact.ss.mu\" = 0.5 } (default: the [solver] values)",
       [](CalibConfig& c, const toml::value& v) {
         if (!v.is_table()) throw InputError("calibration config: 'synthesize.truth' must be a table");
         for (const auto& [k, x] : v.as_table()) c.syn_truth[k] = as_num(x, "synthesize.truth." + k);
       }},
      {"synthesize.tests", "[[50.0, 70.0], [200.0, 70.0]]",
       "synthetic TC tests, rows [sigma3_kPa, Dr_pct] or [sigma3_kPa, Dr_pct, strain_rate_pct_per_min, H_over_D] "
       "(0 in the last two: leave the column out of that row; any nonzero puts the column in the manifest)",
       [](CalibConfig& c, const toml::value& v) {
         c.syn_tests.clear();
         for (auto row : as_num_rows(v, "synthesize.tests", "[sigma3_kPa, Dr_pct]")) {
           if (row.size() != 2 && row.size() != 4)
             throw InputError("calibration config: 'synthesize.tests' rows are [sigma3_kPa, Dr_pct] or "
                              "[sigma3_kPa, Dr_pct, strain_rate_pct_per_min, H_over_D]");
           stress_kPa(row[0], "synthesize.tests sigma3");
           range(row[1], 0, 100, "synthesize.tests Dr");
           if (row.size() == 4) {
             range(row[2], 0, 1e6, "synthesize.tests strain rate");
             if (row[3] != 0) range(row[3], 0.25, 8, "synthesize.tests H/D");
           }
           row.resize(4, 0.0);
           c.syn_tests.push_back(row);
         }
       }},
      {"synthesize.iso_tests", "[]",
       "synthetic isotropic compression tests (ISO), rows [Dr_pct, p1_kPa, p2_kPa, ...]: prepared at p1, then "
       "loaded through the increasing levels; written as p_kPa, void_ratio (noise: noise_v_pct on eps_v)",
       [](CalibConfig& c, const toml::value& v) {
         c.syn_iso_tests.clear();
         for (const auto& row : as_num_rows(v, "synthesize.iso_tests", "[Dr_pct, p1_kPa, p2_kPa, ...]")) {
           if (row.size() < 4)  // the dataset reader needs three points of a curve
             throw InputError("calibration config: 'synthesize.iso_tests' rows are [Dr_pct, p1_kPa, p2_kPa, p3_kPa, ...] (three levels or more)");
           range(row[0], 0, 100, "synthesize.iso_tests Dr");
           for (std::size_t k = 1; k < row.size(); ++k) {
             stress_kPa(row[k], "synthesize.iso_tests p");
             if (k > 1 && !(row[k] > row[k - 1])) throw InputError("calibration config: 'synthesize.iso_tests' levels must increase");
           }
           c.syn_iso_tests.push_back(row);
         }
       }},
      {"synthesize.noise_q", "0.02", "measurement noise std of q/sigma3 (absolute)",
       [](CalibConfig& c, const toml::value& v) { c.syn_noise_q = as_num(v, "synthesize.noise_q"); range(c.syn_noise_q, 0, 10, "synthesize.noise_q"); }},
      {"synthesize.noise_v_pct", "0.05", "measurement noise std of eps_v [%]",
       [](CalibConfig& c, const toml::value& v) { c.syn_noise_v_pct = as_num(v, "synthesize.noise_v_pct"); range(c.syn_noise_v_pct, 0, 10, "synthesize.noise_v_pct"); }},
      {"synthesize.noise_seed", "7", "seed of the measurement noise",
       [](CalibConfig& c, const toml::value& v) { c.syn_seed = as_int(v, "synthesize.noise_seed"); }},
      {"synthesize.specimens", "1",
       "each synthetic test is the mean curve of this many DEM specimens (sample seeds 1000 + noise_seed + j, "
       "none of them a loop seed): a laboratory specimen holds far more grains than a reduced DEM sample, so "
       "its specimen-to-specimen scatter is smaller than one DEM sample's; 1 = one specimen per test",
       [](CalibConfig& c, const toml::value& v) { c.syn_specimens = static_cast<int>(as_int(v, "synthesize.specimens")); range(c.syn_specimens, 1, 64, "synthesize.specimens"); }},
      {"synthesize.eps1_max_pct", "0.0", "axial strain range of the synthetic tests [%] (0 = objective.eps1_max_pct)",
       [](CalibConfig& c, const toml::value& v) { c.syn_eps1_max_pct = as_num(v, "synthesize.eps1_max_pct"); range(c.syn_eps1_max_pct, 0, 50, "synthesize.eps1_max_pct"); }},
      // ---- run
      {"run.ranks_per_sim", "1", "MPI ranks per simulation: MPI_COMM_WORLD is split into size/ranks_per_sim groups, "
                                 "each running one TriaxialTest at a time",
       [](CalibConfig& c, const toml::value& v) { c.ranks_per_sim = static_cast<int>(as_int(v, "run.ranks_per_sim")); range(c.ranks_per_sim, 1, 1e6, "run.ranks_per_sim"); }},
      {"run.max_simulations", "0", "cap on the simulations of a loop with diagnosis.sizing = \"auto\" (its estimate at the "
                                   "chosen samples per test; 0 = no cap)",
       [](CalibConfig& c, const toml::value& v) { c.max_simulations = as_int(v, "run.max_simulations"); range(static_cast<double>(c.max_simulations), 0, 1e12, "run.max_simulations"); }},
      {"run.cache_dir", "\"\"", "simulation cache (results by config hash; rearranged samples): \"\" = $DEM_CALIB_CACHE, "
                                "else $XDG_CACHE_HOME/dem_calibrate, else ~/.cache/dem_calibrate",
       [](CalibConfig& c, const toml::value& v) { c.cache_dir = as_str(v, "run.cache_dir"); }},
      {"run.report_measured", "true", "write the measured curves (on the objective grid) into curves.csv and the figures; "
                                      "false for data that must not be redistributed: curves.csv then has the DEM curves only "
                                      "(no measured and no per-point residual column, which would give the data back) and the "
                                      "figures show the DEM curves only",
       [](CalibConfig& c, const toml::value& v) { c.report_measured = as_bool(v, "run.report_measured"); }},
  };
  return k;
}

FreeParam read_param(const toml::value& t) {
  if (!t.is_table()) throw InputError("calibration config: each [[calibration.param]] must be a table");
  FreeParam p;
  std::set<std::string> seen;
  for (const auto& [name, v] : t.as_table()) {
    seen.insert(name);
    if (name == "key") p.key = as_str(v, "calibration.param.key");
    else if (name == "lo") p.lo = as_num(v, "calibration.param.lo");
    else if (name == "hi") p.hi = as_num(v, "calibration.param.hi");
    else if (name == "log") {
      if (!v.is_boolean()) throw InputError("calibration config: 'calibration.param.log' must be true/false");
      p.log = v.as_boolean();
    } else if (name == "x0") p.x0 = as_num(v, "calibration.param.x0");
    else
      throw InputError("calibration config: unknown key 'calibration.param." + name + "'" +
                       did_you_mean(name, {"key", "lo", "hi", "log", "x0"}) + " (valid: key, lo, hi, log, x0)");
  }
  if (p.key.empty()) throw InputError("calibration config: a [[calibration.param]] has no 'key'");
  if (!seen.count("lo") || !seen.count("hi")) throw InputError("calibration config: parameter '" + p.key + "' needs lo and hi");
  if (!(p.hi > p.lo)) throw InputError("calibration config: parameter '" + p.key + "': hi must exceed lo");
  if (p.log && !(p.lo > 0)) throw InputError("calibration config: parameter '" + p.key + "': log scale needs lo > 0");
  if (p.x0 && !(*p.x0 >= p.lo && *p.x0 <= p.hi))
    throw InputError("calibration config: parameter '" + p.key + "': x0 outside [lo, hi]");
  return p;
}

CalibStage read_stage(const toml::value& t) {
  if (!t.is_table()) throw InputError("calibration config: each [[calibration.stage]] must be a table");
  CalibStage s;
  for (const auto& [name, v] : t.as_table()) {
    if (name == "name") s.name = as_str(v, "calibration.stage.name");
    else if (name == "tests") s.tests = as_strs(v, "calibration.stage.tests");
    else if (name == "rubber_pct") s.rubber_pct = as_nums(v, "calibration.stage.rubber_pct");
    else if (name == "params") s.params = as_strs(v, "calibration.stage.params");
    else
      throw InputError("calibration config: unknown key 'calibration.stage." + name + "'" +
                       did_you_mean(name, {"name", "tests", "rubber_pct", "params"}) +
                       " (valid: name, tests, rubber_pct, params)");
  }
  if (s.params.empty()) throw InputError("calibration config: stage '" + s.name + "' has no params");
  if (s.name.empty()) s.name = "stage";
  return s;
}

}  // namespace

CalibConfig CalibConfig::from_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open calibration config '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_string(ss.str(), path);
}

CalibConfig CalibConfig::from_string(const std::string& text, const std::string& origin) {
  CalibConfig c;
  const toml::value root = parse_toml_text(text, origin);
  for (const auto& [sec, val] : root.as_table()) {
    if (sec == "solver") {
      if (!val.is_table()) throw InputError(origin + ": [solver] must be a table");
      std::ostringstream o;
      o << toml::value(val);
      c.solver_toml = o.str();
      Config::from_string(c.solver_toml, origin + " [solver]");  // checked now: unknown solver keys fail here
      continue;
    }
    if (!val.is_table()) throw InputError(origin + ": top-level key '" + sec + "' is not a section");
    for (const auto& [name, v] : val.as_table()) {
      const std::string key = sec + "." + name;
      if (key == "calibration.param") {
        if (!v.is_array()) throw InputError(origin + ": write [[calibration.param]] blocks");
        for (const auto& e : v.as_array()) c.params.push_back(read_param(e));
        continue;
      }
      if (key == "calibration.stage") {
        if (!v.is_array()) throw InputError(origin + ": write [[calibration.stage]] blocks");
        for (const auto& e : v.as_array()) c.stages.push_back(read_stage(e));
        continue;
      }
      const Key* k = nullptr;
      for (const auto& kk : keys())
        if (kk.name == key && kk.read) k = &kk;
      if (!k) {
        std::string valid;
        std::vector<std::string> known;
        for (const auto& kk : keys()) {
          known.push_back(kk.name);
          if (kk.name.rfind(sec + ".", 0) == 0) valid += (valid.empty() ? "" : ", ") + kk.name;
        }
        std::string hint = did_you_mean(key, known);
        if (valid.empty() && hint.empty()) {  // a mistyped section name
          std::vector<std::string> sections = {"solver"};
          for (const auto& kk : keys()) {
            const std::string ks = kk.name.substr(0, kk.name.find('.'));
            if (std::find(sections.begin(), sections.end(), ks) == sections.end()) sections.push_back(ks);
          }
          if (const auto near = nearest_keys(sec, sections); !near.empty()) hint = "; did you mean [" + near.front() + "]?";
        }
        throw InputError(origin + ": unknown calibration key '" + key + "'" + hint +
                         (valid.empty() ? " (sections: solver, data, objective, mapping, calibration, diagnosis, synthesize, run)"
                                        : " (valid in [" + sec + "]: " + valid + ")"));
      }
      try {
        k->read(c, v);
      } catch (const InputError& e) {
        throw InputError(origin + ": " + e.what());
      }
    }
  }
  if (c.rho_end >= c.rho_begin) throw InputError(origin + ": calibration.rho_end must be below rho_begin");
  if (c.syn_tests.empty()) c.syn_tests = {{50.0, 70.0, 0.0, 0.0}, {200.0, 70.0, 0.0, 0.0}};
  return c;
}

Config CalibConfig::base_solver_config() const {
  Config cfg = solver_toml.empty() ? Config() : Config::from_string(solver_toml, "[solver]");
  cfg.validate();
  return cfg;
}

void CalibConfig::check_test_ids(const Dataset& ds, const std::string& origin) const {
  std::vector<std::string> ids;
  std::string all;
  for (const auto& t : ds.tests) {
    ids.push_back(t.id);
    all += (all.empty() ? "" : ", ") + t.id;
  }
  auto need = [&](const std::vector<std::string>& list, const std::string& where) {
    for (const auto& id : list)
      if (std::find(ids.begin(), ids.end(), id) == ids.end())
        throw InputError(origin + ": " + where + " names test '" + id + "', which the dataset " + ds.folder +
                         " does not have (its tests: " + all + ")" + did_you_mean(id, ids));
  };
  need(calibrate_tests, "[data] calibrate");
  need(validate_tests, "[data] validate");
  need(skip_tests, "[data] skip");
  for (const auto& st : stages) need(st.tests, "[[calibration.stage]] '" + st.name + "' tests");
  for (const auto& id : calibrate_tests)
    if (std::find(validate_tests.begin(), validate_tests.end(), id) != validate_tests.end())
      throw InputError(origin + ": test '" + id + "' is in both [data] calibrate and [data] validate");
  // calibrate_sigma3_kPa decides only without explicit ids and without a 'role' column
  bool any_role = false;
  for (const auto& t : ds.tests) any_role |= !t.role.empty();
  if (calibrate_tests.empty() && !any_role && !calibrate_sigma3_kPa.empty()) {
    bool any = false;
    std::string have;
    for (const auto& t : ds.tests) {
      for (double s3 : calibrate_sigma3_kPa)
        any |= std::fabs(t.sigma3_kPa - s3) <= 0.02 * std::max(std::fabs(t.sigma3_kPa), std::fabs(s3)) + 1e-12;
      const std::string s = fmt_number(t.sigma3_kPa);
      if (have.find(" " + s + ",") == std::string::npos) have += " " + s + ",";
    }
    if (!any) {
      std::string want;
      for (double s3 : calibrate_sigma3_kPa) want += (want.empty() ? "" : ", ") + fmt_number(s3);
      have.pop_back();
      throw InputError(origin + ": [data] calibrate_sigma3_kPa = [" + want +
                       "] selects no test of the dataset " + ds.folder + " (within 2 %); its nominal sigma3 [kPa]:" +
                       have);
    }
  }
}

std::string CalibConfig::resolved_cache_dir() const {
  if (!cache_dir.empty()) return cache_dir;
  if (const char* e = std::getenv("DEM_CALIB_CACHE"); e && *e) return e;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/dem_calibrate";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/dem_calibrate";
  return "/tmp/dem_calibrate_cache";
}

std::string CalibConfig::documentation() {
  std::ostringstream o;
  o << "# dem_calibrate configuration: every key optional. [solver] holds solver keys (dem_triaxial --print-config)\n"
       "# applied to every DEM run of the loop.\n";
  std::string sec;
  for (const auto& k : keys()) {
    const std::string s = k.name.substr(0, k.name.find('.'));
    if (s != sec) {
      o << "\n[" << s << "]\n";
      sec = s;
    }
    o << "# " << k.doc << "\n";
    const std::string n = k.name.substr(k.name.find('.') + 1);
    if (k.read)
      o << n << " = " << k.def << "\n";
    else
      o << "# [[" << k.name << "]] ...\n";
  }
  return o.str();
}

FreeParam default_param(const std::string& key, double x0) {
  FreeParam p;
  p.key = key;
  p.x0 = x0;
  auto ends = [&](const std::string& s) { return key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0; };
  if (ends(".E_star") || ends(".E_sand") || ends(".E_rubber")) {
    p.lo = x0 / 30.0;
    p.hi = x0 * 30.0;
    p.log = true;
  } else if (ends(".mu_r")) {
    p.lo = 0.0;
    p.hi = 1.2;
  } else if (ends(".mu")) {
    p.lo = 0.05;
    p.hi = 1.5;
  } else if (ends(".beta_n") || ends(".beta_s")) {
    p.lo = 0.0;
    p.hi = 0.9;
  } else if (x0 > 0) {
    p.lo = x0 / 10.0;
    p.hi = x0 * 10.0;
    p.log = true;
  } else {
    throw InputError("no default bounds for free parameter '" + key + "' (value " + std::to_string(x0) +
                     "); give them in a [[calibration.param]] block");
  }
  if (!(x0 >= p.lo && x0 <= p.hi)) p.x0 = std::clamp(x0, p.lo, p.hi);
  return p;
}

}  // namespace dem::calib
