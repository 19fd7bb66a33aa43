// Hertz-Mindlin sub-model: its config keys (effects.hertz.*) onto the parameter table.
#include "dem/contact/models/hertz.hpp"

#include "dem/config/config.hpp"

namespace dem::models::hertz {

void configure(ContactTable& t, const Config& cfg) {
  if (!cfg.get_bool("effects.hertz.enabled")) return;
  const double E[2] = {cfg.get_real("effects.hertz.E_sand"), cfg.get_real("effects.hertz.E_rubber")};
  const double nu[2] = {cfg.get_real("effects.hertz.nu_sand"), cfg.get_real("effects.hertz.nu_rubber")};
  auto e_term = [&](int m) { return (1.0 - nu[m] * nu[m]) / E[m]; };
  auto g_term = [&](int m) { return 2.0 * (2.0 - nu[m]) * (1.0 + nu[m]) / E[m]; };
  const int pairs[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, -1}};  // ss, rs, rr, wall (sand vs rigid)
  for (int c = 0; c < kNumContactTypes; ++c) {
    ContactParams& q = t.type[c];
    q.normal = NormalModel::HertzMindlin;
    double ei = e_term(pairs[c][0]), gi = g_term(pairs[c][0]);
    if (pairs[c][1] >= 0) {
      ei += e_term(pairs[c][1]);
      gi += g_term(pairs[c][1]);
    }
    q.hz_E_eff = 1.0 / ei;
    q.hz_G_eff = 1.0 / gi;
  }
}

}  // namespace dem::models::hertz
