// The agent plugin shared by ddpg_her.so and aacher.so: settings schema, settings -> LearnerConfig, and the
// aacher::sdk::Agent that forwards to aacher::learning::Learner.
#ifndef AACHER_AGENTS_AGENT_PLUGIN_HPP
#define AACHER_AGENTS_AGENT_PLUGIN_HPP

#include <memory>
#include <string>

#include "aacher/learning/learner.hpp"
#include "aacher/plugin.hpp"

namespace aacher::agents {

// The descriptor of "ddpg_her" (ensemble = false: one actor, one critic, no ensemble keys) or "aacher".
aacher_descriptor descriptor(bool ensemble);

// Reads "A<actors>C<critics>" (e.g. "A10C10"); throws std::invalid_argument naming the setting otherwise.
void parse_ensemble(const std::string &text, uint32_t &actors, uint32_t &critics);

// The learner configuration from resolved settings (threads 0 is left 0: setup() fills it in).
learning::LearnerConfig config_from(const sdk::Settings &s, bool ensemble);

std::unique_ptr<sdk::Agent> make_agent(const char *id, const aacher_host *host, const sdk::Settings &s, bool ensemble);

}  // namespace aacher::agents

#endif
