// libFuzzer target: a config file's text through the TOML reader, the schema checks and the
// cross-key validation (Config::from_string, Config::validate). Every rejection must be an
// InputError; anything else escaping (another exception type, a crash, a sanitizer report, a
// hang) is a finding. An accepted config must print (to_toml_value, as in results.h5 and the
// checkpoints) as TOML that reads back to the same values: the non-default keys as dotted-key
// TOML are read again and printed again, and must give the same text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dem/config/config.hpp"
#include "dem/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string printed;
  try {
    const dem::Config c = dem::Config::from_string(text, "fuzz.toml");
    try {
      c.validate();
    } catch (const dem::InputError&) {
    }
    printed = c.non_defaults();
  } catch (const dem::InputError&) {
    return 0;
  }
  try {
    if (dem::Config::from_string(printed, "round trip").non_defaults() != printed) __builtin_trap();
  } catch (const dem::InputError&) {
    __builtin_trap();  // what the solver printed it cannot read back
  }
  return 0;
}
