"""``python -m exo_pin``: the ``exo-pin`` command (Ctrl-C before or after the run: exit 130)."""

import signal
import sys


def _entry() -> int:
    try:
        from .cli import console_main

        code = console_main()
    except KeyboardInterrupt:
        print("exo-pin: interrupted: stopped on request (Ctrl-C)", file=sys.stderr)
        code = 130
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the run is over: a late Ctrl-C changes nothing
    return code


if __name__ == "__main__":
    sys.exit(_entry())
