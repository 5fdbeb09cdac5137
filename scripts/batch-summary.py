#!/usr/bin/env python3
"""Summary table of a batch run (Makefile.pipeline's batch target).

usage: batch-summary.py --out SUMMARY.md PAIR_DIR [PAIR_DIR ...]

Each PAIR_DIR is BATCH_OUT/<name>/ with 'status' ('ok' or 'failed', written by the batch rule),
'make.log' and, when the pair succeeded, 'metrics.json' (xparam.metrics/1). Writes a Markdown
table (pair, source vertices, coverage, flipped count and fraction, ground-truth mean / median /
p95 when present, status) followed by the failed pairs with the last error line of their log,
prints it, and exits 1 if any pair failed (0 otherwise). Python standard library only.
"""
import argparse
import json
import math
import os
import sys

DASH = "—"


def cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def number(value, fmt):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return DASH
    if isinstance(value, float) and not math.isfinite(value):
        return DASH
    return format(value, fmt)


def last_error(log_path):
    """The most telling line of a failed pair's make.log: the last stage error, else make's."""
    try:
        with open(log_path, encoding="utf-8", errors="replace") as f:
            lines = [line.strip() for line in f if line.strip()]
    except OSError:
        return "no log"
    for pattern in (": error:", "***"):
        for line in reversed(lines):
            if pattern in line:
                return line
    return lines[-1] if lines else "empty log"


def pair_row(pair_dir):
    """(row cells, failure note or None) of one pair."""
    name = os.path.basename(os.path.normpath(pair_dir))
    try:
        with open(os.path.join(pair_dir, "status"), encoding="utf-8") as f:
            status = f.read().strip() or "failed"
    except OSError:
        status = "failed"
    log = os.path.join(pair_dir, "make.log")
    metrics = None
    note = None
    if status == "ok":
        path = os.path.join(pair_dir, "metrics.json")
        if os.path.exists(path):
            try:
                with open(path, encoding="utf-8") as f:
                    metrics = json.load(f)
                if not isinstance(metrics, dict):
                    raise ValueError("not a JSON object")
            except (OSError, ValueError) as e:
                status, note, metrics = "failed", f"{path}: unreadable metrics ({e})", None
    else:
        status = "failed"
        note = last_error(log)
    m = metrics or {}
    gt = m.get("ground_truth") if isinstance(m.get("ground_truth"), dict) else {}
    row = [
        name,
        number(m.get("source_vertices"), "d"),
        number(m.get("coverage"), ".4f"),
        number(m.get("flipped_count"), "d"),
        number(m.get("flipped_fraction"), ".4f"),
        number(gt.get("mean"), ".4f"),
        number(gt.get("median"), ".4f"),
        number(gt.get("p95"), ".4f"),
        status,
    ]
    failure = (name, note, log) if status != "ok" else None
    return row, failure


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="Markdown file to write")
    ap.add_argument("pairs", nargs="*", help="one folder per pair (BATCH_OUT/<name>)")
    args = ap.parse_args()

    header = ["pair", "source vertices", "coverage", "flipped", "flipped fraction",
              "gt mean", "gt median", "gt p95", "status"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    failures = []
    for d in args.pairs:
        row, failure = pair_row(d)
        lines.append("| " + " | ".join(cell(c) for c in row) + " |")
        if failure:
            failures.append(failure)
    ok = len(args.pairs) - len(failures)
    lines.append("")
    lines.append(f"{ok} of {len(args.pairs)} pairs ok, {len(failures)} failed. Ground-truth "
                 "errors (gt) are metrics.json's ground_truth: distance on the target divided by "
                 "sqrt(target area).")
    if failures:
        lines.append("")
        lines.append("Failed pairs:")
        lines.append("")
        for name, note, log in failures:
            lines.append(f"- **{cell(name)}**: {cell(note)} (log: `{log}`)")
    text = "\n".join(lines) + "\n"

    out_dir = os.path.dirname(os.path.abspath(args.out))
    os.makedirs(out_dir, exist_ok=True)
    tmp = args.out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, args.out)
    sys.stdout.write(text)
    if failures:
        print(f"batch-summary: {len(failures)} pair(s) failed, see {args.out}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
