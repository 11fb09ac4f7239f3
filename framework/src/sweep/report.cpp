// `aacher report`: collect the runs, aggregate them, write summary.csv and summary.md, then the plots.
#include "sweep/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <utility>

#include "aacher/file_io.hpp"
#include "common/config_error.hpp"
#include "common/text.hpp"
#include "sweep/report_data.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

std::string csv_field(const std::string &s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// summary.csv: every group, every epoch: env, setting, epoch, runs, then mean/min/max/stderr of each metric.
void write_summary_csv(const Table &t, const std::string &out_dir) {
  std::string text = "env,setting,epoch,runs";
  for (const Metric &m : kMetrics)
    for (const char *s : {"mean", "min", "max", "stderr"}) text += std::string(",") + m.column + "/" + s;
  text += "\n";
  for (const std::string &env : t.envs)
    for (const std::string &setting : t.settings) {
      const auto g = t.groups.find({env, setting});
      if (g == t.groups.end()) continue;
      for (const auto &[e, st] : g->second.epochs) {
        text += csv_field(env) + "," + csv_field(setting) + "," + std::to_string(e) + "," +
                std::to_string(g->second.runs_at.at(e));
        for (const Stats &s : st)
          for (double v : {s.mean, s.min, s.max, s.stderr_}) {
            text += ',';  // (not "," + string: GCC 12 warns falsely with -Wrestrict)
            text += format_value(v);
          }
        text += "\n";
      }
    }
  write_file_atomic((fs::path(out_dir) / "summary.csv").string(), text);
}

// The epoch each cell of summary.md shows: --epoch, else the last epoch every seed of the cell reached; and the
// one most cells show (the others are marked @E).
struct CellEpochs {
  std::map<GroupKey, long long> at;
  long long main = -1;
  bool mixed = false;
};

CellEpochs cell_epochs(const Table &t, long long epoch) {
  CellEpochs c;
  std::map<long long, size_t> votes;
  for (const auto &[key, g] : t.groups) {
    const long long e = epoch >= 0 ? epoch : g.last_common;
    c.at[key] = e;
    ++votes[e];
  }
  c.main = std::max_element(votes.begin(), votes.end(), [](const auto &a, const auto &b) {
             return a.second < b.second;
           })->first;
  c.mixed = votes.size() > 1;
  return c;
}

std::string md_intro(const Table &t, const ReportOptions &o, const CellEpochs &at) {
  std::string md = "# Results: " + o.dir + "\n\n";
  md += count_text(t.runs.size(), "run") + ". Each cell: our mean over seeds \u00b1 standard error at epoch " +
        std::to_string(at.main) + (o.epoch >= 0 ? "" : " (the last epoch every seed of the cell reached)") +
        (at.mixed ? ", cells marked @E at epoch E instead" : "");
  if (!t.reference) return md + ".\n";
  const Reference &r = *t.reference;
  return md + "; in parentheses " + r.title + " where the setting and env match, in the cells at epoch " +
         std::to_string(r.epoch) + (r.budget.empty() ? "" : " whose runs have " + r.budget_text()) + ".\n";
}

std::string md_header(const Table &t) {
  std::string h = "\n| Setting |", rule = "|---|";
  for (const std::string &e : t.envs) {
    h += " " + e + " |";
    rule += "---|";
  }
  return h + "\n" + rule + "\n";
}

// The rows of a table (settings x envs): each cell `cell(key, group)` where the cell has runs, else "\u2013".
template <class Cell>
std::string md_rows(const Table &t, const Cell &cell) {
  std::string md;
  for (const std::string &setting : t.settings) {
    md += "| " + setting + " |";
    for (const std::string &env : t.envs) {
      const auto g = t.groups.find({env, setting});
      md += ' ';  // (appended piecewise: GCC 12 warns falsely with -Wrestrict on " " + string)
      md += g == t.groups.end() ? std::string("\u2013") : cell(g->first, g->second);
      md += " |";
    }
    md += "\n";
  }
  return md;
}

// The reference's number for a cell, when the cell is at its epoch and every run of it has its budget.
const std::string *reference_value(const Table &t, const Group *g, long long epoch, const std::string &setting,
                                   int metric, const std::string &env) {
  if (!t.reference || !g || epoch != t.reference->epoch) return nullptr;
  for (const Run *r : g->runs)
    if (!t.reference->budget_matches(r->config)) return nullptr;
  return t.reference->value(setting, kMetrics[metric].column, env);
}

std::string md_metric_table(const Table &t, const CellEpochs &at, int m) {
  return "\n## " + std::string(kMetrics[m].title) + " (" + kMetrics[m].column + ")\n" + md_header(t) +
         md_rows(t, [&](const GroupKey &key, const Group &group) {
           const long long e = at.at.at(key);
           std::string cell = "\u2013";
           const auto st = group.epochs.find(e);
           if (st != group.epochs.end() && st->second[size_t(m)].n > 0) {
             const Stats &s = st->second[size_t(m)];
             cell = fixed(s.mean, kMetrics[m].decimals);
             if (s.n >= 2) cell += " \u00b1 " + fixed(s.stderr_, kMetrics[m].decimals);
             if (e != at.main) cell += " @" + std::to_string(e);
           }
           if (const std::string *p = reference_value(t, &group, e, key.second, m, key.first)) cell += " (" + *p + ")";
           return cell;
         });
}

// The machines a cell's runs ran on (their machine.txt), each once.
std::vector<std::string> machines_of(const Group &group) {
  std::vector<std::string> all;
  for (const Run *r : group.runs)
    for (const std::string &m : r->machines)
      if (std::find(all.begin(), all.end(), m) == all.end()) all.push_back(m);
  return all;
}

// Appended to a wall time whose runs ran on more than one machine, whose times do not compare.
std::string mixed_note(const Group &group) { return machines_of(group).size() > 1 ? " (mixed machines)" : ""; }

// Per cell, how many runs ran on each machine (a resumed run may count under several), and how many have no
// machine.txt; nothing when no run has one.
std::string md_machine_table(const Table &t) {
  if (std::all_of(t.runs.begin(), t.runs.end(), [](const Run &r) { return r.machines.empty(); })) return "";
  return "\n## Machines (runs per machine, from each run's machine.txt; wall times compare only on one machine)\n" +
         md_header(t) + md_rows(t, [&](const GroupKey &, const Group &group) {
           std::string cell;
           for (const std::string &m : machines_of(group)) {
             const auto on = std::count_if(group.runs.begin(), group.runs.end(), [&](const Run *r) {
               return std::find(r->machines.begin(), r->machines.end(), m) != r->machines.end();
             });
             cell += (cell.empty() ? "" : "; ") + std::to_string(on) + " on " + m;
           }
           const auto none =
               std::count_if(group.runs.begin(), group.runs.end(), [](const Run *r) { return r->machines.empty(); });
           if (none > 0) cell += (cell.empty() ? "" : "; ") + std::to_string(none) + " not recorded";
           return cell;
         });
}

std::string md_seed_table(const Table &t, const CellEpochs &at) {
  return "\n## Seeds and mean wall time per run (to the cell's epoch)\n" + md_header(t) +
         md_rows(t, [&](const GroupKey &key, const Group &group) {
           const long long e = at.at.at(key);
           const auto n = group.runs_at.find(e);
           // The seeds' time to the cell's epoch, so a run still going does not pull the mean down.
           std::vector<double> walls;
           for (const Run *r : group.runs)
             if (const auto w = r->wall_s.find(e); w != r->wall_s.end()) walls.push_back(w->second);
           const size_t seeds = n == group.runs_at.end() ? 0 : n->second;
           if (seeds == 0)  // no seed got this far: say how far they got instead of a wall time of none
             return "0 of " + std::to_string(group.runs.size()) + " seeds" +
                    (group.runs_at.empty() ? std::string()
                                           : " (the furthest at epoch " + std::to_string(group.runs_at.rbegin()->first) + ")");
           return std::to_string(seeds) + (seeds == 1 ? " seed, " : " seeds, ") + duration_text(stats(walls).mean) +
                  mixed_note(group);
         });
}

// 3200 -> "3,200".
std::string thousands(double v) {
  std::string digits = std::to_string(std::llround(v)), out;
  for (size_t k = 0; k < digits.size(); ++k) {
    if (k > 0 && (digits.size() - k) % 3 == 0 && digits[k - 1] != '-') out += ',';
    out += digits[k];
  }
  return out;
}

// When each seed of a cell first had a test success of `rate` or more: "k/n: mean (min-max) episodes, mean wall
// time" over the k seeds that got there (training episodes from train/episode; epochs, counted from 1, where a
// run has no such column), or "0/n in N episodes" with N the fewest any seed ran.
std::string md_reach_table(const Table &t, double rate) {
  return "\n## First test success of " + fixed(rate, 2) +
         " or more (seeds that got there: training episodes, mean over them (min-max), wall time)\n" + md_header(t) +
         md_rows(t, [&](const GroupKey &, const Group &group) {
           bool episodes = true;
           for (const Run *r : group.runs)
             for (const auto &[e, n] : r->episodes) episodes = episodes && std::isfinite(n);
           const auto count = [&](const Run &r, long long e) { return episodes ? r.episodes.at(e) : double(e + 1); };
           std::vector<double> at, walls;
           double ran = INFINITY;
           for (const Run *r : group.runs) {
             if (r->epochs.empty()) continue;
             ran = std::min(ran, count(*r, r->epochs.rbegin()->first));
             for (const auto &[e, v] : r->epochs)
               if (v[0] >= rate) {  // v[0]: test/success_rate
                 at.push_back(count(*r, e));
                 walls.push_back(r->wall_s.at(e));
                 break;
               }
           }
           const std::string unit = episodes ? " episodes" : " epochs";
           const std::string of = std::to_string(at.size()) + "/" + std::to_string(group.runs.size());
           if (at.empty()) return std::isfinite(ran) ? of + " in " + thousands(ran) + unit : std::string("\u2013");
           const Stats st = stats(at), wall = stats(walls);
           return of + ": " + thousands(st.mean) +
                  (at.size() > 1 ? " (" + thousands(st.min) + "\u2013" + thousands(st.max) + ")" : "") + unit +
                  (wall.n > 0 ? ", " + duration_text(wall.mean) + mixed_note(group) : "");
         });
}

// One value per seed, over `runs` seeds: "mean \u00b1 standard error (min-max)", ", k/n seeds" where fewer seeds
// have a value, "\u2013" where none has.
std::string seeds_cell(const std::vector<double> &values, size_t runs) {
  const Stats st = stats(values);
  if (st.n == 0) return "\u2013";
  std::string cell = fixed(st.mean, 3);
  if (st.n >= 2) cell += " \u00b1 " + fixed(st.stderr_, 3) + " (" + fixed(st.min, 2) + "\u2013" + fixed(st.max, 2) + ")";
  if (st.n < runs) cell += ", " + std::to_string(st.n) + "/" + std::to_string(runs) + " seeds";
  return cell;
}

// Test success averaged over the epochs first..last of each seed that has them all, then over those seeds:
// "mean ± standard error (min-max of the seeds' means)", and "k/n seeds" where some seed lacks an epoch.
std::string md_window_table(const Table &t, long long first, long long last) {
  return "\n## Test success averaged over epochs " + std::to_string(first) + "-" + std::to_string(last) +
         " (per seed, then over seeds: mean \u00b1 standard error (the seeds' min-max))\n" + md_header(t) +
         md_rows(t, [&](const GroupKey &, const Group &group) {
           std::vector<double> means;
           for (const Run *r : group.runs) {
             double sum = 0;
             bool all = true;
             for (long long e = first; e <= last && all; ++e) {
               const auto row = r->epochs.find(e);
               all = row != r->epochs.end() && std::isfinite(row->second[0]);  // [0]: test/success_rate
               if (all) sum += row->second[0];
             }
             if (all) means.push_back(sum / double(last - first + 1));
           }
           return seeds_cell(means, group.runs.size());
         });
}

// Test success after `budget` training episodes: each seed at its first epoch with that many or more (from
// train/episode), then over seeds as in the --window table; a seed that has not got that far is left out, and said.
std::string md_budget_table(const Table &t, long long budget) {
  return "\n## Test success after " + thousands(double(budget)) +
         " training episodes (each seed at its first epoch with as many or more, then over seeds: mean \u00b1 "
         "standard error (the seeds' min-max))\n" + md_header(t) +
         md_rows(t, [&](const GroupKey &, const Group &group) {
           std::vector<double> at;
           for (const Run *r : group.runs)
             for (const auto &[e, n] : r->episodes)
               if (std::isfinite(n) && n >= double(budget)) {
                 if (const auto row = r->epochs.find(e); row != r->epochs.end() && std::isfinite(row->second[0]))
                   at.push_back(row->second[0]);  // [0]: test/success_rate
                 break;
               }
           return seeds_cell(at, group.runs.size());
         });
}

// "15-24" -> {15, 24}.
std::pair<long long, long long> parse_window(const std::string &text) {
  const size_t dash = text.find('-');
  long long first = -1, last = -1;
  try {
    size_t used = 0;
    if (dash != std::string::npos && dash > 0) {
      first = std::stoll(text.substr(0, dash), &used);
      if (used != dash) first = -1;
      last = std::stoll(text.substr(dash + 1), &used);
      if (used != text.size() - dash - 1) last = -1;
    }
  } catch (const std::exception &) {
    first = -1;
  }
  if (first < 0 || last < first)
    throw ConfigError("--window '" + text + "': expected FIRST-LAST, two epochs counted from 0 with FIRST <= LAST, "
                      "e.g. 15-24");
  return {first, last};
}

// summary.md: a table per metric at one epoch (rows: settings, columns: envs), the reference's numbers in
// parentheses where they belong, then the seeds and wall time per cell, test success over the --window epochs and
// after each --budgets number of episodes, and when each cell first reached each of the --reach success rates.
void write_summary_md(const Table &t, const ReportOptions &o, const std::optional<std::pair<long long, long long>> &window,
                      const std::string &out_dir) {
  const CellEpochs at = cell_epochs(t, o.epoch);
  std::string md = md_intro(t, o, at);
  for (int m = 0; m < kMetricCount; ++m) md += md_metric_table(t, at, m);
  md += md_seed_table(t, at);
  md += md_machine_table(t);
  if (window) md += md_window_table(t, window->first, window->second);
  for (long long budget : o.budgets) md += md_budget_table(t, budget);
  for (double rate : o.reach) md += md_reach_table(t, rate);
  write_file_atomic((fs::path(out_dir) / "summary.md").string(), md);
}

}  // namespace

