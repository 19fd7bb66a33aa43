#pragma once
/// The code version recorded in every output and checkpoint file: "<project version> (<git
/// describe --always --dirty --tags>)", refreshed at every build (cmake/version.cmake).
namespace dem {
const char* code_version_string();
}  // namespace dem
