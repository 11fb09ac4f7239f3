/* Everything a plugin needs: the entry/factory ABI, environments and agents. */
#ifndef AACHER_AACHER_H
#define AACHER_AACHER_H
#include "aacher/plugin.h"
#include "aacher/env.h"
#include "aacher/agent.h"
#endif
