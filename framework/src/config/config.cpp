#include "config/config.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <set>

#include "aacher/file_io.hpp"
#include "aacher/plugin.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

const std::vector<aacher_param> &hardware_params() {
  using namespace aacher::sdk;
  static const char *const kEvaluate[] = {"each_epoch", "end", "never"};
  static const std::vector<aacher_param> params = {
      param_string("evaluate", "each_epoch", kEvaluate, 3,
                   "noise-free test episodes on the hardware env: after each epoch, after the last, or never"),
      param_int("test_episodes", 5, 0, 1000000, "hardware test episodes per evaluation (one at a time: one arm)"),
      param_float("share", 0.0, 0.0, 1.0,
                  "fraction of each cycle's training episodes collected on the hardware env, into the same replay "
                  "(0: none; else round(share x episodes_per_cycle), at least 1)"),
      param_int("max_failed_episodes", 3, 0, 1000000,
                "hardware episodes whose reset or step fails (a protective stop, a lost link) are skipped with a "
                "warning, up to this many in one train process; one more stops the run, its last checkpoint intact"),
  };
  return params;
}

namespace {

// `plugin: X` names a file when X has a '/' or ends in ".so", else a plugin by name (its file's stem on the search
// path: simbody_aubo, aubo_bridge, ...).
bool is_plugin_file(const std::string &text) {
  return text.find('/') != std::string::npos || (text.size() > 3 && text.compare(text.size() - 3, 3, ".so") == 0);
}

// The library a `plugin:` value names (loading a file first), or a ConfigError.
const Library &named_plugin(const YAML::Node &plugin, const std::string &section, const ConfigText &config,
                            const ConfigOrigin &origin, PluginHost &plugins, std::string &shown) {
  const std::string where = origin.where(section, "plugin", plugin);
  if (!plugin.IsScalar() || plugin.Scalar().empty())
    throw ConfigError(where + ": expected a plugin name (e.g. simbody_aubo) or a plugin file path, got " + given_text(plugin));
  const std::string text = plugin.Scalar();
  const Library *lib = nullptr;
  if (is_plugin_file(text)) {
    fs::path p = text;
    if (p.is_relative() && !config.base_dir.empty() && fs::exists(fs::path(config.base_dir) / p))
      p = fs::path(config.base_dir) / p;
    std::error_code ec;
    shown = fs::absolute(p, ec).lexically_normal().string();
    lib = &plugins.load_file(shown);
  } else {
    const std::vector<const Library *> found = plugins.named(text);
    if (found.empty()) {
      std::vector<std::string> names;
      for (const auto &l : plugins.libraries())
        if (std::find(names.begin(), names.end(), plugin_name(l->path)) == names.end()) names.push_back(plugin_name(l->path));
      throw ConfigError(where + ": no plugin named '" + text + "' on the search path" +
                        suggestion(text, names, "plugins") + " (a file path works too, e.g. plugin: path/to/" + text +
                        ".so)");
    }
    if (found.size() > 1) {
      std::vector<std::string> paths;
      for (const Library *l : found) paths.push_back(l->path);
      throw ConfigError(where + ": the plugin name '" + text + "' matches " + std::to_string(found.size()) +
                        " files: " + join(paths) + "; give the file path instead");
    }
    lib = found[0];
    shown = text;
  }
  if (!lib->loaded) throw ConfigError(where + ": cannot use plugin '" + lib->path + "': " + lib->reason);
  return *lib;
}

// The library offering `id` when the config names none. Two libraries offering it (the Simbody arm and the
// hardware bridge both offer AuboReach) is an error: a sim config must not drive a real arm because of the
// search order.
const Library &library_by_id(const YAML::Node &id, const std::string &section, const char *kind,
                             const ConfigOrigin &origin, PluginHost &plugins) {
  const std::string name = id.Scalar();
  std::vector<const Library *> offering;
  for (const Library *l : plugins.providers(name))
    if (std::strcmp(PluginHost::find_in(*l, name)->kind, kind) == 0) offering.push_back(l);
  if (offering.size() > 1) {
    std::string list;
    std::vector<std::string> names, paths;
    for (const Library *l : offering) {
      list += "\n  " + plugin_name(l->path) + " (" + l->path + ")";
      names.push_back(plugin_name(l->path));
      paths.push_back(l->path);
    }
    // Two copies of one plugin (an install beside a build tree) share a name: only their paths tell them apart.
    const bool unique = std::set<std::string>(names.begin(), names.end()).size() == names.size();
    throw ConfigError(origin.where(section, "id", id) + ": " + kind + " id '" + name + "' is offered by " +
                      std::to_string(offering.size()) + " plugins:" + list + "\nadd 'plugin: " +
                      (unique ? "<name>" : "<file>") + "' to the " + section + " section to choose one (" +
                      join(unique ? names : paths, " or ") + ")");
  }
  const DescriptorRef *r = plugins.find(name);
  if (!r) {
    const std::vector<std::string> known = plugins.ids(kind);
    if (known.empty())
      throw ConfigError(origin.where(section, "id", id) + ": unknown " + kind + " '" + name + "': no " + kind +
                        " plugin was found (see `aacher plugins`; AACHER_PLUGIN_PATH adds folders)");
    const std::string best = closest_match(name, known);
    throw ConfigError(origin.where(section, "id", id) + ": unknown " + kind + " '" + name + "'" +
                      (best.empty() ? "" : " (did you mean '" + best + "'?)") + "; known " + kind +
                      " ids: " + join(known));
  }
  return offering.empty() ? *r->library : *offering[0];
}

}  // namespace

