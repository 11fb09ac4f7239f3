// `aacher sweep --slurm`: the runs that are not done as one Slurm job array, one task per run (the task id is the
// run's index in the plan), into the same run folders as a local sweep. Each task decides when it starts whether
// to start or resume its run, so a requeued task and a re-submitted sweep continue from the checkpoint.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>

#include <fmt/format.h>

#include "aacher/file_io.hpp"
#include "common/config_error.hpp"
#include "common/text.hpp"
#include "sweep/child.hpp"
#include "sweep/record.hpp"
#include "sweep/slurm.hpp"
#include "sweep/sweep.hpp"

namespace fs = std::filesystem;

namespace aacher::host {

std::string array_job_of(const std::string &task) { return task.substr(0, task.find('_')); }

namespace {

std::vector<std::string> lines_of(const std::string &text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

std::vector<std::string> fields_of(const std::string &line) {
  std::vector<std::string> out;
  size_t start = 0;
  for (size_t bar; (bar = line.find('|', start)) != std::string::npos; start = bar + 1)
    out.push_back(line.substr(start, bar - start));
  out.push_back(line.substr(start));
  return out;
}

std::string first_line(const std::string &text) {
  const std::vector<std::string> l = lines_of(text);
  return l.empty() ? "" : l.front();
}

// What went wrong with a Slurm command, for a message.
std::string failure(const char *command, int rc, const std::string &err) {
  if (rc == 127 && err.empty()) return std::string(command) + " is not installed (not on PATH)";
  return std::string(command) + " failed (exit " + std::to_string(rc) + ")" + (err.empty() ? "" : ": " + first_line(err));
}

bool has_space(const std::string &s) {
  return std::any_of(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); });
}

// 0,1,2,5,7,8 -> "0-2,5,7-8".
std::string array_ranges(const std::vector<size_t> &indices) {
  std::string out;
  for (size_t k = 0; k < indices.size();) {
    size_t end = k;
    while (end + 1 < indices.size() && indices[end + 1] == indices[end] + 1) ++end;
    if (!out.empty()) out += ',';
    out += std::to_string(indices[k]);
    if (end > k) out += '-' + std::to_string(indices[end]);
    k = end + 1;
  }
  return out;
}

bool is_control(unsigned char c) { return c < 0x20 || c == 0x7f; }

// A value for a message: in double quotes, control characters written as \n, \t or \xNN.
std::string visible(const std::string &s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (c == '\r') out += "\\r";
    else if (is_control(c)) out += fmt::format("\\x{:02x}", unsigned(c));
    else if (c == '"' || c == '\\') out += std::string("\\") + char(c);
    else out += char(c);
  }
  return out + "\"";
}

// Every value the batch script holds is free of control characters: a newline would end its #SBATCH or comment
// line and start a command of its own, run by bash on the cluster.
void check_script_value(const std::string &what, const std::string &value) {
  for (size_t k = 0; k < value.size(); ++k)
    if (is_control(static_cast<unsigned char>(value[k])))
      throw ConfigError("--slurm: " + what + " " + visible(value) + " has a control character (" +
                        visible(value.substr(k, 1)) + " at byte " + std::to_string(k) +
                        "), which a Slurm batch script cannot hold");
}

// An #SBATCH value (of `what`, for the message): in double quotes, with ", \ and # escaped (sbatch reads a
// backslash-escaped character as it is, and an unescaped # as the start of a comment). sbatch starts another
// component of a heterogeneous job at a line with "hetjob" (or "packjob") anywhere in it: such a value is refused.
std::string sbatch_quote(const std::string &what, const std::string &v) {
  check_script_value(what, v);
  std::string lower = v;
  for (char &c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const char *word : {"hetjob", "packjob"})
    if (lower.find(word) != std::string::npos)
      throw ConfigError("--slurm: " + what + " " + visible(v) + " has '" + word +
                        "' in it, which sbatch reads in an #SBATCH line as the start of another job component");
  std::string out = "\"";
  for (char c : v) {
    if (c == '"' || c == '\\' || c == '#') out += '\\';
    out += c;
  }
  return out + "\"";
}

