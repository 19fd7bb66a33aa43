#pragma once
/// The one way a whole TOML text is read (Config::from_string, CalibConfig::from_string):
/// check_toml_text (UTF-8, nesting) first, then toml11's parser; every failure is an InputError
/// "<origin>: ..." (a parse error as "not valid TOML: <toml11's message>").
#include <toml.hpp>

#include <string>

namespace dem {

toml::value parse_toml_text(const std::string& text, const std::string& origin);

}  // namespace dem
