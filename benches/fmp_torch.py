#!/usr/bin/env python3
"""The FMP network of safehri in PyTorch, for a side-by-side CPU comparison.

Same computation as src/predict/fmp/model.rs: an encoder GRU cell over the
dynamics [x, v, a] of 17 joints (153 inputs) of frames 2..46, a decoder GRU
cell started from the encoder's state, a linear head giving velocity (51) and
σ (51, softplus), residual integration, and per-sample MC-dropout masks (whole
joints on the inputs, hidden-state masks on h entering the recurrent product,
a mask on the head's input), drawn once per sample and reused at every step.

    python3 benches/fmp_torch.py --hidden 96 --samples 64 --json results/bench/torch-predict-h96.json
    python3 benches/fmp_torch.py --hidden 96 --train --json results/bench/torch-train-h96.json
    python3 benches/fmp_torch.py --sgemm 1536 --threads 2   # the machine's SGEMM rate

`safehri bench predict --peer benches/fmp_torch.py` and `safehri bench train
--peer ...` run this script round after round beside their own timing.

Install: pip install torch (PyPI). Threads: --threads (default: all cores).

ONNX export in safehri's predictor contract (examples/onnx/README.md; needs
the onnx package too):

    safehri export-weights models/fmp-default --json /tmp/fmp-default.json
    python3 benches/fmp_torch.py --weights /tmp/fmp-default.json --export-onnx fmp-default.onnx
    python3 benches/fmp_torch.py --fixture tests/fixtures/onnx   # the test fixtures
"""
import argparse
import json
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

COORDS = 51
DYN = 153


class Cell(nn.Module):
    def __init__(self, d_in, h):
        super().__init__()
        self.ih = nn.Linear(d_in, 3 * h)
        self.hh = nn.Linear(h, 3 * h)
        self.h = h

    def step(self, gi, h, mh):
        gh = self.hh(h * mh)
        hs = self.h
        rz = torch.sigmoid(gi[:, : 2 * hs] + gh[:, : 2 * hs])
        r, z = rz[:, :hs], rz[:, hs:]
        n = torch.tanh(gi[:, 2 * hs :] + r * gh[:, 2 * hs :])
        return n + z * (h - n)


class Fmp(nn.Module):
    """The FMP with its input normalisation (identity unless loaded)."""

    def __init__(self, h, sigma_scale=0.05, sigma_min=1e-3):
        super().__init__()
        self.enc = Cell(DYN, h)
        self.dec = Cell(DYN, h)
        self.head = nn.Linear(h, 2 * COORDS)
        self.h = h
        self.sigma_scale = sigma_scale
        self.sigma_min = sigma_min
        self.register_buffer("in_mean", torch.zeros(DYN))
        self.register_buffer("in_inv_std", torch.ones(DYN))
        self.register_buffer("v_mean", torch.zeros(COORDS))
        self.register_buffer("v_std", torch.ones(COORDS))

    def norm(self, f):
        return (f - self.in_mean) * self.in_inv_std

    def forward(self, obs, m, frames):
        b, t, _ = obs.shape
        v = obs[:, 1:] - obs[:, :-1]
        a = v[:, 1:] - v[:, :-1]
        feats = self.norm(torch.cat([obs[:, 2:], v[:, 1:], a], 2))
        steps = t - 2
        gi_all = self.enc.ih(feats[:, : steps - 1] * m["enc_in"].unsqueeze(1))
        h = obs.new_zeros(b, self.h)
        for s in range(steps - 1):
            h = self.enc.step(gi_all[:, s], h, m["enc_h"])
        x_prev = obs[:, -1]
        v_prev = obs[:, -1] - obs[:, -2]
        inp = feats[:, -1] * m["dec_in"]
        means, sigmas = [], []
        for _ in range(frames):
            h = self.dec.step(self.dec.ih(inp), h, m["dec_h"])
            out = self.head(h * m["out"])
            vel = out[:, :COORDS] * self.v_std + self.v_mean
            sig = F.softplus(out[:, COORDS:]) * self.sigma_scale + self.sigma_min
            x = x_prev + vel
            acc = vel - v_prev
            inp = self.norm(torch.cat([x, vel, acc], 1)) * m["dec_in"]
            means.append(x)
            sigmas.append(sig)
            x_prev, v_prev = x, vel
        return torch.stack(means, 1), torch.stack(sigmas, 1)


