// The structure every batch script of `aacher sweep --slurm` must have, whatever names and paths went into it (the
// sweep tests and the fuzz target fuzz_slurm check it): right after "#!/bin/bash" exactly the expected #SBATCH
// options, read as sbatch reads them (quotes, backslash escapes, a # that starts a comment); no other line that
// sbatch would read as options; the template's fixed number of lines; and each run's folder and arguments, and the
// binary, reading back, as bash reads a line of quoted words, to what the plan says.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "sweep/sweep.hpp"

namespace slurm_check {

using aacher::host::SlurmOptions;
using aacher::host::SweepPlan;

// sbatch's reading of the text after "#SBATCH" (its _get_argument): words split at unquoted blanks, '...' and
// "..." quoting, a backslash taking the next character as it is, an unquoted # ending the line. Older sbatch ends
// the line at a # inside quotes too: with `hash_in_quotes_ends` it reads that way. False on an unmatched quote.
inline bool sbatch_words(const std::string &text, bool hash_in_quotes_ends, std::vector<std::string> &out) {
  size_t p = 0;
  while (true) {
    while (p < text.size() && std::isspace(static_cast<unsigned char>(text[p]))) ++p;
    if (p >= text.size()) return true;
    std::string word;
    bool quoted = false, escape = false, any = false, comment = false;
    char q = 0;
    for (; p < text.size() && (quoted || !std::isspace(static_cast<unsigned char>(text[p]))); ++p) {
      const char c = text[p];
      if (escape) {
        escape = false;
      } else if (c == '\\') {
        escape = true;
        continue;
      } else if (c == '#' && (!quoted || hash_in_quotes_ends)) {
        comment = true;
        break;
      } else if (quoted && c == q) {
        quoted = false;
        any = true;
        continue;
      } else if (!quoted && (c == '"' || c == '\'')) {
        quoted = true;
        q = c;
        continue;
      }
      word += c;
      any = true;
    }
    if (quoted && !comment) return false;
    if (any || !word.empty()) out.push_back(word);
    if (comment) return true;
  }
}

// bash's reading of a line of words as shell_line() writes them: plain words of safe characters, '...' parts
// and \x escapes, joined by single spaces. False when any other shell syntax appears.
inline bool shell_words(const std::string &line, std::vector<std::string> &out) {
  static const char *const plain = "-_./=+:,@%";
  size_t p = 0;
  while (p < line.size()) {
    std::string word;
    bool any = false;
    while (p < line.size() && line[p] != ' ') {
      const char c = line[p];
      if (c == '\'') {
        const size_t end = line.find('\'', p + 1);
        if (end == std::string::npos) return false;
        word += line.substr(p + 1, end - p - 1);
        p = end + 1;
      } else if (c == '\\' && p + 1 < line.size()) {
        word += line[p + 1];
        p += 2;
      } else if (std::isalnum(static_cast<unsigned char>(c)) || std::strchr(plain, c)) {
        word += c;
        ++p;
      } else {
        return false;
      }
      any = true;
    }
    if (!any) return false;  // two spaces, or a space at an end
    out.push_back(word);
    if (p < line.size()) ++p;
    if (p == line.size() && line.back() == ' ') return false;
  }
  return true;
}

// The #SBATCH options the script must give, in order, as sbatch's argv: the fixed ones, then one or two words per
// --sbatch-arg (--name[=VALUE], or -X [VALUE]).
inline std::vector<std::string> expected_sbatch_argv(const SweepPlan &plan, const SlurmOptions &s,
                                                     const std::vector<size_t> &indices, const std::string &cwd) {
  int ranks = 1;
  for (size_t k : indices) ranks = std::max(ranks, plan.runs[k].ranks);
  std::string name = "aacher-" + plan.name;
  for (char &c : name)
    if (std::isspace(static_cast<unsigned char>(c))) c = '_';
  std::string array;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!array.empty()) array += ',';
    array += std::to_string(indices[i]);
    if (j > i) array.append("-").append(std::to_string(indices[j]));
    i = j + 1;
  }
  if (s.max_running > 0) array += "%" + std::to_string(s.max_running);
  std::string log = (std::filesystem::absolute(plan.out_dir) / "slurm").lexically_normal().string(), pattern;
  for (char c : log) pattern += c == '%' ? std::string("%%") : std::string(1, c);
  std::vector<std::string> argv = {"--job-name=" + name,
                                   "--array=" + array,
                                   "--ntasks=" + std::to_string(ranks),
                                   "--cpus-per-task=" + std::to_string(s.cpus_per_run),
                                   "--chdir=" + cwd,
                                   "--output=" + pattern + "/%A_%a.out",
                                   "--open-mode=append",
                                   s.requeue ? "--requeue" : "--no-requeue"};
  if (!s.partition.empty()) argv.push_back("--partition=" + s.partition);
  if (!s.time.empty()) argv.push_back("--time=" + s.time);
  for (const std::string &a : s.sbatch_args) {
    if (a.rfind("--", 0) == 0) {
      argv.push_back(a);
    } else {
      argv.push_back(a.substr(0, 2));
      if (a.size() > 2) argv.push_back(a.substr(a[2] == ' ' ? 3 : 2));
    }
  }
  return argv;
}

