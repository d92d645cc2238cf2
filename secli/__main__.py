"""`python -m secli` runs the command line (and so does the `secli` script: `main` below).

From its first line SIGINT and SIGTERM are held for the whole process (`secli.run.failures`):
one that comes while the command line imports and parses stops the command as it starts, with
one line and its exit code (130, 143); raised inside an import or Typer's dispatch, it would
print a traceback.  A second one ends the process at once, even inside a long XLA computation.
"""

import signal


def main() -> None:
    """Hold SIGINT and SIGTERM, import the command line, run it."""
    received: list[int] = []
    for s in (signal.SIGINT, signal.SIGTERM):  # before secli's first import: no moment unheld
        signal.signal(s, lambda signum, frame: received.append(signum))
    from secli.cli.entry import run_process

    run_process(received)


if __name__ == "__main__":
    main()
