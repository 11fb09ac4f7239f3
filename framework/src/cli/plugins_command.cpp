#include "cli/plugins_command.hpp"

#include <filesystem>
#include <iostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "common/config_error.hpp"
#include "common/suggest.hpp"
#include "config/settings.hpp"
#include "plugins/check_plugin.hpp"
#include "plugins/plugin_host.hpp"
#include "plugins/plugins_json.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

std::string flags_text(uint32_t flags) {
  std::string out;
  if (flags & AACHER_FLAG_NONDETERMINISTIC) out += "nondeterministic";
  const uint32_t unknown = flags & ~AACHER_FLAG_NONDETERMINISTIC;
  if (unknown) out += (out.empty() ? "" : ", ") + fmt::format("unknown 0x{:x}", unknown);
  return out.empty() ? "none" : out;
}

void print_plugins(const PluginHost &ph, const std::vector<std::string> &search) {
  std::cout << "aacher " AACHER_VERSION " (plugin ABI " << version_string(ph.host()->abi) << ")\nsearch path:\n";
  for (const std::string &s : search) std::cout << "  " << s << (fs::exists(s) ? "" : "  (missing)") << "\n";
  size_t loaded = 0, descriptors = 0;
  for (const auto &lib : ph.libraries()) {
    std::cout << "\n" << lib->path << ": ";
    if (!lib->loaded) {
      std::cout << "refused: " << lib->reason << "\n";
      continue;
    }
    ++loaded;
    std::cout << "loaded (ABI " << version_string(lib->abi) << ")\n";
    for (const std::string &why : lib->skipped) std::cout << "  skipped: " << why << "\n";
    for (const aacher_descriptor *d : lib->descriptors) {
      ++descriptors;
      std::cout << "  " << d->kind << " " << d->id << " " << (d->version ? d->version : "?") << ": "
                << (d->description ? d->description : "") << "\n";
      std::cout << "    interface " << d->interface_id << ", flags: " << flags_text(d->flags) << "\n";
      for (const std::string &other : other_providers(ph, *lib, d))
        std::cout << "    also offered by " << other << ": a config using " << d->id << " must name its plugin ("
                  << "plugin: " << plugin_name(lib->path) << ")\n";
      for (uint32_t k = 0; k < d->param_count; ++k) {
        const aacher_param &p = d->params[k];
        std::string allowed = format_range(p);
        if (p.type == AACHER_PARAM_STRING && p.choice_count > 0) allowed = "one of: " + format_choices(p);
        std::cout << fmt::format("    {:<20} {:<10} default {:<12} {:<24} {}\n", p.key, param_type_name(p.type),
                                 yaml_value(p.default_value), allowed, p.doc ? p.doc : "");
      }
    }
  }
  std::cout << "\n" << ph.libraries().size() << " libraries (" << loaded << " loaded, " << ph.libraries().size() - loaded
            << " refused), " << descriptors << " descriptors\n";
}

// check-plugin's --set KEY=VALUE: each applies to the checked descriptors whose schema has KEY. A key none of
// them has, or a value its schema refuses, is a ConfigError before anything is checked.
SettingsFor check_settings(const std::vector<std::string> &sets) {
  std::vector<std::pair<std::string, YAML::Node>> given;
  for (const std::string &arg : sets) {
    const size_t eq = arg.find('=');
    const std::string key = arg.substr(0, eq);
    if (eq == std::string::npos || key.empty() || key.find_first_of(". \t") != std::string::npos)
      throw ConfigError("check-plugin --set '" + arg +
                        "': expected KEY=VALUE, a setting of the checked plugin (e.g. --set max_steps=20)");
    try {
      given.emplace_back(key, YAML::Load(arg.substr(eq + 1)));
    } catch (const YAML::Exception &e) {
      throw ConfigError("--set " + key + ": cannot parse the value '" + arg.substr(eq + 1) + "' as YAML: " + e.msg);
    }
  }
  return [given](const std::vector<const aacher_descriptor *> &descs) {
    ConfigOrigin origin{"check-plugin", {}};
    for (const auto &g : given) origin.overridden.insert(g.first);
    std::set<std::string> used;
    std::vector<std::string> keys;  // of every checked descriptor, for a typo's suggestion
    std::vector<SettingsStore> out;
    for (const aacher_descriptor *d : descs) {
      YAML::Node section(YAML::NodeType::Map);
      for (uint32_t k = 0; k < d->param_count; ++k) {
        keys.push_back(d->params[k].key);
        for (const auto &[key, value] : given)
          if (key == d->params[k].key) section[key] = value, used.insert(key);
      }
      out.push_back(resolve_settings(section, "", d->params, d->param_count, origin,
                                     std::string(d->kind) + " '" + d->id + "'"));
    }
    for (const auto &g : given)
      if (!used.count(g.first))
        throw ConfigError("--set " + g.first + ": no checked descriptor has the setting '" + g.first + "'" +
                          suggestion(g.first, keys, "settings"));
    return out;
  };
}

}  // namespace

int cmd_plugins(bool json) {
  const std::vector<std::string> search = default_search_path();
  PluginHost ph;
  ph.load_all(search);
  if (json)
    std::cout << plugins_json(ph, search).dump(2) << "\n";
  else
    print_plugins(ph, search);
  return 0;
}

int cmd_check_plugin(const std::string &file, const std::string &id, const std::vector<std::string> &sets,
                     unsigned timeout_s) {
  if (!fs::exists(file)) throw ConfigError("check-plugin: no such file '" + file + "'");
  CheckOptions o;
  o.only_id = id;
  o.timeout_s = timeout_s;
  if (!sets.empty()) o.settings = check_settings(sets);
  std::vector<CheckResult> results;
  if (fs::is_directory(file)) {
    if (!id.empty() || !sets.empty())
      throw ConfigError("check-plugin " + file + ": --id and --set take one library file, not a folder");
    const std::vector<std::string> files = find_plugin_files({file});
    if (files.empty()) throw ConfigError("check-plugin: the folder '" + file + "' holds no .so file");
    o.scanned = true;
    for (const std::string &f : files) {
      std::cout << "== " << f << "\n";
      for (CheckResult &r : check_plugin(f, o, std::cout)) results.push_back(std::move(r));
    }
  } else {
    results = check_plugin(file, o, std::cout);
  }
  size_t failed = 0;
  for (const auto &r : results) failed += r.status == CheckResult::Fail;
  std::cout << (failed ? "FAILED: " + std::to_string(failed) + " of " : "all ") << results.size() << " checks"
            << (failed ? "" : " passed") << "\n";
  return failed ? 1 : 0;
}

}  // namespace aacher::host
