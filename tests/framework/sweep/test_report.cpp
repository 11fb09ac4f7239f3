// `aacher report` on synthetic run folders written here: the aggregates, the tables, reference numbers, the plots.
#include <cstdio>
#include <cstdlib>

#include <gtest/gtest.h>

#include "config/config.hpp"
#include "sweep/reference.hpp"
#include "sweep/report.hpp"
#include "sweep_test_util.hpp"

using namespace aacher::host;
using namespace sweep_test;

namespace {

struct Synthetic {
  std::string env_id, env, agent_yaml, setting;
};
const Synthetic kCells[] = {
    {"FetchPush", "Push", "  id: ddpg_her\n", "DDPG+HER"},
    {"FetchPush", "Push", "  id: aacher\n  ensemble: A10C10\n", "A10C10"},
    {"AuboReach", "AuboReach", "  id: ddpg_her\n", "DDPG+HER"},
    {"AuboReach", "AuboReach", "  id: aacher\n  actors: 3\n  critics: 1\n  ensemble: \"\"\n", "A3C1"},
    {"AuboReach", "AuboReach", "  id: aacher\n  ensemble: A10C10\n", "A10C10"},
};

// A deterministic value with all 17 digits in use, so the CSV round trip is tested too.
double value(uint64_t &state, double lo, double hi) {
  state = state * 6364136223846793005ull + 1442695040888963407ull;
  return lo + (hi - lo) * double(state >> 11) / double(1ull << 53);
}

// Writes 3 seeds x 4 epochs per cell (AuboReach A10C10 seed 3 stops after 3 epochs); returns the files per cell.
std::map<std::pair<std::string, std::string>, std::vector<std::string>> write_runs(const Scratch &s) {
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> files;
  uint64_t state = 42;
  for (const Synthetic &c : kCells)
    for (int seed = 1; seed <= 3; ++seed) {
      const std::string dir = s / ("runs/" + c.env_id + "/" + c.setting + "/seed_" + std::to_string(seed));
      write(dir + "/config.yaml", "seed: " + std::to_string(seed) + "\nenv:\n  id: " + c.env_id + "\nagent:\n" +
                                      c.agent_yaml + "train:\n  epochs: 4\n");
      std::string csv = "epoch,test/success_rate,test/mean_Q,test/reward,train/success_rate,time/total_s\n";
      const int epochs = c.env == "AuboReach" && c.setting == "A10C10" && seed == 3 ? 3 : 4;
      for (int e = 0; e < epochs; ++e) {
        char row[256];
        const double sr = value(state, 0, 1), q = value(state, -15, 0), r = value(state, -100, -1);
        std::snprintf(row, sizeof row, "%d,%.17g,%.17g,%.17g,0.5,%d\n", e, sr, q, r, 10 * (e + 1));
        csv += row;
      }
      write(dir + "/progress.csv", csv);
      files[{c.env, c.setting}].push_back(dir + "/progress.csv");
    }
  return files;
}

// Our cell text for one metric at one epoch, as the test computes it.
std::string cell(const std::vector<std::string> &files, const std::string &metric, long epoch, int decimals) {
  std::vector<double> v;
  for (const std::string &f : files)
    for (const auto &r : read_rows(f))
      if (std::stol(r.at("epoch")) == epoch) v.push_back(std::stod(r.at(metric)));
  const Expected e = expect_stats(v);
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.*f \u00b1 %.*f", decimals, e.mean, decimals, e.stderr_);
  return buf;
}

std::string paper_table1() { return (fs::path(AACHER_SOURCE_DIR) / "configs/paper/table1.yaml").string(); }

// A reference table for the synthetic runs: their epoch 3 and budget (train.epochs 4), some of the paper's numbers.
std::string test_reference(const Scratch &s, const std::string &budget = "train.epochs: 4") {
  const std::string path = s / "reference.yaml";
  write(path,
        "title: the test's table\nepoch: 3\nbudget: {" + budget +
            "}\ncolumns:\n  AuboReach: [AuboReach]\n  Push: [FetchPush]\nvalues:\n  DDPG+HER:\n"
            "    test/success_rate: {AuboReach: 1, Push: 0.13}\n    test/reward: {AuboReach: -69.3, Push: -89.6}\n"
            "  A10C10:\n    test/success_rate: {AuboReach: 1, Push: 0.652}\n"
            "    test/mean_Q: {AuboReach: -5.49, Push: -5.016}\n");
  return path;
}

class PathGuard {
 public:
  PathGuard() : old_(std::getenv("PATH") ? std::getenv("PATH") : "") {}
  ~PathGuard() { setenv("PATH", old_.c_str(), 1); }

 private:
  std::string old_;
};

}  // namespace

