// Config resolution and its error messages (framework/src/config.*).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "aacher/plugin.hpp"
#include "config/config.hpp"
#include "plugins/plugin_host.hpp"

using namespace aacher::host;
using ::testing::HasSubstr;
using ::testing::StartsWith;

namespace {

// The train schema used by these tests (the real one is the loop's train_params()).
const std::vector<aacher_param> &train_schema() {
  using namespace aacher::sdk;
  static const std::vector<aacher_param> p = {
      param_int("epochs", 25, 1, 1000, "epochs"),
      param_int("cycles", 15, 1, 1000, "cycles"),
  };
  return p;
}

// Returns the ConfigError message of resolving `text` with `sets` (fails the test when it resolves).
std::string error_of(PluginHost &ph, const std::string &text, const std::vector<std::string> &sets = {}) {
  try {
    resolve_config({text, "exp.yaml", "runs/exp", ""}, sets, ph, train_schema());
  } catch (const ConfigError &e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return "";
}

class Config : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(ph.load_file(FW_GOOD).loaded); }
  PluginHost ph;
  const std::string base = "seed: 3\nenv:\n  id: TestGoal\nagent:\n  id: TestAgent\n";
};

}  // namespace

TEST(ConfigUnit, EditDistanceAndClosest) {
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(closest_match("actrs", {"critics", "actors", "gamma"}), "actors");
  EXPECT_EQ(closest_match("pointmas", {"PointMass", "FetchPush"}), "PointMass");
  EXPECT_EQ(closest_match("zzzzzzzz", {"actors", "gamma"}), "");
}

TEST(ConfigUnit, SettingsStoreOwnsItsValuesThroughCopiesAndMoves) {
  const double list[] = {1.5, 2.5};
  SettingsStore a;
  aacher_value v{};
  v.type = AACHER_PARAM_STRING;
  v.s = "a string long enough to live on the heap, not in the small-string buffer";
  a.add("name", v);
  v = aacher_value{};
  v.type = AACHER_PARAM_FLOAT_LIST;
  v.list = list;
  v.list_len = 2;
  a.add("list", v);
  SettingsStore b = a;  // copy
  SettingsStore c = std::move(a);
  SettingsStore d;
  d = b;
  for (const SettingsStore *s : {&b, &c, &d}) {
    ASSERT_EQ(s->view()->count, 2u);
    EXPECT_STREQ(s->view()->items[0].key, "name");
    EXPECT_STREQ(s->find("name")->s, "a string long enough to live on the heap, not in the small-string buffer");
    EXPECT_NE(s->find("list")->list, list);  // its own copy
    EXPECT_DOUBLE_EQ(s->find("list")->list[1], 2.5);
  }
  EXPECT_NE(b.find("name")->s, d.find("name")->s);
}

TEST(ConfigUnit, ParseOverride) {
  Override o = parse_override("agent.actors=10");
  EXPECT_EQ(o.section, "agent");
  EXPECT_EQ(o.key, "actors");
  EXPECT_EQ(o.value.as<int>(), 10);
  o = parse_override("env.start=[0.1, 0.2]");
  ASSERT_TRUE(o.value.IsSequence());
  EXPECT_EQ(o.value.size(), 2u);
  o = parse_override("seed=4");
  EXPECT_EQ(o.section, "");
  EXPECT_EQ(o.key, "seed");
  for (const char *bad : {"agent.actors", "=3", "a.b.c=1", ".x=1", "agent.=1"}) {
    try {
      parse_override(bad);
      ADD_FAILURE() << bad;
    } catch (const ConfigError &e) {
      EXPECT_THAT(e.what(), HasSubstr("expected section.key=value")) << bad;
    }
  }
}

