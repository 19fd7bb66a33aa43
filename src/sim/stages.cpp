#include "dem/sim/stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dem/core/error.hpp"

namespace dem {

namespace {
Vec3 lengths(const Walls& w) { return Vec3(w.length(0), w.length(1), w.length(2)); }

/// Servo speed of an axis towards the sample (both walls, symmetric; Sigma kn = mean of the two walls).
double axis_servo(AxisServo& s, const SyncData& d, const Walls& w, int axis, double target, double dt, double alpha,
                  double vmax, double Ti) {
  const double sigma = axis_stress(w, d.walls, axis);
  const double kn = 0.5 * (d.walls.kn[2 * axis].value() + d.walls.kn[2 * axis + 1].value());
  return s.speed(target, sigma, w.area(axis), kn, dt, alpha, vmax, Ti);
}

void set_axis(std::array<double, kNumWalls>& vel, int axis, double v_towards) {
  vel[2 * axis] = v_towards;
  vel[2 * axis + 1] = -v_towards;
}

std::string fmt(const char* f, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d);
  return buf;
}
}  // namespace

Vec3 StageController::strains(const Walls& w) const {
  const Vec3 L = lengths(w);
  return Vec3((L0_[0] - L[0]) / L0_[0], (L0_[1] - L[1]) / L0_[1], (L0_[2] - L[2]) / L0_[2]);
}

// ---------------------------------------------------------------- rearrangement
RearrangeStage::RearrangeStage(long start, long growth, long relax, Cadence c, double unbalanced_tol)
    : start_(start), growth_(growth), relax_(relax), c_(c), unb_tol_(unbalanced_tol) {}

const StageInfo& stage_info(const std::string& name) {
  for (const auto& s : kStageOrder)
    if (name == s.name) return s;
  throw InputError("unknown stage '" + name + "' (the stages: rearrange, isotropic, shear)");
}

std::string stage_after(const std::string& name) {
  const StageInfo& s = stage_info(name);
  const auto k = static_cast<std::size_t>(&s - kStageOrder.data());
  return k + 1 < kStageOrder.size() ? kStageOrder[k + 1].name : "";
}

void RearrangeStage::on_done(Simulation& sim) const {
  sim.set_growth(1.0);
  sim.zero_velocities();
}

std::optional<double> RearrangeStage::growth_at(long step, double f0) const {
  const double s = std::min(1.0, static_cast<double>(step - start_) / static_cast<double>(growth_));
  return f0 + (1.0 - f0) * s;
}

void RearrangeStage::control(const SyncData& d, const Walls& w, long step, double, std::array<double, kNumWalls>& vel,
                             StepFlags& f) {
  if (step == start_) L0_ = lengths(w);
  if (d.measured) unb_ = d.unbalanced_ratio();
  vel.fill(0.0);
  const long k = step + 1 - start_;  // steps done after this one
  f.measure = (k + 1) % c_.check_every == 0;
  f.observe = (k + 1) % c_.output_every == 0;
  if (f.observe) f.measure = true;
  if (unb_tol_ <= 0.0) {
    f.stop = k >= growth_ + relax_;
    return;
  }
  if (finishing_) {
    f.stop = true;
    return;
  }
  if (k > growth_ && d.measured && unb_ < unb_tol_ && d.n_contacts.value() > 0) {
    finishing_ = true;
    f.observe = f.measure = true;  // record the final state of the stage
  } else if (k >= growth_ + relax_) {
    throw NumericalError("rearrangement: the unbalanced-force ratio did not fall below rearrange.unbalanced_tol = " +
                         std::to_string(unb_tol_) + " within rearrange.relax_steps = " + std::to_string(relax_) +
                         " steps after the growth (last measured " + std::to_string(unb_) +
                         "); raise rearrange.relax_steps or rearrange.unbalanced_tol");
  }
}

std::vector<double> RearrangeStage::save() const {
  return {static_cast<double>(start_), L0_[0], L0_[1], L0_[2], finishing_ ? 1.0 : 0.0};
}
void RearrangeStage::load(const std::vector<double>& s) {
  // 5 values; 4 before the stop criterion was saved
  if (s.size() != 5 && s.size() != 4) throw InputError("checkpoint: rearrange stage state has the wrong size");
  start_ = static_cast<long>(s[0]);
  L0_ = Vec3(s[1], s[2], s[3]);
  finishing_ = s.size() == 5 && s[4] != 0;
}
std::string RearrangeStage::status(const SyncData& d, const Walls& w) const {
  const WallStress s = WallStress::of(d, w);
  return fmt("p %.3g kPa  unbalanced %.2e", s.sigma.mean() / 1e3, unb_);
}
double RearrangeStage::progress(const SyncData&, const Walls&, long step) const {
  return std::clamp(static_cast<double>(step - start_) / static_cast<double>(growth_ + relax_), 0.0, 1.0);
}

