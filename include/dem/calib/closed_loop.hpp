#pragma once
/// The closed loop with measured data (issue 7): read a dataset, map each test's state onto a DEM
/// sample, calibrate the base parameters (BOBYQA, staged for mixtures), evaluate, diagnose the
/// residual against the candidate effects, add the winner, recalibrate and report the error before
/// and after on calibration and validation tests. Also the undeclared-effect generator.
///
/// Output folder (written only after every input has been read and checked):
///   report.md          the summary (tables, the ranking of candidates, the mapping, the protocol)
///   report.json        everything behind it (parameters, errors per test, traces, scores, noise)
///   curves.csv         measured and simulated curves of every test and model (long format)
///   residuals.csv      residual per test: bias and RMSE per quantity, with sigma3, Dr, RC
///   *.png              figures (tools/calib_report.py, /usr/bin/python3 + matplotlib)
#include <string>

#include "dem/parallel/comm.hpp"

namespace dem::calib {

struct LoopOptions {
  std::string data;          ///< dataset folder
  std::string manifest;      ///< tests.csv outside the folder ("" = <data>/tests.csv)
  std::string config;        ///< calibration TOML ("" = all defaults)
  std::string out;           ///< output folder
  bool overwrite = false;    ///< allow a non-empty output folder
  bool plot = true;          ///< run the plotting script
  std::string python = "/usr/bin/python3";
  std::string plot_script;   ///< "" = <source>/tools/calib_report.py
  std::string command_line;  ///< recorded in the report
  bool verbose = true;
};

/// The whole loop. Collective over `world`. Returns 0 on success; throws InputError on bad input
/// (before anything is written).
int run_closed_loop(const Comm& world, const LoopOptions& o);

struct SynthOptions {
  std::string config;   ///< calibration TOML with a [synthesize] section
  std::string out;      ///< dataset folder to write (tests.csv + one CSV per test, nothing naming the effect)
  std::string truth;    ///< where the truth (effect, values) goes; "" = <out>.truth.json (OUTSIDE the folder)
  bool overwrite = false;
  std::string command_line;
  bool verbose = true;
};

/// Generate a synthetic "lab" dataset with the solver: one effect on, measurement noise added.
int run_synthesize(const Comm& world, const SynthOptions& o);

}  // namespace dem::calib
