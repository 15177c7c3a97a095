"""`ros2 run kcs_recording recover BAG [--out DEST]`: keep what a killed recorder left.

A recorder killed with SIGKILL leaves its MCAP without summary, footer and metadata.yaml. The
recorder writes a chunk to disk every ``recorder.FLUSH_PERIOD_S`` (0.5 s of wall time), so
the file holds every message up to its last complete chunk. This reads the file record by
record up to that point (mcap's stream reader) and writes them, unchanged, as a finished
rosbag2 MCAP folder DEST (default ``BAG_recovered``) that the project's reader, rosbags and
the mcap tools open. It says what was kept per topic and how many bytes at the end of the
file belonged to no complete record (the lost tail). The original is left as it is. Exit 2
with a message for a missing, finished or foreign folder.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from kcs_recording.bag_io import BagError


@dataclass
class Recovery:
    """What `read_partial` found: messages (topic, type, log time ns, CDR) and the lost tail."""

    mcap: Path
    messages: List[Tuple[str, str, int, bytes]] = field(default_factory=list)
    counts: Dict[str, int] = field(default_factory=dict)
    tail_bytes: int = 0
    file_bytes: int = 0


def _partial_mcap(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagError(f'{bag}: no such recording folder')
    if (bag / 'metadata.yaml').is_file():
        raise BagError(f'{bag}: finished (it has metadata.yaml); nothing to recover')
    mcaps = sorted(bag.glob('*.mcap'))
    if len(mcaps) != 1:
        raise BagError(f'{bag}: expected one .mcap file, found {len(mcaps)}')
    return mcaps[0]


def read_partial(bag: Path) -> Recovery:
    """Every message of the complete records of an unfinished recording (BagError if none)."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    mcap = _partial_mcap(bag)
    rec = Recovery(mcap=mcap, file_bytes=mcap.stat().st_size)
    schemas: Dict[int, str] = {}
    channels: Dict[int, Tuple[str, str]] = {}
    good_end = 0
    with open(mcap, 'rb') as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ''))
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, msgtype = channels[record.channel_id]
                    rec.messages.append((topic, msgtype, record.log_time, bytes(record.data)))
                    rec.counts[topic] = rec.counts.get(topic, 0) + 1
                good_end = f.tell()
        except Exception:  # the truncated tail: a record cut short (EOF, bad length, CRC)
            pass
    if good_end == 0 and not rec.messages:
        raise BagError(f'{mcap}: not an MCAP file, or nothing complete in it')
    rec.tail_bytes = max(0, rec.file_bytes - good_end)
    return rec


def write_recovered(rec: Recovery, out: Path) -> None:
    """The recovered messages as a finished rosbag2 MCAP folder ``out`` (must not exist)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from kcs_recording.bag_io import ensure_type, project_typestore

    if out.exists():
        raise BagError(f'{out}: exists; a recording is never overwritten')
    store = project_typestore()
    conns = {}
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, msgtype, stamp_ns, data in rec.messages:
            if topic not in conns:
                ensure_type(store, msgtype)
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], stamp_ns, data)


def main(argv: Optional[list] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='the unfinished rosbag2 folder')
    parser.add_argument('--out', default=None, help='folder to write (default: BAG_recovered)')
    args = parser.parse_args(argv)
    bag = Path(args.bag)
    out = Path(args.out) if args.out else bag.with_name(bag.name + '_recovered')
    try:
        rec = read_partial(bag)
        write_recovered(rec, out)
    except (BagError, LookupError, ValueError, OSError) as exc:
        print(f'recover: {exc}', file=sys.stderr)
        return 2
    print(f"recovered {len(rec.messages)} messages of '{rec.mcap}' into '{out}':")
    for topic, n in sorted(rec.counts.items()):
        print(f'  {topic}: {n}')
    print(f'  lost: the last {rec.tail_bytes} of {rec.file_bytes} bytes (an unfinished chunk)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