TEST_F(Config, DefaultsAreFilledInAndResolvedYamlReadsBack) {
  const ResolvedConfig rc = resolve_config({base, "exp.yaml", "runs/exp", ""}, {}, ph, train_schema());
  EXPECT_EQ(rc.seed, 3u);
  EXPECT_EQ(rc.run_dir, "runs/exp");
  EXPECT_EQ(rc.env.id, "TestGoal");
  ASSERT_EQ(rc.env.settings.size(), 6u);
  EXPECT_EQ(rc.env.settings.find("max_steps")->i, 20);
  EXPECT_DOUBLE_EQ(rc.env.settings.find("threshold")->f, 0.05);
  EXPECT_STREQ(rc.env.settings.find("reward_type")->s, "sparse");
  EXPECT_EQ(rc.env.settings.find("start")->list_len, 2u);
  EXPECT_EQ(rc.agent.settings.find("actors")->i, 1);
  EXPECT_EQ(rc.train.find("epochs")->i, 25);
  // Schema order, as create() expects.
  EXPECT_STREQ(rc.env.settings.view()->items[0].key, "max_steps");
  EXPECT_THAT(rc.yaml, HasSubstr("threshold: 0.05\n"));
  EXPECT_THAT(rc.yaml, HasSubstr("start: [0.0, 0.0]"));
  EXPECT_THAT(rc.yaml, HasSubstr("epochs: 25"));
  // Strings that look like other things stay strings.
  const ResolvedConfig odd = resolve_config({base + "  note: \"null\"\n", "e", "r", ""}, {"agent.lr=1e-4"}, ph, train_schema());
  EXPECT_STREQ(odd.agent.settings.find("note")->s, "null");
  EXPECT_DOUBLE_EQ(odd.agent.settings.find("lr")->f, 1e-4);
  EXPECT_EQ(resolve_config({odd.yaml, "e", "r", ""}, {}, ph, train_schema()).yaml, odd.yaml);
  // The resolved text resolves to itself.
  const ResolvedConfig again = resolve_config({rc.yaml, "config.yaml", "other", ""}, {}, ph, train_schema());
  EXPECT_EQ(again.yaml, rc.yaml);
}

TEST_F(Config, OverridesApplyBeforeValidation) {
  const ResolvedConfig rc =
      resolve_config({base + "train:\n  epochs: 2\n", "exp.yaml", "runs/exp", ""},
                     {"agent.actors=10", "train.epochs=3", "env.reward_type=dense", "env.start=[0.5, -0.25]",
                      "env.threshold=1", "seed=9", "run_dir=out/x"},
                     ph, train_schema());
  EXPECT_EQ(rc.agent.settings.find("actors")->i, 10);
  EXPECT_EQ(rc.train.find("epochs")->i, 3);
  EXPECT_STREQ(rc.env.settings.find("reward_type")->s, "dense");
  EXPECT_DOUBLE_EQ(rc.env.settings.find("start")->list[1], -0.25);
  EXPECT_DOUBLE_EQ(rc.env.settings.find("threshold")->f, 1.0);  // an int is a fine float
  EXPECT_EQ(rc.seed, 9u);
  EXPECT_EQ(rc.run_dir, "out/x");
  EXPECT_THAT(rc.yaml, HasSubstr("threshold: 1.0\n"));
  EXPECT_THAT(rc.yaml, HasSubstr("actors: 10\n"));
}

TEST_F(Config, UnknownKeyNamesFileLineKeyAndClosest) {
  EXPECT_EQ(error_of(ph, base + "  actrs: 3\n"),
            "exp.yaml:6: agent.actrs: unknown key 'actrs' for agent 'TestAgent' (did you mean 'actors'?)");
  EXPECT_EQ(error_of(ph, base + "  qqqqqqqqq: 3\n"),
            "exp.yaml:6: agent.qqqqqqqqq: unknown key 'qqqqqqqqq' for agent 'TestAgent'; known keys: actors, lr, note");
  EXPECT_EQ(error_of(ph, base, {"agent.actrs=3"}),
            "--set agent.actrs: unknown key 'actrs' for agent 'TestAgent' (did you mean 'actors'?)");
  EXPECT_EQ(error_of(ph, base + "train:\n  epoch: 3\n"),
            "exp.yaml:7: train.epoch: unknown key 'epoch' for the train section (did you mean 'epochs'?)");
}

TEST_F(Config, WrongTypeNamesExpectedTypeAndGivenValue) {
  EXPECT_EQ(error_of(ph, base + "  actors: many\n"),
            "exp.yaml:6: agent.actors: expected an int (a whole number), got 'many'");
  EXPECT_EQ(error_of(ph, base + "  actors: 1.5\n"), "exp.yaml:6: agent.actors: expected an int (a whole number), got '1.5'");
  EXPECT_EQ(error_of(ph, base + "  actors: \"3\"\n"),
            "exp.yaml:6: agent.actors: expected an int (a whole number), got the quoted string \"3\"");
  EXPECT_EQ(error_of(ph, base + "  actors: [1, 2]\n"), "exp.yaml:6: agent.actors: expected an int (a whole number), got a list");
  EXPECT_EQ(error_of(ph, base + "  lr: fast\n"), "exp.yaml:6: agent.lr: expected a float (a number), got 'fast'");
  EXPECT_EQ(error_of(ph, base, {"env.fail_reset=maybe"}),
            "--set env.fail_reset: expected a bool (true/false), got 'maybe'");
  EXPECT_EQ(error_of(ph, base, {"env.start=0.5"}),
            "--set env.start: expected a float list like [0.5, 1.0], got '0.5'");
  EXPECT_EQ(error_of(ph, base, {"env.start=[0.5, x]"}), "--set env.start: element 1: expected a number, got 'x'");
  EXPECT_EQ(error_of(ph, base + "  note: [a]\n"), "exp.yaml:6: agent.note: expected a string, got a list");
  // An integral float is a fine int.
  EXPECT_NO_THROW(resolve_config({base + "  actors: 2.0\n", "e", "r", ""}, {}, ph, train_schema()));
}

