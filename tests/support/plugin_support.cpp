#include "plugin_support.hpp"

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <memory>
#include <mutex>
#include <stdexcept>

namespace test_support {

namespace {

void drop_log(const aacher_host *, aacher_log_level, const char *, const char *) {}
const void *no_extension(const aacher_host *, const char *) { return nullptr; }

[[noreturn]] void bad_value(const std::string &key, const std::string &why) {
  throw std::invalid_argument("test settings: '" + key + "' " + why);
}

// The whole of `text` as a number (an integer when `integer`), as `--set` reads it.
double parse(const std::string &key, const std::string &text, bool integer) {
  size_t used = 0;
  double x = 0;
  try {
    x = integer ? static_cast<double>(std::stoll(text, &used)) : std::stod(text, &used);
  } catch (const std::exception &) {
    used = 0;
  }
  if (used == 0 || used != text.size()) bad_value(key, "cannot be set to '" + text + "'");
  return x;
}

// Applies v to the setting's value by its schema type; the strings and lists it points at live in the deques.
void apply(aacher_value &out, const std::string &key, const Value &v, std::deque<std::string> &strings,
           std::deque<std::vector<double>> &lists) {
  using K = Value::Kind;
  switch (out.type) {
    case AACHER_PARAM_STRING:
      if (v.kind != K::text) bad_value(key, "is text");
      out.s = strings.emplace_back(v.text).c_str();
      return;
    case AACHER_PARAM_BOOL:
      if (v.kind == K::list || (v.kind == K::text && v.text != "true" && v.text != "false"))
        bad_value(key, "is true or false");
      out.b = v.kind == K::text ? v.text == "true" : v.number != 0;
      return;
    case AACHER_PARAM_INT:
      if (v.kind == K::list) bad_value(key, "is an integer");
      out.i = static_cast<int64_t>(v.kind == K::text ? parse(key, v.text, true) : v.number);
      return;
    case AACHER_PARAM_FLOAT:
      if (v.kind == K::list) bad_value(key, "is a number");
      out.f = v.kind == K::text ? parse(key, v.text, false) : v.number;
      return;
    case AACHER_PARAM_FLOAT_LIST:
      if (v.kind != K::list) bad_value(key, "is a list of numbers");
      out.list = lists.emplace_back(v.list).data();
      out.list_len = static_cast<uint32_t>(v.list.size());
      return;
    default:
      bad_value(key, "has a type this helper does not set");
  }
}

const aacher_descriptor &checked(const aacher_descriptor *d) {
  if (!d) throw std::invalid_argument("test settings: no descriptor (the id is not in the library)");
  return *d;
}

}  // namespace

const aacher_host *null_host() {
  static const aacher_host h{
      {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH}, "test null host", nullptr, drop_log, no_extension};
  return &h;
}

Library::Library(const std::string &file, const aacher_host *init_host) : host(init_host), path(file) {
  handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
  if (!handle) {
    ADD_FAILURE() << "dlopen " << path << ": " << dlerror();
    return;
  }
  entry = static_cast<const aacher_entry *>(dlsym(handle, AACHER_ENTRY_SYMBOL));
  if (!entry) {
    ADD_FAILURE() << path << " has no " AACHER_ENTRY_SYMBOL;
    return;
  }
  if (entry->abi.major != AACHER_ABI_MAJOR) {
    ADD_FAILURE() << path << " is of ABI major " << entry->abi.major << ", the tests of " << AACHER_ABI_MAJOR;
    entry = nullptr;
    return;
  }
  if (!entry->init(host)) {
    ADD_FAILURE() << path << ": init failed";
    entry = nullptr;
    return;
  }
  factory = entry->get_factory(AACHER_FACTORY_ID);
  if (!factory) ADD_FAILURE() << path << " has no factory " AACHER_FACTORY_ID;
}

Library::~Library() {
  if (entry) entry->deinit();
  if (handle) dlclose(handle);
}

const aacher_descriptor *Library::descriptor(const std::string &id) const {
  for (uint32_t i = 0; factory && i < factory->count(factory); ++i) {
    const aacher_descriptor *d = factory->get_descriptor(factory, i);
    if (d && id == d->id) return d;
  }
  return nullptr;
}

const Library &library(const std::string &path) {
  static std::mutex lock;
  static std::map<std::string, std::unique_ptr<Library>> loaded;
  const std::lock_guard<std::mutex> guard(lock);
  auto &lib = loaded[path];
  if (!lib) lib = std::make_unique<Library>(path, null_host());
  return *lib;
}

Settings::Settings(const aacher_param *params, uint32_t count, const Overrides &overrides) {
  for (uint32_t k = 0; k < count; ++k) items.push_back({params[k].key, params[k].default_value});
  for (const auto &[key, value] : overrides) apply((*this)[key], key, value, strings_, lists_);
  view = {static_cast<uint32_t>(items.size()), items.data()};
}

Settings::Settings(const aacher_descriptor *descriptor, const Overrides &overrides)
    : Settings(checked(descriptor).params, descriptor->param_count, overrides) {}

aacher_value &Settings::operator[](const std::string &key) {
  for (auto &s : items)
    if (key == s.key) return s.value;
  throw std::invalid_argument("test settings: the schema has no key '" + key + "'");
}

void *create(const Library &lib, const std::string &id, const Settings &settings, std::string *error) {
  char err[512] = "";
  void *made = lib.factory ? lib.factory->create(lib.factory, lib.host, id.c_str(), &settings.view, err, sizeof err)
                           : nullptr;
  if (error) *error = lib.factory ? err : lib.path + " did not load";
  return made;
}

EnvInstance::EnvInstance(const Library &lib, const std::string &id, const Overrides &overrides) {
  const aacher_descriptor *d = lib.descriptor(id);
  if (!d) throw std::runtime_error(lib.path + " has no descriptor " + id);
  const Settings settings(d, overrides);
  std::string error;
  env = static_cast<aacher_env *>(create(lib, id, settings, &error));
  if (!env) throw std::runtime_error("create " + id + ": " + error);
  const aacher_env_spec *spec = env->spec(env);
  for (uint32_t k = 0; k < spec->observation_count; ++k) {
    int64_t n = 1;
    for (uint32_t r = 0; r < spec->observations[k].rank; ++r) n *= spec->observations[k].shape[r];
    buffers.emplace_back(static_cast<size_t>(n));
  }
  for (auto &b : buffers) pointers.push_back(b.data());
}

EnvInstance::~EnvInstance() {
  if (env) env->destroy(env);
}

}  // namespace test_support
