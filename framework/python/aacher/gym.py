"""Gymnasium registration: register() makes every aacher env id that can be made without arguments a gymnasium
env, `gymnasium.make("aacher/FetchPush", reward_type="dense")`. Needs gymnasium; the rest of the aacher module
(registrations() included) does not."""

import warnings

from aacher import envs

try:
    import gymnasium
except ImportError:
    gymnasium = None

if gymnasium is not None:

    class GoalEnv(envs.GoalEnv, gymnasium.Env):
        """aacher.GoalEnv as a gymnasium.Env subclass (spaces are gymnasium's Dict and Box)."""

        def reset(self, *, seed=None, options=None):
            gymnasium.Env.reset(self, seed=seed)  # seeds self.np_random, as gymnasium's own envs do
            return envs.GoalEnv.reset(self, seed=seed, options=options)


def registrations(settings=None):
    """What register() registers, without gymnasium: (ids, left_out). ids maps each env id that makes with no
    arguments to {"kwargs": ..., "max_episode_steps": T}; left_out maps the others to why.

    An id offered by one plugin makes with it; one offered by several makes with the only deterministic one (the
    Simbody AUBO arm for AuboReach, never the hardware bridge: `plugin="aubo_bridge"` picks that), and is left out
    when there is none or more than one. An id whose plugin is nondeterministic (real hardware) is left out, as
    is one whose env cannot be made with its defaults (MujocoFetch* without their `assets`). settings maps an id
    to the settings it is registered with (e.g. {"MujocoFetchPush": {"assets": FOLDER}}). Each id that is kept
    was made once here, with those settings, and max_episode_steps is its spec's."""
    settings = dict(settings or {})
    offers = {}  # id -> its descriptors, one per plugin, in search order
    for d in envs.plugins():
        if d["kind"] == "env":
            offers.setdefault(d["id"], []).append(d)
    unknown = sorted(set(settings) - set(offers))
    if unknown:
        raise ValueError(f"registrations(): settings for unknown env ids {unknown}; known: {sorted(offers)}")
    ids, left_out = {}, {}
    for env_id, ds in offers.items():
        plugins = [d["plugin"] for d in ds]
        sims = [d for d in ds if "nondeterministic" not in d["flags"]]
        if len(sims) != 1:
            if len(ds) == 1:
                why = f"its plugin {plugins[0]} is nondeterministic (real hardware?), never made by default"
            else:
                why = (f"offered by {', '.join(plugins)}, {'none' if not sims else len(sims)} of them deterministic: "
                       "name one with plugin=")
            left_out[env_id] = why
            continue
        kwargs = {"env_id": env_id}
        if len(ds) > 1:
            kwargs["plugin"] = sims[0]["plugin"]
        kwargs.update(settings.get(env_id, {}))
        try:
            env = envs.make(**kwargs)
        except (ValueError, RuntimeError) as e:
            left_out[env_id] = str(e)
            continue
        ids[env_id] = {"kwargs": kwargs, "max_episode_steps": env.max_episode_steps}
        env.close()
    return ids, left_out


def register(namespace="aacher", settings=None):
    """Registers each env id of registrations(settings) as NAMESPACE/ID (ids already registered are left alone) and
    returns the ids registered; one warning names the ids left out and why. gymnasium.make's keyword arguments
    are the env's settings, plugin= included. Its max_episode_steps is gymnasium's TimeLimit, the env's T with the
    registered settings: a setting that changes T (PointMass's max_episode_steps, AuboReach's max_steps) needs
    gymnasium.make(..., max_episode_steps=T) as well."""
    if gymnasium is None:
        raise ImportError("aacher.gym.register() needs gymnasium, which is not importable; aacher.make() works "
                          "without it")
    ids, left_out = registrations(settings)
    done = []
    for env_id, r in ids.items():
        name = f"{namespace}/{env_id}"
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point="aacher.gym:GoalEnv", kwargs=r["kwargs"],
                               max_episode_steps=r["max_episode_steps"])
            done.append(name)
    if left_out:
        by_reason = {}  # the ids of one plugin left out for one reason (their messages differ in the id alone)
        for env_id, why in left_out.items():
            by_reason.setdefault(why.replace(f" '{env_id}'", ""), []).append(f"{namespace}/{env_id}")
        lines = [f"  {', '.join(names)}: {why}" for why, names in by_reason.items()]
        warnings.warn(f"aacher.gym.register(): {len(left_out)} env ids not registered, as gymnasium.make could not "
                      "make them without arguments:\n" + "\n".join(lines), stacklevel=2)
    return done
