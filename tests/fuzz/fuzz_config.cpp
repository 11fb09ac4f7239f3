// libFuzzer target: the YAML config loader (framework/src/config: the file, --set overrides, every section against
// its plugin's schema), with the pointmass env and the ddpg_her agent plugins loaded. The input is the config
// text; its lines that start with "#set " (YAML comments) are also passed as --set arguments. A refusal must be a
// ConfigError; an accepted config's resolved YAML must resolve again, to the same text ("reads back to the same
// experiment"). Anything else is a finding.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "plugins/plugin_host.hpp"
#include "run/train_config.hpp"

namespace {

using namespace aacher::host;

PluginHost &plugins() {
  static PluginHost *host = [] {
    auto *h = new PluginHost();  // never destroyed: the plugins stay loaded for the whole run
    h->load_all({AACHER_FUZZ_PLUGIN_DIR "/pointmass.so", AACHER_FUZZ_PLUGIN_DIR "/ddpg_her.so"});
    if (h->ids().empty()) {
      std::fprintf(stderr, "fuzz_config: no plugins in " AACHER_FUZZ_PLUGIN_DIR "\n");
      std::abort();
    }
    return h;
  }();
  return *host;
}

ResolvedConfig resolve(const std::string &text, const std::vector<std::string> &sets) {
  // No folder to find `plugin:` files in: a relative file name is not found, as in an empty folder.
  const ConfigText config{text, "fuzz.yaml", "runs/fuzz", "/nonexistent"};
  return resolve_config(config, sets, plugins(), train_params());
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int *, char ***) {
  plugins();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 64 * 1024) return -1;
  const std::string text(reinterpret_cast<const char *>(data), size);
  // `plugin: /some/file.so` dlopens that file: keep the fuzzer away from the system's libraries.
  if (text.find("/lib") != std::string::npos || text.find("/usr") != std::string::npos) return -1;
  std::vector<std::string> sets;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("#set ", 0) == 0) sets.push_back(line.substr(5));
  ResolvedConfig first;
  try {
    first = resolve(text, sets);
  } catch (const ConfigError &) {
    return 0;
  }
  std::string again;
  try {
    again = resolve(first.yaml, {}).yaml;
  } catch (const ConfigError &e) {
    std::fprintf(stderr, "fuzz_config: the resolved config is refused: %s\n--- resolved:\n%s\n", e.what(),
                 first.yaml.c_str());
    std::abort();
  }
  if (again != first.yaml) {
    std::fprintf(stderr, "fuzz_config: the resolved config resolves to another text\n--- first:\n%s\n--- again:\n%s\n",
                 first.yaml.c_str(), again.c_str());
    std::abort();
  }
  return 0;
}