// The paper's Table 1 as data: its columns (which env ids each reports), its epoch and budget, its numbers.
TEST(Report, PaperReferenceTable) {
  const Reference r = load_reference(paper_table1());
  EXPECT_EQ(r.column_of("AuboReach"), "AuboReach");
  EXPECT_EQ(r.column_of("AuboReachFixed"), "AuboReach");
  EXPECT_EQ(r.column_of("FetchReach"), "Reach");
  EXPECT_EQ(r.column_of("FetchPush-v1"), "Push");
  EXPECT_EQ(r.column_of("FetchSlide"), "Slide");
  EXPECT_EQ(r.column_of("FetchPickAndPlace-v2"), "PickAndPlace");
  EXPECT_EQ(r.column_of("PointMass"), "");  // not in the table: reported under its own id
  EXPECT_EQ(r.column_of("FetchThrow"), "");
  EXPECT_EQ(r.epoch, 24);
  EXPECT_EQ(r.budget_text(), "train.cycles 15, train.episodes_per_cycle 2, train.batches_per_cycle 20");
  EXPECT_EQ(r.rows, (std::vector<std::string>{"DDPG+HER", "A10C10", "A20C20"}));
  ASSERT_NE(r.value("ddpg_her", "test/success_rate", "Push"), nullptr);  // names match ignoring punctuation
  EXPECT_EQ(*r.value("ddpg_her", "test/success_rate", "Push"), "0.13");
  EXPECT_EQ(*r.value("A10C10", "test/reward", "AuboReach"), "-63.00");  // as printed
  EXPECT_EQ(*r.value("A20C20", "test/mean_Q", "PickAndPlace"), "-8.808");
  EXPECT_EQ(r.value("A3C1", "test/mean_Q", "Push"), nullptr);
}

TEST(Report, AggregatesTablesAndPlots) {
  Scratch s;
  const auto files = write_runs(s);
  // A run stopped before its first epoch: an empty progress.csv, left out.
  write(s / "runs/FetchPush/A10C10/seed_4/config.yaml", "env:\n  id: FetchPush\nagent:\n  id: aacher\n");
  write(s / "runs/FetchPush/A10C10/seed_4/progress.csv", "");
  ReportOptions o;
  o.dir = s / "runs";
  o.reference = test_reference(s);
  ASSERT_EQ(report_quiet(run_report, o), 0);

  check_summary(s / "runs/summary.csv", files);

  const std::string md = read(s / "runs/summary.md");
  EXPECT_NE(md.find("at epoch 3 (the last epoch every seed of the cell reached), cells marked @E at epoch E instead; "
                    "in parentheses the test's table where the setting and env match, in the cells at epoch 3 whose "
                    "runs have train.epochs 4.\n"),
            std::string::npos)
      << md;
  // Each table's header names what its cells measure.
  const auto head = [](const std::string &first) { return "| " + first + " | AuboReach | Push |\n|---|---|---|\n"; };
  const auto f = [&](const char *env, const char *setting) { return files.at({env, setting}); };
  // Rows: the reference's first, then the others (A3C1); the AuboReach A10C10 cell is at epoch 2, so without the
  // reference's number (it belongs to epoch 3).
  const std::string success = "## Success rate (test/success_rate)\n\n" + head("test success at epoch 3") +
                              "| DDPG+HER | " +
                              cell(f("AuboReach", "DDPG+HER"), "test/success_rate", 3, 3) + " (1) | " +
                              cell(f("Push", "DDPG+HER"), "test/success_rate", 3, 3) + " (0.13) |\n| A10C10 | " +
                              cell(f("AuboReach", "A10C10"), "test/success_rate", 2, 3) + " @2 | " +
                              cell(f("Push", "A10C10"), "test/success_rate", 3, 3) + " (0.652) |\n| A3C1 | " +
                              cell(f("AuboReach", "A3C1"), "test/success_rate", 3, 3) + " | \u2013 |\n";
  EXPECT_NE(md.find(success), std::string::npos) << "expected:\n" << success << "\nin:\n" << md;
  const std::string reward = "| DDPG+HER | " + cell(f("AuboReach", "DDPG+HER"), "test/reward", 3, 2) + " (-69.3) | " +
                             cell(f("Push", "DDPG+HER"), "test/reward", 3, 2) + " (-89.6) |\n";
  EXPECT_NE(md.find("## Reward (test/reward)\n\n" + head("test reward at epoch 3") + reward), std::string::npos)
      << reward << "\n" << md;
  const std::string q = "| A10C10 | " + cell(f("AuboReach", "A10C10"), "test/mean_Q", 2, 3) + " @2 | " +
                        cell(f("Push", "A10C10"), "test/mean_Q", 3, 3) + " (-5.016) |\n";
  EXPECT_NE(md.find(q), std::string::npos) << q << "\n" << md;
  // Wall time: each seed's time/total_s at the cell's epoch (AuboReach A10C10 is at epoch 2).
  EXPECT_NE(md.find("| A10C10 | 3 seeds, 30s | 3 seeds, 40s |"), std::string::npos) << md;

  for (const char *env : {"AuboReach", "Push"}) {
    check_png(s / ("runs/plot_" + std::string(env) + ".png"));
    const std::string gp = read(s / ("runs/plot_" + std::string(env) + ".gp"));
    EXPECT_NE(gp.find("filledcurves"), std::string::npos);
    EXPECT_NE(gp.find("maxcols 3\n"), std::string::npos) << gp;  // short setting names: three to a legend row
    EXPECT_NE(gp.find("set output 'plot_" + std::string(env) + ".png'"), std::string::npos);
    EXPECT_TRUE(fs::exists(s / ("runs/plot_" + std::string(env) + ".dat")));
  }

  // --epoch 1 --out elsewhere: every cell at epoch 1, nothing marked, no reference numbers (they are epoch 3's).
  o.epoch = 1;
  o.out_dir = s / "epoch1";
  o.plots = false;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md1 = read(s / "epoch1/summary.md");
  EXPECT_NE(md1.find("| A10C10 | " + cell(f("AuboReach", "A10C10"), "test/success_rate", 1, 3) + " | "),
            std::string::npos)
      << md1;
  EXPECT_EQ(md1.find(" @"), std::string::npos) << md1;
  EXPECT_EQ(md1.find(" (0.652)"), std::string::npos) << md1;
  EXPECT_FALSE(fs::exists(s / "epoch1/plot_Push.png"));

  // --epoch 3: the seed that stopped at epoch 2 counts neither as a seed nor in the wall time.
  o.epoch = 3;
  o.out_dir = s / "epoch3";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  EXPECT_NE(read(s / "epoch3/summary.md").find("| A10C10 | 2 seeds, 40s | 3 seeds, 40s |"), std::string::npos);

  // --epoch 4, which no run reached: how far the seeds got instead of a wall time.
  o.epoch = 4;
  o.out_dir = s / "epoch4";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  EXPECT_NE(read(s / "epoch4/summary.md")
                .find("| A10C10 | 0 of 3 seeds (the furthest at epoch 3) | 0 of 3 seeds (the furthest at epoch 3) |"),
            std::string::npos)
      << read(s / "epoch4/summary.md");

  // A reference for another budget: the same cells, no numbers.
  o.reference = test_reference(s, "train.epochs: 5");
  o.out_dir = s / "budget";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md5 = read(s / "budget/summary.md");
  EXPECT_EQ(md5.find(" (0.13)"), std::string::npos) << md5;
  EXPECT_NE(md5.find("| test success at epoch 4 | AuboReach | Push |"), std::string::npos) << md5;

  // No reference: env ids as columns, rows in natural order, no parentheses.
  o.reference.clear();
  o.epoch = -1;
  o.out_dir = s / "plain";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string plain = read(s / "plain/summary.md");
  EXPECT_NE(plain.find("| test success at epoch 3 | AuboReach | FetchPush |\n|---|---|---|\n| A3C1 |"),
            std::string::npos)
      << plain;
  EXPECT_NE(plain.find("\n| A10C10 |"), std::string::npos) << plain;
  EXPECT_NE(plain.find("instead.\n"), std::string::npos) << plain;
  EXPECT_EQ(plain.find(" (1)"), std::string::npos) << plain;
}

