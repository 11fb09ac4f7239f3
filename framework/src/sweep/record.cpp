#include "sweep/record.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "aacher/file_io.hpp"
#include "sweep/child.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

std::string log_path(const SweepRun &r) { return (fs::path(r.dir) / "stdout.log").string(); }

std::string sweep_json_path(const SweepPlan &plan) { return (fs::path(plan.out_dir) / "sweep.json").string(); }

std::string relative_dir(const SweepPlan &plan, const SweepRun &r) {
  return fs::path(r.dir).lexically_relative(plan.out_dir).string();
}

nlohmann::json sweep_record(const SweepPlan &plan) {
  nlohmann::json j = {{"name", plan.name},
                      {"file", plan.file},
                      {"out_dir", plan.out_dir},
                      {"settings", plan.settings},
                      {"updated", now_text()}};
  if (!plan.reference.empty()) j["reference"] = plan.reference;
  return j;
}

nlohmann::json run_record(const SweepPlan &plan, const SweepRun &r, RunState action) {
  nlohmann::json j = {{"setting", r.setting},
                      {"base", r.base},
                      {"base_stem", r.base_stem},
                      {"seed", r.seed},
                      {"dir", relative_dir(plan, r)},
                      {"log", fs::path(log_path(r)).lexically_relative(plan.out_dir).string()},
                      {"action", action_name(action)}};
  if (r.ranks > 1) j["ranks"] = r.ranks;
  nlohmann::json sets = nlohmann::json::object();
  for (const auto &o : r.overrides) sets[o.key] = o.value;
  j["overrides"] = sets;
  return j;
}

std::map<std::string, nlohmann::json> read_run_records(const SweepPlan &plan, nlohmann::json *sweep) {
  std::map<std::string, nlohmann::json> out;
  const std::string path = sweep_json_path(plan);
  if (!fs::exists(path)) return out;
  try {
    const nlohmann::json j = nlohmann::json::parse(read_file(path));
    for (const auto &r : j.at("runs")) out[r.at("dir").get<std::string>()] = r;
    if (sweep) *sweep = j;
  } catch (const std::exception &e) {
    throw std::runtime_error(path + ": not a sweep.json of `aacher sweep`: " + e.what());
  }
  return out;
}

nlohmann::json records_left_out(const SweepPlan &plan, const std::map<std::string, nlohmann::json> &records) {
  std::set<std::string> planned;
  for (const SweepRun &r : plan.runs) planned.insert(relative_dir(plan, r));
  nlohmann::json out = nlohmann::json::array();
  for (const auto &[dir, rec] : records)
    if (!planned.count(dir)) out.push_back(rec);
  return out;
}

FolderLock::FolderLock(const std::string &out_dir) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create the sweep folder '" + out_dir + "': " + ec.message());
  const std::string path = (fs::path(out_dir) / "sweep.lock").string();
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot open '" + path + "': " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char holder[32] = {0};
    (void)!::pread(fd_, holder, sizeof holder - 1, 0);
    ::close(fd_);
    std::string pid(holder);
    pid.erase(pid.find_last_not_of(" \n") + 1);
    if (err != EWOULDBLOCK) throw std::runtime_error("cannot lock '" + path + "': " + std::strerror(err));
    throw std::runtime_error("the sweep folder '" + out_dir + "' is in use by another `aacher sweep` (" +
                             (pid.empty() ? "" : "pid " + pid + ", ") + path + "); wait for it or stop it first");
  }
  // The pid is only for another sweep's message; the lock holds without it.
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0) (void)!::pwrite(fd_, pid.data(), pid.size(), 0);
}

FolderLock::~FolderLock() { ::close(fd_); }

}  // namespace aacher::host
