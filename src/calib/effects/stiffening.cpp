// Effect "stiffening": rubber strain-stiffening (law: include/dem/contact/models/stiffening.hpp),
// expressed as the relative stiffness rise s at the reference overlap.
#include <algorithm>
#include <cmath>

#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Stiffening final : public Effect {
 public:
  Stiffening() {
    name = "stiffening";
    law = "stiffening";
    title = "Rubber strain-stiffening";
    physics = "contacts with rubber: Fn = kn g (1 + c (g/Rbar)^m) (docs/physics.md §8); parameter s = c (g_ref/Rbar)^m, the "
              "relative stiffness rise at the reference overlap g_ref = sigma_ref d_r^2 / kn_rr";
    params = {{"stiffening.s", 0, 10.0, 0, 0.5, false, "-"}};
  }
  bool applicable(const EffectContext& c) const override { return c.has_rubber; }
  std::vector<std::string> keys() const override { return {"effects.stiffening.c"}; }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext& c) const override {
    const double dr = d50_of(cfg, "sample.rubber_psd");
    const double kn = linear_kn_equal(cfg.get_real("contact.rr.E_star"), dr / 2);
    const double g_rel = std::clamp(reference_force(c.sigma_ref_kPa * 1e3, dr) / kn / (dr / 4), 1e-3, 1.0);
    cfg.set("effects.stiffening.c", v[0] / std::pow(g_rel, cfg.get_real("effects.stiffening.m")));
  }
};

}  // namespace

const Effect& stiffening() {
  static const Stiffening e;
  return e;
}

}  // namespace dem::calib::effects
