// Effect "viscous": rate-dependent contact damping, the dashpots of every particle-particle
// contact (law: include/dem/contact/models/dashpots.hpp).
#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Viscous final : public Effect {
 public:
  Viscous() {
    name = "viscous";
    law = "dashpots";
    title = "Rate-dependent (viscous) contact damping";
    physics = "normal and shear dashpots c = 2 beta sqrt(m* k) on every particle-particle contact (Cundall & Strack "
              "1979; docs/physics.md §8), beta the fraction of critical damping";
    params = {{"viscous.beta", 0, 0.9, 0, 0.3, false, "-"}};
  }
  std::vector<std::string> keys() const override {
    return {"contact.ss.beta_n", "contact.ss.beta_s", "contact.rs.beta_n",
            "contact.rs.beta_s", "contact.rr.beta_n", "contact.rr.beta_s"};
  }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext&) const override {
    for (const auto& k : keys()) cfg.set(k, v[0]);
  }
};

}  // namespace

const Effect& viscous() {
  static const Viscous e;
  return e;
}

}  // namespace dem::calib::effects
