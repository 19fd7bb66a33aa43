// libFuzzer target: command-line overrides `--set section.key=value` (Config::set_override), one
// per input line, then the cross-key validation. Every rejection must be an InputError; the
// accepted values must print as TOML that reads back to the same text (see fuzz_config_toml.cpp).
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "dem/config/config.hpp"
#include "dem/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  dem::Config c;
  std::string line;
  while (std::getline(in, line)) {
    try {
      c.set_override(line);
    } catch (const dem::InputError&) {
    }
  }
  try {
    c.validate();
  } catch (const dem::InputError&) {
  }
  const std::string printed = c.non_defaults();
  try {
    if (dem::Config::from_string(printed, "round trip").non_defaults() != printed) __builtin_trap();
  } catch (const dem::InputError&) {
    __builtin_trap();
  }
  return 0;
}
