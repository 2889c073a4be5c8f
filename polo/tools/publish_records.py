"""Publish a sweep's per-episode records: one compressed ``episodes_<row>.jsonl.gz`` per row.

    python scripts/publish_records.py outputs/test200 docs/results/test200

Every run dir of the sweep named ``+row=<row>`` (plus any shard keys) contributes its
``episodes.jsonl``; the shards of a row are merged, records sorted by episode id, and written
gzip-compressed with a fixed timestamp (the same records give the same bytes). An existing archive
of a row is merged with the new records (the newer record of an episode wins), so publishing as
rows or shards finish only ever adds. The shards' records are published with the hash of their
unsharded config (``polo.provenance.unsharded_config_hash``: ``runner.shard=0``,
``runner.num_shards=1``), so a row run in shards is one row, and any shard, or the unsharded
run, resumes from the archive. ``runner=table runner.sweep_dir=<out>`` rebuilds the table
from the archives alone, and ``experiment=paper_table`` seeds each row's run dir from them
(``runner.seed_records``).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from polo.provenance import config_hash, unsharded_config_hash
from polo.results import read_jsonl, read_records, write_records

ROW_RE = re.compile(r"(?:^|,)\+row=([A-Za-z0-9_]+)(?:,|$)")


def row_of(run_dir: Path) -> str | None:
    m = ROW_RE.search(run_dir.name)
    return m.group(1) if m else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path)
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--rows", nargs="*", help="only these rows (default: every +row= run dir)")
    args = ap.parse_args(argv)
    rows: dict[str, dict[str, dict]] = {}
    for ep_file in sorted(args.sweep_dir.glob("*/episodes.jsonl")):
        row = row_of(ep_file.parent)
        if row is None or (args.rows and row not in args.rows):
            continue
        recs, _ = read_jsonl(ep_file)
        cfg_file = ep_file.parent / "run_config.json"
        if cfg_file.is_file():  # the shards of a row publish one hash: their unsharded config's
            cfg = json.loads(cfg_file.read_text())
            own, unified = config_hash(cfg), unsharded_config_hash(cfg)
            recs = [{**r, "config_hash": unified} if r.get("config_hash") == own else r
                    for r in recs]
        rows.setdefault(row, {}).update({r["episode_id"]: r for r in recs})
    if not rows:
        print(f"no +row= run dirs with records under {args.sweep_dir}", file=sys.stderr)
        return 2
    args.out_dir.mkdir(parents=True, exist_ok=True)
    for row, new in sorted(rows.items()):
        path = args.out_dir / f"episodes_{row}.jsonl.gz"
        merged = {r["episode_id"]: r for r in read_records(path)} if path.exists() else {}
        merged.update(new)
        records = [merged[k] for k in sorted(merged)]
        write_records(path, records)
        print(f"{row}: {len(records)} episodes -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
