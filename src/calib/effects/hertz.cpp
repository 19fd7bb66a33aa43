// Effect "hertz": the Hertz-Mindlin normal force (law: include/dem/contact/models/hertz.hpp),
// a switch; its moduli matched to the base linear stiffness at the reference force.
#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Hertz final : public Effect {
 public:
  Hertz() {
    name = "hertz";
    law = "hertz";
    title = "Hertz-Mindlin (pressure-dependent) contact stiffness";
    physics = "Fn = 4/3 E_eff sqrt(Rbar) g^1.5, kt = 8 G_eff sqrt(Rbar g) (Hertz 1882, Mindlin 1949; docs/physics.md §8); "
              "E_sand/E_rubber matched to the linear kn of contact.ss/rr.E_star at the reference force sigma_ref d^2";
    params = {{"hertz.on", 0, 1, 0, 1, true, "switch"}};
  }
  std::vector<std::string> keys() const override {
    return {"effects.hertz.enabled", "effects.hertz.E_sand", "effects.hertz.E_rubber"};
  }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext& c) const override {
    if (v[0] < 0.5) {
      cfg.set("effects.hertz.enabled", false);
      return;
    }
    const double sigma = c.sigma_ref_kPa * 1e3;
    cfg.set("effects.hertz.enabled", true);
    const double ds = d50_of(cfg, "sample.sand_psd"), dr = d50_of(cfg, "sample.rubber_psd");
    const double nus = cfg.get_real("effects.hertz.nu_sand"), nur = cfg.get_real("effects.hertz.nu_rubber");
    // sand-sand: E_eff of two equal sand spheres = E / (2 (1 - nu^2)) (models::hertz::configure)
    const double Es = hertz_matched_E_eff(linear_kn_equal(cfg.get_real("contact.ss.E_star"), ds / 2), ds / 4,
                                          reference_force(sigma, ds));
    const double Er = hertz_matched_E_eff(linear_kn_equal(cfg.get_real("contact.rr.E_star"), dr / 2), dr / 4,
                                          reference_force(sigma, dr));
    cfg.set("effects.hertz.E_sand", Es * 2.0 * (1.0 - nus * nus));
    cfg.set("effects.hertz.E_rubber", Er * 2.0 * (1.0 - nur * nur));
  }
};

}  // namespace

const Effect& hertz() {
  static const Hertz e;
  return e;
}

}  // namespace dem::calib::effects
