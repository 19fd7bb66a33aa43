// Effect "assembly": the density state of the preparation (a state effect): the sample is made
// from a sparser cloud with the preparation friction acting while the grains grow.
#include <algorithm>
#include <cmath>
#include <string>

#include "dem/core/error.hpp"
#include "dem/particles/sample_generator.hpp"
#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Assembly final : public Effect {
 public:
  Assembly() {
    name = "assembly";
    kind = EffectKind::State;
    title = "Loose assembly (density state of the preparation)";
    physics = "the sample is generated at porosity n + dn (n from sample.porosity_table) and assembled with the "
              "preparation friction already acting while the grains grow and the walls close in, so that a "
              "frictional preparation stays looser than the critical state (the 'frictional isotropic "
              "compression' preparation of DEM element tests, e.g. Thornton 2000, Salot et al. 2009); the box is "
              "scaled by ((1 - n) / (1 - n - dn))^(1/3) so the particle count stays that of the base protocol; "
              "parameter dn, the rise of the generation porosity";
    params = {{"assembly.dn", 0, 0.2, 0, 0.1, false, "-"}};
  }
  bool applicable(const EffectContext& c) const override { return c.has_shear; }
  std::vector<std::string> keys() const override {
    return {"sample.porosity_table", "sample.scale", "rearrange.mu", "rearrange.mu_r"};
  }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext&) const override {
    if (!(v[0] > 0)) return;  // off: the base protocol, bit for bit
    Table2D t = cfg.get_table("sample.porosity_table");
    const double rc = cfg.get_real("sample.rubber_content_pct");
    const double n = porosity_for_rc(t, rc);
    if (!(n + v[0] < 0.9))
      throw InputError("effect assembly: generation porosity " + std::to_string(n) + " + dn " + std::to_string(v[0]) +
                       " is not below 0.9");
    for (auto& row : t) row[1] += v[0];
    cfg.set("sample.porosity_table", t);
    cfg.set("sample.scale", cfg.get_real("sample.scale") * std::cbrt((1.0 - n) / (1.0 - n - v[0])));
    // the preparation friction acts from the first contact on (the base protocol grows frictionless)
    cfg.set("rearrange.mu", std::min(cfg.get_real("isotropic.mu_ss"), cfg.get_real("isotropic.mu_rs")));
    const double mr = cfg.get_real("isotropic.mu_r_ss");
    cfg.set("rearrange.mu_r", mr >= 0 ? mr : cfg.get_real("contact.ss.mu_r"));
  }
};

}  // namespace

const Effect& assembly() {
  static const Assembly e;
  return e;
}

}  // namespace dem::calib::effects
