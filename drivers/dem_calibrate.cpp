// dem_calibrate: the closed loop with measured data (issue 7). Thin: parses arguments, the library
// (include/dem/calib/) does the work.
//
//   mpirun -n 2 dem_calibrate --data FOLDER [--manifest tests.csv] [--config calib.toml] --out DIR
//   mpirun -n 2 dem_calibrate --synthesize --config calib.toml --out DATASET_DIR [--truth FILE]
//   dem_calibrate --print-config          (every calibration key with its default)
//   dem_calibrate --check --data FOLDER [--config calib.toml]
//                                         (read and check a dataset and the config's test ids against
//                                         it, print what it holds)
//   dem_calibrate --version
//   mpirun -n 2 dem_calibrate --data DATASET --config calib.toml --identify TRUTH --out DIR
//                                         (what a synthesized dataset lets the loop identify)
//   mpirun -n 2 dem_calibrate --predict REPORT_DIR --data FOLDER --out DIR
//                                         (a report's final model on another dataset, no calibration)
// Exit codes: 0 done, 2 bad input (nothing written), 3 stopped by a signal (SIGTERM, SIGINT,
// SIGUSR1; finished simulations are cached: the same command continues), 1 any other error.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "dem/calib/calib_config.hpp"
#include "dem/calib/closed_loop.hpp"
#include "dem/calib/dataset.hpp"
#include "dem/calib/sim_runner.hpp"
#include "dem/core/error.hpp"
#include "dem/core/version.hpp"
#include "dem/parallel/comm.hpp"
#include "dem/sim/triaxial_test.hpp"

int main(int argc, char** argv) {
  dem::MpiEnv env(argc, argv);
  const dem::Comm world = dem::Comm::world();
  CLI::App app{"Closed-loop calibration of the DEM model against laboratory tests (issue 7)"};
  dem::calib::LoopOptions lo;
  dem::calib::SynthOptions so;
  bool synthesize = false, print_config = false, check = false, no_plot = false, quiet = false;
  std::string config, out, truth, predict;
  app.add_option("--data", lo.data, "dataset folder (docs/dataset_format.md)");
  app.add_option("--manifest", lo.manifest, "tests.csv to use instead of <data>/tests.csv (may live outside the folder)");
  app.add_option("--config", config, "calibration TOML (dem_calibrate --print-config lists every key)");
  app.add_option("--out", out, "output folder (report) or, with --synthesize, the dataset folder to write");
  app.add_option("--truth", truth, "--synthesize: where the truth goes (default <out>.truth.json, outside the dataset)");
  app.add_flag("--synthesize", synthesize, "generate a synthetic dataset with the solver ([synthesize] section)");
  app.add_flag("--overwrite", lo.overwrite, "allow a non-empty output folder");
  app.add_flag("--no-plot", no_plot, "do not run tools/calib_report.py");
  app.add_option("--python", lo.python, "python with matplotlib for the figures")->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress lines");
  app.add_flag("--print-config", print_config, "print every calibration key with its default and meaning");
  app.add_option("--identify", lo.identify,
                 "truth file of a --synthesize dataset: say whether the loop can identify its effect here "
                 "(identify.md, identify.json in --out) instead of running the loop");
  app.add_option("--predict", predict,
                 "a report folder of dem_calibrate: run its final model (parameters, effect, density mapping) on "
                 "--data and write the error tables and curves to --out, without calibrating");
  app.add_flag("--check", check, "read and check the dataset (and config), print a summary, write nothing");
  app.set_version_flag("--version", std::string("dem_calibrate ") + dem::code_version_string(),
                       "print the code version and exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = world.is_master() ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
    return rc == 0 ? 0 : 2;
  }
  std::string cmd;
  for (int i = 0; i < argc; ++i) cmd += (i ? " " : "") + std::string(argv[i]);
  try {
    if (print_config) {
      if (world.is_master()) std::cout << dem::calib::CalibConfig::documentation();
      return 0;
    }
    if (synthesize) {
      if (out.empty()) throw dem::InputError("--synthesize needs --out (the dataset folder to write)");
      so.config = config;
      so.out = out;
      so.truth = truth;
      so.overwrite = lo.overwrite;
      so.command_line = cmd;
      so.verbose = !quiet;
      return dem::calib::run_synthesize(world, so);
    }
    if (lo.data.empty()) throw dem::InputError("--data FOLDER is required (or --synthesize / --print-config)");
    if (check) {
      const dem::calib::CalibConfig cc = config.empty() ? dem::calib::CalibConfig() : dem::calib::CalibConfig::from_file(config);
      const dem::Config base = cc.base_solver_config();
      const dem::calib::Dataset ds = dem::calib::read_dataset(
          lo.data, lo.manifest, {base.get_real("sample.density_sand"), base.get_real("sample.density_rubber")});
      cc.check_test_ids(ds, config);  // what the run would refuse: ids the dataset does not have
      if (world.is_master()) {
        std::printf("%s: %zu tests, fingerprint %s\n", ds.folder.c_str(), ds.tests.size(), ds.fingerprint().c_str());
        for (const auto& t : ds.tests) {
          const auto dr = ds.relative_density_pct(t);
          std::string extra;
          if (t.strain_rate_pct_per_min) extra += "  rate " + std::to_string(*t.strain_rate_pct_per_min) + " %/min";
          if (t.h_over_d) extra += "  H/D " + std::to_string(*t.h_over_d);
          std::printf("  %-12s %-3s sigma3 %7.1f kPa  Dr %s  RC %5.1f %%  %zu points%s\n", t.id.c_str(),
                      dem::calib::to_string(t.type), t.sigma3_kPa, dr ? (std::to_string(*dr).substr(0, 5) + " %").c_str() : "?",
                      t.rubber_pct, t.is_shear() ? t.eps1_pct.size() : t.p_kPa.size(), extra.c_str());
        }
        for (const auto& n : ds.notes) std::printf("note: %s\n", n.c_str());
      }
      return 0;
    }
    if (out.empty()) throw dem::InputError("--out DIR is required");
    if (!predict.empty()) {
      if (!config.empty()) throw dem::InputError("--predict takes the calibration config from the report; drop --config");
      dem::calib::PredictOptions po;
      po.report = predict;
      po.data = lo.data;
      po.manifest = lo.manifest;
      po.out = out;
      po.overwrite = lo.overwrite;
      po.plot = !no_plot;
      po.python = lo.python;
      po.command_line = cmd;
      po.verbose = !quiet;
      return dem::calib::run_predict(world, po);
    }
    lo.config = config;
    lo.out = out;
    lo.plot = !no_plot;
    lo.command_line = cmd;
    lo.verbose = !quiet;
    return dem::calib::run_closed_loop(world, lo);
  } catch (const dem::InputError& e) {
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    return 2;
  } catch (const dem::calib::Interrupted& e) {  // a halt signal: the cache keeps what finished
    if (world.is_master()) std::fprintf(stderr, "\nstopped: %s\n", e.what());
    return dem::kExitHalted;
  } catch (const dem::StorageError& e) {  // the cache keeps what finished; nothing is cached as failed
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    std::fflush(stderr);
    std::_Exit(dem::kExitStorage);  // (no MPI_Finalize: HDF5's shutdown would close a failed file again)
  } catch (const std::exception& e) {
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    return 1;
  }
}