ResolvedPlugin resolve_plugin(const YAML::Node &node, const std::string &section, const char *kind,
                              const ConfigText &config, const ConfigOrigin &origin, PluginHost &plugins) {
  if (!node.IsDefined() || node.IsNull())
    throw ConfigError(config.file + ": missing section '" + section + "' (it needs at least 'id: <" + kind +
                      " id>'; `aacher plugins` lists them)");
  if (!node.IsMap())
    throw ConfigError(origin.where(section, "", node) + ": expected a map with 'id' and settings, got " + given_text(node));

  ResolvedPlugin out;
  if (const YAML::Node plugin = node["plugin"]; plugin.IsDefined())
    out.library = &named_plugin(plugin, section, config, origin, plugins, out.plugin);

  const YAML::Node id = node["id"];
  if (!id.IsDefined() || id.IsNull()) {
    const std::vector<std::string> known = plugins.ids(kind);
    throw ConfigError(origin.where(section, "", node) + ": missing key 'id'" +
                      (known.empty() ? "" : " (known " + std::string(kind) + " ids: " + join(known) + ")"));
  }
  if (!id.IsScalar()) throw ConfigError(origin.where(section, "id", id) + ": expected a descriptor id, got " + given_text(id));
  out.id = id.Scalar();

  if (out.library) {
    out.desc = PluginHost::find_in(*out.library, out.id);
    if (!out.desc) {
      std::vector<std::string> have;
      for (const aacher_descriptor *d : out.library->descriptors) have.push_back(d->id);
      throw ConfigError(origin.where(section, "id", id) + ": plugin '" + out.plugin + "' has no descriptor '" + out.id +
                        "'" + suggestion(out.id, have, "ids in it"));
    }
  } else {
    out.library = &library_by_id(id, section, kind, origin, plugins);
    out.desc = PluginHost::find_in(*out.library, out.id);
  }
  if (std::strcmp(out.desc->kind, kind) != 0)
    throw ConfigError(origin.where(section, "id", id) + ": '" + out.id + "' is an " + out.desc->kind + ", not an " +
                      kind);

  out.settings = resolve_settings(node, section, out.desc->params, out.desc->param_count, origin,
                                  section + " '" + out.id + "'", {"id", "plugin"});
  return out;
}

