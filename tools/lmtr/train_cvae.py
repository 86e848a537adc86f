#!/usr/bin/python3
"""Train LMTR's conditional VAE on an expert dataset and export the onboard model file.

    /usr/bin/python3 tools/lmtr/train_cvae.py --dataset DIR --out MODEL.lmtr [options]

tau (the trajectory segment) is reconstructed, x (the task) is the condition, z in R^z_dim the
latent mode (paper Sec. III-C). Encoder q(z | tau, x) = N(mu, diag(sigma^2)), decoder
p(tau | z, x) = N(MLP(z, x), I) on normalized tau, prior N(0, I); the loss per record is
0.5 |tau_n - tau_hat_n|^2 + beta * KL(q || prior), beta ramped linearly from 0 over the warm-up
epochs (so the decoder learns to use z before the KL term pulls q toward the prior).
x and tau are normalized by their training mean and std, the std at least --std-floor.

Exported (lmtr_model.py): the decoder, the normalization, and the expert (x, z) pairs with
z = mu(tau, x) of the training records, for the onboard nearest-neighbour look-up.
Held-out evaluation: every --eval-every epochs the held-out records (whole tasks) are decoded the
way the robot does it, with z from the look-up over the training pairs (val_recon_lookup), and
with z = 0 (val_recon_prior). Caution: this error is against the one recorded expert; on
multimodal data a valid other mode counts as error and a blend of modes scores better, so using it
to choose k (--lookup-k auto) or the epoch (--select-epoch lookup) favours the invalid
interpolations LMTR is meant to avoid. The defaults are k = 1 and the last epoch; the guess's
refinement (stride_bench lmtr) is the measure that counts.
Deterministic for a given --seed and --threads (float64 throughout).
"""
import copy
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lmtr_dataset import read_dataset  # noqa: E402
from lmtr_model import write_model  # noqa: E402


def mlp(sizes, activation):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(torch.nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(activation())
    return torch.nn.Sequential(*layers)


ACT = {"elu": torch.nn.ELU, "relu": torch.nn.ReLU, "tanh": torch.nn.Tanh}


class CVAE(torch.nn.Module):
    def __init__(self, x_dim, tau_dim, z_dim, hidden, activation):
        super().__init__()
        self.z_dim = z_dim
        self.encoder = mlp([tau_dim + x_dim] + hidden + [2 * z_dim], ACT[activation])
        self.decoder = mlp([z_dim + x_dim] + hidden + [tau_dim], ACT[activation])

    def encode(self, tau_n, x_n):
        h = self.encoder(torch.cat([tau_n, x_n], dim=1))
        return h[:, :self.z_dim], h[:, self.z_dim:].clamp(-12.0, 6.0)

    def decode(self, z, x_n):
        return self.decoder(torch.cat([z, x_n], dim=1))


def losses(model, tau_n, x_n, beta, generator=None):
    mu, logvar = model.encode(tau_n, x_n)
    eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype)
    z = mu + torch.exp(0.5 * logvar) * eps
    recon = 0.5 * ((model.decode(z, x_n) - tau_n) ** 2).sum(dim=1).mean()
    kl = 0.5 * (mu ** 2 + logvar.exp() - 1.0 - logvar).sum(dim=1).mean()
    return recon + beta * kl, recon, kl


def normalization(a, std_floor=0.0):
    mean = a.mean(axis=0)
    std = a.std(axis=0)
    if std_floor > 0.0:
        # Entries that vary only by solver round-off (a segment's start pose in its own frame, a
        # stance foot's height on flat ground) would otherwise be blown up to unit variance and
        # fitted as if noise were a feature; below the floor they are scaled by it.
        return mean, np.maximum(std, std_floor)
    # Constant entries (fixed timings, a zero velocity component) stay as they are.
    std = np.where(std > 1e-9 * np.maximum(1.0, np.abs(mean)), std, 1.0)
    return mean, std


