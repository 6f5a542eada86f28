"""The raw-frame channel format shared by the recorder and the python-can `.mcap` plugin.

One JSON message per frame: bus timestamp (s), identifier, extended flag, DLC,
data (hex), error and remote flags. Encoded with a fixed template (several
times faster than `json.dumps`, the same bytes) and decoded back into a
`can.Message`.
"""

from __future__ import annotations

import json

import can

FRAME_SCHEMA_NAME = "cranehil.CanFrame"
RAW_TOPICS = ("/frames", "/foreign")   # how raw-frame channels end: a bus's own frames, and those from outside the rig
FRAME_SCHEMA = {
    "title": FRAME_SCHEMA_NAME,
    "type": "object",
    "properties": {
        "timestamp": {"type": "number", "description": "bus timestamp, s (simulated time in lockstep runs)"},
        "id": {"type": "integer"},
        "extended": {"type": "boolean"},
        "dlc": {"type": "integer"},
        "data": {"type": "string", "description": "data bytes, hex"},
        "error": {"type": "boolean"},
        "remote": {"type": "boolean"},
    },
}
_TEMPLATE = '{"timestamp":%r,"id":%d,"extended":%s,"dlc":%d,"data":"%s","error":%s,"remote":%s}'
_BOOL = {False: "false", True: "true"}


def frame_fields_json(arbitration_id: int, extended: bool, dlc: int, data: bytes, error: bool, remote: bool,
                      timestamp: float) -> bytes:
    return (_TEMPLATE % (float(timestamp), arbitration_id, _BOOL[bool(extended)], dlc, data.hex(),
                         _BOOL[bool(error)], _BOOL[bool(remote)])).encode()


def frame_json(msg: can.Message, timestamp: float) -> bytes:
    return frame_fields_json(msg.arbitration_id, msg.is_extended_id, msg.dlc, bytes(msg.data), msg.is_error_frame,
                             msg.is_remote_frame, timestamp)


def frame_message(payload: bytes, channel: str | None = None) -> can.Message:
    d = json.loads(payload)
    return can.Message(timestamp=d["timestamp"], arbitration_id=d["id"], is_extended_id=d["extended"],
                       dlc=d["dlc"], data=bytes.fromhex(d["data"]), is_error_frame=d["error"],
                       is_remote_frame=d["remote"], channel=channel)
