#include "run/checkpoint.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "aacher/file_io.hpp"
#include "run/rollout.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

namespace {

const char *const kMagic = "aacher-host-state";

std::string sys_error() { return std::strerror(errno); }

std::string hex64(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// Parses the epoch number of "epoch_NNNN..." file names; -1 when the name is not one of ours.
int64_t epoch_of(const std::string &name) {
  if (name.rfind("epoch_", 0) != 0) return -1;
  int64_t e = -1;
  const char *b = name.data() + 6, *end = name.data() + name.size();
  auto [p, ec] = std::from_chars(b, end, e);
  if (ec != std::errc() || p == b || (p != end && *p != '.')) return -1;
  return e;
}

}  // namespace

void hash_file(const std::string &path, uint64_t &size, uint64_t &hash) {
  std::FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot read '" + path + "': " + sys_error());
  std::vector<char> buf(1 << 16);
  size = 0;
  hash = kFnv1a64Offset;
  size_t got;
  while ((got = std::fread(buf.data(), 1, buf.size(), f)) > 0) {
    hash = fnv1a64(buf.data(), got, hash);
    size += got;
  }
  const bool bad = std::ferror(f);
  std::fclose(f);
  if (bad) throw std::runtime_error("cannot read '" + path + "'");
}

uint64_t config_fingerprint(const std::string &yaml) {
  std::istringstream in(yaml);
  std::string line, kept;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t' || line.back() == '\r')) line.pop_back();
    if (line.rfind("run_dir:", 0) == 0) continue;
    kept += line;
    kept += '\n';
  }
  while (!kept.empty() && kept.back() == '\n') kept.pop_back();
  return fnv1a64(kept.data(), kept.size());
}

// ---------------------------------------------------------------------------------------------------------

std::string serialize_host_state(const HostState &s) {
  char t[64];
  std::snprintf(t, sizeof t, "%.17g", s.total_time_s);
  std::ostringstream o;
  o << kMagic << ' ' << s.version << '\n'
    << "epoch " << s.epoch << '\n'
    << "seed " << s.seed << '\n'
    << "workers " << s.workers << '\n'
    << "env " << s.env_id << '\n'
    << "agent " << s.agent_id << '\n'
    << "obs_dim " << s.obs_dim << '\n'
    << "goal_dim " << s.goal_dim << '\n'
    << "action_dim " << s.action_dim << '\n'
    << "max_episode_steps " << s.max_episode_steps << '\n'
    << "episodes_per_cycle " << s.episodes_per_cycle << '\n'
    << "cycles " << s.cycles << '\n'
    << "config_hash " << hex64(s.config_hash) << '\n'
    << "train_episodes " << s.train_episodes << '\n'
    << "train_batches " << s.train_batches << '\n'
    << "total_time_s " << t << '\n'
    << "agent_file " << s.agent_file << '\n'
    << "agent_file_size " << s.agent_file_size << '\n'
    << "agent_file_hash " << hex64(s.agent_file_hash) << '\n';
  std::string body = o.str();
  return body + "checksum " + hex64(fnv1a64(body.data(), body.size())) + "\n";
}

