// ddpg_her.so: DDPG+HER, i.e. the AACHER learner with one actor and one critic.
#include "agent_plugin.hpp"

namespace {
const aacher::sdk::Registry &registry() {
  static const aacher::sdk::Registry r = [] {
    aacher::sdk::Registry reg;
    reg.add_agent(aacher::agents::descriptor(false), [](const aacher_host *host, const aacher::sdk::Settings &s) {
      return aacher::agents::make_agent("ddpg_her", host, s, false);
    });
    return reg;
  }();
  return r;
}
}  // namespace

AACHER_DEFINE_PLUGIN(registry)
