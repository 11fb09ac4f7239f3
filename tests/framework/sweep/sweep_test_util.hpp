// Helpers shared by the sweep and report tests: scratch folders, files, and the expected aggregates computed
// straight from progress.csv files (independently of report.cpp).
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace sweep_test {

namespace fs = std::filesystem;

// A fresh folder under the test temp dir, removed when the test passed.
class Scratch {
 public:
  Scratch() {
    std::string tmpl = (fs::path(::testing::TempDir()) / "aacher_sweep_XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~Scratch() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  const fs::path &path() const { return path_; }
  std::string operator/(const std::string &name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

inline void write(const std::string &path, const std::string &text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

inline std::string read(const std::string &path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::vector<std::string> split(const std::string &line, char sep = ',') {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string field;
  while (std::getline(ss, field, sep)) out.push_back(field);
  if (!line.empty() && line.back() == sep) out.push_back("");
  return out;
}

// A CSV as header -> column, rows as maps.
inline std::vector<std::map<std::string, std::string>> read_rows(const std::string &path) {
  std::ifstream f(path);
  std::string line;
  std::vector<std::map<std::string, std::string>> rows;
  if (!std::getline(f, line)) return rows;
  const std::vector<std::string> header = split(line);
  while (std::getline(f, line)) {
    const std::vector<std::string> fields = split(line);
    std::map<std::string, std::string> row;
    for (size_t k = 0; k < header.size() && k < fields.size(); ++k) row[header[k]] = fields[k];
    rows.push_back(row);
  }
  return rows;
}

struct Expected {
  double mean, min, max, stderr_;
  size_t n;
};

inline Expected expect_stats(const std::vector<double> &v) {
  Expected e{0, v.at(0), v.at(0), NAN, v.size()};
  for (double x : v) {
    e.mean += x;
    e.min = std::min(e.min, x);
    e.max = std::max(e.max, x);
  }
  e.mean /= double(v.size());
  if (v.size() > 1) {
    double ss = 0;
    for (double x : v) ss += (x - e.mean) * (x - e.mean);
    e.stderr_ = std::sqrt(ss / double(v.size() - 1) / double(v.size()));
  }
  return e;
}

// Checks every summary.csv row against the runs' own CSVs. `runs` maps (env, setting) to the progress.csv files.
inline void check_summary(const std::string &summary_csv,
                          const std::map<std::pair<std::string, std::string>, std::vector<std::string>> &runs) {
  const auto rows = read_rows(summary_csv);
  ASSERT_FALSE(rows.empty()) << summary_csv;
  size_t expected_rows = 0;
  for (const auto &[key, files] : runs) {
    // epoch -> metric -> values over the runs
    std::map<long, std::map<std::string, std::vector<double>>> values;
    for (const std::string &f : files)
      for (const auto &r : read_rows(f))
        for (const char *m : {"test/success_rate", "test/reward", "test/mean_Q"})
          values[std::stol(r.at("epoch"))][m].push_back(std::stod(r.at(m)));
    expected_rows += values.size();
    for (const auto &[epoch, metrics] : values) {
      const std::map<std::string, std::string> *found = nullptr;
      for (const auto &r : rows)
        if (r.at("env") == key.first && r.at("setting") == key.second && std::stol(r.at("epoch")) == epoch) found = &r;
      ASSERT_NE(found, nullptr) << "no summary row for " << key.first << " / " << key.second << " epoch " << epoch;
      for (const auto &[m, v] : metrics) {
        const Expected e = expect_stats(v);
        EXPECT_EQ(std::stoul(found->at("runs")), e.n);
        EXPECT_NEAR(std::stod(found->at(m + "/mean")), e.mean, 1e-12) << key.second << " " << epoch << " " << m;
        EXPECT_EQ(std::stod(found->at(m + "/min")), e.min) << key.second << " " << epoch << " " << m;
        EXPECT_EQ(std::stod(found->at(m + "/max")), e.max) << key.second << " " << epoch << " " << m;
        if (std::isnan(e.stderr_))
          EXPECT_EQ(found->at(m + "/stderr"), "nan");
        else
          EXPECT_NEAR(std::stod(found->at(m + "/stderr")), e.stderr_, 1e-12) << key.second << " " << epoch << " " << m;
      }
    }
  }
  EXPECT_EQ(rows.size(), expected_rows);
}

// Runs fn() in a forked child, which exits with fn's result (99 when it throws); returns the child's pid (< 0: fork
// failed).
template <class Fn>
pid_t fork_running(Fn fn) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    int rc = 99;
    try {
      rc = fn();
    } catch (...) {
    }
    ::_exit(rc);
  }
  return pid;
}

// Waits for `pid` up to `seconds`; kills it (and fails) when it is still running then. Returns its wait status.
inline int wait_for(pid_t pid, int seconds) {
  int st = 0;
  for (int k = 0; k < seconds * 50; ++k) {
    const pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) return st;
    if (r < 0) {
      ADD_FAILURE() << "waitpid failed";
      return -1;
    }
    ::usleep(20000);
  }
  ADD_FAILURE() << "process " << pid << " still running after " << seconds << " s: killed";
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &st, 0);
  return -1;
}

// run_report with its stdout captured (and released whatever happens, so a failure message is not swallowed).
// Returns its exit code, or -1 with the exception's message in `error`.
template <class Report, class Options>
int report_quiet(Report report, const Options &o, std::string *error = nullptr) {
  ::testing::internal::CaptureStdout();
  int rc = -1;
  try {
    rc = report(o);
  } catch (const std::exception &e) {
    if (error)
      *error = e.what();
    else
      ADD_FAILURE() << "report failed: " << e.what();
  }
  ::testing::internal::GetCapturedStdout();
  return rc;
}

// A valid PNG of non-trivial size: the 8-byte signature, an IHDR chunk first, and more than 2 KB.
inline void check_png(const std::string &path) {
  ASSERT_TRUE(fs::exists(path)) << path;
  const std::string bytes = read(path);
  EXPECT_GT(bytes.size(), 2048u) << path;
  ASSERT_GE(bytes.size(), 16u) << path;
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << path;
  EXPECT_EQ(bytes.substr(12, 4), "IHDR") << path;
}

}  // namespace sweep_test
