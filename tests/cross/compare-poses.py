#!/usr/bin/env python3
"""Compares two Pose CSVs of the same session row by row (docs/architecture.md, "Formats").

  compare-poses.py A.csv B.csv [--tol-mm 1e-3] [--tol-deg 1e-4]

Every row must have the same t_us, seq, valid and status; the translations may differ by at most
--tol-mm (Euclidean, mm) and the rotations by at most --tol-deg (the angle of qa^-1 qb). Prints
the largest differences; exits 1 when a row differs beyond them, 2 on unreadable input.
"""
import argparse
import csv
import math
import sys

KEYS = ["t_us", "seq", "valid", "status", "tx_mm", "ty_mm", "tz_mm", "qw", "qx", "qy", "qz"]


def read(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"compare-poses: {path}: {e.strerror}")
    if not rows:
        print(f"compare-poses: {path}: no rows", file=sys.stderr)
        sys.exit(2)
    missing = [k for k in KEYS if k not in rows[0]]
    if missing:
        print(f"compare-poses: {path}: header lacks {', '.join(missing)}", file=sys.stderr)
        sys.exit(2)
    return rows


def quat(r):
    q = [float(r[k]) for k in ("qw", "qx", "qy", "qz")]
    n = math.sqrt(sum(c * c for c in q))  # the CSV's digits leave |q| a little off 1
    return [c / n for c in q]


def angle_deg(a, b):
    """The rotation angle of qa^-1 qb, 2 atan2(|v|, |w|): exact near zero, where acos is not."""
    (aw, ax, ay, az), (bw, bx, by, bz) = quat(a), quat(b)
    w = aw * bw + ax * bx + ay * by + az * bz
    x = aw * bx - ax * bw - ay * bz + az * by
    y = aw * by + ax * bz - ay * bw - az * bx
    z = aw * bz - ax * by + ay * bx - az * bw
    return math.degrees(2 * math.atan2(math.sqrt(x * x + y * y + z * z), abs(w)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--tol-mm", type=float, default=1e-3)
    ap.add_argument("--tol-deg", type=float, default=1e-4)
    args = ap.parse_args()
    a, b = read(args.a), read(args.b)
    bad = 0
    if len(a) != len(b):
        print(f"compare-poses: {len(a)} rows in {args.a}, {len(b)} in {args.b}")
        bad += 1
    worst_mm = worst_deg = 0.0
    valid = 0
    for i, (ra, rb) in enumerate(zip(a, b)):
        row = i + 2  # the header is line 1
        same = [k for k in ("t_us", "seq", "valid", "status") if ra[k] != rb[k]]
        if same:
            print(f"compare-poses: line {row}: {', '.join(f'{k} {ra[k]} vs {rb[k]}' for k in same)}")
            bad += 1
            continue
        if ra["valid"] != "1":
            continue
        valid += 1
        d_mm = math.dist([float(ra[k]) for k in KEYS[4:7]], [float(rb[k]) for k in KEYS[4:7]])
        d_deg = angle_deg(ra, rb)
        worst_mm, worst_deg = max(worst_mm, d_mm), max(worst_deg, d_deg)
        if d_mm > args.tol_mm or d_deg > args.tol_deg:
            print(f"compare-poses: line {row} (t_us {ra['t_us']}): {d_mm:.3g} mm, {d_deg:.3g} deg apart")
            bad += 1
    print(f"compare-poses: {len(a)} rows, {valid} valid; largest difference {worst_mm:.3g} mm, "
          f"{worst_deg:.3g} deg (tolerance {args.tol_mm:g} mm, {args.tol_deg:g} deg)")
    if valid == 0:
        print("compare-poses: no valid pose to compare")
        return 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
