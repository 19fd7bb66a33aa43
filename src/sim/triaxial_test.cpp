#include "dem/sim/triaxial_test.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>

#include "dem/core/error.hpp"
#include "dem/core/version.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/h5.hpp"
#include "dem/io/storage.hpp"
#include "dem/sim/preparation.hpp"
#include "dem/stats/micro_stats.hpp"

namespace dem {

namespace fs = std::filesystem;

namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int s) { g_signal.store(s); }

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string code_version() { return code_version_string(); }

/// Wraps the stage controller on rank 0: adds checkpoint timing, signals and the step limit.
class RunControl : public Controller {
 public:
  RunControl(StageController& stage, long ckpt_steps, double ckpt_minutes, long halt_at, double& t_last_ckpt)
      : stage_(stage), ckpt_steps_(ckpt_steps), ckpt_s_(ckpt_minutes * 60.0), halt_at_(halt_at), t_last_(t_last_ckpt) {}
  void control(const SyncData& d, const Walls& w, long step, double dt, std::array<double, kNumWalls>& vel,
               StepFlags& f) override {
    stage_.control(d, w, step, dt, vel, f);
    const long done = step + 1;
    if (ckpt_steps_ > 0 && done % ckpt_steps_ == 0) f.checkpoint = true;
    if (ckpt_s_ > 0 && now_s() - t_last_ > ckpt_s_) f.checkpoint = true;
    if (g_signal.load() != 0 || (halt_at_ >= 0 && done >= halt_at_)) f.checkpoint = f.halt = true;
  }
 private:
  StageController& stage_;
  long ckpt_steps_;
  double ckpt_s_;
  long halt_at_;
  double& t_last_;
};

ContactTable stage_table(const Config& cfg, const std::string& stage) {
  ContactTable t = ContactTable::from_config(cfg);
  if (stage == "rearrange") {
    for (int c = 0; c < 3; ++c) {
      t.type[c].mu = cfg.get_real("rearrange.mu");
      t.type[c].mu_r = cfg.get_real("rearrange.mu_r");
    }
  } else if (stage == "isotropic") {
    t[ContactType::SandSand].mu = cfg.get_real("isotropic.mu_ss");
    t[ContactType::RubberSand].mu = cfg.get_real("isotropic.mu_rs");
    t[ContactType::RubberRubber].mu = cfg.get_real("isotropic.mu_rr");
    const ContactType types[3] = {ContactType::SandSand, ContactType::RubberSand, ContactType::RubberRubber};
    const char* names[3] = {"isotropic.mu_r_ss", "isotropic.mu_r_rs", "isotropic.mu_r_rr"};
    for (int c = 0; c < 3; ++c) {
      const double mu_r = cfg.get_real(names[c]);
      if (mu_r >= 0.0) t[types[c]].mu_r = mu_r;  // -1: keep Table 2's value
    }
  }
  return t;
}

}  // namespace

void TriaxialTest::apply_stage_contacts() {
  sim_->set_contact_table(stage_table(cfg_, stage_name_));
  sim_->set_wall_params(wall_params_from_config(cfg_));
}

