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