TEST_F(Config, OutOfRangeAndBadChoice) {
  EXPECT_EQ(error_of(ph, base + "  actors: 0\n"), "exp.yaml:6: agent.actors: value 0 is out of range: allowed [1, 64]");
  EXPECT_EQ(error_of(ph, base, {"agent.lr=2.5"}), "--set agent.lr: value 2.5 is out of range: allowed [0, 1]");
  EXPECT_EQ(error_of(ph, base, {"env.start=[0.5, 3]"}),
            "--set env.start: element 1: value 3 is out of range: allowed [-1, 1]");
  EXPECT_EQ(error_of(ph, "env:\n  id: TestGoal\n  reward_type: dens\nagent:\n  id: TestAgent\n"),
            "exp.yaml:3: env.reward_type: 'dens' is not one of the choices: sparse, dense (did you mean 'dense'?)");
}

TEST_F(Config, UnknownIdsSectionsAndTopKeys) {
  EXPECT_EQ(error_of(ph, "env:\n  id: TestGoel\nagent:\n  id: TestAgent\n"),
            "exp.yaml:2: env.id: unknown env 'TestGoel' (did you mean 'TestGoal'?); known env ids: TestGoal");
  EXPECT_EQ(error_of(ph, "env:\n  id: TestAgent\nagent:\n  id: TestAgent\n"),
            "exp.yaml:2: env.id: 'TestAgent' is an agent, not an env");
  EXPECT_EQ(error_of(ph, "env:\n  reward_type: dense\nagent:\n  id: TestAgent\n"),
            "exp.yaml:2: env: missing key 'id' (known env ids: TestGoal)");
  EXPECT_EQ(error_of(ph, "agent:\n  id: TestAgent\n"),
            "exp.yaml: missing section 'env' (it needs at least 'id: <env id>'; `aacher plugins` lists them)");
  EXPECT_EQ(error_of(ph, base + "epochs: 3\n"),
            "exp.yaml:6: epochs: unknown top-level key 'epochs'; known top-level keys: seed, run_dir, env, agent, train, hardware");
  EXPECT_EQ(error_of(ph, "sed: 1\n" + base), "exp.yaml:1: sed: unknown top-level key 'sed' (did you mean 'seed'?)");
  EXPECT_EQ(error_of(ph, base, {"agnt.actors=3"}), "--set agnt.actors: unknown section 'agnt' (did you mean 'agent'?)");
  EXPECT_EQ(error_of(ph, "seed: -1\n" + base.substr(8)), "exp.yaml:1: seed: expected a non-negative int, got '-1'");
}

TEST_F(Config, YamlSyntaxErrorHasLine) {
  EXPECT_THAT(error_of(ph, base + "  actors: [1, 2\n"), StartsWith("exp.yaml:7:"));
  EXPECT_THAT(error_of(ph, base + "  actors: [1, 2\n"), HasSubstr("YAML syntax error"));
  EXPECT_EQ(error_of(ph, "- a\n- b\n"), "exp.yaml: the top level must be a map with seed, run_dir, env, agent, train; got a list");
  EXPECT_EQ(error_of(ph, base + "  actors: 2\n  actors: 3\n"), "exp.yaml:7: agent.actors: key 'actors' is given twice");
}

TEST_F(Config, ExplicitPluginFileRelativeToConfig) {
  const std::string dir = std::string(FW_TMP_DIR) + "/relative_plugin";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(FW_GOOD_COPY, dir + "/mine.so", std::filesystem::copy_options::overwrite_existing);
  // mine.so offers TestAgent too: the agent section must then say which.
  const std::string text = "env:\n  id: TestGoal\n  plugin: mine.so\nagent:\n  id: TestAgent\n  plugin: test_good\n";
  const ResolvedConfig rc = resolve_config({text, "exp.yaml", "runs/exp", dir}, {}, ph, train_schema());
  EXPECT_EQ(rc.env.plugin, dir + "/mine.so");
  EXPECT_EQ(rc.env.library->path, dir + "/mine.so");
}