void TriaxialTest::enter_stage(const std::string& name) {
  const double alpha = cfg_.get_real("servo.alpha"), vmax = cfg_.get_real("servo.v_max");
  const double sigma0 = cfg_.get_real("isotropic.sigma0_kPa") * 1e3;
  const long start = sim_->step_count();
  stage_name_ = name;
  t_stage_start_ = now_s();
  if (name == "rearrange") {
    stage_ = std::make_unique<RearrangeStage>(start, cfg_.get_int("rearrange.growth_steps"),
                                              cfg_.get_int("rearrange.relax_steps"), cadence_,
                                              cfg_.get_real("rearrange.unbalanced_tol"));
  } else if (name == "isotropic") {
    stage_ = std::make_unique<IsotropicStage>(start, sim_->walls(), sigma0, cfg_.get_real("isotropic.stress_tol"),
                                              cfg_.get_real("isotropic.unbalanced_tol"),
                                              cfg_.get_int("isotropic.max_steps"), alpha, vmax,
                                              cfg_.get_real("servo.integral_steps"), cadence_);
  } else if (name == "shear") {
    // constant axial strain rate from the inertial number at p = sigma3 (docs/physics.md §5.4)
    const double rate = cfg_.get_real("shear.inertial_number") / (d50_ * std::sqrt(rho_sand_ / sigma0));
    stage_ = std::make_unique<ShearStage>(start, sim_->walls(), sigma0, cfg_.get_real("shear.b"), rate,
                                          cfg_.get_real("shear.eps1_end_pct"), cfg_.get_real("shear.output_interval_pct"),
                                          cfg_.get_list("shear.snapshot_strains_pct"), alpha, vmax,
                                          cfg_.get_real("servo.v_max_platen_factor"),
                                          cfg_.get_real("servo.integral_steps"), cadence_);
  } else {
    throw InputError("checkpoint names an unknown stage '" + name + "'");
  }
  stage_->set_servo_watch(ServoWatch(cfg_.get_real("faults.servo_tol"), cfg_.get_int("faults.servo_max_steps")));
  apply_stage_contacts();
  StepFlags f;
  f.measure = f.observe = true;  // record the first state of every stage
  sim_->set_flags(f);
}

void TriaxialTest::observe(Simulation& sim) {
  StatsSettings ss;
  ss.pdf_bins = static_cast<int>(cfg_.get_int("stats.pdf_bins"));
  ss.pdf_max = cfg_.get_real("stats.pdf_max");
  const MicroStats m = compute_micro_stats(comm_, sim, sim.walls().box().volume(), ss);
  micro_cols_ = m.columns();
  pdf_fn_ = m.pdf_fn;
  pdf_ft_ = m.pdf_ft;
  have_micro_ = true;
  if (sim.flags().snapshot) {
    std::string label = "snapshot";
    double eps1 = 0;
    if (comm_.is_master()) {
      label = stage_->snapshot_label();
      eps1 = stage_->strains(sim.walls())[0];
    }
    comm_.bcast_string(label);
    comm_.bcast(&eps1, sizeof eps1);
    const SnapshotInfo info = write_snapshot(sim, dir_, "snapshots/" + label + ".h5", label, eps1);
    if (comm_.is_master()) {
      snapshots_.push_back(info);
      write_xdmf(dir_, snapshots_);
    }
  }
}

void TriaxialTest::record_row() {
  if (!comm_.is_master()) return;
  const SyncData& d = sim_->last_sync();
  const Walls& w = sim_->walls();
  const WallStress s = WallStress::of(d, w);
  const double s1 = s.sigma[0], s2 = s.sigma[1], s3 = s.sigma[2];
  const double p = (s1 + s2 + s3) / 3.0;                                              // eq 8
  const double q = std::sqrt(0.5 * ((s1 - s2) * (s1 - s2) + (s2 - s3) * (s2 - s3) + (s3 - s1) * (s3 - s1)));  // eq 7
  const double phi = (s1 + s3) > 0 ? std::asin(std::clamp((s1 - s3) / (s1 + s3), -1.0, 1.0)) * 180.0 / std::numbers::pi
                                   : 0.0;  // eq 9
  const double b = std::fabs(s1 - s3) > 1e-6 * std::fabs(s3) + 1e-12 ? (s2 - s3) / (s1 - s3) : 0.0;
  const Vec3 e = stage_->strains(w);
  const double rate = stage_->strain_rate();
  const double I = p > 0 ? rate * d50_ * std::sqrt(rho_sand_ / p) : 0.0;
  const double V = w.box().volume();
  const double g = sim_->growth();
  const double Vs = solid_volume_full_ * g * g * g;
  const double n = 1.0 - Vs / V;
  const double stage_code = stage_info(stage_name_).series_code;
  TimeSeries::Row row = {{"step", static_cast<double>(sim_->step_count())},
                         {"time", sim_->time()},
                         {"stage", stage_code},
                         {"eps1", e[0]},
                         {"eps2", e[1]},
                         {"eps3", e[2]},
                         {"epsv", e[0] + e[1] + e[2]},
                         {"sigma1", s1},
                         {"sigma2", s2},
                         {"sigma3", s3},
                         {"p", p},
                         {"q", q},
                         {"eta", p > 0 ? q / p : 0.0},
                         {"phi_m_deg", phi},
                         {"b_measured", b},
                         {"strain_rate", rate},
                         {"inertial_number", I},
                         {"porosity", n},
                         {"void_ratio", n / (1.0 - n)},
                         {"Lx", w.length(0)},
                         {"Ly", w.length(1)},
                         {"Lz", w.length(2)},
                         {"unbalanced_ratio", d.unbalanced_ratio()},
                         {"kinetic_energy", d.kinetic_energy.value()},
                         {"max_overlap_frac", d.max_overlap_frac},
                         {"wall_contacts", [&] { double c = 0; for (int k = 0; k < kNumWalls; ++k) c += d.walls.contacts[k].value(); return c; }()}};
  const char* tn[kOverlapClasses] = {"ss", "rs", "rr", "wall"};
  for (int t = 0; t < kOverlapClasses; ++t)
    row.push_back({std::string("big_overlaps_") + tn[t], d.n_big_overlap[t].value()});
  if (have_micro_) {
    row.insert(row.end(), micro_cols_.begin(), micro_cols_.end());
  }
  if (series_.rows() > 0 && series_.names().size() != row.size()) return;  // (cannot happen: micro always observed)
  series_.add(row, pdf_fn_, pdf_ft_);
}