TEST(Report, MissingGnuplotNamesThePackage) {
  Scratch s;
  write_runs(s);
  ReportOptions o;
  o.dir = s / "runs";
  PathGuard path;
  setenv("PATH", (s / "empty").c_str(), 1);
  std::string error;
  EXPECT_EQ(report_quiet(run_report, o, &error), -1);
  EXPECT_NE(error.find("install the Debian package gnuplot-nox"), std::string::npos) << error;
  EXPECT_TRUE(fs::exists(s / "runs/summary.csv"));  // the tables come first
  EXPECT_TRUE(fs::exists(s / "runs/summary.md"));
}

// --reach: per cell, how many seeds first reached each success rate, after how many training episodes (mean, min-max)
// and how long; epochs (from 1) where progress.csv has no train/episode. --window: success over a span of epochs;
// --budgets: success after a number of training episodes.
TEST(Report, EpisodesToASuccessRateWindowAndBudgets) {
  Scratch s;
  const char *push[] = {"0.1,0.6,0.95,1", "0.5,0.4,0.8,0.85", "0,0.2,0.3"};
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string dir = s / ("runs/push/DDPG+HER/seed_" + std::to_string(seed));
    write(dir + "/config.yaml", "env:\n  id: FetchPush\nagent:\n  id: ddpg_her\n");
    std::string csv = "epoch,test/success_rate,train/episode,time/total_s\n", rates = push[seed - 1];
    for (int e = 0; !rates.empty(); ++e) {
      const size_t comma = rates.find(',');
      csv += std::to_string(e) + "," + rates.substr(0, comma) + "," + std::to_string(1000 * (e + 1)) + "," +
             std::to_string(10 * (e + 1)) + "\n";
      rates = comma == std::string::npos ? "" : rates.substr(comma + 1);
    }
    write(dir + "/progress.csv", csv);
  }
  write(s / "runs/reach/A2C2/seed_1/config.yaml", "env:\n  id: FetchReach\nagent:\n  id: aacher\n");
  write(s / "runs/reach/A2C2/seed_1/progress.csv", "epoch,test/success_rate\n0,0.25\n1,0.75\n");
  ReportOptions o;
  o.dir = s / "runs";
  o.plots = false;
  o.reach = {0.5, 0.9, 1.0};
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md = read(s / "runs/summary.md");
  const auto head = [](const std::string &first) {
    return "| " + first + " | FetchPush | FetchReach |\n|---|---|---|\n";
  };
  const std::vector<std::string> wants = {
      "## First test success of 0.50 or more (seeds that got there: training episodes, mean over them (min-max), "
      "wall time)\n\n" + head("first at 0.50") + "| A2C2 | \u2013 | 1/1: 2 epochs |\n| DDPG+HER | 2/3: 1,500 (1,000\u20132,000) "
      "episodes, 15s | \u2013 |\n",
      "## First test success of 0.90 or more", "| DDPG+HER | 1/3: 3,000 episodes, 30s | \u2013 |\n",
      "| A2C2 | \u2013 | 0/1 in 2 epochs |\n| DDPG+HER | 1/3: 4,000 episodes, 40s | \u2013 |\n"};
  for (const std::string &want : wants)
    EXPECT_NE(md.find(want), std::string::npos) << want << "\nnot in\n" << md;

  // --window: each seed's mean over the epochs, then over seeds; a seed without every epoch is left out, and said.
  o.windows = {"0-1"};
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string w = read(s / "runs/summary.md");
  const std::string table = "## Test success averaged over epochs 0-1 (per seed, then over seeds: mean \u00b1 standard "
                            "error (the seeds' min-max))\n\n" + head("test success, epochs 0-1") +
                            "| A2C2 | \u2013 | 0.500 |\n| DDPG+HER | 0.300 "
                            "\u00b1 0.104 (0.10\u20130.45) | \u2013 |\n";
  EXPECT_NE(w.find(table), std::string::npos) << table << "\nnot in\n" << w;
  o.windows = {"2-3"};
  ASSERT_EQ(report_quiet(run_report, o), 0);
  EXPECT_NE(read(s / "runs/summary.md").find(", 2/3 seeds | \u2013 |"), std::string::npos);
  o.windows = {"3-2"};
  EXPECT_THROW(run_report(o), ConfigError);

  // --budgets: each seed at its first epoch with that many training episodes; a seed short of it is left out, and
  // a run without train/episode has none.
  o.windows.clear();
  o.budgets = {1500, 4000};
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string b = read(s / "runs/summary.md");
  for (const std::string &want : std::vector<std::string>{
           "## Test success after 1,500 training episodes (each seed at its first epoch with as many or more, then over "
        "seeds: mean \u00b1 standard error (the seeds' min-max))\n\n" + head("test success after 1,500 episodes") +
        "| A2C2 | \u2013 | \u2013 |\n| DDPG+HER | "
        "0.400 \u00b1 0.115 (0.20\u20130.60) | \u2013 |\n",
        "## Test success after 4,000 training episodes (each seed",
        "| DDPG+HER | 0.925 \u00b1 0.075 (0.85\u20131.00), 2/3 seeds | \u2013 |\n"})
    EXPECT_NE(b.find(want), std::string::npos) << want << "\nnot in\n" << b;
  o.budgets = {0};
  EXPECT_THROW(run_report(o), ConfigError);

  o.budgets.clear();
  o.reach = {0};
  EXPECT_THROW(run_report(o), ConfigError);
}

