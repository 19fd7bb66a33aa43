// dem_triaxial: the true triaxial test of docs/physics.md §5 (generation, rearrangement, isotropic
// compression, constant-b shearing). Thin: parses arguments, the library does the work.
//
//   mpirun -n 2 dem_triaxial config.toml [--set shear.b=0.4 ...] [--restart auto] [--overwrite]
//   dem_triaxial config.toml --stop-after isotropic        # prepare: writes <output.dir>/sample.h5
//   dem_triaxial config.toml --from-sample DIR/sample.h5   # shear from a prepared sample
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <thread>

#include "dem/config/config.hpp"
#include "dem/core/error.hpp"
#include "dem/core/version.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/folder_lock.hpp"
#include "dem/parallel/comm.hpp"
#include "dem/sim/preparation.hpp"
#include "dem/sim/triaxial_test.hpp"

int main(int argc, char** argv) {
  // From the first instant: a halt signal (a batch system's time limit, run_one.sh passing one on)
  // that arrives while the run reads its checkpoint or makes its sample is recorded, and the run
  // halts with a checkpoint at its first step, instead of the signal ending the process.
  dem::install_halt_signal_handlers();
  dem::MpiEnv env(argc, argv);
  dem::install_halt_signal_handlers();
  const dem::Comm world = dem::Comm::world();
  CLI::App app{"True triaxial DEM test of sand-rubber mixtures (rolling-resistance linear contacts, servo walls)"};
  std::string config_path;
  std::vector<std::string> sets;
  dem::RunOptions opt;
  bool print_config = false, print_preparation = false;
  app.add_option("config", config_path, "TOML config (every key optional; --print-config lists them)");
  app.add_option("--set", sets, "override a key: --set section.key=value (repeatable)");
  app.add_option("--restart", opt.restart, "continue from a checkpoint file, or 'auto' = the newest in output.dir");
  app.add_flag("--overwrite", opt.overwrite, "allow an output folder that already holds results");
  app.add_flag("--quiet", opt.quiet, "no progress output");
  app.add_option("--stop-after", opt.stop_after,
                 "end after a stage, with a checkpoint of the state and <output.dir>/sample.h5 (after isotropic: a "
                 "prepared sample for --from-sample); status 'stopped after ...'")
      ->check(CLI::IsMember({"rearrange", "isotropic"}));
  app.add_option("--from-sample", opt.from_sample,
                 "start the shearing stage from a prepared sample (the sample.h5 of a --stop-after isotropic run); "
                 "every preparation key must equal the config's (--print-preparation lists them)");
  app.add_flag("--print-preparation", print_preparation,
               "check the config, then print its preparation keys and their hash (configs with one hash share a "
               "prepared sample), then exit");
  app.set_version_flag("--version", std::string("dem_triaxial ") + dem::code_version_string());
  app.add_option("--halt-after-steps", opt.halt_after_steps,
                 "checkpoint and stop (exit code 3) when the step count of the test (it carries over restarts) "
                 "reaches this");
  std::string inject;
  app.add_option("--inject-fault", inject,
                 "test hook: KIND@STEP damages the state before that step (nan_velocity, kick, wall_through, "
                 "nan_wall; docs/reliability.md)");
  app.add_flag("--print-config", print_config, "print every config key with its default and documentation, then exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = world.is_master() ? app.exit(e) : (e.get_exit_code() == 0 ? 0 : 2);
    return rc == 0 ? 0 : 2;
  }
  if (!inject.empty()) {
    const auto at = inject.find('@');
    try {
      if (at == std::string::npos) throw std::invalid_argument("no @");
      opt.inject_fault = inject.substr(0, at);
      opt.inject_step = std::stol(inject.substr(at + 1));
    } catch (const std::exception&) {
      if (world.is_master()) std::fprintf(stderr, "error: --inject-fault '%s': expected KIND@STEP\n", inject.c_str());
      return 2;
    }
  }
  try {
    dem::Config cfg;
    if (!opt.restart.empty() && opt.restart != "auto") {
      cfg = dem::Config::from_string(dem::read_checkpoint(opt.restart).meta.config_toml, opt.restart + " (config)");
    } else if (!config_path.empty()) {
      cfg = dem::Config::from_file(config_path);
    }
    if (opt.restart == "auto") {
      // continue with the config stored in the newest checkpoint of the output folder, if any
      dem::Config probe = cfg;
      for (const auto& s : sets) probe.set_override(s);
      // (a newer checkpoint that fails its checks is named and the previous one used)
      // the folder's owner first: nothing is read there while another solver writes it
      dem::hold_folder_lock(world, probe.get_string("output.dir"), dem::kFolderLockWaitS, opt.quiet);
      std::string text;
      const std::string ck = dem::latest_good_checkpoint(world, probe.get_string("output.dir") + "/checkpoints", &text,
                                                         &opt.unusable_checkpoints);
      opt.auto_resolved = true;
      opt.auto_checkpoint = ck;
      if (!ck.empty()) cfg = dem::Config::from_string(text, ck + " (config)");
    }
    for (const auto& s : sets) cfg.set_override(s);
    cfg.validate();  // also before printing: --print-config is how the sweep tools check a config
    if (print_config) {
      if (world.is_master()) std::cout << cfg.to_toml(true);
      return 0;
    }
    if (print_preparation) {
      const dem::PreparationFingerprint f = dem::preparation_fingerprint(cfg);
      if (world.is_master()) std::cout << "preparation_key = \"" << f.hash << "\"\n" << f.text;
      return 0;
    }
    if (!opt.from_sample.empty() && !opt.stop_after.empty())
      throw dem::InputError("--from-sample starts the shearing stage; --stop-after " + opt.stop_after +
                            " names a stage before it");
    if (!opt.from_sample.empty() && !opt.restart.empty() && opt.restart != "auto")
      throw dem::InputError("--from-sample and --restart " + opt.restart +
                            ": give one (--restart auto --from-sample FILE continues the folder's own checkpoint, "
                            "else shears from FILE)");
    if (!opt.stop_after.empty()) opt.checkpoint_at_stop = true;
    dem::TriaxialTest test(world, cfg, opt);  // collective: its errors are raised on every rank
    try {
      return test.run();
    } catch (const dem::FaultError& e) {
      // diagnosed on every rank at once: report on rank 0 and end cleanly
      if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
      std::fflush(stderr);
      return dem::kExitFault;
    } catch (const dem::StorageError& e) {
      if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
      std::fflush(stdout);
      std::fflush(stderr);
      // No MPI_Finalize: it shuts HDF5 down, which would close the file whose writes failed (left
      // open on purpose, h5_parallel.cpp) and crash or hang; the other ranks may still be inside a
      // collective call.
      if (world.size() == 1) std::_Exit(dem::kExitStorage);
      world.abort(dem::kExitStorage);
    } catch (const std::exception& e) {
      // During the run an error can be raised on one rank only (rank 0 writes the output files):
      // the others would wait in their next collective forever, so end them all.
      if (world.size() == 1) throw;
      const int code = dynamic_cast<const dem::InputError*>(&e) ? 2 : 1;
      if (!world.is_master()) std::this_thread::sleep_for(std::chrono::seconds(1));  // let rank 0 report first
      std::fprintf(stderr, "\nerror%s: %s\n", world.is_master() ? "" : (" on rank " + std::to_string(world.rank())).c_str(),
                   e.what());
      std::fflush(stderr);
      world.abort(code);
    }
  } catch (const dem::InputError& e) {
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    return 2;
  } catch (const dem::BusyError& e) {
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    return dem::kExitBusy;
  } catch (const std::exception& e) {
    if (world.is_master()) std::fprintf(stderr, "\nerror: %s\n", e.what());
    return 1;
  }
}
