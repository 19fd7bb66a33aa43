// libFuzzer target: the time-series record of a checkpoint (the `timeseries_bytes` dataset, the
// one binary format of the restart file parsed by this code rather than by libhdf5:
// TimeSeries::from_bytes). Damaged records must give an InputError; what is accepted must
// serialise back to the same bytes.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dem/core/error.hpp"
#include "dem/io/timeseries.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<char> b(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  try {
    const dem::TimeSeries t = dem::TimeSeries::from_bytes(b);
    if (!b.empty() && t.to_bytes() != b) __builtin_trap();
  } catch (const dem::InputError&) {
  }
  return 0;
}
