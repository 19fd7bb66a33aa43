// How a TriaxialTest gets its first state: a new sample (generation), a checkpoint of its own run
// (restart), or a prepared sample that another run compressed (--from-sample: the shearing stage
// starts from it).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numbers>

#include "dem/core/error.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/folder_lock.hpp"
#include "dem/io/h5.hpp"
#include "dem/io/storage.hpp"
#include "dem/particles/sample_generator.hpp"
#include "dem/sim/preparation.hpp"
#include "dem/sim/triaxial_test.hpp"

namespace dem {

namespace fs = std::filesystem;

namespace {

/// Solid volume of the particles at full size [m^3], summed in id order with one formula: a new
/// run (particles in generation order) and a restart (in checkpoint order, which depends on the
/// ranks) must get the same bits, or the porosity column would differ after a restart.
double solid_volume(const std::vector<Simulation::InitialParticle>& parts) {
  std::vector<std::pair<ParticleId, double>> r;
  r.reserve(parts.size());
  for (const auto& p : parts) r.emplace_back(p.id, p.radius0);
  std::sort(r.begin(), r.end());
  double v = 0;
  for (const auto& [id, R] : r) v += 4.0 / 3.0 * std::numbers::pi * R * R * R;
  return v;
}

/// The stage that follows a finished one.
std::string next_stage(const std::string& stage) {
  const std::string n = stage_after(stage);
  if (n.empty()) throw InputError("checkpoint: the '" + stage + "' stage is marked done, but no stage follows it");
  return n;
}

}  // namespace

bool TriaxialTest::holds_results(const std::string& dir) {
  if (!fs::is_directory(dir)) return false;
  return fs::exists(dir + "/results.h5") || fs::exists(dir + "/timeseries.csv") ||
         (fs::is_directory(dir + "/checkpoints") && !fs::is_empty(dir + "/checkpoints"));
}

TriaxialTest::TriaxialTest(const Comm& comm, Config cfg, RunOptions opt)
    : comm_(comm), cfg_(std::move(cfg)), opt_(std::move(opt)) {
  cfg_.validate();
  dir_ = cfg_.get_string("output.dir");
  lock_output_folder();
  const Psd sand(cfg_.get_table("sample.sand_psd"), "sample.sand_psd");
  d50_ = sand.quantile(0.5);
  rho_sand_ = cfg_.get_real("sample.density_sand");
  placement_ = cfg_.get_real("sample.placement_radius_factor");
  cadence_.check_every = 100;
  cadence_.output_every = cfg_.get_int("output.interval_steps");
  std::string path = opt_.restart;
  if (path == "auto")  // "": nothing to resume
    path = opt_.auto_resolved ? opt_.auto_checkpoint : latest_checkpoint(dir_ + "/checkpoints");
  if (!path.empty()) {
    setup_restart(path);
  } else if (!opt_.from_sample.empty()) {
    setup_from_sample(opt_.from_sample);
  } else {
    setup_new();
  }
}

TriaxialTest::~TriaxialTest() {
  if (comm_.is_master()) release_folder_lock(dir_);
}

void TriaxialTest::lock_output_folder() { hold_folder_lock(comm_, dir_, kFolderLockWaitS, opt_.quiet); }

void TriaxialTest::prepare_output_folder() {
  // Refuse to overwrite results unless asked (issue 4 bad input); decided on rank 0. Called once
  // the input is known to be good, so that a run failing on its input leaves the folder as it was.
  std::string err;
  if (comm_.is_master() && holds_results(dir_) && !opt_.overwrite) {
    if (opt_.restart == "auto") {
      std::string why = dir_ + "/checkpoints has none";
      if (!opt_.unusable_checkpoints.empty()) {
        why = "its checkpoints cannot be used:";
        for (const auto& [p, reason] : opt_.unusable_checkpoints) why += " " + p + " (" + reason + ")";
      }
      err = "output folder '" + dir_ + "' already holds results but no checkpoint to continue from (" + why +
            "): --restart auto starts it again from scratch only with --overwrite; or choose another output.dir";
    }
    else
      err = "output folder '" + dir_ + "' already holds results; pass --overwrite or choose another output.dir (or "
            "--restart auto to continue it)";
  }
  comm_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
}

void TriaxialTest::clear_output_folder() {
  make_output_folders(true);
}

void TriaxialTest::make_output_folders(bool clear) {
  std::string err;
  if (comm_.is_master()) {
    try {
      if (clear && (holds_results(dir_) || fs::exists(dir_ + "/sample.h5"))) {
        for (const char* p : {"results.h5", "timeseries.csv", "snapshots.xdmf", "sample.h5", "timing.csv"})
          fs::remove(dir_ + "/" + p);
        fs::remove_all(dir_ + "/snapshots");
        fs::remove_all(dir_ + "/checkpoints");
      }
      fs::create_directories(dir_ + "/snapshots");
      fs::create_directories(dir_ + "/checkpoints");
      // what a killed writer left: never read, and it may fill the device
      remove_temporaries(dir_);
      for (const auto& [p, reason] : opt_.unusable_checkpoints) {
        std::error_code ec;
        if (!fs::exists(p, ec)) continue;
        fs::rename(p, p + ".corrupt", ec);
        if (!opt_.quiet || ec) {
          std::fprintf(stderr, "[dem] the unusable checkpoint %s is %s\n", p.c_str(),
                       ec ? ("left in place (cannot rename it: " + ec.message() + ")").c_str()
                          : ("kept as " + p + ".corrupt (never read again)").c_str());
          std::fflush(stderr);
        }
      }
    } catch (const std::exception& e) {
      err = "cannot prepare output folder '" + dir_ + "': " + e.what() +
            "; output.dir must name a folder that can be created and written";
    }
  }
  comm_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
  lock_output_folder();  // (a folder made just now)
}

SimSettings TriaxialTest::sim_settings(double dt) const {
  SimSettings s;
  s.skin = cfg_.get_real("neighbor.skin_rel") * d50_;
  s.local_damping = cfg_.get_real("integration.local_damping");
  s.table = ContactTable::from_config(cfg_);
  s.wall_params = wall_params_from_config(cfg_);
  s.decomposition = cfg_.get_string("decomposition.method");
  s.imbalance_threshold = cfg_.get_real("decomposition.imbalance_threshold");
  s.check_every = static_cast<int>(cfg_.get_int("decomposition.check_every"));
  s.overlap_report_frac = cfg_.get_real("faults.overlap_report_frac");
  s.health = health_settings_from_config(cfg_);
  s.dt = dt;
  return s;
}

void TriaxialTest::setup_new() {
  prepare_output_folder();
  // ---- generation (docs/physics.md §5.1): the same sample on every rank; each keeps what it owns
  const SampleSpec spec = SampleSpec::from_config(cfg_);
  const Sample smp = generate_sample(spec);
  clear_output_folder();

  const double dscale = cfg_.get_real("sample.density_scaling");
  std::vector<Simulation::InitialParticle> parts;
  parts.reserve(smp.particles.size());
  for (const auto& g : smp.particles) {
    Simulation::InitialParticle p;
    p.id = g.id;
    p.mat = g.mat;
    p.radius0 = g.radius;
    const double rho = (g.mat == Material::Sand ? spec.rho_sand : spec.rho_rubber) * dscale;
    p.mass = sphere_mass(rho, g.radius);
    p.inertia = sphere_inertia(p.mass, g.radius);
    p.x = g.x;
    p.v = p.w = Vec3::Zero();
    parts.push_back(p);
  }
  n_particles_ = static_cast<long>(parts.size());
  solid_volume_full_ = solid_volume(parts);
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] sample: %s\n", smp.describe().c_str());
    std::printf("[dem] box %.2f x %.2f x %.2f mm, generation porosity %.3f%s\n", spec.box.size()[0] * 1e3,
                spec.box.size()[1] * 1e3, spec.box.size()[2] * 1e3, spec.porosity,
                spec.scale != 1.0 ? ("; REDUCED SAMPLE: box scaled by " + std::to_string(spec.scale) +
                                     " (same aspect ratio and PSD)").c_str()
                                  : "");
    if (dscale != 1.0) std::printf("[dem] DENSITY SCALING ON: particle masses x %g\n", dscale);
    std::fflush(stdout);
  }
  const SimSettings s = sim_settings(1.0);
  sim_ = std::make_unique<Simulation>(comm_, s);
  sim_->initialize(parts, Walls::from_box(spec.box), placement_);
  const double dt_fixed = cfg_.get_real("integration.dt_fixed");
  const double dt = dt_fixed > 0 ? dt_fixed
                                 : stable_time_step(comm_, sim_->particles(), s.table,
                                                    cfg_.get_real("integration.dt_safety"));
  sim_->set_dt(dt);
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] dt = %.4g s (%s), skin = %.4g mm, %d rank(s), decomposition %s\n", dt,
                dt_fixed > 0 ? "fixed" : "docs/physics.md §3.2 rule", s.skin * 1e3, comm_.size(), s.decomposition.c_str());
    std::fflush(stdout);
  }
  enter_stage("rearrange");
}

