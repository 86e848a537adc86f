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


def write_subset_manifest(src, dst):
    """A dataset folder `dst` of the shards of `src` that are complete so far (for training while
    generation goes on): hard links (or copies) of their .bin files and a manifest listing them,
    with "subset_of" naming the source and its shard count. The records are the generator's, unchanged."""
    import glob
    import shutil
    sidecars = sorted(p for p in glob.glob(os.path.join(src, "shard-*-of-*.json")) if not p.endswith(".progress.json"))
    if not sidecars:
        raise DatasetError(f"'{src}' has no complete shard yet")
    os.makedirs(dst, exist_ok=True)
    shards, spec, fp = [], None, None
    for sc in sidecars:
        with open(sc) as f:
            j = json.load(f)
        if fp is None:
            fp, spec = j.get("spec_fingerprint"), j["spec"]
        elif j.get("spec_fingerprint") != fp:
            raise DatasetError(f"'{sc}' has another spec than the first shard's")
        target = os.path.join(dst, j["file"])
        if not os.path.exists(target):
            try:
                os.link(os.path.join(src, j["file"]), target)
            except OSError:
                shutil.copyfile(os.path.join(src, j["file"]), target)
        shards.append({k: j[k] for k in ("index", "of", "file", "records", "tasks_attempted", "tasks_kept", "bytes", "crc32")})
    m = {"format": FORMAT, "version": VERSION, "kind": spec["kind"], "byte_order": "little", "dtype": "float64",
         "header_bytes": HEADER_BYTES, "record_layout": ["meta", "x", "tau"],
         "meta_dim": len(spec["meta_fields"]), "x_dim": len(spec["x_fields"]), "tau_dim": len(spec["tau_fields"]),
         "meta_fields": spec["meta_fields"], "x_fields": spec["x_fields"], "tau_fields": spec["tau_fields"],
         "generator": spec["generator"], "spec_fingerprint": fp,
         "records": sum(s["records"] for s in shards), "tasks_attempted": sum(s["tasks_attempted"] for s in shards),
         "tasks_kept": sum(s["tasks_kept"] for s in shards), "num_shards": len(shards), "shards": shards,
         "subset_of": {"folder": os.path.abspath(src), "num_shards": shards[0]["of"]}}
    with open(os.path.join(dst, "manifest.json"), "w") as f:
        json.dump(m, f, indent=1)
    return m


if __name__ == "__main__":
    import argparse

    p = argparse.ArgumentParser(description="Summarize an LMTR dataset (checks checksums), or with "
                                "--subset-of SRC make FOLDER a dataset of SRC's complete shards.")
    p.add_argument("folder")
    p.add_argument("--subset-of", help="source dataset folder whose complete shards FOLDER is to list")
    a = p.parse_args()
    if a.subset_of:
        write_subset_manifest(a.subset_of, a.folder)
    d = read_dataset(a.folder)
    print(json.dumps({"kind": d["kind"], "records": int(d["x"].shape[0]), "x_dim": d["x"].shape[1],
                      "tau_dim": d["tau"].shape[1], "shards": len(d["shards"]),
                      "x_sum": float(d["x"].sum()), "tau_sum": float(d["tau"].sum())}))
