#!/usr/bin/env python3
"""Load an Aerobot recording (MCAP, layout aerobot-protobuf-2) into pandas.

    python3 docs/load_recording.py results/to/recording.mcap [--csv OUT.csv]

Needs `pip install mcap mcap-protobuf-support pandas`. Prints one JSON line: the run's
metadata (scenario name, git commit, layout), the rows and columns of the estimate frame and
the mean COM height. The protobuf schemas are in the file itself, so no generated code is
needed: mcap-protobuf-support builds the message classes from them.
"""

import argparse
import json
import sys

import pandas as pd
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def flatten(msg, prefix=""):
    """One protobuf message -> {column: value}; repeated fields become name[i]. Every field
    of the schema is listed (proto3 leaves zeros off the wire; they read back as 0)."""
    row = {}
    for field in msg.DESCRIPTOR.fields:
        value = getattr(msg, field.name)
        name = prefix + field.name
        repeated = (field.is_repeated if hasattr(field, "is_repeated")
                    else field.label == field.LABEL_REPEATED)
        if repeated:
            for i, v in enumerate(value):
                if hasattr(v, "ListFields"):
                    row.update(flatten(v, f"{name}[{i}]."))
                else:
                    row[f"{name}[{i}]"] = v
        elif hasattr(value, "ListFields"):
            row.update(flatten(value, name + "."))
        else:
            row[name] = value
    return row


def load(path, topics=("/aerobot/estimate",)):
    """Returns ({topic: DataFrame indexed by sim time in s}, {metadata name: dict})."""
    rows = {t: [] for t in topics}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        if metadata.get("aerobot.recording", {}).get("layout") != "aerobot-protobuf-2":
            sys.exit(f"{path}: not an aerobot-protobuf-2 recording (metadata {metadata.get('aerobot.recording')})")
        for _schema, channel, message, proto in reader.iter_decoded_messages(topics=list(topics)):
            row = flatten(proto)
            row["t"] = message.log_time * 1e-9
            rows[channel.topic].append(row)
    frames = {t: pd.DataFrame(r).set_index("t") for t, r in rows.items()}
    return frames, metadata


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recording")
    p.add_argument("--csv", help="also write the estimate frame to this CSV file")
    args = p.parse_args()
    frames, meta = load(args.recording, ("/aerobot/estimate", "/aerobot/sensor"))
    est = frames["/aerobot/estimate"]
    if args.csv:
        est.to_csv(args.csv)
    print(json.dumps({
        "scenario": meta.get("scenario", {}).get("name"),
        "commit": meta.get("git", {}).get("commit"),
        "layout": meta["aerobot.recording"]["layout"],
        "estimate_rows": len(est),
        "sensor_rows": len(frames["/aerobot/sensor"]),
        "columns": list(est.columns[:8]),
        "mean_com_z_m": float(est["com[1]"].mean()),
        "seq_contiguous": bool((est["seq"].diff().dropna() == 1).all()),
    }))


if __name__ == "__main__":
    main()