// ---------------------------------------------------------------- isotropic compression
IsotropicStage::IsotropicStage(long start, const Walls& w, double sigma0, double tol, double unb_tol, long max_steps,
                               double alpha, double vmax, double Ti, Cadence c)
    : start_(start), sigma0_(sigma0), tol_(tol), unb_tol_(unb_tol), max_steps_(max_steps), alpha_(alpha), vmax_(vmax),
      Ti_(Ti), c_(c) {
  L0_ = lengths(w);
}

void IsotropicStage::control(const SyncData& d, const Walls& w, long step, double dt,
                             std::array<double, kNumWalls>& vel, StepFlags& f) {
  // servo on all three axes to sigma0 (docs/physics.md §5.3)
  for (int a = 0; a < 3; ++a) set_axis(vel, a, axis_servo(servo_[a], d, w, a, sigma0_, dt, alpha_, vmax_, Ti_));
  const long k = step + 1 - start_;
  if (finishing_) {
    f.stop = true;
    return;
  }
  f.measure = (k + 1) % c_.check_every == 0;
  f.observe = (k + 1) % c_.output_every == 0;
  if (f.observe) f.measure = true;
  if (d.measured) {
    const WallStress s = WallStress::of(d, w);
    worst_err_ = 0;
    for (int a = 0; a < 3; ++a) worst_err_ = std::max(worst_err_, std::fabs(s.sigma[a] / sigma0_ - 1.0));
    unb_ = d.unbalanced_ratio();
    if (worst_err_ < tol_ && unb_ < unb_tol_ && d.n_contacts.value() > 0) {
      finishing_ = true;
      f.observe = f.measure = true;  // record the final state of the stage
    }
  }
  if (!finishing_ && k >= max_steps_) {
    throw NumericalError("isotropic servo did not reach sigma0 = " + std::to_string(sigma0_ / 1e3) + " kPa within " +
                         std::to_string(max_steps_) + " steps (isotropic.max_steps): worst axis error " +
                         std::to_string(worst_err_ * 100) + " %, unbalanced ratio " + std::to_string(unb_) +
                         "; raise servo.v_max or isotropic.max_steps");
  }
}

std::vector<double> IsotropicStage::save() const {
  return {static_cast<double>(start_), L0_[0], L0_[1], L0_[2], unb_, worst_err_, finishing_ ? 1.0 : 0.0,
          servo_[0].integral, servo_[1].integral, servo_[2].integral};
}
void IsotropicStage::load(const std::vector<double>& s) {
  if (s.size() != 10) throw InputError("checkpoint: isotropic stage state has the wrong size");
  for (int a = 0; a < 3; ++a) servo_[a].integral = s[7 + a];
  start_ = static_cast<long>(s[0]);
  L0_ = Vec3(s[1], s[2], s[3]);
  unb_ = s[4];
  worst_err_ = s[5];
  finishing_ = s[6] != 0;
}
std::string IsotropicStage::status(const SyncData& d, const Walls& w) const {
  const WallStress s = WallStress::of(d, w);
  return fmt("sx %.1f sy %.1f sz %.1f kPa  unbalanced %.1e", s.sigma[0] / 1e3, s.sigma[1] / 1e3, s.sigma[2] / 1e3, unb_);
}
double IsotropicStage::progress(const SyncData&, const Walls&, long) const {
  // error decays roughly geometrically: map log error to progress
  const double e = std::max(worst_err_, 1e-12);
  return std::clamp(std::log(e) / std::log(std::max(tol_, 1e-12)), 0.0, 1.0);
}

// ---------------------------------------------------------------- shearing
ShearStage::ShearStage(long start, const Walls& w, double sigma3, double b, double rate, double eps1_end,
                       double output_pct, std::vector<double> snaps, double alpha, double vmax,
                       double platen_factor, double Ti, Cadence c)
    : start_(start), sigma3_(sigma3), b_(b), rate_(rate), eps_end_(eps1_end), out_pct_(output_pct),
      snaps_(std::move(snaps)), alpha_(alpha), vmax_base_(vmax), platen_factor_(platen_factor), Ti_(Ti), c_(c) {
  L0_ = lengths(w);
  set_cap();
}

void ShearStage::set_cap() {
  // the lateral walls must be able to follow the platens: cap >= factor x platen speed 0.5 rate L0
  vmax_ = std::max(vmax_base_, platen_factor_ * (0.5 * rate_ * L0_[0]));
}

