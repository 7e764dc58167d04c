"""`animotion preview PATH [--behaviour NAME | --scene NAME] [--rate HZ] [--seed N] [--filter NAME] [--host H] [--http-port P] [--allow-origin URL] [--no-open]`

A local web page: the robot drawn live, the curves of its DOFs over the last
10 s, and puppet controls (behaviour buttons, gaze and drive pads, rest,
filter). The runtime steps in this process in real time; the page talks to it
over HTTP (see docs/preview.md). Runs until Ctrl-C (exit 130).
"""
from __future__ import annotations

import threading

import click

from animotion.cli.common import exit_with, load_program
from animotion.cli.options import at_most_one_source, behaviour_option, deprecated_alias, filter_option, path_argument, rate_option, scene_option, seed_option
from animotion.diagnostics import AnimotionError


def _open_browser(url: str) -> None:
    # in a thread: a console browser or a slow desktop must not hold up the server
    def go() -> None:
        try:
            import webbrowser

            webbrowser.open(url)
        except Exception:  # no browser at all is fine: the URL is printed
            pass

    threading.Thread(target=go, name="animotion-preview-browser", daemon=True).start()


@click.command("preview")
@path_argument
@behaviour_option("Start with this behaviour.")
@scene_option("Play this scene (the controls still work on top of it).")
@rate_option
@seed_option
@filter_option
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to listen on (loopback by default).")
@click.option("--http-port", "port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="TCP port of the web page (0: pick a free one).")
@deprecated_alias("--port", "port", "--http-port", type=click.IntRange(0, 65535))  # `--port` is the serial URL elsewhere
@click.option("--allow-origin", "allow_origins", multiple=True, metavar="ORIGIN",
              help="Also answer pages at this origin, e.g. http://robot.local:8765 (repeatable). Off loopback "
                   "without it, every request needs the token in the printed URL.")
@click.option("--no-open", is_flag=True, help="Do not open a web browser; just print the URL.")
@click.option("--verbose", is_flag=True, help="Log every HTTP request to stderr.")
@click.option("--record", "record_path", metavar="TAKE.act",
              help="Where the page's Record button writes a take (a scene in .act text; docs/puppet.md).")
def command(path: str, behaviour: str | None, scene: str | None, rate: float, seed: int, filter_name: str | None,
            host: str, port: int, allow_origins: tuple[str, ...], no_open: bool, verbose: bool,
            record_path: str | None) -> None:
    """Preview PATH live in a web browser: the robot, its curves, puppet controls."""
    from animotion.preview.access import OriginError, parse_origin
    from animotion.preview.server import MAX_RATE, PreviewServer

    at_most_one_source(behaviour, scene)
    if not 0 < rate <= MAX_RATE:
        raise click.UsageError(f"--rate must be in (0, {MAX_RATE:g}] Hz")

    for origin in allow_origins:
        try:
            parse_origin(origin)
        except OriginError as e:
            raise click.UsageError(f"--allow-origin {e}") from None

    record = None
    if record_path is not None:
        from animotion.cli.recording import check_take, import_text

        check_take(record_path, path)
        record = (record_path, import_text(path, record_path))
    plan, _ = load_program(path)
    from animotion.runtime.realtime import LiveHeap, keep_heap

    keep_heap()  # freed memory is reused, not faulted in again inside a live frame
    heap = LiveHeap(1.0 / rate)
    try:
        server = PreviewServer(plan, source=path, rate=rate, seed=seed, behaviour=behaviour, scene=scene,
                               filter=filter_name, host=host, port=port, allow_origins=allow_origins, verbose=verbose,
                               record=record, heap=heap)
    except OSError as e:
        raise AnimotionError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None
    heap.start()  # primed: no garbage collection inside a live frame (realtime.py)

    import signal  # here, not at the top: `animotion --help` imports this module for its summary

    # SIGTERM ends the preview like Ctrl-C does (a CI job or `kill` stops it cleanly)
    def terminate(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    stopped = threading.Event()
    try:
        server.start()
        playing = f" playing {scene or behaviour}" if (scene or behaviour) else ""
        click.echo(f"preview of {path}{playing} at {server.page_url}  (Ctrl-C stops)")
        if server.access.token:
            click.echo(f"listening on {host}: every request needs the token in that URL"
                       " (on another machine, put this one's name in place of the address)", err=True)
        elif not server.loopback:
            click.echo(f"warning: listening on {host}: anyone who reaches it as {', '.join(allow_origins)}"
                       " can puppeteer the robot", err=True)
        if not no_open:
            _open_browser(server.page_url)
        while server.alive:
            stopped.wait(0.25)
        if server.session.failure:
            raise AnimotionError(f"the runtime stopped: {server.session.failure}")
    except KeyboardInterrupt:  # like every command: Ctrl-C (or SIGTERM) stops cleanly and exits 130
        click.echo("stopped", err=True)
        interrupted = True
    else:
        interrupted = False
    finally:
        server.stop()
        heap.stop()
        signal.signal(signal.SIGTERM, previous)
    if interrupted:
        exit_with(130)
