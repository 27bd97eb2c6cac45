"""``bvs bag``: look into MCAP recordings and recover crashed ones (docs/record.md)."""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # mcap and bvs.record are imported by the commands, not by the parser
    from ..record import Bag


def register(sub) -> None:
    p = sub.add_parser("bag", help="inspect or recover MCAP recordings (Recorder files)")
    bag = p.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    info = bag.add_parser("info", help="channels, message counts, types, duration, start/end, "
                          "size and compression of a recording")
    info.add_argument("file", metavar="FILE", help="MCAP file, or NAME of a split recording "
                      "NAME_0.mcap, NAME_1.mcap, ...")
    info.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    info.set_defaults(func=run_info)
    rec = bag.add_parser("recover", help="copy every message of every whole chunk of a file "
                         "cut off by a crash into a complete file")
    rec.add_argument("file", metavar="FILE", help="the MCAP file to recover")
    rec.add_argument("-o", "--output", metavar="OUT",
                     help="file to write (default: FILE with .recovered.mcap)")
    rec.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    rec.set_defaults(func=run_recover)


def summary(bag: Bag) -> dict[str, Any]:
    """What ``bvs bag info`` shows, as plain data."""
    start, end = bag.start_time, bag.end_time
    chans = [{"topic": c.topic, "type": c.schema_name or "(no schema)",
              "encoding": c.message_encoding, "messages": c.count} for c in bag.channels]
    return {
        "files": [{"path": f.path, "size": f.size, "complete": f.complete, "chunks": f.chunks,
                   "compression": sorted(f.compression), "messages": f.messages,
                   "unreadable_bytes": f.lost_bytes} for f in bag.info],
        "messages": len(bag),
        "channels": chans,
        "start_ns": start, "end_ns": end,
        "duration_s": (end - start) / 1e9 if start is not None else 0.0,
        "size": sum(f.size for f in bag.info),
        "compression": sorted(set().union(*(f.compression for f in bag.info))),
    }


def _when(ns: int | None) -> str:
    if ns is None:
        return "-"
    t = datetime.datetime.fromtimestamp(ns / 1e9, datetime.UTC)
    return f"{t:%Y-%m-%d %H:%M:%S.%f}"[:-3] + f" UTC ({ns} ns)"


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n} B"


def run_info(args: argparse.Namespace) -> int:
    from ..record import Bag

    with Bag(args.file) as bag:
        s = summary(bag)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    for f in s["files"]:
        state = "complete" if f["complete"] else (
            f"no summary (crashed?): {f['unreadable_bytes']} bytes after the last whole "
            "chunk are not readable")
        print(f"file:        {f['path']}  {_size(f['size'])}, {f['chunks']} chunks, "
              f"{f['messages']} messages, {state}")
    print(f"messages:    {s['messages']}")
    print(f"duration:    {s['duration_s']:.3f} s")
    print(f"start:       {_when(s['start_ns'])}")
    print(f"end:         {_when(s['end_ns'])}")
    print(f"size:        {_size(s['size'])}")
    print(f"compression: {', '.join(s['compression']) or '-'}")
    print("channels:")
    width = max((len(c["topic"]) for c in s["channels"]), default=0)
    for c in s["channels"]:
        print(f"  {c['topic']:<{width}}  {c['messages']:>7}  {c['type']} ({c['encoding']})")
    return 0


def recover(src: str | Path, out: str | Path) -> dict[str, Any]:
    """Write every readable message of ``src`` (whole chunks only) into a complete ``out``.

    Messages keep their bytes, times and sequence numbers; channels and schemas
    are copied.
    """
    from mcap.writer import CompressionType, Writer

    from ..record import Bag

    with Bag(src) as bag, open(out, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="bvs", library="bvs bag recover")
        sids: dict[int, int] = {}
        cids: dict[int, int] = {}
        for g, c in enumerate(bag.channels):
            sid = 0
            if c.schema is not None:
                sid = sids.get(c.schema.id)
                if sid is None:
                    sid = sids[c.schema.id] = w.register_schema(c.schema.name,
                                                                c.schema.encoding,
                                                                c.schema.data)
            cids[g] = w.register_channel(c.topic, c.message_encoding, sid)
        for i, e in enumerate(bag.entries):
            m = bag.raw(i)
            w.add_message(cids[e.channel], log_time=m.log_time, data=m.data,
                          publish_time=m.publish_time, sequence=m.sequence)
        w.finish()
        return {"input": str(src), "output": str(out), "messages": len(bag),
                "channels": len(bag.channels),
                "unreadable_bytes": sum(fi.lost_bytes for fi in bag.info),
                "was_complete": all(fi.complete for fi in bag.info)}


def run_recover(args: argparse.Namespace) -> int:
    src = Path(args.file)
    out = Path(args.output) if args.output else src.with_suffix(".recovered.mcap")
    if out.resolve() == src.resolve():
        print("bvs bag: error: the output must not be the input file")
        return 2
    r = recover(src, out)
    if args.json:
        print(json.dumps(r, indent=2))
    else:
        note = "the file was complete" if r["was_complete"] else (
            f"{r['unreadable_bytes']} bytes after the last whole chunk dropped")
        print(f"recovered {r['messages']} messages on {r['channels']} channels into {out} "
              f"({note})")
    return 0
