"""Command line: ``tpgmm-wbc run SCENARIO [EXPERIMENT] [options]`` and ``tpgmm-wbc sweep FILE``.

``tpgmm-wbc run SCENARIO --help`` lists a scenario's experiments and options. A run writes its
files into ``--out`` (default ``out/SCENARIO``), replacing the folder once the run is complete
(``metrics.json`` last), and prints a short summary (``--json``: all the metrics).

``tpgmm-wbc sweep FILE.yaml`` (or the name of a shipped sweep file) runs a parameter sweep of
a scenario into ``--out`` (default ``out/sweeps/<file stem>``), resumably: serially, in local
worker processes (the default) or on Ray (``docs/sweeps.md``).

Errors of the project's own types (bad input, malformed files) and of the operating system (a
folder that cannot be written) are reported in one line on stderr, exit status 1 (``--debug``:
the traceback instead); wrong arguments exit with status 2. The scenarios are imported only
to run, so ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib import import_module

from . import __version__
from .errors import TpgmmWbcError

#: The sweeping scenario's experiments, as :data:`tpgmm_wbc.scenarios.sweeping.EXPERIMENTS`
#: (kept here so that parsing imports no scenario; tests/test_cli.py checks they agree).
SWEEPING_EXPERIMENTS = ("reproduce", "perturb", "perturb_impedance", "extrapolate")
#: The shaking scenario's, as :data:`tpgmm_wbc.scenarios.shaking.EXPERIMENTS`.
SHAKING_EXPERIMENTS = ("reproduce", "ablation", "null_space")
#: The priorities scenario's, as :data:`tpgmm_wbc.scenarios.priorities.EXPERIMENTS`.
PRIORITIES_EXPERIMENTS = ("demonstrate", "reproduce", "transfer", "switch", "ablation")

#: The sweep command's executors, as :data:`tpgmm_wbc.sweeps.executors.EXECUTORS`.
SWEEP_EXECUTORS = ("serial", "local", "ray")

# Options of the run parser itself, not passed on to the scenario's run().
_COMMON = ("command", "scenario", "out", "json", "debug")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _at_least(minimum: int) -> Callable[[str], int]:
    def count(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected at least {minimum}, got {text!r}")
        return value

    return count


def _folder(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a folder, got an empty path")
    return text


def _experiment(parser: argparse.ArgumentParser, experiments: tuple[str, ...], help: str) -> None:
    """The optional positional ``experiment``: one of ``experiments`` or ``all`` (the default)."""
    parser.add_argument("experiment", nargs="?", default="all", choices=(*experiments, "all"), help=help)


def _duration(parser: argparse.ArgumentParser, default: str) -> None:
    """``--duration S`` of each reproduction (None: the scenario's ``default``, in words)."""
    parser.add_argument(
        "--duration",
        type=_positive,
        default=None,
        metavar="S",
        help=f"seconds of each reproduction (default: {default})",
    )


def _view_option(parser: argparse.ArgumentParser, runs: str) -> None:
    """``--view`` and ``--view-port``: the live browser viewer on ``runs``."""
    parser.add_argument(
        "--view",
        action="store_true",
        help=f"show {runs} live in the browser viewer, serving until Ctrl-C after "
        'the run (the extra: pip install "tpgmm-wbc[viewer]")',
    )
    parser.add_argument(
        "--view-port", type=_port, default=8080, metavar="PORT", help="the live viewer's port (default 8080)"
    )


def _sweeping(parser: argparse.ArgumentParser) -> None:
    _experiment(
        parser,
        SWEEPING_EXPERIMENTS,
        "reproduce: the demonstrated area; perturb: a push on the right hand, P = 1 against "
        "P = 2, on the stiff joint layer; perturb_impedance: the same push with the thesis's impedance "
        "loop; extrapolate: the area turned by -45 deg; all (default): the four",
    )
    parser.add_argument("--video", action="store_true", help="also save reproduce.mp4 and extrapolate.mp4")
    parser.add_argument(
        "--viewer", action="store_true", help="interactive MuJoCo viewer on the reproduction, where a display exists"
    )
    _view_option(parser, "the reproduce, extrapolate and perturb runs")
    _duration(parser, "the demonstrations' 8 s")


def _shaking(parser: argparse.ArgumentParser) -> None:
    _experiment(
        parser,
        SHAKING_EXPERIMENTS,
        "reproduce: three bottle poses seen in no demonstration; ablation: P = 1 with only the joint "
        "frame, and with only the bottle frame; null_space: the elbows learned in the palms' null space "
        "(5.17) against no elbow frame (runs the ablation too); all (default): the three",
    )
    parser.add_argument("--video", action="store_true", help="also save reproduce.mp4 (the first new bottle)")
    _view_option(parser, "the reproduce runs (the three new bottles)")
    _duration(parser, "the demonstrations' aligned duration + 0.5 s")
    parser.add_argument(
        "--demonstrations",
        dest="n_demonstrations",
        type=_at_least(2),
        default=10,
        metavar="N",
        help="scripted demonstrations, each for its own bottle pose (default 10)",
    )


def _priorities(parser: argparse.ArgumentParser) -> None:
    _experiment(
        parser,
        PRIORITIES_EXPERIMENTS,
        "demonstrate: the two strict-hierarchy demonstrations and the learned models only; reproduce: "
        "the models on G1 in MuJoCo, on a fixed base and on its feet; transfer: the same models on Talos; "
        "switch: a K > 1 model whose priority switches mid-task; all (default): these four; ablation (only "
        "when named, about 5 min): the thesis's reading against the stacks' saturation and per-task covariances",
    )
    _view_option(parser, "the reproduce, transfer and switch runs")


def _two_frames(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--components",
        dest="n_components",
        type=_at_least(1),
        default=4,
        metavar="K",
        help="TP-GMM components (default 4)",
    )


def _planar_priorities(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--pairs", type=_at_least(2), default=41, metavar="N", help="weight pairs from (1, 0) to (0, 1) (default 41)"
    )


def _talos_standing(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=_positive, default=10.0, metavar="S", help="simulated seconds (default 10)")
    parser.add_argument(
        "--radius", type=_positive, default=0.05, metavar="M", help="radius of the hand targets' circles (default 0.05)"
    )
    parser.add_argument("--frequency", type=_positive, default=0.5, metavar="HZ", help="their frequency (default 0.5)")
    parser.add_argument("--video", action="store_true", help="also save talos_standing.mp4")


@dataclass(frozen=True)
class _Scenario:
    help: str
    options: Callable[[argparse.ArgumentParser], None]


#: name -> the scenario (module ``tpgmm_wbc.scenarios.<name>``, with ``run(out_dir, ...)``
#: and ``summary(metrics) -> str``).
SCENARIOS = {
    "sweeping": _Scenario("bimanual sweeping on Talos in MuJoCo (thesis ch. 4)", _sweeping),
    "shaking": _Scenario(
        "G1 reaches, grasps and shakes a bottle, learned in configuration space (thesis ch. 5)", _shaking
    ),
    "priorities": _Scenario(
        "task priorities learned from demonstrations, G1 reaching with both hands (thesis ch. 6)",
        _priorities,
    ),
    "two_frames": _Scenario("a planar TP-GMM between two moving frames (thesis ch. 3)", _two_frames),
    "planar_priorities": _Scenario(
        "soft weighting of strict hierarchies on a planar 3-link arm (Figs. 6.9, 6.10)", _planar_priorities
    ),
    "talos_standing": _Scenario("Talos standing in MuJoCo physics, both hands on moving targets", _talos_standing),
}


def parser() -> argparse.ArgumentParser:
    """The command line's parser (imports no scenario)."""
    top = argparse.ArgumentParser(
        prog="tpgmm-wbc",
        description="Humanoid whole-body control from TP-GMM skills: run the scenarios end to end.",
        epilog="tpgmm-wbc run SCENARIO --help lists a scenario's experiments and options. Errors are "
        "reported in one line (exit status 1; --debug: the traceback); wrong arguments exit with status 2.",
    )
    top.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    top.add_argument("--debug", action="store_true", help="show the traceback of an error")
    commands = top.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = commands.add_parser(
        "run", help="run a scenario end to end", description="Run a scenario end to end; SCENARIO --help: its options."
    )
    scenarios = run.add_subparsers(dest="scenario", required=True, metavar="SCENARIO")
    for name, scenario in SCENARIOS.items():
        sub = scenarios.add_parser(name, help=scenario.help, description=f"{name}: {scenario.help}.")
        scenario.options(sub)
        sub.add_argument(
            "--out", type=_folder, default=None, metavar="DIR", help=f"output folder (default: out/{name})"
        )
        sub.add_argument("--json", action="store_true", help="print all the metrics as JSON instead of the summary")
        _debug_option(sub)
    _sweep_parser(commands)
    _view_parser(commands)
    return top


def _debug_option(parser: argparse.ArgumentParser) -> None:
    """``--debug`` after a command. SUPPRESS: a ``--debug`` before the command stays set."""
    parser.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show the traceback of an error"
    )


