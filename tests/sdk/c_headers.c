/* Compiled with -std=c99 -pedantic -Werror: the ABI headers must stay plain C. */
#include "aacher/aacher.h"
#include "aacher/render.h"

int aacher_c99_check(void);
int aacher_c99_check(void) {
  aacher_env_spec spec = {0};
  aacher_agent_setup setup = {0};
  aacher_render render = {0};
  aacher_version v = {AACHER_ABI_MAJOR, AACHER_ABI_MINOR, AACHER_ABI_PATCH};
  aacher_terminal_episodes ext = {0};
  aacher_interrupt stop = {0};
  return (int)(spec.observation_count + setup.obs_dim + (render.render ? 1 : 0)) + aacher_abi_compatible(v) +
         (aacher_kind_interface(AACHER_KIND_ENV) != 0) + (ext.store_episodes != 0) +
         (stop.interrupt != 0);
}