void TriaxialTest::write_results(const std::string& status) {
  if (!comm_.is_master()) return;
  // results.h5 is the commit point: its status says what the other files hold, so they are
  // written before it
  if (cfg_.get_bool("output.csv")) write_file_atomic(dir_ + "/timeseries.csv", series_.csv());
  const std::string path = dir_ + "/results.h5", tmp = path + ".tmp";
  try {
    H5File f = H5File::create(tmp);
    f.attr("/", "status", status);
    f.attr("/", "code_version", code_version());
    f.attr("/", "config", cfg_.to_toml());
    f.attr("/", "config_non_defaults", cfg_.non_defaults());
    f.attr("/", "n_ranks", static_cast<long>(comm_.size()));
    f.attr("/", "n_particles", n_particles_);
    f.attr("/", "dt", sim_->dt());
    f.attr("/", "stage", stage_name_);
    f.attr("/", "units", std::string("SI: m, s, Pa; strains as fractions (compression positive)"));
    f.attr("/", "reduced_sample_scale", cfg_.get_real("sample.scale"));
    f.attr("/", "preparation_key", preparation_fingerprint(cfg_).hash);
    if (!sample_.empty()) f.attr("/", "prepared_sample", sample_);
    series_.write_h5(f, "timeseries");
    for (const auto& s : snapshots_) f.external_link("snapshots/" + s.label, s.file, "/");
    f.close();
  } catch (...) {
    remove_partial(tmp);
    throw;
  }
  commit_file(tmp, path);
  t_last_results_ = now_s();
}

void TriaxialTest::write_checkpoint_now(bool stage_done) {
  // never write a checkpoint of a bad state over the good ones (issue 9): throws FaultError
  sim_->check_health(false);
  CheckpointMeta m;
  m.step = sim_->step_count();
  m.time = sim_->time();
  m.dt = sim_->dt();
  m.growth = sim_->growth();
  m.ke_reference = sim_->ke_reference();
  m.wall_pos = sim_->walls().pos;
  m.wall_vel = sim_->walls().vel;
  m.flags = sim_->flags();
  m.flags.checkpoint = m.flags.halt = m.flags.stop = false;
  m.config_toml = cfg_.to_toml();
  m.stage = stage_name_;
  if (comm_.is_master()) m.stage_state = stage_->save();
  m.code_version = code_version();
  m.stage_done = stage_done;
  char name[64];
  std::snprintf(name, sizeof name, "ckpt_%012ld.h5", m.step);
  const std::string path = dir_ + "/checkpoints/" + name;
  write_checkpoint(*sim_, m, series_, path);
  last_ckpt_ = path;
  if (comm_.is_master()) {
    // keep the newest checkpoint.keep files
    std::vector<std::string> c;
    for (const auto& e : fs::directory_iterator(dir_ + "/checkpoints"))
      if (e.path().filename().string().rfind("ckpt_", 0) == 0 && e.path().extension() == ".h5")
        c.push_back(e.path().string());
    std::sort(c.begin(), c.end());
    const long keep = cfg_.get_int("checkpoint.keep");
    for (long k = 0; k + keep < static_cast<long>(c.size()); ++k) fs::remove(c[k]);
    write_results("running");
  }
  t_last_ckpt_ = now_s();
}

