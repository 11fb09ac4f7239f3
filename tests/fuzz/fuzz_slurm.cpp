// libFuzzer target: the Slurm batch script generator of `aacher sweep --slurm` (framework/src/sweep/slurm.cpp). The
// input is a byte of flags (--requeue, --jobs, the MPI ranks, which runs), then up to 14 fields separated by NUL
// bytes: the sweep file, its name, out_dir, a base config and its folder name, a setting name, one override key
// and value, --partition, --time, two --sbatch-arg values, the working directory and the binary. Either the
// generator refuses the input with a ConfigError, or the script has the structure slurm_script_check.hpp checks:
// exactly the expected #SBATCH options as sbatch reads them, the template's lines, every run's folder and
// arguments reading back as bash reads them. Anything else is a finding.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/config_error.hpp"
#include "slurm_script_check.hpp"
#include "sweep/slurm.hpp"

using namespace aacher::host;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 1 || size > 16 * 1024) return -1;
  const unsigned flags = data[0];
  const std::string text(reinterpret_cast<const char *>(data) + 1, size - 1);
  std::vector<std::string> f;
  for (size_t start = 0;;) {
    const size_t nul = text.find('\0', start);
    f.push_back(text.substr(start, nul == std::string::npos ? std::string::npos : nul - start));
    if (nul == std::string::npos) break;
    start = nul + 1;
  }
  f.resize(14);
  SweepPlan plan;
  plan.file = f[0];
  plan.name = f[1];
  plan.out_dir = f[2];
  for (long long seed : {1LL, 2LL}) {
    SweepRun r;
    r.base = f[3];
    r.base_stem = f[4];
    r.setting = f[5];
    r.seed = seed;
    r.dir = (std::filesystem::path(plan.out_dir) / r.base_stem / r.setting / ("seed_" + std::to_string(seed))).string();
    if (!f[6].empty() || !f[7].empty()) r.overrides.push_back({f[6], f[7]});
    r.ranks = seed == 2 && (flags & 4) ? 3 : 1;
    plan.runs.push_back(r);
  }
  SlurmOptions o;
  o.enabled = true;
  o.partition = f[8];
  o.time = f[9];
  o.cpus_per_run = 1 + int(flags >> 5);
  for (size_t k : {10, 11})
    if (!f[k].empty()) o.sbatch_args.push_back(f[k]);
  o.requeue = flags & 1;
  o.max_running = (flags & 2) ? 2 : 0;
  const std::vector<size_t> indices = (flags & 8) ? std::vector<size_t>{1} : std::vector<size_t>{0, 1};
  std::string script;
  try {
    script = batch_script(plan, o, f[13], indices, f[12]);
  } catch (const ConfigError &) {
    return 0;
  }
  const std::string why = slurm_check::check_batch_script(script, plan, o, f[13], indices, f[12]);
  if (!why.empty()) {
    std::fprintf(stderr, "fuzz_slurm: %s\n--- script:\n%s\n", why.c_str(), script.c_str());
    std::abort();
  }
  return 0;
}
