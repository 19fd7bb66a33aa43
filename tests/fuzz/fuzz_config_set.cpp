// libFuzzer target: command-line overrides `--set section.key=value` (Config::set_override), one
// per input line, then the cross-key validation. Every rejection must be an InputError.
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
  try {
    const std::string t = c.to_toml();
    if (dem::Config::from_string(t, "round trip").to_toml() != t) __builtin_trap();
  } catch (const dem::InputError&) {
    __builtin_trap();  // a config the overrides accepted must print as valid TOML
  }
  return 0;
}
