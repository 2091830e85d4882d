"""The ``ppb`` command: list the environments, run demo episodes, and (from ``baselines``) train and evaluate.

Commands beyond ``envs`` and ``demo`` come from other installed packages, through the entry points of the group
``panda_precision_bench.commands``: the entry point's name is the command's name, and it refers to a function
``register(subparsers, name)`` that adds the command to ``ppb``'s subparsers, with ``func(args) -> exit code``
as its parser default. This package never imports them itself.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from importlib.metadata import EntryPoint, entry_points

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from panda_precision_bench.arguments import positive_int
from panda_precision_bench.precision import PRECISION_PRESETS
from panda_precision_bench.registry import TASKS, get_spec, table_rows


def markdown_table(rows: list[dict[str, object]]) -> str:
    """Rows of equal keys as a GitHub markdown table."""
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(row[key]) for key in header) + " |" for row in rows]
    return "\n".join(lines)


def envs_table_markdown() -> str:
    """The registry as the markdown table that the README shows."""
    rows = [{**row, "id": f"`{row['id']}`"} for row in table_rows()]
    return markdown_table(rows)


def presets_table_markdown() -> str:
    """The precision presets as the markdown table that the README shows."""
    rows = [
        {
            "preset": f"`{name}`",
            "distance_threshold (m)": value.distance,
            "rotation_threshold (rad)": value.rotation,
        }
        for name, value in PRECISION_PRESETS.items()
    ]
    return markdown_table(rows)


def _command_envs(args: argparse.Namespace) -> int:
    if args.markdown:
        print(envs_table_markdown(), presets_table_markdown(), sep="\n\n")
        return 0
    rows = table_rows()
    widths = {key: max(len(key), *(len(str(row[key])) for row in rows)) for key in rows[0]}
    for line in [{key: key for key in widths}, *rows]:
        print("  ".join(str(line[key]).ljust(width) for key, width in widths.items()).rstrip())
    return 0


class _CommandError(Exception):
    """Bad input or an unusable machine setup, reported by :func:`main` as one ``error: ...`` line."""


def _has_display() -> bool:
    """Whether a window can be opened: on Linux only with an X11 or Wayland display (other systems: assume so)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _choose_gl_backend(args: argparse.Namespace) -> None:
    """Make rendering work without a display: offscreen EGL for --video, a clear error for the --render window.

    gymnasium's MujocoRenderer reads MUJOCO_GL when it creates its OpenGL context (at the first render), so
    setting it here, before any env renders, is early enough; left unset it tries GLFW, which needs a display.
    """
    if args.render and not _has_display():
        raise _CommandError(
            "--render opens a window, but there is no display (DISPLAY and WAYLAND_DISPLAY are unset); "
            "record the episodes with --video OUT.mp4 instead"
        )
    if args.video and "MUJOCO_GL" not in os.environ and not _has_display():
        os.environ["MUJOCO_GL"] = "egl"
        print("note: no display, rendering offscreen with MUJOCO_GL=egl", file=sys.stderr)


def _check_rendering(env: gym.Env) -> None:
    """Render one frame, so that a missing OpenGL backend is one line of advice instead of a traceback."""
    try:
        env.unwrapped.render()
    except Exception as error:  # noqa: BLE001  (GLFW, EGL and OSMesa fail with unrelated exception types)
        backend = os.environ.get("MUJOCO_GL", "unset")
        raise _CommandError(
            f"cannot render with MUJOCO_GL={backend} ({type(error).__name__}: {error}); "
            "offscreen rendering needs EGL (MUJOCO_GL=egl, e.g. apt install libegl1) or OSMesa (MUJOCO_GL=osmesa)"
        ) from None


