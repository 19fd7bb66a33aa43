#pragma once
// The diagnosis' verdict (internal to src/calib/): which confirmed candidate, if any, the loop adds,
// and the sentence the report gives for it.
#include <vector>

#include "dem/calib/calib_config.hpp"
#include "loop_result.hpp"

namespace dem::calib::loop {

/// The verdict on the confirmed candidates `cands` against the null model's objective J_null and the
/// noise-only J_noise. Nothing is explained when J_null <= J_noise: the best base model already
/// fits to within the seed scatter, and below it a whitened score can still be large for a J lower
/// by a per cent or two (the whitening trusts blocks whose scatter a few seeds underestimate).
/// Otherwise the winner is select_winner's (diagnosis.hpp): it beats the noise (whitened, penalised,
/// against the null refit), lowers J itself (whitening weights blocks by their seed scatter, and a
/// step can lower that sum while J rises), explains diagnosis.min_explained of the residual beyond
/// the noise, and does not end with its effect off. Without a winner the sentence names every
/// candidate that beat the noise and why it was not added.
/// With diagnosis.gate = paired the noise-only J does not gate: the winner lowers J on the
/// calibration seeds and its paired improvement at the fresh seeds (Candidate::paired) has a
/// positive lower confidence bound; the largest mean improvement wins. With fewer than two fresh
/// seeds the verdict is "not resolvable at this budget".
/// Without a winner the sentence also names the candidates these tests cannot separate from the
/// base parameters (Candidate::sep): "no effect" is then not "none of these effects".
/// With a resolving power `floor` (diagnosis.sizing = auto: floor_at the calibrated point) that
/// does not reach diagnosis.resolve, a verdict without a winner is "not resolvable at this budget",
/// with the samples that would resolve it.
Verdict decide_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c,
                       const Sizing* floor = nullptr);
/// The gate's verdict alone (decide_verdict without the resolving-power rule).
Verdict gate_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c);

}  // namespace dem::calib::loop
