// The `aacher` binary: exit codes and messages, run as a user would (popen).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "run_command.hpp"

using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

// Runs `aacher ARGS` with AACHER_PLUGIN_PATH set to `plugin_path`; stderr is merged into out unless with_stderr is false.
CliRun aacher(const std::string &args, const std::string &plugin_path = FW_GOOD, bool with_stderr = true) {
  const std::string cmd = "AACHER_PLUGIN_PATH='" + plugin_path + "' '" FW_AACHER_BIN "' " + args +
                          (with_stderr ? " 2>&1" : " 2>/dev/null");
  return run_command(cmd);
}

std::string write_file(const std::string &name, const std::string &text) {
  fs::create_directories(FW_TMP_DIR);
  const std::string path = std::string(FW_TMP_DIR) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(Cli, VersionHelpAndUsageErrors) {
  CliRun r = aacher("--version");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("plugin ABI 1.2.0"));
  EXPECT_EQ(aacher("").code, 2);                // a subcommand is required
  EXPECT_EQ(aacher("frobnicate").code, 2);
  EXPECT_EQ(aacher("train --threads 0 x.yaml").code, 2);
  EXPECT_EQ(aacher("eval x.yaml").code, 2);     // --checkpoint is required
  EXPECT_EQ(aacher("train --help").code, 0);
}

TEST(Cli, PluginsJsonListsLoadedAndRefused) {
  const std::string path = std::string(FW_GOOD) + ":" + FW_WRONG_ABI + ":" + FW_NO_ENTRY;
  const CliRun r = aacher("plugins --json", path, false);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);  // stdout is JSON only; warnings go to stderr
  const auto &libs = j.at("libraries");
  ASSERT_GE(libs.size(), 3u);
  EXPECT_EQ(libs[0].at("path"), FW_GOOD);
  EXPECT_EQ(libs[0].at("status"), "loaded");
  const auto &env = libs[0].at("descriptors")[0];
  EXPECT_EQ(env.at("id"), "TestGoal");
  EXPECT_EQ(env.at("kind"), "env");
  EXPECT_EQ(env.at("interface"), "aacher.env/1");
  EXPECT_EQ(env.at("version"), "1.2.3");
  EXPECT_EQ(env.at("params")[0].at("key"), "max_steps");
  EXPECT_EQ(env.at("params")[0].at("default"), 20);
  EXPECT_EQ(env.at("params")[0].at("max"), 1000.0);
  EXPECT_EQ(env.at("params")[2].at("choices"), nlohmann::json({"sparse", "dense"}));
  EXPECT_EQ(libs[1].at("status"), "refused");
  EXPECT_THAT(libs[1].at("reason").template get<std::string>(), HasSubstr("99.0.0"));
  EXPECT_EQ(libs[2].at("status"), "refused");
  EXPECT_THAT(libs[2].at("reason").template get<std::string>(), HasSubstr("aacher_plugin_entry"));
  // And the refusal is a warning naming the file.
  EXPECT_THAT(aacher("plugins --json", path).out, HasSubstr(std::string("plugin ") + FW_WRONG_ABI + " refused: built against AACHER ABI 99.0.0"));
}

TEST(Cli, PluginsText) {
  const CliRun r = aacher("plugins", FW_GOOD);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr(std::string(FW_GOOD) + ": loaded (ABI 1.2.0)"));
  EXPECT_THAT(r.out, HasSubstr("env TestGoal 1.2.3: test fixture"));
  EXPECT_THAT(r.out, HasSubstr("reward_type"));
  EXPECT_THAT(r.out, HasSubstr("one of: sparse, dense"));
}

