#pragma once
/// \file
/// A request to stop (SIGINT from Ctrl-C, SIGTERM from a batch system or `kill`), turned into
/// an `Interrupted` error at the next point where the work can stop cleanly: the simulation's
/// step loop, a progress line, a pipeline between stages. The error unwinds the run, so its
/// staged files and its folder lock go, the last checkpoint stays and one line says how to go
/// on. A second signal ends the process at once, for a run stuck where nothing checks.

#include <string>

namespace runout::core {

/// Installs the handlers of SIGINT and SIGTERM (the program's `main` does, once).
void install_interrupt_handlers();

/// The signal that asked to stop, or 0 if none did.
int interrupt_signal();

/// \throws Interrupted "WHAT: interrupted by SIGNAL" + `note` if a stop was asked for.
void throw_if_interrupted(const std::string& what, const std::string& note = "");

/// For tests: as if `signal_number` had arrived (0 clears it).
void request_interrupt_for_test(int signal_number);

}  // namespace runout::core