def _command_demo(args: argparse.Namespace) -> int:
    from panda_precision_bench.scripted import run_episode, scripted_policy

    get_spec(args.env)  # unknown ids fail here with the list of known ones
    kwargs = {"distance_threshold": args.distance_threshold, "rotation_threshold": args.rotation_threshold}
    kwargs = {key: value for key, value in kwargs.items() if value is not None}
    render_mode = "rgb_array" if args.video else ("human" if args.render else None)
    if render_mode is not None:
        _choose_gl_backend(args)
    env = gym.make(args.env, render_mode=render_mode, **kwargs)
    if render_mode is not None:
        _check_rendering(env)
    if args.policy == "scripted":
        policy = scripted_policy(env)
    else:
        env.action_space.seed(args.seed)
        policy = lambda _observation: env.action_space.sample()  # noqa: E731
    frames: list[np.ndarray] = []
    results = []
    for episode in tqdm(range(args.episodes), desc=f"{args.env} ({args.policy})", unit="episode"):
        if args.video:
            results.append(
                run_episode(env, policy, seed=args.seed + episode, after_step=lambda: frames.append(env.render()))
            )
        else:
            results.append(run_episode(env, policy, seed=args.seed + episode))
    env.close()
    success_any = np.mean([result["success_any"] for result in results])
    success_final = np.mean([result["success_final"] for result in results])
    base = env.unwrapped
    thresholds = f"distance_threshold={base.distance_threshold:g} m"
    if base.goal_layout.has_orientation:
        thresholds += f", rotation_threshold={base.rotation_threshold:g} rad"
    print(f"{args.env} {args.policy} policy, {args.episodes} episodes, {thresholds}")
    print(f"success rate (goal achieved at any step): {success_any:.3f}")
    print(f"success rate (at the final step):         {success_final:.3f}")
    if args.video:
        import imageio.v2 as imageio

        imageio.mimsave(args.video, frames, fps=env.metadata["render_fps"])
        print(f"video written to {args.video}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ppb", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    envs = commands.add_parser("envs", help="print the table of registered environments")
    envs.add_argument(
        "--markdown",
        action="store_true",
        help="print it, and the precision presets, as the README's markdown tables",
    )
    envs.set_defaults(func=_command_envs)

    demo = commands.add_parser("demo", help="run episodes with the scripted oracle or random actions")
    demo.add_argument("env", help=f"environment id, one of: {', '.join(TASKS)}")
    demo.add_argument("--policy", choices=("scripted", "random"), default="scripted")
    demo.add_argument("--episodes", type=positive_int, default=10)
    demo.add_argument("--seed", type=int, default=0, help="seed of the first episode (then +1 each)")
    demo.add_argument("--distance-threshold", type=float, help="success radius in metres")
    demo.add_argument("--rotation-threshold", type=float, help="success angle in radians (orientation tasks)")
    demo.add_argument("--video", metavar="OUT.mp4", help="record every episode into this video file")
    demo.add_argument("--render", action="store_true", help="show the episodes in the MuJoCo viewer")
    demo.set_defaults(func=_command_demo)

    add_plugin_commands(commands)
    return parser


#: The entry-point group of the commands that other packages add to ``ppb`` (``baselines``: train, eval, ...).
COMMANDS_GROUP = "panda_precision_bench.commands"


def add_plugin_commands(commands: argparse._SubParsersAction, plugins: Sequence[EntryPoint] | None = None) -> None:
    """Add the commands of the ``panda_precision_bench.commands`` entry points (or of ``plugins``), by name.

    A command whose package cannot be imported (the baselines need torch and SB3, which a minimal install may
    lack) is still listed; running it is a one-line error saying why it is unavailable.
    """
    if plugins is None:
        plugins = entry_points(group=COMMANDS_GROUP)
    for plugin in plugins:  # in the order of the packages' metadata
        if plugin.name in commands.choices:  # a plugin cannot replace envs, demo or an earlier plugin
            continue
        try:
            register = plugin.load()
            register(commands, plugin.name)
        except Exception as error:  # noqa: BLE001  (a broken plugin must not break the other commands)
            if plugin.name not in commands.choices:
                reason = f"{type(error).__name__}: {error}"
                baselines = plugin.value.startswith("baselines.")
                if isinstance(error, ModuleNotFoundError) and baselines and "pip install" not in reason:
                    reason += "; install the baselines: pip install 'panda-precision-bench[baselines]'"
                _add_unavailable(commands, plugin, reason)


def _add_unavailable(commands: argparse._SubParsersAction, plugin: EntryPoint, reason: str) -> None:
    """A stand-in for a command that could not be loaded: it takes any arguments and reports ``reason``."""
    message = f"ppb {plugin.name} is unavailable: cannot load {plugin.value} ({reason})"
    stub = commands.add_parser(plugin.name, help=f"unavailable: {reason}", prefix_chars="\0", add_help=False)
    stub.add_argument("args", nargs="*", help=argparse.SUPPRESS)  # any flags: the error says what is wrong
    stub.set_defaults(func=lambda _args: _fail(message))


def _fail(message: str) -> int:
    """Report bad input as the baselines' commands do: ``error: ...`` on stderr, exit code 2."""
    print(f"error: {message}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        code = args.func(args)
        sys.stdout.flush()  # a closed pipe (`ppb envs | head`) fails here, inside the try
        return code
    except (ValueError, _CommandError) as error:  # bad user input: say what is wrong, no traceback
        return _fail(str(error))
    except BrokenPipeError:
        # The reader went away: point stdout at devnull so that the flush at exit cannot fail again, and
        # exit as a command killed by SIGPIPE does (128 + 13), as `yes | head` does.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
