// The diagnosis' verdict (loop_verdict.hpp).
#include "loop_verdict.hpp"

namespace dem::calib::loop {

Verdict decide_verdict(const std::vector<Candidate>& cands, double J_null, double J_noise, const CalibConfig& c) {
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
  return v;
}

}  // namespace dem::calib::loop
