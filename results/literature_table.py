#!/usr/bin/env python3
"""Writes the literature table (issue 15) from the eval JSONs of
results/run_literature_table.sh: MPJPE in mm per horizon, and each row's
ratio to the same subject's zero-velocity, beside the published S5 figures
and their ratios to the published zero-velocity. Bare python3.

Usage: literature_table.py DIR SUBJECT(lowercase, e.g. s11)
"""
import json
import os
import sys

# Published on S5, mm (mao256, 32-joint averaging, root-relative): the
# figures the issue quotes.
PUBLISHED = {
    "zero-velocity": [23.8, 44.4, 76.1, 88.2, 107.4, 136.6],
    "Res. Sup. (Martinez et al. 2017)": [25.0, 46.2, 77.0, 88.3, 106.3, 136.6],
    "siMLPe (Guo et al. 2023)": [9.6, 21.7, 46.3, 57.3, 75.7, 109.4],
    "EqMotion (Xu et al. 2023)": [9.1, 20.1, 43.7, 55.0, 73.4, 106.9],
}
OURS = [
    ("zero-velocity", "zero-velocity"),
    ("constant velocity", "constant-velocity"),
    ("Seq2Seq (models/seq2seq-local)", "seq2seq-local"),
    ("FMP, 64-sample mean (models/fmp-local)", "fmp-local"),
    ("FMP + UMD (accepted windows)", "fmp-local-umd"),
    ("FMP + UMD + OMS", "fmp-local-umd-oms"),
    ("FMP h192, 64-sample mean (models/fmp-local-h192)", "fmp-local-h192"),
    ("FMP h192 + UMD (accepted windows)", "fmp-local-h192-umd"),
    ("FMP h192 + UMD + OMS", "fmp-local-h192-umd-oms"),
    ("Seq2Seq, 22 joints (models/seq2seq-local-j22)", "seq2seq-local-j22"),
    ("FMP, 22 joints, 64-sample mean (models/fmp-local-j22)", "fmp-local-j22"),
    ("FMP 22 joints + UMD (accepted windows)", "fmp-local-j22-umd"),
    ("FMP 22 joints + UMD + OMS", "fmp-local-j22-umd-oms"),
    ("MLP (siMLPe-style), 22 joints, 64-sample mean (models/mlp-local-j22)", "mlp-local-j22"),
    ("MLP 22 joints + UMD (accepted windows)", "mlp-local-j22-umd"),
    ("MLP 22 joints + UMD + OMS", "mlp-local-j22-umd-oms"),
    ("MLP, 22 joints, 1 s predicted, 64-sample mean (models/mlp-local-j22-p25)", "mlp-local-j22-p25"),
    ("MLP 22 joints 1 s + UMD (accepted windows)", "mlp-local-j22-p25-umd"),
    ("MLP 22 joints 1 s + UMD + OMS", "mlp-local-j22-p25-umd-oms"),
]


def fmt(values):
    return " | ".join(f"{v:.1f}" for v in values)


def ratios(values, base):
    return " | ".join(f"{v / b:.2f}" for v, b in zip(values, base))


def main():
    folder, subject = sys.argv[1], sys.argv[2]
    # A folder holds the rows of one joint averaging; absent rows are skipped.
    rows = {}
    for label, key in OURS:
        path = os.path.join(folder, f"{subject}-{key}.json")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            d = json.load(f)
        rows[label] = d
    zv = rows.get("zero-velocity")
    if zv is None:
        sys.exit("the zero-velocity row is needed for the ratios")
    horizons = zv["horizons_ms"]
    base = [1000 * v for v in zv["mean"]]
    head = " | ".join(f"{h} ms" for h in horizons)
    print(f"{subject.upper()}, {zv['protocol']}, {zv['joints']} joints, {zv['frame']} frame; "
          f"{int(sum(w[0] for w in zv['windows'].values()))} windows over {len(zv['windows'])} actions, "
          f"actions skipped (files missing): {', '.join(zv['skipped']) or 'none'}")
    print()
    print(f"| predictor | MPJPE (mm): {head} | ratio to zero-velocity: {head} |")
    print("|---|" + "---|" * (2 * len(horizons)))
    for label, d in rows.items():
        if d["horizons_ms"] != horizons:
            sys.exit(f"{label}: horizons differ")
        if (d["joints"], d["protocol"], d["frame"], d["subject"]) != (
                zv["joints"], zv["protocol"], zv["frame"], zv["subject"]):
            sys.exit(f"{label}: joints, protocol, frame or subject differ from zero-velocity's")
        mm = [1000 * v for v in d["mean"]]
        extra = ""
        if "rejection_rate" in d:
            extra = f" ({100 * d['rejection_rate']:.1f}% of windows rejected)"
        print(f"| {label}{extra} | {fmt(mm)} | {ratios(mm, base)} |")
    print()
    print(f"| published, S5 | MPJPE (mm): {head} | ratio to zero-velocity: {head} |")
    print("|---|" + "---|" * (2 * len(horizons)))
    pz = PUBLISHED["zero-velocity"]
    for label, mm in PUBLISHED.items():
        print(f"| {label} | {fmt(mm)} | {ratios(mm, pz)} |")


if __name__ == "__main__":
    main()
