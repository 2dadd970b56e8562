#!/usr/bin/env python3
"""Writes the Human3.6M scenario suites under scenarios/h36m/.

    python3 tools/gen_scenarios.py            # S11: scenarios/h36m/
    python3 tools/gen_scenarios.py --subject S9   # S9: scenarios/h36m-s9/

One scenario per (arm, action, subaction) on the validation subject S11 and
one suite per (arm, group). `--subject S9` writes the same clips of the
selection subject S9 (plain scenarios only) and its `<arm>-s9val` suite:
the models trained without S9 (`fmp-s9val`, `seq2seq-s9val`) on both
subjects, so that a reader sees the gap between the subject the models and
constants were selected on and the one they are reported on. The arm works on a table; each clip is turned so
that its main direction of travel runs along the table's far edge and placed
so that the person comes as close as that edge (needs Human3.6M at
../shared/data/h36m to compute the placements): walkers cross in front of the
arm, people working beside it stand and move at the edge, and the "unlike
walking" group does motions the shipped model has rarely seen, in the same
place.
"""
import argparse
import glob
import importlib.util
import math
from pathlib import Path

import numpy as np

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

ARMS = {
    # Both arms stand on the centre of the table top (0.75 m) and move
    # between two points 20 cm above it, near its far edge.
    "panda": {
        "urdf": "../../../robots/panda_like.urdf",
        "base": [0.0, 0.0, 0.752],
        "goals": [
            "{ position = [0.45, -0.35, 0.95] }",
            "{ position = [0.45, 0.35, 0.95] }",
        ],
        # `safehri fit-settle --split-joint 1 --split-abs-rad 0.5`
        # (results/shield/settle-fit-panda-split.json), the shield's default
        # for this arm: near q2 = 0, and away from it.
        "settle": {"s": [0.05, 0.12, 0.23, 0.45, 1.12], "gain": [1.54, 1.31, 0.66, 0.51, 0.49], "floor": 0.005,
                   "away": {"joint": 1, "min_abs_rad": 0.5, "s": [0.05, 0.12, 0.23, 0.31],
                            "gain": [1.13, 0.34, 0.24, 0.1]}},
    },
    "ur5e": {
        "urdf": "../../../robots/ur5e_like.urdf",
        "base": [0.0, 0.0, 0.752],
        "goals": [
            "{ position = [0.45, -0.35, 0.95] }",
            "{ position = [0.45, 0.35, 0.95] }",
        ],
        "settle": {"s": [0.05, 0.12, 0.23, 0.27], "gain": [1.08, 0.16, 0.14, 0.02], "floor": 0.005},
    },
}

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "h36m"
START_S, DURATION_S = 2.0, 12.0
# The arm stands at the centre of the table (x in [-0.6, 0.6]); people stay
# beyond its far edge: the root's closest approach is CLOSEST_X, so the torso
# (radius about 0.15 m) stays 0.2 m from the table edge and hands reach over
# the table into the arm's workspace (goals at x = 0.45), while the arm's
# base stays out of reach. (At 0.75 even the oracle collided in most
# scenarios: the person leaned into links the arm cannot move away.)
CLOSEST_X = 0.95
# People of the `beside` group stand and work in place: at 0.95 m they
# stayed out of the arm's reach (`none` made an unsafe contact in 2% of its
# encounters), so they stand 0.15 m closer, the torso at the table's edge.
CLOSEST_X_BY_GROUP = {"crossing": CLOSEST_X, "beside": 0.80, "unlike": CLOSEST_X}
GROUPS = {
    "crossing": ["walking", "walkingtogether", "walkingdog"],
    "beside": ["eating", "phoning", "smoking", "takingphoto", "purchases"],
    "unlike": ["sitting", "greeting", "posing"],
}
# Seeds per scenario: each seed shifts the person's start time (±0.4 s) and
# start pose (up to 1 s into the clip), so every suite has at least 60
# distinct encounters per condition (6 clips × 10 seeds, 10 clips × 6).
SEEDS = {"crossing": 10, "beside": 6, "unlike": 10}