// Slurm expands %A, %a, ... in --output: a % of the path itself is written %%.
std::string output_pattern_path(const std::string &path) {
  std::string out;
  for (char c : path) out += c == '%' ? std::string("%%") : std::string(1, c);
  return out;
}

bool option_name_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_'; }

// One --sbatch-arg as an #SBATCH line: --name, --name=VALUE, -X, -X VALUE or -XVALUE, the value quoted.
std::string sbatch_arg_line(const std::string &a) {
  auto refuse = [&] {
    throw ConfigError("--sbatch-arg " + visible(a) +
                      ": expected one sbatch option, --name, --name=VALUE, -X or -X VALUE, e.g. "
                      "--sbatch-arg=--account=abc");
  };
  (void)sbatch_quote("--sbatch-arg", a);  // its checks, on the whole option
  if (a.size() >= 3 && a.compare(0, 2, "--") == 0) {
    const size_t eq = a.find('=');
    const std::string name = a.substr(0, eq);
    if (!std::isalpha(static_cast<unsigned char>(name[2])) || !std::all_of(name.begin() + 2, name.end(), option_name_char))
      refuse();
    return "#SBATCH " + name + (eq == std::string::npos ? "" : "=" + sbatch_quote("--sbatch-arg", a.substr(eq + 1))) +
           "\n";
  }
  if (a.size() >= 2 && a[0] == '-' && std::isalpha(static_cast<unsigned char>(a[1]))) {
    if (a.size() == 2) return "#SBATCH " + a + "\n";
    const std::string value = a.substr(a[2] == ' ' ? 3 : 2);
    if (value.empty()) refuse();
    return "#SBATCH " + a.substr(0, 2) + " " + sbatch_quote("--sbatch-arg", value) + "\n";
  }
  refuse();
  return "";
}

void check_options(const SlurmOptions &s, const std::string &cwd) {
  if (s.cpus_per_run < 1) throw ConfigError("--cpus-per-run " + std::to_string(s.cpus_per_run) + ": expected at least 1");
  check_script_value("--partition", s.partition);
  check_script_value("--time", s.time);
  check_script_value("the working directory", cwd);
  if (has_space(s.partition)) throw ConfigError("--partition '" + s.partition + "': a partition name has no spaces");
  if (has_space(s.time)) throw ConfigError("--time '" + s.time + "': expected a Slurm time such as 2:00:00 or 1-12");
  for (const std::string &a : s.sbatch_args) sbatch_arg_line(a);
}

// The plan's names and paths that go into the script, each checked with the field it came from.
void check_plan(const SweepPlan &plan, const std::string &binary, const std::vector<size_t> &indices) {
  check_script_value("the sweep file", plan.file);
  check_script_value("the sweep's name", plan.name);
  check_script_value("out_dir", plan.out_dir);
  if (plan.out_dir.empty()) throw ConfigError("--slurm: out_dir is empty: the batch script's log folder is under it");
  check_script_value("the aacher binary", binary);
  for (size_t k : indices) {
    const SweepRun &r = plan.runs[k];
    check_script_value("base config", r.base);
    check_script_value("base name", r.base_stem);
    check_script_value("setting name", r.setting);
    for (const SweepOverride &o : r.overrides) {
      check_script_value("setting '" + r.setting + "': the key", o.key);
      check_script_value("setting '" + r.setting + "': the value of " + o.key, o.value);
    }
    check_script_value("the run folder", r.dir);
  }
}

}  // namespace

