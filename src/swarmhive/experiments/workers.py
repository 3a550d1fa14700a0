"""Campaign worker processes that never outlive their campaign.

Each worker watches a pipe whose only write end the campaign process holds: the pipe reads
end-of-file when the campaign closes it (Ctrl-C, an error) or when the campaign dies, even by
`kill -9`, and the worker then exits at once. Without the watch a killed campaign's workers
(children of multiprocessing's forkserver, not of the campaign) fly on, re-parented, and
keep the forkserver's resource tracker alive with them.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from multiprocessing.connection import Connection

ORPHANED_EXIT_CODE = 3  # a worker that exits because its campaign is gone


def campaign_lifeline(context) -> tuple[Connection, Connection]:
    """(read end for the workers' initializer, write end the campaign keeps open)."""
    return context.Pipe(duplex=False)


def watch_campaign(lifeline: Connection) -> None:
    """A worker's initializer: exit when `lifeline` reads end-of-file. Ctrl-C at a terminal
    reaches every process of the group; the campaign handles it and closes the lifeline, so
    the worker ignores SIGINT (no KeyboardInterrupt traceback from a worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_on_eof, args=(lifeline,), daemon=True,
                     name="swarmhive-campaign-watch").start()


def _exit_on_eof(lifeline: Connection) -> None:
    try:
        while True:
            lifeline.recv_bytes()  # the campaign never sends: this returns only at EOF
    except (EOFError, OSError):
        pass
    os._exit(ORPHANED_EXIT_CODE)  # no cleanup to run: the trial in flight is abandoned


def forkserver_context():
    # forkserver, not fork: a process forked from one that runs threads (a Dask client, a
    # progress bar, OpenCV's pool) can inherit a held lock and hang.
    return multiprocessing.get_context("forkserver")
