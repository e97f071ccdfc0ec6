"""Keypoint masking and the stream file format (docs/stream-format.md)."""

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from server.estimation.keypoints import Keypoints2D
from server.protocol.stream import (
    FrameLine,
    LineIssue,
    StreamError,
    json_schema,
    open_stream,
    read_stream,
    write_stream,
)

STREAMS = Path(__file__).parents[1] / "data" / "streams"
DOCS = Path(__file__).parents[2] / "docs"
HEADER = '{"format":"taiso-keypoints","version":1,"fps":30,"cameras":[{"id":"cam0","width":640,"height":480}]}'


def kps(value=100.0):
    return [[value, value, 0.9]] * 17


def write(tmp_path, *lines):
    path = tmp_path / "s.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_masked_joints_are_nan_not_zero():
    arr = np.full((17, 3), 10.0)
    arr[:, 2] = 0.9
    arr[3] = [np.nan, 5.0, 0.9]
    arr[4] = [np.inf, 5.0, 0.9]
    arr[5, 2] = 0.1  # low confidence
    arr[6, 2] = np.nan
    kp = Keypoints2D.from_triples(arr)
    assert not kp.visible[[3, 4, 5, 6]].any() and kp.visible[[0, 1, 2, 7]].all()
    assert np.isnan(kp.xy[[3, 4, 5, 6]]).all()
    with pytest.raises(ValueError, match="17"):
        Keypoints2D.from_triples(np.zeros((16, 3)))


def test_example_streams_read_and_match_the_schema():
    schema = json_schema()
    assert json.loads((DOCS / "stream-format.schema.json").read_text()) == schema, (
        "docs/stream-format.schema.json is stale: python -m server.protocol.stream > docs/stream-format.schema.json"
    )
    header_schema = {**schema, "$ref": "#/$defs/StreamHeader"}
    frame_schema = {**schema, "$ref": "#/$defs/FrameLine"}
    for path in sorted(STREAMS.glob("*.jsonl")):
        lines = path.read_text().splitlines()
        jsonschema.validate(json.loads(lines[0]), header_schema)
        for line in lines[1:20]:
            jsonschema.validate(json.loads(line), frame_schema)
        stream = read_stream(path)
        assert stream.frames and not stream.issues


def test_round_trip_keeps_missing_joints_as_null(tmp_path):
    stream = read_stream(STREAMS / "pose2_forward.jsonl")
    out = tmp_path / "copy.jsonl"
    write_stream(out, stream.header, stream.frames)
    again = read_stream(out)
    assert again.header == stream.header and len(again.frames) == len(stream.frames)
    assert "NaN" not in out.read_text()  # strict JSON


@pytest.mark.parametrize(
    ("lines", "line", "reason"),
    [
        ([], 1, "empty stream"),
        (['{"format": "other"}'], 1, "header"),
        (['{"format":"taiso-keypoints","version":9,"fps":30,"cameras":[]}'], 1, "unsupported version"),
        (['{"format":"taiso-keypoints","version":1,"fps":30,"cameras":[]}'], 1, "cameras"),
        ([HEADER, "{not json"], 2, "not valid JSON"),
    ],
)
def test_malformed_streams_are_rejected_with_line_and_reason(tmp_path, lines, line, reason):
    path = write(tmp_path, *lines)
    with pytest.raises(StreamError) as err:
        list(open_stream(path)[1])
    assert err.value.line == line and reason in err.value.reason


def test_bad_frame_lines_are_skipped_not_fatal(tmp_path):
    good = json.dumps({"camera": "cam0", "t": 0.0, "frame": 0, "people": [{"keypoints": kps()}]})
    path = write(
        tmp_path, HEADER,
        json.dumps({"camera": "cam9", "t": 0.1, "frame": 1, "people": []}),
        json.dumps({"camera": "cam0", "t": "soon", "frame": 2}),
        json.dumps([1, 2]),
        '{"camera": "cam0", "t": NaN, "frame": 3, "people": []}',
        good,
    )  # fmt: skip
    items = list(open_stream(path)[1])
    issues = [i for i in items if isinstance(i, LineIssue)]
    assert [i.line for i in issues] == [2, 3, 4, 5]
    assert "unknown camera" in issues[0].reason and "finite" in issues[3].reason
    assert isinstance(items[-1], FrameLine)
