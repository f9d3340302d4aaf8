"""Command-line interface: ``eha-analysis COMMAND [options]``.

Each command lives in a module that provides ``add_commands(subparsers)``;
the modules are listed in :data:`COMMAND_MODULES`. Commands return a process
exit code. Errors derived from :class:`~eha_analysis.infra.errors.EHAError` are
printed as one line on stderr (``error: ...``) with exit code 2, never as a
traceback. Ctrl-C (SIGINT) and SIGTERM, also inside a compiled run, end a command
with ``error: interrupted`` and exit code 130 or 143 after its cleanup
(:mod:`eha_analysis.infra.stops`).

Every command has ``--json`` (one JSON object on stdout; progress and warnings on
stderr), ``--quiet`` (no progress bars or progress lines) and ``--progress`` (bars
even when stderr is not a terminal; by default they show on a terminal only), and an
Examples block in its ``--help`` (:mod:`eha_analysis.cli.examples`). A command that
needs an optional extra (``pip install 'eha-analysis[report]'``, ...) says which in one
line and exits with code 2 (:mod:`eha_analysis.cli.extras`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from eha_analysis import __version__
from eha_analysis.cli import extras
from eha_analysis.infra import stops
from eha_analysis.infra.errors import EHAError
from eha_analysis.infra.files import json_dumps
from eha_analysis.infra.parallel import PROGRESS_ENV

#: Modules that contribute subcommands (each has ``add_commands(subparsers)``).
COMMAND_MODULES = [
    "eha_analysis.cli.foundation",
    "eha_analysis.cli.closedloop",
    "eha_analysis.cli.batch",
    "eha_analysis.cli.linear",
    "eha_analysis.cli.theorems",
    "eha_analysis.cli.robustness",
    "eha_analysis.cli.calibrate",
    "eha_analysis.cli.export",
    "eha_analysis.cli.depth",
    "eha_analysis.cli.paths",
]


def print_json(obj):
    """Print one JSON object on stdout."""
    print(json_dumps(obj))


def add_params_option(parser):
    """The common ``--params FILE`` option."""
    parser.add_argument("--params", metavar="FILE", default=None,
                        help="TOML file overriding the paper preset (tables [plant], [mismatch], "
                             "[scenario.*], [simulation]; keys as printed by 'params --json'), "
                             "or the name of a preset shipped with the package (e.g. "
                             "paper-calibrated; 'params --list-presets' lists them)")


SUBSTEPS_HELP = ("RK4 sub-steps of the plant per 1 ms sample (default 2: Table 2 metrics "
                 "within 4e-5 of 160 sub-steps; 4: within 2e-6; see benchmarks/accuracy.py)")


def add_engine_option(parser):
    """The common ``--engine python-control|fast`` option (:func:`eha_analysis.simulation.run.simulator`)."""
    parser.add_argument("--engine", choices=("fast", "python-control"), default="fast",
                        help="fast (the default, as in the Python API: one compiled loop of "
                             "the same functions, about 25 ms per 30 s run) or python-control "
                             "(the reference made of python-control blocks, about 4 s per "
                             "run); the results are bitwise equal")


def add_executor_options(parser):
    """The common ``--workers K`` and ``--dask-scheduler ADDRESS`` options."""
    parser.add_argument("--workers", type=int, default=None, metavar="K",
                        help="local worker processes (default: all cores; 1: this process; "
                             "more than the cores needs --yes-large; never more than the "
                             "runs)")
    parser.add_argument("--dask-scheduler", default=None, metavar="ADDRESS",
                        help="run the tasks on a dask.distributed cluster, e.g. tcp://host:8786")


def executor_from(args):
    """The executor of ``--workers`` / ``--dask-scheduler`` (validated)."""
    from eha_analysis.infra.errors import ParameterError
    from eha_analysis.infra.parallel import make_executor
    from eha_analysis.simulation import engine  # deferred: numba, only for the command that runs

    if args.dask_scheduler is not None:
        extras.require("dask", "--dask-scheduler")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers {args.workers}: must be a whole number >= 1")
    return make_executor(args.workers, args.dask_scheduler, warmup=engine.warmup,
                         allow_large=getattr(args, "yes_large", False))


def add_step_timeout_option(parser):
    """The common ``--step-timeout S`` option: the time limit of a user controller's run."""
    parser.add_argument("--step-timeout", type=float, default=None, metavar="S",
                        help="time limit of each run of a user controller [s]: a step function "
                             "that never returns ends the run with one line after S seconds "
                             "(default: 60 s plus 20 times the run's estimated time, about 64 "
                             "s for a 30 s run on the fast engine); see "
                             "eha_analysis.simulation.user")


def add_duration_option(parser, what="the run"):
    """The common ``--duration T`` option: simulate only the first T seconds."""
    parser.add_argument("--duration", type=float, default=None, metavar="T",
                        help=f"simulate only the first T seconds of {what} [s] (default: the "
                             "whole scenario, simulation.duration)")


def add_out_json_options(parser, writes):
    """The common ``--out DIR`` (what the command ``writes`` there) and ``--json`` options."""
    parser.add_argument("--out", metavar="DIR", default=None, help=f"write {writes} to DIR")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def checked_config(args):
    """``--out`` checked before any work (the command must not end in an error there), then
    the parameter set of ``--params``."""
    from eha_analysis.core.params import load_config
    from eha_analysis.infra.files import check_output

    if args.out is not None:
        check_output(args.out, "dir")
    return load_config(args.params)[0]