HostState parse_host_state(const std::string &text, const std::string &path) {
  const std::string who = "host state '" + path + "'";
  if (text.rfind(kMagic, 0) != 0) throw std::runtime_error(who + " is not an aacher host state file");
  // The checksum line comes last; without it (or without its newline) the file was cut short.
  const size_t at = text.rfind("\nchecksum ");
  if (at == std::string::npos || text.empty() || text.back() != '\n')
    throw std::runtime_error(who + " is truncated (no checksum line at its end)");
  const std::string body = text.substr(0, at + 1);
  const std::string want = text.substr(at + 10, text.size() - at - 11);
  if (want != hex64(fnv1a64(body.data(), body.size())))
    throw std::runtime_error(who + " is corrupted (checksum mismatch)");

  std::map<std::string, std::string> kv;
  std::istringstream in(body);
  std::string line;
  std::getline(in, line);
  const size_t skip = std::strlen(kMagic) + 1;  // "aacher-host-state <version>"
  const std::string version = line.size() > skip ? line.substr(skip) : "?";
  if (version != std::to_string(kHostStateVersion))
    throw std::runtime_error(who + " has format version " + version + "; this aacher reads version " +
                             std::to_string(kHostStateVersion));
  while (std::getline(in, line)) {
    const size_t sp = line.find(' ');
    kv[line.substr(0, sp)] = sp == std::string::npos ? "" : line.substr(sp + 1);
  }
  auto field = [&](const char *key) -> const std::string & {
    auto it = kv.find(key);
    if (it == kv.end()) throw std::runtime_error(who + " has no field '" + key + "'");
    return it->second;
  };
  auto num = [&](const char *key, auto &out, int base = 10) {
    const std::string &v = field(key);
    auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out, base);
    if (ec != std::errc() || p != v.data() + v.size())
      throw std::runtime_error(who + ": field '" + key + "' has a bad value '" + v + "'");
  };
  HostState s;
  s.version = kHostStateVersion;
  num("epoch", s.epoch);
  num("seed", s.seed);
  num("workers", s.workers);
  s.env_id = field("env");
  s.agent_id = field("agent");
  num("obs_dim", s.obs_dim);
  num("goal_dim", s.goal_dim);
  num("action_dim", s.action_dim);
  num("max_episode_steps", s.max_episode_steps);
  num("episodes_per_cycle", s.episodes_per_cycle);
  num("cycles", s.cycles);
  num("config_hash", s.config_hash, 16);
  num("train_episodes", s.train_episodes);
  num("train_batches", s.train_batches);
  {
    const std::string &v = field("total_time_s");
    char *end = nullptr;
    s.total_time_s = std::strtod(v.c_str(), &end);
    if (v.empty() || *end) throw std::runtime_error(who + ": field 'total_time_s' has a bad value '" + v + "'");
  }
  s.agent_file = field("agent_file");
  num("agent_file_size", s.agent_file_size);
  num("agent_file_hash", s.agent_file_hash, 16);
  if (s.epoch < 0) throw std::runtime_error(who + ": epoch " + std::to_string(s.epoch) + " is negative");
  if (s.agent_file.empty() || s.agent_file.find('/') != std::string::npos)
    throw std::runtime_error(who + ": bad agent_file '" + s.agent_file + "'");
  return s;
}

// ---------------------------------------------------------------------------------------------------------

std::string checkpoint_stem(int64_t epoch) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "epoch_%04lld", static_cast<long long>(epoch));
  return buf;
}

std::string checkpoints_dir(const std::string &run_dir) { return (fs::path(run_dir) / "checkpoints").string(); }

void commit_checkpoint(const std::string &run_dir, HostState state, int keep) {
  const fs::path dir = checkpoints_dir(run_dir);
  const std::string stem = checkpoint_stem(state.epoch);
  if (state.agent_file.empty()) state.agent_file = stem + ".agent";
  hash_file((dir / state.agent_file).string(), state.agent_file_size, state.agent_file_hash);
  write_file_atomic((dir / (stem + ".state")).string(), serialize_host_state(state));
  write_file_atomic((dir / "latest").string(), stem + "\n");

  // Keep the newest `keep` complete epochs up to this one; anything newer is a leftover of a killed run.
  std::set<int64_t> complete;
  std::error_code ec;
  for (const auto &e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const int64_t ep = epoch_of(name);
    if (ep >= 0 && ep <= state.epoch && name == checkpoint_stem(ep) + ".state") complete.insert(ep);
  }
  std::set<int64_t> kept;
  for (auto it = complete.rbegin(); it != complete.rend() && int(kept.size()) < std::max(1, keep); ++it)
    kept.insert(*it);
  for (const auto &e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const int64_t ep = epoch_of(name);
    const bool tmp = name.size() > 4 && name.compare(name.size() - 4, 4, ".tmp") == 0;  // left by a kill
    if (ep >= 0 && (!kept.count(ep) || tmp)) fs::remove(e.path(), ec);
  }
}

std::string read_latest(const std::string &run_dir) {
  const fs::path p = fs::path(checkpoints_dir(run_dir)) / "latest";
  std::error_code ec;
  if (!fs::exists(p, ec)) return "";
  std::string s = read_file(p.string());
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  if (epoch_of(s) < 0 || s != checkpoint_stem(epoch_of(s)))
    throw std::runtime_error("'" + p.string() + "' does not name a checkpoint (it holds '" + s + "')");
  return s;
}

