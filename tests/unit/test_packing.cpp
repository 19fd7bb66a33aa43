// The LAMMPS data-file reader (peer cross-checks): the title line is skipped whatever words it
// holds, header keywords are found, the Atoms rows are read exactly and reading stops after the
// announced number of atoms (a Velocities section may follow).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "dem/core/error.hpp"
#include "dem/io/packing.hpp"

using namespace dem;

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}
}  // namespace

TEST(Packing, TitleLineIsSkippedEvenWithHeaderWords) {
  // LAMMPS ignores the first line; before the fix a title with "atoms" set the atom count to 0
  // (the header line was then ignored) and a title with "xlo" overwrote the box.
  const std::string path = write_temp("title_words.data",
                                      "7 atoms, -1 2 xlo xhi: the title line may say anything\n"
                                      "\n"
                                      "2 atoms\n"
                                      "1 atom types\n"
                                      "\n"
                                      "-0.01 0.02 xlo xhi\n"
                                      "-0.01 0.02 ylo yhi\n"
                                      "-0.01 0.02 zlo zhi\n"
                                      "\n"
                                      "Atoms # sphere\n"
                                      "\n"
                                      "5 1 0.0015 2620.0 0.004175422654577075 0.007445142022826441 0.005365622903182204\n"
                                      "9 2 0.004 1330 0.001 0.002 0.003\n"
                                      "\n"
                                      "Velocities\n"
                                      "\n"
                                      "5 0.1 0.2 0.3 1 2 3\n"
                                      "9 0 0 0 0 0 0\n");
  const Packing p = read_lammps_data(path, {2});
  ASSERT_EQ(p.particles.size(), 2u);
  EXPECT_EQ(p.particles[0].id, 5);
  EXPECT_EQ(p.particles[0].mat, Material::Sand);
  EXPECT_EQ(p.particles[0].radius0, 0.5 * 0.0015);
  EXPECT_EQ(p.particles[0].x[0], 0.004175422654577075);  // exact decimal round trip
  EXPECT_EQ(p.particles[0].x[2], 0.005365622903182204);
  EXPECT_EQ(p.particles[1].id, 9);
  EXPECT_EQ(p.particles[1].mat, Material::Rubber);
  EXPECT_DOUBLE_EQ(p.particles[1].mass, sphere_mass(1330.0, 0.002));
  EXPECT_EQ(p.data_box.lo[0], -0.01);
  EXPECT_EQ(p.data_box.hi[0], 0.02);
  std::remove(path.c_str());
}

TEST(Packing, TruncatedAtomsSectionIsAnError) {
  const std::string path = write_temp("truncated.data", "title\n\n3 atoms\n\nAtoms\n\n1 1 0.001 2620 0 0 0\n");
  EXPECT_THROW(read_lammps_data(path), InputError);
  std::remove(path.c_str());
}
