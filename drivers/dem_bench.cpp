// dem_bench: throughput of the solver on a given packing (benchmark, not a test).
//
//   mpirun -n N dem_bench --packing packing.data --walls walls.txt [--steps 2000] [--settle 2000]
//          [--dt 1e-6] [--skin 1.5e-4] [--platen-speed 0.02] [--set contact.ss.mu=0.3 ...]
//          [--rubber-min-diameter 3e-3]     (the 30 % rubber mixture packing: big = rubber)
//   mpirun -n N dem_bench --sample DIR/sample.h5 [--platen-speed V] [--steps 2000] [--settle 0]
//          (a prepared sample of dem_triaxial --stop-after isotropic: its particles, contact
//          history, walls, time step, skin and contact parameters; the kernel on the production's
//          own state, the baseline of tools/bench/production.sh)
//
// The workload of tools/bench/peers (PEERS_README.md): the x walls move inward at --platen-speed
// each, the lateral walls stand still; Table 2 contact parameters (config defaults, --set to change) and PFC local
// damping. Prints particle-steps/s, time per stage (slowest rank, and every rank's), imbalance,
// ghosts, communication volume, memory, and the preemptions and stolen (hypervisor) time of each
// rank in the timed loop, one "key = value" per line (tools/bench/ parses them).
#include <CLI/CLI.hpp>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "dem/config/config.hpp"
#include "dem/contact/contact_kernel.hpp"
#include "dem/core/error.hpp"
#include "dem/core/version.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/io/packing.hpp"
#include "dem/particles/sample_generator.hpp"
#include "dem/parallel/comm.hpp"
#include "dem/particles/space_filling.hpp"
#include "dem/sim/simulation.hpp"