void ShearStage::control(const SyncData& d, const Walls& w, long step, double dt, std::array<double, kNumWalls>& vel,
                         StepFlags& f) {
  // platens: constant axial strain rate (engineering), both platens symmetric
  set_axis(vel, 0, 0.5 * rate_ * L0_[0]);
  // sigma1 measured on the platens; z walls hold sigma3, y walls sigma2 = b sigma1 + (1 - b) sigma3 (eq 6)
  const double s1 = axis_stress(w, d.walls, 0);
  const double s2_target = b_ * s1 + (1.0 - b_) * sigma3_;
  set_axis(vel, 1, axis_servo(servo_[1], d, w, 1, s2_target, dt, alpha_, vmax_, Ti_));
  set_axis(vel, 2, axis_servo(servo_[2], d, w, 2, sigma3_, dt, alpha_, vmax_, Ti_));
  watch_.update(step, 1, s2_target, axis_stress(w, d.walls, 1));
  watch_.update(step, 2, sigma3_, axis_stress(w, d.walls, 2));
  const long k = step + 1 - start_;
  snap_label_.clear();
  snap_due_ = -1;
  if (finishing_) {
    f.stop = true;
    return;
  }
  f.measure = (k + 1) % c_.check_every == 0;
  // outputs by axial strain (after the walls move this step)
  const double L = w.length(0) - rate_ * L0_[0] * dt;
  const double eps1_pct = 100.0 * (L0_[0] - L) / L0_[0];
  if (step == start_ || eps1_pct >= next_out_) {
    f.observe = f.measure = true;
    while (next_out_ <= eps1_pct) next_out_ += out_pct_;
  }
  if (next_snap_ < snaps_.size() && eps1_pct >= snaps_[next_snap_]) {
    f.observe = f.measure = f.snapshot = true;
    snap_due_ = static_cast<long>(next_snap_);
    snap_label_ = label_of(snaps_[next_snap_]);
    while (next_snap_ < snaps_.size() && eps1_pct >= snaps_[next_snap_]) ++next_snap_;
  }
  if (eps1_pct >= eps_end_) {
    finishing_ = true;
    f.observe = f.measure = true;
  }
}

std::string ShearStage::label_of(double eps1_pct) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "eps1_%05.2f_pct", eps1_pct);
  return buf;
}

std::vector<double> ShearStage::save() const {
  return {static_cast<double>(start_), L0_[0], L0_[1], L0_[2], next_out_, static_cast<double>(next_snap_),
          finishing_ ? 1.0 : 0.0, servo_[1].integral, servo_[2].integral, static_cast<double>(snap_due_),
          static_cast<double>(watch_.out_since(1)), static_cast<double>(watch_.out_since(2))};
}
void ShearStage::load(const std::vector<double>& s) {
  // 12 values; 10 before the servo budget was saved, 9 before the pending snapshot was saved
  if (s.size() != 12 && s.size() != 10 && s.size() != 9)
    throw InputError("checkpoint: shear stage state has the wrong size");
  if (s.size() == 12) {
    watch_.set_out_since(1, static_cast<long>(s[10]));
    watch_.set_out_since(2, static_cast<long>(s[11]));
  }
  // a snapshot decided at the checkpointed step is written at the next one: restore its label
  snap_due_ = s.size() >= 10 ? static_cast<long>(s[9]) : -1;
  snap_label_.clear();
  if (snap_due_ >= 0 && snap_due_ < static_cast<long>(snaps_.size())) snap_label_ = label_of(snaps_[snap_due_]);
  servo_[1].integral = s[7];
  servo_[2].integral = s[8];
  finishing_ = s[6] != 0;
  start_ = static_cast<long>(s[0]);
  L0_ = Vec3(s[1], s[2], s[3]);
  set_cap();
  next_out_ = s[4];
  next_snap_ = static_cast<std::size_t>(s[5]);
}
std::string ShearStage::status(const SyncData& d, const Walls& w) const {
  const WallStress s = WallStress::of(d, w);
  const Vec3 e = strains(w);
  const double p = s.sigma.mean();
  const double q = std::sqrt(0.5 * ((s.sigma[0] - s.sigma[1]) * (s.sigma[0] - s.sigma[1]) +
                                    (s.sigma[1] - s.sigma[2]) * (s.sigma[1] - s.sigma[2]) +
                                    (s.sigma[2] - s.sigma[0]) * (s.sigma[2] - s.sigma[0])));
  const double s2t = b_ * s.sigma[0] + (1 - b_) * sigma3_;
  return fmt("eps1 %.2f %%  eta %.3f  err s2 %+.2f%% s3 %+.2f%%", 100 * e[0], p > 0 ? q / p : 0.0,
             100 * (s.sigma[1] / s2t - 1), 100 * (s.sigma[2] / sigma3_ - 1));
}
double ShearStage::progress(const SyncData&, const Walls& w, long) const {
  return std::clamp(100.0 * strains(w)[0] / eps_end_, 0.0, 1.0);
}

}  // namespace dem
