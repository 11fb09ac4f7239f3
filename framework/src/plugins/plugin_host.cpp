#include "plugins/plugin_host.hpp"

#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include <fmt/format.h>

#include "common/layout.hpp"
#include "common/log.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

// ---------------------------------------------------------------------------------------------------------------
// Names

std::string version_string(const aacher_version &v) { return fmt::format("{}.{}.{}", v.major, v.minor, v.patch); }

std::string plugin_name(const std::string &path) { return fs::path(path).stem().string(); }

// ---------------------------------------------------------------------------------------------------------------
// Discovery

std::vector<std::string> default_search_path() {
  std::vector<std::string> out;
  if (const char *env = std::getenv("AACHER_PLUGIN_PATH")) {
    std::string s = env;
    size_t start = 0;
    while (start <= s.size()) {
      const size_t colon = std::min(s.find(':', start), s.size());
      if (colon > start) out.push_back(s.substr(start, colon - start));
      start = colon + 1;
    }
  }
  for (const std::string &dir : layout().plugin_dirs) out.push_back(dir);
  return out;
}

std::vector<std::string> find_plugin_files(const std::vector<std::string> &search) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  auto add = [&](const fs::path &p) {
    std::error_code ec;
    const fs::path real = fs::canonical(p, ec);
    if (ec) return;
    if (seen.insert(real.string()).second) out.push_back(fs::absolute(p, ec).lexically_normal().string());
  };
  for (const std::string &entry : search) {
    std::error_code ec;
    const fs::path p(entry);
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> files;
      for (const auto &f : fs::directory_iterator(p, ec))
        if (f.path().extension() == ".so" && fs::is_regular_file(f.path(), ec)) files.push_back(f.path());
      std::sort(files.begin(), files.end());
      for (const auto &f : files) add(f);
    } else if (fs::is_regular_file(p, ec)) {
      add(p);
    } else {
      log_debug("plugin search: '" + entry + "' does not exist, skipped");
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------------------
// Host extensions

namespace {
// The process's collective (set by MpiSession under mpirun): one process is one worker, so it is process-wide.
std::atomic<const aacher_collective *> g_collective{nullptr};

const void *host_extension(const aacher_host *, const char *id) {
  if (id && std::strcmp(id, AACHER_COLLECTIVE_EXTENSION) == 0) return g_collective.load();
  return nullptr;  // unknown ids: NULL is the documented answer
}
}  // namespace

void offer_collective(const aacher_collective *collective) { g_collective.store(collective); }

// ---------------------------------------------------------------------------------------------------------------
// init() and deinit(), once per library per process

namespace {

// The host table every library is initialised with. A library keeps it from init() until deinit(), and one
// library may be loaded by several PluginHosts one after the other or at once, so it belongs to the process.
const aacher_host *process_host() {
  static const aacher_host host = [] {
    aacher_host h{};
    h.abi = {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH};
    h.name = "aacher " AACHER_VERSION;
    h.log = plugin_log;
    h.get_extension = host_extension;
    return h;
  }();
  return &host;
}

// How many PluginHosts hold each library (by its dlopen handle, the same for every dlopen of one file) past
// init(): the first calls init(), the last to let go calls deinit().
std::mutex g_init_mutex;
std::map<void *, uint32_t> g_init_count;

bool acquire(void *handle, const aacher_entry &entry) {
  std::lock_guard<std::mutex> lock(g_init_mutex);
  uint32_t &count = g_init_count[handle];
  if (count == 0 && entry.init(process_host()) == 0) {
    g_init_count.erase(handle);
    return false;
  }
  ++count;
  return true;
}

void release(void *handle, const aacher_entry &entry) {
  std::lock_guard<std::mutex> lock(g_init_mutex);
  const auto it = g_init_count.find(handle);
  if (it == g_init_count.end()) return;
  if (--it->second == 0) {
    entry.deinit();
    g_init_count.erase(it);
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Permissions

namespace {

std::string octal_mode(mode_t m) { return fmt::format("{:04o}", unsigned(m & 07777)); }

// Why `p` (a file or folder on a plugin's path) could be changed by others than root and this process's user, or
// "". A folder with the sticky bit (/tmp) may be writable by all: its entries stay their owners'.
std::string loose(const fs::path &p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return "";  // what does not exist is dlopen's to report
  const uid_t me = ::geteuid();
  if (st.st_uid != 0 && st.st_uid != me)
    return "'" + p.string() + "' is owned by uid " + std::to_string(st.st_uid) + " (mode " + octal_mode(st.st_mode) +
           "), neither root nor this user (uid " + std::to_string(me) + ")";
  const bool sticky_folder = S_ISDIR(st.st_mode) && (st.st_mode & S_ISVTX);
  if ((st.st_mode & (S_IWGRP | S_IWOTH)) && !sticky_folder)
    return "'" + p.string() + "' is writable by " + ((st.st_mode & S_IWOTH) ? "everyone" : "its group") + " (mode " +
           octal_mode(st.st_mode) + ", owner uid " + std::to_string(st.st_uid) + ")";
  return "";
}

// A plugin runs with this process's rights, so, as ssh with a loose key file, the host refuses one that others
// could have changed: the file, and every folder above it (as named and as resolved), must be owned by root or
// this user and writable by its owner alone.
std::string unsafe_permissions(const fs::path &abs, const fs::path &real) {
  std::vector<fs::path> paths = {real};
  for (const fs::path &start : {real, abs})
    for (fs::path d = start.parent_path(); !d.empty(); d = d.parent_path()) {
      paths.push_back(d);
      if (d == d.root_path()) break;
    }
  for (const fs::path &p : paths)
    if (std::string why = loose(p); !why.empty())
      return why + "; a plugin runs with this process's rights, so aacher loads none from a file or folder that "
                   "others than its owner and root can change (chmod go-w, or chown, makes it safe)";
  return "";
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Loading

PluginHost::PluginHost() = default;

const aacher_host *PluginHost::host() const { return process_host(); }

PluginHost::~PluginHost() {
  for (auto it = libraries_.rbegin(); it != libraries_.rend(); ++it) {
    Library &lib = **it;
    if (lib.loaded && lib.entry) release(lib.handle, *lib.entry);
    if (lib.handle) dlclose(lib.handle);  // RTLD_NODELETE keeps the code mapped: late callbacks stay safe
  }
}

void PluginHost::load_all(const std::vector<std::string> &search) {
  for (const std::string &file : find_plugin_files(search)) load_file(file);
}

const Library &PluginHost::load_file(const std::string &path) {
  std::error_code ec;
  const fs::path abs = fs::absolute(path, ec).lexically_normal();
  const fs::path real = fs::canonical(abs, ec);
  const std::string key = ec ? abs.string() : real.string();
  for (const auto &lib : libraries_)
    if (lib->real_path == key) return *lib;
  Library &lib = add(abs.string());
  lib.real_path = key;
  if (ec) {
    lib.reason = "no such file";
  } else if (std::string why = unsafe_permissions(abs, real); !why.empty()) {
    lib.reason = why;
  } else {
    open(lib);
  }
  if (lib.loaded) {
    log_debug("loaded plugin " + lib.path + " (ABI " + version_string(lib.abi) + ", " +
              std::to_string(lib.descriptors.size()) + " descriptors)");
    for (const std::string &why : lib.skipped) log_warn("plugin " + lib.path + ": skipped " + why);
    index(lib);
  } else {
    log_warn("plugin " + lib.path + " refused: " + lib.reason);
  }
  return lib;
}

Library &PluginHost::add(const std::string &path) {
  libraries_.push_back(std::make_unique<Library>());
  libraries_.back()->path = path;
  return *libraries_.back();
}

void PluginHost::open(Library &lib) {
  dlerror();
  lib.handle = dlopen(lib.path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
  if (!lib.handle) {
    const char *e = dlerror();
    lib.reason = std::string("dlopen failed: ") + (e ? e : "unknown error");
    return;
  }
  const auto *entry = static_cast<const aacher_entry *>(dlsym(lib.handle, AACHER_ENTRY_SYMBOL));
  if (!entry) {
    lib.not_a_plugin = true;
    lib.reason = "no exported symbol '" AACHER_ENTRY_SYMBOL
                 "': not an AACHER plugin (define it with AACHER_DEFINE_PLUGIN or export a const aacher_entry of "
                 "that name)";
    return;
  }
  lib.abi = entry->abi;
  const aacher_version ours{AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH};
  if (!aacher_abi_compatible(entry->abi)) {
    lib.reason = "built against AACHER ABI " + version_string(entry->abi) + " but this host has ABI " +
                 version_string(ours) + " (the major versions must match): rebuild the plugin against this SDK";
    return;
  }
  if (!entry->init || !entry->deinit || !entry->get_factory) {
    lib.reason = "its aacher_plugin_entry has a NULL init, deinit or get_factory";
    return;
  }
  if (!acquire(lib.handle, *entry)) {
    lib.reason = "init() failed (returned 0)";
    return;
  }
  // From here on the library is initialised, so every refusal must let go of it.
  auto refuse = [&](const std::string &why) {
    lib.reason = why;
    lib.descriptors.clear();
    lib.skipped.clear();
    release(lib.handle, *entry);
  };
  const aacher_factory *factory = entry->get_factory(AACHER_FACTORY_ID);
  if (!factory) return refuse("get_factory(\"" AACHER_FACTORY_ID "\") returned NULL");
  if (!factory->count || !factory->get_descriptor || !factory->create)
    return refuse("its factory has a NULL count, get_descriptor or create");
  const uint32_t n = factory->count(factory);
  std::set<std::string> ids;
  for (uint32_t k = 0; k < n; ++k) {
    const aacher_descriptor *d = factory->get_descriptor(factory, k);
    if (!d) return refuse("get_descriptor(" + std::to_string(k) + ") returned NULL (count is " + std::to_string(n) + ")");
    const std::string e = check_descriptor(*d);
    if (!e.empty()) return refuse(e);
    if (!ids.insert(d->id).second) return refuse(std::string("two descriptors have the id '") + d->id + "'");
    // A table this host does not implement: creating it would hand over something the host then misreads.
    const char *want = aacher_kind_interface(d->kind);
    if (std::strcmp(d->interface_id, want) != 0) {
      lib.skipped.push_back(std::string("descriptor '") + d->id + "' (" + d->kind + ") has interface '" +
                            d->interface_id + "', which this host does not implement (it drives '" + want +
                            "' for kind '" + d->kind + "', ABI " + version_string(ours) + ")");
      continue;
    }
    lib.descriptors.push_back(d);
  }
  lib.entry = entry;
  lib.factory = factory;
  lib.loaded = true;
}

void PluginHost::index(const Library &lib) {
  for (const aacher_descriptor *d : lib.descriptors) {
    if (const DescriptorRef *first = find(d->id)) {
      // Not an error by itself: a config using this id must then name its plugin (config.cpp refuses otherwise).
      log_debug(std::string("descriptor id '") + d->id + "' of " + lib.path + " is also offered by " +
                first->library->path);
      continue;
    }
    index_.push_back({d, &lib});
  }
}

const DescriptorRef *PluginHost::find(std::string_view id, const char *kind) const {
  for (const DescriptorRef &r : index_)
    if (id == r.desc->id) return (!kind || std::strcmp(kind, r.desc->kind) == 0) ? &r : nullptr;
  return nullptr;
}

const aacher_descriptor *PluginHost::find_in(const Library &lib, std::string_view id) {
  for (const aacher_descriptor *d : lib.descriptors)
    if (id == d->id) return d;
  return nullptr;
}

std::vector<std::string> PluginHost::ids(const char *kind) const {
  std::vector<std::string> out;
  for (const DescriptorRef &r : index_)
    if (!kind || std::strcmp(kind, r.desc->kind) == 0) out.push_back(r.desc->id);
  return out;
}

std::vector<const Library *> PluginHost::providers(std::string_view id) const {
  std::vector<const Library *> out;
  for (const auto &lib : libraries_)
    if (lib->loaded && find_in(*lib, id)) out.push_back(lib.get());
  return out;
}

std::vector<const Library *> PluginHost::named(std::string_view name) const {
  std::vector<const Library *> out;
  for (const auto &lib : libraries_)
    if (plugin_name(lib->path) == name) out.push_back(lib.get());
  return out;
}

void *PluginHost::create(const Library &lib, const aacher_descriptor *desc, const aacher_settings *settings,
                         std::string &error) const {
  if (!lib.loaded) {
    error = "plugin " + lib.path + " is not loaded: " + lib.reason;
    return nullptr;
  }
  char buf[1024] = {0};
  void *made = lib.factory->create(lib.factory, host(), desc->id, settings, buf, sizeof buf);
  if (!made) error = buf[0] ? buf : "create() returned NULL without a message";
  return made;
}

}  // namespace aacher::host
