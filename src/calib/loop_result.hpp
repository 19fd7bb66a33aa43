#pragma once
// What the closed loop's steps hand on to each other (internal to src/calib/): the screening at
// the calibrated point, the confirmation with its null refit, the verdict, the recalibration, and
// LoopResult, the one record the report writers (loop_report.hpp) read.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "dem/calib/calibrator.hpp"
#include "dem/calib/diagnosis.hpp"
#include "dem/calib/sizing.hpp"
#include "loop_core.hpp"

namespace dem::calib::loop {

/// One candidate effect through screening (loop_screen.cpp) and confirmation (loop_confirm.cpp).
struct Candidate {
  const Effect* e = nullptr;
  ScreenResult s;
  Separability sep;         ///< what these tests let the loop see of it beyond the base parameters
  bool confirmed = false;
  double J_conf = 0, ssr_conf = 0, dchi2_conf = 0, pen_conf = -1e300;
  double J_line = NAN, step_line = NAN;  ///< best point of the Gauss-Newton line and its step factor
  double J_heldout = NAN;                ///< the confirmed point on the held-out tests (reported only)
  bool from_probe = false;  ///< confirmed without a usable screen (no gain): its line runs at the probe
  bool at_off = false;      ///< its confirmed point has the effect off: a base-model point, never a winner
  Model point;
  PairedGain paired;        ///< diagnosis.gate = paired: its improvement over the null model at the fresh seeds
  std::map<TableKey, DensityTable> tables;  ///< its own density tables (mapping.remap_effects), else empty
  Model tables_model;                       ///< the point they were measured at
};

/// The linearised screening at the calibrated base point (diagnosis.hpp).
struct Screening {
  ParamSpace sp;               ///< the base parameters
  std::vector<double> ub;      ///< the base point in normalised coordinates
  Eval base;                   ///< the base model on the calibration tests at calibration.seeds
  Eval noise_eval;             ///< the base model at diagnosis.noise_seeds
  NoiseModel noise;            ///< seed scatter at the base point (calibration.seeds + diagnosis.noise_seeds)
  double ssr_base = 0;         ///< whitened SSR of the base model
  std::vector<Candidate> cands;      ///< registry order
  std::vector<std::size_t> order;    ///< indices into cands by screen score, best first
};

/// The confirming refits (in Screening::cands) and the null refit they are scored against.
struct Confirmation {
  Model null_model;  ///< the best base model found: the null refit, or the calibrated point
  double J_null = 0, ssr_null = 0, J_null_heldout = NAN;
  Json traces = Json::array();
  std::vector<std::size_t> confirmed;  ///< indices into Screening::cands, in confirmation order
  std::vector<double> J_null_fresh;    ///< diagnosis.gate = paired: the null model's J at each fresh seed
};

/// The diagnosis' answer: the winner (index into Screening::cands, -1 = none) and its sentence.
struct Verdict {
  int winner = -1;
  double J_noise = 0;       ///< the noise-only J: what a model without error scores
  bool beyond_noise = false;  ///< the null model's J lies above it
  std::string text;
};

/// The winner's recalibration and the density tables the final model prepares with.
struct Recalibration {
  Model final_model;
  Json traces = Json::array();
  std::map<TableKey, DensityTable> final_tables;  ///< measured at the recalibrated point (else empty)
  Model final_tables_model;  ///< the point the final model's tables are measured at (what --predict measures again)
};

/// The simulation counts and times of a loop.
struct Runtime {
  long n_run = 0, n_cached = 0;
  double sim_seconds = 0, wall_seconds = 0;
  int groups = 1;
};

/// Everything a loop found, as the report writers read it.
struct LoopResult {
  std::vector<int> cal, val;  ///< calibration and validation tests (indices into the loop's tests)
  Model m0;                   ///< the starting parameters
  std::map<TableKey, DensityTable> tables;        ///< the base model's density tables
  Model tables_model;                             ///< the point they were measured at
  std::map<TableKey, DensityTable> tables_start;  ///< mapping.remap: the tables at the start parameters
  std::vector<double> mu_start;                   ///< mapping.remap: each test's mu_prep at the start parameters
  Json traces = Json::array();                    ///< the staged calibration
  Model base;                                     ///< the calibrated base model
  Sizing sizing;               ///< diagnosis.sizing = auto: the samples per test and why (else not done)
  Sizing floor;                ///< diagnosis.sizing = auto: the resolving power at the calibrated point
  Screening screen;
  Confirmation confirm;
  Verdict verdict;
  Recalibration recal;
  Core::StateTables final_state;  ///< a state-effect winner: the tables its final model prepared with
  std::vector<Model> models;      ///< start, base (best found), final (with a winner)
  std::vector<Eval> ecal, evalv;  ///< models on the calibration and the validation tests
  Runtime runtime;

  const Candidate* winner() const {
    return verdict.winner < 0 ? nullptr : &screen.cands[static_cast<std::size_t>(verdict.winner)];
  }
};

}  // namespace dem::calib::loop
