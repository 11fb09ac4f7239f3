#include "plugins/check_plugin.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>

#include "plugins/checks.hpp"
#include "plugins/settings_store.hpp"

namespace aacher::host {
namespace {

using checks::fail;
using checks::Report;

// Runs one descriptor's checks in a child process, so that a crash or a hang inside the plugin becomes a FAIL
// line instead of ending the checker. The child sends its lines through a pipe; the parent records them.
void run_isolated(Report &rep, const std::string &id, unsigned timeout_s, const std::function<void(Report &)> &checks) {
  int fds[2];
  std::fflush(nullptr);
  if (pipe(fds) != 0) return checks(rep);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    return checks(rep);
  }
  if (pid == 0) {
    close(fds[0]);
    alarm(timeout_s);
    const rlimit no_core{0, 0};  // a crashing plugin should not leave core files behind
    setrlimit(RLIMIT_CORE, &no_core);
    Report child([fd = fds[1]](const std::string &line) {
      for (size_t done = 0; done < line.size();) {
        const ssize_t n = write(fd, line.data() + done, line.size() - done);
        if (n <= 0) break;
        done += static_cast<size_t>(n);
      }
    });
    checks(child);
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::string last = "create";
  if (FILE *in = fdopen(fds[0], "r")) {
    char *buf = nullptr;
    size_t cap = 0;
    ssize_t len;
    while ((len = getline(&buf, &cap, in)) > 0) {
      std::string line(buf, static_cast<size_t>(len));
      if (!line.empty() && line.back() == '\n') line.pop_back();
      if (line.size() < 6) continue;
      const std::string tag = line.substr(0, 4);
      const std::string rest = line.substr(5);
      const size_t colon = rest.find(": ");
      const std::string name = rest.substr(0, colon);
      const std::string msg = colon == std::string::npos ? "" : rest.substr(colon + 2);
      rep.add(name, tag == "PASS" ? CheckResult::Pass : tag == "SKIP" ? CheckResult::Skip : CheckResult::Fail, msg);
      last = name;
    }
    std::free(buf);
    std::fclose(in);
  } else {
    close(fds[0]);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM)
    rep.add(id + "/finished", CheckResult::Fail,
            "the checks did not finish within " + std::to_string(timeout_s) + " s (last finished: '" + last +
                "'): a call into the plugin hangs");
  else if (WIFSIGNALED(status))
    rep.add(id + "/no_crash", CheckResult::Fail,
            std::string("the plugin crashed (signal ") + std::to_string(WTERMSIG(status)) + ", " +
                strsignal(WTERMSIG(status)) + ") after '" + last + "': run the check under gdb or an ASan build");
  else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    rep.add(id + "/no_crash", CheckResult::Fail,
            "the checks exited with status " + std::to_string(WEXITSTATUS(status)) + " after '" + last + "'");
}

bool valid_version(const char *v) {
  if (!v) return false;
  int parts = 0;
  const char *c = v;
  while (true) {
    if (!std::isdigit(static_cast<unsigned char>(*c))) return false;
    while (std::isdigit(static_cast<unsigned char>(*c))) ++c;
    ++parts;
    if (*c == '\0') return parts == 3;
    if (*c != '.' || parts == 3) return false;
    ++c;
  }
}

// A fresh folder for an agent's checkpoints, removed with everything in it when this goes out of scope.
struct ScratchDir {
  std::string path;
  ScratchDir() {
    char tmpl[] = "/tmp/aacher-check-plugin-XXXXXX";
    if (mkdtemp(tmpl)) path = tmpl;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

}  // namespace

std::vector<CheckResult> check_plugin(const std::string &file, const CheckOptions &o, std::ostream &out) {
  Report rep([&out](const std::string &line) {
    out << line;
    out.flush();
  });
  PluginHost ph;
  const Library &lib = ph.load_file(file);
  if (!lib.loaded && lib.not_a_plugin && o.scanned) {
    rep.add("load", CheckResult::Skip, lib.path + " is not an AACHER plugin: " + lib.reason);
    return rep.results_;
  }
  if (!rep.run("load", [&] {
        if (!lib.loaded) fail(lib.path + ": " + lib.reason);
        return std::string();
      }))
    return rep.results_;
  rep.run("descriptors", [&] {
    if (lib.descriptors.empty() && lib.skipped.empty()) fail("the factory lists no descriptors");
    if (!lib.skipped.empty()) fail(lib.skipped[0] + ": give it the interface id of its kind (aacher_kind_interface)");
    for (const aacher_descriptor *d : lib.descriptors) {
      const std::string where = std::string("descriptor '") + d->id + "'";
      if (!valid_version(d->version)) fail(where + ": version '" + (d->version ? d->version : "(null)") + "' is not MAJOR.MINOR.PATCH");
      if (!d->description || !*d->description) fail(where + ": give a one-line description");
      for (uint32_t k = 0; k < d->param_count; ++k)
        if (!d->params[k].doc || !*d->params[k].doc) fail(where + ": param '" + d->params[k].key + "' has no doc line");
    }
    return std::string();
  });
  std::vector<const aacher_descriptor *> chosen;
  for (const aacher_descriptor *d : lib.descriptors)
    if (o.only_id.empty() || o.only_id == d->id) chosen.push_back(d);
  if (!o.only_id.empty() && chosen.empty()) {
    std::string list;
    for (const aacher_descriptor *d : lib.descriptors) list += (list.empty() ? "" : ", ") + std::string(d->id);
    rep.add("select", CheckResult::Fail, "no descriptor '" + o.only_id + "' in " + lib.path + " (it has: " + list + ")");
    return rep.results_;
  }
  std::vector<SettingsStore> settings;
  if (o.settings) {
    settings = o.settings(chosen);
  } else {
    for (const aacher_descriptor *d : chosen) settings.push_back(default_settings(*d));
  }
  for (size_t k = 0; k < chosen.size(); ++k) {
    const aacher_descriptor *d = chosen[k];
    if (std::strcmp(d->kind, AACHER_KIND_ENV) == 0) {
      run_isolated(rep, d->id, o.timeout_s, [&](Report &r) { checks::check_env(r, ph, lib, d, settings[k]); });
    } else {
      const ScratchDir scratch;  // made and removed here, so a crash in the child leaves nothing behind
      run_isolated(rep, d->id, o.timeout_s,
                   [&](Report &r) { checks::check_agent(r, ph, lib, d, settings[k], scratch.path); });
    }
  }
  return rep.results_;
}

bool all_passed(const std::vector<CheckResult> &results) {
  for (const CheckResult &r : results)
    if (r.status == CheckResult::Fail) return false;
  return true;
}

}  // namespace aacher::host
