"""Resumable SQLite stores of records, and the digest of the code behind them.

`RecordStore` is the machinery; `ResultStore` is the benchmark's store and
`agents.field.store.FieldStore` the field study's, each a few declarations on top of it.

A store is ``DIR/<store_name>`` (stdlib `sqlite3`, WAL journal) holding tables of frozen
dataclass records (`Table`: the record type and its primary key; the columns and their
SQL types follow from the dataclass fields). Each record is inserted and committed by the
main process as soon as its task returns; a task whose record exists is not run again. A
``meta`` table keeps the configuration's canonical JSON and hash and a digest of the code
that produces records (`code_digest`); a store made by a different configuration or by
different code is refused, never mixed in. Killing the run at any moment (even SIGKILL)
and rerunning the same command resumes where it stopped.

One run at a time: a run holds an exclusive `fcntl.flock` on ``DIR/run.lock`` from
`RecordStore.open` to `RecordStore.close` (the kernel drops it when the process dies, even
by SIGKILL); a second run on the same directory is refused with a message naming the
first one's pid. Reading (`RecordStore.read`, reports) takes no lock.

Damage (a blob that does not decompress, a NULL where a value must be): every reader
names the record and says how to recompute it; ``... --repair`` deletes the damaged
records (`RecordStore.damaged`, `RecordStore.delete`) and runs them again.

Column types (the dataclass field's annotation): ``str``, ``str | None``, ``int``,
``bool``, ``float`` (NaN is stored as NULL), ``tuple[float, ...]`` (JSON text),
``tuple[dict, ...]`` (zlib-compressed JSON), ``np.ndarray`` (zlib-compressed float32,
``metadata={"width": W}`` columns, 2 by default); a ``str`` field with
``metadata={"compressed": WHAT}`` holds a JSON object, stored zlib-compressed.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sqlite3
import tempfile
import time
import zlib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from agents.bench.config import BenchmarkConfig, BenchmarkError, config_diff
from agents.bench.evaluation import EpisodeRecord, MapRecord

STORE_NAME = "results.sqlite"
LOCK_NAME = "run.lock"

#: The code that produces benchmark records, relative to the repository root: the env,
#: the planners, the policies, env construction, the rollout loop and the evaluation.
#: Reports, plots, the store layout (versioned by `STORE_VERSION`) and the CLI can change
#: freely. An entry is a file, a folder (its ``*.py`` files) or a glob pattern.
CODE_PATHS = (
    "lunar_nav_env",
    "planners",
    "agents/policies",
    "agents/envs.py",
    "agents/rollout.py",
    "agents/bench/evaluation.py",
)
#: Files under `CODE_PATHS` that produce no record (drawing frames).
CODE_EXCLUDED = ("lunar_nav_env/rendering.py",)
_ROOT = Path(__file__).resolve().parents[2]


def code_files(root: str | Path | None = None, paths: tuple[str, ...] = CODE_PATHS) -> list[Path]:
    """The files `code_digest` reads, in `paths` order (see `CODE_PATHS`)."""
    root = _ROOT if root is None else Path(root)
    files: list[Path] = []
    for rel in paths:
        p = root / rel
        if any(c in rel for c in "*?["):
            files += sorted(root.glob(rel))
        else:
            files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    return [f for f in files if f.relative_to(root).as_posix() not in CODE_EXCLUDED]


def code_digest(root: str | Path | None = None, paths: tuple[str, ...] = CODE_PATHS) -> str:
    """Digest of the source that produces records (`paths`; see `CODE_PATHS`)."""
    root = _ROOT if root is None else Path(root)
    h = hashlib.sha256()
    for f in code_files(root, paths):
        if f.exists():
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


# ------------------------------------------------------------------ column codecs


def encode_array(a: np.ndarray) -> bytes:
    """Compress an (N, W) array for the store (float32, zlib)."""
    return zlib.compress(np.ascontiguousarray(a, dtype="<f4").tobytes(), 6)


def decode_array(blob: bytes | None, width: int = 2) -> np.ndarray:
    """Inverse of `encode_array`: an (N, `width`) float64 array."""
    if not blob:
        return np.zeros((0, width))
    return np.frombuffer(zlib.decompress(blob), dtype="<f4").astype(np.float64).reshape(-1, width)


_SQL_TYPES = {
    "str": "TEXT",
    "str | None": "TEXT",
    "int": "INTEGER",
    "bool": "INTEGER",
    "float": "REAL",
    "tuple[float, ...]": "TEXT",
    "tuple[dict, ...]": "BLOB",
    "np.ndarray": "BLOB",
}


@dataclass(frozen=True)
class Column:
    """One column of a table: a field of the record dataclass."""

    name: str
    type: str
    width: int = 2
    compressed: str | None = None

    @property
    def sql_type(self) -> str:
        return "BLOB" if self.compressed else _SQL_TYPES[self.type]

    def encode(self, value: Any) -> Any:
        """The record's value as stored."""
        if self.compressed:
            return zlib.compress(value.encode(), 6)
        if self.type == "tuple[float, ...]":
            return json.dumps(list(value))
        if self.type == "tuple[dict, ...]":
            return zlib.compress(json.dumps(list(value)).encode(), 6)
        if self.type == "np.ndarray":
            return encode_array(np.asarray(value).reshape(-1, self.width))
        return value

    def decode(self, value: Any) -> Any:
        """A stored value as the record's; raises ValueError describing the damage."""
        t = self.type
        if t == "float":
            if value is None:  # sqlite stores NaN as NULL
                return math.nan
            if isinstance(value, (int, float)):
                return float(value)
        elif t == "str | None":
            if value is None or isinstance(value, str):
                return value
        elif value is None:
            raise ValueError("NULL")
        elif self.compressed:
            try:
                text = zlib.decompress(value).decode()
                if isinstance(json.loads(text), dict):
                    return text
            except (TypeError, zlib.error, UnicodeDecodeError, ValueError):
                pass
            raise ValueError(f"not a compressed {self.compressed}")
        elif t == "str":
            if isinstance(value, str):
                return value
        elif t == "int":
            if isinstance(value, int):
                return value
        elif t == "bool":
            if value in (0, 1):
                return bool(value)
        elif t == "tuple[float, ...]":
            try:
                times = json.loads(value)
                if isinstance(times, list) and all(isinstance(v, (int, float)) for v in times):
                    return tuple(float(v) for v in times)
            except (TypeError, ValueError):
                pass
            raise ValueError("not a list of numbers")
        elif t == "tuple[dict, ...]":
            try:
                items = json.loads(zlib.decompress(value))
                if isinstance(items, list) and all(isinstance(v, dict) for v in items):
                    return tuple(items)
            except (TypeError, zlib.error, ValueError):
                pass
            raise ValueError("not a compressed list of objects")
        elif t == "np.ndarray":
            try:
                if isinstance(value, bytes) and value:
                    return decode_array(value, self.width)
            except (zlib.error, ValueError):
                pass
            raise ValueError(f"not a compressed {self.width}-column array")
        raise ValueError(f"a {type(value).__name__} where {t} belongs")


