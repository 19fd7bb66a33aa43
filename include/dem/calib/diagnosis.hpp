#pragma once
/// Residual diagnosis (issue 7 item 3): which candidate effect explains the residual of the
/// calibrated base model beyond what refitting the base parameters can, and does it beat the noise.
///
/// Everything works on the stacked residual vector r (objective.hpp: |r|^2 = J^2), WHITENED by the
/// noise: the seed scatter of the calibrated model (extra sample seeds at the optimum) gives a
/// standard deviation per block (test x quantity), and its lag-1 autocorrelation along the grid an
/// effective number of independent points n_eff (AR(1): n (1 - rho)/(1 + rho) per block).
///
/// Screening of effect e (linearised): with J_b the finite-difference Jacobian of r with respect to
/// the base parameters and s_e = dr/d(theta_e) at theta_e = off, project both r0 and s_e onto the
/// complement of span(J_b) (P = I - J_b J_b^+) and take the best step along P s_e within the
/// effect's bounds:
///     delta_e = clip(-(P s_e . P r0) / |P s_e|^2),   gain = |P r0|^2 - |P r0 + delta_e P s_e|^2
/// (a switch is screened at delta_e = 1). In noise units Delta chi^2 = gain n_eff / n, and the
/// criterion subtracts the parameter penalty: AIC 2 k, BIC k ln n_eff. A confirming solver run at
/// the Gauss-Newton point (theta_b + delta_b, theta_e + delta_e) then measures the real gain.
#include <string>
#include <vector>

