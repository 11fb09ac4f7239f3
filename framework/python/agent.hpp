// aacher._aacher.Agent: one agent instance set up for an Env's spaces and reward as a run's worker 0 would be.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "convert.hpp"
#include "env.hpp"
#include "run/checkpoint.hpp"
#include "run/session.hpp"
#include "run/train_config.hpp"

namespace aacher::host::binding {

class Agent {
 public:
  // trained_on: the env id the agent is set up for, where not env's own (it plays that env's checkpoints on env).
  Agent(const std::string &id, const Env &env, const py::object &plugin, uint64_t seed, const py::dict &settings,
        const std::string &trained_on)
      : host_(env.host()),
        reward_(env.reward()),
        env_id_(trained_on.empty() ? env.resolved().id : trained_on),
        layout_(env.layout()) {
    resolved_ = resolve("aacher.make_agent", "agent", AACHER_KIND_AGENT, id, plugin, settings, *host_);
    agent_ = static_cast<aacher_agent *>(create(resolved_, "agent", *host_));
    // The setup a run's worker 0 does with config seed `seed` (and the train section's default threads).
    const TrainConfig train = read_train_config(nullptr);
    try {
      setup_agent(*agent_, layout_, reward_.get(), env_id_, seed, 0, static_cast<uint32_t>(train.agent_threads));
    } catch (...) {
      agent_->destroy(agent_);
      throw;
    }
  }
  ~Agent() { agent_->destroy(agent_); }  // before reward_, which it uses

  py::tuple act(const py::handle &obs_in, const py::handle &goal_in, bool explore, bool want_q) {
    const FloatArray obs = matrix(obs_in, layout_.obs_dim, "act(): observation");
    const FloatArray goal = matrix(goal_in, layout_.goal_dim, "act(): desired_goal");
    const uint32_t n = rows_of(obs, "observations", goal, "goals", "act()");
    py::array_t<float> action({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(layout_.action_dim)});
    py::array_t<float> q(want_q ? n : 0);
    float *a = action.mutable_data(), *qp = want_q ? q.mutable_data() : nullptr;
    std::string error;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      if (n > 0 && agent_->act(agent_, n, obs.data(), goal.data(), explore ? 1 : 0, a, qp) != AACHER_OK)
        error = agent_error(*agent_, "act");
    }
    check(error);
    return py::make_tuple(action, want_q ? py::object(q) : py::object(py::none()));
  }

  // Each episode: (obs (T+1) x obs_dim, achieved_goal (T+1) x goal_dim, desired_goal T x goal_dim, actions
  // T x action_dim, terminated), 1 <= T <= max_episode_steps; stored with the terminal flags as `aacher train`
  // stores them (store_episode_views()).
  void store_episodes(const std::vector<py::tuple> &episodes) {
    std::vector<FloatArray> keep;  // owns the converted arrays until the call returns
    std::vector<aacher_episode> views;
    std::vector<int32_t> terminated;
    for (size_t i = 0; i < episodes.size(); ++i) {
      const std::string what = "store_episodes(): episode " + std::to_string(i);
      if (episodes[i].size() != 5)
        throw py::value_error(what + ": expected (obs, achieved_goal, desired_goal, actions, terminated)");
      terminated.push_back(episodes[i][4].cast<bool>() ? 1 : 0);
      const FloatArray o = matrix(episodes[i][0], layout_.obs_dim, what + " observation");
      const FloatArray ag = matrix(episodes[i][1], layout_.goal_dim, what + " achieved_goal");
      const FloatArray g = matrix(episodes[i][2], layout_.goal_dim, what + " desired_goal");
      const FloatArray u = matrix(episodes[i][3], layout_.action_dim, what + " action");
      const py::ssize_t T = u.shape(0);
      if (T < 1 || T > py::ssize_t(layout_.max_episode_steps))
        throw py::value_error(what + ": " + std::to_string(T) + " steps; an episode has 1 to " +
                              std::to_string(layout_.max_episode_steps) + " (max_episode_steps)");
      if (o.shape(0) != T + 1 || ag.shape(0) != T + 1 || g.shape(0) != T)
        throw py::value_error(what + ": " + std::to_string(T) + " actions need " + std::to_string(T + 1) +
                              " observations and achieved goals and " + std::to_string(T) + " desired goals, got " +
                              std::to_string(o.shape(0)) + ", " + std::to_string(ag.shape(0)) + " and " +
                              std::to_string(g.shape(0)));
      views.push_back({static_cast<uint32_t>(T), o.data(), ag.data(), g.data(), u.data()});
      keep.insert(keep.end(), {o, ag, g, u});
    }
    std::string error;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      try {
        if (!views.empty()) store_episode_views(*agent_, views, terminated, warned_terminal_);
      } catch (const std::runtime_error &e) {
        error = e.what();
      }
    }
    check(error);
  }

  void train(uint32_t batches) { call([&] { return agent_->train(agent_, batches); }, "train"); }
  void update_targets() { call([&] { return agent_->update_targets(agent_); }, "update_targets"); }
  void save(const std::string &path, bool replay) {
    call([&] { return agent_->save(agent_, path.c_str(), replay ? AACHER_SAVE_REPLAY : 0u); }, "save");
  }

  py::dict metrics() {
    std::vector<std::pair<std::string, double>> values;
    std::string error;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      const aacher_metric *m = nullptr;
      uint32_t count = 0;
      if (agent_->metrics(agent_, &m, &count) != AACHER_OK) error = agent_error(*agent_, "metrics");
      else
        for (uint32_t k = 0; k < count; ++k) values.emplace_back(m[k].name, m[k].value);
    }
    check(error);
    py::dict out;
    for (const auto &[name, value] : values) out[py::str(name)] = value;
    return out;
  }

  // A run folder, its checkpoints folder or an agent file, checked and loaded as `aacher eval` does. Returns the
  // agent file.
  std::string load(const std::string &checkpoint) {
    const CheckpointFile file = resolve_checkpoint(checkpoint);
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(mutex_);
    load_agent_checkpoint(*agent_, file, env_id_, resolved_.id);
    return file.agent_file;
  }

  const ResolvedPlugin &resolved() const { return resolved_; }

 private:
  template <class F>
  void call(F &&f, const char *name) {
    std::string error;
    {
      py::gil_scoped_release nogil;
      std::lock_guard<std::mutex> lock(mutex_);
      if (f() != AACHER_OK) error = agent_error(*agent_, name);
    }
    check(error);
  }
  void check(const std::string &error) const {
    if (!error.empty()) throw std::runtime_error("agent '" + resolved_.id + "': " + error);
  }

  std::shared_ptr<PluginHost> host_;
  SharedReward reward_;
  std::string env_id_;
  GoalLayout layout_;
  ResolvedPlugin resolved_;
  aacher_agent *agent_ = nullptr;
  std::mutex mutex_;
  bool warned_terminal_ = false;  // an agent without the terminal-episodes extension: said once
};

}  // namespace aacher::host::binding