TEST(Cli, CheckPluginPassesGoodAndFailsBrokenWithReason) {
  CliRun r = aacher(std::string("check-plugin ") + FW_GOOD);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("PASS load\n"));
  EXPECT_THAT(r.out, HasSubstr("PASS TestGoal/determinism\n"));
  EXPECT_THAT(r.out, HasSubstr("PASS TestGoal/reward_matches_compute_reward\n"));
  EXPECT_THAT(r.out, HasSubstr("PASS TestGoal/reward_outlives_env\n"));
  for (const char *check : {"setup", "act", "store_episodes", "train", "save_load", "load_refuses_foreign_file",
                            "create_destroy_x50"})
    EXPECT_THAT(r.out, HasSubstr(std::string("PASS TestAgent/") + check + "\n"));
  EXPECT_THAT(r.out, Not(HasSubstr("FAIL")));

  r = aacher(std::string("check-plugin ") + FW_BROKEN);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenReward/reward_matches_compute_reward: episode 0 step 1: step() reward"));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenReward/determinism\n"));
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenSeed/determinism: two episodes from reset(seed="));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenSeed/reward_matches_compute_reward\n"));

  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenLimit/time_limit: step 10 (= max_episode_steps) did not set truncated"));
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenLimit/step_after_end_refused: step() after the episode ended (step 10) returned AACHER_OK"));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenLimit/determinism\n"));
  // Within 1e-5 of compute_reward is not enough: equal after rounding to float.
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenRounding/reward_matches_compute_reward: episode 0 step "));
  EXPECT_THAT(r.out, HasSubstr("they must be equal after rounding to float, with no tolerance"));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenLoad/save_load\n"));
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenLoad/load_refuses_foreign_file: load() of a file that no agent wrote "
                               "returned AACHER_OK"));
  EXPECT_THAT(r.out, HasSubstr("FAILED: 7 of "));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenSeed/time_limit\n"));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenSeed/step_after_end_refused\n"));

  // A crash is a FAIL line, and the descriptors after it are still checked.
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenCrash/reset_writes_observations\n"));
  EXPECT_THAT(r.out, HasSubstr("FAIL BrokenCrash/no_crash: the plugin crashed (signal 6, Aborted) after 'BrokenCrash/reset_writes_observations'"));
  EXPECT_THAT(r.out, HasSubstr("PASS BrokenLimit/create\n"));

  r = aacher(std::string("check-plugin --id BrokenSeed ") + FW_BROKEN);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, Not(HasSubstr("BrokenReward/")));

  r = aacher(std::string("check-plugin ") + FW_WRONG_ABI);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.out, HasSubstr("FAIL load: "));
  EXPECT_THAT(r.out, HasSubstr("99.0.0"));

  EXPECT_EQ(aacher("check-plugin /no/such.so").code, 2);
}

// --set KEY=VALUE reaches create() of the checked descriptors; a key none of them has, or a value out of range,
// is a usage error before anything runs.
TEST(Cli, CheckPluginTakesSettings) {
  CliRun r = aacher(std::string("check-plugin --id TestGoal --set max_steps=3 --set fail_reset=true ") + FW_GOOD);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("FAIL TestGoal/reset_writes_observations: reset() failed: TestGoal: reset failed on "
                               "purpose (fail_reset: true)"));
  r = aacher(std::string("check-plugin --set max_steps=3 --set lr=0.5 ") + FW_GOOD);  // one key per descriptor
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("PASS TestGoal/time_limit\n"));
  r = aacher(std::string("check-plugin --set max_step=3 ") + FW_GOOD);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--set max_step: no checked descriptor has the setting 'max_step' (did you mean "
                               "'max_steps'?)"));
  r = aacher(std::string("check-plugin --set max_steps=0 ") + FW_GOOD);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--set max_steps: value 0 is out of range: allowed [1, 1000]"));
  EXPECT_EQ(aacher(std::string("check-plugin --set env.max_steps=3 ") + FW_GOOD).code, 2);
}

// A folder: every .so in it is checked; one that is no plugin is skipped, saying why.
TEST(Cli, CheckPluginScansAFolder) {
  const std::string dir = std::string(FW_TMP_DIR) + "/check_folder";
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(FW_GOOD, dir + "/good.so");
  fs::copy_file(FW_NO_ENTRY, dir + "/helper.so");
  CliRun r = aacher("check-plugin " + dir);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("== " + dir + "/good.so\nPASS load\n"));
  EXPECT_THAT(r.out, HasSubstr("PASS TestAgent/save_load\n"));
  EXPECT_THAT(r.out, HasSubstr("== " + dir + "/helper.so\nSKIP load: " + dir +
                               "/helper.so is not an AACHER plugin: no exported symbol 'aacher_plugin_entry'"));
  fs::copy_file(FW_WRONG_ABI, dir + "/old.so");  // a plugin that is refused still fails
  r = aacher("check-plugin " + dir);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("== " + dir + "/old.so\nFAIL load: "));
  EXPECT_EQ(aacher("check-plugin --id TestGoal " + dir).code, 2);
}

