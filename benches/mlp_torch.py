#!/usr/bin/env python3
"""The siMLPe-style Bayesian MLP of safehri in PyTorch: its twin for the
side-by-side CPU comparison, the check that the twin computes what safehri
computes, and its export to safehri's ONNX predictor contract.

Same computation as src/predict/mlp/native.rs: the window normalised with
the position part of the FMP's statistics, a whole-joint input mask, padded
at its start to L frames, an orthonormal DCT-II over time, a spatial linear
layer C -> D, blocks h <- h + m_k * LN_D(W_k h + b_k) (W_k over the L time
coefficients), spatial heads D -> C (residual) and D -> J (raw sigma), the
inverse DCT to the predicted frames, the optional linear skip over time,
then x = x_last + residual * std and sigma = sigma_min + sigma_scale *
softplus(raw).

    python3 benches/mlp_torch.py --weights W.json --samples 64 --threads 2   # time N = 64
    python3 benches/mlp_torch.py --weights W.json --forward IN.json          # the twin check
    python3 benches/mlp_torch.py --weights W.json --export-onnx mlp.onnx     # the ONNX contract

`safehri bench predict --predictor models/mlp-default --peer
benches/mlp_torch.py` runs the timing round after round beside its own;
W.json comes from `safehri export-weights`. Install: pip install torch (and
onnx for --export-onnx).
"""
import argparse
import json
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from fmp_torch import emit, export_onnx, sgemm, time_prediction, write_calibration

LAYER_NORM_EPS = 1e-5


def dct_matrix(n):
    """The orthonormal DCT-II, D[k][t] = w_k cos(pi (t + 1/2) k / n)."""
    d = torch.zeros(n, n, dtype=torch.float64)
    for k in range(n):
        w = math.sqrt((1.0 if k == 0 else 2.0) / n)
        for t in range(n):
            d[k, t] = w * math.cos(math.pi * (t + 0.5) * k / n)
    return d.float()


