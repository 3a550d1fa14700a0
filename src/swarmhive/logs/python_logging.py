"""Python logging for the `swarmhive` command, configured once (cli.main).

Libraries (cflib, foxglove-sdk, dask, asyncio) log warnings and tracebacks of their own; on the
terminal they would precede, and bury, our one-line errors. So the root logger's only handler
keeps records (warnings and above, and `warnings.warn` through logging) in memory until a
command names its output folder (`log_to_file`): they then go to `<out>/swarmhive.log`, and
never to the terminal. A command that writes no folder drops them.
"""

from __future__ import annotations

import logging
import logging.handlers
from pathlib import Path

LOG_FILE = "swarmhive.log"
_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"
_BUFFERED = 10_000  # records held before a command names its folder


class _FolderFileHandler(logging.FileHandler):
    """A file handler that opens (and makes the folder of) its file at the first record."""

    def _open(self):
        Path(self.baseFilename).parent.mkdir(parents=True, exist_ok=True)
        return super()._open()


class _Buffer(logging.handlers.MemoryHandler):
    def shouldFlush(self, record: logging.LogRecord) -> bool:  # noqa: N802 - logging's name
        return self.target is not None or len(self.buffer) >= self.capacity


_buffer: _Buffer | None = None


def configure_logging(level: int = logging.WARNING) -> None:
    """Route every library's records at `level` and above to the buffer; safe to call twice."""
    global _buffer
    if _buffer is not None:
        return
    _buffer = _Buffer(capacity=_BUFFERED, flushLevel=logging.CRITICAL + 1)
    _buffer.setLevel(level)
    root = logging.getLogger()
    root.handlers = [_buffer]
    root.setLevel(level)
    logging.captureWarnings(True)


def log_to_file(out: Path) -> Path | None:
    """Send the buffered and all later records to `out/swarmhive.log` (made at the first
    record). None when logging is not configured (a library user's own setup stands)."""
    if _buffer is None:
        return None
    path = Path(out) / LOG_FILE
    handler = _FolderFileHandler(path, delay=True, encoding="utf-8")
    handler.setFormatter(logging.Formatter(_FORMAT))
    _buffer.setTarget(handler)
    _buffer.flush()
    return path
