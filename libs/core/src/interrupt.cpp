#include "runout/core/interrupt.hpp"

#include <signal.h>

#include <atomic>
#include <cstring>

#include "runout/core/error.hpp"

namespace runout::core {

namespace {

std::atomic<int> requested_signal{0};

extern "C" void on_stop_signal(int signal_number) {
  // A second request: whatever the run is doing, it is not reaching a point that checks.
  if (requested_signal.exchange(signal_number) != 0) {
    ::signal(signal_number, SIG_DFL);
    ::raise(signal_number);
  }
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // a blocking read or wait goes on; the flag is read after it
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int interrupt_signal() { return requested_signal.load(); }

void throw_if_interrupted(const std::string& what, const std::string& note) {
  const int signal_number = requested_signal.load();
  if (signal_number == 0) return;
  const char* name = signal_number == SIGINT ? "SIGINT" : signal_number == SIGTERM ? "SIGTERM" : ::strsignal(signal_number);
  throw Interrupted(what + ": interrupted by " + name + note, signal_number);
}

void request_interrupt_for_test(int signal_number) { requested_signal.store(signal_number); }

}  // namespace runout::core
