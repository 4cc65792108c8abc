"""A trial-rows file that grows as trials finish: JSON Lines or Parquet, resumable.

``evaluate --out FILE.jsonl`` or ``FILE.parquet`` writes one record per (preset, seed,
perturbation scale) as each run comes back, so an interrupted evaluation keeps what finished
and ``--resume`` runs only the rest. Either file is a table a dataframe reads directly
(``pandas.read_json(FILE, lines=True)``, ``pandas.read_parquet(FILE)``).

A record is a :class:`.monte_carlo.TrialRow` (``to_dict``) with, in every record,
``format`` (:data:`ROW_FORMAT`), ``schema_version`` and the settings the trial ran under
(:data:`SETTINGS`: the skill file's and the geometry file's sha256, and ``config``, the resolved
execution configuration as canonical JSON text, :func:`config_text`: the same in either format,
and a dataframe column of one type). Resuming under other settings is refused, naming the field
(a configuration's by its path in the tree, as ``--config-text`` names it: ``monitor``,
``controller.overrun``).

- JSON Lines: each record is appended and flushed as one line; a last line cut short by a
  crash is dropped on resume.
- Parquet (``pyarrow``, the ``parquet`` extra; an empty object is written as null, which
  Parquet cannot hold otherwise): the whole table is rewritten atomically after each run (a
  temporary renamed into place), so the file is always complete and readable; the file's
  metadata holds ``format`` and ``schema_version`` too. Rewriting is linear in the rows so far,
  which at thousands of rows costs milliseconds against the seconds a trial takes.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

from ..errors import InputError

#: ``format`` of every record.
ROW_FORMAT = "pbd_drake.trial_row"
#: Version of the record layout.
ROW_SCHEMA_VERSION = 1
#: The settings every record carries, and that a resumed run must share.
SETTINGS = ("skill_sha256", "geometry_sha256", "config")
#: File name endings this module writes.
SUFFIXES = (".jsonl", ".parquet")


def is_rows_file(path: str | Path | None) -> bool:
    """Whether ``--out`` names a streamed rows file (``.jsonl`` or ``.parquet``)."""
    return path is not None and Path(path).suffix.lower() in SUFFIXES


def import_pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise InputError("writing Parquet needs pyarrow; install the extra with `pip install 'pbd_drake[parquet]'` "
                         "(or write JSON Lines: --out FILE.jsonl)", source="--out") from None
    return pyarrow


def config_text(tree: dict) -> str:
    """A configuration tree (:func:`..configuration.config_dict`) as the canonical JSON text the
    records carry: keys sorted, no spaces."""
    return json.dumps(tree, sort_keys=True, separators=(",", ":"), allow_nan=False)


def first_difference(a, b, at: str = "") -> tuple[str, object, object] | None:
    """The first dotted path (``controller.overrun``) at which two JSON values differ, with the
    two values there; ``None`` when equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            found = first_difference(a.get(key), b.get(key), f"{at}.{key}" if at else str(key))
            if found is not None:
                return found
        return None
    return None if a == b else (at, a, b)


def record_key(record: dict) -> tuple:
    """What identifies a trial in a rows file: ``(perturbation_scale, preset, seed)``."""
    return float(record["perturbation_scale"]), str(record["preset"]), int(record["seed"])