std::string batch_script(const SweepPlan &plan, const SlurmOptions &s, const std::string &binary,
                         const std::vector<size_t> &indices, const std::string &cwd) {
  check_options(s, cwd);
  check_plan(plan, binary, indices);
  int ranks = 1;
  for (size_t k : indices) ranks = std::max(ranks, plan.runs[k].ranks);
  std::string name = "aacher-" + plan.name;
  std::replace_if(name.begin(), name.end(), [](unsigned char c) { return std::isspace(c); }, '_');
  const std::string log_dir = (fs::absolute(plan.out_dir) / "slurm").lexically_normal().string();
  std::string t = "#!/bin/bash\n";
  t += "#SBATCH --job-name=" + sbatch_quote("the sweep's name", name) + "\n";
  t += "#SBATCH --array=" + array_ranges(indices) + (s.max_running > 0 ? "%" + std::to_string(s.max_running) : "") + "\n";
  t += "#SBATCH --ntasks=" + std::to_string(ranks) + "\n";
  t += "#SBATCH --cpus-per-task=" + std::to_string(s.cpus_per_run) + "\n";
  t += "#SBATCH --chdir=" + sbatch_quote("the working directory", cwd) + "\n";
  t += "#SBATCH --output=" + sbatch_quote("out_dir", output_pattern_path(log_dir) + "/%A_%a.out") + "\n";
  t += "#SBATCH --open-mode=append\n";
  t += std::string("#SBATCH ") + (s.requeue ? "--requeue" : "--no-requeue") + "\n";
  if (!s.partition.empty()) t += "#SBATCH --partition=" + sbatch_quote("--partition", s.partition) + "\n";
  if (!s.time.empty()) t += "#SBATCH --time=" + sbatch_quote("--time", s.time) + "\n";
  for (const std::string &a : s.sbatch_args) t += sbatch_arg_line(a);
  t += "# " + shell_line({"aacher", "sweep", plan.file, "--slurm"}) + ": one array task per run of the sweep, the\n"
       "# task id being the run's index. A task resumes its run when the run folder has a config.yaml (a requeued\n"
       "# or cancelled task, a re-submitted sweep; without a checkpoint it starts again at epoch 0), else starts it.\n"
       "# The run's output goes to its folder's stdout.log; this script's own to " + shell_line({log_dir}) + "/.\n";
  t += "set -eu\n";
  t += "aacher=" + shell_line({binary}) + "\n";
  t += "ranks=1\n";
  t += "case \"${SLURM_ARRAY_TASK_ID:?not a Slurm array task}\" in\n";
  for (size_t k : indices) {
    const SweepRun &r = plan.runs[k];
    t += "  " + std::to_string(k) + ") dir=" + shell_line({r.dir}) + (r.ranks > 1 ? " ranks=" + std::to_string(r.ranks) : "") +
         "\n     start=(" + shell_line(train_args(r, RunState::start)) + ") ;;\n";
  }
  t += "  *) echo \"aacher sweep: array task $SLURM_ARRAY_TASK_ID is not a run of this sweep\" >&2; exit 2 ;;\n";
  t += "esac\n";
  t += "if [ -f \"$dir/config.yaml\" ]; then cmd=(train --resume \"$dir\"); else cmd=(\"${start[@]}\"); fi\n";
  t += "mkdir -p \"$dir\"\n";
  t += "echo \"==== $(date '+%Y-%m-%d %H:%M:%S') aacher sweep: Slurm job ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} on "
       "$(hostname): $aacher ${cmd[*]}\" >> \"$dir/stdout.log\"\n";
  t += "if [ \"$ranks\" -gt 1 ]; then\n";
  t += "  # SLURM_MPI_TYPE names the PMI plugin (pmix unless set; pmi2 where the cluster has no PMIx).\n";
  t += "  exec srun --ntasks=\"$ranks\" --mpi=\"${SLURM_MPI_TYPE:-pmix}\" --kill-on-bad-exit=1 \"$aacher\" \"${cmd[@]}\" "
       ">> \"$dir/stdout.log\" 2>&1\n";
  t += "fi\n";
  t += "exec \"$aacher\" \"${cmd[@]}\" >> \"$dir/stdout.log\" 2>&1\n";
  return t;
}