// "" when `script` has the structure above for these inputs, else what is wrong.
inline std::string check_batch_script(const std::string &script, const SweepPlan &plan, const SlurmOptions &s,
                                      const std::string &binary, const std::vector<size_t> &indices,
                                      const std::string &cwd) {
  std::vector<std::string> lines;
  {
    std::istringstream in(script);
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  if (script.empty() || script.back() != '\n') return "the script does not end with a newline";
  if (lines.empty() || lines[0] != "#!/bin/bash") return "the first line is not #!/bin/bash";
  size_t at = 1;
  std::vector<std::string> argv;
  for (; at < lines.size() && lines[at].rfind("#SBATCH", 0) == 0; ++at) {
    const std::string rest = lines[at].substr(7);
    if (rest.empty() || rest[0] != ' ') return "line " + std::to_string(at + 1) + " is not '#SBATCH OPTION'";
    std::vector<std::string> now, old;
    if (!sbatch_words(rest, false, now) || !sbatch_words(rest, true, old))
      return "line " + std::to_string(at + 1) + " has an unmatched quote: " + lines[at];
    if (now != old) return "line " + std::to_string(at + 1) + " reads otherwise in older sbatch: " + lines[at];
    if (now.empty() || now.size() > 2) return "line " + std::to_string(at + 1) + " is not one option: " + lines[at];
    argv.insert(argv.end(), now.begin(), now.end());
  }
  const size_t sbatch_lines = at - 1;
  const std::vector<std::string> want = expected_sbatch_argv(plan, s, indices, cwd);
  if (argv != want) {
    std::string got, expected;
    for (const auto &a : argv) got += " [" + a + "]";
    for (const auto &a : want) expected += " [" + a + "]";
    return "the #SBATCH options are" + got + ", expected" + expected;
  }
  for (size_t k = at; k < lines.size(); ++k)
    if (lines[k].rfind("#SBATCH", 0) == 0 || lines[k].rfind("#SLURM", 0) == 0)
      return "line " + std::to_string(k + 1) + " outside the option block reads as sbatch options: " + lines[k];
  // The template: 4 comment lines, set/aacher/ranks, the case with 2 lines per run, its default and esac, and 8
  // fixed lines after it.
  const size_t want_lines = 1 + sbatch_lines + 4 + 3 + 1 + 2 * indices.size() + 2 + 8;
  if (lines.size() != want_lines)
    return std::to_string(lines.size()) + " lines, the template has " + std::to_string(want_lines);
  for (size_t k = at; k < at + 4; ++k)
    if (lines[k].rfind("# ", 0) != 0) return "line " + std::to_string(k + 1) + " is not a comment: " + lines[k];
  at += 4;
  std::vector<std::string> words;
  if (lines[at] != "set -eu" || lines[at + 1].rfind("aacher=", 0) != 0 ||
      !shell_words(lines[at + 1].substr(7), words) || words != std::vector<std::string>{binary})
    return "the binary's line does not read back to it: " + lines[at + 1];
  at += 4;  // set, aacher, ranks, case
  for (size_t k : indices) {
    const aacher::host::SweepRun &r = plan.runs[k];
    const std::string head = "  " + std::to_string(k) + ") dir=";
    std::string first = lines[at], second = lines[at + 1];
    at += 2;
    const std::string ranks = r.ranks > 1 ? " ranks=" + std::to_string(r.ranks) : "";
    if (first.rfind(head, 0) != 0 || first.size() < head.size() + ranks.size() ||
        first.compare(first.size() - ranks.size(), ranks.size(), ranks) != 0)
      return "run " + std::to_string(k) + ": its case line is " + first;
    words.clear();
    if (!shell_words(first.substr(head.size(), first.size() - head.size() - ranks.size()), words) ||
        words != std::vector<std::string>{r.dir})
      return "run " + std::to_string(k) + ": its folder does not read back: " + first;
    const std::string open = "     start=(", close = ") ;;";
    if (second.rfind(open, 0) != 0 || second.size() < open.size() + close.size() ||
        second.compare(second.size() - close.size(), close.size(), close) != 0)
      return "run " + std::to_string(k) + ": its command line is " + second;
    words.clear();
    if (!shell_words(second.substr(open.size(), second.size() - open.size() - close.size()), words) ||
        words != aacher::host::train_args(r, aacher::host::RunState::start))
      return "run " + std::to_string(k) + ": its arguments do not read back: " + second;
  }
  return "";
}

}  // namespace slurm_check
