// Effect "cohesion": a constant pull-off force (law: include/dem/contact/models/cohesion.hpp),
// expressed as f = Fc / (sigma_ref d50^2).
#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Cohesion final : public Effect {
 public:
  Cohesion() {
    name = "cohesion";
    law = "cohesion";
    title = "Inter-particle cohesion (pull-off force)";
    physics = "contacts hold in tension down to Fn = -Fc, friction limits on Fn + Fc (docs/physics.md §8; constant Fc); "
              "parameter f = Fc / (sigma_ref d50^2)";
    params = {{"cohesion.f", 0, 2.0, 0, 0.2, false, "-"}};
  }
  std::vector<std::string> keys() const override { return {"effects.cohesion.F"}; }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext& c) const override {
    const double ds = d50_of(cfg, "sample.sand_psd");
    cfg.set("effects.cohesion.F", v[0] * reference_force(c.sigma_ref_kPa * 1e3, ds));
  }
};

}  // namespace

const Effect& cohesion() {
  static const Cohesion e;
  return e;
}

}  // namespace dem::calib::effects
