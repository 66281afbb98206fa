"""The ``topvnav`` command, installed by ``pip install ./python``: the same command line as
the ``topvnav`` binary of ``cargo install --path crates/topvnav-cli``, run by the extension.
"""

import signal
import sys


def main() -> None:
    """Runs ``topvnav`` with this process's arguments and exits with its status."""
    # Ctrl-C stops the run as it stops the binary (a rerun resumes where it stopped); the
    # interpreter's own handler would wait for the extension to return.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    from . import _native

    sys.exit(_native.cli(["topvnav", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
