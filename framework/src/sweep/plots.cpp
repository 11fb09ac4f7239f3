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

std::string plot_script(const std::string &env, const std::string &stem, const std::vector<std::string> &shown) {
  std::string gp = "# gnuplot script written by `aacher report`; edit and rerun here with: gnuplot " + stem + ".gp\n";
  // The legend sits under each panel, each sample before its name, as many to a row (at most 3) as fit a panel's
  // 500 px at about 7 px a character (gnuplot's own width estimate lets a long name run over the next sample or
  // off the picture); the margin grows with the rows.
  size_t longest = 0;
  for (const std::string &s : shown) longest = std::max(longest, s.size());
  const size_t key_cols = std::clamp<size_t>(440 / (7 * (longest + 6)), 1, 3);
  const size_t key_rows = (shown.size() + key_cols - 1) / key_cols;
  const std::string size = "1500," + std::to_string(390 + 20 * key_rows);
  gp += "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n  set terminal pngcairo size " + size +
        " noenhanced font 'sans,10'\n} else {\n  set terminal png size " + size + " noenhanced\n}\n";
  gp += "set output '" + stem + ".png'\n";
  gp += "set multiplot layout 1,3 title " + gp_quote(env + " (mean over seeds, band: min-max)") + "\n";
  gp += "set grid\nset key below horizontal reverse Left samplen 2 width -3 maxcols " + std::to_string(key_cols) +
        "\nset bmargin " + fixed(3.0 + 1.3 * double(key_rows), 1) +
        "\nset xlabel 'epoch' offset 0,0.5\nset style fill transparent solid 0.2 noborder\n";
  const int col[kMetricCount] = {2, 5, 8};
  for (int m = 0; m < kMetricCount; ++m) {
    gp += "set title " + gp_quote(std::string(kMetrics[m].title)) + "\nset ylabel " + gp_quote(kMetrics[m].column) +
          "\n";
    std::string plot = "plot ";
    for (size_t k = 0; k < shown.size(); ++k) {
      const std::string i = std::to_string(k), c = std::to_string(col[m]), lc = std::to_string(k + 1);
      plot += std::string(k ? ", \\\n     " : "") + "'" + stem + ".dat' index " + i + " using 1:" +
              std::to_string(col[m] + 1) + ":" + std::to_string(col[m] + 2) + " with filledcurves lc " + lc +
              " notitle, \\\n     '' index " + i + " using 1:" + c + " with linespoints lw 2 pt 7 ps 0.4 lc " + lc +
              " title " + gp_quote(shown[k]);
    }
    gp += plot + "\n";
  }
  return gp + "unset multiplot\nset output\n";
}

}  // namespace

void write_plots(const Table &t, const std::string &out_dir) {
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
  }
}

}  // namespace aacher::host
