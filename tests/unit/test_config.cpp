#include <gtest/gtest.h>

#include "dem/config/config.hpp"
#include "dem/core/error.hpp"

using namespace dem;

TEST(Config, DefaultsMatchTable2) {
  Config c;
  EXPECT_DOUBLE_EQ(c.get_real("contact.rr.E_star"), 3.5e4);
  EXPECT_DOUBLE_EQ(c.get_real("contact.ss.E_star"), 1.0e8);
  EXPECT_DOUBLE_EQ(c.get_real("contact.rs.E_star"), 8.0e6);
  EXPECT_DOUBLE_EQ(c.get_real("contact.wall.E_star"), 1.0e8);
  EXPECT_DOUBLE_EQ(c.get_real("contact.ss.mu"), 0.335);
  EXPECT_DOUBLE_EQ(c.get_real("contact.rr.mu_r"), 1.0);
  EXPECT_DOUBLE_EQ(c.get_real("integration.local_damping"), 0.7);
}

TEST(Config, FileAndOverride) {
  Config c = Config::from_string("[shear]\nb = 0.2\n[sample]\nseed = 7\n");
  EXPECT_DOUBLE_EQ(c.get_real("shear.b"), 0.2);
  EXPECT_EQ(c.get_int("sample.seed"), 7);
  c.set_override("shear.b=0.4");
  EXPECT_DOUBLE_EQ(c.get_real("shear.b"), 0.4);
  c.set_override("decomposition.method=metis");
  EXPECT_EQ(c.get_string("decomposition.method"), "metis");
  c.set_override("shear.inertial_number = 5e-4");
  EXPECT_DOUBLE_EQ(c.get_real("shear.inertial_number"), 5e-4);
}

static std::string error_of(const std::string& toml) {
  try {
    Config::from_string(toml, "cfg.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, RejectsBadInputNamingTheKey) {
  EXPECT_NE(error_of("[shear]\nbee = 0.2\n").find("unknown key 'shear.bee'"), std::string::npos);
  EXPECT_NE(error_of("[shear]\nb = 1.5\n").find("'shear.b' = 1.5 is out of range; valid range [0, 1]"), std::string::npos);
  EXPECT_NE(error_of("[shear]\nb = \"half\"\n").find("'shear.b' must be a number"), std::string::npos);
  EXPECT_NE(error_of("[isotropic]\nsigma0_kPa = 0\n").find("'isotropic.sigma0_kPa'"), std::string::npos);
  EXPECT_NE(error_of("[isotropic]\nsigma0_kPa = -5\n").find("out of range"), std::string::npos);
  EXPECT_NE(error_of("[sample]\nrubber_content_pct = 100\n").find("valid range [0, 100)"), std::string::npos);
  EXPECT_NE(error_of("[sample]\nsand_psd = [[1.0, 0], [0.9, 50], [2.0, 100]]\n").find("diameters must increase"),
            std::string::npos);
  EXPECT_NE(error_of("[sample]\nsand_psd = [[1.0, 0], [1.5, 60], [1.7, 40], [2.0, 100]]\n").find("must not decrease"),
            std::string::npos);
  EXPECT_NE(error_of("[decomposition]\nmethod = \"zoltan\"\n").find("'cartesian' 'metis'"), std::string::npos);
  EXPECT_NE(error_of("this is not toml").find("not valid TOML"), std::string::npos);
  EXPECT_NE(error_of("[sample]\nbox_mm = [80, 39.1]\n").find("must have 3 elements"), std::string::npos);
}

TEST(Config, OverrideErrors) {
  Config c;
  EXPECT_THROW(c.set_override("shear.b"), InputError);
  EXPECT_THROW(c.set_override("nope.x=1"), InputError);
  EXPECT_THROW(c.set_override("shear.b=-0.1"), InputError);
  EXPECT_THROW(c.set_override("sample.seed=1.5"), InputError);
}

TEST(Config, ValidateSmallBox) {
  Config c;
  c.set_override("sample.scale=0.05");
  try {
    c.validate();
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample.scale"), std::string::npos);
  }
}

TEST(Config, TomlRoundTrip) {
  Config c;
  c.set_override("shear.b=0.8");
  c.set_override("sample.rubber_content_pct=30");
  const Config d = Config::from_string(c.to_toml(true));
  EXPECT_EQ(d.to_toml(), c.to_toml());
  EXPECT_NE(c.non_defaults().find("shear.b = 0.8"), std::string::npos);
}
