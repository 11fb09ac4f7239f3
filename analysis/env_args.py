"""What the scripts that play a Fetch-like env share: the options --env, a repeatable --set KEY=VALUE and, where a
script takes it, --urdf; the env made from them; and, for those that play a saved agent, the checkpoint options
and the agent loaded from them. A bad option, setting or checkpoint is an error (exit 1) that names it, not a
traceback."""

import sys

import aacher


def add(ap, env_help=None, urdf_help=None):
    """Adds --env (default FetchPickAndPlace) and --set to the parser, and --urdf where urdf_help is given."""
    if urdf_help:
        ap.add_argument("--urdf", help=urdf_help)
    ap.add_argument("--env", default="FetchPickAndPlace", help=env_help)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an env setting, e.g. assets=DIR for the MujocoFetch tasks (repeatable)")


def scalar(text):
    """A --set value as the CLI's --set reads an unquoted YAML scalar: a number, true/false, else the string."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text, text)


def make(prog, args):
    """The env the parsed options name; exits with '<prog>: <why>' where they are bad (also an --episodes below 1,
    where the script has that option)."""
    if getattr(args, "episodes", 1) < 1:
        sys.exit(f"{prog}: --episodes must be at least 1, got {args.episodes}")
    settings = {"urdf": args.urdf} if getattr(args, "urdf", None) else {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq or not key:
            sys.exit(f"{prog}: --set takes KEY=VALUE, got '{item}'")
        settings[key] = scalar(value)
    try:  # a bad setting raises aacher.ConfigError (a ValueError), a plugin's failure RuntimeError
        return aacher.make(args.env, **settings)
    except (ValueError, RuntimeError) as e:
        sys.exit(f"{prog}: {e}")


def add_checkpoint(ap, episodes):
    """Adds the positional checkpoint; --episodes, how many to play (default episodes); --layernorm and
    --buffer-size, the agent settings it was saved with; and --trained-on, to play a checkpoint of another env with
    the same spaces (e.g. from MuJoCo on Bullet)."""
    ap.add_argument("checkpoint")
    ap.add_argument("--episodes", type=int, default=episodes)
    ap.add_argument("--layernorm", action="store_true", help="the checkpoint was made with LayerNorm")
    ap.add_argument("--buffer-size", type=int, default=19000000, help="the run's agent.buffer_size")
    ap.add_argument("--trained-on", metavar="ENV_ID",
                    help="the env the checkpoint was trained on, where it is not --env (it needs --env's spaces)")


def load_agent(prog, env, args):
    """The DDPG+HER agent of the parsed checkpoint options, for env; exits with '<prog>: <why>' where it fails."""
    try:  # a bad agent setting raises aacher.ConfigError (a ValueError), a load's failure RuntimeError
        agent = aacher.make_agent("ddpg_her", env, trained_on=args.trained_on, layernorm=args.layernorm,
                                  buffer_size=args.buffer_size)
        agent.load(args.checkpoint)
    except (ValueError, RuntimeError) as e:
        sys.exit(f"{prog}: {e}")
    return agent