def _sweep_parser(commands) -> None:
    sweep = commands.add_parser(
        "sweep",
        help="run a parameter sweep of a scenario (resumable; local workers or Ray)",
        description="Run the unfinished cells of a sweep file; write one metrics.json per cell, results.csv "
        "and the figures into --out. A rerun skips finished cells. The format: docs/sweeps.md.",
    )
    sweep.add_argument("file", metavar="FILE", help="a sweep file (YAML) or the name of a shipped one")
    sweep.add_argument(
        "--out", type=_folder, default=None, metavar="DIR", help="output folder (default: out/sweeps/<file stem>)"
    )
    sweep.add_argument(
        "--executor",
        choices=SWEEP_EXECUTORS,
        default="local",
        help="serial: in this process; local (default): worker processes; ray: Ray tasks",
    )
    sweep.add_argument(
        "--workers",
        type=_at_least(1),
        default=None,
        metavar="N",
        help="processes computing, this one included: local, N-1 worker processes; a local Ray, N-1 CPUs "
        "(default: the CPU count)",
    )
    sweep.add_argument(
        "--ray",
        dest="ray_address",
        default=None,
        metavar="ADDRESS",
        help="run on the Ray cluster at ADDRESS (auto: the running one, or HOST:PORT, ray://HOST:10001); "
        "implies --executor ray",
    )
    sweep.add_argument("--retry-failed", action="store_true", help="run the cells that failed before again")
    _debug_option(sweep)


