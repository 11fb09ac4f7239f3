// `aacher report`'s plots: per env a gnuplot data file and script (kept, so a reader can edit and rerun them) and
// the PNG gnuplot draws from them: one panel per metric, a line per setting (mean over seeds), the min-max band.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "aacher/file_io.hpp"
#include "common/programs.hpp"
#include "common/text.hpp"
#include "sweep/report_data.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

// A file-name-safe form of an env label.
std::string file_label(const std::string &s) {
  std::string out;
  for (unsigned char c : s) out += std::isalnum(c) || c == '-' || c == '_' ? char(c) : '_';
  return out.empty() ? "env" : out;
}

// A gnuplot single-quoted string.
std::string gp_quote(const std::string &s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// Runs `gnuplot SCRIPT` in `dir` (the script names its files relative to it) and waits for it.
void run_gnuplot(const std::string &gnuplot, const std::string &dir, const std::string &script) {
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("cannot start gnuplot: fork: ") + std::strerror(errno));
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const char *argv[] = {gnuplot.c_str(), script.c_str(), nullptr};
    ::execv(argv[0], const_cast<char *const *>(argv));
    ::_exit(127);
  }
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0)
    if (errno != EINTR) throw std::runtime_error(std::string("waiting for gnuplot: ") + std::strerror(errno));
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0)
    throw std::runtime_error(
        "gnuplot failed on " + (fs::path(dir) / script).string() + " (" + exit_text(st) + "); its messages are above");
}

// The data of one env: per setting one block (gnuplot's index) of epoch, then mean min max of each metric.
std::string plot_data(const Table &t, const std::string &env, std::vector<std::string> &shown) {
  std::string dat =
      "# written by aacher report: per setting one block (gnuplot index) of\n"
      "# epoch, then mean min max of test/success_rate, test/reward, test/mean_Q\n";
  for (const std::string &setting : t.settings) {
    const auto g = t.groups.find({env, setting});
    if (g == t.groups.end()) continue;
    dat += (shown.empty() ? "" : "\n\n") + std::string("# setting ") + setting + "\n";
    for (const auto &[e, st] : g->second.epochs) {
      dat += std::to_string(e);
      for (const Stats &s : st)
        for (double v : {s.mean, s.min, s.max}) {
          dat += ' ';
          dat += std::isfinite(v) ? format_value(v) : std::string("NaN");
        }
      dat += "\n";
    }
    shown.push_back(setting);
  }
  return dat;
}

// The terminal, output and legend of a script of `panels` panels, each 500 px wide, for the settings `shown`.
std::string plot_setup(const std::string &title, const std::string &stem, const std::vector<std::string> &shown,
                       int panels) {
  std::string gp = "# gnuplot script written by `aacher report`; edit and rerun here with: gnuplot " + stem + ".gp\n";
  // The legend sits under each panel, each sample before its name, as many to a row (at most 3) as fit a panel's
  // 500 px at about 7 px a character (gnuplot's own width estimate lets a long name run over the next sample or
  // off the picture); the margin grows with the rows.
  size_t longest = 0;
  for (const std::string &s : shown) longest = std::max(longest, s.size());
  const size_t key_cols = std::clamp<size_t>(440 / (7 * (longest + 6)), 1, 3);
  const size_t key_rows = (shown.size() + key_cols - 1) / key_cols;
  const std::string size = std::to_string(500 * panels) + "," + std::to_string(390 + 20 * key_rows);
  gp += "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n  set terminal pngcairo size " + size +
        " noenhanced font 'sans,10'\n} else {\n  set terminal png size " + size + " noenhanced\n}\n";
  gp += "set output '" + stem + ".png'\n";
  gp += "set multiplot layout 1," + std::to_string(panels) + " title " + gp_quote(title) + "\n";
  gp += "set grid\nset key below horizontal reverse Left samplen 2 width -3 maxcols " + std::to_string(key_cols) +
        "\nset bmargin " + fixed(3.0 + 1.3 * double(key_rows), 1) +
        "\nset style fill transparent solid 0.2 noborder\n";
  return gp;
}

// One band (min-max, filled) and line (the mean) per setting, from blocks first.. of the data file: x in column 1,
// the mean, min and max in columns `col`, `col`+1, `col`+2.
std::string plot_lines(const std::string &stem, const std::vector<std::string> &shown, size_t first, int col) {
  std::string plot = "plot ";
  for (size_t k = 0; k < shown.size(); ++k) {
    const std::string i = std::to_string(first + k), c = std::to_string(col), lc = std::to_string(k + 1);
    plot += std::string(k ? ", \\\n     " : "") + "'" + stem + ".dat' index " + i + " using 1:" +
            std::to_string(col + 1) + ":" + std::to_string(col + 2) + " with filledcurves lc " + lc +
            " notitle, \\\n     '' index " + i + " using 1:" + c + " with linespoints lw 2 pt 7 ps 0.4 lc " + lc +
            " title " + gp_quote(shown[k]);
  }
  return plot + "\n";
}

