"""Validates a swinglab recording with independent readers: Python's `mcap` and `jsonschema`.

Usage:
  validate_mcap.py FILE            a finished file (make_reader, CRCs checked)
  validate_mcap.py --linear FILE   a truncated/unfinished one (NonSeekingReader)
  validate_mcap.py --dump TOPIC FILE   prints [[log_time_ns, message], ...] of one topic

Every message, in file order, is decoded and validated against its channel's JSON Schema
(Draft 2020-12, the schema itself checked first); log times must never decrease in file order
and publish_time must equal log_time. Prints one JSON object:
  {"messages", "counts": {topic: n}, "schemas": {topic: name}, "invalid": n,
   "errors": [first 20], "decreasing": n, "publish_differs": n, "first_ns", "last_ns",
   "chunks", "attachments": [[name, media_type, bytes]], "metadata": [names],
   "sessions": [/session messages], "truncated": null | "reason"}
"""
import json
import sys

from jsonschema import Draft202012Validator
from mcap.reader import NonSeekingReader, make_reader


def dump(topic, path):
    with open(path, "rb") as f:
        out = [
            [m.log_time, json.loads(m.data)]
            for _, _, m in make_reader(f).iter_messages(topics=[topic], log_time_order=False)
        ]
    print(json.dumps(out))


def main():
    if sys.argv[1] == "--dump":
        return dump(sys.argv[2], sys.argv[3])
    linear = sys.argv[1] == "--linear"
    path = sys.argv[2] if linear else sys.argv[1]
    out = {
        "messages": 0,
        "counts": {},
        "schemas": {},
        "invalid": 0,
        "errors": [],
        "decreasing": 0,
        "publish_differs": 0,
        "first_ns": None,
        "last_ns": None,
        "chunks": None,
        "attachments": [],
        "metadata": [],
        "sessions": [],
        "truncated": None,
    }
    validators = {}
    with open(path, "rb") as f:
        if linear:
            reader = NonSeekingReader(f, validate_crcs=True)
            it = reader.iter_messages(log_time_order=False)
        else:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            out["chunks"] = len(summary.chunk_indexes)
            it = reader.iter_messages(log_time_order=False)
        last = None
        try:
            for schema, channel, message in it:
                topic = channel.topic
                out["messages"] += 1
                out["counts"][topic] = out["counts"].get(topic, 0) + 1
                if topic not in validators:
                    s = json.loads(schema.data)
                    Draft202012Validator.check_schema(s)
                    validators[topic] = Draft202012Validator(s)
                    out["schemas"][topic] = schema.name
                    assert schema.encoding == "jsonschema", schema.encoding
                    assert channel.message_encoding == "json", channel.message_encoding
                if message.publish_time != message.log_time:
                    out["publish_differs"] += 1
                if last is not None and message.log_time < last:
                    out["decreasing"] += 1
                last = message.log_time
                if out["first_ns"] is None:
                    out["first_ns"] = message.log_time
                out["last_ns"] = message.log_time
                value = json.loads(message.data)
                errs = sorted(validators[topic].iter_errors(value), key=lambda e: list(e.path))
                if errs:
                    out["invalid"] += 1
                    if len(out["errors"]) < 20:
                        e = errs[0]
                        out["errors"].append(
                            "%s %s: %s" % (topic, "/".join(str(p) for p in e.path), e.message[:200])
                        )
                if topic == "/session":
                    out["sessions"].append(value)
        except Exception as e:  # a truncated file ends with an error after its last chunk
            if not linear:
                raise
            out["truncated"] = "%s: %s" % (type(e).__name__, e)
        if not linear:
            out["attachments"] = [
                [a.name, a.media_type, len(a.data)] for a in reader.iter_attachments()
            ]
            out["metadata"] = [m.name for m in reader.iter_metadata()]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
