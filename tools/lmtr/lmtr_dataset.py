"""Reader for the stride LMTR expert dataset, format version 1 (core/lmtr/README.md).

A dataset is a folder with manifest.json and shard files, each a 40-byte header followed by
little-endian float64 records [meta..., x..., tau...]. The C++ side (stride::lmtr::ShardWriter,
writeManifest) writes it; this module and stride::lmtr::readDataset read it.
"""
import json
import os
import struct
import zlib

import numpy as np

FORMAT = "stride-lmtr-dataset"
VERSION = 1
HEADER_BYTES = 40
SHARD_MAGIC = b"STRLMTRD"


class DatasetError(RuntimeError):
    pass


def read_dataset(folder, verify_checksums=True):
    """Returns a dict: spec fields (kind, meta_fields, x_fields, tau_fields, generator), the
    arrays meta (n x meta_dim), x (n x x_dim), tau (n x tau_dim), and the shard list."""
    manifest_path = os.path.join(folder, "manifest.json")
    if not os.path.exists(manifest_path):
        raise DatasetError(f"no dataset at '{folder}': manifest.json is missing (generation not finished?)")
    with open(manifest_path) as f:
        try:
            m = json.load(f)
        except json.JSONDecodeError as e:
            raise DatasetError(f"'{manifest_path}' is not valid JSON: {e}")
    if m.get("format") != FORMAT:
        raise DatasetError(f"'{manifest_path}' is not a {FORMAT} manifest")
    if m.get("version") != VERSION:
        raise DatasetError(f"'{manifest_path}' is dataset format version {m.get('version')}; "
                           f"this reader reads version {VERSION}")
    dims = {k: len(m[k.replace("_dim", "_fields")]) for k in ("meta_dim", "x_dim", "tau_dim")}
    for k, n in dims.items():
        if m.get(k) != n:
            raise DatasetError(f"'{manifest_path}': {k} = {m.get(k)} but {n} field names")
    record_dim = sum(dims.values())
    parts = []
    for s in m["shards"]:
        path = os.path.join(folder, s["file"])
        if not os.path.exists(path):
            raise DatasetError(f"shard file '{path}' listed in the manifest is missing")
        with open(path, "rb") as f:
            data = f.read()
        if len(data) != s["bytes"]:
            raise DatasetError(f"shard file '{path}' is {len(data)} bytes, the manifest says {s['bytes']}")
        if verify_checksums and (zlib.crc32(data) & 0xFFFFFFFF) != int(s["crc32"], 16):
            raise DatasetError(f"shard file '{path}': checksum mismatch (corrupt or replaced)")
        if data[:8] != SHARD_MAGIC:
            raise DatasetError(f"shard file '{path}' is not a stride LMTR shard (bad magic)")
        version, meta_dim, x_dim, tau_dim, records, _index, _of = struct.unpack_from("<IIIIQII", data, 8)
        if version != VERSION:
            raise DatasetError(f"shard file '{path}' is version {version}")
        if (meta_dim, x_dim, tau_dim) != (dims["meta_dim"], dims["x_dim"], dims["tau_dim"]):
            raise DatasetError(f"shard file '{path}': header dimensions differ from the manifest's")
        if records != s["records"] or len(data) != HEADER_BYTES + records * record_dim * 8:
            raise DatasetError(f"shard file '{path}': record count or size inconsistent")
        parts.append(np.frombuffer(data, dtype="<f8", offset=HEADER_BYTES).reshape(records, record_dim))
    table = np.concatenate(parts, axis=0) if parts else np.zeros((0, record_dim))
    md, xd = dims["meta_dim"], dims["x_dim"]
    return {
        "kind": m["kind"],
        "meta_fields": m["meta_fields"],
        "x_fields": m["x_fields"],
        "tau_fields": m["tau_fields"],
        "generator": m.get("generator", {}),
        "shards": m["shards"],
        "meta": np.ascontiguousarray(table[:, :md]),
        "x": np.ascontiguousarray(table[:, md:md + xd]),
        "tau": np.ascontiguousarray(table[:, md + xd:]),
    }


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="Summarize an LMTR dataset (checks checksums).")
    p.add_argument("folder")
    a = p.parse_args()
    d = read_dataset(a.folder)
    print(json.dumps({"kind": d["kind"], "records": int(d["x"].shape[0]), "x_dim": d["x"].shape[1],
                      "tau_dim": d["tau"].shape[1], "shards": len(d["shards"]),
                      "x_sum": float(d["x"].sum()), "tau_sum": float(d["tau"].sum())}))