namespace {

// The config text as a YAML map (an empty file is an empty map).
YAML::Node parse_root(const ConfigText &config) {
  YAML::Node root;
  try {
    root = YAML::Load(config.text);
  } catch (const YAML::ParserException &e) {
    throw ConfigError(config.file + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                      ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception &e) {
    throw ConfigError(config.file + ": cannot read YAML: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap())
    throw ConfigError(config.file + ": the top level must be a map with seed, run_dir, env, agent, train; got " +
                      given_text(root));
  return root;
}

// Top-level keys: known ones only, each once.
void check_top_keys(const YAML::Node &root, const ConfigOrigin &origin) {
  std::set<std::string> seen;
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string key = it->first.Scalar();
    if (!seen.insert(key).second) throw ConfigError(origin.where("", key, it->first) + ": key '" + key + "' is given twice");
    if (std::find(kTopKeys.begin(), kTopKeys.end(), key) == kTopKeys.end())
      throw ConfigError(origin.where("", key, it->first) + ": unknown top-level key '" + key + "'" +
                        suggestion(key, kTopKeys, "top-level keys"));
  }
}

void read_seed_and_run_dir(const YAML::Node &root, const ConfigText &config, const ConfigOrigin &origin,
                           ResolvedConfig &out) {
  if (const YAML::Node seed = root["seed"]; seed.IsDefined()) {
    int64_t s = 0;
    if (!yaml_int(seed, s) || s < 0)
      throw ConfigError(origin.where("", "seed", seed) + ": expected a non-negative int, got " + given_text(seed));
    out.seed = static_cast<uint64_t>(s);
  }
  out.run_dir = config.default_run_dir;
  if (const YAML::Node rd = root["run_dir"]; rd.IsDefined()) {
    if (!rd.IsScalar() || rd.Scalar().empty())
      throw ConfigError(origin.where("", "run_dir", rd) + ": expected a folder path, got " + given_text(rd));
    out.run_dir = rd.Scalar();
  }
  if (out.run_dir.empty()) throw ConfigError(config.file + ": no run_dir given");
}

void emit_plugin(YAML::Emitter &y, const ResolvedPlugin &p) {
  y << YAML::Key << "id" << YAML::Value << p.id;
  if (!p.plugin.empty()) y << YAML::Key << "plugin" << YAML::Value << p.plugin;
  emit_settings(y, p.settings);
}

// The resolved config as YAML: every section, every default; `hardware:` only when given, so a config without it
// resolves with no hardware section at all (not an empty or defaulted one).
std::string resolved_yaml(const ResolvedConfig &c) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "seed" << YAML::Value << static_cast<unsigned long long>(c.seed);
  y << YAML::Key << "run_dir" << YAML::Value << c.run_dir;
  for (const ResolvedPlugin *p : {&c.env, &c.agent}) {
    y << YAML::Key << p->desc->kind << YAML::Value << YAML::BeginMap;
    emit_plugin(y, *p);
    y << YAML::EndMap;
  }
  y << YAML::Key << "train" << YAML::Value << YAML::BeginMap;
  emit_settings(y, c.train);
  y << YAML::EndMap;
  if (c.has_hardware) {
    y << YAML::Key << "hardware" << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "env" << YAML::Value << YAML::BeginMap;
    emit_plugin(y, c.hardware_env);
    y << YAML::EndMap;
    emit_settings(y, c.hardware);
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

}  // namespace

ResolvedConfig resolve_config(const ConfigText &config, const std::vector<std::string> &sets, PluginHost &plugins,
                              const std::vector<aacher_param> &train_schema) {
  YAML::Node root = parse_root(config);
  ConfigOrigin origin;
  origin.file = config.file;
  check_top_keys(root, origin);
  apply_overrides(root, sets, origin);

  ResolvedConfig out;
  out.file = config.file;
  read_seed_and_run_dir(root, config, origin, out);
  out.env = resolve_plugin(root["env"], "env", AACHER_KIND_ENV, config, origin, plugins);
  out.agent = resolve_plugin(root["agent"], "agent", AACHER_KIND_AGENT, config, origin, plugins);
  out.train = resolve_settings(root["train"], "train", train_schema.data(), static_cast<uint32_t>(train_schema.size()),
                               origin, "the train section");
  if (const YAML::Node hw = root["hardware"]; hw.IsDefined() && !hw.IsNull()) {
    if (!hw.IsMap())
      throw ConfigError(origin.where("hardware", "", hw) +
                        ": expected a map with env, evaluate, test_episodes, share, max_failed_episodes; got " +
                        given_text(hw));
    out.has_hardware = true;
    out.hardware_env = resolve_plugin(hw["env"], "hardware.env", AACHER_KIND_ENV, config, origin, plugins);
    const std::vector<aacher_param> &schema = hardware_params();
    out.hardware = resolve_settings(hw, "hardware", schema.data(), static_cast<uint32_t>(schema.size()), origin,
                                    "the hardware section", {"env"});
  }
  out.yaml = resolved_yaml(out);
  return out;
}

ResolvedConfig load_config(const std::string &path, const std::vector<std::string> &sets, PluginHost &plugins,
                           const std::vector<aacher_param> &train_schema) {
  ConfigText c;
  try {
    c.text = read_file(path);
  } catch (const std::runtime_error &e) {  // "cannot read 'PATH': reason"
    const std::string why = e.what();
    throw ConfigError(path + ": cannot open the config file: " + why.substr(why.rfind("': ") + 3));
  }
  c.file = path;
  c.default_run_dir = (fs::path("runs") / fs::path(path).stem()).string();
  c.base_dir = fs::path(path).parent_path().string();
  return resolve_config(c, sets, plugins, train_schema);
}

}  // namespace aacher::host
