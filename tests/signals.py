"""Subprocesses that receive Ctrl-C as they would from a terminal."""

import signal


def interruptible() -> None:
    """A `preexec_fn`: SIGINT back to its default disposition in the child. A test run started
    in the background of a non-interactive shell inherits SIGINT ignored, and a Python started
    that way installs no KeyboardInterrupt handler: a test of Ctrl-C would then test nothing."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