std::string plot_script(const std::string &env, const std::string &stem, const std::vector<std::string> &shown) {
  std::string gp = plot_setup(env + " (mean over seeds, band: min-max)", stem, shown, 3) +
                   "set xlabel 'epoch' offset 0,0.5\n";
  const int col[kMetricCount] = {2, 5, 8};
  for (int m = 0; m < kMetricCount; ++m) {
    gp += "set title " + gp_quote(std::string(kMetrics[m].title)) + "\nset ylabel " + gp_quote(kMetrics[m].column) +
          "\n";
    gp += plot_lines(stem, shown, 0, col[m]);
  }
  return gp + "unset multiplot\nset output\n";
}

// The success plots' data of one env: per setting one block of training episodes, then mean min max of test
// success over the seeds (success_curve), then per setting one block of the same against minutes of time_s;
// `drawable`: whether both panels have a point (gnuplot fails on a panel without one).
std::string success_data(const Table &t, const std::string &env, std::vector<std::string> &shown, bool &drawable) {
  std::string dat =
      "# written by aacher report: per setting one block (gnuplot index) of training episodes, then mean min max\n"
      "# of test/success_rate over the seeds that ran that far (each seed's last test by then); then per setting\n"
      "# one block of the same against minutes\n";
  std::vector<const Group *> groups;
  for (const std::string &setting : t.settings)
    if (const auto g = t.groups.find({env, setting}); g != t.groups.end())
      groups.push_back(&g->second), shown.push_back(setting);
  drawable = true;
  for (std::map<long long, double> Run::*axis : {&Run::episodes, &Run::time_s}) {
    bool points = false;
    const double scale = axis == &Run::time_s ? 1.0 / 60 : 1.0;
    for (size_t k = 0; k < groups.size(); ++k) {
      dat += (axis == &Run::episodes && k == 0 ? "" : "\n\n") + std::string("# setting ") + shown[k] + "\n";
      for (const CurvePoint &p : success_curve(*groups[k], axis)) {
        dat += format_value(p.x * scale) + " " + format_value(p.success.mean) + " " + format_value(p.success.min) +
               " " + format_value(p.success.max) + "\n";
        points = true;
      }
    }
    drawable = drawable && points;
  }
  return dat;
}

std::string success_script(const std::string &env, const std::string &stem, const std::vector<std::string> &shown,
                           const std::string &time_label) {
  std::string gp = plot_setup(env + ": test success (mean over seeds, band: min-max)", stem, shown, 2) +
                   "set ylabel 'test/success_rate'\nset yrange [0:1]\n";
  gp += "set title 'against training episodes'\nset xlabel 'training episodes (train/episode)' offset 0,0.5\n" +
        plot_lines(stem, shown, 0, 2);
  gp += "set title " + gp_quote("against " + time_label) + "\nset xlabel " + gp_quote(time_label + ", minutes") +
        " offset 0,0.5\n" + plot_lines(stem, shown, shown.size(), 2);
  return gp + "unset multiplot\nset output\n";
}

}  // namespace

void write_plots(const Table &t, const std::string &out_dir, const std::string &time_label) {
  const std::string gnuplot = find_in_path("gnuplot");
  if (gnuplot.empty())
    throw std::runtime_error(
        "gnuplot is not installed (not found on PATH): install the Debian package gnuplot-nox "
        "(scripts/install-deps.sh does), or pass --no-plots; summary.csv and summary.md are written");
  for (const std::string &env : t.envs) {
    const std::string stem = "plot_" + file_label(env);
    std::vector<std::string> shown;
    const std::string dat = plot_data(t, env, shown);
    write_file_atomic((fs::path(out_dir) / (stem + ".dat")).string(), dat);
    write_file_atomic((fs::path(out_dir) / (stem + ".gp")).string(), plot_script(env, stem, shown));
    run_gnuplot(gnuplot, out_dir, stem + ".gp");
    std::printf("report: %s\n", (fs::path(out_dir) / (stem + ".png")).c_str());
    const std::string success = stem + "_success";
    std::vector<std::string> settings;
    bool drawable = false;
    const std::string success_dat = success_data(t, env, settings, drawable);
    if (!drawable) {
      std::printf("report: no %s.png: the runs of %s have no train/episode or no time/total_s\n", success.c_str(),
                  env.c_str());
      continue;
    }
    write_file_atomic((fs::path(out_dir) / (success + ".dat")).string(), success_dat);
    write_file_atomic((fs::path(out_dir) / (success + ".gp")).string(),
                      success_script(env, success, settings, time_label));
    run_gnuplot(gnuplot, out_dir, success + ".gp");
    std::printf("report: %s\n", (fs::path(out_dir) / (success + ".png")).c_str());
  }
}

}  // namespace aacher::host