def parse_weights(text, x_fields):
    if text == "uniform":
        return np.ones(len(x_fields))
    values = [float(v) for v in text.split(",")]
    if len(values) != len(x_fields):
        raise SystemExit(f"--lookup-weights: {len(values)} values for x_dim = {len(x_fields)}")
    return np.array(values)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dataset", required=True, nargs="+",
                   help="dataset folder(s) (manifest.json); several are concatenated (same fields required)")
    p.add_argument("--out", required=True, help="model file to write")
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--hidden", default="256,256", help="hidden layer sizes of encoder and decoder")
    p.add_argument("--activation", default="elu", choices=sorted(ACT))
    p.add_argument("--z-dim", type=int, default=12)
    p.add_argument("--beta", type=float, default=1.0, help="final KL weight")
    p.add_argument("--warmup-epochs", type=int, default=None, help="epochs of linear KL warm-up (default: epochs/3)")
    p.add_argument("--val-fraction", type=float, default=0.1, help="tasks held out (split by task_id)")
    p.add_argument("--lookup-k", default="1",
                   help="1 (default): nearest pair's z; >1: IDW mean of k; auto: lowest held-out look-up error")
    p.add_argument("--select-epoch", default="last", choices=["last", "lookup"],
                   help="export the last epoch (default) or the one with the lowest held-out look-up error")
    p.add_argument("--weight-decay", type=float, default=0.0)
    p.add_argument("--eval-every", type=int, default=10, help="epochs between held-out look-up evaluations")
    p.add_argument("--lookup-weights", default="uniform", help="'uniform' or x_dim comma-separated weights")
    p.add_argument("--max-pairs", type=int, default=4000, help="cap on the exported expert (x, z) pairs")
    p.add_argument("--std-floor", type=float, default=1e-3,
                   help="least std used to normalize an x or tau entry (in its own units: m, s, rad, "
                        "m/s, weight-normalized force); 0: the training std, 1 for constant entries")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--reference", help="also write JSON test vectors (z, x, torch's tau) for the C++ decoder")
    p.add_argument("--quiet", action="store_true", help="print only every 10th epoch")
    a = p.parse_args()
    if not a.std_floor >= 0.0:
        raise SystemExit(f"train_cvae: --std-floor must be >= 0, got {a.std_floor}")

    torch.set_default_dtype(torch.float64)
    torch.manual_seed(a.seed)
    torch.set_num_threads(a.threads)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(a.seed)
    gen = torch.Generator().manual_seed(a.seed + 1)

    parts = [read_dataset(folder) for folder in a.dataset]
    d = parts[0]
    for folder, other in zip(a.dataset[1:], parts[1:]):
        for key in ("kind", "meta_fields", "x_fields", "tau_fields"):
            if other[key] != d[key]:
                raise SystemExit(f"train_cvae: '{folder}' differs from '{a.dataset[0]}' in {key}")
    x = np.concatenate([p_["x"] for p_ in parts])
    tau = np.concatenate([p_["tau"] for p_ in parts])
    if x.shape[0] < 2:
        raise SystemExit(f"train_cvae: dataset {a.dataset} has {x.shape[0]} records; need at least 2")
    # Task ids are per dataset: make them unique across datasets for the split by task.
    ids = []
    for n, p_ in enumerate(parts):
        m_ = p_["meta"]
        local = m_[:, p_["meta_fields"].index("task_id")] if "task_id" in p_["meta_fields"] else np.arange(len(m_))
        ids.append(local + n * 1e9)
    task_ids = np.concatenate(ids)
    tasks = np.unique(task_ids)
    n_val_tasks = int(round(a.val_fraction * len(tasks))) if len(tasks) > 1 else 0
    val_tasks = rng.choice(tasks, size=n_val_tasks, replace=False) if n_val_tasks else np.array([])
    is_val = np.isin(task_ids, val_tasks)
    tr, va = np.where(~is_val)[0], np.where(is_val)[0]

    x_mean, x_std = normalization(x[tr], a.std_floor)
    tau_mean, tau_std = normalization(tau[tr], a.std_floor)
    xn = torch.from_numpy((x - x_mean) / x_std)
    taun = torch.from_numpy((tau - tau_mean) / tau_std)
    hidden = [int(h) for h in a.hidden.split(",") if h]
    model = CVAE(x.shape[1], tau.shape[1], a.z_dim, hidden, a.activation)
    opt = torch.optim.Adam(model.parameters(), lr=a.lr, weight_decay=a.weight_decay)
    weights = parse_weights(a.lookup_weights, d["x_fields"])
    w_sqrt = torch.from_numpy(np.sqrt(weights))

    def lookup_recon(k, idx_pairs=None):
        """Held-out recon error with z from the look-up over the training pairs (what runs onboard)."""
        if not len(va):
            return None
        with torch.no_grad():
            pi = torch.from_numpy(tr if idx_pairs is None else idx_pairs)
            mu, _ = model.encode(taun[pi], xn[pi])
            dist = torch.cdist(xn[va] * w_sqrt, xn[pi] * w_sqrt)
            dk, ik = torch.topk(dist, k, dim=1, largest=False)
            if k == 1:
                z = mu[ik[:, 0]]
            else:
                w = 1.0 / dk.clamp_min(1e-12)
                z = (mu[ik] * w[..., None]).sum(1) / w.sum(1, keepdim=True)
            return (0.5 * ((model.decode(z, xn[va]) - taun[va]) ** 2).sum(1).mean()).item()
    warmup = a.warmup_epochs if a.warmup_epochs is not None else max(1, a.epochs // 3)
    print(f"train_cvae: {len(tr)} training / {len(va)} validation records ({len(tasks)} tasks), "
          f"x {x.shape[1]}, tau {tau.shape[1]}, z {a.z_dim}, hidden {hidden}, {a.epochs} epochs", flush=True)

    t0 = time.time()
    history = []
    best = (float("inf"), 0, None)  # (held-out look-up recon, epoch, state)
    tr_t = torch.from_numpy(tr)
    for epoch in range(1, a.epochs + 1):
        beta = a.beta * min(1.0, epoch / warmup)
        model.train()
        perm = tr_t[torch.randperm(len(tr), generator=gen)]
        sums = np.zeros(3)
        for b in range(0, len(perm), a.batch):
            idx = perm[b:b + a.batch]
            loss, recon, kl = losses(model, taun[idx], xn[idx], beta, gen)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sums += np.array([loss.item(), recon.item(), kl.item()]) * len(idx)
        sums /= len(tr)
        row = {"epoch": epoch, "beta": beta, "loss": sums[0], "recon": sums[1], "kl": sums[2]}
        if len(va):
            model.eval()
            with torch.no_grad():
                _, vrec, vkl = losses(model, taun[va], xn[va], beta, gen)
            row.update({"val_recon": vrec.item(), "val_kl": vkl.item()})
        if len(va) and (epoch % a.eval_every == 0 or epoch == a.epochs):
            model.eval()
            row["val_recon_lookup"] = lookup_recon(1)
            with torch.no_grad():
                row["val_recon_prior"] = (0.5 * ((model.decode(torch.zeros(len(va), a.z_dim), xn[va]) - taun[va]) ** 2)
                                          .sum(1).mean()).item()
            # The warm-up must be over: a model selected before it carries too much in z.
            if a.select_epoch == "lookup" and epoch >= warmup and row["val_recon_lookup"] < best[0]:
                best = (row["val_recon_lookup"], epoch, copy.deepcopy(model.state_dict()))
        history.append(row)
        if not a.quiet or epoch % 10 == 0 or epoch == a.epochs or epoch == 1:
            print("epoch %4d/%d  beta %.3f  loss %10.4f  recon %10.4f  kl %8.4f%s" % (
                epoch, a.epochs, beta, row["loss"], row["recon"], row["kl"],
                "  val_recon %10.4f  val_kl %8.4f" % (row["val_recon"], row["val_kl"]) if len(va) else "") +
                ("  val_recon_lookup %10.4f  val_recon_prior %10.4f" % (row["val_recon_lookup"], row["val_recon_prior"])
                 if "val_recon_lookup" in row else ""), flush=True)

    if best[2] is not None:
        model.load_state_dict(best[2])
        print(f"train_cvae: exporting epoch {best[1]} (best held-out look-up recon {best[0]:.4f})", flush=True)
    model.eval()
    if a.lookup_k == "auto":
        scores = {k: lookup_recon(k) for k in (1, 2, 3, 5, 8) if k <= len(tr)} if len(va) else {}
        lookup_k = min(scores, key=lambda k: (scores[k], k)) if scores else 1
        if scores:
            print("train_cvae: held-out look-up recon by k: " +
                  ", ".join(f"{k}: {v:.4f}" for k, v in scores.items()) + f" -> k = {lookup_k}", flush=True)
    else:
        lookup_k = int(a.lookup_k)
    with torch.no_grad():
        mu_all, _ = model.encode(taun, xn)
    pair_idx = tr if len(tr) <= a.max_pairs else np.sort(rng.choice(tr, size=a.max_pairs, replace=False))
    pairs_x, pairs_z = x[pair_idx], mu_all.numpy()[pair_idx]

    # How much the latent matters: recon error on the training pairs with their own z versus z = 0.
    with torch.no_grad():
        px = xn[pair_idx]
        own = 0.5 * ((model.decode(torch.from_numpy(pairs_z), px) - taun[pair_idx]) ** 2).sum(1).mean().item()
        zero = 0.5 * ((model.decode(torch.zeros(len(pair_idx), a.z_dim), px) - taun[pair_idx]) ** 2).sum(1).mean().item()

    linears = [m for m in model.decoder if isinstance(m, torch.nn.Linear)]
    layers = [(a.activation if i < len(linears) - 1 else "identity", l.weight.detach().numpy(), l.bias.detach().numpy())
              for i, l in enumerate(linears)]
    metadata = {
        "kind": d["kind"], "x_fields": d["x_fields"], "tau_fields": d["tau_fields"], "z_dim": a.z_dim,
        "hidden": hidden, "activation": a.activation, "epochs": a.epochs, "beta": a.beta, "warmup_epochs": warmup,
        "seed": a.seed, "std_floor": a.std_floor, "lr": a.lr, "batch": a.batch, "train_records": int(len(tr)), "val_records": int(len(va)),
        "dataset": [os.path.abspath(f) for f in a.dataset], "dataset_generator": [p_["generator"] for p_ in parts],
        "final": history[-1], "recon_own_z": own, "recon_zero_z": zero, "torch": torch.__version__,
        "lookup": "nearest" if lookup_k == 1 else f"idw-{lookup_k}", "weight_decay": a.weight_decay,
        "exported_epoch": best[1] if best[2] is not None else a.epochs,
        "val_recon_lookup": lookup_recon(lookup_k) if len(va) else None,
    }
    size = write_model(a.out, metadata, layers, x_mean, x_std, tau_mean, tau_std, lookup_k, weights,
                       pairs_x, pairs_z)

    if a.reference:
        ref_rows = rng.choice(len(x), size=min(16, len(x)), replace=False)
        zr = rng.standard_normal((len(ref_rows), a.z_dim))
        zr[0] = pairs_z[0]
        xr = x[ref_rows].copy()
        xr[0] = pairs_x[0]
        with torch.no_grad():
            out = model.decode(torch.from_numpy(zr), torch.from_numpy((xr - x_mean) / x_std)).numpy()
        with open(a.reference, "w") as f:
            json.dump({"z": zr.tolist(), "x": xr.tolist(), "tau": (out * tau_std + tau_mean).tolist()}, f)

    summary = {"model": a.out, "bytes": size, "epochs": a.epochs, "train_records": int(len(tr)),
               "val_records": int(len(va)), "pairs": int(len(pair_idx)), "final_recon": history[-1]["recon"],
               "final_kl": history[-1]["kl"], "final_val_recon": history[-1].get("val_recon"),
               "recon_own_z": own, "recon_zero_z": zero, "lookup_k": lookup_k,
               "val_recon_lookup": metadata["val_recon_lookup"], "exported_epoch": metadata["exported_epoch"],
               "seconds": round(time.time() - t0, 2)}
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
