#pragma once
/// The stages of the true triaxial test (docs/physics.md §5) as Controllers (rank 0): the wall motion of the
/// stage, its stop criterion and its output schedule. Each has a small state vector for
/// checkpoints.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "dem/sim/health.hpp"
#include "dem/sim/simulation.hpp"

namespace dem {

/// Common output cadence.
struct Cadence {
  long check_every = 100;   ///< measure (unbalanced force, KE, overlaps) every this many steps
  long output_every = 5000; ///< time-series row every this many steps (preparation stages)
};

/// The test's stages in their order (docs/physics.md §5), with the code of each in the time
/// series' `stage` column.
struct StageInfo {
  const char* name;
  int series_code;
};
inline constexpr std::array<StageInfo, 3> kStageOrder = {{{"rearrange", 2}, {"isotropic", 3}, {"shear", 4}}};
/// The entry of a stage in kStageOrder; InputError naming the stages otherwise.
const StageInfo& stage_info(const std::string& name);
/// The stage after `name`, "" after the last one.
std::string stage_after(const std::string& name);

/// A stage: a Controller with a name and a saveable state.
class StageController : public Controller {
 public:
  virtual std::string name() const = 0;
  virtual std::vector<double> save() const = 0;
  virtual void load(const std::vector<double>& s) = 0;
  /// Axial strain rate of the platens [1/s] (0 outside shearing), for the inertial number.
  virtual double strain_rate() const { return 0.0; }
  /// Strains relative to the stage's reference lengths.
  virtual Vec3 strains(const Walls& w) const;
  /// Short status for the progress line.
  virtual std::string status(const SyncData& d, const Walls& w) const = 0;
  /// Fraction done (for the ETA), 0..1.
  virtual double progress(const SyncData& d, const Walls& w, long step) const = 0;
  /// The servo budget (faults.servo_tol, faults.servo_max_steps) of stages that hold a stress.
  virtual void set_servo_watch(const ServoWatch&) {}
  /// The particles' radius growth factor for a step, for stages that grow them (none: full size).
  virtual std::optional<double> growth_at(long step, double f0) const { (void)step; (void)f0; return std::nullopt; }
  /// What the stage leaves behind after its last step (collective; the simulation on every rank).
  virtual void on_done(Simulation& sim) const { (void)sim; }
  /// Label of the snapshot the stage asks for ("snapshot" when it does not name them).
  virtual std::string snapshot_label() const { return "snapshot"; }

 protected:
  Vec3 L0_ = Vec3::Ones();
};

/// Stage 2: radii grow from the placement size to full size (growth set by the caller per step),
/// then relax; walls fixed. Stops after growth_steps + relax_steps; or, with unbalanced_tol > 0,
/// on its criterion: at the first measurement after the growth with the unbalanced-force ratio
/// below unbalanced_tol (the final state observed one step later, as the isotropic stage does),
/// relax_steps being the most relaxation steps (NumericalError when not reached).
class RearrangeStage : public StageController {
 public:
  RearrangeStage(long start_step, long growth_steps, long relax_steps, Cadence c, double unbalanced_tol = 0.0);
  void control(const SyncData& d, const Walls& w, long step, double dt, std::array<double, kNumWalls>& vel,
               StepFlags& f) override;
  std::string name() const override { return "rearrange"; }
  std::vector<double> save() const override;
  void load(const std::vector<double>& s) override;
  std::string status(const SyncData& d, const Walls& w) const override;
  double progress(const SyncData& d, const Walls& w, long step) const override;
  /// Radius growth factor at a step: f0 + (1 - f0) min(1, (step - start)/growth_steps).
  std::optional<double> growth_at(long step, double f0) const override;
  /// The radii at full size and the particles at rest.
  void on_done(Simulation& sim) const override;

