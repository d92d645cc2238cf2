"""`python -m secli` runs the command line (and so may the `secli` script: `main` below).

A SIGINT or SIGTERM while the command line's own modules import is held until they have
imported, then ends the process with one line and its exit code (130, 143): raised inside an
import, it would print a traceback."""

import signal
import sys


def main() -> None:
    """Import the command line with SIGINT and SIGTERM held, then run it."""
    received: list[int] = []
    held = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda signum, frame: received.append(signum)) for s in held}
    from secli.cli import main as run

    for s, handler in previous.items():
        signal.signal(s, handler)
    if received:
        print("interrupted while starting; nothing done", file=sys.stderr)
        sys.exit(128 + received[0])
    run()


if __name__ == "__main__":
    main()