def _port(text: str) -> int:
    value = _at_least(1)(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"expected a port from 1 to 65535, got {text!r}")
    return value


def _view_parser(commands) -> None:
    view = commands.add_parser(
        "view",
        help='replay a recorded run in the browser (needs the extra: pip install "tpgmm-wbc[viewer]")',
        description="Serve a recorded run (runs/<experiment>.npz, or a scenario's output folder and --run) on a "
        "Viser server: the robot replaying its joint states, the attractors and their covariance ellipsoids, the "
        "hand paths, the task frames, the metrics. Blocks until Ctrl-C. docs/viewer.md.",
    )
    view.add_argument("path", metavar="PATH", help="a run file or a scenario's output folder")
    view.add_argument("--run", default=None, metavar="NAME", help="the folder's run to show (default: the first)")
    view.add_argument(
        "--ghost", default=None, metavar="PATH2", help="a second run (file or folder) drawn as a translucent ghost"
    )
    view.add_argument(
        "--ghost-run",
        default=None,
        metavar="NAME",
        help="the ghost's run in PATH2's folder (without --ghost: in PATH's folder, e.g. --ghost-run perturb_P2)",
    )
    view.add_argument("--port", type=_port, default=8080, help="the server's port (default 8080)")
    view.add_argument(
        "--host",
        default="127.0.0.1",
        help="the address to serve on (default 127.0.0.1, this machine only; e.g. 0.0.0.0 exposes it, with a warning)",
    )
    _debug_option(view)


def _view(args: argparse.Namespace) -> int:
    from .viewer.command import view

    return view(args.path, run=args.run, host=args.host, port=args.port, ghost=args.ghost, ghost_run=args.ghost_run)


def _one_line(error: BaseException) -> str:
    if isinstance(error, OSError) and error.strerror:
        text = error.strerror
        if error.filename is not None:
            text += f": {error.filename}"
        if error.filename2 is not None:
            text += f" -> {error.filename2}"
    else:
        text = str(error) or type(error).__name__
    return " ".join(line.strip() for line in text.splitlines() if line.strip())


def _run(args: argparse.Namespace) -> int:
    out = args.out or f"out/{args.scenario}"
    options = {key: value for key, value in vars(args).items() if key not in _COMMON}
    live = None
    if options.pop("view", False):
        from .viewer.live import LiveView

        live = LiveView(port=options.pop("view_port"), title=f"{args.scenario} (live)")
        print(f"live view: open {live.url} (it keeps serving after the run until Ctrl-C)", flush=True)
        options["live"] = live.observe
    options.pop("view_port", None)
    module = import_module(f".scenarios.{args.scenario}", __package__)
    try:
        metrics = module.run(out_dir=out, **options)
    except BaseException:
        if live is not None:
            live.close()
        raise
    files = metrics.get("files", [])
    wrote = f"wrote {out}/ ({len(files)} files, metrics.json last)"
    if args.json:
        json.dump(metrics, sys.stdout, indent=2, default=str)
        print()
        print(wrote, file=sys.stderr)
    else:
        print(module.summary(metrics))
        print(wrote)
    if live is not None:
        _keep_serving(live)
    return 0


def _keep_serving(live) -> None:
    """Serve the live view's last state until SIGINT (Ctrl-C) or SIGTERM."""
    from .viewer.command import serve_until_signal

    print(f"live view: still serving {live.url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    serve_until_signal(live.serve)
    print("live view: stopped", file=sys.stderr)


def _sweep(args: argparse.Namespace) -> int:
    import os

    from .sweeps.work import driver_thread_env

    # One thread per numerical library here too, set before numpy loads: a cell then computes
    # the same bits in this process (serial) as in a worker (local, ray).
    os.environ.update(driver_thread_env())
    from .sweeps import run_sweep, summary

    result = run_sweep(
        args.file,
        out=args.out,
        executor=args.executor,
        workers=args.workers,
        ray_address=args.ray_address,
        retry_failed=args.retry_failed,
    )
    print(summary(result))
    print(f"wrote {result.out}/")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = parser().parse_args(argv)
    try:
        return {"sweep": _sweep, "view": _view}.get(args.command, _run)(args)
    except (TpgmmWbcError, OSError) as error:
        if args.debug:
            raise
        print(f"tpgmm-wbc: error: {_one_line(error)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if args.debug:
            raise
        if args.command == "sweep":
            print("tpgmm-wbc: interrupted; the finished cells are kept (rerun to resume)", file=sys.stderr)
        else:
            print("tpgmm-wbc: interrupted; the output folder is as it was", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
