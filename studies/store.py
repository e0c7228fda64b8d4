"""The result store: one directory per task key, written atomically, trusted only when sealed.

Layout: ``<root>/<key[:2]>/<key>/`` holds ``fields.npz`` and ``summary.json`` as
``sphch.run.write_result`` writes them (fields first, summary naming the fields'
SHA-256 last), then ``seal.json`` naming the key and the summary's SHA-256. A result
is read only if its seal, summary and fields all agree, so a file truncated by a
kill, corrupted on disk or left half-written is seen as missing and recomputed.

Writers take ``lock()``, an exclusive ``flock`` on ``<root>/.lock``: two study
processes on one folder take turns, and the lock dies with its holder (even on
SIGKILL), so there is never a stale lock to clear. Under the lock, temporary files
left by a killed writer are removed.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import sys
from contextlib import contextmanager
from pathlib import Path

from sphch.run import atomic_write, read_result, write_result


class Store:
    def __init__(self, root: str | Path):
        self.root = Path(root)

    def path(self, key: str) -> Path:
        return self.root / key[:2] / key

    def read(self, key: str) -> tuple[dict, dict] | None:
        """(summary, arrays) of a sealed, intact result, or None."""
        return read_result(self.path(key)) if self.summary(key) is not None else None

    def summary(self, key: str) -> dict | None:
        """The summary of a sealed result whose summary is intact (its arrays are checked by ``read``)."""
        d = self.path(key)
        try:
            seal = json.loads((d / "seal.json").read_text())
            blob = (d / "summary.json").read_bytes()
            if not isinstance(seal, dict) or seal.get("key") != key or \
                    seal.get("summary_sha256") != hashlib.sha256(blob).hexdigest():
                return None
            return json.loads(blob)
        except (OSError, ValueError):
            return None

    def has(self, key: str) -> bool:
        """Sealed, with summary and arrays intact (checked by hash, without unpacking the arrays)."""
        summary = self.summary(key)
        try:
            blob = (self.path(key) / "fields.npz").read_bytes()
        except OSError:
            return False
        return summary is not None and summary.get("fields_sha256") == hashlib.sha256(blob).hexdigest()

    def write(self, key: str, summary: dict, arrays: dict) -> None:
        d = self.path(key)
        (d / "seal.json").unlink(missing_ok=True)  # unsealed while its files change
        write_result(d, dict(summary, key=key), arrays)
        digest = hashlib.sha256((d / "summary.json").read_bytes()).hexdigest()
        atomic_write(d / "seal.json", json.dumps({"key": key, "summary_sha256": digest}).encode())

    @contextmanager
    def lock(self):
        """Exclusive use of the store by this process; waits (saying so) while another holds it."""
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "a+") as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                f.seek(0)
                holder = f.read().strip() or "another process"
                print(f"waiting for {self.root / '.lock'} (held by {holder})", file=sys.stderr, flush=True)
                fcntl.flock(f, fcntl.LOCK_EX)
            f.seek(0)
            f.truncate()
            f.write(f"pid {os.getpid()}")
            f.flush()
            self._remove_debris()
            try:
                yield self
            finally:
                f.seek(0)
                f.truncate()
                f.flush()
                fcntl.flock(f, fcntl.LOCK_UN)

    def _remove_debris(self) -> None:
        """Temporary files and unsealed directories: what a killed writer leaves (none is trusted)."""
        for tmp in self.root.glob("*/*/.*.tmp"):
            tmp.unlink(missing_ok=True)
        for d in self.root.glob("*/*"):
            if d.is_dir() and not (d / "seal.json").exists():
                shutil.rmtree(d, ignore_errors=True)