void TriaxialTest::load_state(CheckpointData& d) {
  const SimSettings s = sim_settings(d.meta.dt);
  sim_ = std::make_unique<Simulation>(comm_, s);
  Walls w;
  w.pos = d.meta.wall_pos;
  w.vel = d.meta.wall_vel;
  n_particles_ = static_cast<long>(d.particles.size());
  solid_volume_full_ = solid_volume(d.particles);
  sim_->initialize(d.particles, w, d.meta.growth);
  if (opt_.restart_new_parameters) {
    // the state of the checkpoint under this config's parameters: the time step follows them (docs/physics.md §3)
    const double dt_fixed = cfg_.get_real("integration.dt_fixed");
    sim_->set_dt(dt_fixed > 0 ? dt_fixed
                              : stable_time_step(comm_, sim_->particles(), s.table, cfg_.get_real("integration.dt_safety")));
  }
  sim_->install_history(std::move(d.pairs), std::move(d.walls));  // d keeps no copy
  sim_->set_clock(d.meta.step, d.meta.time);
  sim_->set_ke_reference(d.meta.ke_reference);
  series_ = d.series;
}

void TriaxialTest::setup_restart(const std::string& path) {
  CheckpointData d = read_checkpoint(path);
  // the folders of the output (a checkpoint may have been copied into a new output.dir alone)
  std::string err;
  if (comm_.is_master() && !opt_.overwrite && holds_results(dir_)) {
    // continuing a run in its own folder is fine; writing over another run's results is not
    std::error_code ec;
    const fs::path own = fs::weakly_canonical(fs::path(dir_) / "checkpoints", ec);
    const fs::path from = fs::weakly_canonical(fs::path(path), ec).parent_path();
    if (own != from)
      err = "output folder '" + dir_ + "' already holds results of another run; restarting from '" + path +
            "' would overwrite them: pass --overwrite or choose another output.dir";
  }
  comm_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
  make_output_folders(false);
  const std::size_t n_contacts = d.pairs.size();
  load_state(d);
  // rebuild the snapshot index from the files
  if (comm_.is_master() && fs::is_directory(dir_ + "/snapshots")) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(dir_ + "/snapshots"))
      if (e.path().extension() == ".h5") files.push_back(e.path().filename().string());
    std::sort(files.begin(), files.end());
    for (const auto& fn : files) {
      try {
        const SnapshotInfo si = read_snapshot_info(dir_, "snapshots/" + fn);
        if (si.step > d.meta.step) continue;  // written after the checkpoint: will be rewritten
        snapshots_.push_back(si);
      } catch (const std::exception&) {
      }
    }
  }
  // the stage and its controller state. A checkpoint of a finished stage continues with the next
  // stage, as the uninterrupted run does after that stage's last step (the calibration's
  // restart_new_parameters keeps resuming the finished stage itself, as it always has).
  if (d.meta.stage_done && !opt_.restart_new_parameters && opt_.stop_after != d.meta.stage) {
    enter_stage(next_stage(d.meta.stage));
  } else {
    enter_stage(d.meta.stage);
    stage_->load(d.meta.stage_state);
    StepFlags f = d.meta.flags;
    f.checkpoint = f.halt = f.stop = false;
    sim_->set_flags(f);
    // asked to stop after the stage this checkpoint finished: nothing is left to do
    stopped_at_start_ = d.meta.stage_done && !opt_.restart_new_parameters;
    if (stopped_at_start_) last_ckpt_ = path;
  }
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] restart from %s: step %ld, stage %s%s, %ld particles, %zu contacts, written by %s\n",
                path.c_str(), d.meta.step, d.meta.stage.c_str(), d.meta.stage_done ? " (done)" : "", n_particles_,
                n_contacts, d.meta.code_version.c_str());
    std::fflush(stdout);
  }
}

void TriaxialTest::setup_from_sample(const std::string& path) {
  // every rank reads and checks the file: an error is raised on all of them
  CheckpointData d = read_checkpoint(path);
  check_sample(d, path, cfg_);
  prepare_output_folder();
  clear_output_folder();
  const std::size_t n_contacts = d.pairs.size();
  load_state(d);
  sample_ = path;
  enter_stage("shear");
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] shearing from the prepared sample %s: step %ld, %ld particles, %zu contacts, dt = %.4g s, "
                "%d rank(s)\n",
                path.c_str(), d.meta.step, n_particles_, n_contacts, d.meta.dt, comm_.size());
    std::fflush(stdout);
  }
}

}  // namespace dem
