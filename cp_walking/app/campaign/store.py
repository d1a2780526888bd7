"""Where a campaign keeps its finished runs: in memory, or in ``DIR/campaign.sqlite``.

Why SQLite (the standard library's ``sqlite3``) rather than Parquet:

* no dependency: it comes with Python, on every node and in CI;
* one transaction per finished run: a run is either in the file whole or not at all. A
  campaign killed with SIGKILL (or a power cut: ``synchronous=FULL``) loses at most the runs
  that had not finished, never a written one, and leaves no half-written row. Parquet files
  are written whole: per-run durability would mean one file per run or rewriting the file;
* WAL mode: readers (a second terminal looking at the progress, a test) read while the
  campaign writes, without blocking it;
* the rows are the results: the table is recomputed from them on every run of the command,
  so a resumed campaign's table is the same as an uninterrupted one's.

Only the parent process writes (the workers return their records to it). A run's key
(:func:`cp_walking.app.campaign.runs.run_key`) is the primary key: each run is stored once.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from cp_walking.app.campaign.runs import CampaignError

#: the store file inside ``--store DIR``
STORE_FILE = "campaign.sqlite"
#: the layout of the tables below; another value in a file: refused
SCHEMA_VERSION = "1"
_SCHEMA = (
    "CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)",
    # one row per finished run: its key, what it was (for a look with the sqlite3 shell), the
    # record (strict JSON), the wall time [s] and when it finished (UTC, ISO 8601)
    "CREATE TABLE IF NOT EXISTS runs (key TEXT PRIMARY KEY, plan TEXT NOT NULL, "
    "law TEXT NOT NULL, seed INTEGER NOT NULL, pushes TEXT NOT NULL, record TEXT NOT NULL, "
    "wall_time_s REAL NOT NULL, finished_at TEXT NOT NULL)",
)


class RunStore(Protocol):
    """The finished runs of a campaign, by key."""

    def keys(self) -> set[str]:
        """The keys of every stored run."""
        ...

    def records(self, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
        """The stored records of ``keys`` (those in the store), by key."""
        ...

    def put(self, record: dict[str, Any], wall_time_s: float) -> None:
        """Store one finished run (its ``key`` field is the key); a key already stored
        keeps its first record."""
        ...

    def close(self) -> None:
        """Release the store."""
        ...


class MemoryStore:
    """Runs kept in memory only (no ``--store``): lost when the command ends."""

    def __init__(self) -> None:
        self._records: dict[str, dict[str, Any]] = {}

    def keys(self) -> set[str]:
        return set(self._records)

    def records(self, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
        return {k: self._records[k] for k in keys if k in self._records}

    def put(self, record: dict[str, Any], wall_time_s: float) -> None:
        self._records.setdefault(record["key"], record)

    def close(self) -> None:
        pass


class SqliteStore:
    """Runs in ``folder/campaign.sqlite`` (module docstring); CampaignError if the folder or
    file cannot be used."""

    def __init__(self, folder: str | Path) -> None:
        self.path = Path(folder) / STORE_FILE
        try:
            Path(folder).mkdir(parents=True, exist_ok=True)
            self._conn = sqlite3.connect(self.path, timeout=30.0)
            self._conn.execute("PRAGMA journal_mode=WAL")
            self._conn.execute("PRAGMA synchronous=FULL")
            with self._conn:
                for statement in _SCHEMA:
                    self._conn.execute(statement)
                self._conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)",
                                   (SCHEMA_VERSION,))
            (version,) = self._conn.execute(
                "SELECT value FROM meta WHERE name = 'schema'").fetchone()
        except (OSError, sqlite3.Error) as exc:
            raise CampaignError(f"--store {folder}: cannot use {self.path}: {exc}") from exc
        if version != SCHEMA_VERSION:
            raise CampaignError(f"--store {folder}: {self.path} has store schema {version}, "
                                f"this version writes {SCHEMA_VERSION}: use another folder")

    def keys(self) -> set[str]:
        return {k for (k,) in self._conn.execute("SELECT key FROM runs")}

    def records(self, keys: Iterable[str]) -> dict[str, dict[str, Any]]:
        wanted = set(keys)
        return {k: json.loads(r) for k, r in self._conn.execute("SELECT key, record FROM runs")
                if k in wanted}

    def put(self, record: dict[str, Any], wall_time_s: float) -> None:
        row = (record["key"], record["plan"], record["law"], record["seed"], record["pushes"],
               json.dumps(record, allow_nan=False), float(wall_time_s),
               datetime.now(UTC).isoformat(timespec="milliseconds"))
        with self._conn:  # one transaction: committed (durably) when the block ends
            self._conn.execute("INSERT OR IGNORE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                               row)

    def close(self) -> None:
        self._conn.close()


def open_store(folder: str | Path | None) -> RunStore:
    """A :class:`SqliteStore` in ``folder``, or a :class:`MemoryStore` for None."""
    return MemoryStore() if folder is None else SqliteStore(folder)