namespace dem::calib {

/// Noise of the stacked residual (of the mean over K seeds).
struct NoiseModel {
  std::vector<double> sd;   ///< per element
  std::vector<double> block_sd;  ///< per block (one seed)
  std::vector<double> block_rho; ///< lag-1 autocorrelation per block
  double n_eff = 1;         ///< effective number of independent elements
  int n = 0;
  int n_seeds = 0;          ///< seeds the scatter was measured with
  /// The stacked norm^2 the noise alone gives: sum sd^2 (what J^2 would be for a perfect model).
  double noise_ssr() const;
};

/// per_seed[s] = stacked residual of seed s (single-seed simulations); blocks from stacked_blocks();
/// k_mean = number of seeds the residual being judged averages over.
NoiseModel estimate_noise(const std::vector<std::vector<double>>& per_seed, const std::vector<int>& blocks,
                          int k_mean);

struct ScreenResult {
  double gain = 0;           ///< whitened SSR reduction (linearised)
  double base_ssr = 0;       ///< |P r0|^2 (whitened): what a base refit leaves
  double frac_explained = 0; ///< gain / base_ssr
  double delta_e = 0;        ///< step of the effect parameter
  std::vector<double> delta_b;  ///< accompanying base step (normalised coordinates)
  double dchi2 = 0;          ///< gain n_eff / n
  double penalised = 0;      ///< dchi2 - penalty
  bool wrong_sign = false;   ///< the residual asks for the effect with the sign it cannot have
  double signal_ssr = 0;     ///< |W s|^2: the effect's whitened signature per unit step
  double free_ssr = 0;       ///< |P W s|^2: the part of it no base refit can absorb
};

/// What the tests at hand let the loop tell apart. An effect at a plausible size delta (its
/// registry probe) moves the whitened residual by delta W s; a refit of the base parameters absorbs
/// the part in span(J_b), and what is left, dchi2 = delta^2 |P W s|^2 n_eff / n in noise units, is
/// all any fit can see of it:
///   separable          dchi2 above the criterion's penalty by kSeparableMargin
///   weakly separable   dchi2 above the penalty
///   not separable      at or below it: from these tests the base parameters stand in for it
struct Separability {
  double share = 0;  ///< |P W s|^2 / |W s|^2: the share of the signature the base cannot absorb
  double dchi2 = 0;  ///< at the probe size, in noise units
  std::string verdict;
};
inline constexpr double kSeparableMargin = 9.0;  ///< three noise standard deviations of a one-parameter gain
Separability separability(const ScreenResult& s, double delta, const NoiseModel& noise, int k, const std::string& criterion);

/// r0: stacked residual; Jb: columns = d r / d u_j (normalised base coordinates); s: d r / d theta_e;
/// [lo, hi] = allowed range of delta_e; discrete: evaluate at delta_e = hi (a switch);
/// k = parameters the effect adds; criterion "aic" | "bic".
ScreenResult screen_effect(const std::vector<double>& r0, const std::vector<std::vector<double>>& Jb,
                           const std::vector<double>& s, double lo, double hi, bool discrete, const NoiseModel& noise,
                           int k, const std::string& criterion);

/// A candidate after its confirming refit, as the winner rule sees it.
struct ConfirmedCandidate {
  bool confirmed = false;  ///< it was refitted (otherwise never the winner)
  bool at_off = false;     ///< its refit ended with the effect off (effect_is_off): a base-model point
  double penalised = 0;    ///< whitened gain over the null model minus the parameter penalty
  double J = 0;            ///< its objective after the refit
};

/// Share of the systematic residual a model with objective J explains: (J_null^2 - J^2) /
/// (J_null^2 - J_noise^2), the part of J_null^2 above the noise-only level (0 if there is none).
double explained_share(double J, double J_null, double J_noise);

/// The winner of the diagnosis, or -1: the confirmed candidate with the largest penalised gain among
/// those that beat the noise (penalised > 0), lower the objective below the null model's J_null,
/// explain at least `min_explained` of the systematic residual (explained_share), and do not end
/// with their effect off; and none at all when J_null <= J_noise (the base model already fits to
/// within the seed scatter: nothing is left to explain).
int select_winner(const std::vector<ConfirmedCandidate>& c, double J_null, double J_noise, double min_explained);

/// Identifiability (dem_calibrate --identify): how low the seed scatter lets the objective of the
/// mean of K DEM samples fall against the lab curves. per_seed[s] = stacked residual of the TRUE
/// model at sample seed s (S >= 2 seeds). With r_bar the seed mean,
///   A = sum_i var_s(r_s,i)  (unbiased: 1/(S-1)),  the part that falls as 1/K (the DEM samples' scatter),
///   B = max(0, |r_bar|^2 - A/S),                    the part that does not (the lab specimens'
///                                                  own scatter, measurement noise, any mapping bias),
/// and the expected J of the mean of K samples is J(K) = sqrt(B + A/K).
struct SeedFloor {
  double A = 0, B = 0;
  int n_seeds = 0;
  double J(int K) const;
  /// The lab's curves are the mean of n_lab specimens of the same material plus measurement noise.
  /// When the specimens scatter as the loop's samples do, that mean sits off the material's own by
  /// A / n_lab on average, so B should be about A / n_lab + noise2, with noise2 = J^2 of the truth on
  /// the lab's own specimens (the measurement noise, which no loop sample averages out).
  /// lab_draw = max(0, B - noise2) / (A / n_lab): ~1 for an average draw of specimens, >> 1 for a draw
  /// whose mean is off. 0 when A = 0. A truth that does not reproduce the lab on its own specimens has
  /// noise2 >= B (the difference is in noise2, not in the draw) and scores 0.
  double lab_draw(int n_lab, double noise2) const;
  /// J(K) with an average draw of n_lab lab specimens in place of the measured B:
  /// sqrt(noise2 + A / n_lab + A / K).
  double J_average_draw(int K, int n_lab, double noise2) const;
};
SeedFloor seed_floor(const std::vector<std::vector<double>>& per_seed);
/// --identify flags a lab draw above this: B - noise2 more than 4 x A / n_lab, a value that random splits of
/// seeds into "lab" specimens and loop samples exceed about one time in ten.
constexpr double kLabDrawFlag = 4.0;

/// The lowest final / base ratio a loop can reach when the base model leaves the unabsorbable part U
/// of the effect (its J after a base refit with common random numbers) on top of the floor F:
/// F / sqrt(U^2 + F^2) (a base model scores about sqrt(U^2 + F^2), a perfect one F). 1 when both are 0.
double best_ratio(double U, double F);

/// The smallest K (number of DEM samples per test in calibration.seeds) with best_ratio(U, f.J(K)) <=
/// target, searching K = 1 .. k_max; 0 when none reaches it (the part B alone is too large: more lab
/// specimens, a larger sample or a stronger effect are needed, not more seeds).
int seeds_needed(const SeedFloor& f, double U, double target, int k_max = 1024);

/// The paired gate: a candidate's improvement over the null model at sample seeds that neither was
/// fitted at, with common random numbers (the same samples for both): d_s = J_null(s) - J_cand(s).
/// lower = mean(d) - t sd(d) / sqrt(n), t the one-sided Student t quantile at `confidence` with
/// n - 1 degrees of freedom. The seed scatter that both models share cancels in d_s, so the gate
/// sees an improvement far smaller than the scatter of J itself.
struct PairedGain {
  int n = 0;               ///< seeds
  double mean = 0, sd = 0; ///< of d_s (sd: n - 1 in the denominator; 0 for n = 1)
  double lower = 0;        ///< the lower confidence bound (-inf for n < 2: nothing is resolved)
  double confidence = 0;
  bool resolved() const { return n >= 2 && lower > 0; }
};
PairedGain paired_gain(const std::vector<double>& J_null, const std::vector<double>& J_cand, double confidence);

/// Whitened SSR, |r / sd|^2.
double whitened_ssr(const std::vector<double>& r, const NoiseModel& noise);
/// Parameter penalty of the criterion.
double penalty(int k, const NoiseModel& noise, const std::string& criterion);

}  // namespace dem::calib