def add_substeps_option(parser):
    """The common ``--substeps N`` option (overrides ``[simulation] substeps``)."""
    parser.add_argument("--substeps", type=int, default=None, metavar="N", help=SUBSTEPS_HELP)


def with_substeps(cfg, args):
    """``cfg`` with ``--substeps`` applied (validated like the TOML key)."""
    n = getattr(args, "substeps", None)
    return cfg if n is None else cfg.with_overrides({"simulation": {"substeps": n}})


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr (exit 2), like ours.

    argparse prints the usage block and then the error; a wrong option value
    (``--duration abc``) is one ``error:`` line here, naming the command and
    pointing to its ``--help``. Subcommand parsers are of the same class.
    """

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see '{self.prog} --help')\n")


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, but an epilog that starts with 'examples:' keeps its lines."""

    def _fill_text(self, text, width, indent):
        if text.startswith("examples:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def version_text() -> str:
    """``eha-analysis --version``: ours and the versions of the libraries results depend on
    (read from the installed metadata, importing none of them)."""
    from eha_analysis.infra.provenance import library_versions

    libs = {k: v for k, v in library_versions().items() if k not in ("python", "eha_analysis")}
    return (f"eha-analysis {__version__} (Python {sys.version.split()[0]}; "
            + ", ".join(f"{k} {v}" for k, v in libs.items()) + ")")


class VersionAction(argparse.Action):
    """``--version``: :func:`version_text` as one line on stdout, exit 0."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(version_text())
        parser.exit(0)


def add_output_options(parser):
    """``--json`` (where the command has none yet), ``--quiet`` and ``--progress``."""
    have = {s for a in parser._actions for s in a.option_strings}
    if "--json" not in have:
        parser.add_argument("--json", action="store_true",
                            help="print the result as one JSON object on stdout (progress "
                                 "and warnings go to stderr)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--quiet", "-q", action="store_true",
                       help="no progress bars or progress lines on stderr (errors and "
                            "warnings still show)")
    group.add_argument("--progress", action="store_true",
                       help="progress bars even when stderr is not a terminal (by default "
                            "they show on a terminal only)")


def build_parser() -> argparse.ArgumentParser:
    from eha_analysis.cli.examples import EXAMPLES, epilog

    parser = OneLineParser(
        prog="eha-analysis",
        description="Workbench for the underwater electro-hydrostatic actuator of Nie et al., "
                    "Electronics 2022, 11, 1286: plant model, observers, controllers, linear "
                    "analysis, theorem checks and reports. All quantities in SI units. "
                    "'eha-analysis COMMAND --help' explains a command, with examples.",
        epilog=epilog(["eha-analysis table2", "eha-analysis simulate --controller C2 --json",
                       "python -m eha_analysis linearize --position 0.15 --model full",
                       "eha-analysis report --out reports"]),
        formatter_class=HelpFormatter)
    parser.add_argument("--version", action=VersionAction, nargs=0,
                        help="print the version (and those of python-control, numpy, scipy, "
                             "sympy, numba) and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_commands(sub)
    for name, p in sub.choices.items():
        add_output_options(p)
        if p.epilog is None and name in EXAMPLES:  # a command without any: the tests fail
            p.epilog = epilog(EXAMPLES[name])
        if p.formatter_class is argparse.HelpFormatter:
            p.formatter_class = HelpFormatter
    return parser


def main(argv=None) -> int:
    with stops.terminate_as_interrupt():  # SIGTERM cleans up as Ctrl-C does (infra.stops)
        try:
            return _main(argv)
        except KeyboardInterrupt as exc:  # also during the parsing and the imports
            print("error: interrupted", file=sys.stderr)
            return stops.exit_code(exc)


def _main(argv) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    limit = getattr(args, "step_timeout", None)
    progress_before = os.environ.get(PROGRESS_ENV)
    if args.quiet or args.progress:  # the environment reaches the worker processes too
        os.environ[PROGRESS_ENV] = "never" if args.quiet else "always"
    try:
        if limit is not None:
            from eha_analysis.simulation import user  # deferred: numpy

            user.set_step_timeout(limit)
        return int(args.func(args) or 0)
    except EHAError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # an optional package the command's checks missed
        line = extras.missing_line(exc, args.command)
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C (130) or SIGTERM (143); cleanup has run
        print("error: interrupted", file=sys.stderr)
        return stops.exit_code(exc)
    except BrokenPipeError:  # the reader went away (e.g. piped into head): not an error
        try:
            sys.stdout = open(os.devnull, "w")  # nothing more to flush at exit
        except OSError:
            pass
        return 0
    except OSError as exc:  # a file operation outside infra.files' checked writes
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    finally:
        if progress_before is None:
            os.environ.pop(PROGRESS_ENV, None)
        else:
            os.environ[PROGRESS_ENV] = progress_before
        if limit is not None and "eha_analysis.simulation.user" in sys.modules:
            sys.modules["eha_analysis.simulation.user"].set_step_timeout(None)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