void TriaxialTest::inject_fault() {
  const std::string& k = opt_.inject_fault;
  const ParticleId target = n_particles_ / 2;
  ParticleStore& ps = sim_->particles_mut();
  if (k == "nan_velocity" || k == "kick") {
    for (std::size_t a = 0; a < ps.n_owned(); ++a)
      if (ps.id[a] == target) ps.v[a] = Vec3(k == "kick" ? 1000.0 : std::nan(""), 0, 0);
  } else if (k == "wall_through") {
    Walls& w = sim_->walls_mut();
    w.pos[1] = 0.5 * (w.pos[0] + w.pos[1]);
  } else if (k == "nan_wall") {
    sim_->walls_mut().pos[5] = std::nan("");
  } else {
    throw InputError("--inject-fault '" + k + "': unknown kind; valid: nan_velocity, kick, wall_through, nan_wall");
  }
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("\n[dem] test hook: injected fault '%s' before step %ld\n", k.c_str(), sim_->step_count());
    std::fflush(stdout);
  }
}

void TriaxialTest::progress(bool force) {
  if (!comm_.is_master() || opt_.quiet) return;
  const double interval = cfg_.get_real("output.progress_seconds");
  if (interval <= 0) return;
  const double t = now_s();
  const bool tty = isatty(fileno(stdout));
  if (!force && t - t_last_progress_ < (tty ? interval : 10.0 * interval)) return;
  const double rate = (sim_->step_count() - step_at_start_) / std::max(t - t_start_, 1e-9);
  const double frac = stage_->progress(sim_->last_sync(), sim_->walls(), sim_->step_count());
  const double elapsed_stage = t - t_stage_start_;
  const double eta = frac > 1e-3 ? elapsed_stage * (1.0 - frac) / frac : -1;
  std::printf("%s[%s] step %ld  %s  %.0f steps/s  stage %3.0f%%  ETA %s%s", tty ? "\r\033[K" : "", stage_name_.c_str(),
              sim_->step_count(), stage_->status(sim_->last_sync(), sim_->walls()).c_str(), rate, 100 * frac,
              eta < 0 ? "?" : (std::to_string(static_cast<long>(eta)) + " s").c_str(), tty ? "" : "\n");
  std::fflush(stdout);
  t_last_progress_ = t;
}

void TriaxialTest::finish_stopped() {
  // the state after the stage's last step, marked as a finished stage, also as <output.dir>/sample.h5
  if (opt_.checkpoint_at_stop && !stopped_at_start_) write_checkpoint_now(true);
  std::string err;
  if (comm_.is_master() && opt_.checkpoint_at_stop) {
    try {
      const std::string dst = dir_ + "/sample.h5";
      fs::copy_file(last_ckpt_, dst + ".tmp", fs::copy_options::overwrite_existing);
      commit_file(dst + ".tmp", dst);
    } catch (const std::exception& e) {
      err = "writing " + dir_ + "/sample.h5: " + e.what();
    }
  }
  comm_.bcast_string(err);
  if (!err.empty()) throw InputError(err);
  write_results("stopped after " + stage_name_ + " at step " + std::to_string(sim_->step_count()) +
                (opt_.checkpoint_at_stop ? " (sample " + dir_ + "/sample.h5; continue with --restart auto)" : ""));
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] stopped after the %s stage at step %ld%s\n", stage_name_.c_str(), sim_->step_count(),
                opt_.checkpoint_at_stop ? ("; sample written to " + dir_ + "/sample.h5").c_str() : "");
    std::fflush(stdout);
  }
}