class Mlp(nn.Module):
    def __init__(self, coords=51, hidden=51, blocks=16, observed=48, predicted=50, skip=False,
                 sigma_scale=0.05, sigma_min=1e-3):
        super().__init__()
        self.c, self.d, self.t, self.p = coords, hidden, observed, predicted
        self.l = max(observed, predicted)
        self.j = coords // 3
        self.fc_in = nn.Linear(coords, hidden)
        self.temporal = nn.ModuleList(nn.Linear(self.l, self.l) for _ in range(blocks))
        self.gamma = nn.ParameterList(nn.Parameter(torch.ones(hidden)) for _ in range(blocks))
        self.beta = nn.ParameterList(nn.Parameter(torch.zeros(hidden)) for _ in range(blocks))
        self.fc_out = nn.Linear(hidden, coords)
        self.fc_sigma = nn.Linear(hidden, self.j)
        self.skip = nn.Linear(self.l, predicted) if skip else None
        self.sigma_scale, self.sigma_min = sigma_scale, sigma_min
        d = dct_matrix(self.l)
        self.register_buffer("dct_t", d.t().contiguous())  # x [.., L] @ D^T: coefficients
        self.register_buffer("idct", d.contiguous())  # c [.., L] @ D[:, :F]: frames
        # Constant 0/1 matrices for the start padding ([T, L]: the first
        # frame repeated) and for a joint's value on its three coordinates
        # ([J, C]): products by them are exact, and they export to plain
        # MatMul nodes (the Expand and Tile that repeat ops become are where
        # tract and the ONNX reference evaluator disagreed).
        pad = torch.zeros(observed, self.l)
        for s in range(self.l):
            pad[max(0, s - (self.l - observed)), s] = 1.0
        self.register_buffer("pad", pad)
        per_joint = torch.zeros(self.j, coords)
        for k in range(coords):
            per_joint[k // 3, k] = 1.0
        self.register_buffer("per_joint", per_joint)
        self.register_buffer("mean", torch.zeros(coords))
        self.register_buffer("std", torch.ones(coords))
        # PyTorch's fused LayerNorm for timing; the explicit one for ONNX.
        self.fused_layer_norm = True

    def layer_norm(self, y, k):
        # y [B, D, L], normalised over D for each time coefficient.
        if self.fused_layer_norm:
            return F.layer_norm(y.transpose(1, 2), (self.d,), self.gamma[k], self.beta[k],
                                LAYER_NORM_EPS).transpose(1, 2)
        mu = y.mean(1, keepdim=True)
        z = y - mu
        var = (z * z).mean(1, keepdim=True)
        return z / torch.sqrt(var + LAYER_NORM_EPS) * self.gamma[k][:, None] + self.beta[k][:, None]

    def forward(self, obs, in_mask, block_masks, frames):
        """obs [B, T, C] (working frame, metres); in_mask [B, C] or None;
        block_masks [B, K, D] or None. Mean and sigma [B, F, C]."""
        b = obs.shape[0]
        last = obs[:, -1]
        x = (obs - self.mean) / self.std
        if in_mask is not None:
            x = x * in_mask[:, None, :]
        x = x.transpose(1, 2) @ self.pad  # [B, C, L]
        h = self.fc_in((x @ self.dct_t).transpose(1, 2)).transpose(1, 2)  # [B, D, L]
        for k, lin in enumerate(self.temporal):
            branch = self.layer_norm(lin(h), k)
            if block_masks is not None:
                branch = branch * block_masks[:, k, :, None]
            h = h + branch
        ht = h.transpose(1, 2)  # [B, L, D]
        inv = self.idct[:, :frames]
        res = self.fc_out(ht).transpose(1, 2) @ inv  # [B, C, F]
        if self.skip is not None:
            res = res + self.skip(x)[:, :, :frames]
        mean = last[:, :, None] + res * self.std[None, :, None]
        raw = self.fc_sigma(ht).transpose(1, 2) @ inv  # [B, J, F]
        sigma = (F.softplus(raw) * self.sigma_scale + self.sigma_min).transpose(1, 2) @ self.per_joint
        return mean.transpose(1, 2), sigma


def masks(b, net, p_input, p_hidden):
    """Inverted-dropout masks: whole joints on the input, one D-wide mask
    per block (safehri's shapes; PyTorch's own random stream)."""
    j = (torch.rand(b, net.j) >= p_input).float() / (1 - p_input)
    blocks = (torch.rand(b, len(net.temporal), net.d) >= p_hidden).float() / (1 - p_hidden)
    return j @ net.per_joint, blocks


def load_safehri(path):
    """An Mlp with the weights and normalisation of `safehri export-weights`."""
    with open(path) as f:
        w = json.load(f)
    cfg = w["net"]
    if cfg["kind"] != "mlp":
        raise SystemExit(f"{path}: a {cfg['kind']} model; this is the MLP's twin (benches/fmp_torch.py has the FMP's)")
    m = cfg["mlp"]
    coords = 3 * (17 if cfg.get("joints", "J17") == "J17" else 22)
    net = Mlp(coords, cfg["hidden"], m["blocks"], cfg["observed"], cfg["predicted"], m.get("linear_skip", False),
              cfg["sigma_scale"], cfg["sigma_min"])
    layers = {"fc_in": net.fc_in, "fc_out": net.fc_out, "fc_sigma": net.fc_sigma, "skip": net.skip}
    layers.update({f"blocks.{k}.temporal": t for k, t in enumerate(net.temporal)})
    params = {f"blocks.{k}.gamma": g for k, g in enumerate(net.gamma)}
    params.update({f"blocks.{k}.beta": b for k, b in enumerate(net.beta)})
    seen = set()
    with torch.no_grad():
        for t in w["tensors"]:
            v = torch.tensor(t["values"], dtype=torch.float32).reshape(t["shape"])
            if t["name"] in params:
                params[t["name"]].copy_(v)
            else:
                layer, kind = t["name"].rsplit(".", 1)
                if layers.get(layer) is None:
                    raise SystemExit(f"{path}: unexpected tensor {t['name']}")
                # burn keeps a linear weight as [in, out], PyTorch as [out, in].
                getattr(layers[layer], kind).copy_(v.t() if kind == "weight" else v)
            seen.add(t["name"])
        want = {f"{n}.{k}" for n, l in layers.items() if l is not None for k in ("weight", "bias")} | set(params)
        if want - seen:
            raise SystemExit(f"{path}: no tensors {sorted(want - seen)}")
        net.mean.copy_(torch.tensor(w["norm"]["mean"][:coords]))
        net.std.copy_(torch.tensor(w["norm"]["std"][:coords]))
    return net, w


class Contract(nn.Module):
    """The MLP behind safehri's ONNX predictor contract: observed
    [N, T, 17, 3], a whole-joint mask [N, 17] and the blocks' masks
    [N, K * D] in; mean and sigma [N, F, 17, 3] out."""

    def __init__(self, net, frames):
        super().__init__()
        self.net, self.frames = net, frames

    def forward(self, observed, mask_joints, mask_blocks):
        n, t = observed.shape[0], observed.shape[1]
        obs = observed.reshape(n, t, self.net.c)
        m = mask_blocks.reshape(n, len(self.net.temporal), self.net.d)
        mean, sigma = self.net(obs, mask_joints @ self.net.per_joint, m, self.frames)
        return mean.reshape(n, self.frames, 17, 3), sigma.reshape(n, self.frames, 17, 3)


def export_mlp(net, w, frames, path):
    cfg = w["net"]
    if cfg.get("joints", "J17") != "J17":
        raise SystemExit("the ONNX contract is the 17-joint set; this model predicts 22 joints")
    if frames > net.p:
        raise SystemExit(f"--frames {frames}: the MLP predicts {net.p} frames")
    net.fused_layer_norm = False
    k = len(net.temporal)
    example = (torch.zeros(1, net.t, 17, 3), torch.ones(1, 17), torch.ones(1, k * net.d))
    props = {"safehri.yaw_align": "true" if cfg.get("yaw_align", True) else "false",
             "safehri.frame": cfg.get("frame", "global"),
             "safehri.dropout.mask_joints": repr(float(cfg["p_input"])),
             "safehri.dropout.mask_blocks": repr(float(cfg["p_hidden"]))}
    if w.get("train_subjects"):
        props["safehri.train_subjects"] = ",".join(w["train_subjects"])
    if w.get("train_actions"):
        props["safehri.train_actions"] = ",".join(w["train_actions"])
    export_onnx(Contract(net, frames).eval(), example, ["observed", "mask_joints", "mask_blocks"],
                ["mean", "sigma"], path, props)


def forward_check(net, path):
    """The twin's output on a window and masks safehri wrote (`--forward`)."""
    with open(path) as f:
        inp = json.load(f)
    obs = torch.tensor(inp["observed"], dtype=torch.float32).reshape(1, net.t, net.c)
    in_mask = inp.get("in_mask")
    in_mask = None if in_mask is None else torch.tensor(in_mask, dtype=torch.float32).reshape(1, net.c)
    bm = inp.get("block_masks")
    bm = None if bm is None else torch.tensor(bm, dtype=torch.float32).reshape(1, len(net.temporal), net.d)
    with torch.no_grad():
        mean, sigma = net(obs, in_mask, bm, inp["frames"])
    return {"mean": mean.flatten().tolist(), "sigma": sigma.flatten().tolist(), "torch": torch.__version__}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", help="a `safehri export-weights` JSON of an MLP (without: random weights)")
    ap.add_argument("--hidden", type=int, default=51, help="feature width of random weights")
    ap.add_argument("--blocks", type=int, default=16, help="blocks of random weights")
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--iters", type=int, default=50)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--json")
    ap.add_argument("--forward", metavar="IN", help="print the twin's mean and sigma on IN's window and masks, and stop")
    ap.add_argument("--export-onnx", metavar="PATH", help="write the MLP in safehri's ONNX predictor contract and stop")
    ap.add_argument("--frames", type=int, default=50, help="frames the exported model predicts")
    ap.add_argument("--sgemm", type=int, default=0, metavar="N", help="time torch.mm on N x N float32 matrices and stop")
    a = ap.parse_args()
    if a.sgemm:
        if a.threads:
            torch.set_num_threads(a.threads)
        print(json.dumps(sgemm(a.sgemm)))
        return
    if a.weights:
        net, w = load_safehri(a.weights)
        p_input, p_hidden = w["net"]["p_input"], w["net"]["p_hidden"]
    else:
        torch.manual_seed(0)
        net, w = Mlp(hidden=a.hidden, blocks=a.blocks), None
        p_input = p_hidden = 0.1
    net.eval()
    if a.forward:
        print(json.dumps(forward_check(net, a.forward)))
        return
    if a.export_onnx:
        if w is None:
            raise SystemExit("--export-onnx needs --weights (from `safehri export-weights`)")
        export_mlp(net, w, a.frames, a.export_onnx)
        print(f"{a.export_onnx} written ({a.frames} frames)")
        if w.get("umd") or w.get("sigma_calibration"):
            print(f"{write_calibration(a.export_onnx, w)} written (the model's calibration)")
        return
    if a.threads:
        torch.set_num_threads(a.threads)
    obs1 = torch.randn(1, net.t, net.c) * 0.1
    res = time_prediction(lambda obs: net(obs, *masks(a.samples, net, p_input, p_hidden), net.p), obs1,
                          a.samples, a.iters)
    res.update({"hidden": net.d, "blocks": len(net.temporal)})
    emit(res, a.json)

if __name__ == "__main__":
    main()
