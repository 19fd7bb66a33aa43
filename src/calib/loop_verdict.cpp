// The diagnosis' verdict (loop_verdict.hpp).
#include "loop_verdict.hpp"

namespace dem::calib::loop {

namespace {

/// Without a winner: the candidates these tests cannot tell from the base parameters (Candidate::sep),
/// so that "no effect" is not read as "none of these effects": "" when every one is separable.
std::string separability_note(const std::vector<Candidate>& cands) {
  std::string no, weak;
  for (const auto& cd : cands) {
    if (cd.sep.verdict == "not separable") no += (no.empty() ? "" : ", ") + cd.e->name;
    if (cd.sep.verdict == "weakly separable") weak += (weak.empty() ? "" : ", ") + cd.e->name;
  }
  if (no.empty() && weak.empty()) return "";
  return std::string("; from these tests") + (no.empty() ? "" : " not separable from the base parameters: " + no) +
         (!no.empty() && !weak.empty() ? ";" : "") + (weak.empty() ? "" : " weakly separable: " + weak);
}

/// diagnosis.gate = paired: the winner lowers J on the calibration seeds and its improvement at the
/// fresh seeds has a positive lower confidence bound; the largest mean improvement wins.
Verdict paired_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c) {
  Verdict v;
  v.J_noise = J_noise;
  v.beyond_noise = J_null > J_noise;
  const std::size_t n = c.noise_seeds.size();
  if (n < 2) {
    v.text = "not resolvable at this budget: the paired gate compares each candidate with the null model at fresh "
             "sample seeds and needs two diagnosis.noise_seeds or more (has " + std::to_string(n) + ")";
    return v;
  }
  std::string seen;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const Candidate& cd = cands[k];
    if (!cd.confirmed || cd.at_off) continue;
    seen += (seen.empty() ? "" : ", ") + cd.e->name + " (dJ " + fixed(cd.paired.mean, 4) + " +- " + fixed(cd.paired.sd, 4) +
            ", lower bound " + fixed(cd.paired.lower, 4) + (cd.J_conf < J_null ? "" : "; raises J on the calibration seeds") + ")";
    if (!cd.paired.resolved() || !(cd.J_conf < J_null)) continue;
    if (v.winner < 0 || cd.paired.mean > cands[static_cast<std::size_t>(v.winner)].paired.mean) v.winner = static_cast<int>(k);
  }
  const std::string conf = fixed(100 * c.gate_confidence, 0) + " %";
  if (v.winner >= 0) {
    const Candidate& w = cands[static_cast<std::size_t>(v.winner)];
    v.text = "the residual points to '" + w.e->name + "' (" + w.e->title + "): at the " + std::to_string(n) +
             " fresh seeds it lowers J by " + fixed(w.paired.mean, 4) + " +- " + fixed(w.paired.sd, 4) + " against the " +
             (c.confirm_null ? "null refit" : "base model") + " (" + conf + " lower bound " + fixed(w.paired.lower, 4) +
             " > 0), J " + fixed(J_null, 4) + " -> " + fixed(w.J_conf, 4) + " after its confirming recalibration";
  } else {
    v.text = "no effect is added (not resolved at this budget): no candidate's improvement over the null model at the " +
             std::to_string(n) + " fresh seeds is beyond its scatter (" + conf + " lower bound <= 0)" +
             (seen.empty() ? std::string() : ": " + seen) + separability_note(cands);
  }
  return v;
}

}  // namespace

Verdict decide_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c,
                       const Sizing* floor) {
  Verdict v = gate_verdict(cands, J_null, J_noise, c);
  // a loop that sized itself does not call "no effect" below what its samples resolve
  if (v.winner < 0 && floor && !floor->resolvable) v.text = "not resolvable at this budget: " + floor->why + "; " + v.text;
  return v;
}

Verdict gate_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c) {
  if (c.gate == "paired") return paired_verdict(cands, J_null, J_noise, c);
  Verdict v;
  v.J_noise = J_noise;
  v.beyond_noise = J_null > J_noise;
  std::vector<ConfirmedCandidate> cc;
  for (const auto& cd : cands) cc.push_back({cd.confirmed, cd.at_off, cd.pen_conf, cd.J_conf});
  v.winner = select_winner(cc, J_null, J_noise, c.min_explained);
  if (!v.beyond_noise) {
    v.text = "no effect is added: the base model fits to within the noise (J " + fixed(J_null, 4) + " <= noise-only J " +
             fixed(J_noise, 4) + ")";
  } else if (v.winner >= 0) {
    const Candidate& w = cands[static_cast<std::size_t>(v.winner)];
    v.text = "the residual points to '" + w.e->name + "' (" + w.e->title + "): confirmed " + c.criterion + " gain " +
             num(w.pen_conf, 4) + " noise units over the " + (c.confirm_null ? "null refit" : "base model") + ", J " +
             fixed(J_null, 4) + " -> " + fixed(w.J_conf, 4) + " after its confirming recalibration";
  } else {
    std::string raised, small;
    for (const auto& cd : cands) {
      if (!cd.confirmed || cd.at_off || !(cd.pen_conf > 0)) continue;
      if (!(cd.J_conf < J_null))
        raised += (raised.empty() ? "" : ", ") + cd.e->name + " (J " + fixed(J_null, 4) + " -> " + fixed(cd.J_conf, 4) + ")";
      else
        small += (small.empty() ? "" : ", ") + cd.e->name + " (J " + fixed(J_null, 4) + " -> " + fixed(cd.J_conf, 4) + ": " +
                 fixed(100 * explained_share(cd.J_conf, J_null, J_noise), 1) + " %)";
    }
    v.text = "no effect is added: ";
    if (raised.empty() && small.empty()) v.text += "no candidate beats the noise";
    if (!small.empty())
      v.text += "no candidate explains " + fixed(100 * c.min_explained, 0) +
                " % of the residual beyond the noise (diagnosis.min_explained); " + small;
    if (!raised.empty())
      v.text += std::string(small.empty() ? "" : "; ") + raised + " lowered the noise-whitened residual but raised J";
  }
  if (v.winner < 0) v.text += separability_note(cands);
  return v;
}

}  // namespace dem::calib::loop