TEST_F(Config, ExplicitPluginFile) {
  const std::string text =
      std::string("env:\n  id: TestGoal\n  plugin: ") + FW_GOOD_COPY + "\nagent:\n  id: TestAgent\n  plugin: test_good\n";
  const ResolvedConfig rc = resolve_config({text, "exp.yaml", "runs/exp", ""}, {}, ph, train_schema());
  EXPECT_EQ(rc.env.library->path, FW_GOOD_COPY);  // not the first-found library
  EXPECT_THAT(rc.yaml, HasSubstr(std::string("plugin: ") + FW_GOOD_COPY));
  EXPECT_THAT(error_of(ph, std::string("env:\n  id: TestGoal\n  plugin: ") + FW_WRONG_ABI + "\nagent:\n  id: TestAgent\n"),
              HasSubstr("exp.yaml:3: env.plugin: cannot use plugin '" + std::string(FW_WRONG_ABI) +
                        "': built against AACHER ABI 99.0.0 but this host has ABI 1.2.0"));
  EXPECT_THAT(error_of(ph, std::string("env:\n  id: Nope\n  plugin: ") + FW_GOOD + "\nagent:\n  id: TestAgent\n"),
              HasSubstr("has no descriptor 'Nope'"));
}

// Two plugins offering one id (the Simbody arm and the hardware bridge both offer AuboReach): a config without
// `plugin:` is refused, naming the id and every file; `plugin: NAME` or a path picks one.
TEST(ConfigPlugins, IdOfferedTwiceNeedsPlugin) {
  PluginHost ph;
  ph.load_all({FW_GOOD, FW_GOOD_COPY});
  const std::string agent = "agent:\n  id: TestAgent\n  plugin: test_good\n";
  const std::string e = error_of(ph, "env:\n  id: TestGoal\n" + agent);
  EXPECT_EQ(e, std::string("exp.yaml:2: env.id: env id 'TestGoal' is offered by 2 plugins:\n  test_good (") + FW_GOOD +
                   ")\n  test_good_copy (" + FW_GOOD_COPY +
                   ")\nadd 'plugin: <name>' to the env section to choose one (test_good or test_good_copy)");
  // The agent section too.
  EXPECT_THAT(error_of(ph, "env:\n  id: TestGoal\n  plugin: test_good\nagent:\n  id: TestAgent\n"),
              HasSubstr("exp.yaml:5: agent.id: agent id 'TestAgent' is offered by 2 plugins:"));
  // By name: the copy, and the resolved config keeps the name.
  const ResolvedConfig rc = resolve_config(
      {"env:\n  id: TestGoal\n  plugin: test_good_copy\n" + agent, "exp.yaml", "runs/exp", ""}, {}, ph, train_schema());
  EXPECT_EQ(rc.env.library->path, FW_GOOD_COPY);
  EXPECT_EQ(rc.agent.library->path, FW_GOOD);
  EXPECT_EQ(rc.env.plugin, "test_good_copy");
  EXPECT_THAT(rc.yaml, HasSubstr("plugin: test_good_copy\n"));
  // The same through --set, and as a file path.
  EXPECT_EQ(resolve_config({"env:\n  id: TestGoal\n" + agent, "exp.yaml", "runs/exp", ""}, {"env.plugin=test_good_copy"},
                           ph, train_schema())
                .env.library->path,
            FW_GOOD_COPY);
  EXPECT_EQ(resolve_config({std::string("env:\n  id: TestGoal\n  plugin: ") + FW_GOOD_COPY + "\n" + agent, "exp.yaml",
                            "runs/exp", ""},
                           {}, ph, train_schema())
                .env.library->path,
            FW_GOOD_COPY);
}

// Two copies of one plugin file in two folders (an installed tree beside a build tree): the names match, so the
// hint offers the files, and a file path picks one.
TEST(ConfigPlugins, SameNamedCopiesAreToldApartByPath) {
  const std::filesystem::path dir = std::filesystem::path(FW_TMP_DIR) / "same_named_copy";
  std::filesystem::create_directories(dir);
  const std::string copy = (dir / std::filesystem::path(FW_GOOD).filename()).string();
  std::filesystem::copy_file(FW_GOOD, copy, std::filesystem::copy_options::overwrite_existing);
  PluginHost ph;
  ph.load_all({FW_GOOD, copy});
  const std::string agent = std::string("agent:\n  id: TestAgent\n  plugin: ") + FW_GOOD + "\n";
  EXPECT_THAT(error_of(ph, "env:\n  id: TestGoal\n" + agent),
              HasSubstr("\nadd 'plugin: <file>' to the env section to choose one (" + std::string(FW_GOOD) + " or " +
                        copy + ")"));
  EXPECT_EQ(resolve_config({"env:\n  id: TestGoal\n  plugin: " + copy + "\n" + agent, "exp.yaml", "runs/exp", ""}, {},
                           ph, train_schema())
                .env.library->path,
            copy);
}

