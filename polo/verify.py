"""Record check: re-run committed episodes on this machine and compare them field by field.

A published row (``episodes_<row>.jsonl.gz``, written by ``scripts/publish_records.py``) is a
claim that its config, this code and the shipped checkpoints give those episodes. This module
tests the claim where it is read: for each archive it composes the row's config exactly as the
sweep that made it did (``experiment=paper_table +row=<row>`` by default), checks that the
config's hash is the archive's, runs the first N episodes of the row's split through the same
runner (:class:`runners.eval.EvalRunner`, into a scratch dir) and compares every field of each
new record with the archived one, except those that describe the run rather than the episode
(:data:`NOT_COMPARED`: timings, code and machine identity). Fields that only one side has (a
field added by newer code) are listed, not compared.

    python scripts/verify_records.py docs/results/test200 --episodes 5

The v1 table's archives (docs/results/test200_v1) were swept with ``protocol=v1`` as well:
``--base experiment=paper_table protocol=v1``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from polo.errors import DataFileError, PoloError

ARCHIVE_RE = re.compile(r"^episodes_([A-Za-z0-9_]+)\.jsonl(?:\.gz)?$")
# what describes the run, not the episode: timings, code and machine identity, file paths
NOT_COMPARED = frozenset({"wall_time_s", "reset_time_s", "steps_per_s", "finished_at",
                          "code_version", "code_hash", "config_hash", "runtime", "inputs",
                          "recording", "recording_errors", "trace"})


@dataclass
class RowCheck:
    """The verdict on one archive."""

    row: str
    checked: int = 0
    differing: dict[str, list[str]] = field(default_factory=dict)  # episode id -> field diffs
    missing: list[str] = field(default_factory=list)  # episodes asked for, not in the archive
    only_new: set[str] = field(default_factory=set)  # fields this code writes, the archive lacks
    only_old: set[str] = field(default_factory=set)
    error: str | None = None  # the row could not be checked (its config differs, ...)

    @property
    def ok(self) -> bool:
        return self.error is None and not self.differing and not self.missing and self.checked > 0

    def line(self) -> str:
        if self.error:
            return f"{self.row}: NOT CHECKED: {self.error}"
        if self.ok:
            extra = (f" (new fields not compared: {', '.join(sorted(self.only_new))})"
                     if self.only_new else "")
            n = self.checked
            return f"{self.row}: reproduced {n} of {n} episodes exactly{extra}"
        parts = []
        if self.differing:
            eid, diffs = next(iter(self.differing.items()))
            parts.append(f"{len(self.differing)} of {self.checked} episodes differ (first: {eid}: "
                         f"{'; '.join(diffs[:3])}{'; ...' if len(diffs) > 3 else ''})")
        if self.missing:
            parts.append(f"{len(self.missing)} episode(s) not in the archive "
                         f"({', '.join(self.missing[:3])})")
        return f"{self.row}: DIFFERS: " + ", ".join(parts)


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        try:
            fa, fb = float(a), float(b)
        except (TypeError, ValueError):
            return False
        return fa == fb or (math.isnan(fa) and math.isnan(fb))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


def _show(v) -> str:
    if isinstance(v, list):
        return f"[{len(v)} values]" if len(v) > 4 else json.dumps(v)
    return repr(v)


def compare(new: dict, old: dict) -> tuple[list[str], set[str], set[str]]:
    """(differences, fields only ``new`` has, fields only ``old`` has) of two records, over every
    field but :data:`NOT_COMPARED`. A differing curve names its first differing step."""
    keys_new, keys_old = set(new) - NOT_COMPARED, set(old) - NOT_COMPARED
    diffs = []
    for k in sorted(keys_new & keys_old):
        a, b = new[k], old[k]
        if _same(a, b):
            continue
        if isinstance(a, list) and isinstance(b, list) and len(a) > 4:
            pairs = enumerate(zip(a, b, strict=False))
            i = next((i for i, (x, y) in pairs if not _same(x, y)), min(len(a), len(b)))
            diffs.append(f"{k} from step {i} (len {len(a)} vs {len(b)})")
        else:
            diffs.append(f"{k} {_show(a)} != {_show(b)}")
    return diffs, keys_new - keys_old, keys_old - keys_new


def row_of(path: Path) -> str:
    m = ARCHIVE_RE.match(path.name)
    if not m:
        raise DataFileError(f"{path}: not a row archive (episodes_<row>.jsonl[.gz])")
    return m.group(1)


def compose_row(row: str, base: Sequence[str], extra: Sequence[str], output_dir: Path):
    """The composed config of ``+row=<row>`` as a sweep job of ``base`` would see it."""
    from polo.config import compose_with_runtime

    return compose_with_runtime([*base, f"+row={row}", *extra], output_dir)


def check_archive(path: str | Path, episodes: int, *, base: Sequence[str] = ("experiment="
                  "paper_table",), extra: Sequence[str] = ()) -> RowCheck:
    """Re-run the first ``episodes`` episodes of ``path``'s row and compare (:class:`RowCheck`)."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from polo.provenance import unsharded_config_hash
    from polo.results import read_jsonl, read_records

    path = Path(path)
    check = RowCheck(row=row_of(path))
    archived = {r["episode_id"]: r for r in read_records(path)}
    with tempfile.TemporaryDirectory(prefix="polo_verify_") as tmp:
        try:
            cfg = compose_row(check.row, base, [f"runner.episodes={episodes}",
                                                "runner.seed_records=null",
                                                "runner.progress=false", *extra], Path(tmp))
        except Exception as exc:  # noqa: BLE001 - a row this code cannot compose
            check.error = f"config does not compose ({str(exc).splitlines()[0]})"
            return check
        main = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
        resolved = OmegaConf.to_container(main, resolve=True, throw_on_missing=False)
        mine = unsharded_config_hash(resolved)
        theirs = sorted({str(r.get("config_hash")) for r in archived.values()})
        if mine not in theirs:
            check.error = (f"the row's config changed since the archive (config_hash {mine}, "
                           f"archive {', '.join(theirs)}): re-run the row")
            return check
        try:
            runner = instantiate(cfg.runner, _convert_="partial")
            runner.config = resolved
            with contextlib.redirect_stdout(io.StringIO()):  # the runner's closing line
                runner.run()
        except Exception as exc:  # noqa: BLE001 - reported as the row's verdict
            from polo.config import _user_error

            user = _user_error(exc)
            if user is None:
                raise
            check.error = str(user)
            return check
        fresh, _ = read_jsonl(Path(tmp) / "episodes.jsonl")
    for rec in fresh:
        eid = rec["episode_id"]
        old = archived.get(eid)
        if old is None:
            check.missing.append(eid)
            continue
        check.checked += 1
        diffs, only_new, only_old = compare(rec, old)
        check.only_new |= only_new
        check.only_old |= only_old
        if diffs:
            check.differing[eid] = diffs
    return check


def archives(results_dir: str | Path, rows: Sequence[str] | None = None) -> list[Path]:
    """The row archives of ``results_dir`` (or those of the named ``rows``), by row name."""
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise PoloError(f"{results_dir}: no such directory of row archives")
    found = sorted(p for p in results_dir.iterdir() if ARCHIVE_RE.match(p.name))
    if rows:
        unknown = sorted(set(rows) - {row_of(p) for p in found})
        if unknown:
            raise PoloError(f"{results_dir}: no archive for row(s) {', '.join(unknown)}")
        found = [p for p in found if row_of(p) in rows]
    if not found:
        raise PoloError(f"{results_dir}: no episodes_<row>.jsonl.gz archives")
    return found