@dataclass(frozen=True)
class Table:
    """A table of records: the record dataclass, its primary key and a word for messages.

    Attributes:
        record: a frozen dataclass; each field is a column (see the module docstring).
        keys: the primary key's fields.
        what: what one record is called in messages (``"episode"``).
    """

    record: type
    keys: tuple[str, ...]
    what: str

    @property
    def columns(self) -> dict[str, Column]:
        return {
            f.name: Column(
                f.name, str(f.type), f.metadata.get("width", 2), f.metadata.get("compressed")
            )
            for f in fields(self.record)
        }

    def ddl(self, name: str) -> str:
        cols = ", ".join(f"{c.name} {c.sql_type}" for c in self.columns.values())
        return f"CREATE TABLE IF NOT EXISTS {name} ({cols}, PRIMARY KEY ({', '.join(self.keys)}))"


# ------------------------------------------------------------------ the machinery


class RecordStore:
    """A resumable SQLite store of one directory (see the module docstring).

    Subclasses declare `STORE_NAME`, `TABLES`, `CONFIG` (a type with ``from_json``; its
    instances have ``to_json()``, ``digest`` and ``command(out)``), `CODE_PATHS`, `WHAT`
    and `ERROR`. Use `open` for a run (creates or checks the store, holds the run lock) and
    `read` for a report (read-only).
    """

    STORE_NAME: ClassVar[str] = STORE_NAME
    TABLES: ClassVar[dict[str, Table]] = {}
    CONFIG: ClassVar[Any] = BenchmarkConfig
    CODE_PATHS: ClassVar[tuple[str, ...]] = CODE_PATHS
    #: The command's name in messages (``lunar-nav benchmark``, ``lunar-nav field-study``).
    WHAT: ClassVar[str] = "benchmark"
    #: What changed when the code digest differs (for the message).
    CODE_WHAT: ClassVar[str] = "env, planners, policies or evaluation"
    ERROR: ClassVar[type[Exception]] = BenchmarkError

    def __init__(self, path: Path, conn: sqlite3.Connection, lock_fd: int | None = None) -> None:
        self.path = path
        self.conn = conn
        self._lock_fd = lock_fd

    @classmethod
    def code_digest(cls) -> str:
        """Digest of the code that produces this store's records."""
        return code_digest(paths=cls.CODE_PATHS)

    # -------------------------------------------------------------- opening
    @classmethod
    def open(cls, directory: str | Path, config: Any) -> RecordStore:
        """Open (or create) the store in `directory` for `config`, and take the run lock.

        Raises:
            ERROR: the directory cannot be written, another run holds it, or it holds a
                store of another configuration or made by other code.
        """
        directory = Path(directory)
        try:
            directory.mkdir(parents=True, exist_ok=True)
            # a probe of this process's own (two runs started at once on a new directory
            # shared one name, and the second's unlink found the first had removed it)
            with tempfile.TemporaryFile(dir=directory):
                pass
        except OSError as e:
            raise cls.ERROR(f"cannot write to {str(directory)!r}: {e.strerror or e}") from e
        lock_fd = cls._lock(directory)
        path = directory / cls.STORE_NAME
        digest = cls.code_digest()
        try:
            conn = sqlite3.connect(path, timeout=30.0)
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            with conn:
                conn.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
                for name, table in cls.TABLES.items():
                    conn.execute(table.ddl(name))
                # OR IGNORE: whoever inserts first defines the store; everyone compares.
                conn.executemany(
                    "INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)",
                    [
                        ("config_json", config.to_json()),
                        ("config_hash", config.digest),
                        ("code_digest", digest),
                        ("created", time.strftime("%Y-%m-%dT%H:%M:%S%z")),
                    ],
                )
        except sqlite3.Error as e:
            _unlock(lock_fd)
            raise cls.ERROR(f"cannot use {str(path)!r} as a results store: {e}") from e
        store = cls(path, conn, lock_fd)
        meta = store.meta()
        problem = None
        if meta.get("config_hash") != config.digest:
            diff = config_diff(meta.get("config_json") or "{}", config.to_json())
            problem = f"holds results of a different configuration ({diff})"
        elif meta.get("code_digest") != digest:
            problem = f"holds results made by different code ({cls.CODE_WHAT} changed since)"
        if problem:
            store.close()
            raise cls.ERROR(
                f"{str(directory)!r} {problem}; use another --out or delete that directory"
            )
        return store

    @classmethod
    def read(cls, directory: str | Path) -> RecordStore:
        """Open an existing store read-only.

        Raises:
            ERROR: no store in `directory`, or not a store of this kind.
        """
        path = Path(directory) / cls.STORE_NAME
        if not path.is_file():
            raise cls.ERROR(f"no {cls.WHAT} store in {str(directory)!r} (expected {path})")
        try:
            conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30.0)
            store = cls(path, conn)
            if not store.meta().get("config_json"):
                raise cls.ERROR(f"{str(path)!r} has no configuration; not a {cls.WHAT} store")
        except sqlite3.Error as e:
            raise cls.ERROR(f"cannot read {str(path)!r}: {e}") from e
        return store

    def close(self) -> None:
        self.conn.close()
        _unlock(self._lock_fd)
        self._lock_fd = None

    @classmethod
    def _lock(cls, directory: Path) -> int | None:
        """Take the run lock of `directory` (an exclusive flock on ``run.lock``), or refuse."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock; the store stays valid
            return None
        path = directory / LOCK_NAME
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise cls.ERROR(
                f"another lunar-nav {cls.WHAT} (pid {holder}) is running on "
                f"{str(directory)!r}; wait for it to finish, or use another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        return fd

    # -------------------------------------------------------------- meta
    def meta(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT key, value FROM meta").fetchall())

    @property
    def config(self) -> Any:
        return self.CONFIG.from_json(self.meta()["config_json"])

    # -------------------------------------------------------------- writing
    def insert(self, table: str, record: Any, replace: bool = False) -> bool:
        """Insert one record and commit; False if its key was already there (unless
        `replace`: then the stored one is replaced)."""
        cols = self.TABLES[table].columns
        row = {name: col.encode(getattr(record, name)) for name, col in cols.items()}
        marks = ", ".join("?" * len(row))
        verb = "INSERT OR REPLACE" if replace else "INSERT OR IGNORE"
        with self.conn:
            cur = self.conn.execute(
                f"{verb} INTO {table} ({', '.join(row)}) VALUES ({marks})", list(row.values())
            )
        return cur.rowcount == 1

    def delete(self, table: str, rowids: list[int]) -> None:
        """Delete rows of `table` by rowid (see `damaged`)."""
        with self.conn:
            self.conn.executemany(f"DELETE FROM {table} WHERE rowid=?", [(r,) for r in rowids])

    # -------------------------------------------------------------- reading
    def keys(self, table: str) -> set[tuple]:
        """The primary keys stored in `table`."""
        cols = ", ".join(self.TABLES[table].keys)
        return set(self.conn.execute(f"SELECT {cols} FROM {table}").fetchall())

    def records(
        self, table: str, skip: tuple[str, ...] = (), where: str = "", args: tuple = ()
    ) -> list[Any]:
        """Records of `table` in key order, the `skip` columns left at their defaults.

        Raises:
            ERROR: naming the first damaged record.
        """
        # Columns added since a store was made (their records have defaults) are read as
        # their defaults, so that reports of older stores still build.
        have = {r[1] for r in self.conn.execute(f"PRAGMA table_info({table})")}
        cols = [c for c in self.TABLES[table].columns if c not in skip and c in have]
        return [
            self.TABLES[table].record(**self._decode(table, rowid, raw))
            for rowid, raw in self._rows(table, cols, where, args)
        ]

    def _rows(self, table: str, columns: list[str], where: str = "", args: tuple = ()):
        """(rowid, raw columns) of `table`, key columns included, in key order."""
        keys = self.TABLES[table].keys
        cols = [*keys, *(c for c in columns if c not in keys)]
        sql = f"SELECT rowid, {', '.join(cols)} FROM {table} {where} ORDER BY {', '.join(keys)}"
        for rowid, *values in self.conn.execute(sql, args):
            yield rowid, dict(zip(cols, values, strict=True))

    def _decode(self, table: str, rowid: int, raw: dict[str, Any]) -> dict[str, Any]:
        """A stored row as record values; raises `ERROR` naming a damaged record."""
        columns = self.TABLES[table].columns
        out = {}
        for name, value in raw.items():
            try:
                out[name] = columns[name].decode(value)
            except ValueError as e:
                raise self.ERROR(self._damage_message(table, rowid, raw, name, e)) from None
        return out

    def _damage_message(
        self, table: str, rowid: int, raw: dict[str, Any], column: str, problem: Exception
    ) -> str:
        spec = self.TABLES[table]
        key = ", ".join(str(raw.get(k)) for k in spec.keys)
        try:
            rerun = self.config.command(str(self.path.parent)) + " --repair"
        except (self.ERROR, BenchmarkError, KeyError):  # a damaged configuration: in words
            rerun = f"lunar-nav {self.WHAT} with this directory's settings and --repair"
        return (
            f"{self.path}: the {spec.what} ({key}) (row {rowid}) is damaged ({column}: "
            f"{problem}); `{rerun}` deletes the damaged records and computes them again"
        )

    def damaged(self) -> dict[str, list[tuple[int, str]]]:
        """Every damaged row: table -> [(rowid, message)]."""
        out: dict[str, list[tuple[int, str]]] = {t: [] for t in self.TABLES}
        for table, found in out.items():
            for rowid, raw in self._rows(table, list(self.TABLES[table].columns)):
                try:
                    self._decode(table, rowid, raw)
                except self.ERROR as e:
                    found.append((rowid, str(e)))
        return out

    def check_damage(self, repair: bool) -> int:
        """Refuse a store with damaged records, or (`repair`) delete them; returns the count.

        Raises:
            ERROR: naming the first damaged record, when there are some and not `repair`.
        """
        damaged = self.damaged()
        n = sum(len(rows) for rows in damaged.values())
        if n and not repair:
            first = next(msg for rows in damaged.values() for _, msg in rows)
            more = f" ({n} damaged records in all)" if n > 1 else ""
            raise self.ERROR(first + more)
        for table, rows in damaged.items():
            self.delete(table, [rowid for rowid, _ in rows])
        return n


def _unlock(fd: int | None) -> None:
    if fd is not None:
        os.close(fd)  # closing the descriptor releases the flock


class ResultStore(RecordStore):
    """The SQLite store of one benchmark directory: ``episodes`` under ``(scenario, policy,
    seed)`` and ``maps`` under ``(scenario, seed)`` (`MapRecord.field_json` compressed)."""

    TABLES: ClassVar[dict[str, Table]] = {
        "episodes": Table(EpisodeRecord, ("scenario", "policy", "seed"), "episode"),
        "maps": Table(MapRecord, ("scenario", "seed"), "map"),
    }

    def add_episode(self, record: EpisodeRecord) -> bool:
        """Insert one episode and commit; False if its key was already there."""
        return self.insert("episodes", record)

    def add_map(self, record: MapRecord) -> bool:
        """Insert one map and commit; False if its key was already there."""
        return self.insert("maps", record)

    def episode_keys(self) -> set[tuple[str, str, int]]:
        return self.keys("episodes")

    def map_keys(self) -> set[tuple[str, int]]:
        return self.keys("maps")

    def episodes(self, with_trails: bool = False) -> list[EpisodeRecord]:
        """All episodes, sorted by (scenario, policy, seed).

        Raises:
            BenchmarkError: naming the first damaged record.
        """
        return self.records("episodes", skip=() if with_trails else ("trail",))

    def trail(self, scenario: str, policy: str, seed: int):
        """The walked trail of one episode ((T, 2) metres), or None if it is not stored."""
        where = "WHERE scenario=? AND policy=? AND seed=?"
        for rowid, raw in self._rows("episodes", ["trail"], where, (scenario, policy, seed)):
            return self._decode("episodes", rowid, raw)["trail"]
        return None

    def maps(self) -> dict[tuple[str, int], MapRecord]:
        """All maps by (scenario, seed).

        Raises:
            BenchmarkError: naming the first damaged record.
        """
        return {(m.scenario, m.seed): m for m in self.records("maps")}