 private:
  long start_, growth_, relax_;
  Cadence c_;
  double unb_tol_ = 0.0;
  double unb_ = 0.0;
  bool finishing_ = false;  ///< criterion met: observe the next step, then stop
};

/// Stage 3: servo on all six walls to sigma0 (docs/physics.md §5.3). Stops when every axis is within
/// stress_tol of sigma0 and the unbalanced-force ratio is below unbalanced_tol. The stop takes
/// effect one step after the criteria are met, so that the final state is observed (recorded).
class IsotropicStage : public StageController {
 public:
  IsotropicStage(long start_step, const Walls& w, double sigma0, double stress_tol, double unbalanced_tol,
                 long max_steps, double alpha, double v_max, double integral_steps, Cadence c);
  void control(const SyncData& d, const Walls& w, long step, double dt, std::array<double, kNumWalls>& vel,
               StepFlags& f) override;
  std::string name() const override { return "isotropic"; }
  std::vector<double> save() const override;
  void load(const std::vector<double>& s) override;
  std::string status(const SyncData& d, const Walls& w) const override;
  double progress(const SyncData& d, const Walls& w, long step) const override;
  double last_unbalanced() const { return unb_; }

 private:
  long start_;
  double sigma0_, tol_, unb_tol_;
  long max_steps_;
  double alpha_, vmax_, Ti_;
  Cadence c_;
  std::array<AxisServo, 3> servo_{};
  double unb_ = 1.0, worst_err_ = 1.0;
  bool finishing_ = false;  ///< criteria met: observe the next step, then stop
};

/// Stage 4: platens at a constant axial strain rate; z walls hold sigma3; y walls hold
/// sigma2 = b sigma1 + (1 - b) sigma3 (eq 6). Output every output_pct of axial strain, snapshots
/// at the listed strains, stop at eps1_end.
class ShearStage : public StageController {
 public:
  /// The lateral servo cap is max(v_max, v_max_platen_factor x the platen speed), the platen speed
  /// 0.5 rate L0 taken from the sample's length at the start of shearing (L0, saved with the
  /// stage), so that a restarted test caps its walls as the uninterrupted one does.
  ShearStage(long start_step, const Walls& w, double sigma3, double b, double rate, double eps1_end,
             double output_pct, std::vector<double> snapshots_pct, double alpha, double v_max,
             double v_max_platen_factor, double integral_steps, Cadence c);
  void control(const SyncData& d, const Walls& w, long step, double dt, std::array<double, kNumWalls>& vel,
               StepFlags& f) override;
  std::string name() const override { return "shear"; }
  std::vector<double> save() const override;
  void load(const std::vector<double>& s) override;
  double strain_rate() const override { return rate_; }
  std::string status(const SyncData& d, const Walls& w) const override;
  double progress(const SyncData& d, const Walls& w, long step) const override;
  /// The snapshot label due at the last observe step ("" when none).
  std::string snapshot_label() const override { return snap_label_; }
  /// Snapshot label of an axial strain [%], e.g. "eps1_05.00_pct".
  static std::string label_of(double eps1_pct);
  void set_servo_watch(const ServoWatch& w) override { watch_ = w; }
  /// The lateral walls' speed cap [m/s].
  double servo_cap() const { return vmax_; }

 private:
  void set_cap();
  long start_;
  double sigma3_, b_, rate_, eps_end_, out_pct_;
  std::vector<double> snaps_;
  double alpha_, vmax_base_, platen_factor_, Ti_;
  double vmax_ = 0;  ///< the cap, from L0_ (set_cap)
  Cadence c_;
  std::array<AxisServo, 3> servo_{};
  double next_out_ = 0;
  std::size_t next_snap_ = 0;
  std::string snap_label_;
  long snap_due_ = -1;  ///< index of the snapshot decided at the last step (saved: written after a restart)
  bool finishing_ = false;
  ServoWatch watch_;    ///< sigma2 / sigma3 servo budget (issue 9)
};

/// Wall-stress summary from reduced sums.
struct WallStress {
  Vec3 sigma;  ///< x, y, z wall stresses [Pa]
  static WallStress of(const SyncData& d, const Walls& w) {
    WallStress s;
    for (int a = 0; a < 3; ++a) s.sigma[a] = axis_stress(w, d.walls, a);
    return s;
  }
};

}  // namespace dem
