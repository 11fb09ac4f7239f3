// Plugin loading, refusal and the C boundary (framework/src/plugin_host.*).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "common/layout.hpp"
#include "config/config.hpp"
#include "plugins/plugin_host.hpp"

using namespace aacher::host;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

std::string file_name(const char *path) { return fs::path(path).filename().string(); }

}  // namespace

TEST(PluginHost, LoadsGoodPluginAndListsDescriptors) {
  PluginHost ph;
  const Library &lib = ph.load_file(FW_GOOD);
  ASSERT_TRUE(lib.loaded) << lib.reason;
  EXPECT_EQ(lib.abi.major, static_cast<uint32_t>(AACHER_ABI_MAJOR));
  ASSERT_EQ(lib.descriptors.size(), 2u);
  const DescriptorRef *env = ph.find("TestGoal", AACHER_KIND_ENV);
  ASSERT_NE(env, nullptr);
  EXPECT_EQ(env->library, &lib);
  EXPECT_EQ(ph.find("TestGoal", AACHER_KIND_AGENT), nullptr);  // right id, wrong kind
  EXPECT_NE(ph.find("TestAgent", AACHER_KIND_AGENT), nullptr);
  EXPECT_EQ(ph.ids(AACHER_KIND_ENV), std::vector<std::string>{"TestGoal"});
  // Loading the same file again returns the same library.
  EXPECT_EQ(&ph.load_file(FW_GOOD), &lib);
  EXPECT_EQ(ph.libraries().size(), 1u);
}

TEST(PluginHost, RefusesWrongAbiNamingFileAndBothVersions) {
  PluginHost ph;
  const Library &lib = ph.load_file(FW_WRONG_ABI);
  EXPECT_FALSE(lib.loaded);
  EXPECT_THAT(lib.path, HasSubstr(file_name(FW_WRONG_ABI)));
  EXPECT_THAT(lib.reason, HasSubstr("99.0.0"));
  EXPECT_THAT(lib.reason, HasSubstr("1.2.0"));
  EXPECT_THAT(lib.reason, HasSubstr("major"));
  EXPECT_TRUE(lib.descriptors.empty());
}

TEST(PluginHost, RefusesMissingEntryInitFailureAndBadDescriptor) {
  PluginHost ph;
  const Library &none = ph.load_file(FW_NO_ENTRY);
  EXPECT_FALSE(none.loaded);
  EXPECT_THAT(none.reason, HasSubstr("aacher_plugin_entry"));
  const Library &init = ph.load_file(FW_INIT_FAILS);
  EXPECT_FALSE(init.loaded);
  EXPECT_THAT(init.reason, HasSubstr("init() failed"));
  const Library &bad = ph.load_file(FW_BAD_DEFAULT);
  EXPECT_FALSE(bad.loaded);
  EXPECT_THAT(bad.reason, HasSubstr("descriptor 'BadDefault': param 'rate': default 5 is above its maximum 1"));
  const Library &missing = ph.load_file("/no/such/plugin.so");
  EXPECT_FALSE(missing.loaded);
  EXPECT_THAT(missing.reason, HasSubstr("no such file"));
  // A refused library does not stop the next one.
  EXPECT_TRUE(ph.load_file(FW_GOOD).loaded);
  EXPECT_EQ(ph.libraries().size(), 5u);
}

// What create() returns is cast to the table of the descriptor's kind: a descriptor of another interface never
// gets that far.
TEST(PluginHost, SkipsDescriptorsOfInterfacesItDoesNotImplement) {
  PluginHost ph;
  const Library &lib = ph.load_file(FW_OTHER_INTERFACE);
  ASSERT_TRUE(lib.loaded) << lib.reason;
  ASSERT_EQ(lib.descriptors.size(), 1u);
  EXPECT_STREQ(lib.descriptors[0]->id, "PlainEnv");
  ASSERT_EQ(lib.skipped.size(), 2u);
  EXPECT_THAT(lib.skipped[0], HasSubstr("descriptor 'FutureEnv' (env) has interface 'aacher.env/2', which this host "
                                        "does not implement (it drives 'aacher.env/1' for kind 'env'"));
  EXPECT_THAT(lib.skipped[1], HasSubstr("descriptor 'Mislabelled' (env) has interface 'aacher.agent/1'"));
  EXPECT_EQ(ph.find("FutureEnv"), nullptr);
  EXPECT_EQ(ph.find("Mislabelled"), nullptr);
  EXPECT_NE(ph.find("PlainEnv", AACHER_KIND_ENV), nullptr);
}

