"""The ``modworm`` command line: a thin layer that turns strings into modworm objects.

Run ``modworm --help`` or ``modworm COMMAND --help`` for the commands and examples.
Every command exits 0 on success, 2 on bad input (the message says what to fix), 3
when a simulation blew up (the partial result is saved next to ``--out``), 130 on
Ctrl-C and 143 on SIGTERM (a run keeps what it computed: ``NAME.partial.nc``).

One module per command (:data:`COMMANDS`), each with ``EXAMPLES``,
``add_parser(subparsers)`` and ``run(args) -> int``; the flags they share are in
:mod:`modworm.cli._flags`. A command module imports the heavy packages (NumPy, JAX,
xarray and the modworm packages built on them) inside ``run``, so that ``modworm
--help`` starts at once; each such import is marked ``# heavy: loaded when the
command runs``.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from collections.abc import Sequence

from modworm import __version__
from modworm._compile_setup import CLI_XLA_OPTIONS, enable_compile_cache, with_cli_xla_flags
from modworm._errors import (
    ModwormError,
    SimulationBlowUpError,
    SimulationInterrupted,
    Terminated,
)
from modworm._progress import end_line
from modworm.cli import (
    analyze,
    animate,
    bench,
    connectome,
    ensemble,
    explore,
    export,
    fit,
    muscle_map,
    neurons,
    plot,
    report,
    scenario,
    simulate,
    survey,
    validate,
    variations,
)
from modworm.cli import run as run_command
from modworm.cli._flags import FORMATTER, flag_note

__all__ = ["COMMANDS", "main"]

log = logging.getLogger("modworm")

#: The command modules, in the order ``modworm --help`` lists them (``survey`` adds
#: ``survey`` and ``results``).
COMMANDS = (
    simulate,
    connectome,
    muscle_map,
    plot,
    neurons,
    animate,
    run_command,
    scenario,
    explore,
    bench,
    analyze,
    survey,
    ensemble,
    export,
    fit,
    validate,
    report,
    variations,
)

EXAMPLES = """examples:
  modworm run gentle-posterior --out run.nc --video run.mp4
  modworm simulate neural --preset gentle-posterior --out n.nc --raster n.png
  modworm COMMAND --help"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="modworm",
        description="Modular whole-animal simulation of C. elegans (modWorm base model).",
        epilog=EXAMPLES,
        formatter_class=FORMATTER,
    )
    p.add_argument("--version", action="version", version=f"modworm {__version__}")
    p.add_argument(
        "--log-level",
        default="WARNING",
        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
        help="logging level",
    )
    p.add_argument(
        "--no-compile-cache",
        action="store_true",
        help="do not keep compiled programs between runs (default: kept in the user cache "
        "directory, e.g. ~/.cache/modworm/jax, so that a repeated run starts in about a "
        "second; also off with MODWORM_NO_COMPILE_CACHE=1)",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return p


#: Thread-count variables of the BLAS libraries NumPy, SciPy and jaxlib's LAPACK use,
#: set to 1 by the command line unless the user set them: with several threads their
#: reductions round differently on different core counts, and the loop amplifies it.
_SINGLE_THREAD_BLAS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


#: XLA CPU options set by the command line (each unless XLA_FLAGS sets that flag
#: already): the fusion emitters off and small native while loops (docs/integrator.md,
#: "Cost"; modworm._compile_setup.CLI_XLA_OPTIONS).
CLI_XLA_FLAGS = " ".join(CLI_XLA_OPTIONS)


def _on_sigterm(signum, frame) -> None:
    raise Terminated()


def _interrupted(e: BaseException) -> int:
    """Say that the command was stopped (on its own line) and what was kept; 130 or 143."""
    end_line()  # the message starts on its own line, not after a progress line
    term = isinstance(e, Terminated) or getattr(e, "signal_name", "") == "SIGTERM"
    how = "terminated (SIGTERM)" if term else "interrupted (Ctrl-C)"
    if isinstance(e, SimulationInterrupted):
        if e.saved_to is not None:
            print(f"modworm: {how} at t = {e.time_s:.4f} s; the partial result (status "
                  f"\"interrupted\") was saved to:\n{e.saved_to}", file=sys.stderr)  # fmt: skip
        else:
            print(f"modworm: {how} at t = {e.time_s:.4f} s; nothing was saved (no --out).",
                  file=sys.stderr)  # fmt: skip
    else:
        print(f"modworm: {how}", file=sys.stderr)
    sys.stderr.flush()
    return 143 if term else 130


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``modworm`` command; returns the exit code.

    SIGTERM is turned into an exception (:class:`~modworm._errors.Terminated`) so that a
    run stops between two chunks and keeps its partial result, as on Ctrl-C.
    """
    if "jax" not in sys.modules:  # only effective before JAX starts
        os.environ["XLA_FLAGS"] = with_cli_xla_flags(os.environ.get("XLA_FLAGS"))
    # the same result on any number of cores: BLAS (LAPACK's solves of the engine's
    # start-up) single-threaded; batches parallelise over worms (docs/engine.md)
    for var in _SINGLE_THREAD_BLAS:
        os.environ.setdefault(var, "1")
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except (ValueError, OSError, AttributeError):  # not the main thread, or no SIGTERM
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _jax_free(args: argparse.Namespace) -> bool:
    """Whether the command imports no JAX (its parser's ``set_defaults(jax_free=True)``,
    or a test of its arguments: the commands that list or describe, ``connectome
    export``): then the compilation cache is left to the environment variables JAX
    reads if it is imported later (:func:`~modworm._compile_setup.enable_compile_cache`),
    and the command starts without JAX's import (``tests/test_cli_start_up.py``)."""
    free = getattr(args, "jax_free", False)
    return bool(free(args) if callable(free) else free)


def _main(argv: Sequence[str] | None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not args.no_compile_cache:
        enable_compile_cache(defer=_jax_free(args))
    args.argv = list(sys.argv[1:] if argv is None else argv)  # recorded by survey stores
    logging.basicConfig(level=getattr(logging, args.log_level), format="%(levelname)s %(message)s")
    try:
        return int(args.func(args) or 0)
    except SimulationBlowUpError as e:
        end_line()  # the message starts on its own line, not after a progress line
        print(f"modworm: simulation blew up: {e}", file=sys.stderr)
        return 3
    except ModwormError as e:
        end_line()
        print(f"modworm: error: {e}{flag_note(e, args)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM (Terminated), SimulationInterrupted
        return _interrupted(e)
