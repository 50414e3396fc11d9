"""Reads a TriHelper-RT recording with the PyPI `mcap` package (no project code) and prints, as
JSON, what a user outside the project sees: the profile, every channel with its schema and
message encoding, message counts per topic, and the first camera frame's size.

Usage: python read_recording.py FILE.mcap [--truncated]
With --truncated the file may lack its summary (a killed recorder): the messages are read in
file order until the first incomplete record.
"""
import json
import sys

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader


def read_raw_image(data):
    """Decodes the fields of a foxglove.RawImage protobuf message that a viewer needs."""
    fields, i = {}, 0
    while i < len(data):
        key, i = varint(data, i)
        num, wire = key >> 3, key & 7
        if wire == 0:
            _, i = varint(data, i)
        elif wire == 5:
            fields[num] = int.from_bytes(data[i : i + 4], "little")
            i += 4
        elif wire == 2:
            n, i = varint(data, i)
            fields[num] = data[i : i + n]
            i += n
        else:
            raise ValueError(f"unexpected wire type {wire}")
    return {
        "width": fields.get(2),
        "height": fields.get(3),
        "encoding": fields.get(4, b"").decode(),
        "step": fields.get(5),
        "bytes": len(fields.get(6, b"")),
        "frame_id": fields.get(7, b"").decode(),
    }


def varint(b, i):
    shift = v = 0
    while True:
        c = b[i]
        i += 1
        v |= (c & 0x7F) << shift
        if c < 0x80:
            return v, i
        shift += 7


def main():
    path = sys.argv[1]
    truncated = "--truncated" in sys.argv
    counts, channels, camera, error = {}, {}, None, None
    with open(path, "rb") as f:
        reader = NonSeekingReader(f) if truncated else make_reader(f)
        header = reader.get_header() if not truncated else None
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                channels[channel.topic] = {
                    "schema": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                }
                if channel.topic == "/camera/rgb" and camera is None:
                    camera = read_raw_image(message.data)
        except (McapError, EOFError, ValueError) as e:
            if not truncated:
                raise
            error = type(e).__name__
    print(
        json.dumps(
            {
                "profile": header.profile if header else None,
                "channels": channels,
                "counts": counts,
                "camera": camera,
                "stopped_at": error,
            }
        )
    )


if __name__ == "__main__":
    main()