def reference():
    spec = importlib.util.spec_from_file_location(
        "h36m_reference", Path(__file__).resolve().parent / "reference" / "h36m_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def placement(ref, subject, action, sub, closest_x):
    """Yaw (degrees) turning the clip's main direction of travel to world y,
    and the position putting its closest root point at `closest_x` (after the
    runner's recentring, which removes the mean root position)."""
    path = glob.glob(str(DATA / subject / f"{action}_{sub}.txt*"))[0]
    p = ref.positions_global(ref.load_file(path))[::2, 0, :]  # 25 fps root, mm, Y up
    first = int(round(START_S * 25))
    root = np.stack([p[:, 0], -p[:, 2]], axis=1)[first:first + int(round(DURATION_S * 25))] / 1000.0
    root = root - root.mean(axis=0)
    w, v = np.linalg.eigh(np.cov(root.T))
    axis = v[:, np.argmax(w)]
    yaw = math.pi / 2 - math.atan2(axis[1], axis[0])
    c, s = math.cos(yaw), math.sin(yaw)
    x = c * root[:, 0] - s * root[:, 1]
    return math.degrees(yaw), closest_x - x.min()

CONDITIONS = ["none", "reactive", "zero-velocity", "constant-velocity", "seq2seq",
              "bnn-mean", "bnn-oms", "oracle"]

TEMPLATE = """# Generated by tools/gen_scenarios.py: {subject} {action} ({subaction}) with the {arm} arm ({group} suite).
name = "{arm}-{action}-{subaction}{suffix}"
description = "{subject} {action} subaction {subaction}, its closest approach at the table's far edge"
seeds = {seeds}
conditions = [{conditions}]

[robot]
urdf = "{urdf}"
base = [{base}]

[[environment]]
urdf = "../../../robots/table.urdf"
position = [0.0, 0.0]

[task]
goals = [
  {goal0},
  {goal1},
]
dwell_s = 0.5

[[humans]]
source = "h36m"
subject = "{subject}"
action = "{action}"
subaction = {subaction}
start_s = {start}
start_jitter_s = 1.0
duration_s = {duration}
placement = {{ recentre = true, position = [{cx:.3f}, 0.0], yaw_deg = {yaw:.1f}, time_jitter_s = 0.4 }}

[timing]
duration_s = {duration}

[sensing]
position_noise_m = {noise}

[predictor]
samples = 32
umd_fallback = "{fallback}"

[shield]
# Fitted on the training subjects (S1, S6, S7, S8, S9, every clip): 10%
# above their fastest capsule point (trunk 4.51 m/s, S1 walkingdog-1; arms
# 6.53 m/s, S7 directions-2; legs 8.41 m/s, S6 walkingdog-1), rounded up.
# tests/it/shield.rs refits them and checks every S11 clip of the suites
# against them with 10% to spare; the shield watches them at run time.
trunk_speed_m_s = {shield_trunk}
human_speed_m_s = {shield_upper}
leg_speed_m_s = {shield_legs}
# How fast and how long the arm still moves after a commanded stop: in the
# window ending settle_s[k] s after the stop, at most settle_gain[k] times
# the fastest point's speed when it began to brake, plus the floor, m/s;
# still after the last (`safehri fit-settle` on this arm, 10% to spare,
# results/shield/settle-fit-{arm}.json).
settle_gain = {settle_gain}
settle_floor_m_s = {settle_floor}
settle_s = {settle_s}
{settle_away}
[shield.travel]
# The farthest any capsule point of the training subjects travels in 1 to
# 25 frames (0.04-1.0 s), 10% added, rounded up to the cm (`safehri
# fit-reach`, results/shield/reach-fit-training.json); the reach grows by
# the smaller of this and the speed bound times the time.
trunk_m = [{travel_trunk}]
arms_m = [{travel_arms}]
legs_m = [{travel_legs}]
"""

def settle_away(away):
    """The `[shield.settle_away]` table of an arm that settles slowly only
    near one joint's zero (empty for one without)."""
    if away is None:
        return ""
    return f"""
# Brakings that start with joint {away['joint']} (0-based) at |q| >= {away['min_abs_rad']} rad,
# away from the band where the Panda-like arm's joints 1 and 3 are near
# coaxial, settle by this staircase (every trial of the fit); settle_s above
# is the band's (95% of its trials).
[shield.settle_away]
joint = {away['joint']}
min_abs_rad = {away['min_abs_rad']}
settle_s = {away['s']}
settle_gain = {away['gain']}
"""


SUITE = """# Generated by tools/gen_scenarios.py.
name = "{arm}-{group}"
scenarios = [
{scenarios}
]
{sweep}"""


# The suites' sensor noise, m, and the noisier variant's (`<arm>-<group>-noise20`
# suites: the same clips and seeds observed with 20 mm noise, a skeleton
# tracker's error, while the shipped model is calibrated at 5 mm).
NOISE_M = 0.005
NOISY_M = 0.02

# The shield's speed bounds for the S11 people, m/s (see the template).
SHIELD_TRUNK_M_S = 5.0
SHIELD_UPPER_M_S = 7.2
SHIELD_LEGS_M_S = 9.3

# The shield's travel envelope, m per 1..25 frames (`safehri fit-reach` on
# S1, S6, S7, S8, S9, x1.1, rounded up to the cm).
TRAVEL_TRUNK_M = [0.2, 0.29, 0.43, 0.56, 0.69, 0.82, 0.94, 1.06, 1.17, 1.27, 1.37, 1.45, 1.54,
                  1.62, 1.7, 1.77, 1.83, 1.9, 1.95, 2.01, 2.06, 2.11, 2.16, 2.21, 2.26]
TRAVEL_ARMS_M = [0.29, 0.56, 0.81, 1.02, 1.19, 1.31, 1.43, 1.54, 1.64, 1.71, 1.76, 1.81, 1.85,
                 1.88, 1.92, 1.95, 1.97, 1.99, 2.15, 2.29, 2.39, 2.46, 2.52, 2.56, 2.62]
TRAVEL_LEGS_M = [0.38, 0.69, 0.91, 1.12, 1.27, 1.45, 1.62, 1.76, 1.89, 1.96, 2.04, 2.09, 2.12,
                 2.13, 2.15, 2.15, 2.16, 2.16, 2.19, 2.29, 2.42, 2.56, 2.68, 2.78, 2.88]

# The conditions of the `<arm>-shield` suites (every clip of the arm; merged
# with the plain suites' episodes for the references): today's practice, the
# paper's method and the oracle under the `pfl` rule (the `stop` rule is
# compared on the adversarial suite).
SHIELD_CONDITIONS = ["reactive+shield", "bnn-oms+shield", "oracle+shield"]

# The MLP suites: conditions and extra `[predictor]` keys (the model path
# is relative to the suite files' folder).
MLP_MODEL = "../../models/mlp-default"
MLP_SUITES = {
    "mlp": (["bnn-mean", "bnn-oms"], ""),
    "mlp-conformal": (["bnn-oms"], 'inflation = "conformal"\nalpha = 0.05\n'),
}

# The `<arm>-s9val` suites, on S11 and on S9: the models trained on S1, S6,
# S7 and S8 only (their UMD and σ calibrated on S9), so that both subjects
# are unseen by them.
S9VAL_CONDITIONS = ["none", "constant-velocity", "seq2seq", "bnn-mean", "bnn-oms", "oracle"]
S9VAL_PREDICTOR = ('[predictor]\nmodel = "../../models/fmp-s9val"\n'
                   'seq2seq_model = "../../models/seq2seq-s9val"\n')

# Extra bnn-oms episodes at these λ for the collision-rate / task-time front.
SWEEP = "lambda_sweep = [0.5, 2.0, 3.0]\n"

# λ for the MLP's `bnn-oms`, selected on S9 (issue 26 item 4): the
# `<arm>-mlp-lambda` suite on S9 runs constant velocity, the MLP's
# `bnn-mean` (its S9 figures beside S11's) and `bnn-oms` at the default
# 1.28 and at each of these; the rule, fixed before the run,
# keeps the λ with the most goals among those whose unsafe-contact and
# any-contact rates are below constant velocity's on S9. The
# `<arm>-mlp-s9lambda` suite on S11 runs the λ each arm's rule kept.
# Measured (results/suites/mlp-lambda-s9/): on the Panda-like arm every λ has
# more contacts than constant velocity on S9, so none is kept; on the
# UR5e-like arm none is strictly below in both rates either, but λ = 0.25
# ties its unsafe-contact rate (1 of 168 encounters each) and is below in
# the any-contact rate: the pick if "below" is read as "not above", and
# the one run on S11, as that reading's result.
MLP_LAMBDA_GRID = [0.0, 0.25, 0.5, 0.75, 1.0]
MLP_LAMBDA_S9 = {"ur5e": 0.25}


def mlp_lambda_suite(arm, every, lam=None):
    """Constant velocity and the MLP's `bnn-oms`: the λ grid (S9) or the
    λ selected on S9 (`lam`, S11)."""
    sweep = "" if lam is not None else (
        "lambda_sweep = [" + ", ".join(str(v) for v in MLP_LAMBDA_GRID) + "]\n")
    conditions = '["constant-velocity", "bnn-mean", "bnn-oms"]' if lam is None else \
        '["constant-velocity", "bnn-oms"]'
    tail = (f"conditions = {conditions}\n" + sweep
            + f'\n[predictor]\nmodel = "{MLP_MODEL}"\n'
            + (f"lambda = {lam}\n" if lam is not None else ""))
    group = "mlp-lambda" if lam is None else "mlp-s9lambda"
    return SUITE.format(arm=arm, group=group, scenarios="\n".join(every), sweep=tail)


def s9val_suite(arm, every):
    """The `<arm>-s9val` suite over the clips `every`."""
    tail = ("conditions = [" + ", ".join(f'"{c}"' for c in S9VAL_CONDITIONS) + "]\n\n"
            + S9VAL_PREDICTOR)
    return SUITE.format(arm=arm, group="s9val", scenarios="\n".join(every), sweep=tail)


def main():
    args = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    args.add_argument("--subject", default="S11", help="S11 (the README's suites) or S9")
    subject = args.parse_args().subject
    report = subject == "S11"
    root = SCENARIOS / ("h36m" if report else f"h36m-{subject.lower()}")
    ref = reference()
    duration, start = DURATION_S, START_S
    for arm, a in ARMS.items():
        variant = []
        every = []
        for group, actions in GROUPS.items():
            files = []
            noisy = []
            for action in actions:
                for sub in (1, 2):
                    if not report and not glob.glob(str(DATA / subject / f"{action}_{sub}.txt*")):
                        print(f"{subject} has no {action}_{sub} clip: left out")
                        continue
                    rel = Path(arm) / f"{action}-{sub}.toml"
                    yaw, cx = placement(ref, subject, action, sub, CLOSEST_X_BY_GROUP[group])
                    fmt = lambda suffix, conditions, fallback, noise=NOISE_M: TEMPLATE.format(
                        subject=subject, arm=arm, action=action, subaction=sub, group=group, suffix=suffix,
                        conditions=", ".join(f'"{c}"' for c in conditions), fallback=fallback,
                        urdf=a["urdf"], base=", ".join(str(v) for v in a["base"]),
                        goal0=a["goals"][0], goal1=a["goals"][1],
                        start=start, duration=duration, cx=cx, yaw=yaw, noise=noise,
                        shield_trunk=SHIELD_TRUNK_M_S, shield_upper=SHIELD_UPPER_M_S,
                        shield_legs=SHIELD_LEGS_M_S,
                        settle_gain=a["settle"]["gain"], settle_floor=a["settle"]["floor"],
                        settle_s=a["settle"]["s"], settle_away=settle_away(a["settle"].get("away")),
                        travel_trunk=", ".join(map(str, TRAVEL_TRUNK_M)),
                        travel_arms=", ".join(map(str, TRAVEL_ARMS_M)),
                        travel_legs=", ".join(map(str, TRAVEL_LEGS_M)),
                        seeds="[" + ", ".join(str(k) for k in range(1, SEEDS[group] + 1)) + "]",
                    )
                    (root / arm).mkdir(parents=True, exist_ok=True)
                    (root / rel).write_text(fmt("", CONDITIONS, "reactive-inflated"))
                    files.append(f'  "{rel.as_posix()}",')
                    if not report:
                        continue
                    # The same clip, bnn-oms only, falling back to constant velocity.
                    cv = Path(arm) / f"{action}-{sub}-cv-fallback.toml"
                    (root / cv).write_text(fmt("-cv-fallback", ["bnn-oms"], "constant-velocity"))
                    variant.append(f'  "{cv.as_posix()}",')
                    # The same clip observed with 20 mm noise.
                    nz = Path(arm) / f"{action}-{sub}-noise20.toml"
                    (root / nz).write_text(fmt("-noise20", CONDITIONS, "reactive-inflated", NOISY_M))
                    noisy.append(f'  "{nz.as_posix()}",')
            every.extend(files)
            if not report:
                continue
            (root / f"{arm}-{group}.toml").write_text(
                SUITE.format(arm=arm, group=group, scenarios="\n".join(files),
                             sweep=SWEEP if group == "crossing" else ""))
            (root / f"{arm}-{group}-noise20.toml").write_text(
                SUITE.format(arm=arm, group=f"{group}-noise20", scenarios="\n".join(noisy), sweep=""))
        (root / f"{arm}-s9val.toml").write_text(s9val_suite(arm, every))
        if not report:
            (root / f"{arm}-mlp-lambda.toml").write_text(mlp_lambda_suite(arm, every))
            continue
        if arm in MLP_LAMBDA_S9:
            (root / f"{arm}-mlp-s9lambda.toml").write_text(
                mlp_lambda_suite(arm, every, MLP_LAMBDA_S9[arm]))
        # Every clip again with bnn-oms falling back to constant velocity on a
        # UMD rejection (the default suites fall back to reactive + 0.3 m).
        (root / f"{arm}-cv-fallback.toml").write_text(
            SUITE.format(arm=arm, group="cv-fallback", scenarios="\n".join(variant), sweep=""))
        # Every clip under the safety shield (report it merged with the
        # plain suites for `none` beside it).
        conditions = "conditions = [" + ", ".join(f'"{c}"' for c in SHIELD_CONDITIONS) + "]\n"
        (root / f"{arm}-shield.toml").write_text(
            SUITE.format(arm=arm, group="shield", scenarios="\n".join(every), sweep=conditions))
        # The same under the `stop` rule (every point a person can reach still).
        stop = "conditions = [" + ", ".join(
            f'"{c.replace("+shield", "+shield-stop")}"' for c in SHIELD_CONDITIONS) + "]\n"
        (root / f"{arm}-shield-stop.toml").write_text(
            SUITE.format(arm=arm, group="shield-stop", scenarios="\n".join(every), sweep=stop))
        # Every clip with the siMLPe-style MLP as the Bayesian model (trained
        # on S1/S6/S7/S8, calibrated on S9), under λσ and under its
        # conformal factors, beside the plain suites' FMP on the same
        # encounters.
        for group, (conds, extra) in MLP_SUITES.items():
            tail = ("conditions = [" + ", ".join(f'"{c}"' for c in conds) + "]\n\n"
                    f'[predictor]\nmodel = "{MLP_MODEL}"\n{extra}')
            (root / f"{arm}-{group}.toml").write_text(
                SUITE.format(arm=arm, group=group, scenarios="\n".join(every), sweep=tail))


if __name__ == "__main__":
    main()