TEST(ConfigPlugins, UnknownPluginName) {
  PluginHost ph;
  ph.load_all({FW_GOOD, FW_GOOD_COPY, FW_WRONG_ABI});
  EXPECT_THAT(error_of(ph, "env:\n  id: TestGoal\n  plugin: test_god\nagent:\n  id: TestAgent\n  plugin: test_good\n"),
              HasSubstr("exp.yaml:3: env.plugin: no plugin named 'test_god' on the search path (did you mean 'test_good'?)"));
  EXPECT_THAT(error_of(ph, "env:\n  id: TestGoal\n  plugin: test_wrong_abi\nagent:\n  id: TestAgent\n  plugin: test_good\n"),
              HasSubstr("exp.yaml:3: env.plugin: cannot use plugin '" + std::string(FW_WRONG_ABI) + "': built against"));
  EXPECT_THAT(error_of(ph, "env:\n  id: TestGoal\n  plugin: [a]\nagent:\n  id: TestAgent\n  plugin: test_good\n"),
              HasSubstr("env.plugin: expected a plugin name (e.g. simbody_aubo) or a plugin file path, got a list"));
}

TEST(ConfigPlugins, HardwareSection) {
  PluginHost ph;
  ASSERT_TRUE(ph.load_file(FW_GOOD).loaded);
  const std::string base = "env:\n  id: TestGoal\nagent:\n  id: TestAgent\n";
  const ResolvedConfig none = resolve_config({base, "exp.yaml", "runs/exp", ""}, {}, ph, train_schema());
  EXPECT_FALSE(none.has_hardware);
  EXPECT_EQ(none.yaml.find("hardware"), std::string::npos);  // configs without it resolve as before
  const std::string hw = base + "hardware:\n  env: {id: TestGoal}\n  share: 0.25\n";
  const ResolvedConfig rc = resolve_config({hw, "exp.yaml", "runs/exp", ""}, {"hardware.evaluate=end"}, ph, train_schema());
  ASSERT_TRUE(rc.has_hardware);
  EXPECT_EQ(rc.hardware_env.id, "TestGoal");
  EXPECT_DOUBLE_EQ(rc.hardware.find("share")->f, 0.25);
  EXPECT_STREQ(rc.hardware.find("evaluate")->s, "end");
  EXPECT_EQ(rc.hardware.find("test_episodes")->i, 5);
  EXPECT_THAT(rc.yaml, HasSubstr("hardware:\n  env:\n    id: TestGoal\n"));
  // Reads back to the same config.
  EXPECT_EQ(resolve_config({rc.yaml, "exp.yaml", "runs/exp", ""}, {}, ph, train_schema()).yaml, rc.yaml);
  EXPECT_EQ(error_of(ph, hw, {"hardware.share=1.5"}), "--set hardware.share: value 1.5 is out of range: allowed [0, 1]");
  // hardware.env.KEY reaches the hardware env's settings.
  EXPECT_EQ(error_of(ph, hw, {"hardware.env.bogus=1"}),
            "--set hardware.env.bogus: unknown key 'bogus' for hardware.env 'TestGoal'; known keys: max_steps, "
            "threshold, reward_type, start, fail_reset, fail_create");
  EXPECT_EQ(error_of(ph, base, {"hardware.env.bogus=1"}), "--set hardware.env.bogus: the config has no hardware section");
  EXPECT_THAT(error_of(ph, hw + "  evaluate: always\n"),
              HasSubstr("exp.yaml:8: hardware.evaluate: 'always' is not one of the choices: each_epoch, end, never"));
  EXPECT_THAT(error_of(ph, base + "hardware:\n  share: 0.5\n"), HasSubstr("missing section 'hardware.env'"));
  EXPECT_THAT(error_of(ph, base + "hardware:\n  env: {id: TestGoal, bogus: 1}\n"),
              HasSubstr("exp.yaml:6: hardware.env.bogus: unknown key 'bogus' for hardware.env 'TestGoal'"));
  EXPECT_THAT(error_of(ph, base + "hardware:\n  env: {id: TestAgent}\n"),
              HasSubstr("hardware.env.id: 'TestAgent' is an agent, not an env"));
}
