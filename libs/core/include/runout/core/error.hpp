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
