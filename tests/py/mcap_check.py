"""Independent reader for the recording tests: Python's `mcap` package.

Usage:
  mcap_check.py indexed FILE      read with make_reader (needs a finished, indexed file)
  mcap_check.py linear FILE       read with NonSeekingReader (works on truncated files)
  mcap_check.py csv FILE TOPIC CSV  compare a CSV export (wide or long form) with the topic's
                                    JSON messages
  mcap_check.py attachments FILE  the attachments (name, media type, data as text)
  mcap_check.py snippet N FILE    run the N-th Python snippet of README.md's Recording section
                                  on FILE (it prints one line per message) and count its lines
Prints one JSON object on stdout.
"""
import csv
import json
import sys

from mcap.reader import NonSeekingReader, make_reader


def read(reader, linear):
    topics = {}
    sessions = []
    error = None
    it = reader.iter_messages(log_time_order=False) if linear else reader.iter_messages()
    try:
        for schema, channel, message in it:
            t = topics.setdefault(
                channel.topic,
                {
                    "count": 0,
                    "schema_encoding": schema.encoding if schema else None,
                    "schema_name": schema.name if schema else None,
                    "schema_type": json.loads(schema.data).get("type") if schema else None,
                    "message_encoding": channel.message_encoding,
                    "publish_equals_log": True,
                },
            )
            t["count"] += 1
            if message.publish_time != message.log_time:
                t["publish_equals_log"] = False
            if channel.topic == "/session":
                sessions.append(json.loads(message.data)["profile_text"])
    except Exception as e:  # a truncated file ends with an exception after its last chunk
        error = "%s: %s" % (type(e).__name__, e)
    return topics, sessions, error


