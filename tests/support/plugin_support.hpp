// What a test needs to drive a plugin through its C ABI as the host does: a host that offers nothing, the dlopen
// loader, and resolved settings built from a schema's defaults with some keys overridden.
#ifndef AACHER_TESTS_SUPPORT_PLUGIN_SUPPORT_HPP
#define AACHER_TESTS_SUPPORT_PLUGIN_SUPPORT_HPP

#include <deque>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "aacher/aacher.h"

namespace test_support {

// A host table that drops log lines and offers no extension: what a plugin must treat as no host at all.
const aacher_host *null_host();

// A plugin library opened with dlopen and initialised with `host` (which may be NULL, as for a tool). On any
// failure (dlopen, no entry symbol, another ABI major, init, no factory) a gtest failure names the file and the
// step, and factory stays NULL. The destructor deinits and closes the library.
struct Library {
  void *handle = nullptr;
  const aacher_entry *entry = nullptr;
  const aacher_factory *factory = nullptr;
  const aacher_host *host = nullptr;  // the table init() got, passed again to create()
  std::string path;

  Library(const std::string &path, const aacher_host *host);
  ~Library();
  Library(const Library &) = delete;
  Library &operator=(const Library &) = delete;

  // The descriptor of `id`, or NULL (also when the library did not load).
  const aacher_descriptor *descriptor(const std::string &id) const;
};

// The library at `path`, loaded once per test program (with null_host()) and kept until exit.
const Library &library(const std::string &path);

// A value a test sets for one key. Applied by the schema's type: text is parsed as `--set` parses it (numbers,
// true/false); a number sets an INT, FLOAT or BOOL (non-zero: true); a list sets a FLOAT_LIST.
struct Value {
  enum class Kind { text, number, boolean, list } kind;
  std::string text;
  double number = 0;
  std::vector<double> list;
  Value(const char *s) : kind(Kind::text), text(s) {}
  Value(std::string s) : kind(Kind::text), text(std::move(s)) {}
  Value(double x) : kind(Kind::number), number(x) {}
  Value(int x) : kind(Kind::number), number(x) {}
  Value(bool b) : kind(Kind::boolean), number(b ? 1 : 0) {}
  Value(std::vector<double> v) : kind(Kind::list), list(std::move(v)) {}
  Value(std::initializer_list<double> v) : kind(Kind::list), list(v) {}
};
using Overrides = std::map<std::string, Value>;

// Resolved settings as the host passes them to create(): every schema key in schema order, its default unless
// `overrides` sets it. A key the schema lacks, or a value that does not fit the key's type, throws
// std::invalid_argument naming the key.
struct Settings {
  std::vector<aacher_setting> items;
  aacher_settings view{};

  Settings(const aacher_param *params, uint32_t count, const Overrides &overrides = {});
  Settings(const aacher_descriptor *descriptor, const Overrides &overrides = {});
  Settings(const Settings &) = delete;
  Settings &operator=(const Settings &) = delete;

  // The value of `key`, to change after construction (throws std::invalid_argument for a key not in the schema).
  aacher_value &operator[](const std::string &key);

 private:
  std::deque<std::string> strings_;         // the text values items point at
  std::deque<std::vector<double>> lists_;  // the list values items point at
};

// An instance of `id` (an aacher_env or aacher_agent) from `lib`, created with lib.host; NULL when create
// fails, with the plugin's message in *error when given.
void *create(const Library &lib, const std::string &id, const Settings &settings, std::string *error = nullptr);

// An env instance of `id` from `lib` (the schema's defaults and `overrides`) with one buffer per observation of
// its spec, as the host gives reset and step; destroyed with this. Throws std::runtime_error naming the id when
// the library has no such id or create fails.
struct EnvInstance {
  aacher_env *env = nullptr;
  std::vector<std::vector<float>> buffers;
  std::vector<float *> pointers;  // buffers' data, in spec order

  EnvInstance(const Library &lib, const std::string &id, const Overrides &overrides = {});
  ~EnvInstance();
  EnvInstance(const EnvInstance &) = delete;
  EnvInstance &operator=(const EnvInstance &) = delete;
};

}  // namespace test_support

#endif