// The real agents pass every agent check with their defaults.
TEST(Cli, CheckPluginPassesTheAgentPlugins) {
  for (const char *so : {FW_DDPG_HER, FW_AACHER_AGENT}) {
    const CliRun r = aacher(std::string("check-plugin ") + so);
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_THAT(r.out, HasSubstr("/save_load\n"));
    EXPECT_THAT(r.out, Not(HasSubstr("FAIL")));
  }
}

// Descriptors of an interface the host does not implement are skipped with a warning naming the file and the id;
// check-plugin fails them.
TEST(Cli, OtherInterfacesAreSkippedNamingFileAndId) {
  CliRun r = aacher("plugins", FW_OTHER_INTERFACE);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr(std::string("plugin ") + FW_OTHER_INTERFACE + ": skipped descriptor 'FutureEnv' (env) "
                               "has interface 'aacher.env/2', which this host does not implement"));
  EXPECT_THAT(r.out, HasSubstr("skipped descriptor 'Mislabelled' (env) has interface 'aacher.agent/1'"));
  EXPECT_THAT(r.out, HasSubstr("env PlainEnv 1.0.0"));
  r = aacher(std::string("check-plugin ") + FW_OTHER_INTERFACE);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("FAIL descriptors: descriptor 'FutureEnv' (env) has interface 'aacher.env/2'"));
}

TEST(Cli, TrainConfigErrorsExitTwoWithOneLine) {
  const std::string cfg = write_file("cli_bad.yaml", "env:\n  id: TestGoal\nagent:\n  id: TestAgent\n  actrs: 2\n");
  CliRun r = aacher("train " + cfg);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("aacher: error: " + cfg + ":5: agent.actrs: unknown key 'actrs'"));
  r = aacher("train " + cfg + " --set agent.actors=x");
  EXPECT_EQ(r.code, 2);
  const std::string good = write_file("cli_good.yaml", "env:\n  id: TestGoal\nagent:\n  id: TestAgent\n");
  r = aacher("train " + good + " --set agent.actors=0");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("aacher: error: --set agent.actors: value 0 is out of range: allowed [1, 64]"));
  r = aacher("train --set agent.actors=0 " + good);  // CONFIG after a --set is still the positional
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("aacher: error: --set agent.actors: value 0 is out of range"));
  r = aacher("train /no/such/config.yaml");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("cannot open the config file"));
  r = aacher("train --resume /no/such/run");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("no such run folder"));
  r = aacher("eval " + cfg + " --checkpoint x");
  EXPECT_EQ(r.code, 2);
}

TEST(Cli, TrainRuntimeFailureCarriesPluginMessage) {
  const std::string good = write_file("cli_fail.yaml", "env:\n  id: TestGoal\n  fail_create: true\nagent:\n  id: TestAgent\n");
  const std::string run_dir = std::string(FW_TMP_DIR) + "/cli_fail_run";
  const CliRun r = aacher("train " + good + " --run-dir " + run_dir + " --set train.epochs=1");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("TestGoal: create failed on purpose (fail_create: true)"));
}

// An id offered by two plugins: `train` refuses (exit 2) naming both files, `plugins` says so too.
TEST(Cli, IdOfferedTwiceIsRefusedWithoutPlugin) {
  const std::string both = std::string(FW_GOOD) + ":" + FW_GOOD_COPY;
  const std::string cfg = write_file("cli_twice.yaml", "env:\n  id: TestGoal\nagent:\n  id: TestAgent\n  plugin: test_good\n");
  CliRun r = aacher("train " + cfg + " --run-dir " + FW_TMP_DIR + "/cli_twice_run", both);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("env.id: env id 'TestGoal' is offered by 2 plugins:\n  test_good (" + std::string(FW_GOOD) +
                               ")\n  test_good_copy (" + FW_GOOD_COPY + ")\nadd 'plugin: <name>' to the env section"));
  r = aacher("plugins", both);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("also offered by " + std::string(FW_GOOD_COPY) +
                               ": a config using TestGoal must name its plugin (plugin: test_good)"));
}
