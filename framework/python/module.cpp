// aacher._aacher: the host's plugin loading, settings checks, seeds and checkpoints, reached from Python. The
// package around it (aacher/) turns these into Gymnasium's goal-env API and an agent object.
//
// One PluginHost per process, loaded on first use from the default search path, as `aacher` does. Env and agent
// calls release the GIL; a mutex per instance keeps the ABI's rule that one instance is never called
// concurrently, so any Python thread may use any object.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "agent.hpp"
#include "common/config_error.hpp"
#include "convert.hpp"
#include "env.hpp"
#include "plugins/plugins_json.hpp"

PYBIND11_MODULE(_aacher, m) {
  using namespace aacher::host;
  using namespace aacher::host::binding;
  m.doc() = "The aacher host's plugin loading, settings checks, seeds and checkpoints (use the aacher package)";
  m.attr("__version__") = AACHER_VERSION;
  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError);

  m.def("plugins_json", [] { return plugins_json(*plugin_host(), default_search_path()).dump(); },
        "The loaded plugins as `aacher plugins --json` prints them");
  m.def(
      "eval_seeds",
      [](uint64_t seed, int64_t n) {
        if (n < 0) throw py::value_error("eval_seeds(): n must be >= 0");
        std::vector<uint64_t> out;
        for (int64_t j = 0; j < n; ++j) out.push_back(derive_seed(seed, 0, SeedUse::eval_episode, 0, 0, uint64_t(j)));
        return out;
      },
      py::arg("seed"), py::arg("n"), "The reset seeds of the n test episodes of `aacher eval` with config seed `seed`");

  py::class_<Env>(m, "Env")
      .def(py::init<const std::string &, const py::object &, const py::dict &>(), py::arg("id"), py::arg("plugin"),
           py::arg("settings"))
      .def("reset", &Env::reset, py::arg("seed"))
      .def("step", &Env::step, py::arg("action"))
      .def("compute_reward", &Env::compute_reward, py::arg("achieved_goal"), py::arg("desired_goal"))
      .def("close", &Env::close)
      .def("observation_spec", &Env::observation_spec)
      .def("action_spec", &Env::action_spec)
      .def_property_readonly("goal_keys", &Env::goal_keys)
      .def_property_readonly("id", [](const Env &e) { return e.resolved().id; })
      .def_property_readonly("plugin", [](const Env &e) { return plugin_name(e.resolved().library->path); })
      .def_property_readonly("path", [](const Env &e) { return e.resolved().library->path; })
      .def_property_readonly("settings", [](const Env &e) { return settings_dict(e.resolved().settings); })
      .def_property_readonly("max_episode_steps", [](const Env &e) { return e.layout().max_episode_steps; })
      .def_property_readonly("nondeterministic",
                             [](const Env &e) { return (e.resolved().desc->flags & AACHER_FLAG_NONDETERMINISTIC) != 0; });

  py::class_<Agent>(m, "Agent")
      .def(py::init<const std::string &, const Env &, const py::object &, uint64_t, const py::dict &,
                    const std::string &>(),
           py::arg("id"), py::arg("env"), py::arg("plugin"), py::arg("seed"), py::arg("settings"),
           py::arg("trained_on"))
      .def("act", &Agent::act, py::arg("observation"), py::arg("desired_goal"), py::arg("explore"), py::arg("want_q"))
      .def("store_episodes", &Agent::store_episodes, py::arg("episodes"))
      .def("train", &Agent::train, py::arg("batches"))
      .def("update_targets", &Agent::update_targets)
      .def("metrics", &Agent::metrics)
      .def("save", &Agent::save, py::arg("path"), py::arg("replay"))
      .def("load", &Agent::load, py::arg("checkpoint"))
      .def_property_readonly("id", [](const Agent &a) { return a.resolved().id; })
      .def_property_readonly("plugin", [](const Agent &a) { return plugin_name(a.resolved().library->path); })
      .def_property_readonly("settings", [](const Agent &a) { return settings_dict(a.resolved().settings); });
}
