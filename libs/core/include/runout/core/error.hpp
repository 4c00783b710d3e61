#pragma once
/// \file
/// The project's exception hierarchy. Only `main` catches; it maps ConfigError and
/// InputDataError to exit code 2 (the user can fix them) and any other Error to exit code 1.

#include <stdexcept>
#include <string>

namespace runout {

/// Base of every exception the project throws. Messages start with the stage or module name.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A configuration value is missing, of the wrong type, out of range or unknown.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// An input file is missing, unreadable or holds data the stage cannot use.
class InputDataError : public Error {
 public:
  using Error::Error;
};

}  // namespace runout

namespace runout {

/// The run was asked to stop (SIGINT, SIGTERM): what was kept and how to go on is in the
/// message; `main` exits with 128 + the signal's number, as a shell does for a killed program.
class Interrupted : public Error {
 public:
  Interrupted(const std::string& message, int signal_number) : Error(message), signal_number_(signal_number) {}
  int signal_number() const { return signal_number_; }

 private:
  int signal_number_;
};

}  // namespace runout