void TriaxialTest::stop_on_full_storage(const std::string& what, const std::string& reason) {
  std::string msg = "the storage of the output folder " + dir_ + " is full (" + reason + "): " + what;
  if (comm_.is_master()) {
    remove_temporaries(dir_);
    const std::string ck = latest_checkpoint(dir_ + "/checkpoints");
    msg += ck.empty() ? "; no checkpoint was written yet" : "; the last good checkpoint is kept: " + ck;
    msg += "; make room, then run it again (--restart auto continues from the checkpoint)";
    try {
      write_results("halted at step " + std::to_string(sim_->step_count()) + ": the storage of " + dir_ +
                    " is full (resume with --restart auto once there is room)");
    } catch (...) {
      remove_temporaries(dir_);  // the status stays what it was
    }
  }
  throw StorageError(msg);
}

void install_halt_signal_handlers() {
  std::signal(SIGTERM, on_signal);
  std::signal(SIGUSR1, on_signal);
  std::signal(SIGINT, on_signal);
}

int pending_signal() { return g_signal.load(); }

void TriaxialTest::record_timing(const char* how) {
  const double t = now_s();
  const long steps = sim_->step_count() - step_segment_;
  constexpr int kS = static_cast<int>(Stage::kCount);
  std::vector<double> v(kS + 2);
  for (int k = 0; k < kS; ++k) v[k] = sim_->timers().get(static_cast<Stage>(k));
  v[kS] = t - t_segment_;
  v[kS + 1] = std::max(0.0, v[kS] - sim_->timers().total());  // this rank's time outside the step
  v = comm_.max(v);  // the slowest rank's time per stage, in all and outside the step
  sim_->timers().reset();
  t_segment_ = t;
  step_segment_ = sim_->step_count();
  if (!comm_.is_master() || steps <= 0) return;
  const double wall = v[kS], outside = v[kS + 1];
  const double rate = wall > 0 ? static_cast<double>(n_particles_) * static_cast<double>(steps) / wall : 0.0;
  const std::string path = dir_ + "/timing.csv";
  std::string text;
  if (fs::exists(path)) {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (text.empty()) {
    text = "stage,end,step_end,steps,wall_s,particles,ranks,particle_steps_per_s";
    for (const auto& n : kStageNames) text += ",t_" + std::string(n) + "_s";
    text += ",t_outside_step_s\n";
  }
  char buf[512];
  std::snprintf(buf, sizeof buf, "%s,%s,%ld,%ld,%.3f,%ld,%d,%.4e", stage_name_.c_str(), how, sim_->step_count(), steps,
                wall, n_particles_, comm_.size(), rate);
  text += buf;
  for (int k = 0; k < kS; ++k) {
    std::snprintf(buf, sizeof buf, ",%.3f", v[k]);
    text += buf;
  }
  std::snprintf(buf, sizeof buf, ",%.3f\n", outside);
  text += buf;
  write_file_atomic(path, text);
  if (!opt_.quiet) {
    std::printf("[dem] %s (%s): %ld steps in %.1f s, %.3g particle-steps/s on %d rank(s); contacts %.0f %%, walls %.0f "
                "%%, statistics %.0f %%, outside the step %.0f %% (%s/timing.csv)\n",
                stage_name_.c_str(), how, steps, wall, rate, comm_.size(), 100 * v[static_cast<int>(Stage::Contacts)] / wall,
                100 * v[static_cast<int>(Stage::Walls)] / wall, 100 * v[static_cast<int>(Stage::Stats)] / wall,
                100 * outside / wall, dir_.c_str());
    std::fflush(stdout);
  }
}

int TriaxialTest::run() {
  // a signal that came before this run (between the tests of a calibration) halts it at once: the
  // record is not cleared here
  install_halt_signal_handlers();
  sim_->set_observer([this](Simulation& s) { observe(s); });
  t_start_ = t_last_progress_ = t_last_ckpt_ = t_last_results_ = t_segment_ = now_s();
  step_at_start_ = step_segment_ = sim_->step_count();
  sim_->timers().reset();
  try {
    if (stopped_at_start_) {
      finish_stopped();
      return 0;
    }
    write_results("running");
    while (true) {
      RunControl ctrl(*stage_, cfg_.get_int("checkpoint.interval_steps"), cfg_.get_real("checkpoint.interval_minutes"),
                      opt_.halt_after_steps, t_last_ckpt_);
      if (const auto g = stage_->growth_at(sim_->step_count(), placement_)) sim_->set_growth(*g);
      if (!opt_.inject_fault.empty() && sim_->step_count() == opt_.inject_step) inject_fault();
      const bool observing = sim_->flags().observe;
      have_micro_ = false;
      sim_->step(ctrl);
      if (observing) record_row();
      const StepFlags f = sim_->flags();
      if (f.stop) {
        if (comm_.is_master() && !opt_.quiet) {
          progress(true);
          std::printf("\n");
        }
        record_timing("stage done");
        stage_->on_done(*sim_);
        if (stage_name_ == "isotropic" && comm_.is_master() && !opt_.quiet && series_.rows() > 0) {
          const double n = series_.column("porosity").back();
          std::printf("[dem] isotropic compression done at step %ld: porosity %.4f, void ratio %.4f, "
                      "stresses %.2f / %.2f / %.2f kPa, unbalanced ratio %.2e\n",
                      sim_->step_count(), n, n / (1 - n), series_.column("sigma1").back() / 1e3,
                      series_.column("sigma2").back() / 1e3, series_.column("sigma3").back() / 1e3,
                      series_.column("unbalanced_ratio").back());
          std::fflush(stdout);
        }
        if (opt_.stop_after == stage_name_) {
          finish_stopped();
          return 0;
        }
        const std::string next = stage_after(stage_name_);
        if (next.empty()) break;  // the last stage: the test is complete
        enter_stage(next);
        write_results("running");
      }
      if (f.checkpoint) write_checkpoint_now();
      if (f.halt) {
        record_timing("halted");
        write_results("halted at step " + std::to_string(sim_->step_count()) + " (resume with --restart auto)");
        if (comm_.is_master() && !opt_.quiet) {
          std::printf("\n[dem] checkpoint written; halted at step %ld%s\n", sim_->step_count(),
                      g_signal.load() ? " on a signal" : "");
          std::fflush(stdout);
        }
        return kExitHalted;
      }
      if (comm_.is_master() && now_s() - t_last_results_ > 30.0) write_results("running");
      progress(false);
    }
  } catch (const FaultError& e) {
    // a diagnosed numerical fault (on every rank): record it, name the last good checkpoint
    std::string msg = e.what();
    if (comm_.is_master()) {
      const std::string ck = latest_checkpoint(dir_ + "/checkpoints");
      msg += ck.empty() ? "\n  no checkpoint was written before the fault"
                        : "\n  the last good checkpoint is kept: " + ck + " (continue from it with --restart " + ck +
                              " once the cause is fixed)";
      try {
        write_results("failed: " + msg);
      } catch (...) {
      }
    }
    throw FaultError(msg);
  } catch (const std::exception& e) {
    // a write the storage refused is not a property of the test: it is not marked failed
    if (const std::string full = storage_full_reason(dir_); !full.empty()) stop_on_full_storage(e.what(), full);
    try {
      write_results(std::string("failed: ") + e.what());
    } catch (...) {
    }
    throw;
  }
  write_results("complete");
  if (comm_.is_master() && !opt_.quiet) {
    std::printf("[dem] done: %ld steps, %zu time-series rows, results in %s/results.h5\n", sim_->step_count(),
                series_.rows(), dir_.c_str());
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace dem