def readme_snippets():
    """The ```python blocks of README.md's "Recording" section, in order."""
    import os
    import re

    readme = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")
    text = open(readme, encoding="utf-8").read()
    start = text.index("## Recording")
    end = text.find("\n## ", start + 1)
    section = text[start:end if end >= 0 else len(text)]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def run_snippet(n, path):
    """Runs snippet n with its `path = "session.mcap"` line pointed at `path`."""
    import contextlib
    import io

    code = readme_snippets()[n]
    if 'path = "session.mcap"' not in code:
        raise SystemExit('README snippet %d has no `path = "session.mcap"` line' % n)
    code = code.replace('path = "session.mcap"', "path = %r" % path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md snippet %d" % n, "exec"), {})
    lines = out.getvalue().splitlines()
    return {
        "snippets": len(readme_snippets()),
        "lines": lines[:5],
        "messages": sum(1 for l in lines if l.startswith("/")),
        "other": [l for l in lines if not l.startswith("/")],
    }


def main():
    mode, path = sys.argv[1], sys.argv[2]
    if mode == "snippet":
        print(json.dumps(run_snippet(int(sys.argv[2]), sys.argv[3])))
        return
    with open(path, "rb") as f:
        if mode == "indexed":
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            topics, sessions, error = read(reader, linear=False)
            metadata = []
            try:
                metadata = [{"name": m.name, "metadata": dict(m.metadata)} for m in reader.iter_metadata()]
            except Exception as e:
                error = error or "metadata: %s" % e
            out = {
                "topics": topics,
                "sessions": sessions,
                "metadata": metadata,
                "error": error,
                "has_summary": summary is not None,
                "statistics_count": summary.statistics.message_count if summary and summary.statistics else None,
                "chunk_indexes": len(summary.chunk_indexes) if summary else 0,
            }
        elif mode == "linear":
            reader = NonSeekingReader(f, validate_crcs=True)
            topics, sessions, error = read(reader, linear=True)
            out = {"topics": topics, "sessions": sessions, "error": error}
        elif mode == "csv":
            topic, csv_path = sys.argv[3], sys.argv[4]
            out = compare_csv(make_reader(f), topic, csv_path)
        elif mode == "attachments":
            out = [
                {"name": a.name, "media_type": a.media_type, "text": a.data.decode("utf-8")}
                for a in make_reader(f, validate_crcs=True).iter_attachments()
            ]
        else:
            raise SystemExit("unknown mode " + mode)
    print(json.dumps(out))


def flatten(prefix, v, out):
    if isinstance(v, dict):
        for k, x in v.items():
            flatten(prefix + "." + k if prefix else k, x, out)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            flatten(prefix + "." + str(i) if prefix else str(i), x, out)
    else:
        out[prefix] = v


def check_cell(key, cell, v, mismatches):
    if cell is None:
        mismatches.append("missing column " + key)
    elif v is None:
        if cell != "":
            mismatches.append("%s: %r != null" % (key, cell))
    elif isinstance(v, bool):
        if cell != str(v).lower():
            mismatches.append("%s: %r != %r" % (key, cell, v))
    elif isinstance(v, (int, float)):
        if float(cell) != float(v):
            mismatches.append("%s: %r != %r" % (key, cell, v))
    elif cell != v:
        mismatches.append("%s: %r != %r" % (key, cell, v))


def compare_csv(reader, topic, csv_path):
    """Checks a CSV export against the topic's JSON messages, independently of the exporter.

    Wide form: one row per message, fields flattened with dots. Long form (a column `i` or
    `sample_index`): the columns after it are sample columns, named after top-level array
    fields (`torque_nm`, or `margins.name` for arrays of records); each message has one row per
    element of its longest sample array (one row if it has none), in which the other fields
    repeat and sample column `f...` holds element `i` of array `f` (empty past its end).
    """
    messages = [(m.log_time, json.loads(m.data)) for _, _, m in reader.iter_messages(topics=[topic], log_time_order=False)]
    with open(csv_path, newline="") as f:
        reader_ = csv.reader(f)
        header = next(reader_, [])
        rows = [dict(zip(header, r)) for r in reader_]
    idx = "i" if "i" in header else ("sample_index" if "sample_index" in header else None)
    sample_cols = header[header.index(idx) + 1:] if idx else []
    sample_fields = {c.split(".")[0] for c in sample_cols}
    mismatches = []
    cells = 0
    r = 0
    for log_time, value in messages:
        arrays = {k: x for k, x in value.items() if k in sample_fields and isinstance(x, list)}
        n = max((len(a) for a in arrays.values()), default=0)
        nrows = max(n, 1)
        mine = rows[r:r + nrows]
        r += nrows
        if len(mine) < nrows:
            mismatches.append("too few rows for message at %d" % log_time)
            break
        const = {}
        for k, x in value.items():
            if k not in sample_fields:
                flatten(k, x, const)
        for j, row in enumerate(mine):
            if int(row["log_time_ns"]) != log_time:
                mismatches.append("log_time %s != %s" % (row["log_time_ns"], log_time))
            for k, v in const.items():
                cells += 1
                check_cell(k, row.get(k), v, mismatches)
            if idx:
                want = "" if n == 0 else str(j)
                if row[idx] != want:
                    mismatches.append("%s %r != %r" % (idx, row[idx], want))
                for k, a in arrays.items():
                    if j < len(a):
                        flat = {}
                        flatten(k, a[j], flat)
                        for c, v in flat.items():
                            cells += 1
                            check_cell(c, row.get(c), v, mismatches)
                    else:
                        for c in sample_cols:
                            if c.split(".")[0] == k and row[c] != "":
                                mismatches.append("%s past the end of %s: %r" % (c, k, row[c]))
    if r != len(rows):
        mismatches.append("%d rows for the messages, %d in the file" % (r, len(rows)))
    return {
        "messages": len(messages),
        "rows": len(rows),
        "header": header,
        "long": idx is not None,
        "cells": cells,
        "mismatches": mismatches[:20],
    }


if __name__ == "__main__":
    main()
