// Loads an agent plugin library with dlopen, as the host does, and builds settings from its schema.
#ifndef AACHER_TESTS_AGENTS_PLUGIN_LOADER_HPP
#define AACHER_TESTS_AGENTS_PLUGIN_LOADER_HPP

#include <dlfcn.h>

#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "aacher/aacher.h"

namespace plugin_loader {

struct Library {
  void *handle = nullptr;
  const aacher_entry *entry = nullptr;
  const aacher_factory *factory = nullptr;
  Library(const std::string &path, const aacher_host *host) {
    handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!handle) throw std::runtime_error("dlopen " + path + ": " + dlerror());
    entry = static_cast<const aacher_entry *>(dlsym(handle, AACHER_ENTRY_SYMBOL));
    if (!entry) throw std::runtime_error(path + " has no " AACHER_ENTRY_SYMBOL);
    if (!entry->init(host)) throw std::runtime_error(path + ": init failed");
    factory = entry->get_factory(AACHER_FACTORY_ID);
    if (!factory) throw std::runtime_error(path + ": no factory");
  }
  ~Library() {
    if (entry) entry->deinit();
    if (handle) dlclose(handle);
  }
  const aacher_descriptor *descriptor(const std::string &id) const {
    for (uint32_t i = 0; i < factory->count(factory); ++i) {
      const aacher_descriptor *d = factory->get_descriptor(factory, i);
      if (d && id == d->id) return d;
    }
    return nullptr;
  }
};

// Resolved settings: the schema's defaults with some keys overridden (numbers as text, like --set).
struct Settings {
  std::vector<aacher_setting> items;
  std::vector<std::string> strings;
  aacher_settings view{};
  Settings(const aacher_descriptor *d, const std::map<std::string, std::string> &overrides) {
    strings.reserve(d->param_count);
    for (uint32_t i = 0; i < d->param_count; ++i) {
      const aacher_param &p = d->params[i];
      aacher_setting s{p.key, p.default_value};
      auto it = overrides.find(p.key);
      if (it != overrides.end()) {
        switch (p.type) {
          case AACHER_PARAM_BOOL: s.value.b = it->second == "true"; break;
          case AACHER_PARAM_INT: s.value.i = std::stoll(it->second); break;
          case AACHER_PARAM_FLOAT: s.value.f = std::stod(it->second); break;
          case AACHER_PARAM_STRING:
            strings.push_back(it->second);
            s.value.s = strings.back().c_str();
            break;
          default: throw std::runtime_error("unsupported override type");
        }
      }
      items.push_back(s);
    }
    for (const auto &[k, v] : overrides) {
      bool known = false;
      for (const auto &s : items) known |= k == s.key;
      if (!known) throw std::runtime_error("no setting " + k);
    }
    view.count = uint32_t(items.size());
    view.items = items.data();
  }
};

}  // namespace plugin_loader

#endif
