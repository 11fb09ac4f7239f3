#include "run/interrupt.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <map>
#include <mutex>
#include <system_error>
#include <thread>

namespace aacher::host {
namespace {

std::atomic<int> g_signal{0};
int g_pipe[2] = {-1, -1};  // the handler writes one byte to wake the watcher

// Never destroyed: the watcher may still look at them while the process exits.
std::mutex &registry_mutex() {
  static auto *m = new std::mutex;
  return *m;
}
std::map<aacher_env *, const aacher_interrupt *> &registry() {
  static auto *r = new std::map<aacher_env *, const aacher_interrupt *>;
  return *r;
}

// Async-signal-safe: an atomic, write() and _exit().
extern "C" void on_stop_signal(int sig) {
  int none = 0;
  if (!g_signal.compare_exchange_strong(none, sig)) {
    static const char msg[] = "aacher: a second signal: exiting at once\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(128 + sig);
  }
  const char byte = 1;
  (void)!::write(g_pipe[1], &byte, 1);
}

void watch() {
  char byte;
  while (::read(g_pipe[0], &byte, 1) < 0 && errno == EINTR) {
  }
  const int sig = g_signal.load();
  if (sig == 0) return;
  // stdio, not the logger: its file sink may be added on the main thread at this moment
  std::fprintf(stderr, "\naacher: %s: stopping after the current step (a second signal exits at once)\n",
               signal_name(sig).c_str());
  std::fflush(stderr);
  std::lock_guard<std::mutex> lock(registry_mutex());
  for (const auto &[env, table] : registry()) table->interrupt(env);
}

}  // namespace

Interrupted::Interrupted(int signal) : signal_(signal), what_("stopped by " + signal_name(signal)) {}

std::string signal_name(int signal) {
  if (signal == SIGINT) return "SIGINT";
  if (signal == SIGTERM) return "SIGTERM";
  return "signal " + std::to_string(signal);
}

void install_stop_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (::pipe2(g_pipe, O_CLOEXEC) != 0) throw std::system_error(errno, std::generic_category(), "pipe2");
    std::thread(watch).detach();
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;  // the main thread's reads and writes go on; it sees the flag at its next check
    for (int sig : {SIGINT, SIGTERM}) ::sigaction(sig, &sa, nullptr);
  });
}

int stop_signal() { return g_signal.load(); }

void check_interrupted() {
  if (const int sig = g_signal.load()) throw Interrupted(sig);
}

void register_interruptible(aacher_env *env, const aacher_interrupt *table) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  registry()[env] = table;
}

void unregister_interruptible(aacher_env *env) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  registry().erase(env);
}

}  // namespace aacher::host
