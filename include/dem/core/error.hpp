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

/// The storage under the output folder refused a write: the device is full, a quota or the file
/// size limit is reached. Not a property of the input: the run stops without marking the test
/// failed, keeps the files it had under their final names (the last good checkpoint among them) and
/// can continue once there is room (exit code 74, kExitStorage).
class StorageError : public Error {
 public:
  using Error::Error;
};

/// The output folder is being written by another solver process (its lock is held): nothing was
/// read or written there (exit code 75).
class BusyError : public Error {
 public:
  using Error::Error;
};

}  // namespace dem
