// aacher.so: AACHER, DDPG+HER with D actors and P critics averaged (ADCP, e.g. A10C10).
#include "agent_plugin.hpp"

namespace {
const aacher::sdk::Registry &registry() {
  static const aacher::sdk::Registry r = [] {
    aacher::sdk::Registry reg;
    reg.add_agent(aacher::agents::descriptor(true), [](const aacher_host *host, const aacher::sdk::Settings &s) {
      return aacher::agents::make_agent("aacher", host, s, true);
    });
    return reg;
  }();
  return r;
}
}  // namespace

AACHER_DEFINE_PLUGIN(registry)