namespace {

std::string working_directory() {
  std::error_code ec;
  const fs::path p = fs::current_path(ec);
  if (ec) throw std::runtime_error("cannot read the working directory: " + ec.message());
  return p.string();
}

}  // namespace

bool queued_tasks(std::map<std::string, SlurmTask> &out, std::string &why) {
  std::string text, err;
  const int rc = run_capture(
      {"squeue", "--noheader", "--array", "--user=" + std::to_string(::getuid()), "--format=%i|%T|%r"}, text, err);
  if (rc != 0) {
    why = failure("squeue", rc, err);
    return false;
  }
  for (const std::string &line : lines_of(text)) {
    const std::vector<std::string> f = fields_of(line);
    if (f.size() >= 3) out[f[0]] = {f[1], f[2]};
  }
  return true;
}

bool accounted_tasks(const std::set<std::string> &jobs, std::map<std::string, SlurmTask> &out, std::string &why) {
  std::string list;
  for (const std::string &j : jobs) list += (list.empty() ? "" : ",") + j;
  std::string text, err;
  const int rc = run_capture({"sacct", "--noheader", "--parsable2", "--allocations", "--jobs=" + list,
                              "--format=JobID,State,ExitCode"},
                             text, err);
  if (rc != 0) {
    why = failure("sacct", rc, err);
    return false;
  }
  for (const std::string &line : lines_of(text)) {
    const std::vector<std::string> f = fields_of(line);
    if (f.size() >= 3 && f[0].find('[') == std::string::npos) out[f[0]] = {f[1], f[2]};  // 12_[3-5]: not started
  }
  return true;
}

namespace {

// sweep.json after job `job` was submitted for the runs `indices`: its job added to the earlier ones, each run's
// state, the array task of each submitted run, and "queued" for runs an earlier task still holds.
void record_submission(const SweepPlan &plan, const nlohmann::json &earlier,
                       const std::map<std::string, nlohmann::json> &records, const std::vector<RunState> &states,
                       const std::vector<size_t> &indices, const std::vector<std::string> &active,
                       const std::string &job, const std::string &script_path) {
  nlohmann::json j = sweep_record(plan);
  nlohmann::json jobs = earlier.is_object() ? earlier.value("slurm_jobs", nlohmann::json::array()) : nlohmann::json::array();
  jobs.push_back(job);
  j["slurm_jobs"] = jobs;
  j["slurm_script"] = script_path;
  j["runs"] = nlohmann::json::array();
  for (size_t k = 0; k < plan.runs.size(); ++k) {
    nlohmann::json r = run_record(plan, plan.runs[k], states[k]);
    const auto rec = records.find(relative_dir(plan, plan.runs[k]));
    if (rec != records.end() && rec->second.contains("slurm_job")) r["slurm_job"] = rec->second["slurm_job"];
    if (std::find(indices.begin(), indices.end(), k) != indices.end()) {
      r["slurm_job"] = job + "_" + std::to_string(k);
      r["status"] = "submitted";
    } else {
      r["status"] = active[k].empty() ? "done" : "queued";
    }
    j["runs"].push_back(r);
  }
  for (const nlohmann::json &r : records_left_out(plan, records)) j["runs"].push_back(r);
  write_file_atomic(sweep_json_path(plan), j.dump(2) + "\n");
}

}  // namespace