// machine.txt: the machines per cell, and wall times marked where a cell's runs ran on more than one.
TEST(Report, MachinesOfEachCellAndMixedWallTimes) {
  Scratch s;
  const char *machines[][2] = {{"DDPG+HER/seed_1", "epoch 0: CPU A\n"},
                               {"DDPG+HER/seed_2", "epoch 0: CPU A\nepoch 2: CPU B\n"},  // resumed elsewhere
                               {"DDPG+HER/seed_3", nullptr},                              // from before machine.txt
                               {"A10C10/seed_1", "epoch 0: CPU A\nepoch 1: CPU A\n"}};
  for (const auto &[run, machine] : machines) {
    const std::string dir = s / (std::string("runs/") + run);
    write(dir + "/config.yaml", "env:\n  id: FetchPush\n");
    write(dir + "/progress.csv", "epoch,test/success_rate,train/episode,time/total_s\n0,0.1,100,10\n1,0.6,200,20\n"
                                 "2,0.7,300,30\n");
    if (machine) write(dir + "/machine.txt", machine);
  }
  ReportOptions o;
  o.dir = s / "runs";
  o.plots = false;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md = read(s / "runs/summary.md");
  const std::string head = "| machines | FetchPush |\n|---|---|\n";
  for (const std::string &want : std::vector<std::string>{
           "| A10C10 | 1 seed, 30s |\n| DDPG+HER | 3 seeds, 30s (mixed machines) |\n",
           "## Machines (runs per machine, from each run's machine.txt; wall times compare only on one machine)\n\n" +
               head + "| A10C10 | 1 on CPU A |\n| DDPG+HER | 2 on CPU A; 1 on CPU B; 1 not recorded |\n",
           "| A10C10 | 1/1: 200 episodes, 20s |\n"
           "| DDPG+HER | 3/3: 200 (200\u2013200) episodes, 20s (mixed machines) |\n"})
    EXPECT_NE(md.find(want), std::string::npos) << want << "\nnot in\n" << md;

  write(s / "runs/A10C10/seed_1/machine.txt", "epoch 0: CPU A\nepoch one: CPU A\n");
  std::string error;
  EXPECT_NE(report_quiet(run_report, o, &error), 0);
  EXPECT_NE(error.find("A10C10/seed_1/machine.txt line 2: expected 'epoch E: <machine>', got 'epoch one: CPU A'"),
            std::string::npos) << error;
}

TEST(Report, BadFolders) {
  Scratch s;
  ReportOptions o;
  o.dir = s / "nothing";
  EXPECT_THROW(run_report(o), ConfigError);
  fs::create_directories(s / "empty");
  o.dir = s / "empty";
  try {
    run_report(o);
    ADD_FAILURE() << "no error for a folder without runs";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("no progress.csv under"), std::string::npos) << e.what();
  }
}