// init() once when a library is first loaded in the process, deinit() when the last PluginHost holding it goes:
// the fixture refuses a second init() and tells create() whether it is initialised.
TEST(PluginHost, InitAndDeinitOncePerLibraryInTheProcess) {
  auto created = [](PluginHost &ph) {
    const Library &lib = ph.load_file(FW_COUNTED);
    std::string error;
    EXPECT_EQ(ph.create(lib, PluginHost::find_in(lib, "Counted"), nullptr, error), nullptr);
    return error;
  };
  auto first = std::make_unique<PluginHost>();
  ASSERT_TRUE(first->load_file(FW_COUNTED).loaded) << first->load_file(FW_COUNTED).reason;
  const aacher_host *table = first->host();  // what init() got: it must outlive the host that loaded first
  {
    PluginHost second;  // at the same time
    const Library &lib = second.load_file(FW_COUNTED);
    ASSERT_TRUE(lib.loaded) << lib.reason;
    EXPECT_EQ(created(second), "initialised");
  }
  EXPECT_EQ(created(*first), "initialised");  // the second host's end did not deinit it under the first
  auto third = std::make_unique<PluginHost>();
  EXPECT_EQ(created(*third), "initialised");
  first.reset();
  EXPECT_EQ(created(*third), "initialised");
  EXPECT_EQ(third->host(), table);
  third.reset();  // the last one: deinit(), so a new host initialises it again
  PluginHost fourth;
  EXPECT_TRUE(fourth.load_file(FW_COUNTED).loaded) << fourth.load_file(FW_COUNTED).reason;
  EXPECT_EQ(created(fourth), "initialised");
}

TEST(PluginHost, DuplicateIdKeepsEveryProvider) {
  PluginHost ph;
  ph.load_all({FW_GOOD, FW_GOOD_COPY});
  ASSERT_EQ(ph.libraries().size(), 2u);
  const Library &first = *ph.libraries()[0];
  const Library &second = *ph.libraries()[1];
  ASSERT_TRUE(second.loaded);
  EXPECT_EQ(ph.find("TestGoal")->library, &first);
  EXPECT_EQ(ph.providers("TestGoal"), (std::vector<const Library *>{&first, &second}));
  EXPECT_TRUE(ph.providers("Nope").empty());
  EXPECT_EQ(ph.ids().size(), 2u);  // no id twice
}

TEST(PluginHost, PluginNameIsTheFileStem) {
  EXPECT_EQ(plugin_name("/a/b/simbody_aubo.so"), "simbody_aubo");
  EXPECT_EQ(plugin_name("aubo_bridge.so"), "aubo_bridge");
  PluginHost ph;
  ph.load_all({FW_GOOD, FW_GOOD_COPY, FW_WRONG_ABI});
  ASSERT_EQ(ph.named("test_good_copy").size(), 1u);
  EXPECT_EQ(ph.named("test_good_copy")[0]->path, FW_GOOD_COPY);
  ASSERT_EQ(ph.named("test_wrong_abi").size(), 1u);  // refused libraries are found by name too (to say why)
  EXPECT_FALSE(ph.named("test_wrong_abi")[0]->loaded);
  EXPECT_TRUE(ph.named("test").empty());
}

TEST(PluginHost, PluginPathEnvironmentComesFirst) {
  const std::string tmp = std::string(FW_TMP_DIR) + "/plugin_path";
  fs::create_directories(tmp);
  fs::copy_file(FW_GOOD, tmp + "/copied_good.so", fs::copy_options::overwrite_existing);
  setenv("AACHER_PLUGIN_PATH", (tmp + ":" + std::string(FW_BROKEN) + "::/does/not/exist").c_str(), 1);
  const std::vector<std::string> search = default_search_path();
  unsetenv("AACHER_PLUGIN_PATH");
  ASSERT_GE(search.size(), 4u);
  EXPECT_EQ(search[0], tmp);
  EXPECT_EQ(search[1], FW_BROKEN);
  EXPECT_EQ(search[2], "/does/not/exist");
  EXPECT_EQ(search[3], AACHER_BUILD_PLUGIN_DIR);
  const std::vector<std::string> files = find_plugin_files(search);
  ASSERT_GE(files.size(), 2u);
  EXPECT_EQ(fs::path(files[0]).filename(), "copied_good.so");
  EXPECT_EQ(fs::path(files[1]).filename(), file_name(FW_BROKEN));
  // The same file twice (through a symlink) is found once.
  fs::remove(tmp + "/link.so");
  fs::create_symlink(tmp + "/copied_good.so", tmp + "/link.so");
  EXPECT_EQ(find_plugin_files({tmp}).size(), 1u);
  PluginHost ph;
  ph.load_all(search);
  const DescriptorRef *r = ph.find("TestGoal");
  ASSERT_NE(r, nullptr);
  EXPECT_THAT(r->library->path, HasSubstr("copied_good.so"));
}