namespace {

class Platens : public dem::Controller {
 public:
  explicit Platens(double v) : v_(v) {}
  void control(const dem::SyncData&, const dem::Walls&, long, double, std::array<double, dem::kNumWalls>& vel,
               dem::StepFlags& f) override {
    vel.fill(0.0);
    vel[0] = v_;
    vel[1] = -v_;
    f = dem::StepFlags{};
  }
 private:
  double v_;
};

/// A field of /proc/self/status ("VmHWM:" in KiB, "nonvoluntary_ctxt_switches:"), -1 if absent.
long proc_status(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string k;
  while (in >> k) {
    if (k == field) {
      long v;
      in >> v;
      return v;
    }
  }
  return -1;
}
long rss_hwm_kib() { return proc_status("VmHWM:"); }
/// Times this process was preempted (another task took its core): with one rank per core, each
/// one makes the other ranks wait at the next synchronisation.
long preemptions() { return proc_status("nonvoluntary_ctxt_switches:"); }
/// Time the hypervisor ran something else on this virtual CPU ("steal", /proc/stat, in USER_HZ
/// ticks), -1 if unreadable. The guest cannot see it as a preemption: the rank simply stops, and
/// with ranks in lock step every other rank waits for it at the next synchronisation.
long cpu_steal_ticks(int cpu) {
  std::ifstream in("/proc/stat");
  const std::string want = "cpu" + std::to_string(cpu);
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, want.size() + 1, want + " ") != 0) continue;
    std::istringstream f(line.substr(want.size()));
    long v[8] = {0, 0, 0, 0, 0, 0, 0, -1};  // user nice system idle iowait irq softirq steal
    for (long& x : v) f >> x;
    return f ? v[7] : -1;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  dem::MpiEnv env(argc, argv);
  const dem::Comm world = dem::Comm::world();
  CLI::App app{"DEM throughput benchmark on a packing shared with the peer codes"};
  std::string packing, walls_file, sample, method;  // empty: the config default (decomposition.method)
  long steps = 2000, settle = 2000;
  double dt = 1e-6, skin = 1.5e-4, vplaten = 0.02, damping = -1;
  std::vector<std::string> sets;
  std::vector<int> rubber_types;
  double rubber_min_d = 0;
  auto* o_pk = app.add_option("--packing", packing, "LAMMPS data file (atom style sphere)");
  auto* o_w = app.add_option("--walls", walls_file, "walls file: xlo xhi ylo yhi zlo zhi");
  auto* o_s = app.add_option("--sample", sample,
                             "prepared sample of dem_triaxial (sample.h5 or a checkpoint) instead of --packing/--walls: "
                             "its particles, contact history, walls, dt, skin and contact parameters");
  o_pk->needs(o_w)->excludes(o_s);
  o_w->needs(o_pk);
  app.add_option("--steps", steps, "timed steps");
  app.add_option("--settle", settle, "untimed steps before timing (friction and rolling on)");
  auto* o_dt = app.add_option("--dt", dt, "time step [s] (with --sample: the sample's)");
  auto* o_skin = app.add_option("--skin", skin, "Verlet skin [m] (with --sample: neighbor.skin_rel x d50 of its config)");
  app.add_option("--platen-speed", vplaten, "speed of each x wall towards the sample [m/s]");
  app.add_option("--damping", damping, "local damping (default: config integration.local_damping)");
  app.add_option("--decomposition", method, "cartesian or metis");
  app.add_option("--rubber-types", rubber_types, "atom types that are rubber");
  app.add_option("--rubber-min-diameter", rubber_min_d,
                 "particles at least this large [m] are rubber (the mixture workload: one atom type)");
  app.add_option("--set", sets, "config override section.key=value");
  app.set_version_flag("--version", std::string("dem_bench ") + dem::code_version_string(),
                       "print the code version and exit");
  CLI11_PARSE(app, argc, argv);
  try {
    if (packing.empty() == sample.empty()) throw dem::InputError("give --packing and --walls, or --sample");
    dem::Config cfg;
    dem::Packing pk;
    dem::Walls walls;
    dem::CheckpointData smp;
    if (!sample.empty()) {
      smp = dem::read_checkpoint(sample);
      cfg = dem::Config::from_string(smp.meta.config_toml, sample);
      pk.particles = std::move(smp.particles);  // ids as at generation
      walls.pos = smp.meta.wall_pos;
      walls.vel.fill(0.0);
      if (!o_dt->count()) dt = smp.meta.dt;
      if (!o_skin->count())
        skin = cfg.get_real("neighbor.skin_rel") *
               dem::Psd(cfg.get_table("sample.sand_psd"), "sample.sand_psd").quantile(0.5);
    }
    for (const auto& s : sets) cfg.set_override(s);
    if (sample.empty()) {
      pk = dem::read_lammps_data(packing, rubber_types);
      if (rubber_min_d > 0)
        for (auto& p : pk.particles)
          if (2.0 * p.radius0 >= rubber_min_d) p.mat = dem::Material::Rubber;
      // our ids follow a space-filling curve (as at generation); the file's order is random
      std::vector<dem::Vec3> pos;
      for (const auto& p : pk.particles) pos.push_back(p.x);
      const auto perm = dem::morton_order(pos);
      std::vector<dem::Simulation::InitialParticle> v(perm.size());
      for (std::size_t k = 0; k < perm.size(); ++k) {
        v[k] = pk.particles[perm[k]];
        v[k].id = static_cast<dem::ParticleId>(k + 1);
      }
      pk.particles.swap(v);
      walls = dem::read_walls_file(walls_file);
    }
    long n_rubber = 0;
    for (const auto& p : pk.particles) n_rubber += (p.mat == dem::Material::Rubber);
    dem::SimSettings s;
    s.dt = dt;
    s.skin = skin;
    s.local_damping = damping >= 0 ? damping : cfg.get_real("integration.local_damping");
    s.table = dem::ContactTable::from_config(cfg);
    if (sample.empty())
      s.wall_params.fill(s.table[dem::ContactType::Wall]);
    else
      s.wall_params = dem::wall_params_from_config(cfg);  // as dem_triaxial
    s.decomposition = method.empty() ? cfg.get_string("decomposition.method") : method;
    dem::Simulation sim(world, s);
    sim.initialize(pk.particles, walls);
    pk = dem::Packing{};  // the file's copy is not part of the run's memory
    if (!sample.empty()) {
      sim.install_history(std::move(smp.pairs), std::move(smp.walls));
      smp = dem::CheckpointData{};
    }
    Platens settle_ctrl(0.0), ctrl(vplaten);
    for (long k = 0; k < settle; ++k) sim.step(settle_ctrl);
    sim.timers().reset();
    const long rebuilds0 = sim.rebuilds();
    world.barrier();
    const long preempt0 = preemptions();
    const int cpu0 = sched_getcpu();  // one rank per core (bench.sh binds), so the CPU it starts on
    const long steal0 = cpu_steal_ticks(cpu0);
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < steps; ++k) sim.step(ctrl);
    world.barrier();
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const long preempt = preemptions() - preempt0;
    const long steal1 = cpu_steal_ticks(cpu0);
    const double steal_s = steal0 >= 0 && steal1 >= 0 && sched_getcpu() == cpu0
                               ? static_cast<double>(steal1 - steal0) / static_cast<double>(sysconf(_SC_CLK_TCK))
                               : -1.0;
    // per-rank figures
    const auto& ps = sim.particles();
    const long n_own = static_cast<long>(ps.n_owned()), n_ghost = static_cast<long>(ps.n_ghost());
    const long n_pairs = static_cast<long>(sim.pairs().size());
    long n_active = 0;
    for (std::size_t k = 0; k < sim.pairs().size(); ++k) n_active += sim.pairs().active[k];
    const long N = world.sum(n_own);
    const long max_own = world.max(n_own);
    const long cost = n_own + n_pairs, max_cost = world.max(cost), tot_cost = world.sum(cost);
    const long hwm = rss_hwm_kib(), hwm_max = world.max(hwm), hwm_sum = world.sum(hwm);
    std::vector<double> stage(static_cast<int>(dem::Stage::kCount));
    for (int k = 0; k < static_cast<int>(dem::Stage::kCount); ++k)
      stage[k] = sim.timers().get(static_cast<dem::Stage>(k));
    const auto stage_max = world.max(stage);
    // every rank's row of figures (its stage times, preemptions, its CPU's steal in seconds, -1 if
    // it moved or /proc/stat is unreadable, and its CPU), gathered as row k in slots k*nr + rank
    // (max over -1 elsewhere)
    std::vector<std::string> row_keys;
    for (int k = 0; k < static_cast<int>(dem::Stage::kCount); ++k)
      row_keys.push_back("rank_time_" + std::string(dem::kStageNames[k]));
    row_keys.insert(row_keys.end(), {"rank_preemptions", "rank_steal_s", "rank_cpu"});
    std::vector<double> row = stage;
    row.insert(row.end(), {static_cast<double>(preempt), steal_s, static_cast<double>(cpu0)});
    const std::size_t nr = static_cast<std::size_t>(world.size());
    std::vector<double> by_rank(row.size() * nr, -1.0);
    for (std::size_t k = 0; k < row.size(); ++k) by_rank[k * nr + static_cast<std::size_t>(world.rank())] = row[k];
    by_rank = world.max(by_rank);
    const long fwd_bytes = world.sum(sim.domain().stats().forward_bytes);
    const long msgs = world.sum(sim.domain().stats().messages);
    const long ghosts = world.sum(n_ghost);
    const long pairs_all = world.sum(n_pairs), active_all = world.sum(n_active);
    if (world.is_master()) {
      std::printf("particles = %ld\nrubber_particles = %ld\nranks = %d\nsteps = %ld\nseconds = %.4f\n", N, n_rubber,
                  world.size(), steps, secs);
      std::printf("particle_steps_per_s = %.4e\n", static_cast<double>(N) * steps / secs);
      std::printf("particle_steps_per_s_per_rank = %.4e\n", static_cast<double>(N) * steps / secs / world.size());
      std::printf("simd_level = %s\n", dem::simd_level_name(dem::simd_level()));
      std::printf("rebuilds = %ld\n", sim.rebuilds() - rebuilds0);
      std::printf("pairs_listed = %ld\nactive_contacts = %ld\nZ = %.4f\n", pairs_all, active_all,
                  2.0 * active_all / static_cast<double>(N));
      std::printf("imbalance_particles = %.4f\nimbalance_cost = %.4f\n", max_own / (static_cast<double>(N) / world.size()),
                  max_cost / (static_cast<double>(tot_cost) / world.size()));
      std::printf("ghosts_total = %ld\nforward_bytes_per_step = %ld\nmessages_per_step = %ld\n", ghosts, fwd_bytes,
                  2 * msgs);
      for (int k = 0; k < static_cast<int>(dem::Stage::kCount); ++k)
        std::printf("time_%s = %.4f\n", std::string(dem::kStageNames[k]).c_str(), stage_max[k]);
      for (std::size_t k = 0; k < row_keys.size(); ++k) {
        std::printf("%s =", row_keys[k].c_str());
        for (std::size_t r = 0; r < nr; ++r) std::printf(" %.4f", by_rank[k * nr + r]);
        std::printf("\n");
      }
      std::printf("rss_max_rank_kib = %ld\nrss_sum_kib = %ld\nbytes_per_particle = %.1f\n", hwm_max, hwm_sum,
                  hwm_sum * 1024.0 / static_cast<double>(N));
      std::printf("wall_stress_x_kPa = %.4f\n", dem::axis_stress(sim.walls(), sim.last_sync().walls, 0) / 1e3);
    }
    return 0;
  } catch (const std::exception& e) {
    if (world.is_master()) std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