int submit_slurm(const SweepOptions &o) {
  const std::string cwd = working_directory();
  check_options(o.slurm, cwd);  // before the sweep file is read: bad options are said first
  const SweepPlan plan = load_sweep(o);
  const std::string binary = aacher_executable(o.aacher_binary);
  std::vector<size_t> every(plan.runs.size());
  for (size_t k = 0; k < every.size(); ++k) every[k] = k;
  check_plan(plan, binary, every);  // before anything is said or written
  // A local sweep on the folder would start the runs this submits; the lock is held until sbatch has them.
  std::optional<FolderLock> lock;
  if (!o.dry_run) lock.emplace(plan.out_dir);
  nlohmann::json earlier;
  std::map<std::string, nlohmann::json> records = read_run_records(plan, &earlier);

  // The tasks of earlier submissions still in the queue keep their runs: submitting those again would run them
  // twice into one folder.
  std::map<std::string, SlurmTask> queue;
  bool submitted_before = false;
  for (const auto &[dir, r] : records) submitted_before = submitted_before || r.contains("slurm_job");
  if (std::string why; submitted_before && !queued_tasks(queue, why)) {
    if (!o.dry_run) throw std::runtime_error("cannot tell which runs of the earlier submission are still queued: " + why);
    std::fprintf(stderr, "aacher sweep: warning: %s; the dry run assumes none is still queued\n", why.c_str());
  }
  std::vector<size_t> indices;
  std::vector<RunState> states(plan.runs.size());
  std::vector<std::string> active(plan.runs.size());  // the earlier task that still holds the run
  size_t n[3] = {0, 0, 0}, still = 0;
  for (size_t k = 0; k < plan.runs.size(); ++k) {
    states[k] = run_state(plan.runs[k].dir);
    const auto rec = records.find(relative_dir(plan, plan.runs[k]));
    if (states[k] != RunState::done && rec != records.end() && rec->second.contains("slurm_job") &&
        queue.count(rec->second["slurm_job"].get<std::string>())) {
      active[k] = rec->second["slurm_job"].get<std::string>();
      ++still;
      continue;
    }
    ++n[int(states[k])];
    if (states[k] != RunState::done) indices.push_back(k);
  }
  const std::string intro = plan.name + ": " + count_text(plan.runs.size(), "run") + " (" + std::to_string(n[2]) +
                            " already done, " + std::to_string(still) + " still queued or running, " +
                            std::to_string(n[1]) + " to resume, " + std::to_string(n[0]) + " to start), into " +
                            plan.out_dir;
  std::fprintf(stderr, "aacher sweep: %s\n", intro.c_str());
  if (indices.empty()) {
    std::fprintf(stderr, "aacher sweep: nothing to submit\n");
    return 0;
  }
  const std::string script = batch_script(plan, o.slurm, binary, indices, cwd);
  if (o.dry_run) {
    std::fputs(script.c_str(), stdout);
    return 0;
  }

  const fs::path slurm_dir = fs::path(plan.out_dir) / "slurm";
  std::error_code ec;
  fs::create_directories(slurm_dir, ec);
  if (ec) throw std::runtime_error("cannot create '" + slurm_dir.string() + "': " + ec.message());
  const std::string script_path = (slurm_dir / "sweep.sbatch").string();
  write_file_atomic(script_path, script);
  std::string out, err;
  const int rc = run_capture({"sbatch", "--parsable", script_path}, out, err);
  const std::string job = first_line(out).substr(0, first_line(out).find(';'));  // "12" or "12;cluster"
  if (rc != 0 || job.empty() || !std::all_of(job.begin(), job.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const std::string why = rc == 0 ? "sbatch printed no job id: '" + first_line(out) + "'" : failure("sbatch", rc, err);
    std::fprintf(stderr, "aacher sweep: %s\n", why.c_str());
    return 1;
  }

  record_submission(plan, earlier, records, states, indices, active, job, script_path);
  std::string status = shell_line({"aacher", "sweep", o.file}) + (o.seeds > 0 ? " --seeds " + std::to_string(o.seeds) : "") +
                       (o.out_dir.empty() ? "" : " --out " + shell_line({o.out_dir})) + " --status";
  std::fprintf(stderr,
               "aacher sweep: submitted Slurm job %s: array tasks %s, one per run (each run's output in its "
               "stdout.log)\naacher sweep: each run's state: %s\n",
               job.c_str(), array_ranges(indices).c_str(), status.c_str());
  return 0;
}

}  // namespace aacher::host