def masks(b, h, p=0.5):
    def joint():
        j = (torch.rand(b, 17) >= p).float() / (1 - p)
        return j.repeat_interleave(3, 1).repeat(1, 3)

    def hid():
        return (torch.rand(b, h) >= p).float() / (1 - p)

    return {"enc_in": joint(), "dec_in": joint(), "enc_h": hid(), "dec_h": hid(), "out": hid()}


def load_safehri(path):
    """An Fmp with the weights, normalisation and σ head of `safehri export-weights`."""
    with open(path) as f:
        w = json.load(f)
    net_cfg = w["net"]
    if net_cfg["kind"] != "fmp":
        raise SystemExit(f"{path}: a {net_cfg['kind']} model; only the FMP has a PyTorch twin here")
    if net_cfg.get("velocity", "absolute") != "absolute":
        raise SystemExit(f"{path}: a {net_cfg['velocity']} velocity head; the PyTorch twin has the absolute one")
    if net_cfg.get("joints", "J17") != "J17":
        raise SystemExit(f"{path}: a {net_cfg['joints'][1:]}-joint model; the PyTorch twin and the ONNX contract are the 17-joint set")
    net = Fmp(net_cfg["hidden"], net_cfg["sigma_scale"], net_cfg["sigma_min"])
    layers = {"encoder.ih": net.enc.ih, "encoder.hh": net.enc.hh, "decoder.ih": net.dec.ih,
              "decoder.hh": net.dec.hh, "head": net.head}
    seen = set()
    with torch.no_grad():
        for t in w["tensors"]:
            layer, kind = t["name"].rsplit(".", 1)
            v = torch.tensor(t["values"], dtype=torch.float32).reshape(t["shape"])
            # burn keeps a linear weight as [in, out], PyTorch as [out, in].
            getattr(layers[layer], kind).copy_(v.t() if kind == "weight" else v)
            seen.add(t["name"])
        missing = {f"{l}.{k}" for l in layers for k in ("weight", "bias")} - seen
        if missing:
            raise SystemExit(f"{path}: no tensors {sorted(missing)}")
        mean = torch.tensor(w["norm"]["mean"])
        std = torch.tensor(w["norm"]["std"])
        net.in_mean.copy_(mean)
        net.in_inv_std.copy_(1.0 / std)
        net.v_mean.copy_(mean[COORDS : 2 * COORDS])
        net.v_std.copy_(std[COORDS : 2 * COORDS])
    return net, w


# The contract's mask inputs of the FMP, in safehri's draw order (its McMasks).
MASKS = ["mask_encoder_joints", "mask_decoder_joints", "mask_encoder_hidden", "mask_decoder_hidden", "mask_head"]


