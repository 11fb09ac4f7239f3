// Plugin discovery and loading: the search path, dlopen and the ABI handshake, the descriptor index by id (a
// refused library stays listed with its reason; an id offered twice must be chosen with `plugin:` in a config).
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "aacher/aacher.h"
#include "plugins/schema.hpp"

namespace aacher::host {

struct Library {
  std::string path;       // as found (absolute)
  std::string real_path;  // after symlinks: the deduplication key
  bool loaded = false;    // false: refused, see reason
  std::string reason;     // why it was refused
  bool not_a_plugin = false;  // refused because it exports no aacher_plugin_entry: some other shared library
  aacher_version abi{};   // what the library says it was built against (zero when unknown)
  void *handle = nullptr;
  const aacher_entry *entry = nullptr;
  const aacher_factory *factory = nullptr;
  std::vector<const aacher_descriptor *> descriptors;  // every usable descriptor, valid until deinit
  std::vector<std::string> skipped;  // descriptors left out, each with why (an interface this host lacks)
};

// One descriptor and the library that provides it.
struct DescriptorRef {
  const aacher_descriptor *desc = nullptr;
  const Library *library = nullptr;
};

// The places scanned, in order: each entry of AACHER_PLUGIN_PATH (colon-separated folders or files), then the
// plugin folders of layout(): an installed tree's lib/aacher/plugins, or a build tree's plugins folder and the
// source tree's top-level plugins/ folder.
std::vector<std::string> default_search_path();
// The *.so files of `search` (folders non-recursive, sorted by name within a folder; files as given), without
// missing entries, deduplicated by real path, in search order.
std::vector<std::string> find_plugin_files(const std::vector<std::string> &search);

std::string version_string(const aacher_version &v);

// A plugin's name: its file name without folder and extension ("/x/plugins/simbody_aubo.so" -> "simbody_aubo").
std::string plugin_name(const std::string &path);

// The collective every PluginHost's aacher_host.get_extension(AACHER_COLLECTIVE_EXTENSION) returns (NULL: none,
// a single process). Set by the MPI session before plugins are loaded; process-wide, as a process is one worker.
void offer_collective(const aacher_collective *collective);

// init() runs when a library is first loaded in the process and deinit() when the last PluginHost holding it is
// destroyed (counted process-wide), so several PluginHosts may hold one library, at once or in turn.
class PluginHost {
 public:
  PluginHost();
  ~PluginHost();  // lets go of every library it initialised, in reverse load order
  PluginHost(const PluginHost &) = delete;
  PluginHost &operator=(const PluginHost &) = delete;

  // Loads every file of find_plugin_files(search). Refusals are logged as warnings.
  void load_all(const std::vector<std::string> &search);
  // Loads one file (or returns the already loaded one with the same real path). Never throws: check loaded.
  const Library &load_file(const std::string &path);

  // The first loaded descriptor with this id (in search order), or nullptr. kind NULL means any kind. Configs do
  // not take it blindly when providers(id) has more than one library.
  const DescriptorRef *find(std::string_view id, const char *kind = nullptr) const;
  // Every loaded library offering `id`, in search order.
  std::vector<const Library *> providers(std::string_view id) const;
  // Every library (loaded or refused) whose plugin_name() is `name`, in search order.
  std::vector<const Library *> named(std::string_view name) const;
  // The descriptor `id` inside one library, or nullptr.
  static const aacher_descriptor *find_in(const Library &lib, std::string_view id);
  // Ids of every indexed descriptor of `kind` (NULL: all), in search order.
  std::vector<std::string> ids(const char *kind = nullptr) const;

  // Creates an instance of `desc` through its library's factory. NULL on failure, with `error` set to the
  // plugin's message.
  void *create(const Library &lib, const aacher_descriptor *desc, const aacher_settings *settings,
               std::string &error) const;

  const std::vector<std::unique_ptr<Library>> &libraries() const { return libraries_; }
  // The host table given to init() and create(): one for the process, valid until it exits.
  const aacher_host *host() const;

 private:
  Library &add(const std::string &path);
  void open(Library &lib);
  void index(const Library &lib);

  std::vector<std::unique_ptr<Library>> libraries_;
  std::vector<DescriptorRef> index_;  // first of each id, in search order
};

}  // namespace aacher::host
