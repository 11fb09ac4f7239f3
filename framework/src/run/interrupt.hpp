// SIGINT/SIGTERM in `aacher train`, `eval` and `render` (README, "Signals"): the first signal asks the run to stop
// at its next check (after a step, between cycles), and a watcher thread interrupts every env that offers
// AACHER_INTERRUPT_EXTENSION so a blocked reset or step ends too; the unwinding destroys the envs (a hardware
// env's destroy stops the arm) and the command exits with 128 + the signal. A second signal exits at once.
#pragma once

#include <exception>
#include <string>

#include "aacher/env.h"

namespace aacher::host {

// What check_interrupted() throws once a stop was asked. Not a std::runtime_error, so the handlers of env and
// agent failures do not take it for one.
class Interrupted : public std::exception {
 public:
  explicit Interrupted(int signal);
  const char *what() const noexcept override { return what_.c_str(); }
  int signal() const { return signal_; }

 private:
  int signal_;
  std::string what_;
};

// Installs the handlers and starts the watcher thread (once per process; later calls do nothing).
void install_stop_handlers();

// The signal that asked the process to stop, or 0.
int stop_signal();

// Throws Interrupted when a stop was asked.
void check_interrupted();

// "SIGTERM", "SIGINT".
std::string signal_name(int signal);

// The env instances the watcher interrupts. Register after create; unregister before destroy (it waits for an
// interrupt() in progress, so the watcher never calls into a destroyed instance).
void register_interruptible(aacher_env *env, const aacher_interrupt *table);
void unregister_interruptible(aacher_env *env);

}  // namespace aacher::host
