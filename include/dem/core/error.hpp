#pragma once
/// Errors the library throws. Every message names the place (config key, file and row,
/// particle id, ...) and, for values, the valid range, so that a user can act on it.
#include <stdexcept>
#include <string>

namespace dem {

/// Base of all library errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad input: config key, command-line argument, data file, restart file.
class InputError : public Error {
 public:
  using Error::Error;
};

/// A numerical fault detected during a run (NaN, blow-up, overlap too large, ...).
class NumericalError : public Error {
 public:
  using Error::Error;
};

/// A numerical fault diagnosed collectively (Simulation::check_health, or the rank-0 controller):
/// raised on EVERY rank at once with the same message, so the run can end cleanly (exit code 4,
/// kExitFault) instead of aborting. The message is the diagnosis (docs/reliability.md).
class FaultError : public NumericalError {
 public:
  using NumericalError::NumericalError;
};

}  // namespace dem