class Contract(nn.Module):
    """The FMP behind safehri's ONNX predictor contract: observed [N, T, 17, 3]
    and per-joint / per-unit masks in, mean and sigma [N, F, 17, 3] out."""

    def __init__(self, fmp, frames):
        super().__init__()
        self.fmp = fmp
        self.frames = frames
        # Whole-joint masks to the 153 dynamics features (x, v, a of each joint).
        e = torch.zeros(17, DYN)
        for k in range(DYN):
            e[(k % COORDS) // 3, k] = 1.0
        self.register_buffer("expand", e)

    def forward(self, observed, mask_encoder_joints, mask_decoder_joints, mask_encoder_hidden,
                mask_decoder_hidden, mask_head):
        n, t = observed.shape[0], observed.shape[1]
        obs = observed.reshape(n, t, COORDS)
        m = {"enc_in": mask_encoder_joints @ self.expand, "dec_in": mask_decoder_joints @ self.expand,
             "enc_h": mask_encoder_hidden, "dec_h": mask_decoder_hidden, "out": mask_head}
        mean, sigma = self.fmp(obs, m, self.frames)
        return mean.reshape(n, self.frames, 17, 3), sigma.reshape(n, self.frames, 17, 3)


class GruPoint(nn.Module):
    """A small point predictor on PyTorch's fused nn.GRU (an ONNX GRU node):
    offsets from the last observed frame. A test fixture, not a model to use."""

    def __init__(self, h, frames):
        super().__init__()
        self.gru = nn.GRU(COORDS, h, batch_first=True)
        self.head = nn.Linear(h, frames * COORDS)
        self.frames = frames

    def forward(self, observed):
        n, t = observed.shape[0], observed.shape[1]
        x = observed.reshape(n, t, COORDS)
        _, h = self.gru(x - x[:, -1:])
        off = self.head(h[-1]).reshape(n, self.frames, 17, 3)
        return observed[:, -1:] + off


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def export_onnx(module, example, input_names, output_names, path, props):
    """torch.onnx.export through the TorchScript exporter (it writes nn.GRU
    with linear_before_reset = 1; the dynamo exporter has written 0), a
    symbolic row count, and the contract's metadata."""
    import onnx

    axes = {name: {0: "N"} for name in input_names + output_names}
    torch.onnx.export(module, example, path, dynamo=False, opset_version=17, input_names=input_names,
                      output_names=output_names, dynamic_axes=axes)
    model = onnx.load(path)
    for node in model.graph.node:
        if node.op_type == "GRU":
            lbr = [a.i for a in node.attribute if a.name == "linear_before_reset"]
            if lbr != [1]:
                raise SystemExit(f"{path}: GRU node {node.name} has linear_before_reset {lbr}; expected 1")
    del model.metadata_props[:]
    for k, v in {"safehri.contract": "1", **props}.items():
        e = model.metadata_props.add()
        e.key, e.value = k, str(v)
    onnx.save(model, path)


def fmp_props(net_cfg, subjects=None, actions=None):
    props = {"safehri.yaw_align": "true" if net_cfg.get("yaw_align", True) else "false",
             "safehri.frame": net_cfg.get("frame", "global")}
    for name in MASKS:
        p = net_cfg["p_input"] if "joints" in name else net_cfg["p_hidden"]
        props[f"safehri.dropout.{name}"] = repr(float(p))
    if subjects:
        props["safehri.train_subjects"] = ",".join(subjects)
    if actions:
        props["safehri.train_actions"] = ",".join(actions)
    return props


def export_fmp(fmp, net_cfg, frames, path, subjects=None, actions=None):
    h = fmp.h
    example = (torch.zeros(1, net_cfg.get("observed", 48), 17, 3), torch.ones(1, 17), torch.ones(1, 17),
               torch.ones(1, h), torch.ones(1, h), torch.ones(1, h))
    export_onnx(Contract(fmp, frames).eval(), example, ["observed"] + MASKS, ["mean", "sigma"], path,
                fmp_props(net_cfg, subjects, actions))


def write_calibration(onnx_path, w):
    """safehri's calibration file beside the ONNX file: the source model's
    UMD threshold, OMS and σ factor, bound to the file's size and checksum."""
    with open(onnx_path, "rb") as f:
        data = f.read()
    cal = {"format": "safehri-onnx-calibration", "version": 1, "onnx_bytes": len(data),
           "onnx_fnv1a64": fnv1a64(data), "umd": w.get("umd"), "oms": w["oms"]}
    if w.get("sigma_calibration"):
        cal["sigma_calibration"] = w["sigma_calibration"]
    with open(onnx_path + ".json", "w") as f:
        json.dump(cal, f, indent=2)
    return onnx_path + ".json"


def fixture_window(t=48):
    """A deterministic observed window [1, t, 17, 3] in metres: a standing
    pose drifting and swaying."""
    g = torch.Generator().manual_seed(1)
    base = torch.randn(17, 3, generator=g) * 0.2
    steps = torch.randn(t, 17, 3, generator=g) * 0.004
    return (base + steps.cumsum(0)).unsqueeze(0)


def write_fixtures(folder):
    import os

    import onnx

    os.makedirs(folder, exist_ok=True)
    torch.manual_seed(0)
    frames, rows, h = 10, 3, 8
    # The FMP, with a non-trivial normalisation so that it is exercised.
    fmp = Fmp(h)
    with torch.no_grad():
        fmp.in_mean.copy_(torch.randn(DYN) * 0.01)
        fmp.in_inv_std.copy_(1.0 / (0.05 + torch.rand(DYN) * 0.05))
        fmp.v_mean.copy_(torch.randn(COORDS) * 0.001)
        fmp.v_std.copy_(0.01 + torch.rand(COORDS) * 0.01)
    cfg = {"observed": 48, "p_input": 0.3, "p_hidden": 0.5, "yaw_align": True, "frame": "global"}
    path = os.path.join(folder, "fmp-h8.onnx")
    export_fmp(fmp, cfg, frames, path)
    obs = fixture_window().expand(rows, -1, -1, -1).contiguous()
    g = torch.Generator().manual_seed(2)
    masks = []
    for name in MASKS:
        p = cfg["p_input"] if "joints" in name else cfg["p_hidden"]
        width = 17 if "joints" in name else h
        masks.append((torch.rand(rows, width, generator=g) >= p).float() / (1 - p))
    with torch.no_grad():
        mean, sigma = Contract(fmp, frames)(obs, *masks)
    fixture = {"model": "fmp-h8.onnx", "rows": rows, "frames": frames, "torch": torch.__version__,
               "observed": obs[0].flatten().tolist(),
               "masks": {n: m.flatten().tolist() for n, m in zip(MASKS, masks)},
               "mean": mean.flatten().tolist(), "sigma": sigma.flatten().tolist()}
    with open(os.path.join(folder, "fmp-h8.json"), "w") as f:
        json.dump(fixture, f)
    # A point predictor on nn.GRU, and the same file with linear_before_reset = 0.
    gp = GruPoint(16, frames).eval()
    path = os.path.join(folder, "gru-point.onnx")
    export_onnx(gp, (torch.zeros(1, 48, 17, 3),), ["observed"], ["mean"], path, {})
    with torch.no_grad():
        mean = gp(obs)
    fixture = {"model": "gru-point.onnx", "rows": rows, "frames": frames, "torch": torch.__version__,
               "observed": obs[0].flatten().tolist(), "masks": {}, "mean": mean.flatten().tolist(),
               "sigma": []}
    with open(os.path.join(folder, "gru-point.json"), "w") as f:
        json.dump(fixture, f)
    model = onnx.load(path)
    for node in model.graph.node:
        if node.op_type == "GRU":
            for a in node.attribute:
                if a.name == "linear_before_reset":
                    a.i = 0
    onnx.save(model, os.path.join(folder, "gru-point-lbr0.onnx"))
    print(f"fixtures written to {folder}")


def sgemm(n):
    """The machine's SGEMM rate through torch.mm on n x n float32 matrices
    (the median of 5 after a warm-up), as the peers report it."""
    x, y = torch.rand(n, n), torch.rand(n, n)
    times = []
    for i in range(6):
        t0 = time.perf_counter()
        torch.mm(x, y)
        if i > 0:
            times.append(time.perf_counter() - t0)
    return {"sgemm_gflops": 2 * n**3 / statistics.median(times) / 1e9, "n": n,
            "threads": torch.get_num_threads(), "torch": torch.__version__}


def pct(v, q):
    v = sorted(v)
    k = max(1, min(len(v), int(-(-q * len(v) // 1))))
    return v[k - 1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hidden", type=int, default=128)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--train", action="store_true", help="time training steps (batch --batch) instead")
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--json")
    ap.add_argument("--weights", help="a `safehri export-weights` JSON: the shipped weights instead of random ones")
    ap.add_argument("--export-onnx", metavar="PATH", help="write the FMP in safehri's ONNX predictor contract and stop")
    ap.add_argument("--frames", type=int, default=50, help="frames the exported model predicts")
    ap.add_argument("--fixture", metavar="DIR", help="write the ONNX test fixtures (and their PyTorch outputs) and stop")
    ap.add_argument("--sgemm", type=int, default=0, metavar="N", help="time torch.mm on N x N float32 matrices and stop")
    a = ap.parse_args()
    if a.fixture:
        write_fixtures(a.fixture)
        return
    if a.export_onnx:
        if not a.weights:
            raise SystemExit("--export-onnx needs --weights (from `safehri export-weights`)")
        fmp, w = load_safehri(a.weights)
        export_fmp(fmp.eval(), w["net"], a.frames, a.export_onnx, w.get("train_subjects"), w.get("train_actions"))
        print(f"{a.export_onnx} written ({a.frames} frames)")
        if w.get("umd") or w.get("sigma_calibration"):
            print(f"{write_calibration(a.export_onnx, w)} written (the model's calibration)")
        return
    if a.threads:
        torch.set_num_threads(a.threads)
    if a.sgemm:
        print(json.dumps(sgemm(a.sgemm)))
        return
    torch.manual_seed(0)
    net = load_safehri(a.weights)[0] if a.weights else Fmp(a.hidden)
    if a.train:
        opt = torch.optim.Adam(net.parameters(), lr=5e-4, weight_decay=1e-4)
        obs = torch.randn(a.batch, 48, COORDS) * 0.1
        fut = torch.randn(a.batch, 50, COORDS) * 0.1
        times = []
        for s in range(a.steps + 1):
            m = masks(a.batch, net.h)
            t0 = time.perf_counter()
            mean, sig = net(obs, m, 50)
            loss = ((fut - mean) ** 2 / (2 * sig**2) + torch.log(sig)).mean()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 5.0)
            opt.step()
            if s > 0:
                times.append(time.perf_counter() - t0)
        res = {
            "windows_per_s": a.batch * len(times) / sum(times),
            "step_median_ms": statistics.median(times) * 1e3,
            "batch": a.batch,
            "hidden": net.h,
            "backend": "pytorch-cpu",
            "torch": torch.__version__,
            "threads": torch.get_num_threads(),
        }
    else:
        obs1 = torch.randn(1, 48, COORDS) * 0.1
        res = time_prediction(lambda obs: net(obs, masks(a.samples, net.h), 50), obs1, a.samples, a.iters)
        res["hidden"] = net.h
    emit(res, a.json)


def time_prediction(predict, obs1, samples, iters):
    """The median and p95 ms of `predict` on `obs1` repeated `samples`
    times (its masks drawn inside), over `iters` runs after 3 warm-ups."""
    times = []
    with torch.inference_mode():
        for i in range(iters + 3):
            t0 = time.perf_counter()
            mean, sig = predict(obs1.expand(samples, -1, -1))
            _ = mean.numpy(), sig.numpy()
            if i >= 3:
                times.append((time.perf_counter() - t0) * 1e3)
    return {"median_ms": statistics.median(times), "p95_ms": pct(times, 0.95), "samples": samples,
            "backend": "pytorch-cpu", "torch": torch.__version__, "threads": torch.get_num_threads(),
            "iters": len(times)}


def emit(res, path):
    """Prints `res` as the last line (what safehri's peer reads) and writes
    it to `path` if given."""
    print(json.dumps(res))
    if path:
        with open(path, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