// A plugin runs with the host's rights: a plugin file, or a folder above it, that others than its owner and root
// can change is refused with a warning naming it and its mode, as ssh refuses a loose key file. A folder with the
// sticky bit (as /tmp) is fine. The tests run as root, so chown can give the file to another user.
TEST(PluginHost, RefusesPluginsOthersCanChange) {
  const fs::path dir = fs::path(FW_TMP_DIR) / "loose_plugins", folder = dir / "folder", file = folder / "good.so";
  fs::remove_all(dir);
  fs::create_directories(folder);
  ASSERT_EQ(::chmod(dir.c_str(), 0755), 0);
  ASSERT_EQ(::chmod(folder.c_str(), 0755), 0);
  fs::copy_file(FW_GOOD, file);
  const std::string f = file.string(), d = folder.string();
  auto refusal = [&](mode_t file_mode, mode_t folder_mode) {
    EXPECT_EQ(::chmod(file.c_str(), file_mode), 0);
    EXPECT_EQ(::chmod(folder.c_str(), folder_mode), 0);
    PluginHost ph;
    const Library &lib = ph.load_file(file.string());
    return lib.loaded ? std::string("(loaded)") : lib.reason;
  };
  EXPECT_EQ(refusal(0755, 0755), "(loaded)");
  EXPECT_EQ(refusal(0700, 01777), "(loaded)");  // sticky: others cannot replace the file
  EXPECT_THAT(refusal(0775, 0755), HasSubstr("'" + f + "' is writable by its group (mode 0775"));
  EXPECT_THAT(refusal(0757, 0755), HasSubstr("'" + f + "' is writable by everyone (mode 0757"));
  EXPECT_THAT(refusal(0755, 0777), HasSubstr("'" + d + "' is writable by everyone (mode 0777"));
  EXPECT_THAT(refusal(0755, 0770),
              HasSubstr("a plugin runs with this process's rights, so aacher loads none from a file or folder that "
                        "others than its owner and root can change"));
  if (::geteuid() == 0) {
    ASSERT_EQ(::chown(file.c_str(), 4242, 4242), 0);
    EXPECT_THAT(refusal(0755, 0755), HasSubstr("'" + f + "' is owned by uid 4242 (mode 0755)"));
    ASSERT_EQ(::chown(file.c_str(), 0, 0), 0);
  }
  // Found by a scan of the folder: the warning names the file and why.
  ASSERT_EQ(::chmod(file.c_str(), 0666), 0);
  testing::internal::CaptureStderr();
  {
    PluginHost ph;
    ph.load_all({folder.string()});
    EXPECT_EQ(ph.find("TestGoal"), nullptr);
  }
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_THAT(log, HasSubstr("plugin " + f + " refused: '" + f + "' is writable by everyone (mode 0666"));
  fs::remove_all(dir);
}

// An installed tree is found from the host's own file, the aacher program or the Python extension, wherever the
// prefix is; a host file anywhere else (this test program in <build>/bin) is a build tree.
TEST(Layout, FindsAnInstalledTreeFromTheHostFile) {
  const fs::path prefix = fs::path(FW_TMP_DIR) / "layout" / "opt" / "aacher";
  fs::remove_all(prefix.parent_path());
  const fs::path plugins = prefix / FW_INSTALL_PLUGINDIR;
  fs::create_directories(plugins);
  for (const fs::path &host : {prefix / FW_INSTALL_BINDIR / "aacher",
                              prefix / FW_INSTALL_PYTHONDIR / "aacher" / "_aacher.cpython-311-x86_64-linux-gnu.so"}) {
    const Layout l = layout_of(host.string());
    EXPECT_EQ(l.prefix, prefix.string()) << host;
    EXPECT_EQ(l.plugin_dirs, std::vector<std::string>{plugins.string()});
    EXPECT_EQ(l.data_dir, (prefix / FW_INSTALL_DATADIR).string());
    EXPECT_EQ(l.mpi_library, (prefix / FW_INSTALL_LIBDIR / "aacher" / "libaacher_mpi.so").string());
  }
  // Without its plugins folder a bin/ is not an installed tree (a build tree's bin/ is beside plugins/).
  fs::remove_all(plugins);
  const Layout build = layout_of((prefix / FW_INSTALL_BINDIR / "aacher").string());
  EXPECT_EQ(build.prefix, "");
  EXPECT_EQ(build.plugin_dirs, (std::vector<std::string>{AACHER_BUILD_PLUGIN_DIR, AACHER_SOURCE_PLUGIN_DIR}));
  EXPECT_EQ(build.mpi_library, (prefix / "lib" / "libaacher_mpi.so").string());
  // This test program is in the build tree.
  EXPECT_EQ(layout().prefix, "");
  EXPECT_EQ(layout().plugin_dirs, build.plugin_dirs);
}

