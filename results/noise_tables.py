#!/usr/bin/env python3
"""Prints results/PREDICTION.md's "Under sensor noise" tables from the JSON
that results/run_noise_experiments.sh writes into results/noise/."""
import json
from pathlib import Path

NOISE = ["0", "0.01", "0.02"]
DIR = Path(__file__).resolve().parent / "noise"


def load(name):
    return json.loads((DIR / name).read_text())


def table2():
    print("| noise | protocol | row | 400 ms | 1000 ms | 2000 ms | UMD rejected |")
    print("|---|---|---|---|---|---|---|")
    for n in NOISE:
        for p in ["srnn8", "mao256"]:
            t = load(f"table2-{p}-noise{n}.json")
            for row in ["Zero-velocity", "Constant-velocity", "Seq2Seq", "FMP", "FMP+UMD", "FMP+UMD+OMS"]:
                r = t[row]
                h = r["horizons_ms"]
                m = [r["mean"][h.index(x)] for x in (400, 1000, 2000)]
                rej = r.get("rejection_rate")
                rej = f"{100 * rej:.2f}%" if rej and "UMD" in row else "-"
                print(f"| {float(n) * 1000:.0f} mm | {p} | {row} | {m[0]:.4f} | {m[1]:.4f} | {m[2]:.4f} | {rej} |")


def per_action():
    print("| noise | protocol | UMD rejection per seen action (all-actions model) | worst |")
    print("|---|---|---|---|")
    for n in NOISE:
        for p in ["srnn8", "mao256"]:
            r = load(f"table2-{p}-noise{n}.json")["FMP+UMD"]
            per = [(a, rj / max(k, 1)) for a, k, rj in r["counts"]]
            worst = max(per, key=lambda x: x[1])
            text = ", ".join(f"{a} {100 * v:.1f}%" for a, v in per)
            print(f"| {float(n) * 1000:.0f} mm | {p} | {text} | {worst[0]} {100 * worst[1]:.1f}% |")


def detector():
    print("| noise | walking-only model: rejected walking / eating / sittingdown (Table 1, mao256) | AUROC held-out vs trained | all-actions model: rejected (S11 mao256, trained actions) | ±1.28σ coverage (all-actions; nominal 79.9%) |")
    print("|---|---|---|---|---|")
    for n in NOISE:
        t1 = load(f"table1-mao256-noise{n}.json")
        det = " / ".join(f"{100 * t1[a]['detection_rate']:.1f}%" for a in ["walking", "eating", "sittingdown"])
        w = load(f"uncertainty-fmp-walking-noise{n}.json")
        d = load(f"uncertainty-fmp-default-noise{n}.json")
        cov = [c for c in d["summary"]["coverage"] if abs(c[0] - 1.28) < 1e-9][0][1]
        print(f"| {float(n) * 1000:.0f} mm | {det} | {w['auroc']:.3f} | {100 * d.get('rejection_rate_trained', 0):.2f}% | {100 * cov:.1f}% |")


if __name__ == "__main__":
    table2()
    print()
    per_action()
    print()
    detector()