int run_report(const ReportOptions &o) {
  if (o.dir.empty()) throw ConfigError("report: give a run or sweep folder");
  if (!fs::is_directory(o.dir)) throw ConfigError("report: '" + o.dir + "' is not a folder");
  if (o.epoch < -1) throw ConfigError("--epoch " + std::to_string(o.epoch) + ": expected an epoch >= 0");
  for (double rate : o.reach)
    if (!(rate > 0 && rate <= 1)) throw ConfigError("--reach " + format_value(rate) + ": expected a success rate in (0, 1]");
  for (long long budget : o.budgets)
    if (budget <= 0) throw ConfigError("--budgets " + std::to_string(budget) + ": expected a number of training episodes > 0");
  std::optional<std::pair<long long, long long>> window;  // a bad one fails before anything is written
  if (!o.window.empty()) window = parse_window(o.window);
  const std::string out_dir = o.out_dir.empty() ? o.dir : o.out_dir;
  Table table = collect(o.dir, o.reference);
  aggregate(table);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create '" + out_dir + "': " + ec.message());
  write_summary_csv(table, out_dir);
  write_summary_md(table, o, window, out_dir);
  std::printf("report: %s in %s -> %s, %s\n", count_text(table.runs.size(), "run").c_str(),
              count_text(table.groups.size(), "group").c_str(), (fs::path(out_dir) / "summary.csv").c_str(),
              (fs::path(out_dir) / "summary.md").c_str());
  if (o.plots) write_plots(table, out_dir);
  return 0;
}

}  // namespace aacher::host
