// GoogleTest main shared by the test binaries: MPI is initialised once; on ranks other than 0
// the default printer is silenced so that np > 1 output stays readable (failures still print).
#include <gtest/gtest.h>

#include "dem/parallel/comm.hpp"

int main(int argc, char** argv) {
  dem::MpiEnv env(argc, argv);
  ::testing::InitGoogleTest(&argc, argv);
  if (dem::Comm::world().rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  return RUN_ALL_TESTS();
}
