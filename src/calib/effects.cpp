// The effect registry (docs/physics.md §8): the list of the effects, each in its own file in
// src/calib/effects/, and the scale relations they share.
#include "dem/calib/effects.hpp"

#include "effects/effect_list.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "dem/core/error.hpp"
#include "dem/particles/sample_generator.hpp"

namespace dem::calib {

double linear_kn_equal(double E_star, double R) { return E_star * std::numbers::pi * R * R / (2.0 * R); }

double hertz_matched_E_eff(double kn, double R_eff, double F) { return std::sqrt(kn * kn * kn / (6.0 * R_eff * F)); }

bool effect_is_off(const std::vector<double>& ev, const std::vector<EffectParam>& params) {
  if (ev.size() != params.size()) throw InputError("effect_is_off: " + std::to_string(ev.size()) + " values for " +
                                                   std::to_string(params.size()) + " parameters");
  for (std::size_t i = 0; i < ev.size(); ++i)
    if (!(std::fabs(ev[i] - params[i].off) <= 1e-9 * (params[i].hi - params[i].lo))) return false;
  return true;
}

const char* effect_kind_name(EffectKind k) {
  switch (k) {
    case EffectKind::Contact: return "contact";
    case EffectKind::Boundary: return "boundary";
    case EffectKind::State: return "state";
  }
  return "contact";
}

bool Effect::applicable(const EffectContext&) const { return true; }

void Effect::apply(Config& cfg, const std::vector<double>& v, const EffectContext& c) const {
  if (v.size() != params.size())
    throw InputError("effect " + name + ": " + std::to_string(params.size()) + " parameter(s), got " +
                     std::to_string(v.size()));
  set(cfg, v, c);
}

double d50_of(const Config& cfg, const char* key) { return Psd(cfg.get_table(key), key).quantile(0.5); }

const std::vector<const Effect*>& effect_registry() {
  // one line per effect, in the report's order; each effect is its own file in src/calib/effects/
  static const std::vector<const Effect*> r = {&effects::hertz(),      &effects::platen(),   &effects::viscous(),
                                               &effects::stiffening(), &effects::cohesion(), &effects::assembly()};
  return r;
}

const Effect& find_effect(const std::string& name) {
  std::string valid;
  for (const Effect* e : effect_registry()) {
    if (e->name == name) return *e;
    valid += (valid.empty() ? "" : ", ") + e->name;
  }
  throw InputError("unknown effect '" + name + "' (valid: " + valid + ")");
}

}  // namespace dem::calib