class RowsFile:
    """The rows file at ``path``, for a run under ``settings`` (a dict with every key of :data:`SETTINGS`).

    With ``resume``, the records already there are read and checked (:attr:`records`); without
    it, an existing file is refused, so that a long run is never overwritten by mistake.
    """

    def __init__(self, path: str | Path, settings: dict, *, resume: bool = False):
        self.path = Path(path)
        self.parquet = self.path.suffix.lower() == ".parquet"
        if self.parquet:
            import_pyarrow()
        self.settings = {k: settings[k] for k in SETTINGS}
        self.records: list[dict] = []
        if self.path.exists() and not resume:
            raise InputError(f"{self.path} exists; add --resume to finish the run it holds, or remove it",
                             source="--out")
        if self.path.exists():
            self.records = read_records(self.path)
            for i, record in enumerate(self.records):
                self._check(record, i)
        elif not self.parquet:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.parquet:
            self._truncate_partial_line()

    def _check(self, record: dict, i: int) -> None:
        where = f"record {i + 1}"
        if record.get("format") != ROW_FORMAT:
            raise InputError(f"{where} is not a trial row (format {record.get('format')!r}, expected {ROW_FORMAT!r})",
                             source=self.path, field="format")
        if record.get("schema_version") != ROW_SCHEMA_VERSION:
            raise InputError(f"{where} has schema version {record.get('schema_version')!r}; this version reads "
                             f"{ROW_SCHEMA_VERSION}", source=self.path, field="schema_version")
        for key, value in self.settings.items():
            if record.get(key) == value:
                continue
            at, theirs, ours = key, record.get(key), value
            if key == "config" and isinstance(theirs, str):
                with contextlib.suppress(json.JSONDecodeError):   # not JSON: the texts themselves
                    at, theirs, ours = first_difference(json.loads(theirs), json.loads(ours)) or (key, theirs, ours)
            raise InputError(f"{where} ran with {at} {theirs!r}, this evaluation with {ours!r}; "
                             "resume only the same evaluation", source=self.path, field=at)

    def done(self) -> set[tuple]:
        """The :func:`record_key` of every record there."""
        return {record_key(r) for r in self.records}

    def _truncate_partial_line(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.path, "r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)

    # -- writing ----------------------------------------------------------------------------

    def record(self, row) -> dict:
        """The record of a :class:`.monte_carlo.TrialRow`."""
        return {"format": ROW_FORMAT, "schema_version": ROW_SCHEMA_VERSION, **self.settings, **row.to_dict()}

    def append(self, rows) -> None:
        """Add the records of ``rows`` (the rows of one finished run) to the file."""
        new = [self.record(r) for r in rows]
        self.records.extend(new)
        if self.parquet:
            self._write_parquet()
            return
        try:
            with open(self.path, "a", encoding="utf-8") as fh:
                fh.writelines(json.dumps(record, allow_nan=False) + "\n" for record in new)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise InputError(f"cannot write ({exc.strerror or exc})", source=self.path) from None

    def _write_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        from ..jsonfile import write_with

        table = pa.Table.from_pylist([{k: (None if v == {} else v) for k, v in r.items()} for r in self.records])
        meta = {b"pbd_drake": json.dumps({"format": ROW_FORMAT, "schema_version": ROW_SCHEMA_VERSION}).encode()}
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
        write_with(self.path, lambda fh: pq.write_table(table, fh))


def read_records(path: str | Path) -> list[dict]:
    """Every record of a rows file (a JSON Lines file's last line, if cut short, is left out)."""
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        import_pyarrow()
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            # One open file, not the path: the dataset reader stats the path and opens it again, and a
            # running evaluation's rename between the two would pair the old size with the new file.
            # No thread pools either (a rows file is small): Arrow's pool threads, still alive when the
            # interpreter exits (e.g. on an error right after the read), can abort the process there.
            with open(path, "rb") as fh:
                return pq.read_table(fh, use_threads=False, pre_buffer=False).to_pylist()
        except (pa.ArrowException, OSError) as exc:
            raise InputError(f"not a readable Parquet file ({exc})", source=path) from None
    from ..inputs import read_text

    records = []
    for i, line in enumerate(read_text(path).split("\n")[:-1]):   # after the last newline: nothing, or cut short
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"line {i + 1} is not JSON ({exc.msg})", source=path) from None
        if not isinstance(record, dict):
            raise InputError(f"line {i + 1} is not a JSON object", source=path)
        records.append(record)
    return records