TEST(PluginHost, CheckDescriptorCatchesEachFault) {
  static const char *const choices[] = {"a", "b"};
  aacher_param p{};
  p.key = "rate";
  p.type = AACHER_PARAM_FLOAT;
  p.default_value.type = AACHER_PARAM_FLOAT;
  p.default_value.f = 0.5;
  p.has_min = p.has_max = 1;
  p.min = 0;
  p.max = 1;
  EXPECT_EQ(check_param(p), "");
  aacher_param q = p;
  q.default_value.f = -1;
  EXPECT_THAT(check_param(q), HasSubstr("below its minimum 0"));
  q = p;
  q.key = "id";
  EXPECT_THAT(check_param(q), HasSubstr("reserved"));
  q = p;
  q.key = "Rate";
  EXPECT_THAT(check_param(q), HasSubstr("snake_case"));
  q = p;
  q.default_value.type = AACHER_PARAM_INT;
  EXPECT_THAT(check_param(q), HasSubstr("default_value.type"));
  aacher_param s{};
  s.key = "mode";
  s.type = s.default_value.type = AACHER_PARAM_STRING;
  s.default_value.s = "c";
  s.choices = choices;
  s.choice_count = 2;
  EXPECT_THAT(check_param(s), HasSubstr("not one of its choices (a, b)"));

  aacher_param two[2] = {p, p};
  aacher_descriptor d{"X", AACHER_KIND_ENV, AACHER_ENV_INTERFACE, "1.0.0", "x", two, 2, 0};
  EXPECT_THAT(check_descriptor(d), HasSubstr("duplicate param key 'rate'"));
  d.param_count = 1;
  EXPECT_EQ(check_descriptor(d), "");
  d.kind = "robot";
  EXPECT_THAT(check_descriptor(d), HasSubstr("unknown kind 'robot'"));
  d.kind = AACHER_KIND_ENV;
  d.interface_id = nullptr;
  EXPECT_THAT(check_descriptor(d), HasSubstr("interface_id is NULL"));
  d.id = nullptr;
  EXPECT_THAT(check_descriptor(d), HasSubstr("NULL or empty id"));
}

// Builds the TestGoal env with its defaults plus `changes` (YAML map text).
static aacher_env *make_test_goal(PluginHost &ph, const std::string &changes, std::string &error) {
  const Library &lib = ph.load_file(FW_GOOD);
  const aacher_descriptor *d = PluginHost::find_in(lib, "TestGoal");
  const SettingsStore s = resolve_settings(YAML::Load(changes), "env", d->params, d->param_count, ConfigOrigin{"t", {}},
                                           "env 'TestGoal'");
  return static_cast<aacher_env *>(ph.create(lib, d, s.view(), error));
}

TEST(PluginHost, ExceptionInPluginArrivesAsStatusAndMessage) {
  PluginHost ph;
  std::string error;
  aacher_env *env = make_test_goal(ph, "{fail_reset: true}", error);
  ASSERT_NE(env, nullptr) << error;
  std::vector<float> o(4), a(2), g(2);
  float *obs[3] = {o.data(), a.data(), g.data()};
  EXPECT_EQ(env->reset(env, 1, obs), AACHER_ERROR);
  EXPECT_STREQ(env->last_error(env), "TestGoal: reset failed on purpose (fail_reset: true)");
  // A throwing constructor: create() returns NULL and the factory's message reaches the host.
  EXPECT_EQ(make_test_goal(ph, "{fail_create: true}", error), nullptr);
  EXPECT_EQ(error, "TestGoal: create failed on purpose (fail_create: true)");
  env->destroy(env);
}

TEST(PluginHost, SettingsReachThePlugin) {
  PluginHost ph;
  std::string error;
  aacher_env *env = make_test_goal(ph, "{max_steps: 3, start: [0.5, -0.5]}", error);
  ASSERT_NE(env, nullptr) << error;
  EXPECT_EQ(env->spec(env)->max_episode_steps, 3u);
  std::vector<float> o(4), a(2), g(2);
  float *obs[3] = {o.data(), a.data(), g.data()};
  ASSERT_EQ(env->reset(env, 1, obs), AACHER_OK);
  EXPECT_FLOAT_EQ(o[0], 0.5f);
  EXPECT_FLOAT_EQ(o[1], -0.5f);
  const float u[2] = {0, 0};
  aacher_step_result r{};
  for (int t = 0; t < 3; ++t) ASSERT_EQ(env->step(env, u, obs, &r), AACHER_OK);
  EXPECT_EQ(r.truncated, 1);
  EXPECT_EQ(env->step(env, u, obs, &r), AACHER_INVALID_ARGUMENT);  // after the end
  env->destroy(env);
}
