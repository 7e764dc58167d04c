"""What every subcommand shares: loading a program, reporting, exit codes."""
from __future__ import annotations

import os
import sys

import click

from animotion.diagnostics import AnimotionError, OutputError, SourceError

EXIT_OK, EXIT_FINDINGS, EXIT_USAGE = 0, 1, 2


def one_blas_thread() -> None:
    """For every animotion process, before anything imports numpy: OpenBLAS with one thread.

    Our arrays are small (a frame, a block of frames, a lint's sample windows), so
    OpenBLAS' worker threads (one per core, started as numpy loads, spinning after each
    call) only burn CPU: ~110 ms of CPU on another core at every start here (~0.27 s of
    CPU for a 0.17 s `import numpy`), taken from the motor process, from the other robots
    of a show and from a robot that rejoins. The user's own setting wins; in a process
    that has numpy already (a test, the language server) it changes nothing."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


_front_end = False  # a front-end command ran in this process: `finish` may skip the teardown


FRONT_END_GEN0 = 10_000  # a front-end process's young-generation threshold (CPython's is 700)


def front_end_process() -> None:
    """For a front-end command (lint, compile) in its own process.

    It builds a program's AST, model and diagnostics, keeps them to its end and exits:
    they are acyclic and freed by reference counting, yet every 700 new objects the
    cyclic collector walked the young ones again (and now and then all of them): ~8%
    of compiling 1000 actions. So it runs 14x less often; cycles are still collected.
    A collector the user switched off stays off; in a process that has numpy already
    (a test, the language server) it changes nothing."""
    global _front_end
    if "numpy" in sys.modules:
        return
    _front_end = True
    import gc

    gen0, gen1, gen2 = gc.get_threshold()
    if gen0:
        gc.set_threshold(max(gen0, FRONT_END_GEN0), gen1, gen2)


def finish(rc: int, whole_process: bool) -> None:
    """End with `rc` (SystemExit). When this process is the command (`whole_process`) and it
    ran a front-end command: without the interpreter's teardown. Its output is written and
    its files closed, and freeing the AST, the model and numpy object by object only delays
    the exit (~25 ms of a ~250 ms lint). The exit handlers still run and the standard
    streams are flushed first."""
    if not (whole_process and _front_end):
        sys.exit(rc)
    import atexit

    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)
    if run_exit_handlers is None:  # another interpreter: the usual exit
        sys.exit(rc)
    run_exit_handlers()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`lint | head`) or stream: nothing more to say
            pass
    os._exit(rc)


def run_guarded(cli: click.Group, argv: list[str] | None) -> int:
    """Run the click group; turn every failure into a message and an exit code."""
    try:
        # with standalone_mode=False click *returns* the code of a click Exit
        rc = cli.main(args=argv, prog_name="animotion", standalone_mode=False)
        return rc if isinstance(rc, int) else EXIT_OK
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.UsageError as e:
        e.show()
        return EXIT_USAGE
    except click.Abort as e:
        if isinstance(e.__cause__, KeyboardInterrupt):  # click turns Ctrl-C into Abort
            click.echo("interrupted", err=True)
            return 130
        click.echo("aborted", err=True)
        return EXIT_FINDINGS
    except SourceError as e:
        click.echo(e.render(), err=True, nl=False)
        return EXIT_FINDINGS
    except OutputError as e:  # the output's place, not the program: like a usage error
        click.echo(f"animotion: error: {e}", err=True)
        return EXIT_USAGE
    except AnimotionError as e:
        click.echo(f"animotion: error: {e}", err=True)
        return EXIT_FINDINGS
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        return 130
    except BrokenPipeError:
        # `animotion render ... | head`: stop quietly, as unix tools do
        sys.stderr.close()
        return EXIT_OK
    except Exception as e:  # a bug of ours: one line, no traceback unless asked
        if os.environ.get("ANIMOTION_DEBUG"):
            raise
        click.echo(f"animotion: internal error: {type(e).__name__}: {e} (set ANIMOTION_DEBUG=1 for a traceback)", err=True)
        return 3


def load_program(path: str):
    """(Plan, sources) for PATH. A compiled `.plan` loads without the compiler, so a
    robot's computer can `animotion run robot.plan` with no lark installed."""
    if path.endswith(".plan"):
        from animotion.runtime.plan import Plan

        return Plan.load(path), {path: ""}  # PlanError (with the path) if it cannot be read
    from animotion.compiler import build

    built = build(path)
    return built.plan, built.sources


def exit_with(code: int) -> None:
    raise click.exceptions.Exit(code)
