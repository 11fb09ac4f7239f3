// Runs a shell command line as a user would (popen): its exit code and its stdout (stderr too if the command
// line redirects it). Shared by the tests that run the `aacher` binary.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

struct CliRun {
  int code = -1;
  std::string out;
};

inline CliRun run_command(const std::string &cmd) {
  CliRun r;
  FILE *p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}
