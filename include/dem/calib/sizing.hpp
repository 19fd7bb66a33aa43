#pragma once
/// The loop's budget from its own seed scatter (diagnosis.sizing = "auto", docs/calibration.md
/// "Resolving power"): before it calibrates, the loop runs diagnosis.sizing_seeds samples of every
/// calibration test at the start point and measures, per test, the scatter of one sample's peak
/// q/sigma3 (relative, %) and of its eps_v at the end of the strain range (absolute, %). The change
/// a mean over K samples resolves in one test is
///     floor(K) = z sd / sqrt(K),   z = kResolveZ (two standard deviations),
/// with sd the pooled scatter over the tests (root mean of the per-test variances). The loop takes
/// the smallest K with floor(K) <= diagnosis.resolve for both quantities (at least the configured
/// number of calibration seeds). Candidates are compared at common seeds, so the scatter of a
/// difference between two models is at most that of one model: the floor is conservative.
/// The number of simulations a loop at K samples needs is estimated from its configuration
/// (estimate_simulations); a K beyond diagnosis.max_samples or beyond run.max_simulations is
/// "not resolvable at this budget", with the K and the simulations that would resolve it.
#include <string>
#include <vector>

namespace dem::calib {

inline constexpr double kResolveZ = 2.0;

/// One test's scatter over the sizing samples.
struct TestScatter {
  std::string test_id;
  double sd_q_pct = 0;     ///< sd of the peak q/sigma3, % of its mean (shear tests; 0 otherwise)
  double sd_v_pct = 0;     ///< sd of eps_v at the end of the range [%]
  bool shear = true;
};

/// The sample standard deviation (n - 1) of v; 0 for fewer than two values.
double sample_sd(const std::vector<double>& v);

/// What the sizing chose and why.
struct Sizing {
  bool done = false;            ///< diagnosis.sizing = "auto" ran
  double resolve_q_pct = 5, resolve_v_pct = 0.2;
  int seeds_measured = 0;
  std::vector<TestScatter> tests;
  double sd_q_pct = 0, sd_v_pct = 0;  ///< pooled over the tests
  int samples = 1;              ///< chosen samples per test (calibration.seeds from 1)
  int samples_needed = 1;       ///< what the resolve asks for (> samples when capped)
  double floor_q_pct = 0, floor_v_pct = 0;  ///< at the chosen samples
  long simulations = 0;         ///< estimated for the loop at `samples`
  long simulations_needed = 0;  ///< estimated at samples_needed
  bool resolvable = true;       ///< samples_needed within diagnosis.max_samples and run.max_simulations
  std::string why;              ///< the sentence for the report and the log
};

/// The pooled scatter of one sample over the tests (root mean of the per-test variances; q over
/// the shear tests only): sets tests, sd_q_pct, sd_v_pct and seeds_measured of a Sizing.
Sizing pool_scatter(std::vector<TestScatter> tests, int seeds_measured);

/// Pools the per-test scatter and chooses the samples per test. k_configured: the configured
/// number of calibration seeds (the minimum); k_max: diagnosis.max_samples; sims_per_sample and
/// sims_fixed: the loop's estimated simulations per sample of each test and those that do not
/// grow with K (density tables, noise seeds); max_simulations: run.max_simulations (0: no cap).
Sizing choose_samples(std::vector<TestScatter> tests, int seeds_measured, double resolve_q_pct, double resolve_v_pct,
                      int k_configured, int k_max, long sims_per_sample, long sims_fixed, long max_simulations);

/// floor(K) = z sd / sqrt(K).
double resolve_floor(double sd, int K);
/// The smallest K >= 1 with resolve_floor(sd, K) <= resolve.
int samples_for(double sd, double resolve);

}  // namespace dem::calib
