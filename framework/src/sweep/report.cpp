// `aacher report`: collect the runs, aggregate them, write summary.csv and summary.md, then the plots.
#include "sweep/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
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

// Appends " text |" to a table row (piecewise: GCC 12 warns falsely with -Wrestrict on " " + string).
void append_cell(std::string &md, const std::string &text) {
  md += ' ';
  md += text;
  md += " |";
}

// A table's header: `first` (what its cells measure, so no two tables of summary.md have the same header), then
// the envs.
std::string md_header(const Table &t, const std::string &first) {
  std::string h = "\n| " + first + " |", rule = "|---|";
  for (const std::string &e : t.envs) {
    append_cell(h, e);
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
      append_cell(md, g == t.groups.end() ? std::string("\u2013") : cell(g->first, g->second));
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

// One measure of a cell (an env and a setting): a table of its own (rows: settings, columns: envs) and, when
// `per_env`, a row of each env's --per-env table.
struct Measure {
  std::string heading;  // its table's title
  std::string column;   // what its cells measure: the first cell of its table's header and of its --per-env row
  bool per_env;
  std::function<std::string(const GroupKey &, const Group &)> cell;
  bool own_table = true;  // false: only a --per-env column
};

Measure metric_measure(const Table &t, const CellEpochs &at, int m) {
  return {std::string(kMetrics[m].title) + " (" + kMetrics[m].column + ")",
          std::string(kMetrics[m].name) + " at epoch " + std::to_string(at.main), m == 0,
          [&t, &at, m](const GroupKey &key, const Group &group) {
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
          }};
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
// machine.txt.
Measure machine_measure() {
  return {"Machines (runs per machine, from each run's machine.txt; wall times compare only on one machine)", "machines",
          true, [](const GroupKey &, const Group &group) {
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
          }};
}

Measure seed_measure(const CellEpochs &at) {
  return {"Seeds and mean wall time per run (to the cell's epoch)", "seeds, wall time per run", true,
          [&at](const GroupKey &key, const Group &group) {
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
          }};
}

// A run's time/agent_update_s summed over its epochs up to `epoch`; nan when it lacks one of them.
double update_seconds(const Run &r, long long epoch) {
  double sum = 0;
  long long n = 0;
  for (const auto &[e, s] : r.update_s)
    if (e <= epoch) sum += s, ++n;
  return n == epoch + 1 ? sum : NAN;
}

// The mean over a cell's runs of their update time to the cell's epoch, and how many runs have it.
Stats update_stats(const Group &group, long long epoch) {
  std::vector<double> seconds;
  for (const Run *r : group.runs) seconds.push_back(update_seconds(*r, epoch));
  return stats(seconds);
}

// The update time per run and, with --baseline, its ratio to that setting's in the same env: what a setting's
// updates cost.
Measure update_measure(const Table &t, const ReportOptions &o, const CellEpochs &at) {
  return {"Update time per run (time/agent_update_s summed to the cell's epoch, mean over seeds" +
              (o.baseline.empty() ? std::string(")") : "; in parentheses its ratio to " + o.baseline + "'s)"),
          "update time per run", true, [&t, &o, &at](const GroupKey &key, const Group &group) {
            const Stats st = update_stats(group, at.at.at(key));
            if (st.n == 0) return std::string("\u2013");
            std::string cell = duration_text(st.mean);
            const auto base = t.groups.find({key.first, o.baseline});
            if (key.second != o.baseline && base != t.groups.end()) {
              const Stats b = update_stats(base->second, at.at.at(base->first));
              if (b.n > 0 && b.mean > 0) cell += " (" + fixed(st.mean / b.mean, 1) + "x)";
            }
            if (st.n < group.runs.size())
              cell += ", " + std::to_string(st.n) + "/" + std::to_string(group.runs.size()) + " seeds";
            return cell + mixed_note(group);
          }};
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

// Whether every epoch of the runs has a train/episode count (else they are counted in epochs).
bool counts_episodes(const std::vector<const Run *> &runs) {
  for (const Run *r : runs)
    for (const auto &[e, n] : r->episodes)
      if (!std::isfinite(n)) return false;
  return true;
}

// When each seed of a cell first had a test success of `rate` or more: "k/n: mean (min-max) episodes, mean wall
// time" over the k seeds that got there (training episodes from train/episode; epochs, counted from 1, where a
// run has no such column), or "0/n in N episodes" with N the fewest any seed ran.
Measure reach_measure(double rate) {
  return {"First test success of " + fixed(rate, 2) +
              " or more (seeds that got there: training episodes, mean over them (min-max), wall time)",
          "first at " + fixed(rate, 2), true, [rate](const GroupKey &, const Group &group) {
            const bool episodes = counts_episodes(group.runs);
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
          }};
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

using Window = std::pair<long long, long long>;

std::string window_text(const Window &w) { return std::to_string(w.first) + "-" + std::to_string(w.second); }

// Test success averaged over the epochs first..last of each seed that has them all, then over those seeds:
// "mean ± standard error (min-max of the seeds' means)", and "k/n seeds" where some seed lacks an epoch.
Measure window_measure(const Window &w) {
  return {"Test success averaged over epochs " + window_text(w) +
              " (per seed, then over seeds: mean \u00b1 standard error (the seeds' min-max))",
          "test success, epochs " + window_text(w), true, [w](const GroupKey &, const Group &group) {
            std::vector<double> means;
            for (const Run *r : group.runs) {
              double sum = 0;
              bool all = true;
              for (long long e = w.first; e <= w.second && all; ++e) {
                const auto row = r->epochs.find(e);
                all = row != r->epochs.end() && std::isfinite(row->second[0]);  // [0]: test/success_rate
                if (all) sum += row->second[0];
              }
              if (all) means.push_back(sum / double(w.second - w.first + 1));
            }
            return seeds_cell(means, group.runs.size());
          }};
}

// Test success after `budget` training episodes: each seed at its first epoch with that many or more (from
// train/episode), then over seeds as in the --window table; a seed that has not got that far is left out, and said.
Measure budget_measure(long long budget) {
  return {"Test success after " + thousands(double(budget)) +
              " training episodes (each seed at its first epoch with as many or more, then over seeds: mean \u00b1 "
              "standard error (the seeds' min-max))",
          "test success after " + thousands(double(budget)) + " episodes", true,
          [budget](const GroupKey &, const Group &group) {
            std::vector<double> at;
            for (const Run *r : group.runs)
              for (const auto &[e, n] : r->episodes)
                if (std::isfinite(n) && n >= double(budget)) {
                  if (const auto row = r->epochs.find(e); row != r->epochs.end() && std::isfinite(row->second[0]))
                    at.push_back(row->second[0]);  // [0]: test/success_rate
                  break;
                }
            return seeds_cell(at, group.runs.size());
          }};
}

// Every measure, in the order summary.md shows their tables.
std::vector<Measure> measures(const Table &t, const ReportOptions &o, const std::vector<Window> &windows,
                              const CellEpochs &at) {
  std::vector<Measure> ms;
  for (int m = 0; m < kMetricCount; ++m) ms.push_back(metric_measure(t, at, m));
  ms.push_back(seed_measure(at));
  ms.push_back(machine_measure());
  ms.back().own_table = std::any_of(t.runs.begin(), t.runs.end(), [](const Run &r) { return !r.machines.empty(); });
  if (std::any_of(t.runs.begin(), t.runs.end(), [](const Run &r) {
        return std::any_of(r.update_s.begin(), r.update_s.end(), [](const auto &e) { return std::isfinite(e.second); });
      }))
    ms.push_back(update_measure(t, o, at));
  for (const Window &w : windows) ms.push_back(window_measure(w));
  for (long long budget : o.budgets) ms.push_back(budget_measure(budget));
  for (double rate : o.reach) ms.push_back(reach_measure(rate));
  return ms;
}

// --per-env: per env, a column per setting and a row per measure (all but the reward and mean Q tables'); the
// env's name heads the first column, so each env's table has a header of its own.
std::string md_per_env_tables(const Table &t, const std::vector<Measure> &ms) {
  std::string md;
  for (const std::string &env : t.envs) {
    std::vector<const std::pair<const GroupKey, Group> *> cells;
    for (const std::string &setting : t.settings)
      if (const auto g = t.groups.find({env, setting}); g != t.groups.end()) cells.push_back(&*g);
    md += "\n## " + env + ": each setting's measures (their tables above)\n\n| " + env + " |";
    std::string rule = "|---|";
    for (const auto *cell : cells) append_cell(md, cell->first.second), rule += "---|";
    md += "\n" + rule + "\n";
    for (const Measure &m : ms) {
      if (!m.per_env) continue;
      md += "| " + m.column + " |";
      for (const auto *cell : cells) append_cell(md, m.cell(cell->first, cell->second));
      md += "\n";
    }
  }
  return md;
}

// The runs in the tables' order: by env, then setting, then folder.
std::vector<const Run *> runs_in_order(const Table &t) {
  std::vector<const Run *> runs;
  for (const std::string &env : t.envs)
    for (const std::string &setting : t.settings)
      if (const auto g = t.groups.find({env, setting}); g != t.groups.end())
        runs.insert(runs.end(), g->second.runs.begin(), g->second.runs.end());
  return runs;
}

// A run's test success averaged over the epochs of `w` it has, marked with the epochs it had where not all.
std::string run_window_cell(const Run &r, const Window &w) {
  double sum = 0;
  long long n = 0, first = -1, last = -1;
  for (const auto &[e, v] : r.epochs)
    if (e >= w.first && e <= w.second && std::isfinite(v[0])) {  // [0]: test/success_rate
      sum += v[0], ++n, last = e;
      if (first < 0) first = e;
    }
  if (n == 0) return "\u2013";
  std::string cell = fixed(sum / double(n), 3);
  if (n < w.second - w.first + 1) cell += " (" + window_text({first, last}) + ")";
  return cell;
}

// The epoch at which a run first had a test success of `rate` or more, with its training episodes: "epoch 20,
// 39,900 episodes"; else how far it ran: "not in 95,000 episodes" (epochs where it has no train/episode).
std::string run_reach_cell(const Run &r, double rate) {
  const bool episodes = counts_episodes({&r});
  for (const auto &[e, v] : r.epochs)
    if (v[0] >= rate)
      return "epoch " + std::to_string(e) + (episodes ? ", " + thousands(r.episodes.at(e)) + " episodes" : "");
  return "not in " + (episodes ? thousands(r.episodes.rbegin()->second) + " episodes"
                               : std::to_string(r.epochs.size()) + " epochs");
}

// time/epoch_s of a run: "median (min-max)" in seconds, "\u2013" where it has none.
std::string epoch_time_cell(const Run &r) {
  std::vector<double> s;
  for (const auto &[e, v] : r.epoch_s)
    if (std::isfinite(v)) s.push_back(v);
  if (s.empty()) return "\u2013";
  std::sort(s.begin(), s.end());
  const size_t k = s.size() / 2;
  const double median = s.size() % 2 ? s[k] : (s[k - 1] + s[k]) / 2;
  return fixed(median, 0) + " (" + fixed(s.front(), 0) + "\u2013" + fixed(s.back(), 0) + ")";
}

// --per-run: a row per run (its folder under DIR): how many epochs it has, its test success over each --window
// (over the epochs it has of it, marked where not all) and at its best epoch, its first epoch at each --reach
// rate, its wall time, its seconds per epoch and its machines.
std::string md_per_run_table(const Table &t, const ReportOptions &o, const std::vector<Window> &windows) {
  std::string md = "\n## Each run: test success over each window (over the epochs it has of it, marked where not "
                   "all) and at its best epoch, its first epoch at each rate, its wall time, seconds per epoch and "
                   "machine\n\n| run | epochs |";
  std::string rule = "|---|---|";
  const auto column = [&](const std::string &name) { append_cell(md, name), rule += "---|"; };
  for (const Window &w : windows) column("epochs " + window_text(w));
  column("best");
  for (double rate : o.reach) column("first at " + fixed(rate, 2));
  column("wall time");
  column("s per epoch: median (min\u2013max)");
  column("machine");
  md += "\n" + rule + "\n";
  for (const Run *r : runs_in_order(t)) {
    md += "| " + r->label + " |";
    append_cell(md, std::to_string(r->epochs.size()));
    for (const Window &w : windows) append_cell(md, run_window_cell(*r, w));
    double best = NAN;
    for (const auto &[e, v] : r->epochs)
      if (std::isfinite(v[0]) && !(v[0] <= best)) best = v[0];
    append_cell(md, std::isfinite(best) ? fixed(best, 3) : std::string("\u2013"));
    for (double rate : o.reach) append_cell(md, run_reach_cell(*r, rate));
    append_cell(md, duration_text(r->wall_s.rbegin()->second));
    append_cell(md, epoch_time_cell(*r));
    append_cell(md, r->machines.empty() ? std::string("not recorded") : join(r->machines, "; "));
    md += "\n";
  }
  return md;
}

// --per-epoch: per metric, a row per run and a column per epoch; the metric heads the first column.
std::string md_per_epoch_tables(const Table &t) {
  const std::vector<const Run *> runs = runs_in_order(t);
  long long last = 0;
  for (const Run *r : runs) last = std::max(last, r->epochs.rbegin()->first);
  std::string md;
  for (const Metric &m : kMetrics) {
    md += "\n## " + std::string(m.title) + " (" + m.column + ") of each run, by epoch\n\n| " + m.column + " |";
    std::string rule = "|---|";
    for (long long e = 0; e <= last; ++e) append_cell(md, std::to_string(e)), rule += "---|";
    md += "\n" + rule + "\n";
    const size_t k = size_t(&m - kMetrics);
    for (const Run *r : runs) {
      md += "| " + r->label + " |";
      for (long long e = 0; e <= last; ++e) {
        const auto row = r->epochs.find(e);
        append_cell(md, row == r->epochs.end() ? std::string("\u2013") : fixed(row->second[k], m.decimals));
      }
      md += "\n";
    }
  }
  return md;
}

// "15-24" -> {15, 24}.
Window parse_window(const std::string &text) {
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

// summary.md: a table per measure (rows: settings, columns: envs): each metric at one epoch with the reference's
// numbers in parentheses where they belong, the seeds and wall time, the machines, the update time, test success
// over each --window and after each --budgets number of episodes, and when each cell first reached each --reach
// rate; then the --per-env, --per-run and --per-epoch tables.
void write_summary_md(const Table &t, const ReportOptions &o, const std::vector<Window> &windows,
                      const std::string &out_dir) {
  const CellEpochs at = cell_epochs(t, o.epoch);
  const std::vector<Measure> ms = measures(t, o, windows, at);
  std::string md = md_intro(t, o, at);
  for (const Measure &m : ms)
    if (m.own_table) md += "\n## " + m.heading + "\n" + md_header(t, m.column) + md_rows(t, m.cell);
  if (o.per_env) md += md_per_env_tables(t, ms);
  if (o.per_run) md += md_per_run_table(t, o, windows);
  if (o.per_epoch) md += md_per_epoch_tables(t);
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
  std::vector<Window> windows;  // a bad one fails before anything is written
  for (const std::string &w : o.windows) windows.push_back(parse_window(w));
  const std::string out_dir = o.out_dir.empty() ? o.dir : o.out_dir;
  Table table = collect(o.dir, o.reference);
  aggregate(table);
  if (!o.baseline.empty() && std::find(table.settings.begin(), table.settings.end(), o.baseline) == table.settings.end())
    throw ConfigError("--baseline '" + o.baseline + "': no run under '" + o.dir + "' has that setting (they have: " +
                      join(table.settings) + ")");
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error("cannot create '" + out_dir + "': " + ec.message());
  write_summary_csv(table, out_dir);
  write_summary_md(table, o, windows, out_dir);
  std::printf("report: %s in %s -> %s, %s\n", count_text(table.runs.size(), "run").c_str(),
              count_text(table.groups.size(), "group").c_str(), (fs::path(out_dir) / "summary.csv").c_str(),
              (fs::path(out_dir) / "summary.md").c_str());
  if (o.plots) write_plots(table, out_dir);
  return 0;
}

}  // namespace aacher::host
