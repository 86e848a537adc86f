"""Writer and reader of the stride LMTR model file, format version 1 (core/lmtr/README.md).

Little-endian: magic 'STRLMTRM', u32 version, u32 metadata length + JSON metadata, u32 x_dim,
tau_dim, z_dim, u32 layer count, per layer (u32 in, out, activation, f64 W[out][in], f64 b[out]),
f64 x_mean, x_std, tau_mean, tau_std, u32 lookup_k, u32 pair count, f64 lookup weights[x_dim],
f64 pairs_x[n][x_dim], f64 pairs_z[n][z_dim], 'STRLMEND', u32 CRC-32 of everything before it.
"""
import json
import struct
import zlib

import numpy as np

MAGIC = b"STRLMTRM"
END_MAGIC = b"STRLMEND"
VERSION = 1
ACTIVATIONS = {"identity": 0, "relu": 1, "tanh": 2, "elu": 3}


def _f64(a):
    return np.ascontiguousarray(a, dtype="<f8").tobytes()


def write_model(path, metadata, layers, x_mean, x_std, tau_mean, tau_std, lookup_k, lookup_weights,
                pairs_x, pairs_z):
    """layers: list of (activation name, W (out x in), b (out)); decoder input [z, x_normalized]."""
    x_dim, tau_dim = len(x_mean), len(tau_mean)
    z_dim = layers[0][1].shape[1] - x_dim
    meta = json.dumps(metadata, sort_keys=True).encode()
    out = bytearray(MAGIC)
    out += struct.pack("<II", VERSION, len(meta)) + meta
    out += struct.pack("<IIII", x_dim, tau_dim, z_dim, len(layers))
    for act, w, b in layers:
        out += struct.pack("<III", w.shape[1], w.shape[0], ACTIVATIONS[act])
        out += _f64(w) + _f64(b)
    out += _f64(x_mean) + _f64(x_std) + _f64(tau_mean) + _f64(tau_std)
    out += struct.pack("<II", lookup_k, pairs_x.shape[0])
    out += _f64(lookup_weights) + _f64(pairs_x) + _f64(pairs_z)
    out += END_MAGIC
    out += struct.pack("<I", zlib.crc32(bytes(out)) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(out)
    return len(out)


def read_model(path):
    """The inverse of write_model: a dict of every field (checks magic, version and CRC)."""
    with open(path, "rb") as f:
        b = f.read()
    if b[:8] != MAGIC:
        raise ValueError(f"'{path}' is not an LMTR model file (bad magic)")
    version, meta_len = struct.unpack_from("<II", b, 8)
    if version != VERSION:
        raise ValueError(f"'{path}' is format version {version}; this reader reads {VERSION}")
    if b[-12:-4] != END_MAGIC or struct.unpack_from("<I", b, len(b) - 4)[0] != (zlib.crc32(b[:-4]) & 0xFFFFFFFF):
        raise ValueError(f"'{path}': truncated or checksum mismatch")
    o = 16
    metadata = json.loads(b[o:o + meta_len])
    o += meta_len
    x_dim, tau_dim, z_dim, n_layers = struct.unpack_from("<IIII", b, o)
    o += 16
    names = {v: k for k, v in ACTIVATIONS.items()}

    def f64(n, shape=None):
        nonlocal o
        a = np.frombuffer(b, "<f8", n, o).copy()
        o += 8 * n
        return a.reshape(shape) if shape else a

    layers = []
    for _ in range(n_layers):
        n_in, n_out, act = struct.unpack_from("<III", b, o)
        o += 12
        layers.append((names[act], f64(n_out * n_in, (n_out, n_in)), f64(n_out)))
    x_mean, x_std, tau_mean, tau_std = f64(x_dim), f64(x_dim), f64(tau_dim), f64(tau_dim)
    lookup_k, n_pairs = struct.unpack_from("<II", b, o)
    o += 8
    lookup_weights = f64(x_dim)
    pairs_x, pairs_z = f64(n_pairs * x_dim, (n_pairs, x_dim)), f64(n_pairs * z_dim, (n_pairs, z_dim))
    return dict(metadata=metadata, layers=layers, x_mean=x_mean, x_std=x_std, tau_mean=tau_mean, tau_std=tau_std,
                lookup_k=lookup_k, lookup_weights=lookup_weights, pairs_x=pairs_x, pairs_z=pairs_z)


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="Show an LMTR model file, or rewrite its look-up settings.")
    p.add_argument("model")
    p.add_argument("--out", help="write a copy with the settings below")
    p.add_argument("--lookup-k", type=int)
    p.add_argument("--lookup-weights", help="x_dim comma-separated weights")
    a = p.parse_args()
    m = read_model(a.model)
    if a.out:
        if a.lookup_k is not None:
            m["lookup_k"] = a.lookup_k
            m["metadata"]["lookup"] = "nearest" if a.lookup_k == 1 else f"idw-{a.lookup_k}"
        if a.lookup_weights:
            m["lookup_weights"] = np.array([float(v) for v in a.lookup_weights.split(",")])
        write_model(a.out, m["metadata"], m["layers"], m["x_mean"], m["x_std"], m["tau_mean"], m["tau_std"],
                    m["lookup_k"], m["lookup_weights"], m["pairs_x"], m["pairs_z"])
    print(json.dumps({"kind": m["metadata"].get("kind"), "x_dim": len(m["x_mean"]), "tau_dim": len(m["tau_mean"]),
                      "z_dim": m["pairs_z"].shape[1], "layers": [(act, list(w.shape)) for act, w, _ in m["layers"]],
                      "lookup_k": m["lookup_k"], "pairs": m["pairs_x"].shape[0]}))
