#pragma once
/// The error measure of the closed loop (issue 7): measured and simulated curves on a common grid,
/// residuals normalised per quantity, weights from the calibration config.
///
/// Shear tests: grid eps1 = eps1_min, eps1_min + step, ... up to min(eps1_max, the test's last
/// strain); quantities q/sigma3 (sigma3 = nominal) and eps_v [%]. Isotropic tests: grid of
/// iso_points mean stresses, log-spaced over the measured loading envelope (running maximum of p);
/// quantity eps_v [%] relative to the first grid point, (e(p0) - e(p)) / (1 + e(p0)).
///
/// Residuals are (simulated - measured) / S, with S the root mean square of the measured quantity
/// over all calibration tests (floors: q/sigma3 0.1, eps_v 0.2 %), so the scale is fixed by the data
/// and the same for calibration and validation. Per test
///   E_t = sqrt( (w_q mean(r_q^2) + w_v mean(r_v^2)) / (w_q + w_v) )     (iso: sqrt(mean(r_e^2)))
/// and the objective over a set of tests J = sqrt(mean_t E_t^2).
#include <string>
#include <vector>

#include "dem/calib/calib_config.hpp"
#include "dem/calib/dataset.hpp"
#include "dem/calib/sim_runner.hpp"

namespace dem::calib {

/// A lab test on its comparison grid.
struct TestTarget {
  const LabTest* lab = nullptr;
  bool shear = true;
  std::vector<double> grid;   ///< eps1 [%] (shear) or p [kPa] (iso)
  std::vector<double> meas1;  ///< q/sigma3 (shear) or eps_v [%] (iso)
  std::vector<double> meas2;  ///< eps_v [%] (shear); empty for iso
  double e_ref = 0;           ///< iso: measured e at the first grid point
};

/// Normalisers of the residuals.
struct Scales {
  double q = 1.0;  ///< q/sigma3
  double v = 1.0;  ///< eps_v [%] of shear tests
  double e = 1.0;  ///< eps_v [%] of isotropic tests
};

/// Residual of one test (averaged over the seeds given).
struct TestResidual {
  std::vector<double> r1, r2;   ///< normalised residuals on the grid (r2 empty for iso)
  std::vector<double> sim1, sim2;  ///< simulated quantities on the grid (seed mean)
  double err = 0;     ///< E_t
  double rmse1 = 0, rmse2 = 0;  ///< normalised RMSE of each quantity
  double bias1 = 0, bias2 = 0;  ///< mean signed normalised residual
  bool failed = false;
  std::string error;
};

/// Linear interpolation of (x, y) at xq, holding the end values outside; x increasing.
double interp(const std::vector<double>& x, const std::vector<double>& y, double xq);
/// Mean curves of groups of `per_group` consecutive simulations (the synthesizer's several specimens
/// per lab test): each group's curve on its first member's x, the others' y interpolated there (a
/// curve that ends before x is held at its last value, as interp does). Scalars (e_iso, p_iso,
/// inertial number) are the group mean, n_particles and steps the first member's. per_group 1
/// returns the input. Every result must be ok and the count a multiple of per_group.
std::vector<SimResult> mean_curves(const std::vector<SimResult>& runs, std::size_t per_group);
/// Monotone loading envelope of an isotropic curve (points where p exceeds every earlier p).
void loading_envelope(const std::vector<double>& p, const std::vector<double>& e, std::vector<double>& pe,
                      std::vector<double>& ee);

TestTarget make_target(const LabTest& t, const CalibConfig& c);
Scales make_scales(const std::vector<TestTarget>& calibration);
/// Residual of a test from its simulations (one per seed). A failed simulation gives residual 3 per
/// point (a large but finite penalty so the optimiser can move away).
TestResidual residual(const TestTarget& t, const std::vector<const SimResult*>& sims, const Scales& s,
                      const CalibConfig& c);
/// J = sqrt(mean E_t^2).
double objective(const std::vector<TestResidual>& r);
/// The residuals of several tests as one weighted vector whose squared norm is J^2 (diagnosis).
std::vector<double> stacked(const std::vector<TestResidual>& r, const CalibConfig& c);
/// Which test and quantity each element of stacked() belongs to (block index = 2 test + quantity).
std::vector<int> stacked_blocks(const std::vector<TestResidual>& r);

}  // namespace dem::calib