std::vector<std::string> resume_candidates(const std::string &run_dir, std::string &note) {
  note.clear();
  std::string latest;
  try {
    latest = read_latest(run_dir);
    if (latest.empty()) note = "'" + (fs::path(checkpoints_dir(run_dir)) / "latest").string() + "' is missing";
  } catch (const std::exception &e) {
    note = e.what();
  }
  const int64_t newest = latest.empty() ? INT64_MAX : epoch_of(latest);
  std::set<int64_t, std::greater<>> epochs;
  std::error_code ec;
  for (const auto &e : fs::directory_iterator(checkpoints_dir(run_dir), ec)) {
    const std::string name = e.path().filename().string();
    const int64_t ep = epoch_of(name);
    if (ep >= 0 && ep < newest && name == checkpoint_stem(ep) + ".state") epochs.insert(ep);
  }
  std::vector<std::string> out;
  if (!latest.empty()) out.push_back(latest);
  for (int64_t ep : epochs) out.push_back(checkpoint_stem(ep));
  if (latest.empty() && out.empty()) note.clear();  // nothing was ever committed: not a damaged folder
  return out;
}

HostState load_checkpoint(const std::string &run_dir, const std::string &stem) {
  const fs::path dir = checkpoints_dir(run_dir);
  const std::string state_path = (dir / (stem + ".state")).string();
  HostState s = parse_host_state(read_file(state_path), state_path);
  if (checkpoint_stem(s.epoch) != stem)
    throw std::runtime_error("host state '" + state_path + "' is for epoch " + std::to_string(s.epoch));
  const std::string agent_path = (dir / s.agent_file).string();
  uint64_t size = 0, hash = 0;
  hash_file(agent_path, size, hash);
  if (size != s.agent_file_size || hash != s.agent_file_hash)
    throw std::runtime_error("agent checkpoint '" + agent_path + "' does not match host state '" + state_path +
                             "' (size " + std::to_string(size) + " vs " + std::to_string(s.agent_file_size) +
                             (size == s.agent_file_size ? ", hash differs" : "") + ")");
  return s;
}

void clear_checkpoints(const std::string &run_dir) {
  const fs::path dir = checkpoints_dir(run_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const auto &e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    const bool latest_tmp = name.rfind("latest.", 0) == 0 && name.size() > 4 &&
                            name.compare(name.size() - 4, 4, ".tmp") == 0;  // write_file_atomic's, left by a kill
    if (epoch_of(name) >= 0 || name == "latest" || latest_tmp) fs::remove(e.path(), ec);
  }
}

CheckpointFile resolve_checkpoint(const std::string &arg) {
  CheckpointFile out;
  fs::path p(arg);
  std::error_code ec;
  if (fs::is_directory(p, ec)) {
    const fs::path run = fs::exists(p / "latest", ec) ? p.parent_path() : p;
    const std::string stem = read_latest(run.string());
    if (stem.empty()) throw std::runtime_error("'" + arg + "' holds no complete checkpoint (no checkpoints/latest)");
    out.state = load_checkpoint(run.string(), stem);
    out.has_state = true;
    out.agent_file = (fs::path(checkpoints_dir(run.string())) / out.state.agent_file).string();
    return out;
  }
  if (!fs::exists(p, ec)) throw std::runtime_error("checkpoint '" + arg + "' does not exist");
  if (p.extension() == ".agent" && p.parent_path().filename() == "checkpoints" &&
      fs::exists(fs::path(p).replace_extension(".state"), ec)) {
    out.state = load_checkpoint(p.parent_path().parent_path().string(), p.stem().string());
    out.has_state = true;
  }
  out.agent_file = p.string();
  return out;
}

void load_agent_checkpoint(aacher_agent &agent, const CheckpointFile &file, const std::string &env_id,
                           const std::string &agent_id) {
  if (file.has_state) {
    if (file.state.env_id != env_id)
      throw std::runtime_error("checkpoint '" + file.agent_file + "' was trained on env '" + file.state.env_id +
                               "', this config uses '" + env_id + "'");
    if (file.state.agent_id != agent_id)
      throw std::runtime_error("checkpoint '" + file.agent_file + "' was written by agent '" + file.state.agent_id +
                               "', this config uses '" + agent_id + "'");
  }
  if (agent.load(&agent, file.agent_file.c_str()) != AACHER_OK)
    throw std::runtime_error("cannot load checkpoint '" + file.agent_file + "': " + agent_error(agent, "load"));
}

}  // namespace aacher::host
