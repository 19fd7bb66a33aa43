// libFuzzer target: a config file's text through the TOML reader, the schema checks and the
// cross-key validation (Config::from_string, Config::validate), then back to TOML and read again.
// Every rejection must be an InputError; anything else escaping (another exception type, a crash,
// a sanitizer report, a hang) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "dem/config/config.hpp"
#include "dem/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    dem::Config c = dem::Config::from_string(text, "fuzz.toml");
    try {
      c.validate();
    } catch (const dem::InputError&) {
    }
    (void)c.non_defaults();
  } catch (const dem::InputError&) {
    return 0;
  }
  // what the solver writes (results.h5, checkpoints) it must read back to the same values
  try {
    const std::string again = dem::Config::from_string(text, "fuzz.toml").to_toml();
    if (dem::Config::from_string(again, "round trip").to_toml() != again) __builtin_trap();
  } catch (const dem::InputError&) {
    __builtin_trap();
  }
  return 0;
}