// One run folder (a sweep's seed_<S> folder: its parent names the setting), reported with the paper's table:
// its columns, but no numbers at epoch 1.
TEST(Report, SingleRunFolder) {
  Scratch s;
  const std::string dir = s / "A20C20/seed_1";
  write(dir + "/config.yaml", "seed: 1\nenv:\n  id: FetchSlide\nagent:\n  id: aacher\n  actors: 20\n  critics: 20\n");
  write(dir + "/progress.csv", "epoch,test/success_rate,test/mean_Q,test/reward\n0,0.25,-3.5,-40\n1,0.5,nan,-30\n");
  ReportOptions o;
  o.dir = dir;
  o.plots = false;
  o.reference = paper_table1();
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const auto rows = read_rows(dir + "/summary.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].at("env"), "Slide");
  EXPECT_EQ(rows[1].at("setting"), "A20C20");
  EXPECT_EQ(rows[1].at("runs"), "1");
  EXPECT_EQ(rows[1].at("test/success_rate/mean"), "0.5");
  EXPECT_EQ(rows[1].at("test/success_rate/stderr"), "nan");  // one seed: no standard error
  EXPECT_EQ(rows[1].at("test/mean_Q/mean"), "nan");          // a missing value is not a zero
  const std::string md = read(dir + "/summary.md");
  EXPECT_NE(md.find("| test success at epoch 1 | Slide |\n|---|---|\n| A20C20 | 0.500 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| A20C20 | \u2013 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| A20C20 | 1 seed, ? |"), std::string::npos) << md;  // no time/total_s column

  // A folder not named seed_<S> is its own setting.
  write(s / "my_run/config.yaml", "env:\n  id: FetchSlide\n");
  write(s / "my_run/progress.csv", "epoch,test/success_rate\n0,0.5\n");
  o.dir = s / "my_run";
  o.reference.clear();
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const auto own = read_rows(s / "my_run/summary.csv");
  ASSERT_EQ(own.size(), 1u);
  EXPECT_EQ(own[0].at("setting"), "my_run");
  EXPECT_EQ(own[0].at("env"), "FetchSlide");
}

// The paper's numbers at the paper's epoch and budget, from the reference table a sweep.json names.
TEST(Report, ReferenceFromTheSweepAtItsEpochAndBudget) {
  Scratch s;
  auto run = [&](const std::string &setting, int seed, int cycles) {
    const std::string dir = s / ("out/fetch_push/" + setting + "/seed_" + std::to_string(seed));
    write(dir + "/config.yaml", "seed: " + std::to_string(seed) +
                                    "\nenv:\n  id: FetchPush\ntrain:\n  epochs: 25\n  cycles: " +
                                    std::to_string(cycles) + "\n  episodes_per_cycle: 2\n  batches_per_cycle: 20\n");
    std::string csv = "epoch,test/success_rate,test/mean_Q,test/reward\n";
    for (int e = 0; e < 25; ++e) csv += std::to_string(e) + ",0.5,-10,-40\n";
    write(dir + "/progress.csv", csv);
    return "{\"setting\": \"" + setting + "\", \"dir\": \"fetch_push/" + setting + "/seed_" + std::to_string(seed) + "\"}";
  };
  const std::string runs = run("DDPG+HER", 1, 15) + ", " + run("DDPG+HER", 2, 15) + ", " + run("A10C10", 1, 10);
  write(s / "out/sweep.json", "{\"reference\": \"" + paper_table1() + "\", \"runs\": [" + runs + "]}");
  ReportOptions o;
  o.dir = s / "out";
  o.plots = false;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  std::string md = read(s / "out/summary.md");
  // DDPG+HER had the paper's schedule; the A10C10 run had 10 cycles per epoch: no number beside it.
  EXPECT_NE(md.find("| test success at epoch 24 | Push |\n|---|---|\n| DDPG+HER | 0.500 \u00b1 0.000 (0.13) |\n| A10C10 | 0.500 |"),
            std::string::npos)
      << md;
  o.epoch = 23;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  md = read(s / "out/summary.md");
  EXPECT_EQ(md.find("(0.13)"), std::string::npos) << md;

  // Two sweeps naming different tables: the report asks which.
  write(s / "out/other/sweep.json", "{\"reference\": \"" + (s / "elsewhere.yaml") + "\", \"runs\": []}");
  std::string error;
  EXPECT_EQ(report_quiet(run_report, o, &error), -1);
  EXPECT_NE(error.find("name different reference tables"), std::string::npos) << error;
}

TEST(Report, BadReferenceTableNamesFileAndField) {
  Scratch s;
  auto error_of = [&](const std::string &text) -> std::string {
    write(s / "ref.yaml", text);
    try {
      load_reference(s / "ref.yaml");
    } catch (const ConfigError &e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::string cols = "columns: {Push: [FetchPush]}\n";
  EXPECT_NE(error_of("title: t\nepoch: 3\n" + cols).find("values: missing"), std::string::npos);
  EXPECT_NE(error_of("title: t\nepoch: x\n" + cols + "values: {A: {m: {Push: 1}}}\n").find(":2: epoch: expected"),
            std::string::npos);
  EXPECT_NE(error_of("title: t\nepoch: 3\n" + cols + "values: {A: {m: {Pull: 1}}}\n")
                .find("'Pull' is not one of the columns"),
            std::string::npos);
  EXPECT_NE(error_of("title: t\nepoch: 3\nepochs: 4\n" + cols + "values: {A: {m: {Push: 1}}}\n")
                .find(":3: epochs: unknown key"),
            std::string::npos);
  try {
    load_reference(s / "missing.yaml");
    ADD_FAILURE() << "no error for a missing table";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("cannot be read"), std::string::npos) << e.what();
  }
}

// Several --window spans, the update time and its --baseline ratio, and the --per-env, --per-run and --per-epoch
// tables, on hand-written runs whose numbers are worked out here.
TEST(Report, PerEnvPerRunAndPerEpochTables) {
  Scratch s;
  // DDPG+HER: seed 1 ran 4 epochs, seed 2 (resumed on another machine) 3; A10C10's seed 10 sorts after seed 2.
  const char *runs[][3] = {
      {"DDPG+HER/seed_1", "0,0.1,100,10,5,1\n1,0.5,200,22,6,1\n2,0.7,300,30,4,1\n3,0.9,400,40,7,1\n", "epoch 0: CPU A\n"},
      {"DDPG+HER/seed_2", "0,0.2,100,10,5,3\n1,0.3,200,20,5,3\n2,0.6,300,30,5,3\n", "epoch 0: CPU A\nepoch 2: CPU B\n"},
      {"A10C10/seed_10", "0,0.4,100,10,9,20\n1,0.9,200,20,9,20\n2,1,300,30,9,20\n3,1,400,40,9,20\n", nullptr},
      {"A10C10/seed_2", "0,0.6,100,10,9,22\n1,1,200,20,9,22\n2,1,300,30,9,22\n3,1,400,40,9,22\n", nullptr}};
  for (const auto &[run, rows, machine] : runs) {
    const std::string dir = s / (std::string("out/push/") + run);
    write(dir + "/config.yaml", "env:\n  id: FetchPush\n");
    write(dir + "/progress.csv", std::string("epoch,test/success_rate,train/episode,time/total_s,time/epoch_s,"
                                             "time/agent_update_s\n") + rows);
    if (machine) write(dir + "/machine.txt", machine);
  }
  ReportOptions o;
  o.dir = s / "out";
  o.plots = false;
  o.epoch = 2;
  o.windows = {"0-1", "2-3"};
  o.reach = {0.5};
  o.baseline = "DDPG+HER";
  o.per_env = o.per_run = o.per_epoch = true;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md = read(s / "out/summary.md");
  for (const std::string &want : std::vector<std::string>{
           // A table per window; DDPG+HER's seed 2 lacks epoch 3, so 2-3 is seed 1's alone.
           "## Test success averaged over epochs 0-1 (per seed",
           "| A10C10 | 0.725 \u00b1 0.075 (0.65\u20130.80) |\n| DDPG+HER | 0.275 \u00b1 0.025 (0.25\u20130.30) |\n",
           "| DDPG+HER | 0.800, 1/2 seeds |\n",
           // Update time to epoch 2: DDPG+HER 3 and 9 s, A10C10 60 and 66 s: 6 s and 63 s, 10.5 times.
           "## Update time per run (time/agent_update_s summed to the cell's epoch, mean over seeds; in parentheses "
           "its ratio to DDPG+HER's)\n\n| update time per run | FetchPush |\n|---|---|\n| A10C10 | 1m03s (10.5x) |\n"
           "| DDPG+HER | 6s (mixed machines) |\n",
           // --per-env: a column per setting, a row per measure; the env heads the first column, and machines always
           // have a row.
           "## FetchPush: each setting's measures (their tables above)\n\n| FetchPush | A10C10 | DDPG+HER |\n"
           "|---|---|---|\n| test success at epoch 2 | 1.000 \u00b1 0.000 | 0.650 \u00b1 0.050 |\n"
           "| seeds, wall time per run | 2 seeds, 30s | 2 seeds, 30s (mixed machines) |\n"
           "| machines | 2 not recorded | 2 on CPU A; 1 on CPU B |\n"
           "| update time per run | 1m03s (10.5x) | 6s (mixed machines) |\n"
           "| test success, epochs 0-1 | 0.725 \u00b1 0.075 (0.65\u20130.80) | 0.275 \u00b1 0.025 (0.25\u20130.30) |\n"
           "| test success, epochs 2-3 | 1.000 \u00b1 0.000 (1.00\u20131.00) | 0.800, 1/2 seeds |\n"
           "| first at 0.50 | 2/2: 150 (100\u2013200) episodes, 15s | 2/2: 250 (200\u2013300) episodes, 26s (mixed "
           "machines) |\n",
           // --per-run: seeds in natural order; seed 2's window 2-3 over epoch 2 only, marked.
           "| run | epochs | epochs 0-1 | epochs 2-3 | best | first at 0.50 | wall time | s per epoch: median "
           "(min\u2013max) | machine |\n|---|---|---|---|---|---|---|---|---|\n"
           "| push/A10C10/seed_2 | 4 | 0.800 | 1.000 | 1.000 | epoch 0, 100 episodes | 40s | 9 (9\u20139) | not "
           "recorded |\n| push/A10C10/seed_10 | 4 | 0.650 | 1.000 | 1.000 | epoch 1, 200 episodes | 40s | 9 (9\u20139) "
           "| not recorded |\n| push/DDPG+HER/seed_1 | 4 | 0.300 | 0.800 | 0.900 | epoch 1, 200 episodes | 40s | 6 "
           "(4\u20137) | CPU A |\n| push/DDPG+HER/seed_2 | 3 | 0.250 | 0.600 (2-2) | 0.600 | epoch 2, 300 episodes | "
           "30s | 5 (5\u20135) | CPU A; CPU B |\n",
           // --per-epoch: a column per epoch, "\u2013" where a run has none.
           "## Success rate (test/success_rate) of each run, by epoch\n\n| test/success_rate | 0 | 1 | 2 | 3 |\n"
           "|---|---|---|---|---|\n| push/A10C10/seed_2 | 0.600 | 1.000 | 1.000 | 1.000 |\n",
           "| push/DDPG+HER/seed_2 | 0.200 | 0.300 | 0.600 | \u2013 |\n",
           "| test/mean_Q | 0 | 1 | 2 | 3 |\n"})
    EXPECT_NE(md.find(want), std::string::npos) << want << "\nnot in\n" << md;

  // A run's wall time in the reach cells: DDPG+HER's seeds reached 0.5 at 22 s and 30 s.
  EXPECT_NE(md.find("| DDPG+HER | 2/2: 250 (200\u2013300) episodes, 26s (mixed machines) |\n"), std::string::npos)
      << md;

  // A baseline no run has is an error that names the settings there are, before anything is written.
  o.baseline = "DDPG";
  o.out_dir = s / "bad";
  try {
    run_report(o);
    ADD_FAILURE() << "no error for --baseline DDPG";
  } catch (const ConfigError &e) {
    EXPECT_NE(std::string(e.what()).find("--baseline 'DDPG': no run under '" + (s / "out") +
                                         "' has that setting (they have: A10C10, DDPG+HER)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(s / "bad/summary.md"));

  // Without --baseline the update time has no ratio; without the --per-* flags none of their tables.
  o.baseline.clear();
  o.per_env = o.per_run = o.per_epoch = false;
  o.out_dir = s / "plain";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string plain = read(s / "plain/summary.md");
  EXPECT_NE(plain.find("mean over seeds)\n\n| update time per run | FetchPush |\n|---|---|\n| A10C10 | 1m03s |\n"),
            std::string::npos)
      << plain;
  for (const char *absent : {"each setting's measures", "## Each run", "by epoch"})
    EXPECT_EQ(plain.find(absent), std::string::npos) << absent;
}

// Episodes and time to each rate per seed, test success after minutes of wall or sim-normalised time, and the
// success curves against episodes and time, on hand-written runs whose numbers are worked out here.
TEST(Report, MinutesSimTimeAndSuccessCurves) {
  Scratch s;
  // DDPG+HER seed 2 ran on a machine twice as loaded from epoch 2 (epoch and sim seconds doubled); A10C10's epochs
  // take 3 times seed 1's with 1.5 times its sim seconds, so its sim-normalised epochs are 20 s (R: 2 s of sim).
  const char *runs[][2] = {
      {"DDPG+HER/seed_1", "0,0.125,100,10,10,2\n1,0.5,200,20,10,2\n2,0.75,300,30,10,2\n3,0.875,400,40,10,2\n"},
      {"DDPG+HER/seed_2", "0,0.25,100,10,10,2\n1,0.25,200,20,10,2\n2,0.5,300,40,20,4\n3,1,400,60,20,4\n"},
      {"A10C10/seed_1", "0,0.625,100,30,30,3\n1,0.875,200,60,30,3\n2,1,300,90,30,3\n3,1,400,120,30,3\n"}};
  for (const auto &[run, rows] : runs) {
    const std::string dir = s / (std::string("out/push/") + run);
    write(dir + "/config.yaml", "env:\n  id: FetchPush\ntrain:\n  test_episodes: 10\n");
    std::string csv = "epoch,test/success_rate,train/episode,time/total_s,time/epoch_s,time/env_s,test/reward,"
                      "test/mean_Q\n";
    for (const char *c = rows; *c; ++c) csv += *c == '\n' ? std::string(",-20,-3\n") : std::string(1, *c);
    write(dir + "/progress.csv", csv);  // (reward and mean Q for plot_FetchPush.png's panels)
  }
  ReportOptions o;
  o.dir = s / "out";
  o.reach = {0.5, 0.75, 1.0};
  o.budgets = {250};
  o.minutes = {0.5, 1};
  o.per_env = o.per_run = true;
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string md = read(s / "out/summary.md");
  const std::string head = "|---|---|\n";
  for (const std::string &want : std::vector<std::string>{
           // After 30 s: seed 1's epoch 2, seed 2's epoch 1 (its epoch 2 ended at 40 s); after 60 s seed 1, which ran
           // 40 s, is left out.
           "## Test success after 0.5 min of wall time (each seed's last test by then, over the seeds that ran that "
           "long: mean \u00b1 standard error (the seeds' min-max))\n\n| test success after 0.5 min | FetchPush |\n" +
               head + "| A10C10 | 0.625 |\n| DDPG+HER | 0.500 \u00b1 0.250 (0.25\u20130.75) |\n",
           "| test success after 1 min | FetchPush |\n" + head + "| A10C10 | 0.875 |\n| DDPG+HER | 1.000, 1/2 seeds |\n",
           "| A10C10 | 1/1: 200 episodes, 1m00s |\n| DDPG+HER | 2/2: 350 (300\u2013400) episodes, 45s |\n",
           // Per seed: episodes and time to each rate, or how far it ran; after 250 episodes its first epoch with
           // as many (300).
           "| run | first at 0.50: episodes, time | first at 0.75: episodes, time | first at 1.00: episodes, time | "
           "after 250 episodes | after 0.5 min | after 1 min |\n|---|---|---|---|---|---|---|\n"
           "| push/A10C10/seed_1 | 100 episodes, 30s | 200 episodes, 1m00s | 300 episodes, 1m30s | 1.000 | 0.625 | "
           "0.875 |\n| push/DDPG+HER/seed_1 | 200 episodes, 20s | 300 episodes, 30s | not in 400 episodes, 40s | 0.750 "
           "| 0.750 | \u2013 |\n| push/DDPG+HER/seed_2 | 300 episodes, 40s | 400 episodes, 1m00s | 400 episodes, "
           "1m00s | 0.500 | 0.250 | 1.000 |\n",
           "| test success after 0.5 min | 0.625 | 0.500 \u00b1 0.250 (0.25\u20130.75) |\n"})
    EXPECT_NE(md.find(want), std::string::npos) << want << "\nnot in\n" << md;

  // The success curves: at each x any seed has, each seed's last test by then, over the seeds that ran that far.
  check_png(s / "out/plot_FetchPush_success.png");
  const std::string dat = read(s / "out/plot_FetchPush_success.dat");
  const std::string gp = read(s / "out/plot_FetchPush_success.gp");
  EXPECT_NE(gp.find("set xlabel 'wall time, minutes'"), std::string::npos) << gp;
  EXPECT_NE(gp.find("index 3 using 1:3:4 with filledcurves"), std::string::npos) << gp;  // DDPG+HER's time band
  const size_t time_part = dat.find("\n\n\n# setting A10C10\n", 1);
  ASSERT_NE(time_part, std::string::npos) << dat;
  const std::string episodes_part = dat.substr(0, time_part), minutes_part = dat.substr(time_part);
  EXPECT_NE(episodes_part.find("# setting DDPG+HER\n100 0.1875 0.125 0.25\n200 0.375 0.25 0.5\n"), std::string::npos)
      << dat;
  // At 30 s seed 2 still shows its epoch 1 (0.25); at 60 s only seed 2 ran that far.
  EXPECT_NE(minutes_part.find("\n0.5 0.5 0.25 0.75\n"), std::string::npos) << dat;
  EXPECT_NE(minutes_part.find("\n1 1 1 1\n"), std::string::npos) << dat;

  // --time sim: seed 2's loaded epochs count 10 s each, A10C10's 20 s.
  o.time = "sim";
  o.out_dir = s / "sim";
  ASSERT_EQ(report_quiet(run_report, o), 0);
  const std::string sim = read(s / "sim/summary.md");
  for (const std::string &want : std::vector<std::string>{
           "Sim-normalised times: each epoch's time/epoch_s x R / its time/env_s",
           "(R, the least time/env_s of any of the env's epochs: FetchPush 2.000 s)",
           "## Test success after 0.5 min of sim-normalised time",
           "| test success after 0.5 min (sim-normalised) | FetchPush |\n" + head +
               "| A10C10 | 0.625 |\n| DDPG+HER | 0.625 \u00b1 0.125 (0.50\u20130.75) |\n",
           "| A10C10 | 1.000 |\n| DDPG+HER | \u2013 |\n",
           "| first at 0.75 (sim-normalised time) | FetchPush |\n" + head +
               "| A10C10 | 1/1: 200 episodes, 40s |\n| DDPG+HER | 2/2: 350 (300\u2013400) episodes, 35s |\n",
           "| push/DDPG+HER/seed_2 | 300 episodes, 30s | 400 episodes, 40s | 400 episodes, 40s | 0.500 | 0.500 | "
           "\u2013 |\n"})
    EXPECT_NE(sim.find(want), std::string::npos) << want << "\nnot in\n" << sim;
  EXPECT_NE(read(s / "sim/plot_FetchPush_success.gp").find("set xlabel 'sim-normalised time, minutes'"),
            std::string::npos);
  EXPECT_NE(read(s / "sim/plot_FetchPush_success.dat").find("\n0.5 0.625 0.5 0.75\n"), std::string::npos);

  // Bad values, and runs whose sim times do not compare, are errors naming what is wrong, before anything is written.
  o.plots = false;
  const auto error_of = [&](const std::string &out) -> std::string {
    o.out_dir = s / out;
    try {
      run_report(o);
    } catch (const ConfigError &e) {
      EXPECT_FALSE(fs::exists(s / (out + "/summary.md"))) << out;
      return e.what();
    }
    return "(no error)";
  };
  o.time = "cpu";
  EXPECT_NE(error_of("bad_time").find("--time 'cpu': expected wall"), std::string::npos);
  o.time = "sim";
  o.minutes = {0};
  EXPECT_NE(error_of("bad_minutes").find("--minutes 0: expected a number of minutes > 0"), std::string::npos);
  o.minutes = {1};
  write(s / "out/push/A10C10/seed_2/config.yaml", "env:\n  id: FetchPush\ntrain:\n  test_episodes: 10\n");
  write(s / "out/push/A10C10/seed_2/progress.csv",
        "epoch,test/success_rate,train/episode,time/total_s,time/epoch_s,time/env_s\n0,0.5,200,10,10,2\n");
  EXPECT_NE(error_of("bad_episodes").find("run different episodes per epoch (100 and 200 training"),
            std::string::npos)
      << error_of("bad_episodes");
  write(s / "out/push/A10C10/seed_2/progress.csv",
        "epoch,test/success_rate,train/episode,time/total_s,time/epoch_s\n0,0.5,100,10,10\n");
  EXPECT_NE(error_of("no_env_s").find("A10C10/seed_2/progress.csv epoch 0 has no positive time/env_s"),
            std::string::npos)
      << error_of("no_env_s");
  o.time = "wall";  // wall time needs no time/env_s
  o.out_dir = s / "wall";
  EXPECT_EQ(report_quiet(run_report, o), 0);
}
